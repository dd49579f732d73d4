"""``dynamic-output``: co-design of a full-order dynamic output feedback under saturation.

The plant x' = A_i x + B_i sat(u), y = C x (``output: {C}``, no controller in the file) and a
controller of the plant's order n with a static anti-windup gain,

    xc' = Ac xc + Bc y + Ec (sat(u) - u),    u = Cc xc + Dc y,

all five matrices designed.  In zeta = (x, xc) the loop is :mod:`lmisafe.model.loop`'s
zeta' = A~_i zeta + B~_i sat(K~ zeta), K~ = [Dc C, Cc], and in the dead-zone form (psi(u) =
u - sat(u)) zeta' = A_cl,i zeta - B~_i psi(K~ zeta) with

    A_cl,i = [[A_i + B_i Dc C, B_i Cc], [Bc C, Ac]],   B~_i = [B_i; Ec].

Theorem 4's sector condition in P-coordinates (Lemma 1 (9), G the multiplier, T = Y^-1):
[[He(P A_cl,i), P B~_i - G'T], [*, -2T]] < 0 and [[P, (K~ - G)_(j)'], [*, mu_0(j)^2]] > 0.

Linearizing change of variables (Scherer, Gahinet & Chilali 1997)
-----------------------------------------------------------------
Partition P = [[Yl, N], [N', *]] and W = P^-1 = [[Xl, M], [M', *]] (n x n blocks), so that
Yl Xl + N M' = I, and Pi1 = [[Xl, I], [M', 0]], Pi2 = P Pi1 = [[I, Yl], [0, N']].  Then
Pi1'P Pi1 = [[Xl, I], [I, Yl]] and Pi2'A_cl Pi1 = [[A Xl + B Ch, A + B Dh C], [Ah, Yl A + Bh C]]
with the new variables

    Dh = Dc,  Ch = Cc M' + Dc C Xl,  Bh = N Bc + Yl B Dc,
    Ah = N Ac M' + N Bc C Xl + Yl B Cc M' + Yl (A + B Dc C) Xl.

The congruence diag(Pi1, Y) of the sector matrix gives its (1, 2) block
Pi2'B~ Y - (G Pi1)' = [B Y; (Yl B + N Ec) Y] - Zh', with Zh = G Pi1 (n_u x 2n) and
Eh = (Yl B + N Ec) Y new variables: **the anti-windup gain is what makes it linear** (without
Ec the block Yl B Y is a product of two variables; Gomes da Silva & Tarbouriech 2005 use the
same freedom).  The congruence diag(Pi1, 1) of the input-region LMI uses K~ Pi1 = [Ch, Dh C]:

* (26-dyn) [[He([[A_i Xl + B_i Ch, A_i + B_i Dh C], [Ah, Yl A_i + Bh C]]),
  [B_i Y; Eh] - Zh'], [*, -2Y]] < 0, i = 1..N;
* (27-dyn) [[[[Xl, I], [I, Yl]], ([Ch, Dh C] - Zh)_(j)'], [*, mu_0(j)^2]] > 0, j = 1..n_u
  (which also gives [[Xl, I], [I, Yl]] > 0, i.e. P > 0, and I - Yl Xl nonsingular);
* the sets on the plant's states with the controller at rest: I x {0} ⊆ E(P, 1) iff
  I ⊆ E(P_11, 1) = E(Yl, 1): Yl ⪯ H/h (g H - Yl ⪰ 0 with g = 1/h a variable for max-h;
  h v'Yl v <= 1 at the vertices v of a polytope I), and the projection E(W_11^-1, 1) =
  E(Xl^-1, 1) of B inside S (:class:`~lmisafe.methods.containment.SetContainment` on Xl).

All linear in (Xl, Yl, Ah, Bh, Ch, Dh, Eh, Zh, Y).  For one plant (N = 1) the two
congruences are invertible and the program is *equivalent* to the existence of a full-order
controller with anti-windup and a common quadratic barrier satisfying Lemma 1's conditions:
its infeasibility certificate proves that none exists.  The controller is recovered with
N M' = I - Yl Xl (an SVD, balanced factors) and

    Dc = Dh,  Cc = (Ch - Dc C Xl) M'^-1,  Bc = N^-1 (Bh - Yl B Dc),
    Ec = N^-1 (Eh Y^-1 - Yl B),
    Ac = N^-1 (Ah - N Bc C Xl - Yl B Cc M' - Yl (A + B Dc C) Xl) M'^-1.

Polytopic plants.  The new variables hide A and B (Ah contains Yl A Xl), so for N > 1 the
program takes one (Ah_i, Bh_i, Eh_i) per vertex: the values a common controller gives them
there, so it is a relaxation (every controller with a common barrier of this form yields a
point).  The controller is recovered from their mean at the vertices' mean (A0, B0) (exact
when the point comes from one controller: the new variables are affine in (A_i, B_i)), and
also by :func:`robust_recovery`: with Yl fixed (c times the first program's, c in
ROBUST_SCALES) and the new variables written as those of the controller at (A0, B0), every
vertex's term is linear (Ah + Yl dA_i Xl + Yl dB_i Ch, ...), so a point of that program is a
controller that the LMIs certify at every vertex.  Nothing of either program is trusted: the
re-certification below decides.  Limits: the conditioning constraint (RHO) and the bound on
the new variables (HAT_BOUND) are restrictions, so an "infeasible" of this method is about
the program with them; the choice of Yl for a polytope is a small search (ROBUST_SCALES): on
Example 2 with y = x1 (+-50 % on m, Ke, Kv) only an Yl thinner along the measured x1 gives a
controller, certified at h = 0.0562, below the 0.102 that ``dynamic-analysis`` certifies for
the observer-based controller of ``problems/example2-observer.yaml``.

The certificate: re-certified as ``dynamic-analysis``
------------------------------------------------------
The extraction then solves ``dynamic-analysis``'s program (Theorem 4's LMIs on the loop with
the recovered controller given: :func:`lmisafe.methods.theorem4.formulate` on the loop of
:mod:`lmisafe.model.loop`, the solve policy's auxiliary solver), with the same objective.
That program, not the synthesis one, is what the certificate holds: the recovered
controller (``controller.Ac``..``Ec``), the barrier P in (x, xc) as its n x n blocks
(``barrier.P11``, ``P12``, ``P22``), the multiplier G = [G1, G2] and T.  The conditions
verify checks are ``dynamic-analysis``'s (:func:`lmisafe.methods.theorem4.conditions`) on
the loop that it assembles itself, exactly in ``--exact``, from the embedded plant, C and
the certificate's controller matrices; so verify needs nothing else, and a polytopic plant
gets a robust certificate (every vertex, time-varying alpha) whatever heuristic found the
controller.  Why fields of this method rather than a ``dynamic-analysis`` certificate: the
certificate embeds the user's problem (the plant and C, no controller), and the change of
coordinates of the solve (x = T x~, u = D u~) maps n x n blocks; the controller's state is
taken in the plant's units (xc = T xc~), so every field has a declared rule.
:func:`analysis_problem` writes the ``dynamic-analysis`` problem file of the recovered
controller (``controller.dynamic``, ``anti_windup.Ec``) for the tools that take a given
controller (simulate, plot, compare), which re-certify it independently.

Objectives: ``max-h`` (the largest initial level with the controller at rest) and
``feasibility``.

References
----------
C. Scherer, P. Gahinet and M. Chilali, "Multiobjective output-feedback control via LMI
optimization", IEEE TAC 42(7):896-911, 1997.  S. Tarbouriech, G. Garcia, J. M. Gomes da
Silva Jr. and I. Queinnec, *Stability and Stabilization of Linear Systems with Saturating
Actuators*, Springer 2011, ch. 3-4 and 7.  J. M. Gomes da Silva Jr. and S. Tarbouriech,
IEEE TAC 50(1):106-111, 2005.  Lacerda & Silva, Theorem 4, Lemma 1.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
from typing import TYPE_CHECKING, Any

import numpy as np

from lmisafe.linalg import matmul as mm
from lmisafe.methods import DESIGNS, USES, Field, Method, register
from lmisafe.methods.claims import CONVERGES, over_alpha
from lmisafe.methods.conditions import Condition
from lmisafe.methods.theorem4 import conditions as theorem4_conditions
from lmisafe.model.loop import assemble

if TYPE_CHECKING:
    from lmisafe.methods.formulation import AuxSolve, Formulation
    from lmisafe.model.problem import Problem

__all__ = ["analysis_problem", "conditions", "formulate", "loop_values", "recover"]

#: The method whose program re-certifies the recovered controller.
ANALYSIS = "dynamic-analysis"
#: ||[[Ah, Bh, Eh], [Ch, Dh, 0]]||_2 <= HAT_BOUND in balanced coordinates (sets and limits of
#: unit size): part of the synthesis program (its "infeasible" is about it), not of the
#: certificate, which the re-certification alone decides.
HAT_BOUND = 100.0
#: [[Xl, RHO I], [RHO I, Yl]] ⪰ 0: the projection of B on x at least RHO^2 times its section
#: (in the sense Xl ⪰ RHO^2 Yl^-1), so that the controller's part of P is not degenerate.
RHO = 1.05
#: Polytopic plants: the Yl tried for the controller that the LMIs certify at every vertex
#: (:func:`robust_recovery`), (k, c) for Yl = c (Yl1 + k t Pi_C), Yl1 the first program's,
#: t = trace(Yl1) / n and Pi_C = C'(C C')^-1 C the projector on the measured directions (the
#: section of the barrier thinner along what is measured, as an observer's Lyapunov matrix
#: is: Example 2 with y = x1 certifies from (10, 4) on, and from none of the isotropic ones).
ROBUST_SCALES = tuple((k, c) for k in (0.0, 3.0, 10.0) for c in (1.0, 2.0, 4.0))

FIELDS = {
    # the controller, its state in the plant's units (xc = T xc~)
    "Ac": Field("controller.Ac", ("nx", "nx"), units=("x", "x*")),
    "Bc": Field("controller.Bc", ("nx", "ny"), units=("x", "y")),
    "Cc": Field("controller.Cc", ("nu", "nx"), units=("u", "x*")),
    "Dc": Field("controller.Dc", ("nu", "ny"), units=("u", "y")),
    "Ec": Field("controller.Ec", ("nx", "nu"), units=("x", "u*")),
    # P in (x, xc) by blocks, P = [[P11, P12], [P12', P22]]
    "P11": Field("barrier.P11", ("nx", "nx"), symmetric=True, units=("x*", "x*")),
    "P12": Field("barrier.P12", ("nx", "nx"), units=("x*", "x*")),
    "P22": Field("barrier.P22", ("nx", "nx"), symmetric=True, units=("x*", "x*")),
    "p": Field("barrier.p", (), units=()),
    "G1": Field("multipliers.G1", ("nu", "nx"), units=("u", "x*")),
    "G2": Field("multipliers.G2", ("nu", "nx"), units=("u", "x*")),
    "T": Field("multipliers.T", ("nu", "nu"), symmetric=True, units=("u*", "u*")),
}


def loop_values(v: Mapping[str, Any]) -> dict[str, Any]:
    """The values ``dynamic-analysis``'s conditions read, for the loop assembled from the
    plant (``A``, ``B``, ``C``) and the certificate's controller (exact for Fraction
    arrays): A~_i = [[A_i, 0], [Bc C, Ac]] - [0; Ec] K~, B~_i = [B_i; Ec], K~ = [Dc C, Cc],
    P from its blocks, G = [G1, G2] (:mod:`lmisafe.model.loop`)."""
    C, Ac, Bc, Cc, Dc, Ec = (v[k] for k in ("C", "Ac", "Bc", "Cc", "Dc", "Ec"))
    As, Bs, K = assemble(v["A"], v["B"], C, Ac, Bc, Cc, Dc, Ec, mul=mm)
    P = np.block([[v["P11"], v["P12"]], [np.asarray(v["P12"]).T, v["P22"]]])
    G = np.hstack([v["G1"], v["G2"]])
    return {**v, "A": As, "B": Bs, "K": K, "P": P, "G": G, "formulation": "exact"}


def conditions(v: Mapping[str, Any]) -> list[Condition]:
    """``dynamic-analysis``'s conditions on the loop with the certificate's controller."""
    return theorem4_conditions(loop_values(v))


def recover(
    Xl: np.ndarray,
    Yl: np.ndarray,
    hats: Mapping[str, np.ndarray],
    Y: np.ndarray,
    A: np.ndarray,
    B: np.ndarray,
    C: np.ndarray,
) -> dict[str, np.ndarray]:
    """(Ac, Bc, Cc, Dc, Ec) from the synthesis variables (module docstring), at the plant
    (A, B); N M' = I - Yl Xl by an SVD with balanced factors."""
    U, sv, Vt = np.linalg.svd(np.eye(Xl.shape[0]) - Yl @ Xl)
    r = np.sqrt(sv)
    N, Mt = U * r, r[:, None] * Vt  # N M' = U diag(sv) V'
    Mt_inv = Vt.T / r
    Dc = hats["Dh"]
    Cc = (hats["Ch"] - Dc @ C @ Xl) @ Mt_inv
    Bc = np.linalg.solve(N, hats["Bh"] - Yl @ B @ Dc)
    Ec = np.linalg.solve(N, hats["Eh"] @ np.linalg.inv(Y) - Yl @ B)
    rest = hats["Ah"] - N @ Bc @ C @ Xl - Yl @ B @ Cc @ Mt - Yl @ (A + B @ Dc @ C) @ Xl
    Ac = np.linalg.solve(N, rest) @ Mt_inv
    return {"Ac": Ac, "Bc": Bc, "Cc": Cc, "Dc": Dc, "Ec": Ec}


