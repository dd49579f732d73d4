"""The ``lmisafe`` command line: thin Typer commands over the library, no math here.

Exit codes, the same for every verb: 0 success, 1 the answer is no (infeasible / rejected),
2 bad input or usage, 3 solver or numerical failure.  Machine-readable output goes to
stdout (or ``--out``); messages go to stderr.  Heavy imports (cvxpy) happen inside the
commands that solve, so ``--help`` and ``verify`` start fast.
"""

from __future__ import annotations

import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.markup import escape

from lmisafe.cli.design_cmd import (
    error_code,
    out_console,
    overrides_from,
    stderr_console,
)
from lmisafe.cli.output import emit_json
from lmisafe.errors import InputError
from lmisafe.status import INTERRUPTED, Status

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

err = stderr_console()


@contextmanager
def guarded(json_out: bool = False) -> Iterator[None]:
    """Errors to exit codes and messages through the one map
    (:func:`lmisafe.cli.design_cmd.error_code`), as typer.Exit."""
    try:
        yield
    except typer.Exit:
        raise
    except (Exception, KeyboardInterrupt) as e:
        raise typer.Exit(error_code(e, json_out)) from None


SetOpt = Annotated[
    list[str] | None,
    typer.Option(
        "--set",
        help="Override a field: PATH=VALUE (YAML scalar), repeatable, "
        "e.g. --set initial.h=0.5 --set solver.name=scs.",
    ),
]
JsonOpt = Annotated[
    bool, typer.Option("--json", help="Machine-readable JSON on stdout.", metavar="")
]
QuietOpt = Annotated[bool, typer.Option("--quiet", "-q", help="Print only errors.", metavar="")]
StrictOpt = Annotated[
    bool,
    typer.Option(
        "--strict",
        help="Refuse (exit 2) a parametric system whose entries are not multi-affine in the "
        "parameters, instead of warning that its vertices may not cover them.",
        metavar="",
    ),
]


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
            help="design.method: theorem4, corollary5, theorem3, theorem4-analysis, "
            "pd-sector, pd-dilated, hull, hull-vertex, dt-theorem4, ... (README: Problem file; "
            "default: from the problem)."
        ),
    ] = None,
    objective: Annotated[
        str | None, typer.Option(help="max-trace, max-logdet, max-h or feasibility.")
    ] = None,
    solver: Annotated[
        str | None,
        typer.Option(help="auto (default: by size), clarabel, ipm, qics or scs (first solver)."),
    ] = None,
    strict: StrictOpt = False,
    explain: Annotated[
        bool,
        typer.Option(
            "--explain",
            help="Also say what binds: the largest certified h, and the smallest factors on "
            "S and on u_max that certify (each a verified design; a few dozen solves).",
            metavar="",
        ),
    ] = False,
    bound: Annotated[
        bool,
        typer.Option(
            "--bound",
            help="Also print the bracket: certified h | this K falsified at h_up (a witness "
            "search) | any controller ≈ h (a viability kernel, when n_x <= 3, n_u <= 2 and "
            "the viability extra is installed).",
        ),
    ] = False,
) -> None:
    """Co-design a gain and a barrier (or a barrier for a given gain) and verify it.

    Exit 0 feasible and verified, 1 infeasible, 2 bad input, 3 solver failure.
    """
    with guarded(json_out):
        from lmisafe.cli.design_cmd import run_design

        code = run_design(
            file,
            out=out,
            json_out=json_out,
            quiet=quiet,
            sets=sets,
            method=method,
            objective=objective,
            solver=solver,
            strict=strict,
            explain=explain,
            bound=bound,
        )
    raise typer.Exit(code)


