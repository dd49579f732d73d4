"""Theorem 3 with OP1 (21): a barrier for a given gain K, no saturation (problem P1 for (3)).

Variables (paper's names): P_i = P_i' > 0, one per vertex i = 1..N; X1, X2 (n_x x n_x,
common to all vertices); sigma1, sigma2 > 0 and p.  With A_cl,i = A_i + B_i K, the LMIs are

* (14) sigma2 H - P_i > 0, i = 1..N,         (15) p - sigma2 h > 0,
* (16) P_i - sigma1 S > 0, i = 1..N,         (17) sigma1 s - p > 0,
* (18) [[X1 + X1', -P_i - X1 A_cl,i + X2'], [*, -X2 A_cl,i - A_cl,i' X2']] > 0, i = 1..N.

Then, for every (time-invariant) alpha in the simplex, B(alpha) = E(P(alpha), p) with
P(alpha) = sum_i alpha_i P_i is invariant for the closed loop (3) and I ⊆ B(alpha) ⊆ S.
Unlike Theorem 4, sigma1 enters linearly here (P_i is a variable, not W = P^-1), so it is a
decision variable and ``design.sigma1`` is not used.

Normalization (an addition of lmisafe, lossless): (14)-(18) are homogeneous of degree one
in (P_i, X1, X2, sigma1, sigma2, p), and p > sigma2 h > 0, so any strict solution divided by
p is one with p = 1 (and with a margin eps, the p = 1 program with margin eps / p).  We fix
p = 1 (a constant of the program, stored as barrier.p = 1), which also fixes the otherwise
arbitrary scale of the solver's answer.  Objectives:

* ``feasibility`` (the paper's Theorem 3): any point with p = 1.
* ``max-trace`` (an enlarging objective of lmisafe, the analogue of OP2 (28)): minimize
  sum_i trace(P_i) with p = 1, i.e. make every E(P_i, 1) large.  (OP2's trace(W) =
  trace(P^-1) cannot be maximized convexly when P_i is the variable; trace(P_i) is the
  linear surrogate.)  The minimum is bounded below by (16): P_i > sigma1 S, sigma1 s > 1.

OP1 (21), Remark 1: given the P_i, V = argmin trace(V) s.t. V - P_i >= 0 for all i, so that
E(V, p) ⊆ ∩_i E(P_i, p) = ∩_alpha E(P(alpha), p).  It is solved after the main program as
part of this method's extraction (a tiny second SDP, :func:`op1`, solved by the caller's
:data:`~lmisafe.methods.formulation.AuxSolve`: the solve policy's); at its optimum some
V - P_i is singular, so V is lifted by a small multiple of I (recorded) to make V - P_i >= 0
decidable in floating point and exactly.

Verification (solver-free, float and exact): P_i = P_i' > 0, sigma1, sigma2, p > 0, (14)-(18) at
every vertex with the stored X1, X2 (a vertex-wise Lyapunov inequality A_cl,i'P_i +
P_i A_cl,i < 0 is not enough for the parameter-dependent P(alpha): the common slack
variables are what proves (20) for every alpha), V - P_i >= 0 (OP1's claim), the per-vertex
containments I ⊆ E(P_i, p) ⊆ S and that the stored K is the given K.

References
----------
M. J. Lacerda and F. A. Silva, "Safe control design for uncertain linear systems under input
saturation using Lyapunov barrier functions", Theorem 3, eqs. (14)-(20), Remark 1, OP1 (21).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from lmisafe.linalg import matmul as mm
from lmisafe.methods import GIVEN, IGNORES, Field, Method, register
from lmisafe.methods.claims import over_alpha
from lmisafe.methods.conditions import (
    Condition,
    containment_conditions,
    given_gain_condition,
    scalar,
    sym,
)

if TYPE_CHECKING:
    from lmisafe.methods.formulation import AuxSolve, Formulation
    from lmisafe.model.problem import Problem

__all__ = ["conditions", "formulate", "op1", "slack_lmi"]

FIELDS = {
    "K": Field("controller.K", ("nu", "nx"), units=("u", "x*")),
    "P_vertices": Field("barrier.P_vertices", ("nx", "nx"), per_vertex=True, units=("x*", "x*")),
    "p": Field("barrier.p", (), units=()),
    "V": Field("barrier.V", ("nx", "nx"), units=("x*", "x*")),
    # (18) is mapped by the congruence diag(T, T): X1, X2 = T^-T X~ T^-1, like P_i
    "X1": Field("variables.X1", ("nx", "nx"), units=("x*", "x*")),
    "X2": Field("variables.X2", ("nx", "nx"), units=("x*", "x*")),
    "sigma1": Field("multipliers.sigma1", (), units=()),
    "sigma2": Field("multipliers.sigma2", (), units=()),
}
#: The solver's variables beyond FIELDS (none: X1, X2 are read by the conditions).
VARIABLES: dict[str, Field] = {}

#: OP1's V is lifted so that min_i lambda_min(V - P_i) is at least this times ||V||_2.
OP1_LIFT = 1e-9


def slack_lmi(Acl: np.ndarray, P: np.ndarray, X1: np.ndarray, X2: np.ndarray) -> np.ndarray:
    """The matrix of (18) for one vertex (must be > 0); exact for Fraction arrays.

    [[X1 + X1', -P - X1 A_cl + X2'], [*, -X2 A_cl - A_cl' X2']].  Pre/post-multiplying the
    alpha-combination (20) by [A_cl(alpha) x; x] gives -x'(A_cl'P + P A_cl)x > 0.
    """
    off = -P - mm(X1, Acl) + X2.T
    M = np.block([[X1 + X1.T, off], [off.T, -mm(X2, Acl) - mm(Acl.T, X2.T)]])
    return sym(M)


def symmetric_condition(name: str, M: np.ndarray, one: Any) -> Condition:
    """M must be exactly symmetric (1x1 matrix: minus the largest |M - M'| entry, else 1).

    Needed because (18) uses P_i itself, not its symmetric part: with P_i != P_i' the
    congruence of the proof bounds x'A_cl'P_i x, which is not the derivative of x'P_i x / 2.
    """
    worst = max(abs(x) for x in np.asarray(M - M.T).ravel())
    return Condition(name, "14", "scalar", scalar(-worst if worst else one))


def conditions(v: Mapping[str, Any]) -> list[Condition]:
    """Theorem 3's conditions (14)-(18) at every vertex, OP1's V >= P_i, containments."""
    Ps, p, K, X1, X2 = v["P_vertices"], v["p"], v["K"], v["X1"], v["X2"]
    s1, s2, V = v["sigma1"], v["sigma2"], v["V"]
    H, h, S, s = v["H"], v["h"], v["S"], v["s"]
    one = 1 + 0 * p
    out = [
        Condition("sigma1 > 0", "17", "scalar", scalar(s1)),
        Condition("sigma2 > 0", "15", "scalar", scalar(s2)),
        Condition("p > 0", "12", "scalar", scalar(p)),
        Condition("(15) p - sigma2 h > 0", "15", "scalar", scalar(p - s2 * h)),
        Condition("(17) sigma1 s - p > 0", "17", "scalar", scalar(s1 * s - p)),
    ]
    for i, (A, B, P) in enumerate(zip(v["A"], v["B"], Ps, strict=True)):
        tag = f"vertex {i + 1}"
        out.append(symmetric_condition(f"P_i symmetric {tag}", P, one))
        out.append(Condition(f"P_i > 0 {tag}", "14", "lmi", sym(P)))
        out.append(Condition(f"(14) sigma2 H - P_i > 0 {tag}", "14", "lmi", sym(s2 * H - P)))
        out.append(Condition(f"(16) P_i - sigma1 S > 0 {tag}", "16", "lmi", sym(P - s1 * S)))
        out.append(Condition(f"(18) {tag}", "18", "lmi", slack_lmi(A + mm(B, K), P, X1, X2)))
    for i, P in enumerate(Ps):
        out.append(
            Condition(f"OP1 V - P_i >= 0 vertex {i + 1}", "21", "semantic", sym(V - P), False)
        )
    for i, P in enumerate(Ps):
        out += containment_conditions(v, P, p, tag=f"vertex {i + 1}")
    if "K_given" in v:
        out.append(given_gain_condition(K, v["K_given"], one))
    else:  # theorem3 needs a given K; a certificate without one proves nothing about P1
        out.append(Condition("K is the given K", "P1", "scalar", scalar(-one)))
    return out


def op1(
    P_vertices: Sequence[np.ndarray], solve: AuxSolve, solver: str = "clarabel"
) -> tuple[np.ndarray, dict]:
    """OP1 (21): V = argmin trace(V) s.t. V - P_i >= 0, i = 1..N, then lifted.

    Parameters
    ----------
    P_vertices : sequence of ndarray
        The P_i.
    solve : AuxSolve
        Solves the SDP and says whether it returned a usable point (the solve policy's
        :func:`lmisafe.solving.policy.solve_auxiliary`; methods do not read solver statuses).
    solver : str
        The problem's ``solver.name``, passed on to ``solve``.

    Returns
    -------
    V : ndarray
        Symmetric, with min_i lambda_min(V - P_i) >= OP1_LIFT * ||V||_2 > 0.
    info : dict
        ``status`` (the SDP's, or ``fallback`` when it returned nothing: then
        V = max_i lambda_max(P_i) I, which dominates every P_i but is not least-trace),
        ``trace`` (of the SDP's V), ``lift`` (the multiple of I added).

    References
    ----------
    Lacerda & Silva, Remark 1 and OP1 (21).
    """
    import cvxpy as cp

    n = P_vertices[0].shape[0]
    Vv = cp.Variable((n, n), symmetric=True, name="V")
    cons = [Vv - P >> 0 for P in P_vertices]
    prob = cp.Problem(cp.Minimize(cp.trace(Vv)), cons)
    V: np.ndarray | None = None
    usable, status = solve(prob, solver)
    if usable and Vv.value is not None:
        a = np.asarray(Vv.value, dtype=float)
        V = (a + a.T) / 2.0
    sdp_trace = float(np.trace(V)) if V is not None else None
    if V is None or not np.all(np.isfinite(V)):
        status = "fallback"
        V = max(float(np.linalg.eigvalsh(P).max()) for P in P_vertices) * np.eye(n)
    worst = min(float(np.linalg.eigvalsh(V - P).min()) for P in P_vertices)
    target = OP1_LIFT * float(np.linalg.norm(V, 2))
    lift = max(0.0, target - worst)
    V = V + lift * np.eye(n)
    return V, {"status": status, "trace": sdp_trace, "lift": lift}


def formulate(problem: Problem) -> Formulation:
    """Theorem 3's LMIs (14)-(18) in cvxpy, p = 1, objective feasibility or min sum tr P_i."""
    import cvxpy as cp

    from lmisafe.methods.formulation import Formulation, scalar_value, sym_value

    n, nu, N = problem.n_x, problem.n_u, problem.N
    f = Formulation(problem.method, problem)
    Ps = [f.var(f"P{i + 1}", (n, n), symmetric=True) for i in range(N)]
    X1 = f.var("X1", (n, n))
    X2 = f.var("X2", (n, n))
    sigma1 = f.var("sigma1")
    sigma2 = f.var("sigma2")
    p = 1.0  # normalization: the LMIs are homogeneous (module docstring), so p is fixed
    h = f.param("h", nonneg=True)
    H = f.param("H", (n, n), symmetric=True)
    s = f.param("s", nonneg=True)
    S = f.param("S", (n, n), symmetric=True)
    K = f.param("K", (nu, n))

    f.scalar("sigma1 > 0", sigma1)
    f.scalar("sigma2 > 0", sigma2)
    f.scalar("(15) p - sigma2 h", p - sigma2 * h)
    f.scalar("(17) sigma1 s - p", sigma1 * s - p)
    for i, (A, B, P) in enumerate(zip(problem.A, problem.B, Ps, strict=True)):
        tag = f"vertex {i + 1}"
        Acl = A + B @ K
        f.lmi(f"P_i > 0 {tag}", P)
        f.lmi(f"(14) {tag}", sigma2 * H - P)
        f.lmi(f"(16) {tag}", P - sigma1 * S)
        off = -P - X1 @ Acl + X2.T
        f.lmi(
            f"(18) {tag}",
            cp.bmat([[X1 + X1.T, off], [off.T, -X2 @ Acl - Acl.T @ X2.T]]),
            decrease=True,
        )
    if problem.design.objective == "max-trace":
        f.objective = cp.Minimize(sum(cp.trace(P) for P in Ps))

    def set_data(pr: Problem) -> None:
        assert pr.K is not None
        h.value = pr.h
        H.value = pr.H
        s.value = pr.s
        S.value = pr.S
        K.value = pr.K

    def extract(pr: Problem, aux_solve: AuxSolve | None) -> dict[str, Any]:
        assert pr.K is not None
        if aux_solve is None:
            raise RuntimeError(
                "Theorem 3's extraction solves OP1 (21): give Formulation.extract an aux_solve "
                "(lmisafe.solving.policy.solve_auxiliary; the solve policy sets it)"
            )
        Pv = [sym_value(P.value) for P in Ps]
        V, info = op1(Pv, aux_solve, pr.solver.name)
        return {
            "controller": {"K": np.array(pr.K, dtype=float)},
            "barrier": {"P_vertices": Pv, "p": p, "V": V},
            "multipliers": {"sigma1": scalar_value(sigma1), "sigma2": scalar_value(sigma2)},
            "variables": {
                "X1": np.asarray(X1.value, dtype=float).reshape(n, n),
                "X2": np.asarray(X2.value, dtype=float).reshape(n, n),
            },
            "op1": info,
        }

    return f.complete(problem, set_data, extract)


def solver_size(problem: Problem) -> tuple[int, list[int]]:
    """(m, PSD cone orders): the P_i, X1, X2 and scalars; per vertex one cone of order 2 n_x
    ((18)) and three of order n_x."""
    n, N = problem.n_x, problem.N
    return N * n * (n + 1) // 2 + 2 * n * n + 4, [2 * n] * N + [n] * (3 * N)


def certified(formulation: str, vertices: int) -> str:
    """Theorem 3's claim: per constant alpha (:mod:`lmisafe.methods.claims`)."""
    return (
        f"For every initial state in I = E(H, h) {over_alpha(vertices, common=False)}, the "
        "closed loop (3) with the given u = Kx (no saturation) leaves B(alpha) = E(P(alpha), "
        "p), P(alpha) = sum_i alpha_i P_i, invariant, and I ⊆ B(alpha) ⊆ S; so every "
        "trajectory from I stays in S. Remark 1 / OP1: E(V, p) ⊆ ∩_i E(P_i, p) = "
        "∩_alpha B(alpha), the part of the state space inside the barrier whatever alpha is "
        "(a trajectory from it stays in its own B(alpha) ⊆ S; E(V, p) itself is not claimed "
        "invariant, nor to contain I)."
    )


register(
    Method(
        "theorem3",
        "Theorem 3: a barrier P(alpha) depending on the parameter for a given K, no "
        "saturation ((14)-(18), smallest common level set OP1 (21))",
        FIELDS,
        conditions,
        formulate,
        certified,
        problem_requires=("controller",),
        label="Theorem 3",
        gain=GIVEN,
        saturation=IGNORES,
        default_rank=0,
        solver_size=solver_size,
        variables=VARIABLES,
        alpha_varying=False,
    )
)
