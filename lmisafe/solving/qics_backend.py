"""QICS (Kerry He, James Saunderson, Hamza Fawzi; MIT licence) on the data cvxpy compiles
for Clarabel: ``solver.name: qics``, and ipm's fallback when QICS is installed
(``pip install 'lmisafe[large]'``; it brings numba).

cvxpy compiles ``min q'x  s.t.  A x + s = b,  s in K`` with K = zero^z x orthant^l x PSD
triangles (Clarabel's svec: the upper triangle column by column, off-diagonals times
sqrt(2)).  QICS takes ``min c'x  s.t.  b_eq - A_eq x = 0,  h - G x in K'`` with each PSD cone
as the full n x n matrix, row-major: so A_eq, b_eq are the zero-cone rows, the orthant rows
go over unchanged, and each PSD block of rows is mapped from svec to the full vector by the
sparse n^2 x n(n+1)/2 matrix T with vec(X) = T svec(X) (both (i, j) and (j, i) take
svec_k / w_k).  QICS's statuses map to cvxpy's names like every solver's: ``optimal``;
``near_optimal`` -> ``optimal_inaccurate``; ``pinfeas`` (``near_pinfeas``) -> ``infeasible``
(``infeasible_inaccurate``); ``dinfeas`` -> ``unbounded``; anything else -> ``solver_error``.
As always, a point is a hint for the independent check and an "infeasible" a hint for the
Farkas check.

References
----------
K. He, J. Saunderson, H. Fawzi, "QICS: Quantum Information Conic Solver" (2024),
https://github.com/kerry-he/qics.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from lmisafe.solving.ipm import IPMResult

__all__ = ["available", "solve", "svec_to_full"]

_STATUS = {
    "optimal": "optimal",
    "near_optimal": "optimal_inaccurate",
    "pinfeas": "infeasible",
    "near_pinfeas": "infeasible_inaccurate",
    "dinfeas": "unbounded",
    "near_dinfeas": "unbounded_inaccurate",
}


def available() -> bool:
    """Whether QICS is installed (without importing it: importing compiles with numba)."""
    import importlib.util

    return importlib.util.find_spec("qics") is not None


def svec_to_full(n: int) -> Any:
    """The sparse n^2 x n(n+1)/2 matrix T with vec(X) = T svec(X) (row-major vec; svec as
    Clarabel's PSDTriangleCone: upper triangle column by column, off-diagonals x sqrt(2))."""
    import scipy.sparse as sp

    rows, cols, vals = [], [], []
    k = 0
    for j in range(n):
        for i in range(j + 1):
            w = 1.0 if i == j else 1.0 / np.sqrt(2.0)
            rows.append(i * n + j)
            cols.append(k)
            vals.append(w)
            if i != j:
                rows.append(j * n + i)
                cols.append(k)
                vals.append(w)
            k += 1
    return sp.csr_array((vals, (rows, cols)), shape=(n * n, k))


def solve(
    c: np.ndarray,
    A: Any,
    b: np.ndarray,
    zero: int,
    nonneg: int,
    psd: list[int],
    opts: dict[str, Any] | None = None,
    verbose: bool = False,
) -> IPMResult:
    """Solve cvxpy's compiled conic program with QICS (the module docstring)."""
    import qics
    import scipy.sparse as sp

    A = sp.csr_array(A)
    b = np.asarray(b, dtype=float).ravel()
    # b is NOT scaled down as ipm scales it: QICS's stopping test is relative to 1 + |h|,
    # so with b scaled to max |b_i| = 1 its point (27 -> 21 iterations at 32 x 16) missed
    # the LMI margin by 1e-8 and failed the independent check
    m = A.shape[1]
    blocks_G = [A[zero : zero + nonneg]]
    blocks_h = [b[zero : zero + nonneg]]
    cones: list[Any] = [qics.cones.NonNegOrthant(nonneg)] if nonneg else []
    if not nonneg:
        blocks_G, blocks_h = [], []
    off = zero + nonneg
    for n in psd:
        d = n * (n + 1) // 2
        T = svec_to_full(n)
        blocks_G.append(T @ A[off : off + d])
        blocks_h.append(T @ b[off : off + d])
        cones.append(qics.cones.PosSemidefinite(n))
        off += d
    if off != A.shape[0]:
        raise ValueError("qics: the program has cones other than zero, orthant and PSD")
    G = sp.vstack(blocks_G).tocsc() if blocks_G else sp.csc_array((0, m))
    h = np.concatenate(blocks_h) if blocks_h else np.zeros(0)
    model = qics.Model(
        c=np.asarray(c, dtype=float).reshape(-1, 1),
        A=A[:zero].tocsc() if zero else None,
        b=b[:zero].reshape(-1, 1) if zero else None,
        G=G,
        h=h.reshape(-1, 1),
        cones=cones,
    )
    options = {"verbose": 2 if verbose else 0, "max_iter": 100} | dict(opts or {})
    t0 = time.perf_counter()
    info = qics.Solver(model, **options).solve()
    wall = time.perf_counter() - t0
    status = _STATUS.get(str(info["sol_status"]), "solver_error")
    has_point = status in ("optimal", "optimal_inaccurate")
    x = np.asarray(info["x_opt"], dtype=float).ravel() if has_point else None
    return IPMResult(
        status,
        x,
        int(info.get("num_iter", 0)),
        float(info.get("solve_time", wall)),
        float(info.get("p_obj", float("nan"))),
        {
            "relgap": float(info.get("opt_gap", float("nan"))),
            "pres": float(info.get("p_feas", float("nan"))),
            "dres": float(info.get("d_feas", float("nan"))),
        },
    )
