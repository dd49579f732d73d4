"""The one generator of random stabilizable polytopic problems with saturation (seeded).

Used by ``lmisafe study`` (a ``generate:`` entry of a study file, :mod:`lmisafe.studies.study`)
and by the benchmarks (``bench/_problems.py`` re-exports :func:`rand_problem`).

``rand_problem(n, N, nu, seed)``: a mildly unstable A_0 (largest real part of an eigenvalue
0.2), a Gaussian B_0 (generically controllable, so the system (1) is stabilizable), and N
vertices A_0 + 0.05 E_i / n, B_0 + 0.02 F_i / sqrt(n) (E_i, F_i standard Gaussian: the
uncertainty's spectral norm is about 0.1 / sqrt(n), so one gain can stabilize all vertices
at every size; with 0.05 E_i / sqrt(n), an earlier version, most problems with n >= 8 and
N >= 4 were numerically infeasible); I = E(I, h) (10) with h = 1e-3, S = E(I, 1) (11),
mu_0 = 10 per input.  Small h and generous limits keep the problems feasible, so a
benchmark measures time to a verified certificate; a study varies h and mu_0 with a grid.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["rand_problem"]


def rand_problem(
    n: int,
    N: int,
    nu: int,
    seed: int = 0,
    *,
    saturation: bool = True,
    h: float = 1e-3,
    u_max: float = 10.0,
) -> dict[str, Any]:
    """Problem ``seed`` of size (n_x = ``n``, N vertices, n_u = ``nu``) as a YAML-shaped
    mapping (for :func:`lmisafe.problem_from_dict`); the same arguments give the same problem."""
    rng = np.random.default_rng(seed)
    A0 = rng.standard_normal((n, n)) / np.sqrt(n)
    A0 -= (np.linalg.eigvals(A0).real.max() - 0.2) * np.eye(n)
    B0 = rng.standard_normal((n, nu))
    verts = []
    for _ in range(N):
        A = A0 + 0.05 * rng.standard_normal((n, n)) / n
        B = B0 + 0.02 * rng.standard_normal((n, nu)) / np.sqrt(n)
        verts.append({"A": A.tolist(), "B": B.tolist()})
    d: dict[str, Any] = {
        "name": f"rand-{n}-{N}-{nu}",
        "system": {"vertices": verts},
        "initial": {"H": np.eye(n).tolist(), "h": h},
        "safe": {"S": np.eye(n).tolist(), "s": 1.0},
    }
    if saturation:
        d["saturation"] = {"u_max": [u_max] * nu}
    return d
