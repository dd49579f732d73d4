"""The ``lmisafe`` command line: thin Typer commands over the library, no math here.

Exit codes, the same for every verb: 0 success, 1 the answer is no (infeasible / rejected),
2 bad input or usage, 3 solver or numerical failure.  Machine-readable output goes to
stdout (or ``--out``); messages go to stderr.  Heavy imports (cvxpy) happen inside the
commands that solve, so ``--help`` and ``verify`` start fast.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console

from .errors import LmisafeError

app = typer.Typer(
    name="lmisafe",
    help="Safe robust state feedback and barrier certificates for uncertain polytopic "
    "linear systems under saturation (Lacerda & Silva), by LMIs, with certificates that "
    "are checked without trusting the solver.\n\nExit codes: 0 success, 1 infeasible / "
    "rejected, 2 bad input, 3 solver failure.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

err = Console(stderr=True, highlight=False, soft_wrap=True)


def out_console() -> Console:
    return Console(highlight=False, soft_wrap=True)


@contextmanager
def guarded() -> Iterator[None]:
    """The one place that maps exceptions to exit codes and messages (never a traceback for
    bad input; an unexpected error is reported as exit 3, traceback only with
    LMISAFE_DEBUG=1)."""
    try:
        yield
    except LmisafeError as e:
        err.print(f"[red]error:[/] {e}", markup=True)
        raise typer.Exit(e.exit_code) from None
    except typer.Exit:
        raise
    except KeyboardInterrupt:
        err.print("interrupted")
        raise typer.Exit(130) from None
    except Exception as e:  # pragma: no cover - a bug, reported without a traceback
        if os.environ.get("LMISAFE_DEBUG"):
            raise
        err.print(
            f"[red]internal error:[/] {type(e).__name__}: {e} "
            "(set LMISAFE_DEBUG=1 for the traceback)"
        )
        raise typer.Exit(3) from None


SetOpt = Annotated[
    list[str] | None,
    typer.Option(
        "--set",
        help="Override a field: PATH=VALUE (YAML scalar), repeatable, "
        "e.g. --set initial.h=0.5 --set solver.name=scs.",
    ),
]
JsonOpt = Annotated[bool, typer.Option("--json", help="Machine-readable JSON on stdout.")]
QuietOpt = Annotated[bool, typer.Option("--quiet", "-q", help="Print only errors.")]


def overrides_from(sets: list[str] | None, **named: str | None) -> list[str]:
    extra = [f"{path}={value}" for path, value in named.items() if value is not None]
    return list(sets or []) + extra


def emit_json(payload: Any) -> None:
    from .certificate import certificate_to_json

    sys.stdout.write(certificate_to_json(payload))
    sys.stdout.flush()


@app.command()
def design(
    file: Annotated[Path, typer.Argument(help="YAML problem file.")],
    out: Annotated[
        Path | None,
        typer.Option(
            "--out", "-o", help="Write the certificate here (atomically, only when verified)."
        ),
    ] = None,
    json_out: JsonOpt = False,
    quiet: QuietOpt = False,
    sets: SetOpt = None,
    method: Annotated[
        str | None,
        typer.Option(
            help="theorem4, corollary5, theorem3, theorem4-analysis (default: from the problem)."
        ),
    ] = None,
    objective: Annotated[str | None, typer.Option(help="max-trace or feasibility.")] = None,
    solver: Annotated[str | None, typer.Option(help="clarabel or scs (first solver).")] = None,
) -> None:
    """Co-design a gain and a barrier (or a barrier for a given gain) and verify it.

    Exit 0 feasible and verified, 1 infeasible, 2 bad input, 3 solver failure.
    """
    with guarded():
        from .certificate import atomic_write_text, certificate_to_json
        from .methods import get_method
        from .pipeline import design as run_design
        from .problem import load_problem

        ov = overrides_from(
            sets, **{"design.method": method, "design.objective": objective, "solver.name": solver}
        )
        problem = load_problem(file, ov)
        result = run_design(problem)
        if result.status != "feasible" or result.certificate is None:
            if json_out:
                emit_json(
                    {
                        "status": result.status,
                        "message": result.message,
                        "attempts": [a.to_dict() for a in result.attempts],
                    }
                )
            if not quiet or result.status == "failed":
                err.print(f"{problem.name}: {result.message}")
            raise typer.Exit(result.return_code)
        cert = result.certificate
        if out is not None:
            atomic_write_text(out, certificate_to_json(cert))
        if json_out:
            emit_json(cert)
        elif not quiet:
            from .report import print_design

            assert result.report is not None
            print_design(out_console(), cert, result.report, get_method(cert["method"]).title)
            if out is not None:
                err.print(f"certificate written to {out}")


@app.command()
def verify(
    cert: Annotated[Path, typer.Argument(help="Certificate JSON file.")],
    exact: Annotated[
        bool,
        typer.Option(
            "--exact",
            help="Prove each condition in exact rational arithmetic (LDL^T with fractions) "
            "for the numbers as stored in the file.",
        ),
    ] = False,
    json_out: JsonOpt = False,
    quiet: QuietOpt = False,
) -> None:
    """Re-check a certificate without any solver (numpy; exact rationals with --exact).

    Exit 0 valid, 1 rejected or inconclusive (the failing condition and its margin are
    named), 2 malformed file (not JSON, truncated, missing keys, wrong shapes, non-finite
    numbers, unknown method or version).
    """
    with guarded():
        from .entry import run_verify

        code = run_verify(cert, exact=exact, json_out=json_out, quiet=quiet)
    raise typer.Exit(code)


def main(argv: list[str] | None = None) -> None:
    """Console-script entry point."""
    app(args=argv, prog_name="lmisafe")


CommandFn = Callable[..., None]
