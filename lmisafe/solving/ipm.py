"""A dense primal-dual interior-point method for the LMI programs of lmisafe: :func:`solve`.

Why a solver of our own
-----------------------
Every program lmisafe builds is a linear objective over affine matrix inequalities: after
cvxpy's compile, ``min c'x  s.t.  A x + s = b,  s in K`` with ``K`` a product of a zero
cone, a nonnegative orthant and a few PSD cones of order n_x + n_u (one per vertex of (26))
or n_x.  There are few variables (m = n_x (n_x + 1) / 2 + O(n_x n_u); 594 at n_x = 32) and
many cone rows (10,595 at n_x = 32, N = 16).  Clarabel factors the whole sparse KKT system
(m + rows) at every iteration, with the PSD cones' dense scaling blocks inside it; at
n_x = 32, N = 16 that took 238 s (docs/benchmarks.md).  The classical SDP approach (SDPT3,
SeDuMi, CVXOPT) instead reduces each Newton step to the m x m *Schur complement*

    M = sum_j  A_j' (W_j^-1 (x) W_j^-1) A_j   (+ A_l' diag(z/s) A_l for the orthant),

dense and positive definite, and factored by Cholesky.  For a cone whose LMI reads as
congruence terms ``sum_s L_s X_s M_s'`` of the matrix variables (every LMI of Theorem 4 and
of the other methods: :mod:`lmisafe.methods.terms`), its block is formed from those,
``sum_st tr(X_s P_st Y_t Q_st)``, as one matrix product over the cones and term pairs
(:mod:`lmisafe.solving.congruence`): about n_x^4 N flops instead of k^2 m^2 / 2 per cone
(48 x 16 x 2: 0.12 s per iteration instead of 1.3 s).  The terms are hints, checked against
the cone's own data at two random points; any other cone's block is the Gram matrix of its
rows svec(T A_j(.) T'), with BLAS-3 products (two matrix products per chunk of columns, one
symmetric rank-k update for all such cones).  A is kept sparse for A x and A'z.

Algorithm
---------
Infeasible-start primal-dual path following with Nesterov-Todd scaling and Mehrotra's
predictor-corrector, in the notation of CVXOPT's ``conelp`` (Vandenberghe 2010):

* primal ``min c'x, A x + s = b, s >= 0``; dual ``max -b'z, A'z + c = 0, z >= 0``;
* initial point: least-squares x and z shifted into the cone interior (CVXOPT's);
* per PSD cone the NT scaling ``R`` with ``R' Z R = R^-1 S R^-T = diag(lambda)``
  (Todd, Toh and Tutuncu 1998: from the Cholesky factors of S and Z and one SVD), batched
  over the cones of one order;
* each Newton system solved through the Schur complement with the complementarity
  right-hand side kept in the scaled space (:class:`_Newton`), one step of iterative
  refinement against the operator itself, and the primal equation satisfied exactly (so
  the primal residual only shrinks, by the factor 1 - step per iteration: the returned x
  satisfies A x + s = b, s inside the cone, up to the reported primal residual);
* one step length for primal and dual, 0.99 of the distance to the boundary;
* zero-cone rows (equalities) are eliminated once, by a null-space basis;
* columns of A are scaled to unit norm and each cone block to unit norm (the cones are
  invariant under a positive scalar), undone on return.

Statuses (cvxpy's names, so the solve policy reads them like any solver's):
``optimal`` (relative residuals and relative gap below ``tol``; for a zero objective, the
first iterate with primal residual below ``tol``), ``optimal_inaccurate`` (the best iterate
with all three below ``tol_inaccurate``, when the gap is closed but the dual residual no
longer falls -- the Schur complement's conditioning limits the digits -- or at
``max_iter``), ``infeasible`` (a Farkas certificate: z >= 0 with ``-b'z / ||A'z|| >=
infeasible_radius`` in the scaled problem, evaluated in float64 on the normalized z: no
primal point lies within that distance of the origin, since z's inner product with
s = b - A x would be b'z - (A'z)'x < 0; a floating-point test, like every solver's
infeasibility verdict, not a proof), ``solver_error`` otherwise (also for equalities that
the numerically reduced system cannot meet, and for diverging iterates).  As with every
solver in lmisafe, ``optimal`` is a hint: the point goes through the independent check;
an ``infeasible`` comes with its dual iterate (:attr:`IPMResult.ray`), which the refuter
proposes to the independent Farkas check before asking Clarabel or SCS for a ray.

Tested (tests/test_ipm.py) against ``numpy.linalg.eigvalsh`` (lambda_min as an SDP),
``scipy``'s Lyapunov solver, Clarabel's optimum, the paper's Example 2; and by the
reliability campaign (``bench/campaign.py --solver ipm``: 300 problems, the same verdicts as
Clarabel on 298, no contradiction; docs/benchmarks.md).  Known weakness: badly scaled
programs (e.g. a 2x2 LMI with entries 1e-4 and 1e4) can end in ``solver_error`` where
Clarabel, with its Ruiz equilibration, succeeds -- the policy's fallback is QICS when
installed, else Clarabel.

References
----------
L. Vandenberghe, "The CVXOPT linear and quadratic cone program solvers" (2010).
M. J. Todd, K. C. Toh, R. H. Tutuncu, "On the Nesterov-Todd direction in semidefinite
programming", SIAM J. Optim. 8 (1998).  S. Mehrotra, SIAM J. Optim. 2 (1992).
K. C. Toh, M. J. Todd, R. H. Tutuncu, "SDPT3 -- a MATLAB software package for semidefinite
programming" (1999), sec. 4 (the Schur complement).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp

from lmisafe.methods.terms import Term
from lmisafe.solving.congruence import CongruenceSchur, check_terms

__all__ = ["SETTINGS", "IPMResult", "memory_bytes", "smat", "solve"]

#: Defaults of :func:`solve` (override per call with ``settings``).
SETTINGS: dict[str, Any] = {
    "max_iter": 100,
    "tol": 1e-8,  # relative primal/dual residuals and relative gap
    "tol_inaccurate": 1e-6,
    "step_fraction": 0.99,
    "infeasible_radius": 1e8,
    "refine": 1,
    "stall_window": 12,
    "max_time": None,  # seconds from the call (None: no limit); then no verdict
    "structure": True,  # use checked congruence terms for the Schur complement
}

SQRT2 = float(np.sqrt(2.0))
#: Columns per chunk in the Schur complement's products (see :meth:`_Cone.chunks`).
CHUNK = 64


def memory_bytes(m: int, psd: list[int], nonneg: int = 0) -> int:
    """Memory :func:`solve` holds when every PSD cone has congruence terms (every LMI of
    lmisafe's methods does; tests/test_congruence.py): the sparse rows (at most ~4 k
    nonzeros each, 12 bytes per nonzero in CSR), four m x m matrices (M, its Cholesky factor
    and two buffers) and, for the largest order k, three arrays of k^4 entries (the
    products over term pairs and their gathers).  A cone without terms adds its rows as a
    dense m-column block and its columns as full k x k matrices (8 m (k(k+1)/2 + k^2))."""
    rows = nonneg + sum(k * (k + 1) // 2 for k in psd)
    k = max(psd, default=1)
    return 12 * rows * 4 * k + 8 * (4 * m * m + 3 * k**4)


@dataclass
class IPMResult:
    """What :func:`solve` returns; ``x`` in the caller's variables (None without a point)."""

    status: str
    x: np.ndarray | None
    iterations: int
    solve_time: float
    obj_val: float = float("nan")
    info: dict[str, float] = field(default_factory=dict)
    #: For ``infeasible``: the dual iterate that passed the Farkas test, in the caller's rows
    #: (orthant entries, then each PSD cone's svec; None with equalities, whose multipliers
    #: the elimination does not keep) -- a proposal for the independent Farkas check.
    ray: np.ndarray | None = None


