"""Benchmark of `lmisafe sweep` on Example 1 (a script, not a test).

    .venv/bin/python bench/bench_sweep.py [--runs 5] [--profile]

Measures, in one run (medians):

1. process level: wall time of ``lmisafe design problems/example1.yaml`` and of the 91-point
   ``lmisafe sweep ... --param initial.h --values 0.05:0.95:0.01``; target ratio <= 1.5;
2. per point (in process, after a warm-up): the wall time of a sweep point (set data,
   solve policy, certificate, independent check) against 2 x the solver's own time
   (``solver_stats.solve_time``) + the independent check (``verify_certificate``) timed
   alone; target ratio <= 1.  Also a rebuild per point (fresh program) for reference;
3. with ``--profile``: cProfile of the per-point path (top functions by cumulative time).
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _timing import ROOT, interleaved, load_average, median

EX1 = ROOT / "problems" / "example1.yaml"
LMISAFE = [sys.executable, "-m", "lmisafe"]
GRID = "0.05:0.95:0.01"


def process_level(runs: int) -> dict[str, float]:
    design = [*LMISAFE, "design", str(EX1), "--quiet"]
    sweep = [*LMISAFE, "sweep", str(EX1), "--param", "initial.h", "--values", GRID, "--quiet"]
    times = interleaved({"design": design, "sweep": sweep}, runs)  # load hits both alike
    return {"design_s": median(times["design"]), "sweep91_s": median(times["sweep"])}


def per_point() -> dict[str, float]:
    from lmisafe.checking.verify import verify_certificate
    from lmisafe.methods.loading import problem_from_dict
    from lmisafe.model.loading import read_problem_dict
    from lmisafe.model.overrides import apply_overrides
    from lmisafe.studies.design import design
    from lmisafe.studies.sweep import parse_values, sweep_grid

    data = read_problem_dict(EX1)
    values = parse_values(GRID)
    sweep_grid(data, "initial.h", values[:3])  # warm-up: imports, first compile
    res = sweep_grid(data, "initial.h", values)
    feas = [r for r in res.rows if r.status == "feasible"]
    # skip the first point of the run: it compiles the program
    walls = [r.wall_ms for r in feas[1:] if r.wall_ms is not None]
    solves = [r.solve_ms for r in feas[1:] if r.solve_ms is not None]
    ver = []
    for r in feas[1:]:
        assert r.certificate is not None
        t0 = time.perf_counter()
        verify_certificate(r.certificate)
        ver.append((time.perf_counter() - t0) * 1e3)
    rebuild = []
    for v in values[10:30]:
        p = problem_from_dict(apply_overrides(data, [f"initial.h={v!r}"]))
        t0 = time.perf_counter()
        design(p)
        rebuild.append((time.perf_counter() - t0) * 1e3)
    solved_inf = [r for r in res.rows if r.status == "infeasible" and not r.implied]
    return {
        "point_wall_ms": statistics.median(walls),
        "solver_ms": statistics.median(solves),
        "verify_ms": statistics.median(ver),
        "rebuild_point_ms": statistics.median(rebuild),
        "infeasible_solved": len(solved_inf),
        "infeasible_wall_ms": sum(r.wall_ms or 0 for r in solved_inf),
        "implied": sum(r.implied for r in res.rows),
        "feasible": len(feas),
    }


def profile() -> None:
    from lmisafe.model.loading import read_problem_dict
    from lmisafe.studies.sweep import parse_values, sweep_grid

    data = read_problem_dict(EX1)
    values = [v for v in parse_values(GRID) if v <= 0.69]
    sweep_grid(data, "initial.h", values[:3])
    pr = cProfile.Profile()
    pr.enable()
    sweep_grid(data, "initial.h", values)
    pr.disable()
    pstats.Stats(pr).sort_stats("cumulative").print_stats(30)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--profile", action="store_true")
    args = ap.parse_args()
    pp = per_point()
    budget = 2 * pp["solver_ms"] + pp["verify_ms"]
    print(f"per point (median of {pp['feasible'] - 1} feasible points, parameter path):")
    print(f"  point wall            {pp['point_wall_ms']:.2f} ms")
    print(f"  solver's own time     {pp['solver_ms']:.2f} ms")
    print(f"  independent check     {pp['verify_ms']:.2f} ms")
    print(f"  budget 2*solver+check {budget:.2f} ms -> ratio {pp['point_wall_ms'] / budget:.2f}")
    print(f"  rebuild per point     {pp['rebuild_point_ms']:.2f} ms (reference)")
    print(
        f"  infeasible: {pp['infeasible_solved']} solved ({pp['infeasible_wall_ms']:.0f} ms), "
        f"{pp['implied']} implied"
    )
    pl = process_level(args.runs)
    print(f"process level (median of {args.runs}; {load_average()}):")
    print(f"  lmisafe design        {pl['design_s']:.3f} s")
    print(
        f"  lmisafe sweep (91)    {pl['sweep91_s']:.3f} s -> ratio "
        f"{pl['sweep91_s'] / pl['design_s']:.2f} (target <= 1.5)"
    )
    if args.profile:
        profile()


if __name__ == "__main__":
    main()