@app.command()
def verify(
    cert: Annotated[Path, typer.Argument(help="Certificate JSON file.")],
    exact: Annotated[
        bool,
        typer.Option(
            "--exact",
            help="Prove each condition in exact rational arithmetic (LDL^T with fractions) "
            "for the numbers as stored in the file.",
            metavar="",
        ),
    ] = False,
    float_only: Annotated[
        bool,
        typer.Option(
            "--float-only",
            help="Bounded float arithmetic only: a condition within float rounding of its "
            "boundary stays inconclusive (exit 3) instead of being decided exactly.",
            metavar="",
        ),
    ] = False,
    json_out: JsonOpt = False,
    quiet: QuietOpt = False,
) -> None:
    """Re-check a certificate without any solver (numpy; exact rationals with --exact).

    By default each condition is decided in bounded float arithmetic, and the ones float
    rounding leaves open are decided exactly (python-flint / Fractions).  Exit 0 valid,
    1 rejected (the failing condition and its margin are named), 2 malformed file (not
    JSON, truncated, missing keys, wrong shapes, non-finite numbers, unknown method or
    version), 3 inconclusive (only with --float-only).
    """
    if exact and float_only:
        raise typer.BadParameter("--exact and --float-only exclude each other")
    with guarded():
        from lmisafe.cli.verify_cmd import run_verify

        code = run_verify(cert, exact=exact, float_only=float_only, json_out=json_out, quiet=quiet)
    raise typer.Exit(code)


@app.command()
def compare(
    file: Annotated[Path, typer.Argument(help="YAML problem file.")],
    objective: Annotated[
        str | None,
        typer.Option(help="Objective of the main runs: max-trace, max-logdet, max-h, feasibility."),
    ] = None,
    json_out: JsonOpt = False,
    markdown: Annotated[
        bool, typer.Option("--markdown", help="A markdown table on stdout.", metavar="")
    ] = False,
    sets: SetOpt = None,
    bound: Annotated[
        bool,
        typer.Option(
            "--bound",
            help="Add the columns 'K falsified at' (each row's largest-h gain, a witness "
            "search) and 'any controller' (a viability kernel; n_x <= 3, n_u <= 2, the "
            "viability extra).",
        ),
    ] = False,
) -> None:
    """Paper (sigma1 fixed / auto) vs exact formulation, with vs without saturation.

    Every number is from a verified certificate. Exit 0 when the comparison ran (whatever
    each variant's status), 2 bad input.
    """
    with guarded(json_out):
        from lmisafe.methods.loading import load_problem
        from lmisafe.studies.compare import compare as run_compare
        from lmisafe.studies.compare import to_markdown

        ov = overrides_from(sets, **{"design.objective": objective})
        problem = load_problem(file, ov)
        rows = run_compare(problem, problem.design.objective, bound=bound)
        if json_out:
            emit_json({"problem": problem.name, "rows": [r.to_dict() for r in rows]})
        elif markdown:
            sys.stdout.write(to_markdown(rows, problem.name))
        else:
            from lmisafe.cli.report import print_compare

            print_compare(out_console(), rows, problem.name)


SWEEP_HELP = (
    "Sweep one numeric field over a grid, or bisect for the feasibility boundary.\n\n"
    "One process and one compiled problem: where the field enters the LMIs only as cvxpy "
    "Parameters (initial.h, safe.s, saturation.u_max, design.sigma1) the program is built "
    "once and re-solved; otherwise (design.margin, vertex entries, design.y_max) it is "
    "rebuilt per point; the output says which. Every feasible row passed the independent "
    "check.\n\n"
    "Feasibility is monotone in initial.h and design.margin (decreasing) and in safe.s and "
    "saturation.u_max (increasing): values harder than one proved infeasible are reported "
    "infeasible with `implied` set, not solved (--no-implied solves them). Bisection "
    "assumes feasibility is monotone in the field.\n\n"
    "Exit 0 when it ran (whatever the verdicts), 2 bad input, 3 if a point failed "
    "numerically or the verdicts contradict a known monotonicity."
)


