"""Theorem 4 and OP2 (28): co-design of K and a barrier E(P, p) under input saturation.

Variables (paper's names): W = W' > 0 (n_x x n_x), Y > 0 diagonal (n_u x n_u), Z, R
(n_u x n_x), sigma2 > 0, p with p < 1; sigma1 fixed (Remark 2).  LMIs:

* (22) p - sigma2 h > 0,                     (23) sigma1 s - p > 0,
* (24) [[W, I], [I, sigma2 H]] > 0,          (25) [[W, sigma1 W S], [sigma1 S W, sigma1 S]] > 0,
* (26) [[W A_i' + R'B_i' + A_i W + B_i R, B_i Y - Z'], [Y B_i' - Z, -2Y]] < 0, i = 1..N,
* (27) [[W, R_(j)' - Z_(j)'], [R_(j) - Z_(j), mu_0(j)^2]] > 0, j = 1..n_u,

and p < 1.  Then K = R W^-1, G = Z W^-1, P = W^-1, T = Y^-1 and, for every x0 in
I = E(H, h), the trajectory of (7) stays in B = E(P, p), with I ⊆ B ⊆ S and
E(P, p) ⊂ E(P, 1) ⊂ D_u (8).  OP2 maximizes trace(W).

``theorem4-analysis`` is the same program with K given (problem P1 for model (7)): R = K W
is then linear in W.

Verification is in P-coordinates (the proof's own statements): (22), (23), p < 1,
sigma2 H - P > 0 (24), P - sigma1 S > 0 (25), the sector LMI of the proof (26),
[[P, (K-G)_(j)'], [(K-G)_(j), mu_0(j)^2]] > 0 (27), T diagonal > 0, and the semantic checks
I ⊆ B, B ⊆ S and B ⊆ D_u.

Exact formulation (``design.formulation: exact``, beyond the paper)
--------------------------------------------------------------------
(22)-(25) are S-procedure certificates of I ⊆ B and B ⊆ S with multipliers sigma2, sigma1;
with sigma1 fixed (Remark 2) they are conservative.  For centred ellipsoids the S-procedure
is lossless (E(H, h) ⊆ E(P, p) iff P/p ⪯ H/h; E(P, p) ⊆ E(S, s) iff P/p ⪰ S/s), and B depends
on P/p only, so the barrier's scale is fixed to p = 1 and (22)-(25) are replaced by
(:mod:`lmisafe.methods.containment`):

* (22) + (24) -> I ⊆ B: [[W, I], [I, H/h]] ⪰ 0, i.e. W ⪰ h H^-1 ((24) with sigma2 = 1/h);
* (23) + (25) -> B ⊆ S: [[W, W S/s], [S W/s, S/s]] ⪰ 0, i.e. W ⪯ s S^-1 ((25) with
  sigma1 = 1/s);
* p < 1 -> p = 1: (27) is then B = E(P, 1) ⊆ D_u directly;
* (26), (27) unchanged.

No sigma1, sigma2 or p remain and nothing is bilinear.  Nothing is lost: for any point
(W, R, Z, Y, sigma1, sigma2, p) of the paper's LMIs, (p W, p R, p Z, p Y) satisfies the
exact LMIs with the same K = R W^-1, G = Z W^-1 and the same barrier set
E(P, p) = E(P/p, 1): (26) is homogeneous and is multiplied by p > 0; (27) becomes
[[p W, p d'], [p d, mu^2]] ⪰ 0 iff W ⪰ p d'd / mu^2, implied by (27) and p < 1; I ⊆ B and
B ⊆ S are what (22)-(25) imply.  Hence the exact formulation is feasible whenever the paper's
is (for any sigma1), and its optimum of any measure of B (trace or log det of (P/p)^-1, the
largest h) is at least the paper's.  (Up to the numerical margin: strict LMIs are imposed as
M ⪰ margin I in both, and the margin scales with p in the map above.)

Verification of an exact certificate (``formulation: exact``, p = 1 stored in barrier.p):
P > 0, p > 0, T diagonal > 0, (26) per vertex, (27) per input at the level p
([[P/p, c_j'], [c_j, mu_0(j)^2]] > 0, the paper's (27) for p = 1), and the semantic
I ⊆ B, B ⊆ S, B ⊆ D_u.  No multiplier is read.

References
----------
M. J. Lacerda and F. A. Silva, "Safe control design for uncertain linear systems under input
saturation using Lyapunov barrier functions", Theorem 4, eqs. (22)-(28), Lemma 1 (9),
Remark 2.  Boyd et al., *LMIs in System and Control Theory* (1994), sec. 2.6.3.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from lmisafe.linalg import matmul as mm
from lmisafe.methods import DESIGNS, GIVEN, USES, Field, Method, register
from lmisafe.methods.claims import CONVERGES, over_alpha
from lmisafe.methods.conditions import (
    Condition,
    containment_conditions,
    given_gain_condition,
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
    SET_MONOTONE,
    SIGMA_FIELDS,
    U_MAX_MONOTONE,
    W_VARIABLE,
    Y_VARIABLE,
    common_w_size,
    exact_fields,
)
from lmisafe.methods.disturbance import condition_tag, extend_condition
from lmisafe.methods.disturbance import conditions as disturbance_conditions
from lmisafe.model.loop import with_anti_windup

if TYPE_CHECKING:
    from lmisafe.methods.formulation import AuxSolve, Formulation
    from lmisafe.model.problem import Problem

FIELDS = {
    "K": GAIN_FIELD,
    **BARRIER_FIELDS,
    "G": Field("multipliers.G", ("nu", "nx"), units=("u", "x*")),
    "T": SECTOR_T_FIELD,
    **SIGMA_FIELDS,
}
EXACT_FIELDS = exact_fields(FIELDS)
#: The solver's variables (the informational ``variables`` section): W = P^-1, Y = T^-1,
#: Z = G W, R = K W; their units (:mod:`lmisafe.methods.scaling`).
VARIABLES = {
    "W": W_VARIABLE,
    "Y": Y_VARIABLE,
    "Z": Field("variables.Z", ("nu", "nx"), units=("u", "x")),
    "R": R_VARIABLE,
}


def diagonal_condition(T: np.ndarray) -> Condition:
    """T must be diagonal (Lemma 1): a 1x1 matrix that is negative iff an off-diagonal entry
    is nonzero (minus its largest magnitude)."""
    n = T.shape[0]
    off = [abs(T[i, j]) for i in range(n) for j in range(n) if i != j]
    worst = max(off) if off else 0 * T[0, 0]
    val = -worst if worst else (1 + 0 * T[0, 0])
    return Condition("T diagonal", "9", "structure", scalar(val))


def anti_windup_structure(E: np.ndarray, n: int, one: Any) -> Condition:
    """E_aw = [0; Ec]: the anti-windup term acts on the controller's states only (its first
    n rows, the plant's, are zero exactly)."""
    worst = max((abs(x) for x in np.asarray(E[:n, :]).ravel()), default=0 * one)
    return Condition("anti-windup acts on xc only", "loop", "structure", scalar(-worst or one))