def smat(v: np.ndarray, n: int) -> np.ndarray:
    """The symmetric n x n matrix of an svec (Clarabel's and cvxpy's PSD triangle: the upper
    triangle column by column, off-diagonal entries times sqrt 2)."""
    iu = np.array([i for j in range(n) for i in range(j + 1)], dtype=np.intp)
    ju = np.array([j for j in range(n) for _ in range(j + 1)], dtype=np.intp)
    vals = np.asarray(v, dtype=float) / np.where(iu == ju, 1.0, SQRT2)
    X = np.zeros((n, n))
    X[iu, ju] = vals
    X[ju, iu] = vals
    return X


class _Cone:
    """One PSD cone of order n: its svec rows of A (sparse, n(n+1)/2 x m), for a cone without
    congruence terms the same columns as full symmetric matrices in chunks (:meth:`chunks`,
    built on first use) for the Schur products, svec indices.

    svec is Clarabel's/cvxpy's ``PSDTriangleConeT`` order: the upper triangle column by
    column, off-diagonal entries times sqrt(2), so svec(X)'svec(Y) = trace(X Y).
    """

    def __init__(self, n: int, A: sp.csr_array, b: np.ndarray) -> None:
        self.n = n
        # column-major upper triangle: (i, j) with i <= j, ordered by j, then i
        self.iu = np.array([i for j in range(n) for i in range(j + 1)], dtype=np.intp)
        self.ju = np.array([j for j in range(n) for _ in range(j + 1)], dtype=np.intp)
        self.w = np.where(self.iu == self.ju, 1.0, SQRT2)
        self.sidx = self.iu * n + self.ju  # svec entries in the row-major flattened matrix
        self.A = A
        self.b = b
        self._chunks: list[tuple[int, int, np.ndarray]] | None = None

    def chunks(self) -> list[tuple[int, int, np.ndarray]]:
        """The columns as full symmetric matrices, laid out (n, n, k) in contiguous chunks of
        CHUNK columns (for :meth:`_Scaled.schur`: a chunk's products stay in cache, which
        makes them about 1.7x faster than one product over all columns), built on first use."""
        if self._chunks is None:
            n, m = self.n, self.A.shape[1]
            vals = self.A.toarray() / self.w[:, None]
            self._chunks = []
            for a in range(0, m, CHUNK):
                b = min(m, a + CHUNK)
                F = np.zeros((n, n, b - a))
                F[self.iu, self.ju, :] = vals[:, a:b]
                F[self.ju, self.iu, :] = vals[:, a:b]
                self._chunks.append((a, b, F))
        return self._chunks

    def mat(self, v: np.ndarray) -> np.ndarray:
        X = np.zeros((self.n, self.n))
        X[self.iu, self.ju] = v / self.w
        X[self.ju, self.iu] = v / self.w
        return X

    def vec(self, X: np.ndarray) -> np.ndarray:
        return X[self.iu, self.ju] * self.w