def _analysis_of(problem: Problem, ctl: Mapping[str, np.ndarray]) -> Problem:
    """The ``dynamic-analysis`` problem of the plant with the controller ``ctl`` (the loop of
    :mod:`lmisafe.model.loop`, in whatever coordinates ``problem`` is)."""
    from lmisafe.model.loop import DynamicController, Loop

    assert problem.output_C is not None
    C = np.asarray(problem.output_C, dtype=float)
    dyn = DynamicController(ctl["Ac"], ctl["Bc"], ctl["Cc"], ctl["Dc"])
    loop = Loop(tuple(problem.A), tuple(problem.B), C, dyn, None, ctl["Ec"], False)
    As, Bs = loop.vertices()
    design = replace(problem.design, method=ANALYSIS, formulation="exact")
    return problem.with_changes(
        A=tuple(As), B=tuple(Bs), K=loop.gain(), loop=loop, output_C=None, design=design
    )


def synthesis_lmis(
    cp: Any,
    problem: Problem,
    v: Mapping[str, Any],
    mu2: Any,
    nominal: tuple[np.ndarray, np.ndarray] | None = None,
) -> list[tuple[str, Any]]:
    """(26-dyn) per vertex, (27-dyn) per input and the recovery's conditioning LMI, as
    (name, matrix that must be > 0), in the synthesis variables ``v`` (Xl, Yl, Ah, Bh, Ch,
    Dh, Eh, Zh, Y).  ``nominal = (A0, B0)``: Yl is data (a constant) and the new variables
    are those of the controller recovered at (A0, B0), so that at vertex i they are
    Ah + Yl dA_i Xl + Yl dB_i Ch, Bh + Yl dB_i Dh, Eh + Yl dB_i Y (dA_i = A_i - A0,
    dB_i = B_i - B0): linear, and the LMIs at the vertices are then exactly the sector
    conditions of that one controller at every vertex (module docstring, "Polytopic
    plants")."""
    C = np.asarray(problem.output_C, dtype=float)
    Xl, Yl, Ah, Bh, Ch, Dh, Eh, Zh, Y = (
        v[k] for k in ("Xl", "Yl", "Ah", "Bh", "Ch", "Dh", "Eh", "Zh", "Y")
    )
    n, nu = problem.n_x, problem.n_u
    eye = np.eye(n)
    out = []
    for i, (A, B) in enumerate(zip(problem.A, problem.B, strict=True)):
        Ahi, Bhi, Ehi = Ah, Bh, Eh
        if isinstance(Ah, list):  # one per vertex (the relaxation of a polytope)
            Ahi, Bhi, Ehi = Ah[i], Bh[i], Eh[i]
        elif nominal is not None:
            dA, dB = A - nominal[0], B - nominal[1]
            Ahi = Ah + Yl @ dA @ Xl + Yl @ dB @ Ch
            Bhi = Bh + Yl @ dB @ Dh
            Ehi = Eh + Yl @ dB @ Y
        Phi = cp.bmat([[A @ Xl + B @ Ch, A + B @ Dh @ C], [Ahi, Yl @ A + Bhi @ C]])
        Psi = cp.vstack([B @ Y, Ehi]) - Zh.T
        M = cp.bmat([[Phi + Phi.T, Psi], [Psi.T, -2 * Y]])
        out.append((f"(26-dyn) vertex {i + 1}", -M))
    Pi = cp.bmat([[Xl, eye], [eye, Yl]])
    KPi = cp.hstack([Ch, Dh @ C])
    for j in range(nu):
        d = KPi[j : j + 1, :] - Zh[j : j + 1, :]
        mu = cp.reshape(mu2[j], (1, 1), order="F")
        out.append((f"(27-dyn) input {j + 1}", cp.bmat([[Pi, d.T], [d, mu]])))
    # conditioning of the recovery: Xl ⪰ RHO^2 Yl^-1, so every eigenvalue of Yl Xl is at
    # least RHO^2 and N M' = I - Yl Xl is far from singular (at the max-h optimum the
    # projection E(Xl^-1, 1) and the section E(Yl, 1) of B would otherwise coincide)
    out.append(("recovery (Xl ⪰ rho^2 Yl^-1)", cp.bmat([[Xl, RHO * eye], [RHO * eye, Yl]])))
    return out


