"""The benchmark suite of issue 9 (a script, not a test): prints Markdown tables.

    .venv/bin/python bench/bench_suite.py [--sections startup,breakdown,sweep,grid]
        [--rounds 7] [--grid quick|full] [--limit 30] [--out FILE]

Sections (each with the load average when it ran; medians, ratios to references measured in
the same run):

* ``startup`` -- process wall time of ``lmisafe --help``, ``lmisafe verify`` (float and
  ``--exact``), ``lmisafe design`` of Examples 1 and 2, against ``python -c "import numpy"``
  and ``python -c "import cvxpy"``, interleaved in the same rounds;
* ``breakdown`` -- one solve, in process, taken apart: build (the method's formulation),
  the cvxpy compile (``compilation_time``), the solver's own time (``solver_stats``), the
  rest of the solve call (parameter application, unpacking), extraction of the certificate
  numbers, the certificate (with ``solver_margins``), the independent check; then a re-solve
  of the same program (the sweep's path);
* ``sweep`` -- per-point cost of ``lmisafe sweep`` on Example 1 against the solver's own time
  (``bench_sweep.per_point``);
* ``grid`` -- random stabilizable systems (``_problems.rand_problem``, seed 0), n_x x N x n_u,
  Clarabel and SCS as first solver without fallback; each cell is a fresh process under a
  wall-time limit (``timeout`` when it passes; ``skipped`` when a smaller cell of the same
  solver already timed out): time of ``lmisafe.design`` to a verified certificate,
  iterations, peak memory (ru_maxrss), and whether the solver's 1e-6 margins held
  (smallest eigenvalue of each imposed LMI at the returned point, in the solver's
  coordinates, against the margin).
"""

from __future__ import annotations

import argparse
import json
import resource
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _timing import BIN, ROOT, interleaved, load_average, median, run_limited

EX1 = ROOT / "problems" / "example1.yaml"
EX2 = ROOT / "problems" / "example2.yaml"
GRIDS = {
    "quick": {
        "n": (2, 4, 8, 16),
        "N": (1, 4, 16),
        "nu": (1,),
        "solvers": ("clarabel", "ipm", "scs"),
    },
    "full": {
        "n": (2, 4, 8, 16, 32),
        "N": (1, 4, 16, 64),
        "nu": (1, 2),
        "solvers": ("clarabel", "ipm", "scs"),
    },
    # the target sizes only
    "targets": {
        "cells": (
            (32, 1, 1),
            (32, 4, 1),
            (32, 16, 1),
            (32, 16, 2),
            (16, 16, 1),
            (16, 64, 1),
            (16, 64, 2),
        ),
        "solvers": ("auto", "ipm", "clarabel"),
    },
}


def table(header: list[str], rows: list[list[Any]]) -> str:
    out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    out += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(out)


# --------------------------------------------------------------------------- start-up


def startup(rounds: int) -> str:
    py, lmi = sys.executable, str(BIN / "lmisafe")
    with tempfile.TemporaryDirectory() as tmp:
        cert = Path(tmp) / "example2.cert.json"
        r = run_limited([lmi, "design", str(EX2), "-q", "-o", str(cert)], 120)
        if r.returncode != 0:
            raise SystemExit(f"design of Example 2 failed: {r.stderr[:400]}")
        cmds = {
            'python -c "import numpy"': [py, "-c", "import numpy"],
            'python -c "import cvxpy"': [py, "-c", "import cvxpy"],
            "lmisafe --help": [lmi, "--help"],
            "lmisafe verify (float)": [lmi, "verify", str(cert), "-q"],
            "lmisafe verify --exact": [lmi, "verify", str(cert), "--exact", "-q"],
            "lmisafe design example1": [lmi, "design", str(EX1), "-q"],
            "lmisafe design example2": [lmi, "design", str(EX2), "-q"],
        }
        before = load_average()
        times = interleaved(cmds, rounds)
    med = {k: median(v) for k, v in times.items()}
    np_t, cv_t = med['python -c "import numpy"'], med['python -c "import cvxpy"']
    rows = [[k, f"{t * 1e3:.0f}", f"{t / np_t:.2f}", f"{t / cv_t:.2f}"] for k, t in med.items()]
    return (
        f"### Start-up (median of {rounds} interleaved rounds; {before} before, "
        f"{load_average()} after)\n\n"
        + table(["command", "ms", "x numpy import", "x cvxpy import"], rows)
    )


# --------------------------------------------------------------------------- breakdown


