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

References
----------
M. J. Lacerda and F. A. Silva, "Safe control design for uncertain linear systems under input
saturation using Lyapunov barrier functions", Theorem 4, eqs. (22)-(28), Lemma 1 (9).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from ..conditions import (
    Condition,
    containment_conditions,
    is_exact,
    scalar,
    sector_lmi,
    set_conditions_p,
    slab_conditions,
    sym,
)
from . import Field, Method, register

if TYPE_CHECKING:
    from ..formulation import Formulation
    from ..problem import Problem

FIELDS = {
    "K": Field("controller.K", ("nu", "nx")),
    "P": Field("barrier.P", ("nx", "nx"), symmetric=True),
    "p": Field("barrier.p", ()),
    "G": Field("multipliers.G", ("nu", "nx")),
    "T": Field("multipliers.T", ("nu", "nu")),
    "sigma1": Field("multipliers.sigma1", ()),
    "sigma2": Field("multipliers.sigma2", ()),
}


def diagonal_condition(T: np.ndarray) -> Condition:
    """T must be diagonal (Lemma 1): a 1x1 matrix that is negative iff an off-diagonal entry
    is nonzero (minus its largest magnitude)."""
    n = T.shape[0]
    off = [abs(T[i, j]) for i in range(n) for j in range(n) if i != j]
    worst = max(off) if off else 0 * T[0, 0]
    val = -worst if worst else (1 + 0 * T[0, 0])
    return Condition("T diagonal", "9", "scalar", scalar(val))


def conditions(v: Mapping[str, Any]) -> list[Condition]:
    """The conditions of Theorem 4 in P-coordinates, then the semantic checks."""
    P, p, K, G, T = v["P"], v["p"], v["K"], v["G"], v["T"]
    out = set_conditions_p(v, P, p, v["sigma1"], v["sigma2"])
    out.append(Condition("p < 1", "22", "scalar", scalar(1 - p)))
    out.append(diagonal_condition(T))
    out.append(Condition("T > 0", "9", "lmi", sym(T)))
    for i, (A, B) in enumerate(zip(v["A"], v["B"], strict=True)):
        out.append(Condition(f"(26) vertex {i + 1}", "26", "lmi", sector_lmi(A, B, K, P, G, T)))
    u = v["u_max"]
    for j in range(K.shape[0]):
        c = (K - G)[j : j + 1, :]
        M = np.block([[P, c.T], [c, scalar(u[j] * u[j])]])
        if is_exact(P):
            M = M.astype(object)
        out.append(Condition(f"(27) input {j + 1}", "27", "lmi", sym(M)))
    out += containment_conditions(v, P, p)
    out += slab_conditions(v, P, p, K, G)
    if "K_given" in v:
        diff = v["K"] - v["K_given"]
        worst = max(abs(x) for x in np.asarray(diff).ravel())
        out.append(
            Condition("K is the given K", "P1", "scalar", scalar(-worst if worst else 1 + 0 * p))
        )
    return out


def formulate(problem: Problem) -> Formulation:
    """Theorem 4's LMIs (22)-(27) in cvxpy (objective OP2 (28) or feasibility)."""
    import cvxpy as cp

    from ..formulation import Formulation, inv_sym, scalar_value, sym_value

    analysis = problem.method == "theorem4-analysis"
    n, nu = problem.n_x, problem.n_u
    f = Formulation(problem.method, problem)
    W = f.var("W", (n, n), symmetric=True)
    y = f.var("y", (nu,))
    Y = cp.diag(y)
    Z = f.var("Z", (nu, n))
    sigma2 = f.var("sigma2")
    p = f.var("p")
    h = f.param("h", nonneg=True)
    H = f.param("H", (n, n), symmetric=True)
    s1s = f.param("sigma1_s", nonneg=True)
    s1S = f.param("sigma1_S", (n, n), symmetric=True)
    mu2 = f.param("mu2", (nu,), nonneg=True)
    Ks = f.param("K", (nu, n)) if analysis else None
    R = Ks @ W if Ks is not None else f.var("R", (nu, n))
    I = np.eye(n)

    f.scalar("(22) p - sigma2 h", p - sigma2 * h)
    f.scalar("(23) sigma1 s - p", s1s - p)
    f.scalar("p < 1", 1 - p)
    f.lmi("(24)", cp.bmat([[W, I], [I, sigma2 * H]]))
    f.lmi("(25)", cp.bmat([[W, W @ s1S], [s1S @ W, s1S]]))
    for i, (A, B) in enumerate(zip(problem.A, problem.B, strict=True)):
        M = cp.bmat([[W @ A.T + R.T @ B.T + A @ W + B @ R, B @ Y - Z.T], [Y @ B.T - Z, -2 * Y]])
        f.lmi(f"(26) vertex {i + 1}", -M)
    for j in range(nu):
        d = R[j : j + 1, :] - Z[j : j + 1, :]
        f.lmi(
            f"(27) input {j + 1}", cp.bmat([[W, d.T], [d, cp.reshape(mu2[j], (1, 1), order="F")]])
        )
    f.scalar("Y > 0", y)
    f.bounded_constraints.append(y <= problem.design.y_max)
    if problem.design.objective == "max-trace":
        f.objective = cp.Maximize(cp.trace(W))

    def set_data(pr: Problem) -> None:
        assert pr.u_max is not None
        h.value = pr.h
        H.value = pr.H
        s1s.value = pr.design.sigma1 * pr.s
        s1S.value = pr.design.sigma1 * pr.S
        mu2.value = np.asarray(pr.u_max, dtype=float) ** 2
        if Ks is not None:
            assert pr.K is not None
            Ks.value = pr.K

    def extract(pr: Problem) -> dict[str, Any]:
        Wv = sym_value(W.value)
        yv = np.asarray(y.value, dtype=float).reshape(-1)
        Zv = np.asarray(Z.value, dtype=float).reshape(nu, n)
        P = inv_sym(Wv)
        if Ks is not None:
            assert pr.K is not None
            K = np.array(pr.K, dtype=float)
            Rv = K @ Wv
        else:
            Rv = np.asarray(R.value, dtype=float).reshape(nu, n)
            K = np.linalg.solve(Wv, Rv.T).T
        G = np.linalg.solve(Wv, Zv.T).T
        return {
            "controller": {"K": K},
            "barrier": {"P": P, "p": scalar_value(p)},
            "multipliers": {
                "G": G,
                "T": np.diag(1.0 / yv),
                "sigma1": pr.design.sigma1,
                "sigma2": scalar_value(sigma2),
            },
            "variables": {"W": Wv, "Y": np.diag(yv), "Z": Zv, "R": Rv},
        }

    f.on_set_data(set_data)
    f.on_extract(extract)
    f.set_data(problem)
    return f


CERTIFIED = (
    "For every initial state in I = E(H, h) and every alpha in the simplex, the saturated "
    "closed loop (7) with u = sat(Kx) stays in B = E(P, p); I ⊆ B ⊆ S and B ⊆ E(P, 1) ⊆ D_u, "
    "where the sector condition (9) holds."
)

register(
    Method(
        "theorem4",
        "Theorem 4 (LMIs (22)-(27)), objective OP2 (28)",
        FIELDS,
        conditions,
        formulate,
        CERTIFIED,
    )
)
register(
    Method(
        "theorem4-analysis",
        "Theorem 4's LMIs with the gain K given (problem P1 under saturation)",
        FIELDS,
        conditions,
        formulate,
        CERTIFIED,
    )
)
