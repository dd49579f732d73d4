"""``dt-dilated``: discrete-time co-design with vertex-dependent barriers W_i and a common slack X.

The discrete-time dilation of de Oliveira, Bernussou & Geromel (1999) applied to the
discrete generalized sector condition of ``dt-theorem4`` (:mod:`lmisafe.methods.dt_theorem4`).
The slack X (not symmetric) takes the place of W in the blocks paired with the gain, so the
barrier may depend on the vertex while K = L X^-1 stays linear in the variables.  (Dilating
the last block instead would leave K'B'X bilinear.)

Variables: X (n_x x n_x), L, Z (n_u x n_x), Y = diag(y) > 0 and per vertex W_i = W_i'.
LMIs (exact formulation only: p = 1, lossless containments):

* (dt-D_i) [[X + X' - W_i, Z', (A_i X + B_i L)'], [Z, 2Y, (B_i Y)'],
  [A_i X + B_i L, B_i Y, W_i]] > 0, i = 1..N;
* (dt-U_ij) [[X + X' - W_i, (L - Z)_(j)'], [*, mu_0(j)^2]] > 0, i = 1..N, j = 1..n_u;
* h H^-1 ⪯ W_i ⪯ s S^-1, i = 1..N.

Then K = L X^-1, G = Z X^-1, T = Y^-1 and B(alpha) = E(W(alpha)^-1, 1),
W(alpha) = sum_i alpha_i W_i.  (The issue writes the LMI with psi = u - sat(u), which flips the
signs of the blocks of the second row and column: the congruence diag(I, -I, I) maps one form
to the other.)

Derivation
----------
*From the vertices to alpha.*  X, L, Z, Y are common, so (dt-D_i) and (dt-U_ij) are affine in
(A_i, B_i, W_i): their alpha-combination is the same LMI at A(alpha), B(alpha), W(alpha).

*Removing the slack.*  (X - W)' W^-1 (X - W) ⪰ 0 gives X' W^-1 X ⪰ X + X' - W, so at alpha
the (1, 1) block may be replaced by X' P(alpha) X, P(alpha) = W(alpha)^-1, keeping the LMI
positive definite.  (It also makes X nonsingular: X + X' ≻ W ≻ 0.)  The congruence
diag(X^-1, T, I) (X^-T Z' T = G'T, T 2Y T = 2T, T (B Y)' = B', (A X + B L) X^-1 = A_cl)
gives [[P, G'T, A_cl'], [T G, 2T, B'], [A_cl, B, W]] > 0 at alpha, whose Schur complement
on W is the statement (a) of ``dt-theorem4`` with P = P(alpha):

    V(x+) - V(x) - 2 psi'T (psi + G x) < 0,  V(x) = x'P(alpha)x,  x+ = A_cl x + B psi.

Likewise (dt-U_ij) at alpha gives [[P(alpha), (K - G)_(j)'], [*, mu_0(j)^2]] > 0 (congruence
diag(X^-1, 1)): B(alpha) ⊆ D_u(G), where (9) holds.  So for a constant alpha, x ∈ B(alpha)
implies V(x+) < V(x) <= 1: B(alpha) is invariant, and h H^-1 ⪯ W(alpha) ⪯ s S^-1 gives
I ⊆ B(alpha) ⊆ S.

*Never worse than dt-theorem4.*  Any point (W, R, Z, Y) of ``dt-theorem4`` gives a point of
these LMIs with W_i = X = W, L = R: X + X' - W_i = W, and (dt-D_i) is (dt-26).  So the feasible
set contains ``dt-theorem4``'s and the largest h is at least its.

*Constant alpha only.*  P(alpha) depends on alpha; with alpha(k) varying the next step's
barrier is P(alpha(k+1)) and nothing in (dt-D_i) relates the two: nothing is claimed for
time-varying alpha by ``dt-dilated``.

``dt-dilated-tv``: the pairwise form (Daafouz & Bernussou 2001), time-varying alpha
-------------------------------------------------------------------------------------
(dt-D_ij) is (dt-D_i) with W_j in place of W_i in the (3, 3) block, for every ordered pair
(i, j) (N^2 LMIs; (dt-U_ij) and the containments unchanged).  For alpha = alpha(k) and
beta = alpha(k+1), sum_ij alpha_i beta_j (dt-D_ij) is the LMI with A(alpha), B(alpha),
W(alpha) in the (1, 1) block and W(beta) in the (3, 3) block (each block is affine in its own
weights).  The slack bound and congruence above, then the Schur complement on W(beta), give

    V_beta(x+) - V_alpha(x) - 2 psi'T (psi + G x) < 0,  V_alpha(x) = x'W(alpha)^-1 x,

so x(k) ∈ B(alpha(k)) (⊆ D_u(G)) implies x(k+1) ∈ B(alpha(k+1)), for every sequence
alpha(k): with I ⊆ B(alpha) ⊆ S for all alpha, every trajectory from I stays in S.  The
i = j LMIs are ``dt-dilated``'s, and W_i = X = W gives ``dt-theorem4``'s point, so its largest
h lies between the two.

Verification (the certificate's variables; no solver number trusted): p = 1, Y diagonal > 0,
W_i symmetric and > 0, (dt-D_i) and (dt-U_ij) with L := K X computed from the stored K and X
(exactly in exact mode), and h H^-1 ⪯ W_i ⪯ s S^-1 as in ``pd-dilated``
(:func:`lmisafe.methods.conditions.vertex_containment_conditions`).  The certificate also
carries ``barrier.P_vertices`` = W_i^-1 (information, for simulate and plot; they read the
barrier at alpha as sum_i alpha_i P_i, whose ellipsoid lies inside B(alpha)).

References
----------
M. C. de Oliveira, J. Bernussou and J. C. Geromel, "A new discrete-time robust stability
condition", Systems & Control Letters 37(4):261-265, 1999.  J. Daafouz and J. Bernussou,
"Parameter dependent Lyapunov functions for discrete time systems with time varying
parametric uncertainties", Systems & Control Letters 43(5):355-359, 2001 (the pairwise
conditions).
J. M. Gomes da Silva Jr. and S. Tarbouriech, IEEE TAC 50(1):106-111, 2005 (Lemma 1).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from lmisafe.linalg import matmul as mm
from lmisafe.methods import DESIGNS, DISCRETE, USES, Field, Method, register
from lmisafe.methods.claims import over_alpha
from lmisafe.methods.conditions import (
    Condition,
    is_exact,
    scalar,
    sym,
    vertex_containment_conditions,
)
from lmisafe.methods.containment import GAIN_FIELD
from lmisafe.methods.pd_dilated import _is_one
from lmisafe.methods.theorem4 import diagonal_condition

if TYPE_CHECKING:
    from lmisafe.methods.formulation import AuxSolve, Formulation
    from lmisafe.model.problem import Problem

__all__ = [
    "conditions",
    "dilated_lmi",
    "formulate",
    "pairwise_conditions",
    "pairwise_formulate",
    "solver_size",
]

FIELDS = {
    "K": GAIN_FIELD,
    "W_vertices": Field(
        "barrier.W_vertices", ("nx", "nx"), per_vertex=True, symmetric=True, units=("x", "x")
    ),
    "p": Field("barrier.p", (), units=()),
    # congruence diag(T, D, T) of the balanced coordinates: X like W, Z like R
    "X_slack": Field("variables.X_slack", ("nx", "nx"), units=("x", "x")),
    "Z": Field("multipliers.Z", ("nu", "nx"), units=("u", "x")),
    "Y": Field("multipliers.Y", ("nu", "nu"), units=("u", "u")),
}
#: Information (not read by the verifier): the solver's L, P_i = W_i^-1, G = Z X^-1.
VARIABLES = {
    "L": Field("variables.L", ("nu", "nx"), units=("u", "x")),
    "P_vertices": Field("barrier.P_vertices", ("nx", "nx"), per_vertex=True, units=("x*", "x*")),
    "G": Field("multipliers.G", ("nu", "nx"), units=("u", "x*")),
}


def dilated_lmi(
    A: np.ndarray,
    B: np.ndarray,
    X: np.ndarray,
    L: np.ndarray,
    W: np.ndarray,
    Z: np.ndarray,
    Y: np.ndarray,
    W_next: np.ndarray | None = None,
) -> np.ndarray:
    """The matrix of (dt-D_i) (``W_next`` = W_j: of (dt-D_ij)), which must be > 0; exact
    for Fraction arrays."""
    F = mm(A, X) + mm(B, L)
    BY = mm(B, Y)
    Wn = W if W_next is None else W_next
    M = np.block([[X + X.T - W, Z.T, F.T], [Z, 2 * Y, BY.T], [F, BY, Wn]])
    return sym(M)


def _pairs(N: int, pairwise: bool) -> list[tuple[int, int, str]]:
    """(i, j, name): the (dt-D) LMIs, with W_i in the (1, 1) block and W_j in the (3, 3) one:
    i = j (constant alpha) or every ordered pair (``dt-dilated-tv``, Daafouz & Bernussou)."""
    if not pairwise:
        return [(i, i, f"vertex {i + 1}") for i in range(N)]
    return [(i, j, f"vertices {i + 1} -> {j + 1}") for i in range(N) for j in range(N)]


def conditions(v: Mapping[str, Any]) -> list[Condition]:
    """The conditions of ``dt-dilated`` (module docstring, "Verification")."""
    return _conditions(v, pairwise=False)


def pairwise_conditions(v: Mapping[str, Any]) -> list[Condition]:
    """The conditions of ``dt-dilated-tv``: (dt-D_ij) for every ordered pair of vertices."""
    return _conditions(v, pairwise=True)


def _conditions(v: Mapping[str, Any], *, pairwise: bool) -> list[Condition]:
    K, Ws, p, X, Z, Y = v["K"], v["W_vertices"], v["p"], v["X_slack"], v["Z"], v["Y"]
    u = v["u_max"]
    one = 1 + 0 * p
    L = mm(K, X)  # the applied gain's L; the solver's L is never read
    out = [
        Condition("p = 1", "12", "scalar", scalar(one if _is_one(p) else -one)),
        diagonal_condition(Y),
        Condition("Y > 0", "9", "lmi", sym(Y)),
    ]
    for i, W in enumerate(Ws):
        out.append(Condition(f"W_i > 0 vertex {i + 1}", "12", "lmi", sym(W)))
    for i, j, tag in _pairs(len(Ws), pairwise):
        A, B = v["A"][i], v["B"][i]
        M = dilated_lmi(A, B, X, L, Ws[i], Z, Y, Ws[j])
        out.append(Condition(f"(dt-D) {tag}", "dt-D", "lmi", M))
    for i, W in enumerate(Ws):
        for j in range(K.shape[0]):
            d = (L - Z)[j : j + 1, :]
            M = np.block([[X + X.T - W, d.T], [d, scalar(u[j] * u[j])]])
            if is_exact(X):
                M = M.astype(object)
            out.append(Condition(f"(dt-U) vertex {i + 1} input {j + 1}", "dt-U", "lmi", sym(M)))
    out += vertex_containment_conditions(v, Ws, one)
    return out


def formulate(problem: Problem) -> Formulation:
    """The dilated LMIs in cvxpy; objective from ``design.objective`` (max-trace: the sum of
    trace W_i; max-logdet: the sum of log det W_i; max-h: h a variable)."""
    return _formulate(problem, pairwise=False)


def pairwise_formulate(problem: Problem) -> Formulation:
    """:func:`formulate` with (dt-D_ij) for every ordered pair (``dt-dilated-tv``)."""
    return _formulate(problem, pairwise=True)


def _formulate(problem: Problem, *, pairwise: bool) -> Formulation:
    import cvxpy as cp

    from lmisafe.methods.containment import VertexContainment
    from lmisafe.methods.formulation import Formulation, inv_sym, sector_multiplier, sym_value

    n, nu, N = problem.n_x, problem.n_u, problem.N
    obj = problem.design.objective
    f = Formulation(problem.method, problem)
    X = f.var("X", (n, n))
    L = f.var("L", (nu, n))
    Z = f.var("Z", (nu, n))
    y = f.var("y", (nu,))
    Y = cp.diag(y)
    Ws = [f.var(f"W{i + 1}", (n, n), symmetric=True) for i in range(N)]
    mu2 = f.param("mu2", (nu,), nonneg=True)
    for i, j, tag in _pairs(N, pairwise):
        A, B = problem.A[i], problem.B[i]
        F = A @ X + B @ L
        BY = B @ Y
        M = cp.bmat([[X + X.T - Ws[i], Z.T, F.T], [Z, 2 * Y, BY.T], [F, BY, Ws[j]]])
        f.lmi(f"(dt-D) {tag}", M, decrease=True)
    for i, W in enumerate(Ws):
        for j in range(nu):
            d = L[j : j + 1, :] - Z[j : j + 1, :]
            mu = cp.reshape(mu2[j], (1, 1), order="F")
            f.lmi(f"(dt-U) vertex {i + 1} input {j + 1}", cp.bmat([[X + X.T - W, d.T], [d, mu]]))
    sets = VertexContainment(f, problem, Ws)
    sector_multiplier(f, y, problem.design.y_max)
    if obj == "max-trace":
        f.objective = cp.Maximize(sum(cp.trace(W) for W in Ws))
    elif obj == "max-logdet":
        f.objective = cp.Maximize(sum(cp.log_det(W) for W in Ws))
    elif sets.h_var is not None:
        f.objective = cp.Maximize(sets.h_var)

    def set_data(pr: Problem) -> None:
        assert pr.u_max is not None
        mu2.value = np.asarray(pr.u_max, dtype=float) ** 2
        sets.set_data(pr)

    def extract(pr: Problem, _aux: AuxSolve | None) -> dict[str, Any]:
        Xv = np.asarray(X.value, dtype=float).reshape(n, n)
        Lv = np.asarray(L.value, dtype=float).reshape(nu, n)
        Zv = np.asarray(Z.value, dtype=float).reshape(nu, n)
        yv = np.asarray(y.value, dtype=float).reshape(-1)
        Wv = [sym_value(W.value) for W in Ws]
        out: dict[str, Any] = {
            "controller": {"K": np.linalg.solve(Xv.T, Lv.T).T},  # K = L X^-1
            "barrier": {"W_vertices": Wv, "p": 1.0, "P_vertices": [inv_sym(W) for W in Wv]},
            "multipliers": {
                "Z": Zv,
                "Y": np.diag(yv),
                "G": np.linalg.solve(Xv.T, Zv.T).T,  # G = Z X^-1
            },
            "variables": {"X_slack": Xv, "L": Lv},
        }
        return out

    return f.complete(problem, set_data, extract, sets.problem_changes)


def solver_size(problem: Problem) -> tuple[int, list[int]]:
    """(m, PSD cone orders): X, L, Z, Y, the N W_i, h; per vertex one cone of order
    2 n_x + n_u ((dt-D_i)), n_u of order n_x + 1 ((dt-U_ij)) and two of order n_x."""
    n, nu, N = problem.n_x, problem.n_u, problem.N
    m = n * n + 2 * n * nu + nu + N * (n * (n + 1) // 2) + 1
    return m, [2 * n + nu] * N + [n + 1] * (N * nu) + [n] * (2 * N)


def pairwise_solver_size(problem: Problem) -> tuple[int, list[int]]:
    """As :func:`solver_size` with N^2 cones of order 2 n_x + n_u ((dt-D_ij))."""
    m, cones = solver_size(problem)
    N = problem.N
    return m, cones[:1] * (N * N) + cones[N:]


def certified(formulation: str, vertices: int) -> str:
    """``dt-dilated``'s claim: per constant alpha (:mod:`~lmisafe.methods.claims`)."""
    return (
        f"For every initial state in I = E(H, h) {over_alpha(vertices, False, 'k')}, the "
        "discrete-time saturated loop x(k+1) = A(alpha) x(k) + B(alpha) sat(K x(k)) leaves "
        "B(alpha) = E(W(alpha)^-1, 1), W(alpha) = sum_i alpha_i W_i, invariant, with "
        "I ⊆ B(alpha) ⊆ S and B(alpha) ⊆ D_u(G), G = Z X^-1 (dilated LMIs checked at the "
        "vertices with L = K X); every trajectory from I stays in S."
    )


