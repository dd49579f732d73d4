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
            help="Prove each condition in exact rational arithmetic (LDL^T with fractions).",
        ),
    ] = False,
    json_out: JsonOpt = False,
    quiet: QuietOpt = False,
) -> None:
    """Re-check a certificate without any solver (numpy; exact rationals with --exact).

    Exit 0 valid, 1 rejected, 2 malformed file.
    """
    with guarded():
        from .certificate import read_certificate
        from .verify import verify_certificate

        data = read_certificate(cert)
        report = verify_certificate(data, exact=exact, source=str(cert))
        if json_out:
            emit_json(report.to_dict())
        elif not quiet:
            from .report import print_report

            print_report(out_console(), report, str(cert))
        elif not report.valid:
            err.print(f"{cert}: {report.message}")
        raise typer.Exit(report.return_code)


@app.command()
def simulate(
    cert: Annotated[Path, typer.Argument(help="Certificate JSON file (verified or not).")],
    samples: Annotated[
        int, typer.Option(help="Initial points on the boundary of B, and as many on that of I.")
    ] = 10,
    alpha: Annotated[
        str, typer.Option(help="vertices (α = e_i), random (uniform on the simplex) or both.")
    ] = "both",
    t_final: Annotated[float, typer.Option("--t-final", help="Horizon T of each run.")] = 20.0,
    seed: Annotated[int, typer.Option(help="Seed of the initial points and random α.")] = 0,
    out: Annotated[
        Path | None, typer.Option("--out", "-o", help="Write the JSON report here (atomically).")
    ] = None,
    json_out: JsonOpt = False,
    quiet: QuietOpt = False,
) -> None:
    """Simulate the saturated closed loop x' = A(α)x + B(α) sat(Kx) from the boundaries of B and
    I: a falsification test that runs on any certificate.

    Exit 0 no trajectory left S, 1 one did (printed), 2 bad input, 3 integration failure.
    """
    with guarded():
        from .certificate import atomic_write_text, certificate_to_json, read_certificate
        from .simulate import closed_loop_from_certificate
        from .simulate import simulate as run_simulation

        loop = closed_loop_from_certificate(read_certificate(cert), source=str(cert))
        rep = run_simulation(loop, samples=samples, alpha=alpha, t_final=t_final, seed=seed)
        if out is not None:
            atomic_write_text(out, certificate_to_json(rep.to_dict()))
        if json_out:
            emit_json(rep.to_dict())
        elif not quiet:
            from .report import print_simulation

            print_simulation(out_console(), rep, str(cert))
        if not rep.safe:
            err.print(f"{cert}: {rep.message}")
        elif rep.barrier_exceeded and not quiet:
            err.print(
                f"{cert}: warning: {len(rep.barrier_exceeded)} runs exceeded the barrier "
                f"(max x'Px/p = {rep.max_barrier_level:.6g}) without leaving S"
            )
        raise typer.Exit(rep.return_code)


@app.command()
def plot(
    certs: Annotated[list[Path], typer.Argument(help="Certificate JSON file(s) to overlay.")],
    out: Annotated[Path, typer.Option("--out", "-o", help="Figure file: .png, .svg or .pdf.")],
    trajectories: Annotated[
        int, typer.Option(help="Trajectories from the boundary of each B (random α).")
    ] = 0,
    dims: Annotated[
        str, typer.Option(help="States to show, 1-based 'i,j' (a projection when n_x > 2).")
    ] = "1,2",
    title: Annotated[str | None, typer.Option(help="Title (default: problem and method).")] = None,
    t_final: Annotated[float, typer.Option("--t-final", help="Trajectory horizon.")] = 20.0,
    seed: Annotated[int, typer.Option(help="Seed of the trajectories.")] = 0,
    quiet: QuietOpt = False,
) -> None:
    """Draw I, S, each certificate's barrier B, the slab D_u and trajectories (Figures 1-5).

    Exit 0 written, 2 bad input.
    """
    with guarded():
        from .certificate import read_certificate
        from .plot import parse_dims, plot_certificates
        from .simulate import closed_loop_from_certificate

        loops = [closed_loop_from_certificate(read_certificate(c), source=str(c)) for c in certs]
        plot_certificates(
            loops,
            out,
            trajectories=trajectories,
            dims=parse_dims(dims, loops[0].problem.n_x),
            title=title,
            t_final=t_final,
            seed=seed,
        )
        if not quiet:
            err.print(f"figure written to {out}")


def main(argv: list[str] | None = None) -> None:
    """Console-script entry point."""
    app(args=argv, prog_name="lmisafe")


CommandFn = Callable[..., None]