#: A per-vertex sector condition in P-coordinates: (A, B, K, P, G, T) -> a matrix that must be
#: > 0 (Theorem 4's :func:`~lmisafe.methods.conditions.sector_lmi`, or the discrete-time one of
#: :mod:`lmisafe.methods.dt_theorem4`).
SectorCondition = Callable[..., np.ndarray]


def conditions(v: Mapping[str, Any]) -> list[Condition]:
    """The conditions of Theorem 4 in P-coordinates, then the semantic checks (for an exact
    certificate: no (22)-(25), no multipliers, (27) at the level p; see the module doc)."""
    return common_w_conditions(v, sector_lmi, "26")


def common_w_conditions(
    v: Mapping[str, Any], sector: SectorCondition, eq: str, *, discrete: bool = False
) -> list[Condition]:
    """:func:`conditions` with the per-vertex sector condition ``sector`` (named ``(eq)``):
    shared by every common-W method with one G (Theorem 4 and its discrete-time form,
    ``discrete``: its disturbance row enters through the successor, (a) of
    :mod:`lmisafe.methods.dt_theorem4`)."""
    P, p, K, G, T = v["P"], v["p"], v["K"], v["G"], v["T"]
    exact = v.get("formulation") == "exact"
    vertices = list(zip(v["A"], v["B"], strict=True))
    structure: list[Condition] = []
    if "E_aw" in v:  # a designed anti-windup gain, inserted in the loop (model.loop)
        vertices = [with_anti_windup(A, B, K, v["E_aw"], mm) for A, B in vertices]
        structure.append(anti_windup_structure(v["E_aw"], v["H"].shape[0], 1 + 0 * p))
    if exact:
        out = [
            Condition("P > 0", "12", "lmi", sym(P)),
            Condition("p > 0", "12", "scalar", scalar(p)),
        ]
    else:
        out = set_conditions_p(v, P, p, v["sigma1"], v["sigma2"])
        out.append(Condition("p < 1", "22", "scalar", scalar(1 - p)))
    out.append(diagonal_condition(T))
    out.append(Condition("T > 0", "9", "lmi", sym(T)))
    out += structure
    tag = condition_tag(v, eq)  # a disturbance (lmisafe.methods.disturbance): (26-E) / (26-A)
    for i, (A, B) in enumerate(vertices):
        F = np.hstack([A + mm(B, K), B]) if discrete else None
        M = extend_condition(v, i, sector(A, B, K, P, G, T), P, F)
        out.append(Condition(f"({tag}) vertex {i + 1}", tag, "lmi", M))
    out += disturbance_conditions(v, P)
    u = v["u_max"]
    for j in range(K.shape[0]):
        c = (K - G)[j : j + 1, :]
        M = np.block([[P / p if exact else P, c.T], [c, scalar(u[j] * u[j])]])
        if is_exact(P):
            M = M.astype(object)
        out.append(Condition(f"(27) input {j + 1}", "27", "lmi", sym(M)))
    out += containment_conditions(v, P, p)
    out += slab_conditions(v, P, p, K, G)
    if "K_given" in v:
        out.append(given_gain_condition(v["K"], v["K_given"], 1 + 0 * p))
    return out