def _min_step(lam: np.ndarray, d: np.ndarray) -> float:
    """Largest alpha with diag(lam) + alpha d >= 0 (inf if every alpha is allowed)."""
    sl = 1.0 / np.sqrt(lam)
    e = np.linalg.eigvalsh(sl[:, None] * d * sl[None, :]).min()
    return float("inf") if e >= 0 else -1.0 / e


class _Scaled:
    """The problem after eliminating equalities and scaling (see :func:`solve`); the PSD
    cones with checked congruence terms (``structure``, :mod:`lmisafe.solving.congruence`)
    get their Schur blocks from those, the others from their data."""

    def __init__(
        self,
        c: np.ndarray,
        A: sp.csr_array,
        b: np.ndarray,
        zero: int,
        nonneg: int,
        psd: list[int],
        structure: list[list[Term] | None] | None = None,
    ) -> None:
        m0 = A.shape[1]
        self.x_p = np.zeros(m0)
        self.N: np.ndarray | None = None
        self.c_const = 0.0
        self.consistent = True
        structure = structure if structure is not None and not zero else [None] * len(psd)
        if zero:  # x = x_p + N xi spans {x : A_eq x = b_eq}
            Ad = A.toarray()
            Aeq, beq = Ad[:zero], b[:zero]
            U, sv, Vt = np.linalg.svd(Aeq, full_matrices=True)
            rank = int((sv > sv.max() * 1e-12 * max(Aeq.shape)).sum()) if sv.size else 0
            self.x_p = Vt[:rank].T @ ((U[:, :rank].T @ beq) / sv[:rank])
            res = np.linalg.norm(Aeq @ self.x_p - beq)
            self.consistent = bool(res <= 1e-9 * max(1.0, float(np.linalg.norm(beq))))
            self.N = Vt[rank:].T
            b = b[zero:] - Ad[zero:] @ self.x_p
            self.c_const = float(c @ self.x_p)
            c = self.N.T @ c
            A = sp.csr_array(Ad[zero:] @ self.N)
        self.m = m = A.shape[1]
        self.colscale = np.sqrt(np.asarray(A.multiply(A).sum(axis=0)).ravel())
        self.colscale[self.colscale == 0] = 1.0
        A = sp.csr_array(A.multiply(1.0 / self.colscale[None, :]))
        c = c / self.colscale
        lp = A[:nonneg].toarray()
        rs = np.linalg.norm(lp, axis=1)
        rs[rs == 0] = 1.0
        self.lp_A = lp / rs[:, None]
        self._rs = rs
        self.lp_b = b[:nonneg] / rs
        self.cones: list[_Cone] = []
        structured: list[list[Term]] = []
        self.structured: list[int] = []  # the cones with checked terms
        self._sc: list[float] = []  # each cone's scale (its data divided by it)
        off = nonneg
        for j, k in enumerate(psd):
            r = k * (k + 1) // 2
            Aj, bj = A[off : off + r], b[off : off + r]
            sc = float(np.sqrt((Aj.data**2).sum())) or 1.0
            cone = _Cone(k, sp.csr_array(Aj / sc), bj / sc)
            self._sc.append(sc)
            terms = structure[j]
            if terms is not None and check_terms(terms, self._unscaled(cone, sc), m):
                structured.append(terms)
                self.structured.append(j)
            self.cones.append(cone)
            off += r
        self.congruence = CongruenceSchur(m, structured) if structured else None
        self.dense = [j for j in range(len(psd)) if j not in set(self.structured)]
        self.cscale = max(1.0, float(np.linalg.norm(c)))
        self.c = c / self.cscale
        self.degree = nonneg + sum(psd)
        self.bmats = [cone.mat(cone.b) for cone in self.cones]
        self.bnorm = max(
            1.0, float(np.sqrt(self.lp_b @ self.lp_b + sum(k.b @ k.b for k in self.cones)))
        )
        self.cnorm = max(1.0, float(np.linalg.norm(self.c)))
        self.rows = sum(self.cones[j].A.shape[0] for j in self.dense)
        self._G = np.empty((self.rows, m))

    def _unscaled(self, cone: _Cone, sc: float) -> Callable[[np.ndarray], np.ndarray]:
        """x -> the cone's matrix A_j x in the caller's (unscaled) variables and units."""
        return lambda x: cone.mat(cone.A @ (x * self.colscale)) * sc

    # A x and A' z, by blocks: (orthant part, [PSD matrices])
    def Aop(self, x: np.ndarray) -> tuple[np.ndarray, list[np.ndarray]]:
        return self.lp_A @ x, [cone.mat(cone.A @ x) for cone in self.cones]

    def ATop(self, zl: np.ndarray, Zs: list[np.ndarray]) -> np.ndarray:
        out = self.lp_A.T @ zl
        for cone, Z in zip(self.cones, Zs, strict=True):
            out += cone.A.T @ cone.vec(Z)
        return out

    def schur(self, d_l: np.ndarray, Ts: list[np.ndarray]) -> np.ndarray:
        """M = A_l' diag(d_l) A_l + sum_j G_j' G_j, G_j = svec(T_j A_j(.) T_j') (module doc):
        two matrix products per chunk of columns, then one symmetric product for all cones;
        the cones with congruence terms through :class:`CongruenceSchur` instead."""
        M = (self.lp_A.T * d_l) @ self.lp_A
        if self.congruence is not None:
            Mx = np.zeros_like(M)
            Vs = [Ts[j].T @ Ts[j] / self._sc[j] for j in self.structured]
            self.congruence.add(Mx, Vs)
            M += Mx / np.outer(self.colscale, self.colscale)
        off = 0
        for j in self.dense:
            cone, T = self.cones[j], Ts[j]
            n, r = cone.n, cone.A.shape[0]
            G = self._G[off : off + r]
            for a, b, F in cone.chunks():
                G1 = (T @ F.reshape(n, -1)).reshape(n, n, b - a)  # T A_p
                G2 = np.matmul(T, G1)  # (T A_p) T' (contracting the second index)
                np.multiply(G2.reshape(n * n, b - a)[cone.sidx], cone.w[:, None], out=G[:, a:b])
            off += r
        if self.dense:
            M += self._G.T @ self._G
        return M

    def ray_rows(self, z: _Vec) -> np.ndarray | None:
        """The dual z in the caller's rows (zero cone excluded): the scaled rows' duals
        divided by their row scales (orthant) and cone scales (PSD)."""
        if self.N is not None:
            return None
        parts = [z.l / self._rs] + [
            cone.vec(Z) / sc for cone, Z, sc in zip(self.cones, z.m, self._sc, strict=True)
        ]
        return np.concatenate(parts)

    def unscale(self, x: np.ndarray) -> np.ndarray:
        xi = x / self.colscale
        return self.x_p + (self.N @ xi if self.N is not None else xi)


