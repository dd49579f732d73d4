"""``dt-theorem4``: Theorem 4 in discrete time, x(k+1) = A(alpha) x(k) + B(alpha) sat(K x(k)).

The paper's future work (issue 18).  One common W = P^-1, the generalized sector condition
of Lemma 1 (Gomes da Silva & Tarbouriech 2005) with R = K W, Z = G W, Y = T^-1 diagonal,
the input region (27) and the lossless containments of the exact formulation (p = 1,
h H^-1 ⪯ W ⪯ s S^-1, :mod:`lmisafe.methods.containment`).  ``dt-theorem4-analysis`` is the
same program with K given (R = K W linear in W).

Variables: W = W' > 0 (n_x x n_x), Y > 0 diagonal (n_u x n_u), Z, R (n_u x n_x).  LMIs:

* (dt-26) [[W, Z', (A_i W + B_i R)'], [Z, 2Y, (B_i Y)'], [A_i W + B_i R, B_i Y, W]] > 0,
  i = 1..N;
* (27) [[W, R_(j)' - Z_(j)'], [R_(j) - Z_(j), mu_0(j)^2]] > 0, j = 1..n_u (as in Theorem 4);
* I ⊆ B: W ⪰ h H^-1;  B ⊆ S: W ⪯ s S^-1 (p = 1).

Then K = R W^-1, G = Z W^-1, P = W^-1, T = Y^-1.

Derivation
----------
Write the loop as x+ = A_cl x + B psi with A_cl = A + B K, psi = psi(Kx) = sat(Kx) - Kx (the
paper's (6)).  Lemma 1 (a pointwise statement about one x and one G): if
x ∈ D_u(G) = {x : |(K - G)_(j) x| <= mu_0(j)} (8), then psi' T (psi + G x) <= 0 (9) for every
diagonal T > 0.  With V(x) = x'Px, ask

    V(x+) - V(x) - 2 psi' T (psi + G x) < 0   for all (x, psi) != 0,

i.e. (the cross term 2 psi'T G x gives the off-diagonal G'T)

    [A_cl, B]' P [A_cl, B] - [[P, G'T], [T G, 2T]] < 0.                               (a)

A Schur complement on P^-1 = W > 0 makes it

    [[P, G'T, A_cl'], [T G, 2T, B'], [A_cl, B, W]] > 0,                               (b)

and the congruence diag(W, Y, I) (W P W = W, W G'T Y = Z', W A_cl' = (A W + B R)',
Y 2T Y = 2Y, Y B' = (B Y)') gives (dt-26), which is affine in (A_i, B_i) and in the
variables.  Then for x ∈ E(P, 1) ⊆ D_u(G) ((27): Schur complement and congruence with P give
P - (K - G)_(j)'(K - G)_(j)/mu_0(j)^2 > 0), (9) holds and (a) gives
V(x+) < V(x) + 2 psi'T(psi + Gx) <= V(x) <= 1 for x != 0: E(P, 1) is invariant and V
decreases strictly along every trajectory inside it (x+ need not be in D_u: only x is).

*Time-varying alpha.*  (dt-26) at the vertices gives it, by convexity, at every
alpha in the simplex (A(alpha), B(alpha) enter affinely; W, R, Z, Y are common), hence (a)
with the same P, G, T for every alpha.  Nothing couples alpha(k) and alpha(k+1): the argument
holds for any sequence alpha(k) in the simplex (arbitrarily fast switching).

*What is certified.*  With I ⊆ B ⊆ S (exact containments, p = 1): for every x(0) ∈ I and
every sequence alpha(k) in the simplex, the sampled saturated loop stays in B = E(P, 1) ⊆ S,
and B ⊆ D_u(G).

*As T -> 0.*  With A_d = I + T A_c + O(T^2), B_d = T B_c + O(T^2), (a) divided by T is the
continuous (26) up to O(T) (the term [A_cl - I, B]' P [A_cl - I, B] is O(T^2) once psi is
rescaled by T); the ZOH design approaches the continuous Theorem 4 (exact) answer, which
``make dt-table`` measures (README).

Verification (P-coordinates, the proof's own statement (a), no inverse; no solver number is
trusted): P > 0, p > 0, T diagonal and T > 0, (a) per vertex as
[[P, G'T], [T G, 2T]] - [A_cl, B]' P [A_cl, B] > 0, (27) at the level p
([[P/p, (K - G)_(j)'], [*, mu_0(j)^2]] > 0), and the semantic I ⊆ B, B ⊆ S, B ⊆ D_u.

References
----------
J. M. Gomes da Silva Jr. and S. Tarbouriech, "Antiwindup design with guaranteed regions of
stability: an LMI-based approach", IEEE Trans. Automat. Control 50(1):106-111, 2005
(the generalized sector condition, discrete time included).  S. Tarbouriech, G. Garcia,
J. M. Gomes da Silva Jr. and I. Queinnec, *Stability and Stabilization of Linear Systems with
Saturating Actuators*, Springer 2011, ch. 3 (discrete-time sector conditions).
Lacerda & Silva, Theorem 4, eqs. (5)-(9), (22)-(28), Lemma 1.
"""

