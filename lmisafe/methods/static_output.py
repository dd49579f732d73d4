"""``static-output``: co-design of a static output feedback u = sat(K y), y = C x, and a barrier.

The plant (7) is measured through y = C x (``output: {C}``, C of full row rank) and the
controller applies u = sat(K y), K (n_u x n_y) to design.  In the state the loop is the
paper's (7) with the state gain K C, so Theorem 4 applies with R = K C W.  That is not
linear in (K, W); it is with the structure

    C W = M C   (then R = K M C = L C, L = K M, and K = L M^-1),

imposed through the parametrization W = Q^-1 blkdiag(W1, W2) Q^-T, Q = [C; N'], N an
orthonormal basis of null(C), which is exactly the set of W > 0 with C W = M C (both
directions proved in :mod:`lmisafe.methods.structures`; no equality constraint), with
M = W1 (C C')^-1.  Variables: W1, W2 symmetric, L (n_u x n_y), Z (n_u x n_x) free, Y > 0
diagonal.  LMIs: Theorem 4's, written once in :func:`lmisafe.methods.theorem4.common_w_formulate`
on (W, R = L C):

* (26) [[He(A_i W + B_i L C), B_i Y - Z'], [*, -2Y]] < 0, i = 1..N;
* (27) [[W, (L C - Z)_(j)'], [*, mu_0(j)^2]] > 0, j = 1..n_u;
* the containments I ⊆ B ⊆ S (:class:`lmisafe.methods.containment.SetContainment`: every set
  kind), and (22)-(25) in the paper formulation.

Then K = L (C C') W1^-1, P = W^-1, G = Z W^-1, T = Y^-1, and since K C W = L C = R the point
satisfies Theorem 4's LMIs for the state gain K C.  Z is free: G is a multiplier of Lemma 1's
proof, not part of the controller (``lmisafe.methods.structures``: structuring it would only
shrink the feasible set).  The barrier is common to every alpha, so what is certified holds
for time-varying alpha(t), as Theorem 4's.

Conservatism.  C W = M C is a sufficient condition; on Example 2 with y = x1 no common
quadratic barrier exists for any K (issue 28: the eight vertices admit no common Lyapunov
matrix under position feedback), so the program is infeasible and the design ends with a
checked Farkas certificate of it.  ``static-output-dilated`` (vertex barriers) is the
alternative there.

Verification (no solver number trusted): the certificate stores the output gain
``controller.K_output`` and the state gain ``controller.K``.  The conditions are Theorem 4's
(:func:`lmisafe.methods.theorem4.conditions`, any formulation) with the gain
K_output C computed from the stored K_output and the embedded C (exactly in ``--exact``,
with a rigorous bound in float mode): the controller as implemented, u = sat(K_output C x).
The condition ``K = K_output C`` checks that the stored state gain (which simulate and
plot read) is that product: every entry the float nearest to the exact rational product,
i.e. exactly the product whenever it is a float (a C of zeros and ones, as y = x1).

References
----------
Lacerda & Silva, Theorem 4, Lemma 1.  C. A. R. Crusius and A. Trofino, "Sufficient LMI
conditions for output feedback control problems", IEEE TAC 44(5):1053-1057, 1999.
Tarbouriech, Garcia, Gomes da Silva & Queinnec, *Stability and Stabilization of Linear
Systems with Saturating Actuators*, Springer 2011, ch. 3 (static output feedback under
saturation with the generalized sector condition).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from fractions import Fraction
from typing import Any

import numpy as np

from lmisafe.linalg import Bounded
from lmisafe.linalg import matmul as mm
from lmisafe.methods import DESIGNS, USES, Field, Method, register
from lmisafe.methods.claims import CONVERGES, over_alpha
from lmisafe.methods.conditions import Condition, scalar
from lmisafe.methods.containment import SET_MONOTONE, U_MAX_MONOTONE, common_w_size
from lmisafe.methods.theorem4 import EXACT_FIELDS, FIELDS, VARIABLES, formulate
from lmisafe.methods.theorem4 import conditions as theorem4_conditions
from lmisafe.model.loop import output_state_gain

__all__ = ["K_OUTPUT_FIELD", "output_conditions", "output_gain_condition"]

#: The output gain u = K y (n_u x n_y): rows like an input, columns like an output (not
#: scaled, :mod:`lmisafe.methods.scaling`).
K_OUTPUT_FIELD = Field("controller.K_output", ("nu", "ny"), units=("u", "y"))


def _float(x: Any) -> float:
    """The stored float of a value read by verify (Bounded, Fraction or float)."""
    return float(x.v) if isinstance(x, Bounded) else float(x)


def output_gain_condition(K: Any, K_output: Any, C: Any) -> Condition:
    """The stored state gain is K_output C: each entry the float nearest to the exact
    product of the stored numbers (:func:`lmisafe.model.loop.output_state_gain`, exactly the
    product whenever that is a float)."""
    f = np.vectorize(_float, otypes=[float])
    want = output_state_gain(f(np.asarray(K_output)), f(np.asarray(C)))
    gap = float(np.max(np.abs(f(np.asarray(K)) - want), initial=0.0))
    one = 1 + 0 * np.asarray(K).flat[0]  # 1 in the values' number type
    return Condition(
        "K = K_output C", "output", "scalar", scalar(one * Fraction(-gap) if gap else one)
    )


def output_conditions(
    v: Mapping[str, Any], base: Callable[[Mapping[str, Any]], list[Condition]]
) -> list[Condition]:
    """``base``'s conditions (Theorem 4's, or its discrete-time form's) on the implemented
    state gain K_output C, then ``K = K_output C`` (module docstring)."""
    Kc = mm(np.asarray(v["K_output"]), np.asarray(v["C"]))
    out = base({**v, "K": Kc})
    out.append(output_gain_condition(v["K"], v["K_output"], v["C"]))
    return out


def conditions(v: Mapping[str, Any]) -> list[Condition]:
    """Theorem 4's conditions for u = sat(K_output C x), and K = K_output C."""
    return output_conditions(v, theorem4_conditions)


def certified(formulation: str, vertices: int) -> str:
    """The claim of a valid certificate (module docstring)."""
    return (
        f"For every initial state in I {over_alpha(vertices, common=True)}, the saturated "
        f"closed loop (7) with the static output feedback u = sat(K y), y = C x, stays in "
        f"B = E(P, p) {CONVERGES}; I ⊆ B ⊆ S and B ⊆ D_u (27), where the sector condition "
        "(9) holds."
    )


register(
    Method(
        "static-output",
        "Static output feedback co-design u = sat(K y): Theorem 4 with C W = M C, K = L M^-1",
        {**FIELDS, "K_output": K_OUTPUT_FIELD},
        conditions,
        formulate,
        certified,
        objectives=("max-trace", "max-logdet", "max-h", "feasibility"),
        formulations=("paper", "exact"),
        polyhedral_sets=True,
        fields_by_formulation={"exact": {**EXACT_FIELDS, "K_output": K_OUTPUT_FIELD}},
        problem_requires=("saturation", "output"),
        label="static output feedback",
        gain=DESIGNS,
        saturation=USES,
        default_rank=0,
        monotone={**SET_MONOTONE, **U_MAX_MONOTONE},
        monotone_formulations=("paper", "exact"),
        solver_size=common_w_size,
        variables=VARIABLES,
        structures=("output",),
    )
)
