"""Exact-mode verification time: python-flint against the fractions.Fraction fallback.

Designs one random problem of n_x states and N vertices (bench/_problems.py, not timed),
then times ``verify_certificate(cert, exact=True)`` with each backend, alternating, and
prints the medians and their ratio (issue 16's target: 32 x 16 in <= 5 s).

``--synthetic`` skips the design (which does not finish in minutes at 64 x 64): a Theorem 4
certificate is written down directly — P = I + a small random symmetric matrix, vertices
A_i = -I + 0.1 R_i (R_i random, unit spectral norm), B_i and K small random, G = 0, T = I,
paper formulation with sigma1 = 0.9, sigma2 = 2, p = 0.5, h = 0.1, s = 1 — whose conditions
hold with margins of order 1 but whose entries are full 53-bit floats, as a solver's are
(the target 64 x 64 in <= 60 s).  ``--backends flint`` skips the slow fallback.

Usage::

    .venv/bin/python bench/bench_exact.py --nx 32 --N 16 [--rounds 3]
    .venv/bin/python bench/bench_exact.py --synthetic --nx 64 --N 64 --backends flint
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


def synthetic_certificate(n: int, N: int, nu: int = 1, seed: int = 0) -> dict:
    """A valid Theorem 4 certificate written down without a solver (module docstring)."""
    import numpy as np

    rng = np.random.default_rng(seed)
    E = rng.standard_normal((n, n))
    P = np.eye(n) + 0.05 * (E + E.T) / np.linalg.norm(E + E.T, 2)
    K = 0.05 * rng.standard_normal((nu, n)) / np.sqrt(n)
    verts = []
    for _ in range(N):
        R = rng.standard_normal((n, n))
        A = -np.eye(n) + 0.1 * R / np.linalg.norm(R, 2)
        B = 0.05 * rng.standard_normal((n, nu)) / np.sqrt(n)
        verts.append({"A": A.tolist(), "B": B.tolist()})
    eye = np.eye(n).tolist()
    problem = {
        "name": f"synthetic-{n}x{N}",
        "system": {"vertices": verts},
        "saturation": {"u_max": [1.0] * nu},
        "initial": {"H": eye, "h": 0.1},
        "safe": {"S": eye, "s": 1.0},
        "design": {"method": "theorem4", "formulation": "paper", "sigma1": 0.9},
    }
    return {
        "format": "lmisafe-certificate",
        "version": 1,
        "method": "theorem4",
        "formulation": "paper",
        "problem": problem,
        "controller": {"K": K.tolist()},
        "barrier": {"P": P.tolist(), "p": 0.5},
        "multipliers": {
            "G": np.zeros((nu, n)).tolist(),
            "T": np.eye(nu).tolist(),
            "sigma1": 0.9,
            "sigma2": 2.0,
        },
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--nx", type=int, default=32)
    ap.add_argument("--N", type=int, default=16)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--synthetic", action="store_true", help="no design (module docstring)")
    ap.add_argument("--backends", default="flint,fraction")
    a = ap.parse_args()
    import lmisafe

    if a.synthetic:
        cert = synthetic_certificate(a.nx, a.N)
    else:
        res = lmisafe.design(lmisafe.problem_from_dict(_problems.rand_problem(a.nx, a.N, 1)))
        assert res.certificate is not None, res.message
        cert = res.certificate
    assert lmisafe.verify_certificate(cert).valid  # float first: the certificate is valid
    times: dict[str, list[float]] = {b: [] for b in a.backends.split(",")}
    for _ in range(a.rounds):
        for backend in times:
            os.environ["LMISAFE_EXACT_BACKEND"] = backend
            t0 = time.perf_counter()
            rep = lmisafe.verify_certificate(cert, exact=True)
            times[backend].append(time.perf_counter() - t0)
            assert rep.valid, rep.message
    med = {k: statistics.median(v) for k, v in times.items()}
    kind = "synthetic" if a.synthetic else "designed"
    print(f"n_x = {a.nx}, N = {a.N} ({kind}): verify --exact median over {a.rounds} rounds")
    for k, v in med.items():
        print(f"  {k:8s} {v:7.2f} s")
    if "fraction" in med and "flint" in med:
        print(f"  ratio fraction / flint: {med['fraction'] / med['flint']:.1f}x")


if __name__ == "__main__":
    main()