@app.command(help=SWEEP_HELP)
def sweep(
    file: Annotated[Path, typer.Argument(help="YAML problem file.")],
    param: Annotated[
        str,
        typer.Option(
            "--param", "-p", help="Field to sweep, as for --set: initial.h, saturation.u_max[1]."
        ),
    ],
    values: Annotated[
        str | None,
        typer.Option(
            "--values", help="START:STOP:STEP (STOP included within rounding) or v1,v2,..."
        ),
    ] = None,
    bisect_range: Annotated[
        str | None,
        typer.Option(
            "--bisect",
            help="LO:HI: bisection for the feasibility boundary. Assumes feasibility is "
            "monotone in the field on [LO, HI]; a contradiction with a known monotonicity "
            "is reported (exit 3).",
        ),
    ] = None,
    tol: Annotated[float, typer.Option(help="Bisection: width of the final bracket.")] = 1e-4,
    out: Annotated[
        Path | None,
        typer.Option("--out", "-o", help="Write the results to a .csv or .json file."),
    ] = None,
    certs: Annotated[
        Path | None,
        typer.Option("--certs", help="Write each feasible point's certificate in this directory."),
    ] = None,
    no_implied: Annotated[
        bool,
        typer.Option(
            "--no-implied",
            help="Solve every value, even those implied infeasible by monotonicity.",
            metavar="",
        ),
    ] = False,
    plot_out: Annotated[
        Path | None,
        typer.Option(
            "--plot",
            help="Also draw the objective and margin against the value (.png, .svg, .pdf).",
        ),
    ] = None,
    json_out: JsonOpt = False,
    quiet: QuietOpt = False,
    sets: SetOpt = None,
) -> None:
    """Sweep one numeric field over a grid, or bisect for the feasibility boundary."""
    with guarded(json_out):
        from lmisafe.checking.certificate import (
            atomic_write_text,
            certificate_to_json,
            check_output_dir,
        )
        from lmisafe.cli.report import print_sweep, sweep_progress, sweep_summary
        from lmisafe.errors import InputError
        from lmisafe.model.loading import read_problem_dict
        from lmisafe.model.overrides import apply_overrides
        from lmisafe.studies.sweep import bisect, parse_bisect, parse_values, sweep_grid

        if (values is None) == (bisect_range is None):
            raise InputError(
                "",
                source="sweep",
                expected="exactly one of --values or --bisect",
                found=("both" if values is not None else "neither"),
            )
        if out is not None and out.suffix.lower() not in (".csv", ".json"):
            raise InputError(
                "",
                source=str(out),
                field="--out",
                expected="a .csv or .json file",
                found=repr(out.suffix or out.name),
            )
        if out is not None:
            check_output_dir(out)  # before the sweep runs
        if plot_out is not None:
            from lmisafe.cli.plot import figure_format

            figure_format(plot_out, "--plot")
            check_output_dir(plot_out, "--plot")
        if certs is not None:  # an existing writable directory, or one that can be created
            check_output_dir(certs / "certificate.json" if certs.is_dir() else certs)
        data = apply_overrides(read_problem_dict(file), list(sets or []))
        grid = parse_values(values) if values is not None else None
        brk = parse_bisect(bisect_range, tol) if bisect_range is not None else None
        show = not (json_out or quiet)
        table = show and out_console().is_terminal
        with sweep_progress(err, show and err.is_terminal, len(grid) if grid else None) as tick:
            if grid is not None:
                result: Any = sweep_grid(
                    data,
                    param,
                    grid,
                    source=str(file),
                    implied=not no_implied,
                    certs_dir=certs,
                    keep_certificates=False,
                    on_row=tick,
                )
            else:
                assert brk is not None
                result = bisect(
                    data,
                    param,
                    brk[0],
                    brk[1],
                    brk[2],
                    source=str(file),
                    certs_dir=certs,
                    keep_certificates=False,
                    on_probe=tick,
                )
        if out is not None:
            text = (
                certificate_to_json(result.to_dict())
                if out.suffix.lower() == ".json"
                else result.to_csv()
            )
            atomic_write_text(out, text)
        if plot_out is not None:
            from lmisafe.cli.plot import plot_sweep

            plot_sweep(result, plot_out)
            if not quiet:
                err.print(f"figure written to {plot_out}")
        if json_out:
            emit_json(result.to_dict())
        elif table:
            print_sweep(out_console(), result)
        elif not quiet and out is None:  # piped: the CSV, unless it went to --out
            sys.stdout.write(result.to_csv())
        if not quiet or result.return_code:
            err.print(f"{param}: {sweep_summary(result)}")
            if out is not None:
                err.print(f"results written to {out}")
        raise typer.Exit(result.return_code)