def _timed(fn: Any) -> tuple[Any, float]:
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def breakdown_case(problem: Any, repeats: int) -> dict[str, float]:
    from lmisafe.checking.verify import verify_certificate
    from lmisafe.solving.policy import _call, solve_auxiliary
    from lmisafe.studies.pipeline import _certificate, build_formulation

    keys = ("build", "compile", "solver", "solve rest", "extract", "certificate", "verify")
    acc: dict[str, list[float]] = {k: [] for k in (*keys, "re-solve", "re-solve solver")}
    from lmisafe.solving.policy import choose_solver

    solver = problem.solver.name
    if solver == "auto":
        solver = choose_solver(problem)[0]
    for _ in range(repeats):
        form, t_build = _timed(lambda: build_formulation(problem))
        att = _call(form, solver, False, False)
        t0 = time.perf_counter()
        parts = form.extract(solve_auxiliary)
        t1 = time.perf_counter()
        cert = _certificate(problem, dict(parts), att, form)
        t2 = time.perf_counter()
        rep = verify_certificate(cert)
        t_ext, t_cert, t_ver = t1 - t0, t2 - t1, time.perf_counter() - t2
        if not rep.valid:
            raise SystemExit(f"{problem.name}: certificate not valid: {rep.message}")
        ct, st = att.compile_time or 0.0, att.solve_time or 0.0
        for k, v in zip(
            keys,
            (t_build, ct, st, att.wall_time - ct - st, t_ext, t_cert, t_ver),
            strict=True,
        ):
            acc[k].append(v)
        form.set_data(problem)
        att2 = _call(form, solver, False, False)
        acc["re-solve"].append(att2.wall_time)
        acc["re-solve solver"].append(att2.solve_time or 0.0)
    return {k: median(v) for k, v in acc.items()}