def hat_bound(cp: Any, v: Mapping[str, Any], nu: int) -> list[Any]:
    """||[[Ah, Bh, Eh], [Ch, Dh, 0]]||_2 <= HAT_BOUND (see HAT_BOUND), per vertex for
    vertex-dependent Ah, Bh, Eh."""
    each = (
        zip(v["Ah"], v["Bh"], v["Eh"], strict=True)
        if isinstance(v["Ah"], list)
        else [(v["Ah"], v["Bh"], v["Eh"])]
    )
    out = []
    for Ah, Bh, Eh in each:
        hat = cp.bmat([[Ah, Bh, Eh], [v["Ch"], v["Dh"], np.zeros((nu, nu))]])
        out.append(cp.sigma_max(hat) <= HAT_BOUND)
    return out


def robust_recovery(
    pr: Problem, Yv: np.ndarray, mu2v: np.ndarray, aux: AuxSolve
) -> dict[str, np.ndarray] | None:
    """A controller certified at every vertex by the synthesis LMIs with Yl fixed and the
    new variables of the controller at the vertices' mean (:func:`synthesis_lmis` with
    ``nominal``): the Yl of ROBUST_SCALES in turn (built from ``Yv``), the first that has a
    point; None when none has."""
    import cvxpy as cp

    assert pr.output_C is not None
    n, nu, ny = pr.n_x, pr.n_u, pr.output_C.shape[0]
    A0, B0 = np.mean(np.asarray(pr.A), axis=0), np.mean(np.asarray(pr.B), axis=0)
    Yp = cp.Parameter((n, n), symmetric=True)
    y = cp.Variable(nu)
    v = {
        "Xl": cp.Variable((n, n), symmetric=True),
        "Yl": Yp,
        "Ah": cp.Variable((n, n)),
        "Bh": cp.Variable((n, ny)),
        "Ch": cp.Variable((nu, n)),
        "Dh": cp.Variable((nu, ny)),
        "Eh": cp.Variable((n, nu)),
        "Zh": cp.Variable((nu, 2 * n)),
        "Y": cp.diag(y),
    }
    m = pr.design.margin
    cons = [y >= m, *hat_bound(cp, v, nu)]
    for _, M in synthesis_lmis(cp, pr, v, mu2v, (A0, B0)):
        S = (M + M.T) / 2
        cons.append(S >> m * np.eye(S.shape[0]))
    if pr.S_given:
        cons.append(pr.s * np.linalg.inv(pr.S) - v["Xl"] >> m * np.eye(n))
    if pr.safe_faces is not None:
        for fk, gk in zip(pr.safe_faces.F, pr.safe_faces.g, strict=True):
            cons.append(gk**2 - fk @ v["Xl"] @ fk >= m)
    prob = cp.Problem(cp.Minimize(0), cons)
    Cp = np.asarray(pr.output_C, dtype=float)
    measured = Cp.T @ np.linalg.solve(Cp @ Cp.T, Cp) * (np.trace(Yv) / n)  # on range(C')
    for k, c in ROBUST_SCALES:
        Yp.value = c * (Yv + k * measured)
        if aux(prob, pr.solver.name)[0]:
            break
    else:
        return None
    Yv = Yp.value
    yv = np.asarray(y.value, dtype=float).reshape(-1)
    hats = {
        k: np.asarray(v[k].value, dtype=float).reshape(v[k].shape)
        for k in ("Ah", "Bh", "Ch", "Dh", "Eh")
    }
    Xv = np.asarray(v["Xl"].value, dtype=float)
    return recover((Xv + Xv.T) / 2, Yv, hats, np.diag(yv), A0, B0, np.asarray(pr.output_C))