@app.command()
def simulate(
    cert: Annotated[
        Path | None, typer.Argument(help="Certificate JSON file (verified or not).")
    ] = None,
    witness: Annotated[
        Path | None,
        typer.Option("--witness", help="Replay a witness of `lmisafe bound` instead."),
    ] = None,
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
    steps: Annotated[
        int, typer.Option(help="Discrete-time certificates: steps of the map per run.")
    ] = 2000,
) -> None:
    """Simulate the saturated closed loop x' = A(α)x + B(α) sat(Kx) from the boundaries of B and
    I: a falsification test that runs on any certificate (discrete time: the map
    x+ = A(α)x + B(α) sat(Kx) for --steps steps, with switching-α attacks).

    With --witness FILE, replay a witness of `lmisafe bound` at its two tolerances instead.

    Exit 0 no trajectory left S, 1 one did (printed), 2 bad input, 3 integration failure.
    """
    with guarded(json_out):
        from lmisafe.checking.certificate import (
            Certificate,
            atomic_write_text,
            certificate_to_json,
            check_output_dir,
        )
        from lmisafe.studies.simulate import simulate as run_simulation
        from lmisafe.studies.trajectories import closed_loop_from_certificate

        if out is not None:
            check_output_dir(out)
        if (cert is None) == (witness is None):
            raise InputError(
                "",
                source="simulate",
                expected="a certificate or --witness FILE",
                found="both" if cert is not None else "neither",
            )
        if witness is not None:
            from lmisafe.cli.bound_cmd import replay_witness

            raise typer.Exit(
                replay_witness(
                    witness, out=out, json_out=json_out, quiet=quiet, err=err, con=out_console()
                )
            )
        assert cert is not None
        loop = closed_loop_from_certificate(Certificate.read(cert))
        rep = run_simulation(
            loop, samples=samples, alpha=alpha, t_final=t_final, seed=seed, steps=steps
        )
        # the states' names, for the per-state numbers (x0 of every run)
        names = {"states": [sig.to_dict() for sig in loop.problem.states]}
        if out is not None:
            atomic_write_text(out, certificate_to_json(rep.to_dict() | names))
        if json_out:
            emit_json(rep.to_dict() | names)
        elif not quiet:
            from lmisafe.cli.report import print_simulation

            print_simulation(out_console(), rep, str(cert), loop.problem.states)
        if not rep.safe:
            err.print(f"{cert}: {rep.message}")
        elif rep.barrier_exceeded and not quiet:
            err.print(
                f"{cert}: warning: {len(rep.barrier_exceeded)} runs exceeded the barrier "
                f"(max x'Px/p = {rep.max_barrier_level:.6g}) without leaving S"
            )
        raise typer.Exit(rep.return_code)


