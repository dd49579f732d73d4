"""``hull``: the barrier is the convex hull of J ellipsoids (Hu & Lin's composite quadratic
function), with a linear gain K = L G^-1 by dilation; invariant for time-varying alpha.

B = co{E(W_k^-1, 1), k = 1..J}, J = ``design.pieces``, each W_k common to all vertices.

Variables: G (n_x x n_x, the common slack), L (n_u x n_x), Y = diag(y) > 0, per piece
W_k = W_k' (n_x x n_x), per piece and vertex J_ki (n_u x n_x); two scalars fixed per solve,
xi > 0 (the dilation) and lambda >= 0 (the hull's S-procedure multiplier; a line search,
below).  With F_i = A_i G + B_i L and D_k = sum_{l != k} (W_l - W_k), the LMIs are

* (D_ki) M_ki = [[He(F_i) - lambda D_k, B_i Y - J_ki', W_k - G' + xi F_i],
  [*, -2Y, -xi J_ki], [*, *, -xi (G + G')]] < 0, k = 1..J, i = 1..N;
* (U_kij) [[G + G' - W_k, (L - J_ki)_(j)'], [*, mu_0(j)^2]] > 0 for every input j;
* h H^-1 ⪯ W_1 (I ⊆ E(W_1^-1, 1) ⊆ B) and W_k ⪯ s S^-1, k = 1..J (every piece in S, so B,
  their convex hull, is in the convex S);
* W_k > 0, k = 2..J (W_1 > 0 follows from h H^-1 ⪯ W_1; nothing else bounds the other
  pieces below, and an indefinite W_k is no ellipsoid).

K = L G^-1.  With J = 1 the hull term vanishes (D_1 = 0): the LMIs are ``pd-dilated``'s with
one W common to all vertices, a one-ellipsoid method (Theorem 4's LMIs in the limit xi -> 0,
W = G).

Derivation
----------
*Un-dilating.*  Exactly as in :mod:`lmisafe.methods.pd_dilated` (the projection with
N = [[I, 0], [0, I], [A_cl', -G_k'^T]], A_cl = A_i + B_i K, G_ki = J_ki G^-1): M_ki < 0
implies, with Z_ki = G_ki W_k,

    [[He(A_cl W_k) - lambda D_k, B_i Y - Z_ki'], [*, -2Y]] < 0.            (H_ki)

(the extra -lambda D_k sits in the (1,1) block of Theta, which the projection keeps.)  All of
G, L, Y, W_k, lambda, xi are common to the vertices and J_ki, A_i, B_i enter affinely, so
(H_ki) and (U_kij) at the vertices give them at every alpha with Z_k(alpha) =
sum_i alpha_i Z_ki, G_k(alpha) = sum_i alpha_i G_ki.  (U_kij) gives, as in pd-dilated,
|(K - G_k(alpha))_(j) z| < mu_0(j) for every z in E(W_k^-1, 1).

*The gauge.*  V(x) = min_{gamma in the simplex} x'Q(gamma)^-1 x, Q(gamma) = sum_k gamma_k
W_k (:mod:`lmisafe.model.hull_sets`), B = {V <= 1}.  Fix x != 0 in B, a minimizer gamma*,
xi = Q(gamma*)^-1 x, and put x_k = W_k xi, so x = sum_k gamma*_k x_k.  Optimality of gamma*
(the partial derivatives of the convex map gamma -> x'Q(gamma)^-1 x are -xi'W_k xi) gives
xi'W_k xi <= V(x) for all k with equality where gamma*_k > 0; hence
x_k'W_k^-1 x_k = xi'W_k xi <= V(x) <= 1: every x_k lies in E(W_k^-1, 1), and
xi'D_k xi = sum_l (xi'W_l xi - xi'W_k xi) <= 0 whenever gamma*_k > 0.
Since V(x + t d) <= (x + t d)'Q(gamma*)^-1 (x + t d) with equality at t = 0, the upper
right Dini derivative of V at x in direction d is at most 2 xi'd (no differentiability of V
is needed; Hu & Lin show V is C^1).

*The sector condition at x.*  With psi = Kx - sat(Kx) the saturated loop (7) is
dx/dt = A_cl x - B psi at any alpha (constant or not: everything below is pointwise in
time).  Let v = sum_k gamma*_k G_k(alpha) x_k.  Then Kx - v = sum_k gamma*_k (K - G_k) x_k,
and each x_k in E(W_k^-1, 1) gives |(Kx - v)_(j)| < mu_0(j).  Lemma 1 (generalized sector
condition, applied to the vector v: for |u - v| <= mu, (u - sat u)(u - sat u - v) <= 0)
gives psi'T(psi - v) <= 0 for T = Y^-1 diagonal > 0.

*Decrease.*  Writing x = sum gamma*_k W_k xi and v = sum gamma*_k Z_k xi,
2 xi' dx/dt <= 2 xi'(A_cl x - B psi) - 2 psi'T(psi - v)
           = sum_k gamma*_k [2 xi'A_cl W_k xi - 2 xi'B psi - 2 psi'T psi + 2 psi'T Z_k xi],
and each bracket is the quadratic form of (H_ki) at (xi, -T psi) (w = -T psi, so psi = -Y w)
plus lambda xi'D_k xi.  For gamma*_k > 0 the form is < 0 (xi != 0) and lambda xi'D_k xi <= 0
(lambda >= 0).  V is convex, hence locally Lipschitz, so along a trajectory (absolutely
continuous for a measurable alpha(t)) t -> V(x(t)) is absolutely continuous, and at almost
every t its derivative is at most 2 xi'dx/dt < 0 while x(t) != 0 lies in B.  So V(x(t)) cannot
cross the level 1 upwards: **B is forward invariant for every time-varying alpha(t)**
(measurable, in the simplex), and I ⊆ E(W_1^-1, 1) ⊆ B ⊆ S.

*The gain and the multipliers.*  As in pd-dilated, the verifier never reads the solver's
L: it checks every LMI with L := K G, so the proof is about the applied ``controller.K``.
xi and lambda are part of the certificate (``multipliers.xi``, ``multipliers.lambda``).

*The scalars, a search.*  For fixed (xi, lambda) the program is convex.  The first solve is
at (XI_START, LAMBDA_START); for ``max-h`` and ``max-logdet`` the extraction then re-solves
the same program on the grid XI_GRID x LAMBDA_GRID (XI_GRID alone for J = 1) and refines the
best point by a pattern search (factors 10^(+-1/4), then 10^(+-1/8) in each scalar), keeping
the best objective whose LMIs hold at the solver's point with half the margin
(:func:`lmisafe.methods.formulation.best_on_grid`; the certificate is then verified
independently as always).  An "infeasible" of this method speaks of the first program only.

*Objectives.*  ``max-h``: maximize h in h H^-1 ⪯ W_1.  ``max-logdet``: maximize
log det W_1, the volume of the piece that contains I (the other pieces are free to help it).
The volume of a hull has no concave expression, and sum_k log det W_k is no substitute: it is
concave and symmetric in the pieces, so identical pieces (one ellipsoid) are among its
maximizers (on Example 1 the solver returns exactly those).  The report gives the exact
log det of each piece and the hull's volume estimated by sampling, labelled as an estimate.
``max-trace``: sum_k trace W_k.

Verification (no solver number trusted): xi > 0, lambda >= 0, p = 1, Y diagonal > 0, W_k
symmetric (else malformed) and > 0, (D_ki) with L = K G, (U_kij), I ⊆ E(W_1^-1, 1) as
[[W_1, h I], [h I, h H]] ⪰ 0 and E(W_k^-1, 1) ⊆ S as [[s W_k, W_k S], [S W_k, S]] ⪰ 0.  The
number of pieces is the embedded ``problem.design.pieces``.  That finite check is the whole
proof.  ``barrier.P_pieces`` = W_k^-1 is information for simulate and plot (not read).

``hull-vertex`` (registered by this module too): the pieces may depend on the vertex,
W_ki, k = 1..J, i = 1..N.  The LMIs are the same with W_ki in place of W_k at vertex i
(D_ki = sum_{l != k} (W_li - W_ki)), h H^-1 ⪯ W_1i and W_ki ⪯ s S^-1 at every vertex.  They are
affine in (A_i, B_i, W_ki, J_ki), so they hold at every alpha with W_k(alpha) = sum_i alpha_i
W_ki, and the derivation above, at a fixed alpha, gives: **for every constant alpha**,
B(alpha) = co{E(W_k(alpha)^-1, 1)} is invariant and I ⊆ E(W_1(alpha)^-1, 1) ⊆ B(alpha) ⊆ S.
The gauge now depends on alpha, so nothing is claimed for time-varying alpha(t) (as for
pd-dilated).  Certificate: ``barrier.W_pieces`` as J lists of N matrices.

References
----------
T. Hu and Z. Lin, "Composite quadratic Lyapunov functions for constrained control systems",
IEEE TAC 48(3):440-450, 2003 (the convex hull function and its invariance condition).
Lacerda & Silva, Theorem 4, Lemma 1.  Dilation: Shaked 2001; Ebihara & Hagiwara 2004 (see
:mod:`lmisafe.methods.pd_dilated`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from lmisafe.linalg import matmul as mm
from lmisafe.methods import DESIGNS, USES, Field, Method, register
from lmisafe.methods.conditions import (
    Condition,
    initial_conditions_W,
    safe_conditions_W,
    scalar,
    sym,
)
from lmisafe.methods.containment import GAIN_FIELD, SetContainment
from lmisafe.methods.pd_dilated import (
    XI_GRID,
    _is_one,
    dilated_cvx,
    dilated_lmi,
    input_region_conditions,
)
from lmisafe.methods.theorem4 import diagonal_condition

if TYPE_CHECKING:
    from lmisafe.methods.formulation import AuxSolve, Formulation
    from lmisafe.model.problem import Problem

__all__ = ["LAMBDA_GRID", "conditions", "formulate", "hull_lmi", "solver_size"]

NAME = "hull"
#: (xi, lambda) of the first solve: the smallest xi of the grid, where the dilated LMIs are
#: closest to their xi -> 0 limit (Theorem 4's LMIs for identical pieces), so that the first
#: program is feasible whenever Theorem 4 is, up to that gap (a larger xi, 0.1, is better on
#: Example 1 but infeasible on some random systems where Theorem 4 certifies).
XI_START, LAMBDA_START = float(XI_GRID[0]), 0.5
#: The search's lambda values: 5, log-spaced on [0.1, 10] (xi: pd-dilated's XI_GRID).
LAMBDA_GRID = tuple(float(x) for x in np.logspace(-1.0, 1.0, 5))
#: The pattern search's factors after the grid.
REFINE = (10.0**0.25, 10.0**0.125)

FIELDS = {
    "K": GAIN_FIELD,
    "W_pieces": Field(
        "barrier.W_pieces", ("nx", "nx"), per_piece=True, symmetric=True, units=("x", "x")
    ),
    "p": Field("barrier.p", (), units=()),
    "G_slack": Field("variables.G_slack", ("nx", "nx"), units=("x", "x")),
    "J_pieces": Field(
        "multipliers.J_pieces", ("nu", "nx"), per_piece=True, per_vertex=True, units=("u", "x")
    ),
    "Y": Field("multipliers.Y", ("nu", "nu"), units=("u", "u")),
    "xi": Field("multipliers.xi", (), units=()),
    # lambda multiplies W_l - W_k next to He(A G): units 1/time, unchanged by x = T x~
    "lam": Field("multipliers.lambda", (), units=()),
}
#: Information (not read by the verifier): the solver's L and P_k = W_k^-1.
VARIABLES = {
    "L": Field("variables.L", ("nu", "nx"), units=("u", "x")),
    "P_pieces": Field("barrier.P_pieces", ("nx", "nx"), per_piece=True, units=("x*", "x*")),
}
#: hull-vertex: the pieces (and their inverses) per piece and vertex.
FIELDS_VERTEX = {
    **FIELDS,
    "W_pieces": Field(
        "barrier.W_pieces",
        ("nx", "nx"),
        per_piece=True,
        per_vertex=True,
        symmetric=True,
        units=("x", "x"),
    ),
}
VARIABLES_VERTEX = {
    **VARIABLES,
    "P_pieces": Field(
        "barrier.P_pieces", ("nx", "nx"), per_piece=True, per_vertex=True, units=("x*", "x*")
    ),
}


def hull_lmi(
    A: np.ndarray,
    B: np.ndarray,
    G: np.ndarray,
    L: np.ndarray,
    Ws: list[np.ndarray],
    k: int,
    J: np.ndarray,
    Y: np.ndarray,
    xi: Any,
    lam: Any,
) -> np.ndarray:
    """Minus M_ki (must be > 0): pd-dilated's matrix at W_k with lambda D_k added to the
    (1,1) block of its negative; exact for Fraction arrays."""
    out = dilated_lmi(A, B, G, L, Ws[k], J, Y, xi)
    if len(Ws) > 1:
        n = G.shape[0]
        D = sum(Ws[l] - Ws[k] for l in range(len(Ws)) if l != k)
        out[:n, :n] = out[:n, :n] + lam * D
    return out


def _pieces_at_vertices(Ws: Any, N: int, vertex: bool) -> list[list[Any]]:
    """W[k][i], the piece k at vertex i: the stored J x N lists (vertex-dependent pieces) or
    each common W_k repeated N times."""
    return [list(Wk) for Wk in Ws] if vertex else [[Wk] * N for Wk in Ws]


def _conditions(v: Mapping[str, Any], vertex: bool) -> list[Condition]:
    """The conditions of ``hull`` (``vertex``: of ``hull-vertex``), module docstring,
    "Verification"."""
    K, p, G = v["K"], v["p"], v["G_slack"]
    Jss, Y, xi, lam = v["J_pieces"], v["Y"], v["xi"], v["lam"]
    u = v["u_max"]
    N = len(v["A"])
    Wss = _pieces_at_vertices(v["W_pieces"], N, vertex)
    one = 1 + 0 * xi
    L = mm(K, G)  # the applied gain's L; the solver's L is never read
    out = [
        Condition("xi > 0", "D", "scalar", scalar(xi)),
        Condition("lambda >= 0", "H", "scalar", scalar(lam), strict=False),
        Condition("p = 1", "12", "scalar", scalar(one if _is_one(p) else -one)),
        diagonal_condition(Y),
        Condition("Y > 0", "9", "lmi", sym(Y)),
    ]
    # the distinct matrices: (tag, k, i) per piece, or per piece and vertex
    own = [
        (f"piece {k + 1}" + (f" vertex {i + 1}" if vertex else ""), k, i)
        for k in range(len(Wss))
        for i in (range(N) if vertex else (0,))
    ]
    for tag, k, i in own:
        out.append(Condition(f"W_k > 0 {tag}", "12", "lmi", sym(Wss[k][i])))
    for k, Js in enumerate(Jss):
        for i, (A, B, J) in enumerate(zip(v["A"], v["B"], Js, strict=True)):
            tag = f"piece {k + 1} vertex {i + 1}"
            at_i = [Wl[i] for Wl in Wss]
            M = hull_lmi(A, B, G, L, at_i, k, J, Y, xi, lam)
            out.append(Condition(f"(D) {tag}", "D", "lmi", M))
            out += input_region_conditions(G, L, Wss[k][i], J, u, tag)
    for tag, k, i in own:
        if k == 0:
            out += initial_conditions_W(v, Wss[0][i], f"I ⊆ B_1 {tag}")
    for tag, k, i in own:
        out += safe_conditions_W(v, Wss[k][i], f"B_k ⊆ S {tag}")
    return out


def conditions(v: Mapping[str, Any]) -> list[Condition]:
    """The conditions of ``hull`` (pieces common to the vertices)."""
    return _conditions(v, vertex=False)


def conditions_vertex(v: Mapping[str, Any]) -> list[Condition]:
    """The conditions of ``hull-vertex`` (a piece W_ki per piece and vertex)."""
    return _conditions(v, vertex=True)


def formulate(problem: Problem) -> Formulation:
    """``hull``: pieces common to the vertices (:func:`_formulate`)."""
    return _formulate(problem, vertex=False)


def formulate_vertex(problem: Problem) -> Formulation:
    """``hull-vertex``: a piece per piece and vertex (:func:`_formulate`)."""
    return _formulate(problem, vertex=True)


def _formulate(problem: Problem, vertex: bool) -> Formulation:
    """The hull LMIs in cvxpy at (xi, lambda) = (XI_START, LAMBDA_START) (Parameters),
    objective from ``design.objective``; max-h and max-logdet search (xi, lambda)."""
    import cvxpy as cp

    from lmisafe.methods.formulation import (
        Formulation,
        best_on_grid,
        inv_sym,
        scalar_value,
        sector_multiplier,
        sym_value,
    )

    n, nu, N, Jn = problem.n_x, problem.n_u, problem.N, problem.design.pieces
    obj = problem.design.objective
    f = Formulation(problem.method, problem)
    G = f.var("G", (n, n))
    L = f.var("L", (nu, n))
    y = f.var("y", (nu,))
    Y = cp.diag(y)
    if vertex:
        Wss = [
            [f.var(f"W{k + 1}_{i + 1}", (n, n), symmetric=True) for i in range(N)]
            for k in range(Jn)
        ]
    else:
        Wss = [[f.var(f"W{k + 1}", (n, n), symmetric=True)] * N for k in range(Jn)]
    own = [(k, i) for k in range(Jn) for i in (range(N) if vertex else (0,))]
    Jss = [[f.var(f"J{k + 1}_{i + 1}", (nu, n)) for i in range(N)] for k in range(Jn)]
    xi = f.param("xi", nonneg=True)
    lam = f.param("lambda", nonneg=True)
    xi.value, lam.value = XI_START, LAMBDA_START
    used: list[tuple[float, ...]] = [
        (XI_START, LAMBDA_START)
    ]  # the (xi, lambda) of the point the variables hold
    mu2 = f.param("mu2", (nu,), nonneg=True)
    for k, Js in enumerate(Jss):
        for i, (A, B, J) in enumerate(zip(problem.A, problem.B, Js, strict=True)):
            Wk = Wss[k][i]
            M = dilated_cvx(cp, A, B, G, L, Wk, J, Y, xi)
            if Jn > 1:
                D = sum(Wss[l][i] - Wk for l in range(Jn) if l != k)
                Z = np.zeros((n, n + nu))
                M = M - cp.bmat([[lam * D, Z], [Z.T, np.zeros((n + nu, n + nu))]])
            tag = f"piece {k + 1} vertex {i + 1}"
            f.lmi(f"(D) {tag}", -M, decrease=True)
            for j in range(nu):
                d = L[j : j + 1, :] - J[j : j + 1, :]
                mu = cp.reshape(mu2[j], (1, 1), order="F")
                f.lmi(f"(U) {tag} input {j + 1}", cp.bmat([[G + G.T - Wk, d.T], [d, mu]]))
    tags = [f"piece {k + 1}" + (f" vertex {i + 1}" if vertex else "") for k, i in own]
    for (k, i), tag in zip(own, tags, strict=True):
        if k > 0:  # nothing else bounds the other pieces below
            f.lmi(f"W_k > 0 {tag}", Wss[k][i])
    sets = SetContainment(
        f,
        problem,
        [Wss[k][i] for k, i in own],
        [(f"I ⊆ B_1 {tag}", "W_1", f"B_k ⊆ S {tag}", "W_k") for tag in tags],
        inner=[k == 0 for k, _ in own],
    )
    h_var = sets.h_var
    sector_multiplier(f, y, problem.design.y_max)
    if obj == "max-trace":
        f.objective = cp.Maximize(sum(cp.trace(Wss[k][i]) for k, i in own))
    elif obj == "max-logdet":
        f.objective = cp.Maximize(sum(cp.log_det(Wss[0][i]) for k, i in own if k == 0))
    elif h_var is not None:
        f.objective = cp.Maximize(h_var)

    def set_data(pr: Problem) -> None:
        assert pr.u_max is not None
        mu2.value = np.asarray(pr.u_max, dtype=float) ** 2
        sets.set_data(pr)

    def score() -> float:
        return scalar_value(h_var) if h_var is not None else float(f.objective.value)

    def search(pr: Problem, aux: AuxSolve | None) -> None:
        """max-h, max-logdet: the (xi, lambda) grid, then a pattern search around the best."""
        if obj not in ("max-h", "max-logdet") or aux is None:
            return
        lams = LAMBDA_GRID if Jn > 1 else (used[0][1],)
        grid = [(x, la) for x in XI_GRID for la in lams]
        used[0] = best_on_grid(f, score, (xi, lam), used[0], grid, aux, pr.solver.name)
        for r in REFINE:
            x0, l0 = used[0]
            near = [(x0 * r, l0), (x0 / r, l0)]
            if Jn > 1:
                near += [(x0, l0 * r), (x0, l0 / r)]
            used[0] = best_on_grid(f, score, (xi, lam), used[0], near, aux, pr.solver.name)

    def extract(pr: Problem, aux: AuxSolve | None) -> dict[str, Any]:
        search(pr, aux)
        Gv = np.asarray(G.value, dtype=float).reshape(n, n)
        Lv = np.asarray(L.value, dtype=float).reshape(nu, n)
        yv = np.asarray(y.value, dtype=float).reshape(-1)
        Wv: list[Any] = [
            [sym_value(W.value) for W in Wss[k][: N if vertex else 1]] for k in range(Jn)
        ]
        Pv: list[Any] = [[inv_sym(W) for W in Wk] for Wk in Wv]
        if not vertex:
            Wv, Pv = [Wk[0] for Wk in Wv], [Pk[0] for Pk in Pv]
        Jv = [[np.asarray(J.value, dtype=float).reshape(nu, n) for J in Js] for Js in Jss]
        K = np.linalg.solve(Gv.T, Lv.T).T  # K = L G^-1
        out: dict[str, Any] = {
            "controller": {"K": K},
            "barrier": {"W_pieces": Wv, "p": 1.0, "P_pieces": Pv},
            "multipliers": {
                "J_pieces": Jv,
                "Y": np.diag(yv),
                "xi": used[0][0],
                "lambda": used[0][1],
            },
            "variables": {"G_slack": Gv, "L": Lv},
        }
        return out

    return f.complete(problem, set_data, extract, sets.problem_changes)


def solver_size(problem: Problem) -> tuple[int, list[int]]:
    """(m, PSD cone orders): G, L, Y, the J W_k, the J N J_ki, h; per piece and vertex one
    cone of order 2 n_x + n_u ((D_ki)) and n_u of order n_x + 1 ((U_kij)); 2 J of order n_x
    (J + 1 containments, J - 1 for W_k > 0)."""
    n, nu, N, Jn = problem.n_x, problem.n_u, problem.N, problem.design.pieces
    m = n * n + n * nu + nu + Jn * (n * (n + 1) // 2 + N * nu * n) + 1
    return m, [2 * n + nu] * (Jn * N) + [n + 1] * (Jn * N * nu) + [n] * (2 * Jn)


def solver_size_vertex(problem: Problem) -> tuple[int, list[int]]:
    """:func:`solver_size` with J N pieces W_ki (and 2 J N cones of order n_x)."""
    n, N, Jn = problem.n_x, problem.N, problem.design.pieces
    m, cones = solver_size(problem)
    extra = (N - 1) * Jn * (n * (n + 1) // 2)
    return m + extra, cones[: -2 * Jn] + [n] * (2 * Jn * N)


def size_notes(cert: Mapping[str, Any]) -> list[str]:
    """The size of the hull: exact log det of each piece, the volume by sampling (for
    hull-vertex: of B(alpha) at every vertex, 400 directions each)."""
    from lmisafe.methods.loading import problem_from_dict
    from lmisafe.model.hull_sets import hull_volume_estimate

    raw = cert["barrier"]["W_pieces"]
    vertex = np.asarray(raw[0], dtype=float).ndim == 3
    Wss = [[np.asarray(W, dtype=float) for W in (Wk if vertex else [Wk])] for Wk in raw]
    vol_S = problem_from_dict(cert["problem"]).safe_volume()  # an ellipsoid or a polytope
    lines = []
    for k, Wk in enumerate(Wss):
        lds = ", ".join(f"{np.linalg.slogdet(W)[1]:.6g}" for W in Wk)
        lines.append(
            f"piece {k + 1}: log det W_{k + 1} = {lds}" + (" (per vertex)" if vertex else "")
        )
    samples = 400 if vertex else 2000
    for i in range(len(Wss[0])):
        est, err = hull_volume_estimate([Wk[i] for Wk in Wss], samples=samples)
        at = f" at vertex {i + 1}" if vertex else ""
        lines.append(
            f"hull volume{at} / vol(S) = {est / vol_S:.4g} ± {err / vol_S:.2g} "
            f"(an ESTIMATE by sampling {samples} directions, not certified)"
        )
    return lines


def report_notes(cert: Mapping[str, Any]) -> list[str]:
    """The hull's size (:func:`size_notes`) and the searched scalars."""
    lines = size_notes(cert)
    m = cert["multipliers"]
    lines.append(f"xi = {m['xi']:.4g}, lambda = {m['lambda']:.4g} (searched)")
    return lines