from __future__ import annotations

import operator
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from lmisafe.linalg import matmul as mm
from lmisafe.methods import DESIGNS, DISCRETE, GIVEN, USES, Method, register
from lmisafe.methods.claims import over_alpha
from lmisafe.methods.conditions import Condition, sym
from lmisafe.methods.containment import (
    BARRIER_FIELDS,
    GAIN_FIELD,
    SECTOR_T_FIELD,
    SET_MONOTONE,
    U_MAX_MONOTONE,
    common_w_size,
)
from lmisafe.methods.theorem4 import FIELDS as THEOREM4_FIELDS
from lmisafe.methods.theorem4 import OBJECTIVES as THEOREM4_OBJECTIVES
from lmisafe.methods.theorem4 import VARIABLES, common_w_conditions, common_w_formulate

if TYPE_CHECKING:
    from lmisafe.methods.formulation import Formulation
    from lmisafe.model.problem import Problem

__all__ = ["conditions", "discrete_sector", "discrete_sector_lmi", "dt26_blocks", "formulate"]

FIELDS = {"K": GAIN_FIELD, **BARRIER_FIELDS, "G": THEOREM4_FIELDS["G"], "T": SECTOR_T_FIELD}


def discrete_sector_lmi(
    A: np.ndarray, B: np.ndarray, K: np.ndarray, P: np.ndarray, G: np.ndarray, T: np.ndarray
) -> np.ndarray:
    """The matrix of (a) (module docstring), which must be > 0:
    [[P, G'T], [T G, 2T]] - [A_cl, B]' P [A_cl, B], A_cl = A + B K."""
    M = np.hstack([A + mm(B, K), B])
    GT = mm(G.T, T)
    Phi = np.block([[P, GT], [GT.T, 2 * T]])
    return sym(Phi - mm(M.T, mm(P, M)))


def dt26_blocks(
    A: Any,
    B: Any,
    W: Any,
    R: Any,
    Y: Any,
    Z: Any,
    mul: Callable[[Any, Any], Any],
    *,
    left: Any = None,
    last: Any = None,
    BY: Any = None,
) -> list[list[Any]]:
    """The blocks of (dt-26), [[W, Z', F'], [Z, 2Y, (B Y)'], [F, B Y, W]], F = A W + B R,
    for cvxpy (``mul`` = ``@``) or numpy / Fraction / Bounded arrays (``mul`` =
    :func:`lmisafe.linalg.matmul`).  ``left`` multiplies the third block row (and column)
    and ``last`` replaces its diagonal block: ``sd-theorem4``'s condition between samples
    is the same form with left = S, last = s S (:mod:`lmisafe.methods.sd_theorem4`).
    ``BY`` replaces B Y (a designed anti-windup gain: B~ Y = B Y + R_aw X,
    :mod:`lmisafe.model.loop`)."""
    F = mul(A, W) + mul(B, R)
    BY = mul(B, Y) if BY is None else BY
    if left is not None:
        F, BY = mul(left, F), mul(left, BY)
    return [[W, Z.T, F.T], [Z, 2 * Y, BY.T], [F, BY, W if last is None else last]]


