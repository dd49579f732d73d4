"""Theorem 3 (a given gain, one P_i per vertex) on a random problem: one solver, one design.

The gain is an LQR gain of the vertices' mean (scipy's Riccati solver), which makes every
vertex closed loop Hurwitz for the small uncertainty of bench/_problems.py.

    .venv/bin/python bench/bench_theorem3.py 12 16 ipm
    .venv/bin/python bench/bench_theorem3.py 12 16 clarabel
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _problems import rand_problem


def main() -> None:
    from scipy.linalg import solve_continuous_are

    import lmisafe

    n, N, solver = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
    d = rand_problem(n, N, 1, saturation=False)
    A0 = np.mean([np.array(v["A"]) for v in d["system"]["vertices"]], axis=0)
    B0 = np.mean([np.array(v["B"]) for v in d["system"]["vertices"]], axis=0)
    K = -(B0.T @ solve_continuous_are(A0, B0, np.eye(n), np.eye(1)))
    d["controller"] = {"K": K.tolist()}
    d["design"] = {"method": "theorem3"}
    d["solver"] = {"name": solver, "fallback": False}
    t = time.perf_counter()
    r = lmisafe.design(lmisafe.problem_from_dict(d))
    att = [(a.solver, a.status, a.iterations) for a in r.attempts]
    print(f"theorem3 {n}/{N}/1 {solver}: {r.status}, {time.perf_counter() - t:.2f} s, {att}")


if __name__ == "__main__":
    main()
