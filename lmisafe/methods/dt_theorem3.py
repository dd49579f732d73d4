"""``dt-theorem3``: a barrier for a given gain K in discrete time, no saturation (Theorem 3 style).

Problem P1 for x(k+1) = A_cl(alpha) x(k), A_cl(alpha) = A(alpha) + B(alpha) K, alpha constant:
a parameter-dependent barrier B(alpha) = E(P(alpha), 1), P(alpha) = sum_i alpha_i P_i, by the
discrete-time robust stability condition of de Oliveira, Bernussou & Geromel (1999).

Variables: P_i = P_i' > 0 (one per vertex), X (n_x x n_x, common).  With
A_cl,i = A_i + B_i K, the LMIs (p = 1, exact containments) are

* (dt-L_i) [[P_i, A_cl,i' X'], [X A_cl,i, X + X' - P_i]] > 0, i = 1..N;
* I ⊆ E(P_i, 1): g H - P_i ⪰ 0 with g = 1/h;   E(P_i, 1) ⊆ S: P_i - S/s ⪰ 0, i = 1..N.

All are linear in (P_i, X) (K is given) and affine in (A_i, B_i, P_i), so the vertex LMIs give
them at every alpha with P(alpha).

Derivation
----------
At one alpha write A = A_cl(alpha), P = P(alpha).  (dt-L) implies X + X' - P ≻ 0, hence X is
nonsingular; (X - P)' P^-1 (X - P) ⪰ 0 gives X P^-1 X' ⪰ X + X' - P ≻ 0, i.e.
(X + X' - P)^-1 ⪰ X'^-1 P X^-1.  The Schur complement of (dt-L) on its (2, 2) block is
P - A'X'(X + X' - P)^-1 X A ≻ 0, and with the bound above
P - A'P A ⪰ P - A'X'(X + X' - P)^-1 X A ≻ 0: V(x) = x'P x strictly decreases along
x(k+1) = A x(k), so every level set E(P, c) is invariant.  The containments at the vertices
give H/h ⪰ P(alpha) ⪰ S/s, i.e. I ⊆ B(alpha) ⊆ S, for every alpha.  P depends on alpha: for a
time-varying alpha(k) the next step's barrier is another one, and nothing is claimed.

*Why the slack.*  The vertex-wise Lyapunov inequalities P_i - A_cl,i'P_i A_cl,i ≻ 0 do not
give the one at alpha with P(alpha) (the product A'P A is not affine in alpha); the common X
is what makes the condition affine (de Oliveira et al. 1999, Theorem 1).  With X = P_i = P
(a common P) (dt-L) is the Schur form of the common quadratic Lyapunov condition, so this is
never worse than a common P.

Objectives: ``feasibility``; ``max-h`` (minimize g = 1/h: the largest initial level; the
certificate's ``problem.initial.h`` is 1/g rounded down, which only relaxes I ⊆ B);
``max-trace`` (as in Theorem 3: minimize sum_i trace P_i, the linear surrogate of large sets).

Verification (solver-free, float and exact): p = 1, P_i symmetric > 0, (dt-L_i) per vertex with
the stored X and K, I ⊆ E(P_i, 1) ⊆ S per vertex, and the stored K is the given K.

References
----------
M. C. de Oliveira, J. Bernussou and J. C. Geromel, "A new discrete-time robust stability
condition", Systems & Control Letters 37(4):261-265, 1999.  Lacerda & Silva, Theorem 3 and
problem P1.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from lmisafe.linalg import matmul as mm
from lmisafe.methods import DISCRETE, GIVEN, IGNORES, Field, Method, register
from lmisafe.methods.claims import over_alpha
from lmisafe.methods.conditions import (
    Condition,
    containment_conditions,
    given_gain_condition,
    scalar,
    sym,
)
from lmisafe.methods.containment import GAIN_FIELD
from lmisafe.methods.pd_dilated import _is_one

if TYPE_CHECKING:
    from lmisafe.methods.formulation import AuxSolve, Formulation
    from lmisafe.model.problem import Problem

__all__ = ["conditions", "formulate", "slack_lmi"]

FIELDS = {
    "K": GAIN_FIELD,
    "P_vertices": Field(
        "barrier.P_vertices", ("nx", "nx"), per_vertex=True, symmetric=True, units=("x*", "x*")
    ),
    "p": Field("barrier.p", (), units=()),
    # X A_cl must transform like P: X~ = T'X T
    "X_slack": Field("variables.X_slack", ("nx", "nx"), units=("x*", "x*")),
}


def slack_lmi(A: np.ndarray, B: np.ndarray, K: np.ndarray, P: np.ndarray, X: np.ndarray) -> Any:
    """The matrix of (dt-L): [[P, A_cl'X'], [X A_cl, X + X' - P]] (must be > 0)."""
    XA = mm(X, A + mm(B, K))
    return sym(np.block([[P, XA.T], [XA, X + X.T - P]]))


def conditions(v: Mapping[str, Any]) -> list[Condition]:
    """The conditions of ``dt-theorem3`` (module docstring, "Verification")."""
    K, Ps, p, X = v["K"], v["P_vertices"], v["p"], v["X_slack"]
    one = 1 + 0 * p
    out = [Condition("p = 1", "12", "scalar", scalar(one if _is_one(p) else -one))]
    for i, P in enumerate(Ps):
        out.append(Condition(f"P_i > 0 vertex {i + 1}", "12", "lmi", sym(P)))
    for i, (A, B, P) in enumerate(zip(v["A"], v["B"], Ps, strict=True)):
        out.append(Condition(f"(dt-L) vertex {i + 1}", "dt-L", "lmi", slack_lmi(A, B, K, P, X)))
    for i, P in enumerate(Ps):
        out += containment_conditions(v, P, one, tag=f"vertex {i + 1}")
    if "K_given" in v:
        out.append(given_gain_condition(K, v["K_given"], one))
    return out


def formulate(problem: Problem) -> Formulation:
    """(dt-L_i) and the containments in cvxpy, P_i and X the variables, K a Parameter."""
    import cvxpy as cp

    from lmisafe.methods.containment import round_down
    from lmisafe.methods.formulation import Formulation, scalar_value, sym_value

    n, nu, N = problem.n_x, problem.n_u, problem.N
    obj = problem.design.objective
    f = Formulation(problem.method, problem)
    Ps = [f.var(f"P{i + 1}", (n, n), symmetric=True) for i in range(N)]
    X = f.var("X", (n, n))
    Ks = f.param("K", (nu, n))
    H = f.param("H", (n, n), symmetric=True)
    S_s = f.param("S_over_s", (n, n), symmetric=True)
    g = f.var("g") if obj == "max-h" else None
    inv_h = f.param("inv_h", nonneg=True) if g is None else None
    for i, (A, B, P) in enumerate(zip(problem.A, problem.B, Ps, strict=True)):
        XA = X @ A + (X @ B) @ Ks
        f.lmi(f"(dt-L) vertex {i + 1}", cp.bmat([[P, XA.T], [XA, X + X.T - P]]), decrease=True)
    for i, P in enumerate(Ps):
        f.lmi(f"I ⊆ B_i vertex {i + 1} (H/h - P_i)", (g if g is not None else inv_h) * H - P)
        f.lmi(f"B_i ⊆ S vertex {i + 1} (P_i - S/s)", P - S_s)
    if g is not None:
        f.objective = cp.Minimize(g)
    elif obj == "max-trace":
        f.objective = cp.Minimize(sum(cp.trace(P) for P in Ps))

    def set_data(pr: Problem) -> None:
        assert pr.K is not None
        Ks.value = pr.K
        H.value = pr.H
        S_s.value = pr.S / pr.s
        if inv_h is not None:
            inv_h.value = 1.0 / pr.h

    def extract(pr: Problem, _aux: AuxSolve | None) -> dict[str, Any]:
        assert pr.K is not None
        out: dict[str, Any] = {
            "controller": {"K": np.array(pr.K, dtype=float)},
            "barrier": {"P_vertices": [sym_value(P.value) for P in Ps], "p": 1.0},
            "variables": {"X_slack": np.asarray(X.value, dtype=float).reshape(n, n)},
        }
        if g is not None:
            gv = scalar_value(g)
            if not (gv > 0 and np.isfinite(gv)):
                raise ValueError(f"the solver's 1/h = {gv!r} is not positive")
            out["problem_changes"] = {"h": round_down(1.0 / gv)}
        return out

    return f.complete(problem, set_data, extract)


def solver_size(problem: Problem) -> tuple[int, list[int]]:
    """(m, PSD cone orders): the N P_i, X, g; per vertex one cone of order 2 n_x and two of
    order n_x."""
    n, N = problem.n_x, problem.N
    return N * (n * (n + 1) // 2) + n * n + 1, [2 * n] * N + [n] * (2 * N)


def certified(formulation: str, vertices: int) -> str:
    """``dt-theorem3``'s claim: per constant alpha (:mod:`~lmisafe.methods.claims`)."""
    return (
        f"For every initial state in I = E(H, h) {over_alpha(vertices, False, 'k')}, the "
        "discrete-time loop x(k+1) = (A(alpha) + B(alpha) K) x(k) (no saturation: u = Kx) "
        "leaves B(alpha) = E(P(alpha), 1), P(alpha) = sum_i alpha_i P_i, invariant, with "
        "x'P(alpha)x strictly decreasing and I ⊆ B(alpha) ⊆ S. Nothing is claimed for "
        "saturated inputs."
    )


register(
    Method(
        "dt-theorem3",
        "Discrete-time barrier for a given K without saturation: vertex P_i, common slack X "
        "(de Oliveira, Bernussou & Geromel 1999)",
        FIELDS,
        conditions,
        formulate,
        certified,
        objectives=("feasibility", "max-h", "max-trace"),
        formulations=("exact",),
        problem_requires=("controller", "time"),
        label="DT Theorem 3, K given",
        gain=GIVEN,
        saturation=IGNORES,
        default_rank=0,
        solver_size=solver_size,
        time=DISCRETE,
        alpha_varying=False,
    )
)
