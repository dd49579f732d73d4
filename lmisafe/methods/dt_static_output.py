"""``dt-static-output``: static output feedback u(k) = sat(K y(k)), y = C x, in discrete time.

The derivation of ``static-output`` carries over unchanged: ``dt-theorem4``'s LMI (dt-26)
[[W, Z', (A_i W + B_i R)'], [Z, 2Y, (B_i Y)'], [A_i W + B_i R, B_i Y, W]] > 0 and (27) are
stated on the same pair (W, R = K W) as the continuous (26), so the structure C W = M C
(W = Q^-1 blkdiag(W1, W2) Q^-T, R = L C, K = L M^-1, M = W1 (C C')^-1;
:mod:`lmisafe.methods.structures`, both directions proved there) makes them linear in
(W1, W2, L, Z, Y) with K C W = L C = R: the point satisfies ``dt-theorem4``'s LMIs for the
state gain K C.  Z (the multiplier G of Lemma 1's discrete-time sector condition) stays free
for the same reason: it is not implemented by the controller.  The program is
:func:`lmisafe.methods.dt_theorem4.formulate`, the structure asked by
:func:`lmisafe.methods.theorem4.common_w_formulate`; no LMI is written here.

What is certified: for every x(0) in I and every sequence alpha(k) in the simplex (one
barrier for every alpha), the loop x(k+1) = A(alpha(k)) x(k) + B(alpha(k)) sat(K C x(k))
stays in B = E(P, 1) ⊆ S, with I ⊆ B and B ⊆ D_u(G).

Verification: ``dt-theorem4``'s conditions ((a) per vertex in P-coordinates, (27), the
containments) with the state gain K_output C computed from the stored numbers, and
K = K_output C (:func:`lmisafe.methods.static_output.output_conditions`).

References
----------
Gomes da Silva Jr. & Tarbouriech, IEEE TAC 50(1), 2005 (the discrete-time generalized
sector condition).  Crusius & Trofino, IEEE TAC 44(5), 1999 (C W = M C).  Lacerda & Silva,
Theorem 4, Lemma 1.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from lmisafe.methods import DESIGNS, DISCRETE, USES, Method, register
from lmisafe.methods.claims import over_alpha
from lmisafe.methods.conditions import Condition
from lmisafe.methods.containment import SET_MONOTONE, U_MAX_MONOTONE
from lmisafe.methods.dt_theorem4 import FIELDS, VARIABLES, formulate, solver_size
from lmisafe.methods.dt_theorem4 import conditions as dt_conditions
from lmisafe.methods.static_output import K_OUTPUT_FIELD, output_conditions


def conditions(v: Mapping[str, Any]) -> list[Condition]:
    """``dt-theorem4``'s conditions for u = sat(K_output C x), and K = K_output C."""
    return output_conditions(v, dt_conditions)


def certified(formulation: str, vertices: int) -> str:
    """The claim of a valid certificate (module docstring)."""
    return (
        f"For every initial state in I {over_alpha(vertices, True, 'k')}, the discrete-time "
        "saturated loop x(k+1) = A(alpha(k)) x(k) + B(alpha(k)) sat(K y(k)), y = C x, stays "
        "in B = E(P, p), along which x'Px decreases strictly; I ⊆ B ⊆ S and B ⊆ D_u(G), "
        "where the sector condition (9) holds."
    )


register(
    Method(
        "dt-static-output",
        "Discrete-time static output feedback co-design u = sat(K y): (dt-26) with C W = M C",
        {**FIELDS, "K_output": K_OUTPUT_FIELD},
        conditions,
        formulate,
        certified,
        objectives=("max-trace", "max-logdet", "max-h", "feasibility"),
        formulations=("exact",),
        polyhedral_sets=True,
        problem_requires=("saturation", "output", "time"),
        label="DT static output feedback",
        gain=DESIGNS,
        saturation=USES,
        default_rank=0,
        monotone={**SET_MONOTONE, **U_MAX_MONOTONE},
        monotone_formulations=("exact",),
        solver_size=solver_size,
        variables=VARIABLES,
        time=DISCRETE,
        structures=("output",),
    )
)
