"""Corollary 5: co-design of K and a barrier E(P, p) without saturation.

Variables: W = W' > 0, R, sigma2 > 0, p > 0; sigma1 fixed (Remark 2).  LMIs (22)-(25) of
Theorem 4 and

* (29) W A_i' + R'B_i' + A_i W + B_i R < 0, i = 1..N.

Then K = R W^-1 and P = W^-1 make B = E(P, p) invariant for (3) with I ⊆ B ⊆ S.

Gain bound (an addition of lmisafe): with max-trace nothing bounds R, and the gain runs away
(K ~ -1e6 on Example 2).  We add, for each input j,
[[W, R_(j)'], [R_(j), input_bound^2]] >= 0, i.e. |K_(j) x| <= input_bound on E(P, 1): the
largest input the controller asks for on the unit level set of the barrier.  It only removes
solutions, so every certificate is still one of Corollary 5.

Verification in P-coordinates: (22)-(25) as in Theorem 4, (29) as
-(A_cl,i' P + P A_cl,i) > 0, and I ⊆ B ⊆ S directly.

Exact formulation (``design.formulation: exact``): (22)-(25) replaced by the lossless
containments I ⊆ B: [[W, I], [I, H/h]] ⪰ 0 and B ⊆ S: [[W, W S/s], [S W/s, S/s]] ⪰ 0 with
p = 1 (derivation and the proof that nothing is lost in :mod:`lmisafe.methods.theorem4`;
(29) is homogeneous in (W, R) like (26)).  Its certificates are checked by P > 0, p > 0,
(29) and the semantic I ⊆ B ⊆ S; they carry no sigma1, sigma2.

References
----------
Lacerda & Silva, Corollary 5, eqs. (22)-(25), (29); Remark 4 for N = 1.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from lmisafe.methods import DESIGNS, IGNORES, Method, register
from lmisafe.methods.claims import CONVERGES, over_alpha
from lmisafe.methods.conditions import (
    Condition,
    containment_conditions,
    lyapunov_block,
    scalar,
    set_conditions_p,
    sym,
)
from lmisafe.methods.containment import (
    BARRIER_FIELDS,
    GAIN_FIELD,
    R_VARIABLE,
    SET_MONOTONE,
    SIGMA_FIELDS,
    U_MAX_MONOTONE,
    W_VARIABLE,
    common_w_size,
    exact_fields,
)

if TYPE_CHECKING:
    from lmisafe.methods.formulation import AuxSolve, Formulation
    from lmisafe.model.problem import Problem

FIELDS = {"K": GAIN_FIELD, **BARRIER_FIELDS, **SIGMA_FIELDS}
EXACT_FIELDS = exact_fields(FIELDS)
#: The solver's variables (informational): W = P^-1, R = K W (:mod:`lmisafe.methods.scaling`).
VARIABLES = {"W": W_VARIABLE, "R": R_VARIABLE}


def conditions(v: Mapping[str, Any]) -> list[Condition]:
    """(22)-(25) and (29) in P-coordinates, then I ⊆ B ⊆ S."""
    P, p, K = v["P"], v["p"], v["K"]
    if v.get("formulation") == "exact":
        out = [
            Condition("P > 0", "12", "lmi", sym(P)),
            Condition("p > 0", "12", "scalar", scalar(p)),
        ]
    else:
        out = set_conditions_p(v, P, p, v["sigma1"], v["sigma2"])
    for i, (A, B) in enumerate(zip(v["A"], v["B"], strict=True)):
        out.append(Condition(f"(29) vertex {i + 1}", "29", "lmi", -sym(lyapunov_block(A, B, K, P))))
    out += containment_conditions(v, P, p)
    return out


def formulate(problem: Problem, *, reduced: bool = True) -> Formulation:
    """Corollary 5's LMIs in cvxpy ((22)-(25) or the exact containments, (29)), with the
    documented input bound; objective from ``design.objective``.

    ``reduced``: the containments in their n_x-block form (default) or the full 2n_x-block
    one (:mod:`lmisafe.methods.containment`).
    """
    import cvxpy as cp

    from lmisafe.methods.containment import add_containment
    from lmisafe.methods.formulation import Formulation, inv_sym, sym_value
    from lmisafe.methods.objectives import set_objective

    n, nu = problem.n_x, problem.n_u
    f = Formulation("corollary5", problem)
    W = f.var("W", (n, n), symmetric=True)
    R = f.var("R", (nu, n))
    kap2 = f.param("input_bound2", nonneg=True)
    sets = add_containment(f, problem, W, reduced=reduced)
    for i, (A, B) in enumerate(zip(problem.A, problem.B, strict=True)):
        f.lmi(f"(29) vertex {i + 1}", -(W @ A.T + R.T @ B.T + A @ W + B @ R), decrease=True)
    for j in range(nu):
        r = R[j : j + 1, :]
        f.lmi(
            f"input bound {j + 1}",
            cp.bmat([[W, r.T], [r, cp.reshape(kap2, (1, 1), order="F")]]),
            strict=False,
        )
    set_objective(f, problem, W, sets.g)

    def set_data(pr: Problem) -> None:
        sets.set_data(pr)
        kap2.value = pr.design.input_bound**2

    def extract(pr: Problem, _aux: AuxSolve | None) -> dict[str, Any]:
        Wv = sym_value(W.value)
        Rv = np.asarray(R.value, dtype=float).reshape(nu, n)
        out: dict[str, Any] = {
            "controller": {"K": np.linalg.solve(Wv, Rv.T).T},
            "barrier": {"P": inv_sym(Wv), "p": sets.level()},
            "multipliers": sets.multipliers(pr),
            "variables": {"W": Wv, "R": Rv},
        }
        return out

    return f.complete(problem, set_data, extract, sets.problem_changes)


def report_notes(cert: Mapping[str, Any]) -> list[str]:
    """The gain bound the design imposed (without it max-trace lets K run away)."""
    bound = cert["problem"]["design"]["input_bound"]
    return [f"gain bounded by |K_(j) x| <= {bound:g} on E(P, 1) (design.input_bound)"]


def certified(formulation: str, vertices: int) -> str:
    """Corollary 5's claim (the uncertainty clause that applies, :mod:`lmisafe.methods.claims`)."""
    return (
        f"For every initial state in I = E(H, h) {over_alpha(vertices, common=True)}, the "
        f"closed loop (3) with u = Kx (no saturation) stays in B = E(P, p) {CONVERGES}, and "
        "I ⊆ B ⊆ S."
    )


register(
    Method(
        "corollary5",
        "Corollary 5: the gain K and a barrier designed together, no saturation ((29))",
        FIELDS,
        conditions,
        formulate,
        certified,
        objectives=("max-trace", "max-logdet", "max-h", "feasibility"),
        formulations=("paper", "exact"),
        polyhedral_sets=True,
        fields_by_formulation={"exact": EXACT_FIELDS},
        label="Corollary 5",
        gain=DESIGNS,
        saturation=IGNORES,
        default_rank=0,
        # mu_0 is not in Corollary 5's LMIs: feasibility is constant (so monotone) in it
        monotone={**SET_MONOTONE, **U_MAX_MONOTONE},
        monotone_formulations=("paper", "exact"),
        solver_size=common_w_size,
        variables=VARIABLES,
        report_notes=report_notes,
    )
)