def _chol_solve(L: np.ndarray, r: np.ndarray) -> np.ndarray:
    from scipy.linalg import solve_triangular

    y = solve_triangular(L, r, lower=True, check_finite=False)
    return solve_triangular(L.T, y, lower=False, check_finite=False)


def _cholesky(M: np.ndarray) -> np.ndarray:
    """Cholesky factor of the (numerically) positive definite M, with a tiny diagonal shift."""
    shift = 1e-14 * max(1.0, float(np.trace(M)) / M.shape[0])
    for _ in range(4):
        try:
            return np.linalg.cholesky(M + shift * np.eye(M.shape[0]))
        except np.linalg.LinAlgError:
            shift *= 1e3
    raise np.linalg.LinAlgError("Schur complement not positive definite")


def _nt_scaling(
    Ss: list[np.ndarray], Zs: list[np.ndarray]
) -> tuple[list[np.ndarray], list[np.ndarray], list[np.ndarray]]:
    """NT scaling of each PSD cone: (R, T = R^-1, lambda) with R'ZR = T S T' = diag(lambda)
    (Todd, Toh and Tutuncu: L_z'L_s = U diag(lambda) V', R = L_s V diag(lambda)^-1/2), for all
    cones of one order in one batched call."""
    Rs: list[Any] = [None] * len(Ss)
    Ts: list[Any] = [None] * len(Ss)
    lams: list[Any] = [None] * len(Ss)
    by_order: dict[int, list[int]] = {}
    for i, S in enumerate(Ss):
        by_order.setdefault(S.shape[0], []).append(i)
    for idx in by_order.values():
        Ls = np.linalg.cholesky(np.stack([Ss[i] for i in idx]))
        Lz = np.linalg.cholesky(np.stack([Zs[i] for i in idx]))
        _, d, Vt = np.linalg.svd(np.matmul(Lz.transpose(0, 2, 1), Ls))
        rd = np.sqrt(d)
        R = np.matmul(Ls, Vt.transpose(0, 2, 1)) / rd[:, None, :]
        T = rd[:, :, None] * np.matmul(Vt, np.linalg.inv(Ls))
        for k, i in enumerate(idx):
            Rs[i], Ts[i], lams[i] = R[k], T[k], d[k]
    return Rs, Ts, lams


