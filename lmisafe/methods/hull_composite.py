"""``hull-composite``: the convex hull of J ellipsoids with Hu & Lin's nonlinear composite
feedback (a gain F_k per piece), invariant for time-varying alpha (issue 30).

B = co{E(W_k^-1, 1), k = 1..J}, J = ``design.pieces``, each W_k common to all vertices, and
the control law (the certificate's controller, not a linear K)

    u = sat(F(gamma*(x)) x),  F(gamma) = (sum_k gamma_k F_k W_k) Q(gamma)^-1,
    Q(gamma) = sum_k gamma_k W_k,                                              (CF)

gamma*(x) a minimizer of x'Q(gamma)^-1 x over the simplex (Hu & Lin's convex hull function
V, :mod:`lmisafe.model.hull_sets`; the law is :class:`lmisafe.model.composite.CompositeFeedback`).
``hull`` gives every piece one linear K; here each piece has its own gain and the hull's
S-procedure has one multiplier per pair of pieces, lambda_kj >= 0, which is where the gap to
the physical limit lies on Example 1 (0.7247 for ``hull``, 0.767 here with J = 4, against
0.7835 for any controller).

Variables: per piece W_k = W_k' and Y_k = F_k W_k (n_u x n_x), per piece and vertex Z_ki
(n_u x n_x, the auxiliary of Lemma 1), Y_s = diag(y) > 0; the J x J matrix Lambda =
(lambda_kj) >= 0 (its diagonal unused) is fixed per solve (a search, below).  The LMIs:

* (C_ki) [[He(A_i W_k + B_i Y_k) - D_k, B_i Y_s - Z_ki'], [*, -2 Y_s]] < 0,
  D_k = sum_{j != k} lambda_kj (W_j - W_k), k = 1..J, i = 1..N;
* (U_kil) [[W_k, (Y_k - Z_ki)_(l)'], [*, mu_0(l)^2]] > 0 for every input l;
* I ⊆ E(W_1^-1, 1) and E(W_k^-1, 1) ⊆ S, k = 1..J (as ``hull``: every set kind through
  :class:`~lmisafe.methods.containment.SetContainment`); W_k > 0.

With J = 1 the pieces' term vanishes and (C), (U) are Theorem 4's LMIs in the exact
formulation (a single ellipsoid with a linear gain K = F_1).

Derivation
----------
*The gauge* (as in :mod:`lmisafe.methods.hull`).  Fix x != 0 in B and a minimizer gamma* of
x'Q(gamma)^-1 x; xi = Q(gamma*)^-1 x.  Optimality gives xi'W_k xi <= V(x) <= 1 for every k
with equality where gamma*_k > 0, so (a) xi'(W_j - W_k)xi <= 0 for every j whenever
gamma*_k > 0, hence xi'D_k xi <= 0 (lambda_kj >= 0); (b) the upper right Dini derivative of
V at x along d is at most 2 xi'd.

*The law and Lemma 1.*  With Y(gamma) = sum_k gamma_k Y_k, (CF) is u_lin = Y(gamma*) xi,
since F(gamma*) x = Y(gamma*) Q(gamma*)^-1 x.  Put psi = u_lin - sat(u_lin) and, at alpha,
v = sum_k gamma*_k Z_k(alpha) xi (Z_k(alpha) = sum_i alpha_i Z_ki).  Then
(u_lin - v)_(l) = sum_k gamma*_k (Y_k - Z_k(alpha))_(l) xi, and (U_kil) at the vertices
(convex in Z_ki) gives |(Y_k - Z_k(alpha))_(l) xi| <= mu_0(l) (xi'W_k xi)^1/2 <= mu_0(l),
so |(u_lin - v)_(l)| <= mu_0(l) and Lemma 1 gives psi'T(psi - v) <= 0, T = Y_s^-1.

*Decrease.*  x' = A x + B u_lin - B psi at alpha; with x = sum_k gamma*_k W_k xi,
2 xi'x' <= 2 xi'(A x + B u_lin - B psi) - 2 psi'T(psi - v)
        = sum_k gamma*_k [xi'He(A W_k + B Y_k)xi - 2 xi'B psi - 2 psi'T psi + 2 psi'T Z_k xi],
each bracket the quadratic form of (C_k(alpha)) at (xi, -T psi) plus xi'D_k xi.  The
(C_ki) are affine in (A_i, B_i, Z_ki) with everything else common to the vertices, so they
hold at every alpha; for gamma*_k > 0 the form is < 0 and xi'D_k xi <= 0.  Hence V decreases
along every trajectory in B \\ {0} (V is convex, so t -> V(x(t)) is absolutely continuous):
**B is forward invariant for every time-varying alpha(t)**, whichever minimizer gamma*(x)
the controller uses (the bound holds for each), and I ⊆ E(W_1^-1, 1) ⊆ B ⊆ S.

*What the verifier reads.*  The applied law is (CF) with the certificate's
``controller.F_pieces`` and ``barrier.W_pieces``: every LMI is checked with Y_k := F_k W_k
(exactly in Fractions), so the proof is about the gains a controller implements; the
solver's Y_k are never read.

*Lambda, a search.*  For a fixed Lambda the program is convex.  The first solve is at
lambda_kj = LAMBDA_START; for ``max-h`` and ``max-logdet`` the extraction re-solves on the
scalar grid lambda_kj = lambda (``hull``'s LAMBDA_GRID), then alternates (at most
``ALTERNATIONS`` rounds, until h gains less than ``ALTERNATION_TOL`` relative):

1. with the W_k fixed at the current point, the *multiplier step* maximizes the margin t of
   (C_ki) over (Lambda, Y_k, Z_ki, Y_s) (an LMI in those: D_k is linear in Lambda once W is
   fixed), sum of Lambda <= LAMBDA_SUM;
2. the main program is re-solved at that Lambda (whose feasible set holds the current point,
   so h does not decrease; a step is kept only if its LMIs hold with half the margin);

stopping after two rounds in a row that gain less than ALTERNATION_TOL (early rounds can
gain little before the pieces separate: on Example 1 the gains per round grow from 0.2 % to
0.5 % before they shrink).

Per-pair multipliers are what matters: on Example 1 with J = 4 one scalar lambda gives
0.7227 and the alternation 0.7668 (``bench/bench_composite.py``).  An "infeasible" of this
method speaks of the first program only.

Verification (no solver number trusted): lambda_kj >= 0 (k != j), lambda_kk = 0, p = 1,
Y_s diagonal > 0, W_k symmetric and > 0, (C_ki) and (U_kil) with Y_k = F_k W_k,
I ⊆ E(W_1^-1, 1) and E(W_k^-1, 1) ⊆ S.  ``barrier.P_pieces`` = W_k^-1 is information for
simulate and plot.

What a controller implements: at each x, gamma*(x) (a convex program on the simplex, J
unknowns: :func:`lmisafe.model.hull_sets.hull_gauge`), then u = sat(F(gamma*) x).

References
----------
T. Hu and Z. Lin, "Composite quadratic Lyapunov functions for constrained control systems",
IEEE TAC 48(3):440-450, 2003 (the convex hull function, the composite feedback and the
per-pair multipliers of its invariance condition).  Lacerda & Silva, Lemma 1.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from lmisafe.linalg import matmul as mm
from lmisafe.methods import Field, Method, register
from lmisafe.methods.conditions import (
    Condition,
    initial_conditions_W,
    is_exact,
    safe_conditions_W,
    scalar,
    sym,
)
from lmisafe.methods.containment import SetContainment
from lmisafe.methods.hull import HULL_TRAITS, LAMBDA_GRID
from lmisafe.methods.pd_dilated import _is_one
from lmisafe.methods.theorem4 import diagonal_condition

if TYPE_CHECKING:
    from lmisafe.methods.formulation import AuxSolve, Formulation
    from lmisafe.model.problem import Problem

__all__ = ["composite_lmi", "conditions", "formulate", "solver_size"]

NAME = "hull-composite"
#: lambda_kj of the first solve (``hull``'s LAMBDA_START).
LAMBDA_START = 0.5
#: The alternation's rounds at most, and its stopping rule: two rounds in a row that gain
#: less than this (relative) in h (a round can gain little before the pieces separate).
ALTERNATIONS = 20
ALTERNATION_TOL = 1e-4
#: The multiplier step's bound: sum_kj lambda_kj <= LAMBDA_SUM J max_i ||A_i||_2 (lambda is
#: a rate, so the bound follows the program's own time scale; it keeps the step bounded).
LAMBDA_SUM = 25.0

FIELDS = {
    "F_pieces": Field("controller.F_pieces", ("nu", "nx"), per_piece=True, units=("u", "x*")),
    "W_pieces": Field(
        "barrier.W_pieces", ("nx", "nx"), per_piece=True, symmetric=True, units=("x", "x")
    ),
    "p": Field("barrier.p", (), units=()),
    "Z_pieces": Field(
        "multipliers.Z_pieces", ("nu", "nx"), per_piece=True, per_vertex=True, units=("u", "x")
    ),
    "Y": Field("multipliers.Y", ("nu", "nu"), units=("u", "u")),
    # lambda_kj multiplies W_j - W_k next to He(A W_k): units 1/time, unchanged by x = T x~
    "lam": Field("multipliers.lambda", ("J", "J"), units=()),
}
#: Information (not read by the verifier): P_k = W_k^-1.
VARIABLES = {
    "P_pieces": Field("barrier.P_pieces", ("nx", "nx"), per_piece=True, units=("x*", "x*")),
}


def composite_lmi(
    A: np.ndarray,
    B: np.ndarray,
    Ws: list[np.ndarray],
    k: int,
    Yk: np.ndarray,
    Z: np.ndarray,
    Ys: np.ndarray,
    lam: Any,
) -> np.ndarray:
    """Minus the matrix of (C_ki) (must be > 0); exact for Fraction arrays."""
    F = mm(A, Ws[k]) + mm(B, Yk)
    D = 0 * Ws[k]
    for j, Wj in enumerate(Ws):
        if j != k:
            D = D + lam[j] * (Wj - Ws[k])
    c12 = mm(B, Ys) - Z.T
    return -sym(np.block([[F + F.T - D, c12], [c12.T, -2 * Ys]]))


def region_conditions(
    W: np.ndarray, Yk: np.ndarray, Z: np.ndarray, u: Any, tag: str
) -> list[Condition]:
    """(U_kil) at ``tag``: [[W_k, (Y_k - Z_ki)_(l)'], [*, mu_0(l)^2]] > 0 for every input l."""
    out = []
    for j in range(Yk.shape[0]):
        d = (Yk - Z)[j : j + 1, :]
        M = np.block([[W, d.T], [d, scalar(u[j] * u[j])]])
        if is_exact(W):
            M = M.astype(object)
        out.append(Condition(f"(U) {tag} input {j + 1}", "U", "lmi", sym(M)))
    return out


def _multiplier_conditions(lam: np.ndarray) -> list[Condition]:
    """lambda_kj >= 0 for k != j (the diagonal matrix of those entries is >= 0), and
    lambda_kk = 0: unused by the LMIs (W_k - W_k = 0), so a nonzero one is malformed."""
    J = lam.shape[0]
    off = [lam[k, j] for k in range(J) for j in range(J) if k != j]
    one = 1 + 0 * lam[0, 0]
    M = np.diag(off) if off else scalar(one)
    if is_exact(lam):
        M = M.astype(object)
    worst = max((abs(lam[k, k]) for k in range(J)), default=0 * one)
    return [
        Condition("lambda_kj >= 0", "H", "lmi", M, strict=False),
        Condition("lambda_kk = 0", "H", "structure", scalar(-worst if worst else one)),
    ]


def conditions(v: Mapping[str, Any]) -> list[Condition]:
    """The conditions of ``hull-composite`` (module docstring, "Verification")."""
    Fs, Ws, p, Zss, Ys, lam = (
        v["F_pieces"],
        v["W_pieces"],
        v["p"],
        v["Z_pieces"],
        v["Y"],
        v["lam"],
    )
    u = v["u_max"]
    one = 1 + 0 * Ys[0, 0]
    out = [
        *_multiplier_conditions(np.asarray(lam)),
        Condition("p = 1", "12", "scalar", scalar(one if _is_one(p) else -one)),
        diagonal_condition(Ys),
        Condition("Y > 0", "9", "lmi", sym(Ys)),
    ]
    Yks = [mm(F, W) for F, W in zip(Fs, Ws, strict=True)]  # the applied gains' Y_k = F_k W_k
    for k, W in enumerate(Ws):
        out.append(Condition(f"W_k > 0 piece {k + 1}", "12", "lmi", sym(W)))
    for k, Zs in enumerate(Zss):
        for i, (A, B, Z) in enumerate(zip(v["A"], v["B"], Zs, strict=True)):
            tag = f"piece {k + 1} vertex {i + 1}"
            M = composite_lmi(A, B, Ws, k, Yks[k], Z, Ys, lam[k])
            out.append(Condition(f"(C) {tag}", "C", "lmi", M))
            out += region_conditions(Ws[k], Yks[k], Z, u, tag)
    out += initial_conditions_W(v, Ws[0], "I ⊆ B_1 piece 1")
    for k, W in enumerate(Ws):
        out += safe_conditions_W(v, W, f"B_k ⊆ S piece {k + 1}")
    return out


def formulate(problem: Problem) -> Formulation:
    """The LMIs in cvxpy at Lambda = LAMBDA_START off the diagonal (a Parameter), objective
    from ``design.objective``; max-h and max-logdet search Lambda (module docstring)."""
    import warnings

    import cvxpy as cp

    from lmisafe.methods.formulation import (
        Formulation,
        best_on_grid,
        inv_sym,
        scalar_value,
        sector_multiplier,
        sym_value,
    )

    n, nu, N, Jn = problem.n_x, problem.n_u, problem.N, problem.design.pieces
    obj = problem.design.objective
    f = Formulation(problem.method, problem)
    Ws = [f.var(f"W{k + 1}", (n, n), symmetric=True) for k in range(Jn)]
    Yks = [f.var(f"Y{k + 1}", (nu, n)) for k in range(Jn)]
    Zss = [[f.var(f"Z{k + 1}_{i + 1}", (nu, n)) for i in range(N)] for k in range(Jn)]
    y = f.var("y", (nu,))
    Ys = cp.diag(y)
    off = np.ones((Jn, Jn)) - np.eye(Jn)
    lam = f.param("lambda", (Jn, Jn), nonneg=True)
    lam.value = LAMBDA_START * off
    mu2 = f.param("mu2", (nu,), nonneg=True)

    def decrease(A: Any, B: Any, W: list[Any], k: int, Yk: Any, Z: Any, L: Any, Y: Any) -> Any:
        """The matrix of (C_ki) as a cvxpy expression (must be < 0)."""
        F = A @ W[k] + B @ Yk
        D = sum((L[k, j] * (W[j] - W[k]) for j in range(Jn) if j != k), start=0 * W[k])
        c12 = B @ Y - Z.T
        return cp.bmat([[F + F.T - D, c12], [c12.T, -2 * Y]])

    def region(W: Any, Yk: Any, Z: Any) -> list[Any]:
        out = []
        for j in range(nu):
            d = Yk[j : j + 1, :] - Z[j : j + 1, :]
            mu = cp.reshape(mu2[j], (1, 1), order="F")
            out.append(cp.bmat([[W, d.T], [d, mu]]))
        return out

    for k in range(Jn):
        for i, (A, B) in enumerate(zip(problem.A, problem.B, strict=True)):
            tag = f"piece {k + 1} vertex {i + 1}"
            M = decrease(A, B, Ws, k, Yks[k], Zss[k][i], lam, Ys)
            f.lmi(f"(C) {tag}", -M, decrease=True)
            for j, R in enumerate(region(Ws[k], Yks[k], Zss[k][i])):
                f.lmi(f"(U) {tag} input {j + 1}", R)
    for k in range(1, Jn):  # W_1 > 0 follows from I ⊆ E(W_1^-1, 1)
        f.lmi(f"W_k > 0 piece {k + 1}", Ws[k])
    tags = [f"piece {k + 1}" for k in range(Jn)]
    sets = SetContainment(
        f,
        problem,
        list(Ws),
        [(f"I ⊆ B_1 {tag}", "W_1", f"B_k ⊆ S {tag}", "W_k") for tag in tags],
        inner=[k == 0 for k in range(Jn)],
    )
    h_var = sets.h_var
    sector_multiplier(f, y, problem.design.y_max)
    if obj == "max-trace":
        f.objective = cp.Maximize(sum(cp.trace(W) for W in Ws))
    elif obj == "max-logdet":
        f.objective = cp.Maximize(cp.log_det(Ws[0]))
    elif h_var is not None:
        f.objective = cp.Maximize(h_var)

    step_cache: list[tuple[Any, list[Any], Any]] = []

    def multiplier_step() -> tuple[Any, list[Any], Any]:
        """The multiplier step's program (W fixed as Parameters, Lambda free, the margin of
        (C) maximized), its W Parameters and its Lambda; built on the first use only (a
        max-trace or feasibility design never runs it)."""
        if step_cache:
            return step_cache[0]
        Wp = [cp.Parameter((n, n), symmetric=True, name=f"W{k + 1}_fixed") for k in range(Jn)]
        Lv = cp.Variable((Jn, Jn), nonneg=True, name="lambda_step")
        Yv = [cp.Variable((nu, n)) for _ in range(Jn)]
        Zv = [[cp.Variable((nu, n)) for _ in range(N)] for _ in range(Jn)]
        yv = cp.Variable(nu)
        t = cp.Variable()
        rate = max(float(np.linalg.norm(np.asarray(A, dtype=float), 2)) for A in problem.A)
        lam_sum = LAMBDA_SUM * Jn * max(rate, 1e-3)
        cons = [yv >= f.margin, yv <= problem.design.y_max, t <= 1.0, cp.sum(Lv) <= lam_sum]
        for k in range(Jn):
            for i, (A, B) in enumerate(zip(problem.A, problem.B, strict=True)):
                M = decrease(A, B, Wp, k, Yv[k], Zv[k][i], Lv, cp.diag(yv))
                cons.append(-(M + M.T) / 2 >> t * np.eye(n + nu))
                for R in region(Wp[k], Yv[k], Zv[k][i]):
                    cons.append((R + R.T) / 2 >> f.margin * np.eye(n + 1))
        step_cache.append((cp.Problem(cp.Maximize(t), cons), Wp, Lv))
        return step_cache[0]

    def set_data(pr: Problem) -> None:
        assert pr.u_max is not None
        mu2.value = np.asarray(pr.u_max, dtype=float) ** 2
        sets.set_data(pr)

    def score() -> float:
        return scalar_value(h_var) if h_var is not None else float(f.objective.value)

    def search(pr: Problem, aux: AuxSolve | None) -> None:
        """max-h, max-logdet: the scalar grid, then the alternation (module docstring)."""
        if obj not in ("max-h", "max-logdet") or aux is None or Jn == 1:
            return
        current: tuple[Any, ...] = (np.array(lam.value),)
        grid = [(la * off,) for la in LAMBDA_GRID]
        current = best_on_grid(f, score, (lam,), current, grid, aux, pr.solver.name)
        best, slow = score(), 0
        step, Wp, Lv = multiplier_step()
        for _round in range(ALTERNATIONS):
            for W, Wk in zip(Wp, Ws, strict=True):
                W.value = sym_value(Wk.value)
            with warnings.catch_warnings():  # an inaccurate step is judged by best_on_grid
                warnings.simplefilter("ignore", UserWarning)
                usable, _status = aux(step, pr.solver.name)
            if not usable or Lv.value is None:
                return
            point = (np.clip(np.asarray(Lv.value, dtype=float), 0.0, None) * off,)
            current = best_on_grid(f, score, (lam,), current, [point], aux, pr.solver.name)
            new = score()
            slow = slow + 1 if not new > best * (1 + ALTERNATION_TOL) else 0
            if slow >= 2:
                return
            best = max(best, new)

    def extract(pr: Problem, aux: AuxSolve | None) -> dict[str, Any]:
        search(pr, aux)
        Wv = [sym_value(W.value) for W in Ws]
        Yv_ = [np.asarray(Y.value, dtype=float).reshape(nu, n) for Y in Yks]
        Fv = [np.linalg.solve(W.T, Y.T).T for W, Y in zip(Wv, Yv_, strict=True)]  # F = Y W^-1
        Zv_ = [[np.asarray(Z.value, dtype=float).reshape(nu, n) for Z in Zs] for Zs in Zss]
        yv_ = np.asarray(y.value, dtype=float).reshape(-1)
        return {
            "controller": {"F_pieces": Fv},
            "barrier": {"W_pieces": Wv, "p": 1.0, "P_pieces": [inv_sym(W) for W in Wv]},
            "multipliers": {
                "Z_pieces": Zv_,
                "Y": np.diag(yv_),
                "lambda": np.asarray(lam.value, dtype=float) * off,
            },
        }

    return f.complete(problem, set_data, extract, sets.problem_changes)


def solver_size(problem: Problem) -> tuple[int, list[int]]:
    """(m, PSD cone orders): per piece W_k and Y_k, per piece and vertex Z_ki, Y, h; per
    piece and vertex one cone of order n_x + n_u ((C_ki)) and n_u of order n_x + 1
    ((U_kil)); 2 J of order n_x (J + 1 containments, J - 1 for W_k > 0)."""
    n, nu, N, Jn = problem.n_x, problem.n_u, problem.N, problem.design.pieces
    m = Jn * (n * (n + 1) // 2 + nu * n + N * nu * n) + nu + 1
    return m, [n + nu] * (Jn * N) + [n + 1] * (Jn * N * nu) + [n] * (2 * Jn)


def report_notes(cert: Mapping[str, Any]) -> list[str]:
    """The hull's size (as ``hull``), the pieces' largest gains and the per-pair
    multipliers."""
    from lmisafe.methods.hull import size_notes

    lines = size_notes(cert)
    Fs = [np.asarray(F, dtype=float) for F in cert["controller"]["F_pieces"]]
    lines.append(
        "largest gain entry per piece, max_ij |F_k|: "
        + ", ".join(f"{np.abs(F).max():.4g}" for F in Fs)
        + " (a large one acts bang-bang within a thin slab)"
    )
    lam = np.asarray(cert["multipliers"]["lambda"], dtype=float)
    lines.append(
        "lambda_kj (searched): " + "; ".join(" ".join(f"{x:.3g}" for x in row) for row in lam)
    )
    return lines


CERTIFIED = (
    "For every alpha(t) in the simplex, constant or TIME-VARYING, the saturated closed loop "
    "with Hu & Lin's composite feedback u = sat(F(gamma*(x)) x), F(gamma) = (sum_k gamma_k "
    "F_k W_k)(sum_k gamma_k W_k)^-1, gamma*(x) any minimizer of x'(sum_k gamma_k W_k)^-1 x on "
    "the simplex, leaves the convex hull B = co{E(W_k^-1, 1), k = 1..J} invariant (its convex "
    "hull function decreases on it), with I ⊆ E(W_1^-1, 1) ⊆ B ⊆ S (LMIs checked at every "
    "piece and vertex with Y_k = F_k W_k); every trajectory from I stays in S.  The "
    "controller is that nonlinear law (controller.F_pieces with barrier.W_pieces), not a "
    "linear gain."
)

register(
    Method(
        NAME,
        "Convex hull of J ellipsoids with Hu & Lin's composite nonlinear feedback "
        "(a gain per piece, per-pair multipliers)",
        FIELDS,
        conditions,
        formulate,
        CERTIFIED,
        label="hull, composite law",
        solver_size=solver_size,
        variables=VARIABLES,
        report_notes=report_notes,
        **HULL_TRAITS,
    )
)
