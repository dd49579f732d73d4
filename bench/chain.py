"""A spring chain under saturation (issue 15): n masses, 2n states, forces at both ends.

Masses m, springs k, dampers c, each uncertain in an interval (2^3 = 8 vertices), inputs
|u_j| <= 1 at the first and the last mass, S = I, I = E(I, h).  Times ``lmisafe design``
(max-trace, the given formulation) and ``verify --exact`` of its certificate, in process.

Usage::

    .venv/bin/python bench/chain.py --masses 10                    # 20 states, 8 vertices
    .venv/bin/python bench/chain.py --masses 10 --k 0.8:1.2 --c 0.05:0.15 --m 0.9:1.1
"""

from __future__ import annotations

import argparse
import itertools
import time

import numpy as np


def chain(masses: int, k: float, c: float, m: float) -> tuple[np.ndarray, np.ndarray]:
    """x = (q_1, q_1', ..., q_n, q_n'): m q_i'' = k (q_(i-1) - 2 q_i + q_(i+1)) - c q_i' + u."""
    n = 2 * masses
    A = np.zeros((n, n))
    B = np.zeros((n, 2))
    for i in range(masses):
        A[2 * i, 2 * i + 1] = 1.0
        A[2 * i + 1, 2 * i] = -(k + (k if i < masses - 1 else 0.0)) / m
        if i > 0:
            A[2 * i + 1, 2 * (i - 1)] = k / m
        if i < masses - 1:
            A[2 * i + 1, 2 * (i + 1)] = k / m
        A[2 * i + 1, 2 * i + 1] = -c / m
    B[1, 0] = 1.0 / m
    B[n - 1, 1] = 1.0 / m
    return A, B


def problem(masses: int, ks, cs, ms, h: float = 0.01) -> dict:
    verts = []
    for k, c, m in itertools.product(ks, cs, ms):
        A, B = chain(masses, k, c, m)
        verts.append({"A": A.tolist(), "B": B.tolist()})
    n = 2 * masses
    return {
        "name": f"chain{n}",
        "system": {"vertices": verts},
        "saturation": {"u_max": [1.0, 1.0]},
        "initial": {"H": np.eye(n).tolist(), "h": h},
        "safe": {"S": np.eye(n).tolist(), "s": 1.0},
        "design": {"objective": "max-trace"},
    }


def _range(text: str) -> list[float]:
    lo, _, hi = text.partition(":")
    return [float(lo), float(hi or lo)]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--masses", type=int, default=10)
    ap.add_argument("--k", default="0.95:1.05")
    ap.add_argument("--c", default="0.2:0.4")
    ap.add_argument("--m", default="0.95:1.05")
    ap.add_argument("--formulation", default="exact")
    a = ap.parse_args()
    import lmisafe

    raw = problem(a.masses, _range(a.k), _range(a.c), _range(a.m))
    raw["design"]["formulation"] = a.formulation
    prob = lmisafe.problem_from_dict(raw, source=raw["name"])
    t0 = time.perf_counter()
    res = lmisafe.design(prob)
    t1 = time.perf_counter()
    print(f"{raw['name']}: n_x = {prob.n_x}, N = {prob.N}: {res.status} in {t1 - t0:.1f} s")
    print(res.message[:300])
    if res.certificate is not None:
        rep = lmisafe.verify_certificate(res.certificate, exact=True)
        print(f"verify --exact: {rep.status} in {time.perf_counter() - t1:.1f} s")


if __name__ == "__main__":
    main()