def _sym(X: np.ndarray) -> np.ndarray:
    return (X + X.T) / 2


@dataclass
class _Vec:
    """A point of the cone (or a direction): orthant part ``l`` and one matrix per PSD cone;
    for directions also the NT-scaled parts ``sl``, ``sm`` (see :class:`_Newton`)."""

    l: np.ndarray
    m: list[np.ndarray]
    sl: np.ndarray | None = None
    sm: list[np.ndarray] | None = None

    def plus(self, step: float, d: _Vec) -> _Vec:
        return _Vec(
            self.l + step * d.l, [_sym(X + step * D) for X, D in zip(self.m, d.m, strict=True)]
        )

    def dot(self, other: _Vec) -> float:
        return float(
            self.l @ other.l + sum(np.vdot(X, Y) for X, Y in zip(self.m, other.m, strict=True))
        )


class _Newton:
    """One iteration's linear algebra: the NT scaling at (s, z), the factored Schur
    complement, and the solution of

        A'dz = -r_d,   A dx + ds = -r_p,   ds~ + dz~ = U

    with ds~ = T ds T', dz~ = R' dz R (orthant: ds / w, w dz) and U given *scaled*.  U is never
    formed unscaled: r_c = R U R' would cancel against A dx to O(lambda), and the W^-1 (.) W^-1
    of the dual update would then amplify the rounding (the dual residual stalls at ~1e-5 on
    n_x = 32, N = 16 that way)."""

    def __init__(self, P: _Scaled, s: _Vec, z: _Vec, rp: _Vec, rd: np.ndarray, refine: int) -> None:
        self.P, self.rp, self.rd, self.refine = P, rp, rd, refine
        self.lam_l, self.w_l = np.sqrt(s.l * z.l), np.sqrt(s.l / z.l)
        self.Rs, self.Ts, self.lams = _nt_scaling(s.m, z.m)
        self.L = _cholesky(P.schur(z.l / s.l, self.Ts))
        self.trp = [T @ r @ T.T for T, r in zip(self.Ts, rp.m, strict=True)]

    def _dz(
        self, u_l: np.ndarray, Us: list[np.ndarray], ad: tuple[np.ndarray, list[np.ndarray]]
    ) -> _Vec:
        szl = u_l + (ad[0] + self.rp.l) / self.w_l
        szs = [
            _sym(U + tr + T @ a @ T.T)
            for U, tr, T, a in zip(Us, self.trp, self.Ts, ad[1], strict=True)
        ]
        return _Vec(
            szl / self.w_l, [T.T @ sz @ T for T, sz in zip(self.Ts, szs, strict=True)], szl, szs
        )

    def solve(self, u_l: np.ndarray, Us: list[np.ndarray]) -> tuple[np.ndarray, _Vec, _Vec]:
        """(dx, ds, dz), ds and dz with their scaled parts."""
        P, rp, w = self.P, self.rp, self.w_l
        q_l = (u_l + rp.l / w) / w
        qs = [T.T @ (U + tr) @ T for T, U, tr in zip(self.Ts, Us, self.trp, strict=True)]
        dx = _chol_solve(self.L, -self.rd - P.ATop(q_l, qs))
        ad = P.Aop(dx)
        dz = self._dz(u_l, Us, ad)
        for _ in range(self.refine):  # against the operator itself: the dual equation
            dx = dx + _chol_solve(self.L, -self.rd - P.ATop(dz.l, dz.m))
            ad = P.Aop(dx)
            dz = self._dz(u_l, Us, ad)
        # the primal equation exactly, so the primal residual only shrinks
        dsl = -rp.l - ad[0]
        dss = [-r - a for r, a in zip(rp.m, ad[1], strict=True)]
        ds = _Vec(dsl, dss, dsl / w, [_sym(T @ d @ T.T) for T, d in zip(self.Ts, dss, strict=True)])
        return dx, ds, dz

    def max_step(self, v: _Vec, d: _Vec) -> float:
        """Largest step along d (with its scaled parts) that keeps v in the cone."""
        a = float("inf")
        neg = d.l < 0
        if neg.any():
            a = float(np.min(-v.l[neg] / d.l[neg]))
        assert d.sm is not None
        for lam, dd in zip(self.lams, d.sm, strict=True):
            a = min(a, _min_step(lam, dd))
        return a

    def corrector_rhs(
        self, sigma_mu: float, ds: _Vec, dz: _Vec
    ) -> tuple[np.ndarray, list[np.ndarray]]:
        """U of Mehrotra's combined step: lambda o U = -lambda o lambda + sigma mu e - ds~ o dz~."""
        assert ds.sl is not None and dz.sl is not None and ds.sm is not None and dz.sm is not None
        u_l = (-(self.lam_l**2) + sigma_mu - ds.sl * dz.sl) / self.lam_l
        Us = []
        for lam, a, b in zip(self.lams, ds.sm, dz.sm, strict=True):
            rhs = -(a @ b + b @ a) / 2
            rhs[np.diag_indices_from(rhs)] += sigma_mu - lam**2
            Us.append(2 * rhs / (lam[:, None] + lam[None, :]))
        return u_l, Us