@app.command()
def bound(
    file: Annotated[
        Path, typer.Argument(help="A certificate (.json) or a problem file with controller.K.")
    ],
    witness: Annotated[
        Path | None,
        typer.Option(
            "--witness", help="Write the witness (a trajectory from ∂I(h_upper) that leaves S)."
        ),
    ] = None,
    any_controller: Annotated[
        bool,
        typer.Option(
            "--any-controller",
            help="Also bound h for any controller: the viability kernel of S under |u_j| <= "
            "u_max and worst-case α (hj-reachability on JAX: pip install lmisafe[viability]; "
            "n_x <= 3, n_u <= 2).",
        ),
    ] = False,
    grids: Annotated[
        str, typer.Option(help="--any-controller: grid points per axis of each grid (>= 2).")
    ] = "101,201",
    t_final: Annotated[float, typer.Option("--t-final", help="Horizon of each run.")] = 20.0,
    seed: Annotated[int, typer.Option(help="Seed of the start points and random α.")] = 0,
    json_out: JsonOpt = False,
    quiet: QuietOpt = False,
    sets: SetOpt = None,
) -> None:
    """Upper bounds beside a certificate: the smallest h at which a trajectory of the loop
    with this gain from ∂I(h) leaves S (a witness, replayed at two tolerances), and with
    --any-controller the largest h for any controller (a viability kernel on a grid).

    Exit 0 when it ran (whatever it found), 2 bad input, 3 numerical failure.
    """
    with guarded(json_out):
        from lmisafe.cli.bound_cmd import run_bound

        code = run_bound(
            file,
            witness_out=witness,
            any_controller=any_controller,
            grids=grids,
            t_final=t_final,
            seed=seed,
            sets=sets,
            json_out=json_out,
            quiet=quiet,
            err=err,
            con=out_console(),
        )
    raise typer.Exit(code)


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
    zoom: Annotated[
        str,
        typer.Option(
            help="Axes: B (the barriers and I), S (everything) or auto (B when S would make "
            "B a dot)."
        ),
    ] = "auto",
    aspect: Annotated[
        str,
        typer.Option(
            help="equal (round circles), free (each axis fills: very different scales) or "
            "auto (equal unless the ranges differ by more than 3x)."
        ),
    ] = "auto",
    witness: Annotated[
        Path | None,
        typer.Option("--witness", help="Also draw a witness of `lmisafe bound`, replayed."),
    ] = None,
    kernel: Annotated[
        Path | None,
        typer.Option(
            "--kernel",
            help="Also draw the viability kernel of `lmisafe bound --any-controller --json` "
            "(two states).",
        ),
    ] = None,
    quiet: QuietOpt = False,
) -> None:
    """Draw I, S, each certificate's barrier B, the slab D_u and trajectories (Figures 1-5).

    Exit 0 written, 2 bad input.
    """
    with guarded():
        from lmisafe.checking.certificate import Certificate
        from lmisafe.cli.plot import parse_dims, plot_certificates
        from lmisafe.studies.trajectories import closed_loop_from_certificate

        loops = [closed_loop_from_certificate(Certificate.read(c)) for c in certs]
        drawn = None
        if witness is not None:
            from lmisafe.cli.bound_cmd import read_witness
            from lmisafe.studies.bounds import replay

            wprob, w = read_witness(witness)
            rep = replay(wprob, w.K, w.x0, alpha=w.alpha, switching=w.switching, t_final=w.t_final)
            drawn = (rep.x, f"witness: leaves S from ∂I(h = {w.h:.4g})")
        outline = None
        if kernel is not None:
            from lmisafe.cli.bound_cmd import read_kernel

            outline = read_kernel(kernel, loops[0].problem.n_x)
        plot_certificates(
            loops,
            out,
            trajectories=trajectories,
            dims=parse_dims(dims, loops[0].problem.n_x),
            title=title,
            t_final=t_final,
            seed=seed,
            zoom=zoom,
            aspect=aspect,
            witness=drawn,
            kernel=outline,
        )
        if not quiet:
            err.print(f"figure written to {out}")


