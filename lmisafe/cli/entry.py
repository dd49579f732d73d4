"""The ``lmisafe`` console-script entry point, with a Typer-free path for ``verify``.

``lmisafe verify CERT`` must start fast and run where only numpy is installed: Typer (and
the pydantic machinery recent Typer versions build for every option) costs more than numpy's
own import.  So :func:`main` recognizes exactly the plain forms
``verify CERT [--exact] [--float-only] [--json] [--quiet|-q]`` and runs :func:`run_verify` directly;
anything else (``--help``, an unknown option, a missing argument, every other verb) goes to
the Typer app (:mod:`lmisafe.cli.app`); both call :func:`lmisafe.cli.verify_cmd.run_verify`.
One implementation, two ways in; ``tests/test_verify_cli.py`` checks that both give the same
output and exit code.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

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


def _parse_verify(args: list[str]) -> tuple[Path, dict[str, bool]] | None:
    """``verify CERT [flags]`` -> (CERT, flags), or None for anything else."""
    if not args or args[0] != "verify":
        return None
    flags: dict[str, bool] = {}
    paths = []
    for a in args[1:]:
        if a in VERIFY_FLAGS:
            flags[VERIFY_FLAGS[a]] = True
        elif a.startswith("-"):
            return None
        else:
            paths.append(a)
    if len(paths) != 1:
        return None
    return Path(paths[0]), flags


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
    parsed = _parse_verify(args)
    if parsed is None:
        from lmisafe.cli.app import main as cli_main

        cli_main(args)
        return
    sys.exit(_run_fast(*parsed))