def continuous_sector(
    cp: Any, A: Any, B: Any, W: Any, R: Any, Y: Any, Z: Any, BY: Any = None
) -> tuple[str, Any]:
    """(26) in cvxpy: ("26", -M) with M = [[W A' + R'B' + A W + B R, B Y - Z'], [*, -2Y]]
    (``BY`` in place of B Y: a designed anti-windup gain, B~ Y = B Y + R_aw X,
    :mod:`lmisafe.model.loop`)."""
    BY = B @ Y if BY is None else BY
    M = cp.bmat([[W @ A.T + R.T @ B.T + A @ W + B @ R, BY - Z.T], [BY.T - Z, -2 * Y]])
    return "26", -M


def formulate(problem: Problem, *, reduced: bool = True) -> Formulation:
    """Theorem 4's LMIs in cvxpy: (22)-(25) or their exact replacement (``formulation``),
    (26), (27); objective from ``design.objective`` (:mod:`lmisafe.objectives`).

    ``reduced``: the containments in their n_x-block form (default) or the full 2n_x-block
    one (:mod:`lmisafe.methods.containment`).
    """
    return common_w_formulate(problem, continuous_sector, reduced=reduced)


def add_input_region(
    f: Formulation, W: Any, R: Any, Z: Any, mu2: Any, tag: str = "", symmetric: bool = True
) -> None:
    """(27): [[W, (R - Z)_(j)'], [(R - Z)_(j), mu_0(j)^2]] > 0 for every input j (B inside
    the region (8) where the sector condition holds); ``tag`` names the vertex of a
    vertex-dependent Z.  Shared by every method with Lemma 1's sector condition on W."""
    import cvxpy as cp

    where = f"{tag} " if tag else ""
    for j in range(R.shape[0]):
        d = R[j : j + 1, :] - Z[j : j + 1, :]
        mu = cp.reshape(mu2[j], (1, 1), order="F")
        f.lmi(f"(27) {where}input {j + 1}", cp.bmat([[W, d.T], [d, mu]]), symmetric=symmetric)


def add_sector_multiplier(f: Formulation, y: Any, problem: Problem) -> None:
    """Y = diag(y) > 0, Lemma 1's multiplier (T = Y^-1), and the bounded retry's
    Y <= y_max I that proves infeasibility (named in the verdict)."""
    from lmisafe.methods.formulation import sector_multiplier

    sector_multiplier(f, y, problem.design.y_max, "T")


