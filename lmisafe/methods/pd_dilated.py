"""``pd-dilated``: vertex-dependent barriers W_i by dilated (slack-variable) LMIs.

Theorem 4 needs one W for the whole polytope because the gain is recovered as K = R W^-1.
Dilation moves that role to a common *slack* G (not symmetric), so that the barrier matrix
can depend on the vertex: W(alpha) = sum_i alpha_i W_i, while K = L G^-1 stays linear in the
variables (Shaked 2001; Ebihara & Hagiwara 2004; de Oliveira, Bernussou & Geromel 1999).

Variables: G (n_x x n_x), L (n_u x n_x), Y = diag(y) > 0, and per vertex W_i = W_i'
(n_x x n_x), J_i (n_u x n_x); a scalar xi > 0 fixed per solve (below).  With
F_i = A_i G + B_i L, the LMIs (exact formulation only: p = 1, lossless containments) are

* (D_i)  M_i = [[He(F_i), B_i Y - J_i', W_i - G' + xi F_i], [*, -2Y, -xi J_i],
  [*, *, -xi (G + G')]] < 0, i = 1..N;
* (U_ij) [[G + G' - W_i, (L - J_i)_(j)'], [*, mu_0(j)^2]] > 0, i = 1..N, j = 1..n_u;
* h H^-1 ⪯ W_i ⪯ s S^-1, i = 1..N (I ⊆ E(W_i^-1, 1) ⊆ S).

Then K = L G^-1 and G_s(alpha) = J(alpha) G^-1, J(alpha) = sum_i alpha_i J_i.

Derivation
----------
*The dilated LMI contains Theorem 4's sector LMI.*  Write A_cl = A + B K (so F = A_cl G),
G_s = J G^-1 (so J = G_s G), all at one alpha.  M = Theta + He(U G V) with
Theta = [[0, B Y, W], [Y B', -2Y, 0], [W, 0, 0]], U = [A_cl; -G_s; -I], V = [I, 0, xi I]
(expand: He(U G V) has blocks He(F), -J', xi F - G', 0, -xi J, -xi (G + G')).  The matrix
N = [[I, 0], [0, I], [A_cl', -G_s']] has full column rank and N'U = 0, so M < 0 implies
N'MN = N'Theta N = [[He(A_cl W), B Y - W G_s'], [*, -2Y]] < 0: Theorem 4's (26) in
W-coordinates with Z = G_s W.  The congruence diag(P, T), P = W^-1, T = Y^-1, gives the
sector matrix of Theorem 4's proof, [[A_cl'P + P A_cl, P B - G_s'T], [*, -2T]] < 0.
(-xi (G + G') < 0 makes G nonsingular, so K and G_s exist.)  Conversely, with W_i = G = W
and xi -> 0 the dilated LMI reduces to (26) (its Schur complement on the (3, 3) block is
(26) plus a term of order xi), so Theorem 4's feasible set is recovered in the limit; for a
fixed xi > 0 it is not contained, which is why xi is searched.

*The LMIs at the vertices give them at every alpha.*  G, L and Y are common, so M_i and
(U_ij) are affine in (A_i, B_i, W_i, J_i): sum_i alpha_i M_i is M at alpha with W(alpha),
J(alpha), and likewise for (U_ij).  No product of two alpha-dependent matrices occurs.

*The input region.*  (G - W)' W^-1 (G - W) ⪰ 0 gives G'W^-1 G ⪰ G + G' - W, so (U_j) at
alpha implies [[G'W^-1 G, (L - J)_(j)'], [*, mu_0(j)^2]] > 0; the congruence
diag(G^-1, 1) gives [[P, c'], [c, mu_0(j)^2]] > 0 with c = (L - J)_(j) G^-1 = (K - G_s)_(j):
|(K - G_s(alpha))_(j) x| < mu_0(j) on B(alpha) = E(P(alpha), 1), P(alpha) = W(alpha)^-1,
i.e. B(alpha) ⊆ D_u(G_s(alpha)) (8) with a strict inequality (so on a slightly larger level
set too, by compactness).

*Invariance for every constant alpha.*  Lemma 1 (generalized sector condition) at
G_s(alpha) and the sector matrix above give, exactly as in Theorem 4's proof,
d/dt x'P(alpha)x < 0 on the boundary of B(alpha) for the saturated loop (7), u = sat(Kx):
B(alpha) is forward invariant.  h H^-1 ⪯ W_i ⪯ s S^-1 at the vertices gives
h H^-1 ⪯ W(alpha) ⪯ s S^-1, i.e. I ⊆ B(alpha) ⊆ S.  P(alpha) depends on alpha, so for a
time-varying alpha(t) the derivative of x'P(alpha(t))x has a term in d alpha/dt that no
condition here bounds: **nothing is claimed for time-varying alpha**.  The initial states
certified whatever (constant) alpha is are ∩_i E(W_i^-1, 1) ⊇ I.

*The gain.*  The controller applies ``controller.K``; the verifier never reads the solver's
L: it checks every LMI with L := K G (computed from the stored K and G, exactly in exact
mode, with a rigorous bound in float mode), so the proof is about the K that is applied and
no tolerance on K G = L enters.  The solver's L is kept under ``variables.L`` (information).

*xi, a line search.*  The program is convex for a fixed xi.  ``formulate`` builds it with xi a
cvxpy Parameter, set to XI_START (0.046, the best xi on Example 2; a later re-solve of the
same formulation, e.g. a sweep point, starts at the last search's best); for ``max-h`` the
extraction then re-solves the same program (the solve policy's auxiliary solver) at every xi
of XI_GRID (7 values on a log grid of [1e-3, 1]) and keeps the largest h whose LMIs hold at
the solver's point with half the margin (a numpy pre-check; the certificate is then verified
independently as always).  The xi used is stored (``multipliers.xi``) and read by the
verifier.  For the other objectives one program is solved at XI_START.  An "infeasible" of
this method speaks of the program at XI_START only.

Verification (in the variables of the certificate; no solver number trusted): xi > 0, p = 1,
Y diagonal > 0, W_i symmetric (a malformed certificate otherwise) and > 0, (D_i) per vertex
and (U_ij) per vertex and input with L = K G, and the containments h H^-1 ⪯ W_i ⪯ s S^-1 as
[[W_i, h I], [h I, h H]] ⪰ 0 and [[s W_i, W_i S], [S W_i, S]] ⪰ 0 (Schur complements on
h H > 0 and S > 0; no inverse formed).  That finite check is the whole proof.

For simulate and plot the certificate also carries ``barrier.P_vertices`` = W_i^-1 (float,
information; not read by the verifier) with ``barrier.p = 1``.  Note: they read the barrier
at alpha as sum_i alpha_i P_i, whose ellipsoid lies inside B(alpha) = E(W(alpha)^-1, 1)
(W^-1 is matrix convex), not B(alpha) itself.

References
----------
M. J. Lacerda and F. A. Silva, "Safe control design for uncertain linear systems under input
saturation using Lyapunov barrier functions", Theorem 4, Lemma 1.  U. Shaked, "Improved
LMI representations for the analysis and the design of continuous-time systems with
polytopic type uncertainty", IEEE TAC 46(4):652-656, 2001.  Y. Ebihara and T. Hagiwara,
"New dilated LMI characterizations for continuous-time multiobjective controller
synthesis", Automatica 40(11):2003-2009, 2004.  M. C. de Oliveira, J. Bernussou and
J. C. Geromel, "A new discrete-time robust stability condition", Systems & Control Letters
37(4):261-265, 1999.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from lmisafe.linalg import Bounded
from lmisafe.linalg import matmul as mm
from lmisafe.methods import DESIGNS, USES, Field, Method, register
from lmisafe.methods.claims import over_alpha
from lmisafe.methods.conditions import (
    Condition,
    is_exact,
    scalar,
    sym,
    vertex_containment_conditions,
)
from lmisafe.methods.containment import GAIN_FIELD
from lmisafe.methods.theorem4 import diagonal_condition

if TYPE_CHECKING:
    from lmisafe.methods.formulation import AuxSolve, Formulation
    from lmisafe.model.problem import Problem

__all__ = [
    "XI_GRID",
    "XI_START",
    "conditions",
    "dilated_cvx",
    "dilated_lmi",
    "formulate",
    "input_region_conditions",
    "solver_size",
]

NAME = "pd-dilated"
#: xi of the first solve (the best of XI_GRID-like values on Example 2, issue 17).
XI_START = 0.046
#: The line search of max-h: 7 values, log-spaced on [1e-3, 1].
XI_GRID = tuple(float(x) for x in np.logspace(-3.0, 0.0, 7))

FIELDS = {
    "K": GAIN_FIELD,
    "W_vertices": Field(
        "barrier.W_vertices", ("nx", "nx"), per_vertex=True, symmetric=True, units=("x", "x")
    ),
    "p": Field("barrier.p", (), units=()),
    # the dilated LMI maps by the congruence diag(T, D, T): G, L, J_i like W (x, x) / R (u, x)
    "G_slack": Field("variables.G_slack", ("nx", "nx"), units=("x", "x")),
    "J_vertices": Field("multipliers.J_vertices", ("nu", "nx"), per_vertex=True, units=("u", "x")),
    "Y": Field("multipliers.Y", ("nu", "nu"), units=("u", "u")),
    "xi": Field("multipliers.xi", (), units=()),
}
#: Information (the verifier does not read them): the solver's L, and P_i = W_i^-1 for
#: simulate and plot.
VARIABLES = {
    "L": Field("variables.L", ("nu", "nx"), units=("u", "x")),
    "P_vertices": Field("barrier.P_vertices", ("nx", "nx"), per_vertex=True, units=("x*", "x*")),
}


def dilated_lmi(
    A: np.ndarray,
    B: np.ndarray,
    G: np.ndarray,
    L: np.ndarray,
    W: np.ndarray,
    J: np.ndarray,
    Y: np.ndarray,
    xi: Any,
) -> np.ndarray:
    """Minus the dilated matrix M_i (must be > 0); exact for Fraction arrays."""
    F = mm(A, G) + mm(B, L)
    c13 = W - G.T + xi * F
    c12 = mm(B, Y) - J.T
    M = np.block(
        [[F + F.T, c12, c13], [c12.T, -2 * Y, -xi * J], [c13.T, -xi * J.T, -xi * (G + G.T)]]
    )
    return -sym(M)


def dilated_cvx(
    cp: Any, A: np.ndarray, B: np.ndarray, G: Any, L: Any, W: Any, J: Any, Y: Any, xi: Any
) -> Any:
    """The dilated matrix M_i as a cvxpy expression (must be < 0)."""
    F = A @ G + B @ L
    c13 = W - G.T + xi * F
    c12 = B @ Y - J.T
    return cp.bmat(
        [[F + F.T, c12, c13], [c12.T, -2 * Y, -xi * J], [c13.T, -xi * J.T, -xi * (G + G.T)]]
    )


def _is_one(p: Any) -> bool:
    """Whether the stored p is exactly 1 (a Bounded stored integer has no error)."""
    if isinstance(p, Bounded):
        return p.e == 0 and p.v == 1.0
    return bool(p == 1)


def conditions(v: Mapping[str, Any]) -> list[Condition]:
    """The conditions of ``pd-dilated`` (module docstring, "Verification")."""
    K, Ws, p, G, Js, Y, xi = (
        v["K"],
        v["W_vertices"],
        v["p"],
        v["G_slack"],
        v["J_vertices"],
        v["Y"],
        v["xi"],
    )
    u = v["u_max"]
    one = 1 + 0 * xi
    L = mm(K, G)  # the applied gain's L; the solver's L is never read
    out = [
        Condition("xi > 0", "D", "scalar", scalar(xi)),
        Condition("p = 1", "12", "scalar", scalar(one if _is_one(p) else -one)),
        diagonal_condition(Y),
        Condition("Y > 0", "9", "lmi", sym(Y)),
    ]
    for i, W in enumerate(Ws):
        out.append(Condition(f"W_i > 0 vertex {i + 1}", "12", "lmi", sym(W)))
    for i, (A, B, W, J) in enumerate(zip(v["A"], v["B"], Ws, Js, strict=True)):
        out.append(
            Condition(f"(D) vertex {i + 1}", "D", "lmi", dilated_lmi(A, B, G, L, W, J, Y, xi))
        )
    for i, (W, J) in enumerate(zip(Ws, Js, strict=True)):
        out += input_region_conditions(G, L, W, J, u, f"vertex {i + 1}")
    out += vertex_containment_conditions(v, Ws, one)
    return out


def input_region_conditions(
    G: np.ndarray, L: np.ndarray, W: np.ndarray, J: np.ndarray, u: Any, tag: str
) -> list[Condition]:
    """(U) at ``tag``: [[G + G' - W, (L - J)_(j)'], [*, mu_0(j)^2]] > 0 for every input j."""
    out = []
    for j in range(L.shape[0]):
        d = (L - J)[j : j + 1, :]
        M = np.block([[G + G.T - W, d.T], [d, scalar(u[j] * u[j])]])
        if is_exact(G):
            M = M.astype(object)
        out.append(Condition(f"(U) {tag} input {j + 1}", "U", "lmi", sym(M)))
    return out


def formulate(
    problem: Problem, *, xi_start: float = XI_START, xi_grid: tuple[float, ...] = XI_GRID
) -> Formulation:
    """The dilated LMIs in cvxpy at xi = ``xi_start`` (a Parameter), objective from
    ``design.objective``; the max-h extraction searches xi over ``xi_grid``."""
    import cvxpy as cp

    from lmisafe.methods.containment import VertexContainment
    from lmisafe.methods.formulation import (
        Formulation,
        best_on_grid,
        inv_sym,
        scalar_value,
        sector_multiplier,
        sym_value,
    )

    n, nu, N = problem.n_x, problem.n_u, problem.N
    obj = problem.design.objective
    from lmisafe.methods.structures import dilated_slack

    f = Formulation(problem.method, problem)
    slack = dilated_slack(f, problem)  # G and L = K G of the controller structure
    G, L = slack.G, slack.L
    y = f.var("y", (nu,))
    Y = cp.diag(y)
    Ws = [f.var(f"W{i + 1}", (n, n), symmetric=True) for i in range(N)]
    Js = [f.var(f"J{i + 1}", (nu, n)) for i in range(N)]
    xi = f.param("xi", nonneg=True)
    xi.value = xi_start
    xi_used = [xi_start]  # the xi of the point the variables hold
    mu2 = f.param("mu2", (nu,), nonneg=True)
    for i, (A, B, W, J) in enumerate(zip(problem.A, problem.B, Ws, Js, strict=True)):
        f.lmi(f"(D) vertex {i + 1}", -dilated_cvx(cp, A, B, G, L, W, J, Y, xi), decrease=True)
    for i, (W, J) in enumerate(zip(Ws, Js, strict=True)):
        for j in range(nu):
            d = L[j : j + 1, :] - J[j : j + 1, :]
            mu = cp.reshape(mu2[j], (1, 1), order="F")
            f.lmi(f"(U) vertex {i + 1} input {j + 1}", cp.bmat([[G + G.T - W, d.T], [d, mu]]))
    sets = VertexContainment(f, problem, Ws)
    h_var = sets.h_var
    sector_multiplier(f, y, problem.design.y_max)
    if obj == "max-trace":
        f.objective = cp.Maximize(sum(cp.trace(W) for W in Ws))
    elif h_var is not None:
        f.objective = cp.Maximize(h_var)

    def set_data(pr: Problem) -> None:
        assert pr.u_max is not None
        mu2.value = np.asarray(pr.u_max, dtype=float) ** 2
        sets.set_data(pr)

    def search(pr: Problem, aux: AuxSolve | None) -> None:
        """max-h: re-solve at every xi of XI_GRID, keep the largest h that holds."""
        if h_var is None or aux is None:
            return
        grid = [(x,) for x in xi_grid]
        hv = h_var

        def score() -> float:
            return scalar_value(hv)

        (xi_used[0],) = best_on_grid(f, score, (xi,), (xi_used[0],), grid, aux, pr.solver.name)

    def extract(pr: Problem, aux: AuxSolve | None) -> dict[str, Any]:
        search(pr, aux)
        Gv = np.asarray(G.value, dtype=float).reshape(n, n)
        Lv = np.asarray(L.value, dtype=float).reshape(nu, n)
        yv = np.asarray(y.value, dtype=float).reshape(-1)
        Wv = [sym_value(W.value) for W in Ws]
        Jv = [np.asarray(J.value, dtype=float).reshape(nu, n) for J in Js]
        out: dict[str, Any] = {
            "controller": slack.controller(Gv, Lv),
            "barrier": {"W_vertices": Wv, "p": 1.0, "P_vertices": [inv_sym(W) for W in Wv]},
            "multipliers": {"J_vertices": Jv, "Y": np.diag(yv), "xi": xi_used[0]},
            "variables": {"G_slack": Gv, "L": Lv},
        }
        return out

    return f.complete(problem, set_data, extract, sets.problem_changes)


def solver_size(problem: Problem) -> tuple[int, list[int]]:
    """(m, PSD cone orders): G, L, Y, the N W_i and J_i, h; per vertex one cone of order
    2 n_x + n_u ((D_i)), n_u of order n_x + 1 ((U_ij)) and two of order n_x."""
    n, nu, N = problem.n_x, problem.n_u, problem.N
    m = n * n + n * nu + nu + N * (n * (n + 1) // 2 + nu * n) + 1
    return m, [2 * n + nu] * N + [n + 1] * (N * nu) + [n] * (2 * N)


def certified(formulation: str, vertices: int) -> str:
    """``pd-dilated``'s claim: per constant alpha (:mod:`lmisafe.methods.claims`)."""
    return (
        f"For every initial state in I = E(H, h) {over_alpha(vertices, common=False)}, the "
        "saturated closed loop (7) with u = sat(Kx) leaves B(alpha) = E(W(alpha)^-1, 1), "
        "W(alpha) = sum_i alpha_i W_i, invariant and converges to the origin, with "
        "I ⊆ B(alpha) ⊆ S and B(alpha) ⊆ D_u(G_s(alpha)), G_s(alpha) = J(alpha) G^-1 (dilated "
        "LMIs checked at the vertices with L = K G); every trajectory from I stays in S."
    )


register(
    Method(
        NAME,
        "Vertex-dependent barriers W_i by dilated LMIs (common slack G, K = L G^-1)",
        FIELDS,
        conditions,
        formulate,
        certified,
        objectives=("max-h", "max-trace", "feasibility"),
        formulations=("exact",),
        polyhedral_sets=True,
        problem_requires=("saturation",),
        label="dilated, vertex W_i",
        gain=DESIGNS,
        saturation=USES,
        default_rank=None,
        solver_size=solver_size,
        variables=VARIABLES,
        unsaturated="corollary5",
        alpha_varying=False,
        scalar_search=True,
    )
)