def formulate(problem: Problem) -> Formulation:
    """The synthesis LMIs (module docstring) in cvxpy; the extraction recovers the controller
    and re-certifies it by ``dynamic-analysis``'s program."""
    import cvxpy as cp

    from lmisafe.methods.containment import SetContainment
    from lmisafe.methods.formulation import Formulation, lmis_hold, sym_value
    from lmisafe.methods.theorem4 import add_sector_multiplier
    from lmisafe.methods.theorem4 import formulate as analysis_formulate

    assert problem.output_C is not None
    n, nu = problem.n_x, problem.n_u
    C = np.asarray(problem.output_C, dtype=float)
    ny = C.shape[0]
    f = Formulation(problem.method, problem)
    Xl = f.var("X", (n, n), symmetric=True)
    Yl = f.var("Yl", (n, n), symmetric=True)
    N = problem.N
    # one plant: the new variables of the controller; a polytope: one set per vertex (the
    # values a common controller would give them there), a relaxation
    Ah: Any = f.var("Ah", (n, n)) if N == 1 else [f.var(f"Ah{i}", (n, n)) for i in range(N)]
    Bh: Any = f.var("Bh", (n, ny)) if N == 1 else [f.var(f"Bh{i}", (n, ny)) for i in range(N)]
    Ch = f.var("Ch", (nu, n))
    Dh = f.var("Dh", (nu, ny))
    Eh: Any = f.var("Eh", (n, nu)) if N == 1 else [f.var(f"Eh{i}", (n, nu)) for i in range(N)]
    Zh = f.var("Zh", (nu, 2 * n))
    y = f.var("y", (nu,))
    Y = cp.diag(y)
    mu2 = f.param("mu2", (nu,), nonneg=True)
    v = {"Xl": Xl, "Yl": Yl, "Ah": Ah, "Bh": Bh, "Ch": Ch, "Dh": Dh, "Eh": Eh, "Zh": Zh, "Y": Y}
    for name, M in synthesis_lmis(cp, problem, v, mu2):
        f.lmi(name, M, symmetric=True, decrease=name.startswith("(26"))
    add_sector_multiplier(f, y, problem)
    # the synthesis variables bounded in balanced coordinates (a realization of moderate
    # size: without it an interior point drifts along an unbounded face, I - Yl Xl
    # becomes nearly singular and the recovered controller's entries reach 1e5)
    f.constraints.extend(hat_bound(cp, v, nu))
    # B ⊆ S x R^n: the projection E(Xl^-1, 1) inside S (every set kind of S)
    outer_view = problem.with_changes(design=replace(problem.design, objective="feasibility"))
    outer = SetContainment(f, outer_view, [Xl], [("", "", "B ⊆ S", "X")], inner=[False])
    # I x {0} ⊆ B: the section E(Yl, 1) contains I (g = 1/h a variable for max-h)
    max_h = problem.design.objective == "max-h"
    g = f.var("g") if max_h else f.param("g", nonneg=True)
    poly = problem.initial_polytope
    Hp = f.param("H", (n, n), symmetric=True) if poly is None else None
    if Hp is not None:
        f.lmi("I x {0} ⊆ B (H/h - Yl)", g * Hp - Yl)
    else:
        assert poly is not None
        for k, v in enumerate(poly.points):
            f.scalar(f"I x {{0}} ⊆ B (1/h - v'Yl v, vertex {k + 1} of I)", g - v @ Yl @ v)
    if max_h:
        f.objective = cp.Minimize(g)
    certified: dict[str, Any] = {}

    def set_data(pr: Problem) -> None:
        assert pr.u_max is not None
        mu2.value = np.asarray(pr.u_max, dtype=float) ** 2
        outer.set_data(pr)
        if Hp is not None:
            Hp.value = np.asarray(pr.H, dtype=float)
        if not max_h:
            g.value = 1.0 / pr.h

    def extract(pr: Problem, aux: AuxSolve | None) -> dict[str, Any]:
        def value(e: Any) -> np.ndarray:  # a vertex-dependent one: its mean over vertices
            if isinstance(e, list):
                return np.mean([value(x) for x in e], axis=0)
            return np.asarray(e.value, dtype=float).reshape(e.shape)

        hats = {
            k: value(e) for k, e in (("Ah", Ah), ("Bh", Bh), ("Ch", Ch), ("Dh", Dh), ("Eh", Eh))
        }
        yv = np.asarray(y.value, dtype=float).reshape(-1)
        Xv, Yv = sym_value(Xl.value), sym_value(Yl.value)
        if aux is None:
            raise ValueError("no auxiliary solver to re-certify the recovered controller")
        # the controller recovered at the vertices' mean, then (N > 1) at each vertex; each
        # re-certified by dynamic-analysis's program on its loop; the best kept
        A0, B0 = np.mean(np.asarray(pr.A), axis=0), np.mean(np.asarray(pr.B), axis=0)
        candidates = [recover(Xv, Yv, hats, np.diag(yv), A0, B0, C)]
        if pr.N > 1:  # then the controller certified at every vertex with Yl fixed
            robust = robust_recovery(pr, Yv, np.asarray(mu2.value, dtype=float), aux)
            if robust is not None:
                candidates.insert(0, robust)
        best: tuple[float, dict[str, Any], dict[str, Any]] | None = None
        why = []
        for ctl in candidates:
            ana = analysis_formulate(_analysis_of(pr, ctl))
            usable, status = aux(ana.cvx_problem(), pr.solver.name)
            if not usable or not lmis_hold(ana, 0.5):
                why.append(status)
                continue
            parts = ana.extract()
            level = float(parts.get("problem_changes", {}).get("h", pr.h))
            if best is None or level > best[0]:
                best = (level, ctl, parts)
            if not max_h:
                break
        if best is None:
            raise ValueError(
                f"no recovered controller is certified by {ANALYSIS} ({', '.join(why)})"
            )
        _, ctl, parts = best
        certified.clear()
        certified.update(parts.pop("problem_changes", {}))
        P = np.asarray(parts["barrier"]["P"], dtype=float)
        G = np.asarray(parts["multipliers"]["G"], dtype=float)
        return {
            "controller": ctl,
            "barrier": {
                "P11": P[:n, :n],
                "P12": P[:n, n:],
                "P22": P[n:, n:],
                "p": parts["barrier"]["p"],
            },
            "multipliers": {"G1": G[:, :n], "G2": G[:, n:], "T": parts["multipliers"]["T"]},
        }

    def changes() -> dict[str, float]:
        return dict(certified)

    return f.complete(problem, set_data, extract, changes)


