"""Throughput of `lmisafe simulate` on the bundled examples (a script, not a test).

    .venv/bin/python bench/bench_simulate.py

Designs Examples 1 and 2 (Theorem 4 + OP2), then simulates each with the CLI's defaults
(10 points on each of the boundaries of B and I, vertices and random α, t_final = 20) and prints
runs, wall time and the totals.
"""

from __future__ import annotations

import time
from pathlib import Path

import lmisafe
from lmisafe.studies.simulate import simulate
from lmisafe.studies.trajectories import closed_loop_from_certificate

ROOT = Path(__file__).resolve().parent.parent


def main() -> None:
    for name in ("example1", "example2"):
        res = lmisafe.design(lmisafe.load_problem(ROOT / "problems" / f"{name}.yaml"))
        assert res.certificate is not None, res.message
        loop = closed_loop_from_certificate(res.certificate)
        t0 = time.perf_counter()
        rep = simulate(loop, samples=10, alpha="both", t_final=20.0, seed=0)
        dt = time.perf_counter() - t0
        tot = rep.totals()
        print(
            f"{name}: {tot['runs']} runs in {dt:.2f} s ({1e3 * dt / tot['runs']:.1f} ms/run); "
            f"max x'Sx/s = {tot['max_safe_level']:.6f}, max x'Px/p = "
            f"{tot['max_barrier_level']:.12f}, max final |x| = {tot['max_final_distance']:.3g}, "
            f"saturated {100 * tot['saturation_fraction']:.2f}% of the time"
        )


if __name__ == "__main__":
    main()
