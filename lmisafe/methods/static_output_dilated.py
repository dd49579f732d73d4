"""``static-output-dilated``: u = sat(K y) with vertex-dependent barriers W_i (constant alpha).

One common W is too little for some plants measured through an output: Example 2 with
y = x1 admits no common quadratic barrier for any K (``static-output`` proves its program
infeasible).  The dilated LMIs of ``pd-dilated`` (:mod:`lmisafe.methods.pd_dilated`) carry
the gain on a common slack G instead of on W, so the barrier may depend on the vertex:
W(alpha) = sum_i alpha_i W_i, with K_s = L G^-1 the state gain.

Which structure, and why.  The state gain of u = sat(K y) is K_s = K C, so L = K C G.  The
structure is put on the *slack*, not on the barriers:

    C G = M C   (then L = K M C = L_y C,  K = L_y M^-1),

through G = Q^-1 [[G1, 0], [G3, G2]] Q^-T, Q = [C; N'] (N an orthonormal basis of null(C)),
which is exactly the set of G with C G = M C, M = G1 (C C')^-1 (both directions in
:mod:`lmisafe.methods.structures`; G is not symmetric, hence the free block G3).  Structuring
G rather than the W_i is what dilation buys: the W_i stay free per vertex (the barrier's
shape is not restricted at all), and only the common slack, which enters the proof through
the congruence that eliminates it, carries the output constraint.  G + G' > 0 (from the
(3, 3) block of (D_i)) makes G1 + G1' = C (G + G') C' > 0, so G1 and M are invertible.  The
sector multipliers J_i stay free (G_s(alpha) = J(alpha) G^-1 is a multiplier of Lemma 1,
not implemented by the controller).

LMIs (``pd-dilated``'s, written once in :func:`lmisafe.methods.pd_dilated.formulate`, which
asks the structure :func:`lmisafe.methods.structures.dilated_slack`): with
F_i = A_i G + B_i L_y C,

* (D_i) [[He(F_i), B_i Y - J_i', W_i - G' + xi F_i], [*, -2Y, -xi J_i],
  [*, *, -xi (G + G')]] < 0, i = 1..N;
* (U_ij) [[G + G' - W_i, (L_y C - J_i)_(j)'], [*, mu_0(j)^2]] > 0;
* I ⊆ E(W_i^-1, 1) ⊆ S at every vertex (:class:`~lmisafe.methods.containment.VertexContainment`).

Then K = L_y (C C') G1^-1 and K C G = L_y M^-1 M C = L_y C = L: the point satisfies
``pd-dilated``'s LMIs for the state gain K C, whose derivation (module docstring there) gives,
for every *constant* alpha, the invariance of B(alpha) = E(W(alpha)^-1, 1) under the saturated
loop with u = sat(K C x), I ⊆ B(alpha) ⊆ S and B(alpha) ⊆ D_u(G_s(alpha)).  Nothing is
claimed for a time-varying alpha (the barrier depends on it).  xi is fixed per program
and searched for max-h as in ``pd-dilated``, from XI_START = 0.25 over XI_SEARCH (an
"infeasible" speaks of the program at XI_START only).

Reference value (issue 28): Example 2 with y = x1, max-h: h = 0.4157 at K = -0.0624 (the
best over K of this class is about 0.4729 at K = 0.03; full-state feedback 0.794).

Verification: ``pd-dilated``'s conditions with K := K_output C computed from the stored
numbers (every LMI with L := K C G), and K = K_output C
(:func:`lmisafe.methods.static_output.output_conditions`).

References
----------
Lacerda & Silva, Theorem 4, Lemma 1.  U. Shaked, IEEE TAC 46(4), 2001; Y. Ebihara and
T. Hagiwara, Automatica 40(11), 2004 (dilated LMIs).  Crusius & Trofino, IEEE TAC 44(5),
1999 (C G = M C).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from lmisafe.methods import DESIGNS, USES, Method, register
from lmisafe.methods.claims import over_alpha
from lmisafe.methods.conditions import Condition
from lmisafe.methods.pd_dilated import FIELDS, VARIABLES, XI_GRID, solver_size
from lmisafe.methods.pd_dilated import conditions as dilated_conditions
from lmisafe.methods.pd_dilated import formulate as dilated_formulate
from lmisafe.methods.static_output import K_OUTPUT_FIELD, output_conditions

if TYPE_CHECKING:
    from lmisafe.methods.formulation import Formulation
    from lmisafe.model.problem import Problem

#: xi of the first solve: the best on Example 2 with y = x1 (h(xi) is flat near it:
#: 0.4149, 0.4155, 0.4156, 0.4149 at xi = 0.22, 0.25, 0.27); pd-dilated's 0.046 is where
#: the program is numerically hardest here (Clarabel fails on it).
XI_START = 0.25
#: The max-h line search: pd-dilated's grid and the neighbourhood of XI_START.
XI_SEARCH = tuple(sorted({*XI_GRID, 0.15, 0.2, 0.3, 0.5}))


def formulate(problem: Problem) -> Formulation:
    """``pd-dilated``'s program with the output structure (module docstring), xi from
    XI_START, searched over XI_SEARCH for max-h."""
    return dilated_formulate(problem, xi_start=XI_START, xi_grid=XI_SEARCH)


def conditions(v: Mapping[str, Any]) -> list[Condition]:
    """``pd-dilated``'s conditions for u = sat(K_output C x), and K = K_output C."""
    return output_conditions(v, dilated_conditions)


def certified(formulation: str, vertices: int) -> str:
    """The claim: per constant alpha (module docstring)."""
    return (
        f"For every initial state in I {over_alpha(vertices, common=False)}, the saturated "
        "closed loop (7) with the static output feedback u = sat(K y), y = C x, leaves "
        "B(alpha) = E(W(alpha)^-1, 1), W(alpha) = sum_i alpha_i W_i, invariant and converges "
        "to the origin, with I ⊆ B(alpha) ⊆ S and B(alpha) ⊆ D_u(G_s(alpha)) (dilated LMIs "
        "checked at the vertices with L = K C G); every trajectory from I stays in S."
    )


register(
    Method(
        "static-output-dilated",
        "Static output feedback u = sat(K y) with vertex barriers W_i (dilated, C G = M C)",
        {**FIELDS, "K_output": K_OUTPUT_FIELD},
        conditions,
        formulate,
        certified,
        objectives=("max-h", "max-trace", "feasibility"),
        formulations=("exact",),
        polyhedral_sets=True,
        problem_requires=("saturation", "output"),
        label="static output, dilated W_i",
        gain=DESIGNS,
        saturation=USES,
        default_rank=None,
        solver_size=solver_size,
        variables=VARIABLES,
        alpha_varying=False,
        scalar_search=True,
        structures=("output",),
    )
)
