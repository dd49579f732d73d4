"""``dynamic-analysis``: a given dynamic controller on the saturated uncertain plant.

The loop (:mod:`lmisafe.model.loop`): plant x' = A_i x + B_i sat(u), y = C x, controller
xc' = Ac xc + Bc y + Ec (sat(u) - u), u = Cc xc + Dc y (Ec a given anti-windup gain, or none).
In zeta = (x, xc) it is zeta' = A~_i zeta + B~_i sat(K~ zeta) with

    K~ = [Dc C, Cc],   A~_i = [[A_i, 0], [Bc C, Ac]] - [0; Ec] K~,   B~_i = [B_i; Ec],

the model (7) of the paper with a given gain.  Theorem 4's analysis LMIs therefore hold in
zeta unchanged (the generalized sector condition of Lemma 1 (9) with u = K~ zeta):

* (26) [[W A~_i' + W K~'B~_i' + A~_i W + B~_i K~ W, B~_i Y - Z'], [*, -2Y]] < 0, every vertex;
* (27) [[W, (K~ W - Z)_(j)'], [*, mu_0(j)^2]] > 0, every input (B inside the region (8));

with the sets on the plant's states, the controller starting at rest (xc(0) = 0):

* I x {0} ⊆ B: W - h E'H^-1 E ⪰ 0 for an ellipsoid I = E(H, h), W - h (v, 0)(v, 0)' ⪰ 0 at
  each vertex v of a polytope I (E = [I 0]; the Schur complement of the controller block);
* B ⊆ S x R^{n_c}: the projection E(W_11^-1, 1) of B on x inside S (W_11 ⪯ s S^-1, and
  g^2 - f'W_11 f >= 0 for each face f'x <= g).

What a valid certificate proves: for every plant state x0 in I and xc(0) = 0, and every
alpha (constant or time-varying, the barrier being common), the trajectory of the saturated
loop stays in B = E(P, 1) ⊆ R^{n_x + n_c}, so its plant part stays in S, and converges to 0.
The conditions checked by verify are Theorem 4's in P-coordinates
(:func:`lmisafe.methods.theorem4.conditions`) on the embedded problem's loop, which verify
re-assembles from the plant and controller matrices of the file alone.

The unsaturated loop A~_i + B~_i K~ must be Hurwitz at every vertex for (26) to hold; the
design pipeline's pre-check proves exactly that it is not (Routh-Hurwitz in rationals) and
answers infeasible with that proof.

References
----------
Lacerda & Silva, Theorem 4, Lemma 1.  S. Tarbouriech, G. Garcia, J. M. Gomes da Silva Jr.
and I. Queinnec, *Stability and Stabilization of Linear Systems with Saturating Actuators*,
Springer 2011, sec. 3.5 (dynamic output feedback under saturation, regional analysis with
the generalized sector condition).
"""

from __future__ import annotations

from collections.abc import Mapping
from functools import partial

from lmisafe.methods import (
    CONTINUOUS,
    DISCRETE,
    GIVEN,
    USES,
    Field,
    Method,
    dt_theorem4,
    register,
    theorem4,
)
from lmisafe.methods.claims import CONVERGES, over_alpha
from lmisafe.methods.containment import SET_MONOTONE, U_MAX_MONOTONE, common_w_size
from lmisafe.methods.theorem4 import EXACT_FIELDS, VARIABLES


def certified(formulation: str, vertices: int, time: str = "t", gain: str = "") -> str:
    """The claim of a valid certificate (the module docstring); ``time`` ``k`` for the
    discrete-time loop (the barrier's decrease per step, (dt-26)); ``gain`` a clause on
    what the certificate designed (the anti-windup gain)."""
    return (
        f"{gain}For every plant state x0 in I with the controller at rest (xc(0) = 0) "
        f"{over_alpha(vertices, True, time)}, the saturated loop with the given dynamic "
        f"controller stays in B = E(P, 1) in (x, xc) {CONVERGES}; the plant part of B lies "
        "in S and B ⊆ D_u (27), where the sector condition (9) holds."
    )


def register_loop_methods(
    name: str,
    title: str,
    fields: Mapping[str, Field],
    *,
    structure: str,
    label: str,
    requires: tuple[str, ...],
    monotone: Mapping[str, tuple[str, str]],
    gain: str = "",
) -> None:
    """Register ``name`` (continuous time, Theorem 4's (26)) and ``dt-name`` (discrete time,
    (dt-26)): the common-W analysis of the loop (:mod:`lmisafe.model.loop`) for one
    controller structure; shared with :mod:`lmisafe.methods.anti_windup`."""
    for _name, _mod, _time, _words in (
        (name, theorem4, CONTINUOUS, ""),
        (f"dt-{name}", dt_theorem4, DISCRETE, "discrete time, (dt-26): "),
    ):
        register(
            Method(
                _name,
                _words + title,
                fields,
                _mod.conditions,
                _mod.formulate,
                partial(certified, time="t" if _time == CONTINUOUS else "k", gain=gain),
                objectives=("max-trace", "max-logdet", "max-h", "feasibility"),
                formulations=("exact",),
                polyhedral_sets=True,
                problem_requires=requires,
                label=label,
                gain=GIVEN,
                saturation=USES,
                default_rank=0,
                monotone=monotone,
                monotone_formulations=("exact",),
                solver_size=common_w_size if _time == CONTINUOUS else dt_theorem4.solver_size,
                variables=VARIABLES,
                time=_time,
                structures=(structure,),
            )
        )


register_loop_methods(
    "dynamic-analysis",
    "Theorem 4's analysis LMIs on the loop with a given dynamic controller (x, xc)",
    EXACT_FIELDS,
    structure="dynamic",
    label="dynamic controller, given",
    requires=("saturation", "controller"),
    monotone={**SET_MONOTONE, **U_MAX_MONOTONE},
)