def breakdown(repeats: int) -> str:
    from _problems import rand_problem

    import lmisafe

    cases = [
        ("example1", lmisafe.load_problem(EX1)),
        ("example2", lmisafe.load_problem(EX2)),
        ("rand 8/4/1", lmisafe.problem_from_dict(rand_problem(8, 4, 1))),
        ("rand 16/4/1", lmisafe.problem_from_dict(rand_problem(16, 4, 1))),
    ]
    header = [
        "case",
        "build",
        "compile",
        "solver",
        "solve rest",
        "extract",
        "certificate",
        "verify",
        "total",
        "re-solve (solver)",
    ]
    rows = []
    before = load_average()
    for name, prob in cases:
        breakdown_case(prob, 1)  # warm-up
        r = breakdown_case(prob, repeats if "rand 16" not in name else max(1, repeats // 3))
        total = sum(r[k] for k in header[1:8])
        rows.append(
            [name]
            + [f"{r[k] * 1e3:.1f}" for k in header[1:8]]
            + [f"{total * 1e3:.1f}"]
            + [f"{r['re-solve'] * 1e3:.1f} ({r['re-solve solver'] * 1e3:.1f})"]
        )
    return (
        f"### One solve broken down (ms, median of {repeats}; {before})\n\n"
        + table(header, rows)
        + "\n\n`solve rest` = the solve call's wall time minus compile and solver "
        "(parameter application, result unpacking and dual recovery); `re-solve` = the "
        "same program solved again with its data re-set (the sweep path)."
    )


# --------------------------------------------------------------------------- sweep


def sweep() -> str:
    from bench_sweep import per_point

    before = load_average()
    pp = per_point()
    budget = 2 * pp["solver_ms"] + pp["verify_ms"]
    rows = [
        ["point wall (parameter path)", f"{pp['point_wall_ms']:.2f}"],
        ["solver's own time", f"{pp['solver_ms']:.2f}"],
        ["independent check", f"{pp['verify_ms']:.2f}"],
        ["budget 2 x solver + check", f"{budget:.2f}"],
        ["ratio point / budget (target <= 1)", f"{pp['point_wall_ms'] / budget:.2f}"],
        ["rebuild per point (reference)", f"{pp['rebuild_point_ms']:.2f}"],
    ]
    return (
        f"### Sweep of Example 1, 0.05:0.95:0.01 (median over {pp['feasible'] - 1} feasible "
        f"points; {before})\n\n" + table(["per point", "ms"], rows)
    )


# --------------------------------------------------------------------------- grid


def cell(n: int, N: int, nu: int, solver: str) -> dict[str, Any]:
    """One grid cell, in this (fresh) process: JSON-able results."""
    from _problems import rand_problem

    import lmisafe

    d = rand_problem(n, N, nu)
    d["solver"] = {"name": solver, "fallback": False}
    prob = lmisafe.problem_from_dict(d)
    import cvxpy  # noqa: F401  (not timed)

    t0 = time.perf_counter()
    res = lmisafe.design(prob)
    t = time.perf_counter() - t0
    out: dict[str, Any] = {
        "status": res.status,
        "time": t,
        "iterations": [a.iterations for a in res.attempts],
        "attempts": [a.solver + ("+ybound" if a.bounded else "") for a in res.attempts],
        "solver_time": sum(a.solve_time or 0.0 for a in res.attempts),
        "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "message": res.message[:200],
    }
    if res.certificate is not None:
        sm = [m["min_eig"] for m in res.certificate.get("solver_margins", [])]
        out["margin_ratio"] = min(sm) / prob.design.margin if sm else None
        out["min_margin"] = res.report.min_margin if res.report else None
        out["solver_auto"] = res.certificate["solver"].get("auto")
    else:  # the last attempt's margins, for a point that failed the check
        out["margin_ratio"] = None
    return out


def grid(which: str, limit: float) -> str:
    g = GRIDS[which]
    rows = []
    timed_out: list[tuple[int, int, int, str]] = []
    before = load_average()
    cells = g.get("cells") or [(n, N, nu) for nu in g["nu"] for n in g["n"] for N in g["N"]]
    for solver in g.get("solvers", ("clarabel", "scs")):
        for n, N, nu in cells:
            if any(s == solver and a <= n and b <= N and c <= nu for a, b, c, s in timed_out):
                rows.append([n, N, nu, solver, "skipped", f"> {limit:g}", "", "", ""])
                continue
            cmd = [sys.executable, __file__, "--cell", str(n), str(N), str(nu), solver]
            r = run_limited(cmd, limit)
            if r.timed_out:
                timed_out.append((n, N, nu, solver))
                rows.append([n, N, nu, solver, "timeout", f"> {limit:g}", "", "", ""])
                continue
            try:
                c = json.loads(r.stdout.strip().splitlines()[-1])
            except (IndexError, json.JSONDecodeError):
                rows.append([n, N, nu, solver, "error", "", "", "", r.stderr[-120:]])
                continue
            mr = c.get("margin_ratio")
            held = "" if mr is None else ("yes" if mr >= 1 - 1e-3 else f"no ({mr:.4g}x)")
            status = c["status"] if c["status"] == "feasible" else c["status"] + " *"
            label = solver
            if solver == "auto" and c.get("attempts"):
                label = f"auto: {c['attempts'][0].split('+')[0]}"
            rows.append(
                [
                    n,
                    N,
                    nu,
                    label,
                    status,
                    f"{c['time']:.2f}",
                    "/".join(str(i) for i in c["iterations"]),
                    f"{c['peak_mb']:.0f}",
                    held,
                ]
            )
            print(" ".join(str(x) for x in rows[-1]), file=sys.stderr, flush=True)
    header = ["n_x", "N", "n_u", "solver", "status", "s to verified", "iters", "peak MB", "margins"]
    return (
        f"### Scaling grid ({which}; limit {limit:g} s per cell; {before} before, "
        f"{load_average()} after)\n\n"
        + table(header, rows)
        + "\n\n`s to verified`: wall time of `lmisafe.design` in a fresh process (cvxpy "
        "import excluded), first solver only, its Y-bounded retry included; `iters` per "
        "attempt; `*`: no verified certificate; `margins`: the smallest imposed LMI's "
        "eigenvalue at the returned point against design.margin = 1e-6 (`yes` within 0.1%)."
    )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sections", default="startup,breakdown,sweep,grid")
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--grid", choices=sorted(GRIDS), default="quick")
    ap.add_argument("--limit", type=float, default=30.0, help="seconds per grid cell")
    ap.add_argument("--out", type=Path, help="also write the tables to this file")
    ap.add_argument(
        "--cell", nargs=4, metavar=("N_X", "N", "N_U", "SOLVER"), help=argparse.SUPPRESS
    )
    args = ap.parse_args()
    if args.cell:
        n, N, nu, solver = args.cell
        print(json.dumps(cell(int(n), int(N), int(nu), solver)))
        return 0
    fns = {
        "startup": lambda: startup(args.rounds),
        "breakdown": lambda: breakdown(args.rounds),
        "sweep": sweep,
        "grid": lambda: grid(args.grid, args.limit),
    }
    parts = []
    for name in args.sections.split(","):
        part = fns[name.strip()]()
        print(part + "\n", flush=True)
        parts.append(part)
    if args.out is not None:
        args.out.write_text("\n\n".join(parts) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
