"""Exact-mode verification time: python-flint against the fractions.Fraction fallback.

Designs one random problem of n_x states and N vertices (bench/_problems.py, not timed),
then times ``verify_certificate(cert, exact=True)`` with each backend, alternating, and
prints the medians and their ratio (issue 16's target: 32 x 16 in <= 5 s).

Usage::

    .venv/bin/python bench/bench_exact.py --nx 32 --N 16 [--rounds 3]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import _problems


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--nx", type=int, default=32)
    ap.add_argument("--N", type=int, default=16)
    ap.add_argument("--rounds", type=int, default=3)
    a = ap.parse_args()
    import lmisafe

    res = lmisafe.design(lmisafe.problem_from_dict(_problems.rand_problem(a.nx, a.N, 1)))
    assert res.certificate is not None, res.message
    times: dict[str, list[float]] = {"flint": [], "fraction": []}
    for _ in range(a.rounds):
        for backend in times:
            os.environ["LMISAFE_EXACT_BACKEND"] = backend
            t0 = time.perf_counter()
            rep = lmisafe.verify_certificate(res.certificate, exact=True)
            times[backend].append(time.perf_counter() - t0)
            assert rep.valid, rep.message
    med = {k: statistics.median(v) for k, v in times.items()}
    print(f"n_x = {a.nx}, N = {a.N}: verify --exact median over {a.rounds} rounds")
    for k, v in med.items():
        print(f"  {k:8s} {v:7.2f} s")
    print(f"  ratio fraction / flint: {med['fraction'] / med['flint']:.1f}x")


if __name__ == "__main__":
    main()