def _farkas_radius(P: _Scaled, z: _Vec) -> float:
    """-b'z / ||A'z|| for the dual iterate z (inside the dual cone), computed on z divided by
    its largest entry (so neither the norm nor A'z underflows) and with A'z formed directly,
    not as r_d - c (which cancels to 0 when z is small next to c); 0 when b'z >= 0."""
    scale = max(
        [float(np.abs(z.l).max()) if z.l.size else 0.0] + [float(np.abs(Z).max()) for Z in z.m]
    )
    if not scale > 0 or not np.isfinite(scale):
        return 0.0
    zn = _Vec(z.l / scale, [Z / scale for Z in z.m])
    bz = _Vec(P.lp_b, P.bmats).dot(zn)
    if not bz < 0:
        return 0.0
    atz = float(np.linalg.norm(P.ATop(zn.l, zn.m)))
    return float("inf") if atz == 0 else -bz / atz


def _stalled(history: list[tuple[float, float]], window: int) -> bool:
    """No progress over the last ``window`` iterations (after 25): the optimality score
    max(pres, dres, relgap) fell by less than 10x and the Farkas radius grew by less than
    10x, against the best values before the window.  Ends failing runs early, so the
    policy's fallback starts sooner (at n_x = 32, N = 16 an iteration costs ~0.3 s)."""
    if len(history) < max(25, 2 * window):
        return False
    before, recent = history[:-window], history[-window:]
    best_score = min(h[0] for h in before)
    best_radius = max(h[1] for h in before)
    return min(h[0] for h in recent) > 0.1 * best_score and max(h[1] for h in recent) < 10 * max(
        best_radius, 1e-300
    )


