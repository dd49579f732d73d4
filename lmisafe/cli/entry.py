"""The ``lmisafe`` console-script entry point, with Typer-free paths for ``verify`` and
``design``.

``lmisafe verify CERT`` must start fast and run where only numpy is installed: Typer (and
the pydantic machinery recent Typer versions build for every option) costs more than numpy's
own import.  So :func:`main` recognizes exactly the plain forms
``verify CERT [--exact] [--float-only] [--json] [--quiet|-q]`` and runs :func:`run_verify` directly;
anything else (``--help``, an unknown option, a missing argument, every other verb) goes to
the Typer app (:mod:`lmisafe.cli.app`); both call :func:`lmisafe.cli.verify_cmd.run_verify`.
One implementation, two ways in; ``tests/test_verify_cli.py`` checks that both give the same
output and exit code.  ``design FILE`` with the options of :data:`DESIGN_FLAGS` and
:data:`DESIGN_OPTIONS` goes the same way, to :func:`lmisafe.cli.design_cmd.run_design`
(issue 26: a shell loop over h pays the start-up per value).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Any

from lmisafe.cli.verify_cmd import run_verify
from lmisafe.status import INTERRUPTED, Status

__all__ = ["main", "run_verify"]

VERIFY_FLAGS = {
    "--exact": "exact",
    "--float-only": "float_only",
    "--json": "json_out",
    "--quiet": "quiet",
    "-q": "quiet",
}


def _parse_command(
    args: list[str], verb: str, flags: dict[str, str], options: dict[str, str]
) -> tuple[Path, dict[str, Any]] | None:
    """``VERB FILE [flags] [options]`` -> (FILE, keyword arguments), or None for anything
    else (``--help``, ``--opt=value`` forms, an unknown option, a missing value, an option
    given twice except the repeatable ``--set``: the Typer app decides)."""
    if not args or args[0] != verb:
        return None
    opts: dict[str, Any] = {}
    paths: list[str] = []
    rest = iter(args[1:])
    for a in rest:
        if a in flags:
            opts[flags[a]] = True
        elif a in options:
            value = next(rest, None)
            if value is None or value.startswith("-"):
                return None
            key = options[a]
            if key == "sets":
                opts.setdefault("sets", []).append(value)
            elif key in opts:
                return None  # given twice: Typer's rule applies
            else:
                opts[key] = Path(value) if key == "out" else value
        elif a.startswith("-"):
            return None
        else:
            paths.append(a)
    if len(paths) != 1:
        return None
    return Path(paths[0]), opts


def _parse_verify(args: list[str]) -> tuple[Path, dict[str, Any]] | None:
    """``verify CERT [flags]`` -> (CERT, flags), or None for anything else."""
    return _parse_command(args, "verify", VERIFY_FLAGS, {})


#: ``design FILE`` options the fast path knows: flags (no value) and options (one value;
#: ``--set`` repeatable).  The same names and meanings as the Typer command's
#: (tests/test_cli.py checks both give the same results).
DESIGN_FLAGS = {
    "--json": "json_out",
    "--quiet": "quiet",
    "-q": "quiet",
    "--strict": "strict",
    "--explain": "explain",
    "--bound": "bound",
}
DESIGN_OPTIONS = {
    "--out": "out",
    "-o": "out",
    "--set": "sets",
    "--method": "method",
    "--objective": "objective",
    "--solver": "solver",
}


def _parse_design(args: list[str]) -> tuple[Path, dict[str, Any]] | None:
    """``design FILE [options]`` -> (FILE, options), or None for anything else."""
    return _parse_command(args, "design", DESIGN_FLAGS, DESIGN_OPTIONS)


def _run_fast(cert: Path, flags: dict[str, bool]) -> int:
    from lmisafe.errors import LmisafeError

    try:
        return run_verify(cert, **flags)
    except LmisafeError as e:
        sys.stderr.write(f"error: {e}\n")
        return e.exit_code
    except KeyboardInterrupt:
        sys.stderr.write("interrupted\n")
        return INTERRUPTED
    except Exception as e:  # pragma: no cover - a bug, reported like cli.guarded() does
        if os.environ.get("LMISAFE_DEBUG"):
            raise
        sys.stderr.write(
            f"internal error: {type(e).__name__}: {e} (set LMISAFE_DEBUG=1 for the traceback)\n"
        )
        return Status.FAILED.exit_code


def main(argv: list[str] | None = None) -> None:
    """Console-script entry point: the fast ``verify`` path, else the Typer app."""
    args = list(sys.argv[1:] if argv is None else argv)
    design = _parse_design(args)
    if design is not None:
        from lmisafe.cli.design_cmd import run_design_guarded

        sys.exit(run_design_guarded(design[0], **design[1]))
    parsed = _parse_verify(args)
    if parsed is None:
        from lmisafe.cli.app import main as cli_main

        cli_main(args)
        return
    sys.exit(_run_fast(*parsed))
