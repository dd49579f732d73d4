"""Timing of problem P1 (a given K) on Example 2: Theorem 3 + OP1 and Theorem 4 with K fixed.

Not a test (never time things in tests).  Run from the repository root:

    .venv/bin/python bench/bench_analysis.py [repeats]

Prints, per case, the median wall time of ``lmisafe.design`` (solve + OP1 + independent
float check) and of the exact verification, after one warm-up run (cvxpy import, compile).
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

import lmisafe

ROOT = Path(__file__).resolve().parent.parent / "problems"
CASES = [
    ("theorem3 feasibility", "example2-theorem3.yaml", ["design.objective=feasibility"]),
    ("theorem3 max-trace", "example2-theorem3.yaml", ["design.objective=max-trace"]),
    ("theorem4-analysis max-trace", "example2-analysis.yaml", []),
]


def main(repeats: int = 5) -> None:
    for name, file, ov in CASES:
        prob = lmisafe.load_problem(ROOT / file, ov)
        lmisafe.design(prob)  # warm-up
        t_design, t_exact = [], []
        for _ in range(repeats):
            t0 = time.perf_counter()
            res = lmisafe.design(prob)
            t_design.append(time.perf_counter() - t0)
            assert res.status == "feasible", res.message
            t0 = time.perf_counter()
            assert lmisafe.verify_certificate(res.certificate, exact=True).valid
            t_exact.append(time.perf_counter() - t0)
        print(
            f"{name:30s} design {statistics.median(t_design) * 1e3:8.1f} ms   "
            f"exact verify {statistics.median(t_exact) * 1e3:7.1f} ms"
        )


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 5)
