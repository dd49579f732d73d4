"""Balanced coordinates: solve where the data are of unit size, report in the user's units.

The same plant in other units is the same problem, so it must get the same verdict and,
beyond rounding, the same optimum.  The solver does not see it that way: Example 1 with
states and inputs in units 10^6 smaller has W of order 10^12 next to the margin 10^-6 and
Clarabel "proves" it infeasible.  lmisafe therefore solves every program in *balanced*
coordinates and maps the answer back before the certificate is built; the certificate embeds
the user's problem and is verified there, exactly as before (the check never trusts the
scaling either).

Change of coordinates
---------------------
A state similarity and an input scaling,

    x = T x~,  u = D u~,   T invertible (n_x x n_x),  D = diag(d) > 0 (n_u x n_u),

turn the system (1)/(4) x' = A_i x + B_i u (or (7) with u = sat(Kx)) into
x~' = A~_i x~ + B~_i u~ with

    A~_i = T^-1 A_i T,  B~_i = T^-1 B_i D,  K~ = D^-1 K T  (a given gain, u~ = K~ x~),
    H~ = T'H T,  S~ = T'S T  (x'Hx = x~'H~x~, so I = E(H, h), S = E(S, s) keep h and s),
    mu~_0 = D^-1 mu_0  (|u_j| <= mu_0(j) iff |u~_j| <= mu_0(j) / d_j; D diagonal keeps
    saturation componentwise),
    input_bound~ = input_bound / d  (Corollary 5's gain bound, when D = d I).

Every certificate quantity is a tensor with row and column *index kinds* (``Field.units``
in :mod:`lmisafe.methods`): ``x`` (an index that transforms like the state: factor T),
``x*`` (like a row x': factor T^-T), ``u`` (factor D), ``u*`` (factor D^-1).  A matrix of
kinds (r, c) maps back to the user's coordinates as M = F_r M~ F_c' with F_x = T,
F_x* = T^-T, F_u = D, F_u* = D^-1, and to balanced ones as M~ = F_r^-1 M F_c^-T; a scalar
(kinds ``()``) does not change.  The rules, with W = P^-1, Y = T_s^-1 (T_s the sector
multiplier of Lemma 1 (9), ``multipliers.T``):

=====================================  =======  =========================================
field                                  kinds    user = f(balanced)
=====================================  =======  =========================================
P, Theorem 3's P_i, V, X1, X2          x*, x*   P = T^-T P~ T^-1
W                                      x, x     W = T W~ T'
K, G                                   u, x*    K = D K~ T^-1
R, Z                                   u, x     R = D R~ T'
T_s (``multipliers.T``)                u*, u*   T_s = D^-1 T~_s D^-1
Y                                      u, u     Y = D Y~ D
p, sigma1, sigma2                      ()       unchanged
=====================================  =======  =========================================

Why nothing else changes: every LMI of the paper is mapped by a congruence
--------------------------------------------------------------------------
Write M for an LMI's matrix in the user's variables and M~ for the same expression in the
balanced ones.  Each is M~ = C' M C with C invertible, so M > 0 iff M~ > 0 (Sylvester's law
of inertia), and a point of the balanced program *is*, mapped back, a point of the user's:

* (24) [[W, I], [I, sigma2 H]] and (25) [[W, sigma1 W S], [sigma1 S W, sigma1 S]]:
  C = diag(T^-T, T) (T^-1 W T^-T = W~, T^-1 I T = I, T'(sigma2 H)T = sigma2 H~,
  T^-1 (sigma1 W S) T = sigma1 W~ S~); (22), (23), p < 1 are scalars, unchanged.  So are the
  exact formulation's I ⊆ B, B ⊆ S blocks (sigma2 = 1/h, sigma1 = 1/s) and their reduced
  forms W - h H^-1, s S^-1 - W (C = T^-T).
* (26) [[W A_i' + R'B_i' + A_i W + B_i R, B_i Y - Z'], [Y B_i' - Z, -2Y]]:
  C = diag(T^-T, D^-1): T^-1 A_i W T^-T = A~_i W~, T^-1 B_i R T^-T = B~_i R~,
  T^-1 (B_i Y - Z') D^-1 = B~_i Y~ - Z~', D^-1 Y D^-1 = Y~ (diagonal, as Lemma 1 needs).
* (27) [[W, (R - Z)_(j)'], [(R - Z)_(j), mu_0(j)^2]]: C = diag(T^-T, 1/d_j), giving
  [[W~, (R~ - Z~)_(j)'], [*, mu~_0(j)^2]].
* (29) W A_i' + R'B_i' + A_i W + B_i R: C = T^-T; Corollary 5's gain bound
  [[W, R_(j)'], [R_(j), input_bound^2]]: C = diag(T^-T, 1/d).
* Theorem 3: (14) sigma2 H - P_i, (16) P_i - sigma1 S, P_i > 0, OP1's V - P_i: C = T;
  (18) [[X1 + X1', -P_i - X1 A_cl,i + X2'], [*, -X2 A_cl,i - A_cl,i' X2']]: C = diag(T, T),
  since T'(X1 A_cl,i)T = (T'X1 T)(T^-1 A_cl,i T) = X~1 A~_cl,i (and A~_cl,i = A~_i + B~_i K~);
  (15), (17) are scalars.
* The semantic checks (I ⊆ B, B ⊆ S, B ⊆ D_u) are statements about sets, and the sets map
  onto each other (x in E(P, p) iff x~ in E(P~, p)).

Margins become relative.  Strict LMIs are imposed as M~ ⪰ margin I (``design.margin``) in
the balanced coordinates, where the safe set is the unit ball scaled by s and the inputs'
limits are 1, so the margin is relative to the data's scale: the same number means the same
thing at every choice of units.  In the user's coordinates it is M ⪰ margin C^-T C^-1, which
the certificate states (its ``scaling`` section).  Likewise Theorem 4's bounded retry
Y~ ⪯ y_max I is Y ⪯ y_max D^2 (T_s ⪰ D^-2 / y_max) in the user's units.

The choice of T and D
---------------------
* T with T'(S/s)T = I, so that S~ / s = I: the safe set, which bounds the barrier
  (B ⊆ S, W~ ⪯ s I), sets the length scale.  For a diagonal S, T = diag(S/s)^(-1/2); else
  the symmetric inverse square root of S/s after an exact equilibration by powers of two,
  T = E^-1 (E^-1 (S/s) E^-1)^(-1/2) (:func:`_balancing`: accurate when the states' units
  are far apart, where ``eigh`` of S/s itself is not).  Any two such T differ by an
  orthogonal factor (T_1^-1 T_2 maps the unit ball to itself).  A change of units x' = C x
  maps S/s to C^-T (S/s) C^-1, whose balancing T' gives x~' = T'^-1 C T x~ with T'^-1 C T
  orthogonal: the balanced problems of all units differ by a rotation, under which the
  margin, every objective (trace W~, log det W~ up to a constant, h) and every verdict are
  invariant.  The initial set does not enter: H~ = T'HT is whatever it is relative to S.
* D = diag(mu_0) for a method that uses saturation (Theorem 4): the limits become 1.  For a
  method without saturation D = input_bound I: Corollary 5's only input scale is its gain
  bound |K_(j) x| <= input_bound, which becomes 1 (a diagonal D would make it a different
  bound per input); Theorem 3 reads B_i and K only through B_i K = B~_i K~ (T^-1 . T), so D
  cancels there.
* Already balanced problems are not touched: T = I exactly when S/s = I exactly, and D = I
  when every input scale (mu_0(j), or input_bound) is within a factor ``BALANCED`` = 10 of
  1.  The identity scaling maps nothing, so the paper's examples (S = I, s = 1, mu_0 = 0.3,
  0.5, input_bound 10) give bit-for-bit the numbers they gave before.  The band matters:
  with D = diag(0.3, 0.3) Example 1's max-trace P moves by 1e-5 and its K by 0.4 (1e-9
  margin: K by 88).  Not because of the margin's new meaning, which moves the optimum by
  O(margin), but because the optimum of OP2 (28) is not unique in K (nor exactly in P, at
  the solver's tolerance): an interior-point method converges towards the centre of the
  optimal face, and which point is the centre depends on the variables' scaling.  For T
  the rule is exact (S/s = I): T enters the objective (below), so a band would change the
  optimum across its edge; D enters no objective, so only the margin's meaning and the
  solver's path change with it, and within a decade of 1 neither needs it.

Objectives in balanced coordinates.  max-trace maximizes trace W~ = trace(W S) / s (the
paper's OP2 (28), trace W, when S = I, s = 1; for a non-scalar S this is the unit-invariant
version of it), max-logdet log det W~ = log det W + log det(S/s) (the same maximizer), max-h
h (unchanged); Theorem 3's max-trace sum_i trace P~_i = sum_i trace(P_i (S/s)^-1).

References
----------
M. J. Lacerda and F. A. Silva, Theorems 3 and 4, eqs. (14)-(18), (22)-(29), Lemma 1 (9).
Boyd et al., *LMIs in System and Control Theory* (1994), sec. 2.1 (congruence) and 5.2.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from lmisafe.methods import USES, Field, Method, get_method
from lmisafe.model.problem import Problem

__all__ = [
    "BALANCED",
    "KINDS",
    "Scaling",
    "balance",
    "canonical_scaling",
    "containment_level",
    "scaling_from_dict",
    "unit_rules",
]

#: Index kinds of ``Field.units``: state (T), state covector (T^-T), input (D), input
#: covector (D^-1), measured output y = C x (not scaled: C~ = C T, so y~ = y), disturbance
#: input w (never rescaled: its level is the user's).
KINDS = ("x", "x*", "u", "u*", "y", "w")

#: Two scalings are the same coordinates when T, T^-1 and D agree to this relative tolerance
#: (:meth:`Scaling.differs_from`: rounding across machines, not a choice).
SAME_RTOL = 1e-9

#: The rule "I far inside S" needs g beyond BALANCED^2 by this much: natural inputs land
#: on the threshold itself (H = S = I, h = 0.01 gives g = 100 within rounding), where the
#: last ulp of exp/log would decide -- and differ between machines.
RULE_BAND = 1e-9

#: Input scales within this factor of 1 are already balanced: D = I (see the module doc).
BALANCED = 10.0

#: Sections whose numbers are in the user's coordinates after :meth:`Scaling.to_user_sections`
#: (every key needs a declared rule); other extracted sections are informational and stay in
#: the solver's (balanced) coordinates.
MAPPED_SECTIONS = ("controller", "barrier", "multipliers", "variables")


def _is_identity(M: np.ndarray) -> bool:
    return bool(M.shape[0] == M.shape[1] and np.array_equal(M, np.eye(M.shape[0])))


@dataclass(frozen=True, eq=False)
class Scaling:
    """x = T x~, u = D u~ (see the module docstring).

    Attributes
    ----------
    T : ndarray
        The state similarity (n_x x n_x, invertible).
    T_inv : ndarray
        Its inverse (computed with T, from the same eigendecomposition).
    d : ndarray
        The diagonal of D (n_u entries, > 0).
    rule : str
        How T and D were chosen, in words (for the certificate).
    T_is_identity, D_is_identity : bool
        T = I, D = I exactly (then that factor maps nothing).
    """

    T: np.ndarray
    T_inv: np.ndarray
    d: np.ndarray
    rule: str = ""
    #: T = I exactly, D = I exactly (computed once: a sweep asks at every point).
    T_is_identity: bool = field(init=False)
    D_is_identity: bool = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "T_is_identity", _is_identity(self.T))
        object.__setattr__(self, "D_is_identity", bool(np.all(self.d == 1.0)))

    @classmethod
    def identity(cls, n_x: int, n_u: int) -> Scaling:
        """No change of coordinates."""
        return cls(np.eye(n_x), np.eye(n_x), np.ones(n_u), "identity")

    @property
    def is_identity(self) -> bool:
        """Nothing is mapped (bit-for-bit the same numbers)."""
        return self.T_is_identity and self.D_is_identity

    # -- one value ----------------------------------------------------------------------
    def differs_from(self, other: Scaling, rtol: float = SAME_RTOL) -> str:
        """How this scaling differs from ``other`` ('' when they are the same coordinates).

        T, T^-1 and D are compared entry by entry to ``rtol`` of each matrix's largest
        entry: recomputing :func:`balance` of the same problem on another machine moves them
        by rounding (a few ulps of ``eigh``), a forged or stale section by far more.
        """
        for name, mine, theirs in (
            ("T", self.T, other.T),
            ("T_inv", self.T_inv, other.T_inv),
            ("D", self.d, other.d),
        ):
            if mine.shape != theirs.shape:
                return f"{name} has shape {mine.shape}, the problem's {theirs.shape}"
            scale = float(np.max(np.abs(theirs), initial=0.0))
            gap = float(np.max(np.abs(mine - theirs), initial=0.0))
            if not gap <= rtol * scale:
                return (
                    f"the recorded {name} is not the problem's own balancing (largest "
                    f"difference {gap:.3g}, relative {gap / scale if scale else math.inf:.3g})"
                )
        return ""

    def _factor(self, kind: str, to_user: bool) -> np.ndarray | None:
        """F_kind (to the user's coordinates) or F_kind^-1; None for an identity factor."""
        if kind in ("x", "x*"):
            if self.T_is_identity:
                return None
            if kind == "x":
                return self.T if to_user else self.T_inv
            return self.T_inv.T if to_user else self.T.T
        if kind in ("y", "w"):  # outputs keep their units (C~ = C T); w is never rescaled
            return None
        if kind in ("u", "u*"):
            if self.D_is_identity:
                return None
            return np.diag(self.d if (kind == "u") == to_user else 1.0 / self.d)
        raise ValueError(f"unknown index kind {kind!r} (one of {', '.join(KINDS)})")

    def _map(self, value: Any, units: tuple[str, ...], to_user: bool) -> Any:
        if len(units) == 0:
            return value
        M = np.asarray(value, dtype=float)
        if len(units) == 1:
            F = self._factor(units[0], to_user)
            return M if F is None else F @ M
        if len(units) != 2:
            raise ValueError(f"units {units!r}: a scalar, vector or matrix is expected")
        L, R = self._factor(units[0], to_user), self._factor(units[1], to_user)
        out = M if L is None else L @ M
        out = out if R is None else out @ R.T
        if units[0] == units[1] and out is not M and np.array_equal(M, M.T):
            out = (out + out.T) / 2.0  # a congruence of a symmetric matrix: keep it exact
        return out

    def to_user(self, value: Any, units: tuple[str, ...]) -> Any:
        """A balanced value of the given index kinds in the user's coordinates."""
        return self._map(value, units, True)

    def to_balanced(self, value: Any, units: tuple[str, ...]) -> Any:
        """A user value of the given index kinds in the balanced coordinates."""
        return self._map(value, units, False)

    def leading(self, n: int) -> Scaling:
        """The scaling of the first n states (the plant's, whose sets the problem states:
        :mod:`lmisafe.model.loop`); T is block diagonal there by construction
        (:func:`balance`), so T_11^-1 = (T^-1)_11."""
        if n == self.T.shape[0]:
            return self
        return Scaling(self.T[:n, :n], self.T_inv[:n, :n], self.d, self.rule)

    # -- the problem ----------------------------------------------------------------------
    def scale(self, problem: Problem) -> Problem:
        """The problem's data in the balanced coordinates (the program's data; the
        certificate keeps the user's problem).  A parametric declaration is dropped: it
        describes the user's vertices."""
        if self.is_identity:
            return problem
        b = self.to_balanced
        A = tuple(b(a, ("x", "x*")) for a in problem.A)
        B = tuple(b(m, ("x", "u*")) for m in problem.B)
        u_max = None if problem.u_max is None else b(problem.u_max, ("u",))
        K = None if problem.K is None else b(problem.K, ("u", "x*"))
        design = problem.design
        if not self.D_is_identity and np.all(self.d == self.d[0]):
            design = replace(design, input_bound=design.input_bound / float(self.d[0]))
        b = self.leading(problem.n_set).to_balanced  # the sets: the plant's block of T
        H = b(problem.H, ("x*", "x*"))
        poly, faces = problem.initial_polytope, problem.safe_faces
        if poly is not None:  # vertices like the state (v~ = T^-1 v): no longer a box
            points = np.array([b(v, ("x",)) for v in poly.points])
            poly = replace(poly, points=points, box=None, outer=H)
        if faces is not None:  # f'x = (f'T) x~: rows like a covector, g unchanged
            F = np.array([b(row, ("x*",)) for row in faces.F])
            faces = replace(faces, F=F, halfspaces=None)
        dist = problem.disturbance
        if dist is not None:  # E~ = T^-1 E: columns like the state, w in the user's units
            dist = dist.with_E(tuple(b(E, ("x", "w")) for E in dist.E))
        perf = problem.performance
        if perf is not None:  # z = Cz x + Dz u: Cz~ = Cz T, Dz~ = Dz D (z in the user's units)
            perf = replace(perf, Cz=b(perf.Cz, ("w", "x*")), Dz=b(perf.Dz, ("w", "u*")))
        return problem.with_changes(
            disturbance=dist,
            performance=perf,
            A=A,
            B=B,
            H=H,
            S=b(problem.S, ("x*", "x*")),
            u_max=u_max,
            K=K,
            design=design,
            parameters=None,
            vertex_params=None,
            initial_polytope=poly,
            safe_faces=faces,
            aw_input=None if problem.aw_input is None else self.T_inv @ problem.aw_input,
            output_C=None if problem.output_C is None else problem.output_C @ self.T,
        )

    def to_user_sections(
        self, sections: Mapping[str, Any], method: str | Method, formulation: str
    ) -> dict[str, Any]:
        """A formulation's extracted sections (balanced) in the user's coordinates.

        Every key of ``controller``, ``barrier``, ``multipliers`` and ``variables`` must have
        a rule (:func:`unit_rules`), else ValueError (a method must declare how its numbers
        change units); other sections (``op1``...) are informational and stay as they are.
        The identity scaling returns the sections unchanged.
        """
        out = dict(sections)
        if self.is_identity:
            return out
        rules = unit_rules(method, formulation)
        for name in MAPPED_SECTIONS:
            if name not in out:
                continue
            mapped = {}
            for key, value in out[name].items():
                path = f"{name}.{key}"
                rule = rules.get(path)
                if rule is None or rule.units is None:
                    raise ValueError(f"{path}: no units declared (lmisafe.methods.Field.units)")
                if rule.per_piece and rule.per_vertex:
                    mapped[key] = [[self.to_user(v, rule.units) for v in vs] for vs in value]
                elif rule.per_vertex or rule.per_piece:
                    mapped[key] = [self.to_user(v, rule.units) for v in value]
                else:
                    mapped[key] = self.to_user(value, rule.units)
            out[name] = mapped
        return out

    def to_dict(self) -> dict[str, Any]:
        """The certificate's ``scaling`` section (informational; :meth:`from_dict` reads it
        back, e.g. to rebuild the exact program that was solved)."""
        return {
            "T": self.T,
            "T_inv": self.T_inv,
            "D": np.diag(self.d),
            "identity": self.is_identity,
            "rule": self.rule,
            "coordinates": "x = T x~, u = D u~; the solver worked in (x~, u~), the "
            "certificate's numbers are in the user's (x, u)",
            "margin": "design.margin was applied in the balanced coordinates: every strict "
            "LMI M > 0 was imposed as C'MC >= margin I, C the congruence that maps it to "
            "(x~, u~) (lmisafe.methods.scaling)",
            "balanced_sections": ["solver_margins", "op1"],
        }


def scaling_from_dict(data: Mapping[str, Any]) -> Scaling:
    """The :class:`Scaling` of a certificate's ``scaling`` section (:meth:`Scaling.to_dict`):
    the same T, T^-1 and D, so ``scale`` gives the very data the program was built on."""
    T = np.asarray(data["T"], dtype=float)
    T_inv = np.asarray(data.get("T_inv", np.linalg.inv(T)), dtype=float)
    d = np.diag(np.asarray(data["D"], dtype=float)).copy()
    return Scaling(T, T_inv, d, str(data.get("rule", "")))


def unit_rules(method: str | Method, formulation: str) -> dict[str, Field]:
    """Dotted path -> :class:`~lmisafe.methods.Field` with ``units``: the method's fields
    (those its conditions read, for ``formulation``) and its informational ``variables``
    (``Method.variables``)."""
    m = get_method(method) if isinstance(method, str) else method
    out = {f.path: f for f in m.fields_for(formulation).values()}
    for f in m.variables.values():
        out.setdefault(f.path, f)
    return out


def _balancing(M: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(T, T^-1) with T'MT = I for a symmetric positive definite M (= S/s).

    A diagonal M: T = diag(M)^(-1/2).  Otherwise M is first equilibrated by powers of two,
    M = E M^ E with E = diag(2^k_i), 2^k_i ~ M_ii^(1/2) (exact in floating point), then
    T = E^-1 M^^(-1/2) and T^-1 = M^^(1/2) E, the symmetric square roots of M^ by ``eigh``.
    A change of units that is diagonal makes M badly conditioned but leaves M^ as it was,
    so T is accurate however far apart the states' units are (``eigh`` of M itself loses
    the small eigenvalues' eigenvectors beyond a condition number of about 1e16).
    """
    diag = np.diag(M)
    if np.array_equal(M, np.diag(diag)):
        r = np.sqrt(diag)
        return np.diag(1.0 / r), np.diag(r)
    # E = 2^k, k = floor(e / 2) of diag = m 2^e (m in [0.5, 1)): exact integer arithmetic, so
    # the same problem gets the same E on every machine (a rounded log2 ties at diag = 2)
    e = np.ldexp(1.0, np.frexp(diag)[1] // 2)
    Mh = M / np.outer(e, e)
    lam, V = np.linalg.eigh((Mh + Mh.T) / 2.0)
    if not lam.min() > 0:
        raise ValueError("S/s is not positive definite")
    r = np.sqrt(lam)
    minus, plus = (V / r) @ V.T, (V * r) @ V.T
    return ((minus + minus.T) / 2.0) / e[:, None], ((plus + plus.T) / 2.0) * e[None, :]


def balance(problem: Problem, *, h: float | None = None) -> tuple[Problem, Scaling]:
    """The problem in balanced coordinates and the :class:`Scaling` that maps it back.

    T with T'(S/s)T = I (I when S/s = I), or T'(H/h)T = I when the initial set lies far
    inside the safe set (the geometric-mean eigenvalue of H/h relative to S/s beyond
    BALANCED^2),
    D = diag(mu_0) for a method that uses saturation,
    else input_bound I (I when every scale is within a factor :data:`BALANCED` of 1); see
    the module docstring.

    Parameters
    ----------
    problem : Problem
        A resolved problem (its method named).
    h : float, optional
        The initial level to balance at (default ``problem.h``).  ``max-h`` replaces the
        file's h by its optimum, so it balances at the scale of the answer instead
        (:func:`lmisafe.studies.design.design`, issue 26); the returned problem keeps
        ``problem.h``.

    Returns
    -------
    (Problem, Scaling)
        ``scaling.scale(problem)`` and the scaling.
    """
    level = problem.h if h is None else float(h)
    n, nu = problem.n_set, problem.n_u
    if h is None and problem.disturbance is not None and problem.disturbance.kind == "energy":
        # under an energy-bounded disturbance B must absorb kappa delta beyond I: its scale
        # is the safe set's, however small I is (issue 29: x(0) = 0), so I never sets T
        with contextlib.suppress(np.linalg.LinAlgError):
            level = max(level, containment_level(problem))
    M = problem.S / problem.s
    rules = []
    if _is_identity(M):
        T, T_inv = np.eye(n), np.eye(n)
        rules.append("T = I (S/s = I)")
    else:
        T, T_inv = _balancing(M)
        rules.append("T'(S/s)T = I (T = E^-1 (E^-1 (S/s) E^-1)^(-1/2), E diagonal)")
    # The initial set instead when it lies far inside S (S does not bind): the barrier
    # contains I, so with T'(H/h)T = I it is at least the unit ball (W~ >= I) and the margin
    # stays small beside it, whatever the size of S; balancing S alone would leave the
    # barrier tiny next to the margin.  "Far": g, the geometric-mean eigenvalue of
    # T'(H/h)T (>= 1 when I ⊆ S), beyond BALANCED^2.  A non-binding S then does not enter T,
    # so relaxing it changes nothing but its own LMI.
    G = T.T @ (problem.H / level) @ T
    lam = np.linalg.eigvalsh((G + G.T) / 2)
    if np.all(lam > 0):
        g = float(np.exp(np.mean(np.log(lam))))
        if g > BALANCED**2 * (1.0 + RULE_BAND):  # clear of the tie at g = 100 (h = 0.01)
            T, T_inv = _balancing(problem.H / level)
            rules[-1] = (
                f"T'(H/h)T = I (the initial set lies far inside the safe set: geometric-mean "
                f"eigenvalue {g:.3g} of H/h relative to S/s)"
            )
    if problem.n_x > n:  # a dynamic controller's states (lmisafe.model.loop)
        T, T_inv, why = _controller_block(problem, T, T_inv)
        rules.append(why)
    method = get_method(problem.method, problem.source)
    if method.saturation == USES and problem.u_max is not None:
        d = np.asarray(problem.u_max, dtype=float).copy()
        rules.append("D = diag(u_max)")
    else:
        d = np.full(nu, float(problem.design.input_bound))
        rules.append("D = input_bound I")
    if not (np.all(np.isfinite(d)) and np.all(d > 0)):
        d = np.ones(nu)
        rules[-1] = "D = I"
    elif np.all((d >= 1.0 / BALANCED) & (d <= BALANCED)):
        d = np.ones(nu)
        rules[-1] = f"D = I ({rules[-1][4:]} within a factor {BALANCED:g} of 1)"
    scaling = Scaling(T, T_inv, d, "; ".join(rules))
    return scaling.scale(problem), scaling


def _controller_block(
    problem: Problem, T: np.ndarray, T_inv: np.ndarray
) -> tuple[np.ndarray, np.ndarray, str]:
    """T = diag(T_x, T_c): the plant's block T_x as chosen from its sets, and for the
    controller's states T_c = diag(sqrt(diag(X_cc))) from the controllability Gramian X of
    the unsaturated closed loop A_cl = mean_i(A_i + B_i K) driven through the plant's
    balanced states (A_cl X + X A_cl' + E T_x T_x' E' = 0, E = [I; 0]; the discrete Stein
    equation in discrete time): the size the controller's states take when the plant's move
    at the scale of its sets.  A controller with poles at -600 beside a plant at +0.1 has
    states of a size unrelated to the plant's units (issue 28), and the balanced program
    needs every state of unit size.  T_c = I when the loop is not stable (the pre-check
    then proves the problem infeasible) or the Gramian is degenerate.  Any T_c gives the
    same LMIs up to a congruence (the module docstring); it only conditions the program."""
    import scipy.linalg

    n, N = problem.n_set, problem.n_x
    K = problem.K if problem.K is not None else np.zeros((problem.n_u, N))
    Acl = sum(A + B @ K for A, B in zip(problem.A, problem.B, strict=True)) / problem.N
    E = np.zeros((N, n))
    E[:n, :] = T
    Tc = np.ones(N - n)
    why = "T_c = I (controller states)"
    try:
        if problem.discrete:
            X = scipy.linalg.solve_discrete_lyapunov(Acl, E @ E.T)
            stable = bool(np.max(np.abs(np.linalg.eigvals(Acl))) < 1)
        else:
            X = scipy.linalg.solve_continuous_lyapunov(Acl, -E @ E.T)
            stable = bool(np.max(np.linalg.eigvals(Acl).real) < 0)
        dc = np.diag(X)[n:]
        if stable and np.all(np.isfinite(dc)) and np.all(dc > 0):
            # continuous in the data (no rounding to powers of two, which a last-bit
            # difference of another machine's Lyapunov solve could flip): verify's
            # comparison of a recorded scaling is to a relative tolerance
            Tc = np.sqrt(dc)
            why = "T_c = diag(sqrt(diag(X_cc))) (the closed loop's Gramian, controller states)"
    except (np.linalg.LinAlgError, ValueError):
        pass
    Tf = np.zeros((N, N))
    Tf[:n, :n], Tf[n:, n:] = T, np.diag(Tc)
    Tif = np.zeros((N, N))
    Tif[:n, :n], Tif[n:, n:] = T_inv, np.diag(1.0 / Tc)
    return Tf, Tif, why


def containment_level(problem: Problem) -> float:
    """h_S = max {h : E(H, h) ⊆ E(S, s)}: no certified h exceeds it (I ⊆ B ⊆ S).  It does
    not depend on the file's h."""
    from lmisafe.model.sets import containment_ratio

    return problem.h / containment_ratio(problem.H, problem.h, problem.S, problem.s)


def canonical_scaling(problem: Problem) -> Scaling:
    """The coordinates a proof about ``problem`` is stated in, from the problem alone:
    :func:`balance` of the problem, for max-h at the containment level h_S instead of the
    file's h (which max-h replaces; issue 26).  Design proves infeasibility there and verify
    rebuilds the program there."""
    if problem.design.objective == "max-h":
        try:
            return balance(problem, h=containment_level(problem))[1]
        except np.linalg.LinAlgError:
            pass
    return balance(problem)[1]