def _into_cone(v: _Vec) -> _Vec:
    """v shifted by t e (e the cone's identity) into the interior (CVXOPT's initial point)."""
    mins = [float(v.l.min())] if v.l.size else []
    mins += [float(np.linalg.eigvalsh(V)[0]) for V in v.m]
    t = 0.0 if min(mins) > 0 else 1.0 - min(mins)
    return _Vec(v.l + t, [V + t * np.eye(V.shape[0]) for V in v.m])


def solve(
    c: np.ndarray,
    A: Any,
    b: np.ndarray,
    zero: int,
    nonneg: int,
    psd: list[int],
    settings: dict[str, Any] | None = None,
    verbose: bool = False,
    structure: list[list[Term] | None] | None = None,
) -> IPMResult:
    """Solve ``min c'x s.t. A x + s = b, s in {0}^zero x R_+^nonneg x PSD(psd[0]) x ...``.

    ``A`` may be a scipy sparse matrix or an array; rows in cvxpy's Clarabel order (zero
    cone, orthant, then each PSD cone's svec).  ``structure``: per PSD cone, congruence
    terms of its linear part (:mod:`lmisafe.solving.congruence`) or None; each is checked
    against the cone's data and used for its Schur block only if it reproduces it.  See the
    module docstring for the method and the statuses.
    """
    opts = {**SETTINGS, **(settings or {})}
    t0 = time.perf_counter()
    A = (
        sp.csr_array(A, dtype=float)
        if hasattr(A, "toarray")
        else sp.csr_array(np.array(A, dtype=float))
    )
    b = np.asarray(b, dtype=float)
    c = np.asarray(c, dtype=float)
    rows = zero + nonneg + sum(k * (k + 1) // 2 for k in psd)
    if A.shape[0] != rows or b.shape != (rows,) or c.shape != (A.shape[1],):
        raise ValueError("ipm: inconsistent problem dimensions")
    if nonneg + len(psd) == 0:
        raise ValueError("ipm: the program has no inequality (no orthant, no PSD cone)")
    # b scaled to max |b_i| <= 1, x with it (the cones are invariant under a positive
    # scalar): a right-hand side of 1e3 (h H^-1 with h = 1e-3, balanced) cost 27 iterations
    # at 32 x 16, scaled 19 (docs/benchmarks.md, session 5)
    bscale = max(1.0, float(np.abs(b).max(initial=0.0)))
    P = _Scaled(c, A, b / bscale, zero, nonneg, psd, structure if opts["structure"] else None)
    if not P.consistent or P.m == 0:
        # the equalities, as numerically reduced, have no solution or fix x: not a proof of
        # anything, so no verdict (the caller's fallback decides)
        return IPMResult("solver_error", None, 0, time.perf_counter() - t0)
    feasibility = not np.any(P.c)
    tol, tol_in = float(opts["tol"]), float(opts["tol_inaccurate"])
    bvec = _Vec(P.lp_b, P.bmats)

    def residual_p(x: np.ndarray, s: _Vec) -> _Vec:
        axl, axs = P.Aop(x)
        return _Vec(
            axl + s.l - P.lp_b, [a + S - B for a, S, B in zip(axs, s.m, P.bmats, strict=True)]
        )

    # initial point (CVXOPT's): least-squares x and z, shifted into the cone interior
    # A'A is the Schur complement at the identity scaling (the structured blocks included)
    L0 = _cholesky(P.schur(np.ones(P.lp_A.shape[0]), [np.eye(k.n) for k in P.cones]))
    x = _chol_solve(L0, P.lp_A.T @ P.lp_b + sum(k.A.T @ k.b for k in P.cones))
    axl, axs = P.Aop(x)
    s = _into_cone(_Vec(P.lp_b - axl, [B - a for B, a in zip(P.bmats, axs, strict=True)]))
    zl, zs = P.Aop(_chol_solve(L0, -P.c))
    z = _into_cone(_Vec(-zl, [-Z for Z in zs]))

    status, it, info = "solver_error", 0, {}
    best: tuple[float, np.ndarray, dict[str, float]] | None = None
    last_dres = float("inf")
    history: list[tuple[float, float]] = []
    for it in range(1, int(opts["max_iter"]) + 1):
        rp = residual_p(x, s)
        rd = P.ATop(z.l, z.m) + P.c
        gap = s.dot(z)
        pobj, dobj = float(P.c @ x), -bvec.dot(z)
        pres = float(np.sqrt(rp.dot(rp))) / P.bnorm
        dres = float(np.linalg.norm(rd)) / P.cnorm
        relgap = min(abs(pobj - dobj), gap) / max(1.0, min(abs(pobj), abs(dobj)))
        info = {"pres": pres, "dres": dres, "relgap": relgap, "pobj": pobj, "dobj": dobj}
        if verbose:
            print(
                f"ipm {it:3d}  pobj {pobj: .9e}  dobj {dobj: .9e}  pres {pres:.1e}  "
                f"dres {dres:.1e}  gap {relgap:.1e}"
            )
        if not np.isfinite(pobj) or float(np.abs(x).max(initial=0.0)) > 1e15:
            break  # diverging (an unbounded or badly scaled program): no verdict
        if (feasibility and pres <= tol) or (pres <= tol and dres <= tol and relgap <= tol):
            status = "optimal"  # (for c = 0 any strictly feasible point is optimal)
            break
        score = max(pres, dres, relgap)
        if score <= tol_in and (best is None or score < best[0]):
            best = (score, x.copy(), dict(info))
        if (best is not None and dres > tol) and (
            dres > 10 * last_dres or (pres <= tol and relgap <= tol and dres >= last_dres)
        ):
            break  # gap closed, but the dual residual no longer falls (the Schur complement
            # is too ill-conditioned for more digits): the best iterate, as inaccurate
        last_dres = dres
        radius = _farkas_radius(P, z) if dobj > 0 else 0.0
        if radius >= float(opts["infeasible_radius"]):
            status = "infeasible"  # z >= 0, b'z < 0, -b'z / |A'z| >= the radius (module doc)
            break
        history.append((score, radius))
        if _stalled(history, int(opts["stall_window"])):
            break  # neither optimality nor a Farkas certificate is getting nearer: no verdict
        limit = opts.get("max_time")
        if limit is not None and time.perf_counter() - t0 > float(limit):
            info["time_limit"] = float(limit)
            break  # the caller's time budget: no verdict (the best iterate, if any)
        try:
            nt = _Newton(P, s, z, rp, rd, int(opts["refine"]))
        except np.linalg.LinAlgError:
            break
        # predictor (affine scaling direction): U = -lambda, i.e. r_c = -s
        _, ds_a, dz_a = nt.solve(-nt.lam_l, [-np.diag(lam) for lam in nt.lams])
        ap, ad = min(1.0, nt.max_step(s, ds_a)), min(1.0, nt.max_step(z, dz_a))
        sigma = min(1.0, max(0.0, s.plus(ap, ds_a).dot(z.plus(ad, dz_a)) / gap)) ** 3
        # corrector (Mehrotra), then one step length for the primal and the dual
        dx, ds, dz = nt.solve(*nt.corrector_rhs(sigma * gap / P.degree, ds_a, dz_a))
        frac = float(opts["step_fraction"])
        step = min(1.0, frac * nt.max_step(s, ds), frac * nt.max_step(z, dz))
        if verbose:
            print(f"     step {step:.3f}  sigma {sigma:.1e}")
        if step < 1e-10:
            break
        x, s, z = x + step * dx, s.plus(step, ds), z.plus(step, dz)

    info["structured_cones"] = float(len(P.structured))
    xs = x if status == "optimal" else None
    if status not in ("optimal", "infeasible") and best is not None:
        status, xs, info = "optimal_inaccurate", best[1], best[2]
    if xs is None:
        ray = P.ray_rows(z) if status == "infeasible" else None
        return IPMResult(status, None, it, time.perf_counter() - t0, info=info, ray=ray)
    obj = (info["pobj"] * P.cscale + P.c_const) * bscale
    return IPMResult(status, P.unscale(xs) * bscale, it, time.perf_counter() - t0, obj, info)