#: What every hull method declares to the registry (``hull``, ``hull-vertex``,
#: ``hull-composite``): its objectives, the exact formulation only, every set kind, the
#: saturation, J pieces and the scalar search of its multipliers.
HULL_TRAITS: dict[str, Any] = {
    "objectives": ("max-h", "max-logdet", "max-trace", "feasibility"),
    "formulations": ("exact",),
    "polyhedral_sets": True,
    "problem_requires": ("saturation",),
    "gain": DESIGNS,
    "saturation": USES,
    "default_rank": None,
    "unsaturated": "corollary5",
    "pieces": True,
    "scalar_search": True,
}

CERTIFIED = (
    "For every alpha(t) in the simplex, constant or TIME-VARYING, the saturated closed loop "
    "(7) with u = sat(Kx) leaves the convex hull B = co{E(W_k^-1, 1), k = 1..J} invariant "
    "(Hu & Lin's convex hull function decreases on it), with I ⊆ E(W_1^-1, 1) ⊆ B ⊆ S "
    "(hull LMIs checked at every piece and vertex with L = K G); every trajectory from I "
    "stays in S."
)

register(
    Method(
        NAME,
        "Convex hull of J ellipsoids (Hu & Lin), dilated LMIs (common slack G, K = L G^-1)",
        FIELDS,
        conditions,
        formulate,
        CERTIFIED,
        label="hull of ellipsoids",
        solver_size=solver_size,
        variables=VARIABLES,
        report_notes=report_notes,
        **HULL_TRAITS,
    )
)

CERTIFIED_VERTEX = (
    "For every CONSTANT alpha in the simplex, the saturated closed loop (7) with u = sat(Kx) "
    "leaves the convex hull B(alpha) = co{E(W_k(alpha)^-1, 1), k = 1..J}, W_k(alpha) = "
    "sum_i alpha_i W_ki, invariant, with I ⊆ E(W_1(alpha)^-1, 1) ⊆ B(alpha) ⊆ S (hull LMIs "
    "checked at every piece and vertex with L = K G); every trajectory from I stays in S. "
    "Nothing is claimed for time-varying alpha(t)."
)

register(
    Method(
        "hull-vertex",
        "Convex hull of J ellipsoids with vertex-dependent pieces W_ki (dilated, K = L G^-1)",
        FIELDS_VERTEX,
        conditions_vertex,
        formulate_vertex,
        CERTIFIED_VERTEX,
        label="hull, vertex pieces",
        solver_size=solver_size_vertex,
        variables=VARIABLES_VERTEX,
        report_notes=report_notes,
        alpha_varying=False,
        **HULL_TRAITS,
    )
)