def common_w_formulate(
    problem: Problem,
    sector: Callable[..., tuple[str, Any]],
    *,
    reduced: bool = True,
) -> Formulation:
    """:func:`formulate` with the per-vertex sector LMI ``sector(cp, A, B, W, R, Y, Z)`` ->
    (equation, matrix that must be > 0); K given (R = K W) when the method's gain is given."""
    import cvxpy as cp

    from lmisafe.methods import get_method
    from lmisafe.methods.containment import add_containment
    from lmisafe.methods.disturbance import blocks_for, changes_with
    from lmisafe.methods.formulation import Formulation, inv_sym, sym_value
    from lmisafe.methods.objectives import set_objective
    from lmisafe.methods.structures import common_w

    analysis = get_method(problem.method).gain == GIVEN
    n, nu = problem.n_x, problem.n_u
    f = Formulation(problem.method, problem)
    # W and R = K W of the controller structure (state, given gain, output gain)
    st = common_w(f, problem, given=analysis)
    W, R = st.W, st.R
    y = f.var("y", (nu,))
    Y = cp.diag(y)
    Z = f.var("Z", (nu, n))
    mu2 = f.param("mu2", (nu,), nonneg=True)

    sets = add_containment(f, problem, W, level_below_one=True, reduced=reduced)
    if not sets.exact and not sets.reduced:  # the reduced form folds p < 1 into tau > h/m
        f.scalar("p < 1", 1 - sets.p)
    aw = problem.aw_input  # a designed anti-windup gain Ec = X Y^-1 (lmisafe.model.loop)
    X = f.var("X", (aw.shape[1], nu)) if aw is not None else None
    # a disturbance's blocks (lmisafe.methods.disturbance): one more row and column of (26)
    dist = blocks_for(f, problem)
    for i, (A, B) in enumerate(zip(problem.A, problem.B, strict=True)):
        BY = None if X is None else B @ Y + aw @ X
        eq, M = sector(cp, A, B, W, R, Y, Z, BY=BY)
        if dist is not None:
            M = dist.extend(i, M, W, n, last_rows=problem.discrete, R=R, Y=Y)
            eq = f"{eq}-{dist.tag}"
        # (26), (dt-26): symmetric by construction; a decrease condition
        f.lmi(f"({eq}) vertex {i + 1}", M, symmetric=True, decrease=True)
    add_input_region(f, W, R, Z, mu2)
    add_sector_multiplier(f, y, problem)
    set_objective(f, problem, W, sets.g, dist)

    def set_data(pr: Problem) -> None:
        assert pr.u_max is not None
        if dist is not None:
            dist.set_data(pr)
        sets.set_data(dist.initial(pr) if dist is not None else pr)
        mu2.value = np.asarray(pr.u_max, dtype=float) ** 2
        st.set_data(pr)

    def extract(pr: Problem, _aux: AuxSolve | None) -> dict[str, Any]:
        Wv = sym_value(W.value)
        yv = np.asarray(y.value, dtype=float).reshape(-1)
        Zv = np.asarray(Z.value, dtype=float).reshape(nu, n)
        P = inv_sym(Wv)
        Rv = np.asarray(R.value, dtype=float).reshape(nu, n)
        controller = st.controller(Wv, Rv, pr)
        K = controller["K"]
        if analysis:
            Rv = K @ Wv
        G = np.linalg.solve(Wv, Zv.T).T
        out: dict[str, Any] = {
            "controller": controller,
            "barrier": {"P": P, "p": sets.level()},
            "multipliers": {"G": G, "T": np.diag(1.0 / yv), **sets.multipliers(pr)},
            "variables": {"W": Wv, "Y": np.diag(yv), "Z": Zv, "R": Rv},
        }
        if X is not None and pr.aw_input is not None:
            Xv = np.asarray(X.value, dtype=float).reshape(X.shape)
            out["controller"]["E_aw"] = pr.aw_input @ (Xv / yv[None, :])  # R_aw X Y^-1
        if dist is not None:
            out["disturbance"] = dist.sections()
        return out

    return f.complete(problem, set_data, extract, changes_with(sets.problem_changes, dist))


OBJECTIVES = ("max-trace", "max-logdet", "max-h", "max-disturbance", "min-l2-gain", "feasibility")
FORMULATIONS = ("paper", "exact")


def certified(formulation: str, vertices: int) -> str:
    """Theorem 4's claim: only the formulation's containment of B in D_u, only the
    uncertainty clause that applies (:mod:`lmisafe.methods.claims`)."""
    region = (
        "B = E(P, p) ⊆ E(P, 1) ⊆ D_u (p < 1)"
        if formulation == "paper"
        else "B = E(P, p) ⊆ D_u ((27) at the level p itself)"
    )
    return (
        f"For every initial state in I = E(H, h) {over_alpha(vertices, common=True)}, the "
        f"saturated closed loop (7) with u = sat(Kx) stays in B = E(P, p) {CONVERGES}; "
        f"I ⊆ B ⊆ S and {region}, where the sector condition (9) holds."
    )


for _name, _title, _requires, _label, _gain, _unsat, _structures in (
    (
        "theorem4",
        "Theorem 4: the gain K and a barrier designed together under saturation (Lemma 1's "
        "sector condition, (26)-(27))",
        ("saturation",),
        "Theorem 4",
        DESIGNS,
        "corollary5",
        ("state",),
    ),
    (
        "theorem4-analysis",
        "Theorem 4 with K given: a barrier for a given gain under saturation (problem P1, "
        "(26)-(27) with R = K W)",
        ("saturation", "controller"),
        "Theorem 4, K given",
        GIVEN,
        None,
        ("state", "output-given"),
    ),
):
    register(
        Method(
            _name,
            _title,
            FIELDS,
            conditions,
            formulate,
            certified,
            objectives=OBJECTIVES,
            formulations=FORMULATIONS,
            polyhedral_sets=True,
            fields_by_formulation={"exact": EXACT_FIELDS},
            problem_requires=_requires,
            label=_label,
            gain=_gain,
            saturation=USES,
            default_rank=0,
            monotone={**SET_MONOTONE, **U_MAX_MONOTONE},
            monotone_formulations=("paper", "exact"),
            solver_size=common_w_size,
            variables=VARIABLES,
            unsaturated=_unsat,
            structures=_structures,
            analysis="theorem4-analysis" if _gain == DESIGNS else None,
            disturbances=True,
        )
    )