def analysis_problem(cert: Mapping[str, Any]) -> dict[str, Any]:
    """The ``dynamic-analysis`` problem (a problem mapping, the file's shape) of a
    ``dynamic-output`` certificate's controller: the embedded problem with
    ``controller.dynamic`` and ``anti_windup.Ec`` given."""
    import copy

    prob = copy.deepcopy(dict(cert["problem"]))
    ctl = cert["controller"]
    prob["controller"] = {"dynamic": {k: ctl[k] for k in ("Ac", "Bc", "Cc", "Dc")}}
    prob["anti_windup"] = {"Ec": ctl["Ec"]}
    prob["design"] = {**prob.get("design", {}), "method": ANALYSIS, "formulation": "exact"}
    return prob


def solver_size(problem: Problem) -> tuple[int, list[int]]:
    """(m, PSD cone orders) of the synthesis program."""
    n, nu, N = problem.n_x, problem.n_u, problem.N
    ny = n if problem.output_C is None else problem.output_C.shape[0]
    m = n * (n + 1) + n * n + n * ny + nu * n + nu * ny + n * nu + 2 * n * nu + nu + 1
    return m, [2 * n + nu] * N + [2 * n + 1] * nu + [n, n]


def certified_claim(formulation: str, vertices: int) -> str:
    """The claim of a valid certificate (module docstring)."""
    return (
        f"With the certificate's controller xc' = Ac xc + Bc y + Ec (sat(u) - u), "
        f"u = Cc xc + Dc y, for every plant state x0 in I with the controller at rest "
        f"(xc(0) = 0) {over_alpha(vertices, common=True)}, the saturated loop stays in "
        f"B = E(P, 1) in (x, xc) {CONVERGES}; the plant part of B lies in S and B ⊆ D_u (27), "
        "where the sector condition (9) holds."
    )


register(
    Method(
        "dynamic-output",
        "Full-order dynamic output feedback with anti-windup (Scherer-Gahinet-Chilali change "
        "of variables), re-certified by dynamic-analysis",
        FIELDS,
        conditions,
        formulate,
        certified_claim,
        objectives=("max-h", "feasibility"),
        formulations=("exact",),
        polyhedral_sets=True,
        problem_requires=("saturation", "output"),
        label="dynamic output feedback",
        gain=DESIGNS,
        saturation=USES,
        default_rank=None,
        solver_size=solver_size,
        structures=("output",),
    )
)