@app.command()
def export(
    cert: Annotated[Path, typer.Argument(help="Certificate JSON file.")],
    mat: Annotated[
        Path | None,
        typer.Option("--mat", help="Write a MATLAB .mat file (scipy.io): K, P, p, G, T, A, B..."),
    ] = None,
    latex: Annotated[
        Path | None,
        typer.Option("--latex", help="Write K, P, G, T as LaTeX bmatrix blocks ('-': stdout)."),
    ] = None,
    digits: Annotated[int, typer.Option(help="Significant digits in LaTeX.")] = 4,
    quiet: QuietOpt = False,
) -> None:
    """Export a certificate's numbers to MATLAB or LaTeX, after verifying it (float).

    Exit 0 exported, 1 the certificate is rejected (nothing written), 2 bad input.
    """
    with guarded():
        from lmisafe.checking.certificate import Certificate, atomic_write_text, check_output_dir
        from lmisafe.checking.export import (
            rounded_certificate,
            to_latex,
            verified_digits,
            write_mat,
        )
        from lmisafe.checking.verify import verify_certificate

        if mat is None and latex is None:
            raise InputError(
                "",
                source="export",
                field="--mat/--latex",
                expected="at least one",
                found="neither",
            )
        if not 1 <= digits <= 17:
            raise InputError(
                "", source="export", field="--digits", expected="1 to 17", found=str(digits)
            )
        for target, option in ((mat, "--mat"), (latex, "--latex")):
            if target is not None and str(target) != "-":
                check_output_dir(target, option)
        targets = [Path(t).resolve() for t in (mat, latex) if t is not None and str(t) != "-"]
        if Path(cert).resolve() in targets or len(set(targets)) < len(targets):
            raise InputError(
                "",
                source="export",
                field="--mat/--latex",
                expected="output files other than the certificate and each other",
                found=", ".join(str(t) for t in targets),
            )
        c = Certificate.read(cert)
        if c.kind == "infeasibility":
            raise InputError(
                "",
                source=str(cert),
                field="kind",
                expected="a barrier certificate (an infeasibility certificate has no design "
                "to export)",
                found="infeasibility",
            )
        report = verify_certificate(c)
        if not report.valid:
            err.print(f"{cert}: {report.message}; nothing exported")
            raise typer.Exit(report.return_code)
        if mat is not None:
            write_mat(c.document, str(mat))
            if not quiet:
                err.print(f"MATLAB variables written to {mat}")
        if latex is not None:
            # the numbers printed are the numbers verified: round, re-verify, and use more
            # digits (saying so) when the rounded ones are not certified (issue 31)
            used, rounded, rrep = verified_digits(c.document, digits, verify_certificate)
            if rounded is None:
                err.print(
                    f"{cert}: no rounding of its numbers to {digits}..17 digits verifies "
                    f"({rrep.message if rrep is not None else 'no report'}); nothing exported"
                )
                raise typer.Exit(Status.REJECTED.exit_code)
            if used != digits and not quiet:
                first = verify_certificate(rounded_certificate(c.document, digits))
                bad = "; ".join(r.describe() for r in first.failures[:2])
                err.print(
                    f"the numbers rounded to {digits} significant digits are not certified; "
                    f"LaTeX uses {used} digits, the fewest whose rounded certificate verifies"
                    + (f" ({bad})" if bad else "")
                )
            text = to_latex(rounded, used)
            if str(latex) == "-":
                sys.stdout.write(text)
            else:
                atomic_write_text(latex, text)
                if not quiet:
                    err.print(f"LaTeX written to {latex}")


