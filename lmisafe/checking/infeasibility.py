"""Proofs of infeasibility: a dual (Farkas) certificate, decided without the solver.

The program a method solves is a set of constraints affine in its variables x (the entries
of W, Y, Z, R, ...): LMIs ``S_k(x) = S_k0 + sum_j x_j S_kj >= 0`` and vector inequalities
``s_k(x) >= 0``, the margins included in the constants (``S_k0`` holds ``- margin * I``)
and every added bound (``Y <= y_max I``) one more constraint
(:func:`lmisafe.methods.operator.affine_program`).  A *Farkas certificate* is one dual
``Z_k >= 0`` per constraint (a matrix for an LMI, a non-negative vector for an
inequality).  For every x,

    sum_k <Z_k, S_k(x)> = c_0 + sum_j c_j x_j,    c_0 = sum_k <Z_k, S_k0>,
                                                  c_j = sum_k <Z_k, S_kj>,

and at a feasible x every term on the left is >= 0 (the inner product of two positive
semidefinite matrices).  So if every |x_j| <= r,

    0 <= c_0 + r sum_j |c_j|,

and ``c_0 + r sum_j |c_j| < 0`` proves that **no x with every variable entry in [-r, r]
satisfies the constraints** (with their margins and bounds).  A solver's dual is a Farkas
certificate only up to rounding (sum_j |c_j| is small, not zero): the radius ``r`` is what
that residual allows, ``r* = -c_0 / sum_j |c_j|``, and it is stated in the certificate and in
the verdict.  For a program whose variables are bounded by its own constraints at a level
below r (in the exact formulation I ⊆ B ⊆ S bounds W), this is infeasibility outright; for
the others (gains R, Z; the sector multiplier, which Theorem 4 past its boundary drives to
zero: asymptotic infeasibility, hence the bound on Y) it is exactly the statement above.

:func:`check_farkas` decides it in bounded float arithmetic (each inner product with
Higham's a priori bound, each Z_k >= 0 by a rigorous smallest-eigenvalue bound) or in exact
rational arithmetic (every stored number read as the rational it spells; Z_k >= 0 by an
exact LDL^T).

References
----------
Boyd & Vandenberghe, *Convex Optimization* (2004), sec. 5.8 (theorems of alternatives for
LMIs); Jansson, Chaykin & Keil, *Rigorous error bounds for the optimal value in semidefinite
programming*, SIAM J. Numer. Anal. 46 (2007) (the box-radius argument).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from fractions import Fraction
from typing import TYPE_CHECKING, Any

import numpy as np

from lmisafe.errors import InputError
from lmisafe.linalg import exact_psd, float_min_eig, to_bounded, to_fractions
from lmisafe.status import Status

if TYPE_CHECKING:
    from lmisafe.methods.operator import AffineProgram
    from lmisafe.model.problem import Problem

__all__ = [
    "INEQUALITY",
    "MAX_RADIUS",
    "MIN_RADIUS",
    "Entry",
    "FarkasCheck",
    "FarkasEvidence",
    "HurwitzEvidence",
    "check_farkas",
    "proof_scope",
    "prove",
    "radius_of",
]

_U = 2.0**-53

#: The largest box radius a proof is stated for (beyond it the statement adds nothing).
MAX_RADIUS = 1e12
#: A proof for a smaller box makes no verdict (variable entries of that size are plausible
#: in a certificate): the design is then ``undecided``.
MIN_RADIUS = 1e3


#: The name of the Farkas inequality among a check's entries.
INEQUALITY = "Farkas: -(c_0 + r sum_j |c_j|) > 0"


@dataclass(frozen=True)
class Entry:
    """One decided condition of a Farkas check (a dual in its cone, or the inequality):
    ``value`` is the smallest eigenvalue / entry, or -(c_0 + r sum_j |c_j|); ``bound`` the
    float mode's rigorous bound on it; ``pivot`` exact mode's smallest LDL^T pivot."""

    name: str
    kind: str
    status: Status
    value: float
    bound: float
    pivot: float | None = None


@dataclass
class FarkasCheck:
    """The verdict on a Farkas certificate.

    Attributes
    ----------
    status : Status
        ``valid`` (infeasibility proved for the radius), ``rejected`` (a dual is not in its
        cone, or the inequality fails), ``inconclusive`` (float mode: within rounding).
    radius : float
        The radius r the proof was asked for.
    constant, residual : float
        c_0 and sum_j |c_j| (rounded to float for display).
    largest_radius : float
        The largest radius this check proves (float mode: from the rigorous upper bounds
        of c_0 and sum_j |c_j|); ``inf`` for a residual of 0, ``nan`` if c_0 >= 0.
    """

    mode: str
    radius: float
    status: Status = Status.REJECTED
    constant: float = math.nan
    residual: float = math.nan
    largest_radius: float = math.nan
    failures: list[str] = field(default_factory=list)
    entries: list[Entry] = field(default_factory=list)

    @property
    def valid(self) -> bool:
        return self.status is Status.VALID

    @property
    def message(self) -> str:
        if self.valid:
            return (
                f"infeasibility proved ({self.mode}): no point with every variable entry in "
                f"[-{self.radius:g}, {self.radius:g}] satisfies the constraints "
                f"(c_0 = {self.constant:.3g}, residual {self.residual:.3g}, "
                f"largest radius {self.largest_radius:.3g})"
            )
        why = "; ".join(self.failures) or "the Farkas inequality does not hold"
        return f"infeasibility not proved ({self.mode}): {why}"

    def to_dict(self) -> dict[str, Any]:
        return {
            "status": self.status,
            "mode": self.mode,
            "radius": self.radius,
            "constant": self.constant,
            "residual": self.residual,
            "largest_radius": self.largest_radius,
            "message": self.message,
        }


def _duals(program: AffineProgram, duals: Mapping[str, Any], source: str) -> list[np.ndarray]:
    """The stored duals, one per block, shapes checked (InputError naming the field)."""
    names = [b.name for b in program.blocks]
    extra = sorted(set(duals) - set(names))
    if extra:
        raise InputError(
            "",
            source=source,
            field="farkas.duals",
            expected="one dual per constraint of the program: " + ", ".join(names),
            found="unknown " + ", ".join(map(repr, extra)),
        )
    out = []
    for b in program.blocks:
        if b.name not in duals:
            raise InputError(
                "",
                source=source,
                field=f"farkas.duals[{b.name!r}]",
                expected="a dual",
                found="nothing",
            )
        raw = duals[b.name]
        want = b.constant.shape
        try:
            arr = np.array(raw, dtype=object)
            ok = arr.shape == want and all(
                isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)
                for x in arr.reshape(-1)
            )
        except (TypeError, ValueError):
            ok = False
        if not ok:
            raise InputError(
                "",
                source=source,
                field=f"farkas.duals[{b.name!r}]",
                expected=f"finite numbers of shape {want}",
                found=f"{np.shape(raw)}",
            )
        out.append(arr)
    return out


def _inner_float(Z: np.ndarray, S: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """<Z, S_j> for every j (S of shape (m, ...)) and a rigorous bound on the rounding."""
    Zf = Z.astype(float)
    axes = tuple(range(1, S.ndim))
    val = np.tensordot(S, Zf, axes=(axes, tuple(range(Zf.ndim))))
    terms = Zf.size
    gamma = (terms + 2) * _U / (1 - (terms + 2) * _U)
    mag = np.tensordot(np.abs(S), np.abs(Zf), axes=(axes, tuple(range(Zf.ndim))))
    return val, gamma * mag * (1 + 4 * _U) + np.finfo(float).tiny


def _inner_exact(Z: np.ndarray, S: np.ndarray) -> list[Fraction]:
    """<Z, S_j> for every j, exactly."""
    Zq = to_fractions(Z)
    out = []
    for Sj in S:
        idx = np.nonzero(Sj)
        out.append(
            sum((Zq[i] * Fraction(float(Sj[i])) for i in zip(*idx, strict=True)), Fraction(0))
        )
    return out


def radius_of(constant: float, residual: float) -> float:
    """r* = -c_0 / sum_j |c_j| (``inf`` when the residual is 0, ``nan`` when c_0 >= 0)."""
    if not constant < 0:
        return math.nan
    return math.inf if residual == 0 else -constant / residual


def check_farkas(
    program: AffineProgram,
    duals: Mapping[str, Any],
    radius: float,
    *,
    exact: bool = False,
    source: str = "<certificate>",
) -> FarkasCheck:
    """Decide whether ``duals`` prove that ``program`` has no point with every variable
    entry in [-radius, radius] (module docstring).

    Raises
    ------
    InputError
        A dual is missing, unknown or of the wrong shape (a malformed certificate, exit 2).
    """
    Zs = _duals(program, duals, source)
    out = FarkasCheck("exact" if exact else "float", float(radius))
    # 1. every dual in its cone
    ok_s, bad_s = (Status.PROVED, Status.VIOLATED) if exact else (Status.PASS, Status.FAIL)
    for b, Z in zip(program.blocks, Zs, strict=True):
        label = f"dual of {b.name} in its cone"
        if b.cone == "psd":
            lam_est = float(np.linalg.eigvalsh(Z.astype(float)).min())
            if exact:
                ok, piv = exact_psd(to_fractions(Z))
                out.entries.append(
                    Entry(label, "psd", ok_s if ok else bad_s, lam_est, 0.0, float(piv))
                )
                if not ok:
                    out.failures.append(f"the dual of {b.name} is not positive semidefinite")
            else:
                lam, bound = float_min_eig(to_bounded(Z.astype(float)))
                good = lam - bound >= 0
                status = ok_s if good else (Status.INCONCLUSIVE if lam >= -bound else bad_s)
                out.entries.append(Entry(label, "psd", status, lam, bound))
                if not good:
                    out.failures.append(
                        f"the dual of {b.name} is not positive semidefinite within rounding "
                        f"(smallest eigenvalue {lam:.3g} +- {bound:.1g})"
                    )
        else:
            low = float(min(Z.reshape(-1), default=0.0))
            out.entries.append(Entry(label, "vector", ok_s if low >= 0 else bad_s, low, 0.0))
            if low < 0:
                out.failures.append(f"the dual of {b.name} has negative entries ({low:.3g})")
    # 2. c_0 + r sum |c_j| < 0
    m = len(program.coordinates)
    if exact:
        c0 = Fraction(0)
        cj = [Fraction(0)] * m
        for b, Z in zip(program.blocks, Zs, strict=True):
            c0 += _inner_exact(Z, b.constant[None, ...])[0]
            for j, v in enumerate(_inner_exact(Z, b.coefficients)):
                cj[j] += v
        resid = sum((abs(v) for v in cj), Fraction(0))
        r = Fraction(radius)
        decided = c0 + r * resid < 0
        out.constant, out.residual = float(c0), float(resid)
        out.largest_radius = radius_of(float(c0), float(resid))
        if not decided:
            out.failures.append(
                f"c_0 + r sum|c_j| = {float(c0 + r * resid):.3g} >= 0 for r = {radius:g}"
            )
        value = -float(c0 + r * resid)
        out.entries.append(Entry(INEQUALITY, "scalar", ok_s if decided else bad_s, value, 0.0))
        out.status = Status.REJECTED if out.failures else Status.VALID
        return out
    c0f, e0 = 0.0, 0.0
    cjf, ej = np.zeros(m), np.zeros(m)
    for b, Z in zip(program.blocks, Zs, strict=True):
        fv, fe = _inner_float(Z, b.constant[None, ...])
        c0f, e0 = c0f + float(fv[0]), e0 + float(fe[0])
        fv, fe = _inner_float(Z, b.coefficients)
        cjf, ej = cjf + fv, ej + fe
    # the sums above are of len(blocks) rounded terms each: widen by their own rounding
    grow = 1 + (len(program.blocks) + 4) * 2 * _U
    c0_hi = c0f + e0 * grow + abs(c0f) * (grow - 1)
    resid_hi = float(np.sum(np.abs(cjf) + ej * grow)) * (1 + (m + 4) * 2 * _U)
    out.constant, out.residual = c0f, float(np.sum(np.abs(cjf)))
    out.largest_radius = radius_of(c0_hi, resid_hi)
    lhs_hi = c0_hi + radius * resid_hi * (1 + 4 * _U)
    if not lhs_hi < 0 and not out.failures:
        c0_lo = c0f - e0 * grow - abs(c0f) * (grow - 1)
        resid_lo = max(0.0, float(np.sum(np.abs(cjf) - ej * grow)))
        if c0_lo + radius * resid_lo < 0:  # the exact value may be either side
            out.status = Status.INCONCLUSIVE
            out.failures.append("within float rounding of the boundary: run with --exact")
            out.entries.append(
                Entry(INEQUALITY, "scalar", Status.INCONCLUSIVE, -lhs_hi, lhs_hi - c0_lo)
            )
            return out
    est = c0f + radius * out.residual
    decided = lhs_hi < 0
    out.entries.append(
        Entry(INEQUALITY, "scalar", Status.PASS if decided else Status.FAIL, -est, lhs_hi - est)
    )
    if not decided:
        out.failures.append(f"c_0 + r sum|c_j| >= {lhs_hi:.3g} for r = {radius:g}")
    out.status = Status.REJECTED if out.failures else Status.VALID
    return out


@dataclass
class FarkasEvidence:
    """A Farkas certificate for one program (plain or with its added bounds), the radius
    it is stated for and its check."""

    bounded: bool
    bound_note: str
    duals: dict[str, Any]
    radius: float
    check: FarkasCheck

    @property
    def proved(self) -> bool:
        """Valid, and for a box of at least ``MIN_RADIUS``."""
        return self.check.valid and self.radius >= MIN_RADIUS

    def claim(self, margin: float) -> str:
        """What it proves, in words."""
        bounds = f", {self.bound_note}" if self.bound_note else ""
        return (
            f"no point satisfies the LMIs with margin {margin:g}{bounds} and every variable "
            f"entry in [-{self.radius:g}, {self.radius:g}]"
        )

    def to_dict(self) -> dict[str, Any]:
        return {
            "program": "feasibility",
            "bounded": self.bounded,
            "bounds": self.bound_note,
            "radius": self.radius,
            "duals": self.duals,
            "check": self.check.to_dict(),
        }


def prove(
    program: AffineProgram, duals: dict[str, Any], bounded: bool, bound_note: str
) -> FarkasEvidence:
    """Check proposed duals (float mode) for the largest power-of-ten radius they allow, at
    most :data:`MAX_RADIUS` (half of the largest radius proved, rounded down)."""
    r_star = check_farkas(program, duals, 1.0).largest_radius
    if math.isnan(r_star) or not r_star > 0:
        radius = 1.0
    else:
        radius = min(MAX_RADIUS, 10.0 ** math.floor(math.log10(r_star / 2)))
    check = check_farkas(program, duals, radius)
    return FarkasEvidence(bounded, bound_note, duals, radius, check)


@dataclass
class HurwitzEvidence:
    """A given gain that no barrier can certify: at the listed vertices A_i + B_i K has an
    eigenvalue with real part >= 0, decided exactly (the characteristic polynomial in
    rational arithmetic and the Routh-Hurwitz criterion, :func:`lmisafe.linalg.routh_hurwitz`)
    -- a Hurwitz A_i + B_i K is necessary for Theorem 3's (18) and Theorem 4's (26)."""

    vertices: list[int]
    proved: bool = True
    #: A discrete-time problem: A_i + B_i K is not Schur (spectral radius >= 1), decided by
    #: :func:`lmisafe.linalg.schur_stable`.
    discrete: bool = False

    def claim(self, margin: float) -> str:
        listed = ", ".join(map(str, self.vertices))
        if self.discrete:
            return (
                f"A_i + B_i K is not Schur at vertices {listed} (exact Routh-Hurwitz test of "
                "the bilinear transform): no barrier exists for this gain, with any margin"
            )
        return (
            f"A_i + B_i K is not Hurwitz at vertices {listed} (exact Routh-Hurwitz test): "
            "no barrier exists for this gain, with any margin"
        )

    def to_dict(self) -> dict[str, Any]:
        out = {"kind": "routh-hurwitz", "vertices": self.vertices, "proved": self.proved}
        return out | ({"time": "discrete"} if self.discrete else {})


def proof_scope(problem: Problem, bounded: bool, radius: float) -> str:
    """Why a Farkas certificate, however valid its arithmetic, proves nothing about this
    problem ('' when it may): the verdict "infeasible" must not rest on numbers the writer
    chose (issue 26).  A problem that design answers by a search over programs (the paper
    formulation's max-h, sigma1: auto) is not one program; a box radius below the one design
    requires (``MIN_RADIUS``) says nothing about the LMIs; the bounded program's Y <= y_max I
    with y_max below the default is the writer's bound, not the problem's."""
    from lmisafe.model.problem import DesignOptions

    d = problem.design
    if d.formulation == "paper" and (d.sigma1_auto or d.objective == "max-h"):
        return (
            "the problem is answered by a search over programs (paper formulation with "
            "max-h or sigma1: auto), not by one program: no Farkas certificate is about it"
        )
    if radius < MIN_RADIUS:
        return f"farkas.radius {radius:g} is below {MIN_RADIUS:g}: no proof about the LMIs"
    if bounded and d.y_max < DesignOptions().y_max:
        return (
            f"design.y_max {d.y_max:g} is below the default {DesignOptions().y_max:g}: the "
            "bounded program's Y <= y_max I would be a bound the writer chose"
        )
    return ""
