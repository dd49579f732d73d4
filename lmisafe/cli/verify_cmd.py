"""The ``verify`` command itself, Typer-free: the fast entry path and the Typer app both call
:func:`run_verify` (one implementation, two ways in)."""

from __future__ import annotations

import sys
from pathlib import Path

from lmisafe.cli.output import emit_json
from lmisafe.status import Status

__all__ = ["run_verify"]


def run_verify(
    cert: Path,
    *,
    exact: bool = False,
    float_only: bool = False,
    json_out: bool = False,
    quiet: bool = False,
) -> int:
    """The ``verify`` command: read, re-check, print; returns the exit code (0 valid,
    1 rejected, 3 inconclusive: only with ``float_only``, where float rounding decided
    neither way).

    A malformed certificate raises :class:`~lmisafe.errors.InputError` (exit 2) for the
    caller to report; with ``json_out`` a ``{"status": "malformed", ...}`` report is written
    to stdout first, so a script reading stdout always gets JSON.
    """
    from lmisafe.checking.certificate import Certificate
    from lmisafe.checking.verify import verify_certificate
    from lmisafe.errors import InputError

    if exact and float_only:  # on both entry points (the Typer app says so too)
        raise InputError(
            "",
            field="--float-only",
            expected="one of --exact and --float-only",
            found="both",
        )
    try:
        document = Certificate.read(cert)
        report = verify_certificate(document, exact=exact, float_only=float_only)
    except InputError as e:
        if json_out:
            emit_json(
                {
                    "status": Status.MALFORMED,
                    "valid": False,
                    "message": str(e),
                    "source": e.source,
                    "field": e.field,
                    "expected": e.expected,
                    "found": e.found,
                }
            )
        raise
    if json_out or not quiet:
        from lmisafe.checking.readout import try_readout

        ro = try_readout(document.document) if report.valid else None
    if json_out:
        emit_json(report.to_dict() | ({"readout": ro.to_dict()} if ro is not None else {}))
    elif not quiet:
        from rich.console import Console

        from lmisafe.cli.report import print_report

        console = Console(highlight=False, soft_wrap=True, emoji=False)
        print_report(console, report, str(cert), ro)
    else:
        if not report.valid:
            sys.stderr.write(f"{cert}: {report.message}\n")
        for w in report.warnings:  # they qualify a valid verdict: even with --quiet
            sys.stderr.write(f"{cert}: warning: {w}\n")
    return report.return_code