def discrete_sector(
    cp: Any, A: Any, B: Any, W: Any, R: Any, Y: Any, Z: Any, BY: Any = None
) -> tuple[str, Any]:
    """(dt-26) in cvxpy: [[W, Z', (A W + B R)'], [Z, 2Y, (B Y)'], [A W + B R, B Y, W]] > 0
    (``BY`` in place of B Y: :func:`dt26_blocks`)."""
    return "dt-26", cp.bmat(dt26_blocks(A, B, W, R, Y, Z, operator.matmul, BY=BY))


def conditions(v: Mapping[str, Any]) -> list[Condition]:
    """The conditions of ``dt-theorem4`` (module docstring, "Verification"): Theorem 4's
    (exact formulation) with (a) in place of (26)."""
    return common_w_conditions(v, discrete_sector_lmi, "dt-26", discrete=True)


def formulate(problem: Problem, *, reduced: bool = True) -> Formulation:
    """(dt-26), (27) and the exact containments in cvxpy (Theorem 4's program with (dt-26) in
    place of (26)); objective from ``design.objective``.  ``reduced``: the containments'
    n_x-block form (default) or the full one (:mod:`lmisafe.methods.containment`)."""
    return common_w_formulate(problem, discrete_sector, reduced=reduced)


def solver_size(problem: Problem) -> tuple[int, list[int]]:
    """(m, PSD cone orders): as Theorem 4's, with (2 n_x + n_u)-order cones per vertex."""
    m, cones = common_w_size(problem)
    n, nu, N = problem.n_x, problem.n_u, problem.N
    return m, [2 * n + nu] * N + cones[N:]


def certified(formulation: str, vertices: int) -> str:
    """The claim, with only the uncertainty clause that applies (:mod:`~lmisafe.methods.claims`)."""
    return (
        f"For every initial state in I = E(H, h) {over_alpha(vertices, True, 'k')}, the "
        "discrete-time saturated loop x(k+1) = A(alpha(k)) x(k) + B(alpha(k)) sat(K x(k)) "
        "stays in B = E(P, p), along which x'Px decreases strictly; I ⊆ B ⊆ S and "
        "B ⊆ D_u(G), where the sector condition (9) holds."
    )


for _name, _title, _requires, _label, _gain, _rank in (
    (
        "dt-theorem4",
        "Discrete-time Theorem 4: (dt-26), (27), exact containments, common W",
        ("saturation", "time"),
        "DT Theorem 4",
        DESIGNS,
        0,
    ),
    (
        "dt-theorem4-analysis",
        "Discrete-time Theorem 4's LMIs with the gain K given",
        ("saturation", "controller", "time"),
        "DT Theorem 4, K given",
        GIVEN,
        0,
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
            objectives=THEOREM4_OBJECTIVES,  # every objective, as Theorem 4
            formulations=("exact",),
            polyhedral_sets=True,
            problem_requires=_requires,
            label=_label,
            gain=_gain,
            saturation=USES,
            default_rank=_rank,
            monotone={**SET_MONOTONE, **U_MAX_MONOTONE},
            monotone_formulations=("exact",),
            solver_size=solver_size,
            variables=VARIABLES,
            time=DISCRETE,
            alpha_varying=True,
            structures=("state", "output-given") if _gain == GIVEN else ("state",),
            analysis="dt-theorem4-analysis" if _gain == DESIGNS else None,
            disturbances=True,
        )
    )
