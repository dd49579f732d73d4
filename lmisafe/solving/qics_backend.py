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

Structured cones (issue 21): QICS forms its Schur complement from each cone's
``nt_congr`` = ``[<A_i, W^-1 A_j W^-1>]`` with dense congruences.  A PSD cone whose LMI has
checked congruence terms (as for ipm, :mod:`lmisafe.solving.congruence`) is a subclass of
QICS's own cone that answers ``nt_congr`` from the terms instead -- the first such cone for
all of them at once, batched over the vertices, divided as QICS rescales its model (columns
by ``c_scale``, each cone by its ``h_scale``); everything else is QICS's.  It relies on QICS
1.1's cone internals (``nt_aux``, ``W_inv``), so other versions get QICS's own cones.  Same
iterates (tests/test_qics.py); 32 x 16 x 2: 16.3 s -> 9.0 s per solve.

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
    from lmisafe.model.loading import solver_installed

    return solver_installed("qics")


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


def _linear_part(rows: Any, n: int) -> Any:
    """x -> the n x n matrix of a PSD cone's rows applied to x."""
    from lmisafe.solving.ipm import smat

    return lambda x: smat(rows @ x, n)


class _Shared:
    """The structured PSD cones of one QICS model and their batched Schur complement: the
    first cone's ``nt_congr`` forms the blocks of all (each at its own current scaling W^-1)
    and the others then add nothing -- unless their scaling has changed since, in which case
    each forms its own block (a guard on the objects, not on QICS's call order)."""

    def __init__(self, m: int, terms: list[Any]) -> None:
        from lmisafe.solving.congruence import CongruenceSchur

        self.m = m
        self.all = CongruenceSchur(m, terms)
        self.one = [CongruenceSchur(m, [t]) for t in terms]
        self.cones: list[Any] = []
        self.used: list[Any] = []
        #: QICS's own rescaling of the model (Model._rescale, when the solver preprocesses
        #: it): columns by c_scale, each cone's rows by one h_scale; read on first use
        self.model: Any = None
        self.positions: list[int] = []
        self.colscale = np.ones(m)
        self.unscale = np.ones((m, m))
        self.conescale: list[float] = []
        self.zero = np.zeros((m, m))  # what the others add after the first formed all

    def scale_from(self, model: Any, positions: list[int]) -> None:
        self.model, self.positions = model, positions

    def _scales(self) -> None:
        if self.conescale or self.model is None:
            return
        model = self.model
        self.colscale = np.asarray(model.c_scale, dtype=float).ravel()
        self.unscale = 1.0 / np.outer(self.colscale, self.colscale)
        self.conescale = [
            float(np.asarray(model.h_scale)[model.cone_idxs[k]].ravel()[0]) for k in self.positions
        ]

    def congr(self, k: int) -> np.ndarray:
        self._scales()
        cone = self.cones[k]
        if not cone.nt_aux_updated:
            cone.nt_aux()
        if k != 0 and k < len(self.used) and self.used[k] is cone.W_inv:
            return self.zero  # formed with the others (read only: QICS adds it)
        out = np.zeros((self.m, self.m))
        if k == 0:
            for other in self.cones:
                if not other.nt_aux_updated:
                    other.nt_aux()
            self.used = [other.W_inv for other in self.cones]
            self.all.add(out, [V / s for V, s in zip(self.used, self.conescale, strict=True)])
        else:
            self.one[k].add(out, [cone.W_inv / self.conescale[k]])
        out *= self.unscale
        return out


def _structured_cone(qics: Any, n: int, shared: _Shared) -> Any:
    """A QICS PSD cone whose NT Schur block ``[<A_i, W^-1 A_j W^-1>]`` comes from congruence
    terms (:mod:`lmisafe.solving.congruence`) instead of QICS's dense congruences; QICS's own
    cone for everything else."""

    class StructuredPSD(qics.cones.PosSemidefinite):
        def __init__(self) -> None:
            super().__init__(n)
            self._k = len(shared.cones)
            shared.cones.append(self)

        def nt_congr(self, A: Any) -> np.ndarray:
            return shared.congr(self._k)

    return StructuredPSD()


#: The QICS version whose cone internals (nt_aux, nt_aux_updated, W_inv) the structured
#: cone relies on; any other version gets QICS's own cones.
QICS_STRUCTURED_VERSIONS = ("1.1.",)


def solve(
    c: np.ndarray,
    A: Any,
    b: np.ndarray,
    zero: int,
    nonneg: int,
    psd: list[int],
    opts: dict[str, Any] | None = None,
    verbose: bool = False,
    structure: list[Any] | None = None,
) -> IPMResult:
    """Solve cvxpy's compiled conic program with QICS (the module docstring).  ``structure``:
    per PSD cone, congruence terms (as for ipm), each checked against the cone's data; the
    cones they reproduce get their Schur blocks from them."""
    import qics
    import scipy.sparse as sp

    from lmisafe.solving.congruence import check_terms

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
    use = (
        structure is not None
        and not zero
        and str(getattr(qics, "__version__", "")).startswith(QICS_STRUCTURED_VERSIONS)
    )
    checked: list[Any] = []
    if use:
        assert structure is not None
        o = off
        for j, n in enumerate(psd):
            d = n * (n + 1) // 2
            terms = structure[j]
            ok = terms is not None and check_terms(terms, _linear_part(A[o : o + d], n), m)
            checked.append(terms if ok else None)
            o += d
    shared = _Shared(m, [t for t in checked if t is not None]) if any(checked) else None
    positions: list[int] = []  # the structured cones' places in the model's cone list
    for j, n in enumerate(psd):
        d = n * (n + 1) // 2
        T = svec_to_full(n)
        blocks_G.append(T @ A[off : off + d])
        blocks_h.append(T @ b[off : off + d])
        if shared is not None and checked[j] is not None:
            positions.append(len(cones))
            cones.append(_structured_cone(qics, n, shared))
        else:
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
    if shared is not None:
        shared.scale_from(model, positions)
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