TV_CERTIFIED = (
    "For every sequence alpha(k) in the simplex (constant or time-varying), the discrete-time "
    "saturated loop x(k+1) = A(alpha(k)) x(k) + B(alpha(k)) sat(K x(k)) satisfies: x(k) in "
    "B(alpha(k)) implies x(k+1) in B(alpha(k+1)), B(alpha) = E(W(alpha)^-1, 1), W(alpha) = "
    "sum_i alpha_i W_i; I ⊆ B(alpha) ⊆ S and B(alpha) ⊆ D_u(G), G = Z X^-1 (dilated LMIs "
    "checked at every ordered pair of vertices with L = K X); every trajectory from I stays "
    "in S."
)

for _name, _title, _conds, _form, _certified, _label, _size, _varying in (
    (
        "dt-dilated",
        "Discrete-time vertex-dependent barriers W_i by dilated LMIs (common slack X, "
        "K = L X^-1; de Oliveira, Bernussou & Geromel 1999)",
        conditions,
        formulate,
        certified,
        "DT dilated, vertex W_i",
        solver_size,
        False,
    ),
    (
        "dt-dilated-tv",
        "Discrete-time vertex-dependent barriers W_i for time-varying alpha: dilated LMIs at "
        "every pair of vertices (common slack X; Daafouz & Bernussou 2001)",
        pairwise_conditions,
        pairwise_formulate,
        TV_CERTIFIED,
        "DT dilated, pairwise (time-varying alpha)",
        pairwise_solver_size,
        True,
    ),
):
    register(
        Method(
            _name,
            _title,
            FIELDS,
            _conds,
            _form,
            _certified,
            objectives=("max-h", "max-trace", "max-logdet", "feasibility"),
            formulations=("exact",),
            polyhedral_sets=True,
            problem_requires=("saturation", "time"),
            label=_label,
            gain=DESIGNS,
            saturation=USES,
            default_rank=None,
            solver_size=_size,
            variables=VARIABLES,
            time=DISCRETE,
            alpha_varying=_varying,
        )
    )
