"""``pd-sector``: Theorem 4 with a vertex-dependent sector matrix G(alpha), one common W.

Theorem 4 uses one sector matrix G = Z W^-1 of Lemma 1 for the whole polytope.  Here each
vertex i has its own Z_i, so G(alpha) = Z(alpha) W^-1 = sum_i alpha_i G_i with
G_i = Z_i W^-1, while the barrier (W = P^-1), the gain (R, K = R W^-1) and the sector weight
(Y = T^-1) stay common.  This is the parameter-dependent multiplier of the robust-LMI
literature (a multiplier affine in alpha, checked at the vertices) applied to the
generalized sector condition; it is one SDP, as Theorem 4 is.

Variables: W = W' > 0 (n_x x n_x), Y > 0 diagonal (n_u x n_u), R (n_u x n_x), Z_1..Z_N
(n_u x n_x), and the containments' own (below).  LMIs:

* (26_i) [[W A_i' + R'B_i' + A_i W + B_i R, B_i Y - Z_i'], [Y B_i' - Z_i, -2Y]] < 0,
  i = 1..N;
* (27_i) [[W, R_(j)' - Z_i(j)'], [R_(j) - Z_i(j), mu_0(j)^2]] > 0, i = 1..N, j = 1..n_u;
* I ⊆ B ⊆ S by :func:`lmisafe.methods.containment.add_containment` in the problem's
  formulation.  ``exact`` (the one to use): p = 1, W ⪰ h H^-1 and
  W ⪯ s S^-1 ((22)-(25) with sigma2 = 1/h, sigma1 = 1/s; lossless).  ``paper``: (22)-(25)
  as printed with sigma1 fixed and p < 1, exactly as in Theorem 4 (for ``lmisafe compare``;
  it can only lose, :mod:`lmisafe.methods.containment`, "The sigma1 trap").

Then K = R W^-1, P = W^-1, T = Y^-1, G_i = Z_i W^-1 and B = E(P, p) (p = 1 when exact).
The certificate stores ``controller.K``, ``barrier.P``, ``barrier.p``, ``multipliers.T``,
the list ``multipliers.G_vertices`` (G_i, one per vertex, in the order of the problem's
vertices), sigma1 and sigma2 in the paper formulation, and the solver's W, Y, R and the list
Z_vertices (informational) under ``variables``.

Derivation
----------
*The sector condition is pointwise.*  Write (7) as x' = A_cl(alpha) x + B(alpha) Psi(u) with
Psi(u) = sat(u) - u (6), u = Kx (5).  Lemma 1 (the generalized sector condition of Gomes da
Silva & Tarbouriech, 2005) is a statement about one vector x and one matrix G: if
|(K - G)_(j) x| <= mu_0(j) for all j (x ∈ D_u(G), (8)), then
Psi(Kx)' T (Psi(Kx) + G x) <= 0 (9) for every diagonal T > 0.  Nothing ties G to time or to
the trajectory.  So for a (measurable) alpha(t) in the simplex and each time t, apply it with
the matrix G(alpha(t)): if x(t) ∈ D_u(G(alpha(t))), then
Psi(Kx(t))' T (Psi(Kx(t)) + G(alpha(t)) x(t)) <= 0.

*(26_i) at the vertices gives the sector LMI for every alpha.*  The matrix of (26) with
A(alpha), B(alpha), Z(alpha) = sum_i alpha_i Z_i is affine in alpha: R, W and Y are common,
so every term (A(alpha) W, B(alpha) R, B(alpha) Y, Z(alpha)) is linear in alpha and no
product of two alpha-dependent matrices occurs.  Hence it equals sum_i alpha_i (26_i) < 0.
The congruence diag(P, T) of Theorem 4's proof turns it into
M(alpha) = [[A_cl(alpha)'P + P A_cl(alpha), P B(alpha) - G(alpha)'T], [*, -2T]] < 0 with
G(alpha) = Z(alpha) P = sum_i alpha_i G_i.  (W being common is what makes G(alpha) affine.)

*(27_i) at the vertices gives B ⊆ D_u(G(alpha)) for every alpha.*  (27_i) is affine in Z_i
(W, R and mu_0 are common), so sum_i alpha_i (27_i) is (27) with Z(alpha), i.e. (Schur
complement, congruence with P) P - (K - G(alpha))_(j)'(K - G(alpha))_(j) / mu_0(j)^2 > 0:
max over E(P, 1) of |(K - G(alpha))_(j) x| < mu_0(j).  B = E(P, p) ⊆ E(P, 1) (p = 1 exact,
p < 1 paper), so B ⊆ D_u(G(alpha)) for every alpha in the simplex, with strict inequality;
by compactness of the simplex and of B there is an eps > 0 with
E(P, p + eps) ⊆ D_u(G(alpha)) for all alpha.  (The verifier checks B ⊆ D_u(G_i) at the
vertices; for alpha inside the simplex it is this convexity argument, not a separate check,
that gives B ⊆ D_u(G(alpha)).  D_u(G(alpha)) is a polytope that moves with alpha; no single
D_u is claimed.)

*One ellipsoid is invariant, also for time-varying alpha(t).*  Let V(x) = x'Px.  At any time
t with x(t) ∈ E(P, p + eps) \\ {0}, the two facts above at alpha = alpha(t) give, pre- and
post-multiplying M(alpha(t)) by [x; Psi] (Psi = Psi(Kx(t)), A_cl, B at alpha(t)):
dV/dt = 2x'P(A_cl x + B Psi) <= dV/dt - 2 Psi'T(Psi + G(alpha(t)) x) = [x; Psi]' M [x; Psi]
< 0.  So V decreases (almost everywhere in t) whenever p <= V(x(t)) <= p + eps, and a
trajectory (Carathéodory solution) with V(x(0)) <= p never reaches a level above p: B is
forward invariant.  P does not depend on alpha, so no derivative of alpha enters, and the
argument needs no bound on the rate of variation of alpha(t).  With I ⊆ B ⊆ S, every
trajectory from I stays in S.

*What is certified.*  For every x0 ∈ I = E(H, h) and every alpha(t) with values in the
simplex (constant or time-varying), the saturated closed loop (7) with u = sat(Kx) stays in
B = E(P, p); I ⊆ B ⊆ S; and B ⊆ D_u(G(alpha)) for every alpha, G(alpha) = sum_i alpha_i G_i
(the region where (9) holds with the multiplier of that alpha).

*Never worse than Theorem 4.*  Every point of Theorem 4's LMIs in a formulation is a point
of these in the same formulation with Z_i = Z for all i (same W, R, Y and containment
variables), so the feasible set contains Theorem 4's and the optimum of every objective
(trace W, log det W, the largest h) is at least Theorem 4's.

Monotone fields (the LMIs as imposed, strict ones as M ⪰ margin I)
-------------------------------------------------------------------
* ``initial.h`` decreasing.  Exact: h enters only W - h H^-1 ⪰ margin I with H^-1 ≻ 0, so a
  point feasible at h is feasible at every h' < h (the LMI gains (h - h') H^-1 ⪰ 0).  Paper:
  h enters only (22) p - sigma2 h > 0 with sigma2 > 0 (reduced form tau - h/m > 0).
* ``safe.s`` increasing.  Exact: s enters only s S^-1 - W ⪰ margin I with S^-1 ≻ 0; a larger
  s adds (s' - s) S^-1 ⪰ 0.  Paper: s enters only (23) sigma1 s - p > 0 (reduced form through
  m = min(sigma1 s, 1), non-decreasing in s).
* ``saturation.u_max`` increasing (both): mu_0(j) enters only (27_i) through its (2, 2)
  entry mu_0(j)^2; a larger mu_0(j) adds diag(0, mu'^2 - mu^2) ⪰ 0 to it.
* ``design.margin`` decreasing (both): every strict LMI is M ⪰ margin I (a scalar one
  e ≥ margin), a smaller margin relaxes it; the bound Y ⪯ y_max I does not depend on it.

Verification (P-coordinates, the proof's own statements; no solver number is trusted), as
for Theorem 4 (:mod:`lmisafe.methods.theorem4`) with one G_i per vertex: T diagonal and
T > 0, (26) per vertex with G_i (the congruent form above), (27) per vertex and input, the
semantic I ⊆ B, B ⊆ S and B ⊆ D_u(G_i) per vertex; exact: P > 0, p > 0 and (27) at the
level p ([[P/p, (K - G_i)_(j)'], [*, mu_0(j)^2]] > 0); paper: (22)-(25) in P-coordinates,
p < 1 and (27) as printed ([[P, (K - G_i)_(j)'], [*, mu_0(j)^2]] > 0, on E(P, 1)).

References
----------
M. J. Lacerda and F. A. Silva, "Safe control design for uncertain linear systems under input
saturation using Lyapunov barrier functions", Theorem 4, eqs. (5)-(9), (22)-(28), Lemma 1.
J. M. Gomes da Silva Jr. and S. Tarbouriech, "Antiwindup design with guaranteed regions of
stability: an LMI-based approach", IEEE Trans. Automat. Control 50(1):106-111, 2005 (the
generalized sector condition).  V. F. Montagner, R. C. L. F. Oliveira, P. L. D. Peres,
S. Tarbouriech and I. Queinnec, "Gain-scheduled controllers for linear parameter-varying
systems with saturating actuators: LMI-based design", ACC 2007 (parameter-dependent sector
multipliers).  R. C. L. F. Oliveira and P. L. D. Peres, "Parameter-dependent LMIs in robust
analysis: characterization of homogeneous polynomially parameter-dependent solutions via LMI
relaxations", IEEE Trans. Automat. Control 52(7):1334-1340, 2007 (affine-in-alpha variables
checked at the vertices).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
from typing import TYPE_CHECKING, Any

import numpy as np

from lmisafe.methods import DESIGNS, USES, Field, Method, register
from lmisafe.methods.claims import CONVERGES, over_alpha
from lmisafe.methods.conditions import (
    Condition,
    containment_conditions,
    is_exact,
    scalar,
    sector_lmi,
    set_conditions_p,
    slab_conditions,
    sym,
)
from lmisafe.methods.containment import (
    BARRIER_FIELDS,
    GAIN_FIELD,
    R_VARIABLE,
    SECTOR_T_FIELD,
    SIGMA_FIELDS,
    W_VARIABLE,
    Y_VARIABLE,
    exact_fields,
)
from lmisafe.methods.disturbance import condition_tag, extend_condition
from lmisafe.methods.disturbance import conditions as disturbance_conditions
from lmisafe.methods.theorem4 import OBJECTIVES as THEOREM4_OBJECTIVES
from lmisafe.methods.theorem4 import add_input_region, add_sector_multiplier, diagonal_condition

if TYPE_CHECKING:
    from lmisafe.methods.formulation import AuxSolve, Formulation
    from lmisafe.model.problem import Problem

__all__ = ["conditions", "formulate", "solver_size"]

NAME = "pd-sector"

FIELDS = {
    "K": GAIN_FIELD,
    **BARRIER_FIELDS,
    # G_i = Z_i W^-1 transforms like G (and K): D G~_i T^-1
    "G_vertices": Field("multipliers.G_vertices", ("nu", "nx"), per_vertex=True, units=("u", "x*")),
    "T": SECTOR_T_FIELD,
    **SIGMA_FIELDS,
}
EXACT_FIELDS = exact_fields(FIELDS)
#: The solver's variables (the informational ``variables`` section): W = P^-1, Y = T^-1,
#: R = K W, Z_i = G_i W; their units (:mod:`lmisafe.methods.scaling`).
VARIABLES = {
    "W": W_VARIABLE,
    "Y": Y_VARIABLE,
    "R": R_VARIABLE,
    "Z_vertices": Field("variables.Z_vertices", ("nu", "nx"), per_vertex=True, units=("u", "x")),
}


def conditions(v: Mapping[str, Any]) -> list[Condition]:
    """The conditions of ``pd-sector`` in P-coordinates (module docstring, "Verification"):
    the containment conditions of the formulation, T diagonal > 0, (26) and (27) at every
    vertex with its G_i, then the semantic I ⊆ B, B ⊆ S and B ⊆ D_u(G_i) per vertex."""
    P, p, K, Gs, T = v["P"], v["p"], v["K"], v["G_vertices"], v["T"]
    exact = v.get("formulation") == "exact"
    if exact:
        out = [
            Condition("P > 0", "12", "lmi", sym(P)),
            Condition("p > 0", "12", "scalar", scalar(p)),
        ]
    else:
        out = set_conditions_p(v, P, p, v["sigma1"], v["sigma2"])
        out.append(Condition("p < 1", "22", "scalar", scalar(1 - p)))
    out += [diagonal_condition(T), Condition("T > 0", "9", "lmi", sym(T))]
    tag = condition_tag(v, "26")  # a disturbance (lmisafe.methods.disturbance): (26-E) / (26-A)
    for i, (A, B, G) in enumerate(zip(v["A"], v["B"], Gs, strict=True)):
        M = extend_condition(v, i, sector_lmi(A, B, K, P, G, T), P)
        out.append(Condition(f"({tag}) vertex {i + 1}", tag, "lmi", M))
    out += disturbance_conditions(v, P)
    u = v["u_max"]
    for i, G in enumerate(Gs):
        for j in range(K.shape[0]):
            c = (K - G)[j : j + 1, :]
            M = np.block([[P / p if exact else P, c.T], [c, scalar(u[j] * u[j])]])
            if is_exact(P):
                M = M.astype(object)
            out.append(Condition(f"(27) vertex {i + 1} input {j + 1}", "27", "lmi", sym(M)))
    out += containment_conditions(v, P, p)
    for i, G in enumerate(Gs):
        out += [replace(c, name=f"{c.name} vertex {i + 1}") for c in slab_conditions(v, P, p, K, G)]
    return out


def formulate(problem: Problem, *, reduced: bool = True) -> Formulation:
    """The LMIs of ``pd-sector`` in cvxpy: the containments of the problem's formulation
    (with p < 1 in the paper's), (26_i), (27_i); objective from ``design.objective``
    (:mod:`lmisafe.methods.objectives`).

    ``reduced``: the containments in their n_x-block form (default) or the full 2n_x-block
    one (:mod:`lmisafe.methods.containment`).
    """
    import cvxpy as cp

    from lmisafe.methods.containment import add_containment
    from lmisafe.methods.disturbance import blocks_for, changes_with
    from lmisafe.methods.formulation import Formulation, inv_sym, sym_value
    from lmisafe.methods.objectives import set_objective

    n, nu, N = problem.n_x, problem.n_u, problem.N
    f = Formulation(problem.method, problem)
    W = f.var("W", (n, n), symmetric=True)
    y = f.var("y", (nu,))
    Y = cp.diag(y)
    R = f.var("R", (nu, n))
    Zs = [f.var(f"Z{i + 1}", (nu, n)) for i in range(N)]
    mu2 = f.param("mu2", (nu,), nonneg=True)

    sets = add_containment(f, problem, W, level_below_one=True, reduced=reduced)
    if not sets.exact and not sets.reduced:  # the reduced form folds p < 1 into tau > h/m
        f.scalar("p < 1", 1 - sets.p)
    dist = blocks_for(f, problem)  # a disturbance's row and column (26-E) / (26-A)
    for i, (A, B, Z) in enumerate(zip(problem.A, problem.B, Zs, strict=True)):
        M = cp.bmat([[W @ A.T + R.T @ B.T + A @ W + B @ R, B @ Y - Z.T], [Y @ B.T - Z, -2 * Y]])
        if dist is None:
            f.lmi(f"(26) vertex {i + 1}", -M, decrease=True)
        else:  # -M symmetrized first: the extension keeps it symmetric by construction
            Ms = -(M + M.T) / 2
            ext = dist.extend(i, Ms, W, n, R=R, Y=Y)
            f.lmi(f"(26-{dist.tag}) vertex {i + 1}", ext, symmetric=True, decrease=True)
    for i, Z in enumerate(Zs):
        add_input_region(f, W, R, Z, mu2, f"vertex {i + 1}", symmetric=False)
    add_sector_multiplier(f, y, problem)
    set_objective(f, problem, W, sets.g, dist)

    def set_data(pr: Problem) -> None:
        assert pr.u_max is not None
        if dist is not None:
            dist.set_data(pr)
        sets.set_data(dist.initial(pr) if dist is not None else pr)
        mu2.value = np.asarray(pr.u_max, dtype=float) ** 2

    def extract(pr: Problem, _aux: AuxSolve | None) -> dict[str, Any]:
        Wv = sym_value(W.value)
        yv = np.asarray(y.value, dtype=float).reshape(-1)
        Rv = np.asarray(R.value, dtype=float).reshape(nu, n)
        Zv = [np.asarray(Z.value, dtype=float).reshape(nu, n) for Z in Zs]
        out: dict[str, Any] = {
            "controller": {"K": np.linalg.solve(Wv, Rv.T).T},
            "barrier": {"P": inv_sym(Wv), "p": sets.level()},
            "multipliers": {
                "G_vertices": [np.linalg.solve(Wv, Z.T).T for Z in Zv],
                "T": np.diag(1.0 / yv),
                **sets.multipliers(pr),
            },
            "variables": {"W": Wv, "Y": np.diag(yv), "R": Rv, "Z_vertices": Zv},
        }
        if dist is not None:
            out["disturbance"] = dist.sections()
        return out

    return f.complete(problem, set_data, extract, changes_with(sets.problem_changes, dist))


def solver_size(problem: Problem) -> tuple[int, list[int]]:
    """(m, PSD cone orders): W, R, the N Z_i, Y and the scalars; one (n_x + n_u)-order cone
    per vertex ((26_i)), N n_u of order n_x + 1 ((27_i)) and two of order n_x (the reduced
    containments)."""
    n, nu, N = problem.n_x, problem.n_u, problem.N
    m = n * (n + 1) // 2 + (N + 1) * n * nu + nu + 4
    return m, [n + nu] * N + [n + 1] * (N * nu) + [n, n]


MONOTONE: dict[str, tuple[str, str]] = {
    r"initial\.h": (
        "decreasing",
        "exact: I ⊆ B is W - h H^-1 >= margin I with H^-1 > 0; paper: (22) p - sigma2 h > 0 "
        "with sigma2 > 0; a larger h only tightens either",
    ),
    r"safe\.s": (
        "increasing",
        "exact: B ⊆ S is s S^-1 - W >= margin I with S^-1 > 0; paper: (23) sigma1 s - p > 0 "
        "with sigma1 > 0; a larger s only relaxes either",
    ),
    r"saturation\.u_max(\[\d+\])?": (
        "increasing",
        "(27_i): a larger mu_0(j) adds diag(0, d) with d >= 0 to the LMI",
    ),
    r"design\.margin": (
        "decreasing",
        "every strict LMI is imposed as M >= margin I: a larger margin only tightens it",
    ),
}


def certified(formulation: str, vertices: int) -> str:
    """``pd-sector``'s claim: one ellipsoid for every alpha(t), G(alpha) per vertex."""
    return (
        f"For every initial state in I = E(H, h) {over_alpha(vertices, common=True)}, the "
        f"saturated closed loop (7) with u = sat(Kx) stays in the one ellipsoid B = E(P, p) "
        f"{CONVERGES}; I ⊆ B ⊆ S, and B ⊆ D_u(G(alpha)) for every alpha, where "
        "G(alpha) = sum_i alpha_i G_i is the sector matrix with which (9) holds (checked at the "
        "vertices, (27) per vertex; affine in alpha)."
    )


register(
    Method(
        NAME,
        "Theorem 4 with a vertex-dependent sector matrix G(alpha) = sum_i alpha_i G_i "
        "((26), (27) per vertex, common W)",
        FIELDS,
        conditions,
        formulate,
        certified,
        objectives=THEOREM4_OBJECTIVES,  # every objective, as Theorem 4
        formulations=("paper", "exact"),
        polyhedral_sets=True,
        fields_by_formulation={"exact": EXACT_FIELDS},
        problem_requires=("saturation",),
        label="Theorem 4, vertex G_i",
        gain=DESIGNS,
        saturation=USES,
        default_rank=None,
        monotone=MONOTONE,
        monotone_formulations=("paper", "exact"),
        solver_size=solver_size,
        variables=VARIABLES,
        unsaturated="corollary5",
        disturbances=True,
    )
)