@app.command()
def discretize(
    file: Annotated[Path, typer.Argument(help="Continuous-time problem YAML file.")],
    step: Annotated[float, typer.Option("--step", help="Sampling period T > 0 (ZOH).")],
    out: Annotated[Path, typer.Option("--out", "-o", help="Discrete problem file to write.")],
    refine: Annotated[
        int, typer.Option(help="Vertices: the ZOH at the simplex lattice of this order (1: none).")
    ] = 1,
    samples: Annotated[int, typer.Option(help="Random α at which the hull gap is measured.")] = 200,
    seed: Annotated[int, typer.Option(help="Seed of the sampled α.")] = 0,
    sets: Annotated[
        list[str] | None, typer.Option("--set", help="Override a field of FILE: PATH=VALUE.")
    ] = None,
    json_out: JsonOpt = False,
    quiet: QuietOpt = False,
) -> None:
    """Discretize a continuous problem by zero-order hold per vertex and measure how far the
    ZOH of the polytope is from the hull of the ZOH'd vertices (lmisafe.model.discretize).

    Exit 0 written, 2 bad input.
    """
    with guarded(json_out):
        from lmisafe.checking.certificate import atomic_write_text, check_output_dir
        from lmisafe.methods.loading import load_problem
        from lmisafe.model.discretize import discretize as run_discretize
        from lmisafe.model.discretize import problem_yaml

        check_output_dir(out)
        problem = load_problem(file, list(sets or []))
        data, rep = run_discretize(problem, step, refine=refine, samples=samples, seed=seed)
        atomic_write_text(out, problem_yaml(data, rep))
        if json_out:
            emit_json({"status": "written", "out": str(out), **rep.to_dict()})
        elif not quiet:
            for line in rep.lines():
                err.print(escape(line))
            err.print(f"discrete problem written to {escape(str(out))}")


@app.command()
def examples(
    names: Annotated[
        list[str] | None,
        typer.Argument(help="Examples to copy (default: all), e.g. example2 studies/conservatism."),
    ] = None,
    copy: Annotated[
        Path | None,
        typer.Option("--copy", "-c", help="Copy the examples into this directory (created)."),
    ] = None,
    force: Annotated[bool, typer.Option(help="Overwrite files that exist in --copy.")] = False,
    json_out: JsonOpt = False,
    quiet: QuietOpt = False,
) -> None:
    """List the example problems shipped with lmisafe, or copy them (--copy DIR) to start from.

    Exit 0 listed or copied, 2 bad input (an unknown name, a file that exists).
    """
    with guarded(json_out):
        from lmisafe.model.bundled import bundled_examples, copy_examples

        if copy is None:
            if names:
                raise InputError(
                    "",
                    source="examples",
                    field="NAME",
                    expected="--copy DIR with names",
                    found=" ".join(names),
                )
            found = bundled_examples()
            if json_out:
                emit_json({"status": "listed", "examples": [e.to_dict() for e in found]})
                return
            from rich.table import Table

            table = Table("name", "kind", "what", box=None, pad_edge=False)
            for e in found:
                table.add_row(e.name, e.kind, escape(e.summary))
            out_console().print(table)
            if not quiet:
                err.print("copy with: lmisafe examples --copy DIR [NAME...]")
            return
        files = copy_examples(copy, list(names or []), force=force)
        if json_out:
            emit_json({"status": "copied", "files": [str(f) for f in files]})
        elif not quiet:
            for f in files:
                err.print(f"wrote {escape(str(f))}")


@app.command("import")
def import_(
    mat: Annotated[
        Path,
        typer.Option(
            "--mat",
            help="MATLAB .mat file: A(:,:,i), B(:,:,i), h [, H, S, s, the sets' boxes and "
            "faces, u_max, states_names, inputs_names, time_kind, time_step, method, "
            "formulation, C, Ac..Dc, Ec] (what export --mat writes).",
        ),
    ],
    out: Annotated[Path, typer.Option("--out", "-o", help="Problem YAML file to write.")],
    name: Annotated[
        str | None, typer.Option(help="The problem's name (default: the file's stem).")
    ] = None,
    gain: Annotated[
        bool,
        typer.Option(
            "--gain",
            help="Read the gains as given (K as controller.K, Ec as anti_windup.Ec): the "
            "problem analyses them (problem P1).",
        ),
    ] = False,
    quiet: QuietOpt = False,
) -> None:
    """Import a problem from a MATLAB .mat file (the inverse of export --mat;
    lmisafe.model.matfile).

    Exit 0 written, 2 bad input.
    """
    with guarded():
        from lmisafe.checking.certificate import atomic_write_text, check_output_dir
        from lmisafe.model.loading import problem_text
        from lmisafe.model.matfile import read_mat_problem

        check_output_dir(out)
        if Path(out).resolve() == Path(mat).resolve():
            raise InputError(
                "",
                source="import",
                field="--out",
                expected="a file other than --mat",
                found=str(out),
            )
        data = read_mat_problem(mat, name=name, gain=gain)
        atomic_write_text(
            out, problem_text(data, [f"imported from {Path(mat).name} by lmisafe import --mat"])
        )
        if not quiet:
            err.print(f"problem written to {escape(str(out))}")


