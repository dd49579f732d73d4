"""I ⊆ B ⊆ S in cvxpy, in the paper's formulation and in the exact (sigma-free) one.

Shared by Theorem 4 and Corollary 5 (and the saturated analysis), which differ only in the
invariance LMIs ((26)-(27) or (29)).  W = P^-1 throughout.

``paper`` — (22)-(25) as printed, sigma1 fixed (Remark 2), sigma2 and p variables:

* (22) p - sigma2 h > 0,           (23) sigma1 s - p > 0,
* (24) [[W, I], [I, sigma2 H]] > 0, (25) [[W, sigma1 W S], [sigma1 S W, sigma1 S]] > 0.

``exact`` — the same two containments without multipliers.  For centred ellipsoids the
S-procedure is lossless: E(H, h) ⊆ E(P, p) iff P/p ⪯ H/h, and E(P, p) ⊆ E(S, s) iff
P/p ⪰ S/s.  B = E(P, p) depends on P/p only, so take p = 1:

* I ⊆ B  ⇔  P ⪯ H/h  ⇔  [[W, I], [I, H/h]] ⪰ 0 (Schur complement on H/h ≻ 0): this is (24)
  with sigma2 = 1/h, and (22) (then 1 - 1 = 0) is dropped.  No inverse of H is formed.
* B ⊆ S  ⇔  P ⪰ S/s  ⇔  [[W, W S/s], [S W/s, S/s]] ⪰ 0 (Schur complement on S/s ≻ 0 gives
  W - W S W / s ⪰ 0, congruence with P gives P - S/s ⪰ 0): this is (25) with sigma1 = 1/s,
  and (23) is dropped.  Linear in W; no inverse of S is formed.

Both are imposed with the margin of every strict LMI (``M ⪰ margin I``), which keeps the
independent (non-strict, semantic) checks I ⊆ B, B ⊆ S conclusive in floating point.

Reduced form (the default, ``reduced=True``): n_x-blocks instead of 2n_x-blocks
-------------------------------------------------------------------------------
An interior-point solver's work grows with the size of the PSD blocks, and the 2n_x x 2n_x
blocks of (24), (25) carry n_x x n_x identity and data blocks.  The same feasible set of W
(hence of P, K, G) is described by n_x-blocks (Schur complements on the data blocks, which
are positive definite: H, S > 0 and sigma1, sigma2 > 0):

* paper, with tau = 1/sigma2 (a variable) and m = min(sigma1 s, 1) (``p < 1``, Theorem 4) or
  m = sigma1 s (Corollary 5, no p < 1): there is a p with sigma2 h < p < m iff
  sigma2 h < m iff tau > h / m, so p is eliminated and (22), (23), p < 1 become
  ``tau - h/m > 0``; (24) [[W, I], [I, sigma2 H]] > 0 iff W - tau H^-1 > 0; (25) with sigma1
  fixed iff P - sigma1 S > 0 iff W < S^-1 / sigma1.  All linear in (W, tau).  The certificate
  is written in the paper's variables: sigma2 = 1/tau and p = m - margin (the largest level
  with the margin on (23) / p < 1, so B = E(P, p) is the largest barrier set the solution
  certifies), or the midpoint of (sigma2 h, m) when that interval is narrower than two
  margins.  The independent check reads (22)-(25) in P-coordinates, unchanged.
* exact: [[W, I], [I, H/h]] ⪰ 0 iff W ⪰ h H^-1; [[W, W S/s], [S W/s, S/s]] ⪰ 0 iff
  W ⪯ s S^-1.

``max-h`` in the exact formulation: one SDP in h itself
-------------------------------------------------------
I ⊆ B is W ⪰ h H^-1, linear in (W, h): with h a *variable* the largest certifiable level is
one SDP, maximize h, with h > 0 imposed like every strict inequality (``h ⪰ margin``: without
it a problem whose invariance LMIs need W near 0 would "certify" a negative level; with it
"infeasible" means that no level h ≥ margin is certifiable).  Reduced form:
``W - h H^-1 ⪰ margin I``, the fixed-h LMI with h free, so its optimum is the boundary a
bisection on ``initial.h`` finds (same LMIs, same margin).
Full form: ``[[W, h I], [h I, h H]] ⪰ margin I`` (for h > 0 its Schur complement on h H is
W - h H^-1), linear in (W, h) and without an inverse of H; its block h H ⪰ margin I adds
h ≥ margin / lambda_min(H).  Both are homogeneous in the scale of the optimum: W ≈ h H^-1,
so every block is of the order of h.  (The earlier form, [[W, I], [I, g H]] with g = 1/h,
mixed W ~ h with g H ~ 1/h: on a two-input plant with h ≈ 596 it answered 593.5, 585.6,
504.7 as a safe set that does not bind was relaxed from 10^-6 I to 10^-10 I; this form
answers 595.68 each time, ``tests/test_max_h.py``.)  The full form's B ⊆ S block keeps a
floor of its own: S/s ⪰ margin I, so it is infeasible once lambda_min(S)/s < margin (the
reduced s S^-1 - W ⪰ margin I has none).  The certificate states the level it certifies:
``problem.initial.h`` is the solver's h rounded *down* to 6 significant digits
(:meth:`Containment.problem_changes`), which only relaxes I ⊆ B.

The sigma1 trap of the paper formulation (Theorem 4)
----------------------------------------------------
With sigma1 fixed, (25) is P ⪰ sigma1 S and (23), p < 1 are p < m = min(sigma1 s, 1).  Write
the barrier as B = E(Q, 1), Q = P/p.  Then B ⊆ E(S, m / sigma1) (from Q ⪰ (sigma1 / p) S),
and (27), stated on E(P, 1) = E(Q, 1/p), puts B's level-1/m enlargement inside D_u (8).
The exact formulation asks only B ⊆ E(S, s) and B ⊆ D_u.  So the paper's LMIs lose nothing
iff sigma1 s = 1 (sigma1 = 1/s makes them equivalent to the exact ones, up to the margin);
otherwise, with f = min(sigma1 s, 1 / (sigma1 s)) < 1, any exact barrier E(Q, 1) scaled
to E(Q/f, 1) fits the paper's containments (the invariance LMIs are homogeneous in W), and
nothing better is guaranteed: the largest certifiable h (and the barrier's level) can be as
small as f times the exact formulation's.  :func:`sigma1_warnings` says so.  (Corollary 5
has no p < 1, so for it (23), (25) lose nothing; its input bound is on E(P, 1).)

H^-1 and S^-1 are computed in floating point when the data are set; an error there moves the
solver's feasible set by rounding, never the certificate's validity (the check uses H and S
as stored).  The full 2n_x-block form is kept (``add_containment(..., reduced=False)``, or
a method's ``formulate(problem, reduced=False)``) as the reference the tests compare
against.

References
----------
Lacerda & Silva, Theorem 4, eqs. (22)-(25); Remark 2 (sigma1 fixed).  S. Boyd et al.,
*Linear Matrix Inequalities in System and Control Theory*, SIAM 1994, sec. 2.6.3
(lossless S-procedure for two quadratic forms) and sec. 5.2.2 (ellipsoid containment).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from lmisafe.methods import Field

if TYPE_CHECKING:
    from lmisafe.methods.formulation import Formulation
    from lmisafe.model.problem import Problem

__all__ = [
    "Containment",
    "VertexContainment",
    "add_containment",
    "round_down",
    "sigma1_loss",
    "sigma1_warnings",
]


def round_down(x: float, digits: int = 6) -> float:
    """``x > 0`` rounded *down* to ``digits`` significant digits (a level certified at x is
    certified at anything smaller, so the stored level is readable and still certified)."""
    if not x > 0:
        return x
    e = int(np.floor(np.log10(x))) - digits + 1
    from decimal import Decimal

    m = int((Decimal(x).scaleb(-e)).to_integral_value(rounding="ROUND_FLOOR"))  # exact
    # the float of the decimal m * 10^e itself (5.49442, not 549442 * 1e-5 =
    # 5.494420000000001): a short number as stored and printed, one decimal step lower when
    # that float lies above x
    for k in (m + 1, m, m - 1):  # m + 1: x itself when x is the float of that decimal
        y = float(f"{k}e{e}")
        if y <= x:
            return y
    return float(np.nextafter(x, 0.0))


def sigma1_loss(sigma1: float, s: float) -> float:
    """f = min(sigma1 s, 1 / (sigma1 s)) <= 1: the paper formulation's largest certifiable h
    (with p < 1, Theorem 4) can be as small as f times the exact formulation's; f = 1 iff
    sigma1 = 1/s (see the module docstring, "The sigma1 trap")."""
    x = sigma1 * s
    return min(x, 1.0 / x)


def sigma1_warnings(problem: Problem, *, level_below_one: bool) -> list[str]:
    """The sigma1 trap, in words, for a problem in the paper formulation with sigma1 fixed
    and sigma1 s != 1 (``level_below_one``: the method also requires p < 1, Theorem 4; only
    then do (23), (25) lose anything); empty otherwise."""
    d = problem.design
    if d.formulation != "paper" or d.sigma1_auto or not level_below_one:
        return []
    sigma1, s = d.sigma1, problem.s
    f = sigma1_loss(sigma1, s)
    if not f < 1 - 1e-9:
        return []
    if sigma1 * s > 1:
        why = (
            f"(25) P ⪰ sigma1 S and p < 1 confine the barrier E(P, p) to E(S, 1/sigma1) = "
            f"E(S, {1 / sigma1:g}) instead of the safe set E(S, {s:g})"
        )
    else:
        why = (
            f"(23) p < sigma1 s = {sigma1 * s:g} while (27) holds on E(P, 1): the barrier "
            f"E(P, p) must fit level {sigma1 * s:g} of the region D_u (8) where the sector "
            "condition (9) holds"
        )
    return [
        f"paper formulation with design.sigma1 = {sigma1:g} fixed and safe.s = {s:g} "
        f"(sigma1 s = {sigma1 * s:g}, not 1): {why}; the largest certifiable h and barrier "
        f"can be as small as {f:.3g} times the exact formulation's (in level; semi-axes "
        f"x{f**0.5:.3g}). Fix: design.sigma1: {1 / s:g} (= 1/s, loses nothing), "
        "design.sigma1: auto, or design.formulation: exact."
    ]


class Containment:
    """The containment LMIs added to a formulation, and how to read their values back.

    Attributes
    ----------
    p : cvxpy expression or float
        The barrier level: a variable (paper) or 1.0 (exact).
    h_var : cvxpy Variable or None
        Exact ``max-h``: the initial level h, a variable (maximized by
        :func:`lmisafe.methods.objectives.set_objective`); None otherwise.
    """

    def __init__(
        self,
        f: Formulation,
        problem: Problem,
        W: Any,
        *,
        level_below_one: bool = False,
        reduced: bool = True,
    ) -> None:
        import cvxpy as cp

        n = problem.n_x
        I = np.eye(n)
        self.exact = problem.design.formulation == "exact"
        self.max_h = problem.design.objective == "max-h"
        self.h_var: Any = None
        self.sigma2: Any = None
        self.tau: Any = None
        self.reduced = reduced
        self.level_below_one = level_below_one
        self.margin = problem.design.margin
        self.problem_data = problem
        self.p: Any = 1.0  # a variable in the full paper form; a number otherwise
        self._data: dict[str, Any] = {}
        self.sets: SetContainment | None = None
        if self.exact and (
            self.reduced or problem.initial_polytope or problem.safe_faces or problem.loop
        ):
            # the exact formulation asks the set kinds (a polytope initial set, safe faces:
            # lmisafe.model.polyhedra), in the reduced n_x-block form whatever ``reduced``
            self.sets = SetContainment(f, problem, [W])
            self.h_var = self.sets.h_var
        elif self.reduced:
            self.tau = f.var("tau")  # tau = 1/sigma2
            h_m = f.param("h_over_m", nonneg=True)
            Hinv = f.param("H_inv", (n, n), symmetric=True)
            Sinv = f.param("S_inv_over_sigma1", (n, n), symmetric=True)
            f.scalar("(22)-(23) p eliminated: tau - h/m", self.tau - h_m)
            f.lmi("(24) reduced: W - tau H^-1", W - self.tau * Hinv)
            f.lmi("(25) reduced: S^-1/sigma1 - W", Sinv - W)
            self._data = {"h_over_m": h_m, "H_inv": Hinv, "S_inv_over_sigma1": Sinv}
        elif self.exact:
            S_s = f.param("S_over_s", (n, n), symmetric=True)
            if self.max_h:
                self.h_var = f.var("h")  # [[W, hI], [hI, hH]] ⪰ 0 iff W ⪰ h H^-1 (h > 0)
                f.scalar("h > 0", self.h_var)
                H = f.param("H", (n, n), symmetric=True)
                hI = self.h_var * I
                f.lmi(
                    "I ⊆ B ([[W, h I], [h I, h H]], h a variable)",
                    cp.bmat([[W, hI], [hI, self.h_var * H]]),
                )
                self._data = {"H": H, "S_over_s": S_s}
            else:
                H_h = f.param("H_over_h", (n, n), symmetric=True)
                f.lmi("I ⊆ B (24, sigma2 = 1/h)", cp.bmat([[W, I], [I, H_h]]))
                self._data = {"H_over_h": H_h, "S_over_s": S_s}
            f.lmi("B ⊆ S (25, sigma1 = 1/s)", cp.bmat([[W, W @ S_s], [S_s @ W, S_s]]))
        else:
            self.sigma2 = f.var("sigma2")
            self.p = f.var("p")
            h = f.param("h", nonneg=True)
            H = f.param("H", (n, n), symmetric=True)
            s1s = f.param("sigma1_s", nonneg=True)
            s1S = f.param("sigma1_S", (n, n), symmetric=True)
            f.scalar("(22) p - sigma2 h", self.p - self.sigma2 * h)
            f.scalar("(23) sigma1 s - p", s1s - self.p)
            f.lmi("(24)", cp.bmat([[W, I], [I, self.sigma2 * H]]))
            f.lmi("(25)", cp.bmat([[W, W @ s1S], [s1S @ W, s1S]]))
            self._data = {"h": h, "H": H, "sigma1_s": s1s, "sigma1_S": s1S}

    def _m(self, pr: Problem) -> float:
        """m = min(sigma1 s, 1) (with p < 1) or sigma1 s: the upper end for p."""
        m = pr.design.sigma1 * pr.s
        return min(m, 1.0) if self.level_below_one else m

    def set_data(self, pr: Problem) -> None:
        from lmisafe.methods.formulation import inv_sym

        d = self._data
        self.problem_data = pr
        if self.sets is not None:
            self.sets.set_data(pr)
        elif self.reduced:
            d["h_over_m"].value = pr.h / self._m(pr)
            d["H_inv"].value = inv_sym(pr.H)
            d["S_inv_over_sigma1"].value = inv_sym(pr.S) / pr.design.sigma1
        elif self.exact:
            d["S_over_s"].value = pr.S / pr.s
            if self.max_h:
                d["H"].value = pr.H
            else:
                d["H_over_h"].value = pr.H / pr.h
        else:
            d["h"].value = pr.h
            d["H"].value = pr.H
            d["sigma1_s"].value = pr.design.sigma1 * pr.s
            d["sigma1_S"].value = pr.design.sigma1 * pr.S

    def level(self) -> float:
        """p (the solver's value; 1.0 in the exact formulation)."""
        from lmisafe.methods.formulation import scalar_value

        if self.exact:
            return 1.0
        if self.reduced:
            return self._reduced_p(self.problem_data)
        return scalar_value(self.p)

    def _sigma2(self) -> float:
        from lmisafe.methods.formulation import scalar_value

        if self.reduced:
            tau = scalar_value(self.tau)
            if not tau > 0:
                raise ValueError(f"tau = 1/sigma2 = {tau!r} is not positive")
            return 1.0 / tau
        return scalar_value(self.sigma2)

    def _reduced_p(self, pr: Problem) -> float:
        """A level p with sigma2 h < p < m (see the module docstring)."""
        lo, hi = self._sigma2() * pr.h, self._m(pr)
        if hi - lo > 2 * self.margin:
            return hi - self.margin
        return (lo + hi) / 2

    def multipliers(self, pr: Problem) -> dict[str, float]:
        """sigma1, sigma2 (paper); none in the exact formulation."""
        if self.exact:
            return {}
        return {"sigma1": pr.design.sigma1, "sigma2": self._sigma2()}

    @property
    def g(self) -> Any:
        """What the methods hand to :func:`~lmisafe.methods.objectives.set_objective` as
        the max-h variable: :attr:`h_var` (the name is from when it was g = 1/h)."""
        return self.h_var

    def problem_changes(self) -> dict[str, float]:
        """For exact max-h: the certified level h (the solver's, rounded down to 6
        significant digits), which becomes the certificate's ``problem.initial.h``; nothing
        otherwise."""
        from lmisafe.methods.formulation import scalar_value

        if self.h_var is None:
            return {}
        h = scalar_value(self.h_var)
        if not (h > 0 and np.isfinite(h)):
            raise ValueError(f"the solver's largest level h = {h!r} is not positive")
        return {"h": round_down(h)}


def add_containment(
    f: Formulation,
    problem: Problem,
    W: Any,
    *,
    level_below_one: bool = False,
    reduced: bool = True,
) -> Containment:
    """Add I ⊆ B ⊆ S to ``f`` in the problem's formulation (see the module docstring).

    Parameters
    ----------
    f : Formulation
        The formulation the LMIs are added to.
    problem : Problem
        Its problem (formulation, objective, margin).
    W : cvxpy expression
        W = P^-1.
    level_below_one : bool
        The method also requires p < 1 (Theorem 4); the reduced paper form then folds it
        into m = min(sigma1 s, 1), and the method must not impose it again
        (:attr:`Containment.p` is a number, not a variable, in the reduced form).
    reduced : bool
        The reduced n_x-block form (default) or the full 2n_x-block form of the module
        docstring; both describe the same feasible set of W.
    """
    return Containment(f, problem, W, level_below_one=level_below_one, reduced=reduced)


#: Fields in which feasibility of (22)-(25) with a common W is monotone, in both formulations
#: (the exact one's full and reduced forms have the same feasible set of W: the reduced
#: reading holds for both).
SET_MONOTONE: dict[str, tuple[str, str]] = {
    r"initial\.h": (
        "decreasing",
        "(22) p - sigma2 h > 0 with sigma2 > 0 (from (24)) in the paper formulation, "
        "W - h H^-1 >= 0 (I ⊆ B) in the exact one: a larger h only tightens it",
    ),
    r"design\.margin": (
        "decreasing",
        "every strict LMI is imposed as M >= margin I: a larger margin only tightens it",
    ),
    r"safe\.s": (
        "increasing",
        "(23) sigma1 s - p > 0 with sigma1 > 0 in the paper formulation, s S^-1 - W >= 0 "
        "(B ⊆ S) in the exact one: a larger s only relaxes it",
    ),
}

#: (27): the input-region LMI grows with mu_0.
U_MAX_MONOTONE: dict[str, tuple[str, str]] = {
    r"saturation\.u_max(\[\d+\])?": (
        "increasing",
        "(27): a larger mu_0(j) adds diag(0, d) with d >= 0 to the LMI",
    ),
}


def common_w_size(problem: Problem) -> tuple[int, list[int]]:
    """(m, PSD cone orders) of a common-W program: W, R, Z, Y and the scalars; one
    (n_x + n_u)-order cone per vertex, n_u of order n_x + 1 and two of order n_x."""
    n, nu, N = problem.n_x, problem.n_u, problem.N
    m = n * (n + 1) // 2 + 2 * n * nu + nu + 4
    return m, [n + nu] * N + [n + 1] * nu + [n, n]


# --------------------------------------------------------------------------- certificate fields
# The numbers a certificate of a common-W method carries, declared once (with their units,
# :mod:`lmisafe.methods.scaling`): the gain, the barrier E(P, p), Lemma 1's T and the
# S-procedure multipliers of (22)-(25), which the exact formulation does not have.

GAIN_FIELD = Field("controller.K", ("nu", "nx"), units=("u", "x*"))
BARRIER_FIELDS = {
    "P": Field("barrier.P", ("nx", "nx"), symmetric=True, units=("x*", "x*")),
    "p": Field("barrier.p", (), units=()),
}
SECTOR_T_FIELD = Field("multipliers.T", ("nu", "nu"), units=("u*", "u*"))
SIGMA_FIELDS = {
    "sigma1": Field("multipliers.sigma1", (), units=()),
    "sigma2": Field("multipliers.sigma2", (), units=()),
}
#: The solver's variables (informational): W = P^-1, Y = T^-1, R = K W.
W_VARIABLE = Field("variables.W", ("nx", "nx"), symmetric=True, units=("x", "x"))
Y_VARIABLE = Field("variables.Y", ("nu", "nu"), units=("u", "u"))
R_VARIABLE = Field("variables.R", ("nu", "nx"), units=("u", "x"))


def exact_fields(fields: dict[str, Field]) -> dict[str, Field]:
    """The fields of the exact formulation: the paper's without sigma1, sigma2."""
    return {k: v for k, v in fields.items() if k not in SIGMA_FIELDS}


class SetContainment:
    """I ⊆ E(W_k^-1, 1) ⊆ S for barrier matrices W_k in the exact formulation (p = 1), as
    the problem's set kinds ask (:mod:`lmisafe.model.polyhedra`), with h a variable
    (:attr:`h_var`) for ``max-h``:

    * I = E(H, h): ``W_k - h H^-1 ⪰ margin I``; I = sqrt(h) conv{v_j} (box or vertices):
      ``W_k - h v_j v_j' ⪰ margin I`` for every vertex (linear in (W, h) either way);
    * S = E(S, s) (when the file gives it): ``s S^-1 - W_k ⪰ margin I``; each face f'x <= g:
      ``g^2 - f'W_k f >= margin`` (the support function of E(W_k^-1, 1) is sqrt(f'W_k f)).

    One mechanism for every method that states its containments on W: the common-W methods
    (through :class:`Containment`), the vertex barriers of the dilated methods
    (:class:`VertexContainment`), the pieces of ``hull``.  ``names`` gives, per W, the
    labels (inner set, its matrix, outer set, its matrix) the LMIs are named with; ``inner``
    says which W must contain I (default all).  A single W keeps the names of (24) and (25)
    in their reduced forms."""

    def __init__(
        self,
        f: Formulation,
        problem: Problem,
        Ws: list[Any],
        names: list[tuple[str, str, str, str]] | None = None,
        *,
        inner: list[bool] | None = None,
    ) -> None:
        n, N = problem.n_set, problem.n_x
        # the sets live on the first n coordinates (the plant's, with a dynamic controller:
        # lmisafe.model.loop): I x {0} ⊆ E(W^-1, 1) iff W - E'(h H^-1)E ⪰ 0 (E = [I 0]), and
        # E(W^-1, 1) ⊆ S x R^(N-n) iff the projection E(W_11^-1, 1) ⊆ S
        lift = np.eye(n, N)
        single = names is None
        specs = names if names is not None else [("I ⊆ B", "W", "B ⊆ S", "W")]
        has_inner = inner if inner is not None else [True] * len(Ws)
        self.h_var: Any = None
        self.max_h = problem.design.objective == "max-h"
        poly = problem.initial_polytope
        count = 1 if poly is None else len(poly.points)
        self.lows: list[Any] = []  # the parameters that h (or the variable h) multiplies
        if self.max_h:
            self.h_var = f.var("h")
            f.scalar("h > 0", self.h_var)
        for j in range(count):
            name = "H_inv" if poly is None else f"vv_{j + 1}"
            self.lows.append(f.param(name if self.max_h else "h_" + name, (n, n), symmetric=True))
        self.sSinv = f.param("s_S_inv", (n, n), symmetric=True) if problem.S_given else None
        faces = problem.safe_faces
        self.g2 = f.param("g2", (len(faces.g),), nonneg=True) if faces is not None else None
        for W, (i_set, i_w, o_set, o_w), contains in zip(Ws, specs, has_inner, strict=True):
            if contains:
                for j, low in enumerate(self.lows):
                    term = self.h_var * low if self.max_h else low
                    if n < N:
                        term = lift.T @ term @ lift
                    if poly is not None:
                        name = f"{i_set} ({i_w} - h v v', vertex {j + 1} of I)"
                    elif single:
                        var = ", h a variable" if self.max_h else ""
                        name = f"I ⊆ B (24 reduced: W - h H^-1{var})"
                    else:
                        name = f"{i_set} ({i_w} - h H^-1)"
                    f.lmi(name, W - term)
            Wx = W if n == N else W[:n, :n]
            if self.sSinv is not None:
                name = "B ⊆ S (25 reduced: s S^-1 - W)" if single else f"{o_set} (s S^-1 - {o_w})"
                f.lmi(name, self.sSinv - Wx)
            if faces is not None and self.g2 is not None:
                for k, lab in enumerate(faces.labels()):
                    fk = faces.F[k]
                    f.scalar(f"{o_set} ({lab}: g^2 - f'{o_w} f)", self.g2[k] - fk @ Wx @ fk)

    def set_data(self, pr: Problem) -> None:
        from lmisafe.methods.formulation import inv_sym

        scale = 1.0 if self.max_h else pr.h
        poly = pr.initial_polytope
        if poly is None:
            self.lows[0].value = scale * inv_sym(pr.H)
        else:
            for low, v in zip(self.lows, poly.points, strict=True):
                low.value = scale * np.outer(v, v)
        if self.sSinv is not None:
            self.sSinv.value = pr.s * inv_sym(pr.S)
        if self.g2 is not None and pr.safe_faces is not None:
            self.g2.value = pr.safe_faces.g**2

    def problem_changes(self) -> dict[str, float]:
        """For max-h: the certified level (the solver's h rounded down), else nothing."""
        from lmisafe.methods.formulation import scalar_value

        if self.h_var is None:
            return {}
        hv = scalar_value(self.h_var)
        if not (hv > 0 and np.isfinite(hv)):
            raise ValueError(f"the solver's largest level h = {hv!r} is not positive")
        return {"h": round_down(hv)}


class VertexContainment(SetContainment):
    """I ⊆ E(W_i^-1, 1) ⊆ S for vertex barriers W_i (exact formulation, p = 1), i = 1..N:
    :class:`SetContainment` with one W per vertex.  Shared by the dilated methods
    (``pd-dilated``, the discrete ``dt-dilated``); their certificates are checked by
    :func:`lmisafe.methods.conditions.vertex_containment_conditions`."""

    def __init__(self, f: Formulation, problem: Problem, Ws: list[Any]) -> None:
        names = [
            (f"I ⊆ B_i vertex {i + 1}", "W_i", f"B_i ⊆ S vertex {i + 1}", "W_i")
            for i in range(len(Ws))
        ]
        super().__init__(f, problem, Ws, names)