@app.command()
def study(
    file: Annotated[Path, typer.Argument(help="YAML study file (README: Studies).")],
    scheduler: Annotated[
        str | None,
        typer.Option(help="An existing Dask scheduler, tcp://HOST:PORT (default: a local one)."),
    ] = None,
    workers: Annotated[
        int | None,
        typer.Option(
            help="Worker processes of the local cluster (default: one per core; 0: no Dask, "
            "one process)."
        ),
    ] = None,
    out: Annotated[
        Path | None,
        typer.Option("--out", "-o", help="Results directory (default: NAME-study)."),
    ] = None,
    resume: Annotated[
        bool, typer.Option(help="Keep the results already in --out; run only the rest.", metavar="")
    ] = False,
    figures: Annotated[bool, typer.Option(help="Draw the summary's figures.", metavar="")] = True,
    json_out: JsonOpt = False,
    quiet: QuietOpt = False,
) -> None:
    """Run a study (problems x grid x methods) on Dask, with verified certificates."""
    with guarded(json_out):
        from lmisafe.cli.study_cmd import run_study_command

        code = run_study_command(
            file, scheduler, workers, out, resume, figures, json_out, quiet, err, out_console()
        )
        raise typer.Exit(code)


def unwrap_help(text: str) -> str:
    """A docstring as help text: paragraphs (blank-line separated) with their single line
    breaks joined, so that the terminal, not the source file, decides where lines break."""
    import inspect

    paragraphs = inspect.cleandoc(text).split("\n\n")
    return "\n\n".join(" ".join(line.strip() for line in p.splitlines()) for p in paragraphs)


def _unwrap_commands() -> None:
    for info in app.registered_commands:
        doc = info.help or (info.callback.__doc__ if info.callback else None)
        if doc:
            info.help = unwrap_help(doc)


def _usage_errors() -> tuple[type[Exception], ...]:
    """Click's UsageError, as the installed Typer raises it (recent Typer vendors click as
    ``typer._click``; older ones use click itself)."""
    import importlib

    found: list[type[Exception]] = []
    for name in ("typer._click.exceptions", "click.exceptions"):
        try:
            found.append(importlib.import_module(name).UsageError)
        except (ImportError, AttributeError):
            continue
    return tuple(found)


def main(argv: list[str] | None = None) -> None:
    """Console-script entry point.  With ``--json`` among the arguments, a usage error
    (unknown option, missing argument) still leaves one JSON object on stdout."""
    args = list(sys.argv[1:] if argv is None else argv)
    if "--json" not in args:
        app(args=args, prog_name="lmisafe")
        return
    try:
        code = app(args=args, prog_name="lmisafe", standalone_mode=False)
    except _usage_errors() as e:
        e.show()  # type: ignore[attr-defined]
        emit_json(
            {
                "status": Status.BAD_INPUT,
                "exit_code": Status.BAD_INPUT.exit_code,
                "message": e.format_message(),  # type: ignore[attr-defined]
            }
        )
        sys.exit(Status.BAD_INPUT.exit_code)
    except typer.Abort:
        sys.exit(INTERRUPTED)
    sys.exit(code if isinstance(code, int) else 0)


_unwrap_commands()  # after every command is registered (new commands go above this line)
