"""Solver-free re-check of a certificate: rigorous float bounds or an exact rational proof.

:func:`verify_certificate` rebuilds every condition of the certificate's method (the
registry in ``methods/``: a method cannot exist without its conditions) from the
certificate's own ``problem`` and matrices, and decides each one.  Every condition is a
symmetric matrix that must be positive definite (the theorem's strict LMIs and scalar
inequalities) or positive semidefinite (the semantic checks I ⊆ B, B ⊆ S, B ⊆ D_u).

* ``float`` mode: the matrix is evaluated in float64 with a running bound on its distance to
  the exact matrix (``linalg.Bounded``), and its smallest eigenvalue (``eigvalsh``) is compared
  with the resulting rigorous bound: ``pass`` above it, ``fail`` below minus it,
  ``inconclusive`` within it.  ``pass`` implies that the exact check proves the condition and
  ``fail`` that it is violated; the two modes never contradict each other.
* ``exact`` mode (``--exact``): every stored number is read as the rational of its shortest
  decimal representation (``0.16`` is 16/100, not the nearest binary float) and each
  condition is decided by LDL^T elimination in :class:`fractions.Fraction` arithmetic:
  ``proved`` or ``violated``.

What ``--exact`` proves: that the numbers *as stored in the file* (K, P, p, G, T, sigma1,
sigma2, ...) satisfy every condition of the method, exactly, for the problem data *as stored
in the file* (the listed vertices A_i, B_i, H, h, S, s, mu_0); hence, by the paper's theorem
(whose proof is taken as correct), the statement in ``Report.certified``.  It proves it for
the symmetric P stored (an asymmetric one is refused) and the decimal numbers as Python reads
them: a literal with more than 17 significant digits is first rounded to float64.

What it does not prove: that the stored vertices are the plant (a parametric system expanded
in floating point, e.g. 1/3 stored as 0.3333333333333333, is a slightly different polytope);
that the model (polytopic, time-invariant alpha, saturation of the form sat(Kx)) fits the
physical system; anything about a controller implemented in finite precision; or anything
about numbers not in the file.  H and S are symmetrized on load when asymmetric within 1e-12.

Besides the verdicts, the report lists the *semantic slacks* of :mod:`lmisafe.checking.slacks`
in float (information only, the verdict is the matrix test): how far I ⊆ B, B ⊆ S, B ⊆ D_u and
the decay of x'Px along the unsaturated closed loop hold.

This module imports neither cvxpy nor scipy nor any solver: numpy and the standard library.

References
----------
Lacerda & Silva, Theorem 4 (22)-(27), Corollary 5 (29), Lemma 1 (8)-(9), sets (10)-(12).
"""

from __future__ import annotations

import math
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from lmisafe.checking.certificate import Certificate, check_symmetric, matrix
from lmisafe.checking.gain_radius import (
    RADIUS_EQUATION,
    interval_conditions,
    largest_radius,
    radius_conditions,
)
from lmisafe.checking.slacks import semantic_slacks
from lmisafe.errors import InputError, require_mapping
from lmisafe.linalg import (
    exact_pd,
    exact_psd,
    float_min_eig,
    float_min_eig_equilibrated,
    to_bounded,
    to_fractions,
)
from lmisafe.methods import IGNORES, USES, Method, get_method
from lmisafe.methods.claims import disturbance_scope, set_scope, time_scope
from lmisafe.methods.conditions import Condition
from lmisafe.methods.disturbance import values_from as disturbance_values
from lmisafe.model.problem import Problem
from lmisafe.status import Status

__all__ = [
    "ConditionResult",
    "Report",
    "certificate_values",
    "check_conditions",
    "verify_certificate",
]


def _finite(x: float | None) -> float | None:
    return x if x is not None and math.isfinite(x) else None


@dataclass(frozen=True)
class ConditionResult:
    """The verdict on one condition ``M > 0`` (``strict``) or ``M >= 0``.

    Attributes
    ----------
    status : Status
        ``pass``, ``fail``, ``inconclusive`` (float mode) or ``proved``, ``violated`` (exact).
    min_eig : float
        The smallest eigenvalue of M computed in float64 (in exact mode, of M rounded to
        float64: an estimate shown next to the proof).
    bound : float
        Float mode: the rigorous bound on |min_eig - exact smallest eigenvalue|; 0 in exact
        mode.
    pivot : float or None
        Exact mode: the smallest LDL^T pivot (the first non-positive one when violated),
        rounded to float for display; ``None`` in float mode.
    """

    name: str
    equation: str
    kind: str
    strict: bool
    status: Status
    min_eig: float
    bound: float
    pivot: float | None = None
    #: Float mode, when the matrix's own bound could not decide and the equilibrated one
    #: did: (smallest eigenvalue of E M E, its bound), the numbers that decided the row.
    equilibrated: tuple[float, float] | None = None

    @property
    def ok(self) -> bool:
        return self.status.ok

    @property
    def margin(self) -> float:
        """The smallest eigenvalue (the condition's margin) as computed in float64."""
        return self.min_eig

    def describe(self) -> str:
        """One line for messages, e.g. ``(26) vertex 3 fail (min eig -0.0012, bound 4e-16)``."""
        if self.pivot is not None:
            return (
                f"{self.name} {self.status} (min pivot {self.pivot:.3g}, "
                f"min eig {self.min_eig:.3g})"
            )
        if self.equilibrated is not None:
            lam, bound = self.equilibrated
            return (
                f"{self.name} {self.status} (min eig {self.min_eig:.3g}; decided on the "
                f"equilibrated matrix: min eig {lam:.3g}, bound {bound:.2g})"
            )
        return f"{self.name} {self.status} (min eig {self.min_eig:.3g}, bound {self.bound:.2g})"

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "name": self.name,
            "equation": self.equation,
            "kind": self.kind,
            "strict": self.strict,
            "min_eig": _finite(self.min_eig),
            "bound": _finite(self.bound),
            "status": self.status,
        }
        if self.pivot is not None:
            out["min_pivot"] = _finite(self.pivot)
        if self.equilibrated is not None:
            lam, bound = self.equilibrated
            out["decided_by"] = {
                "matrix": "E M E (equilibrated by powers of two, same definiteness)",
                "min_eig": _finite(lam),
                "bound": _finite(bound),
            }
        return out


@dataclass
class Report:
    """Result of a verification: per-condition verdicts, the overall one and the slacks.

    ``status`` is ``valid`` (every condition passed / was proved, exit 0), ``rejected`` (some
    condition failed / was violated, exit 1) or ``inconclusive`` (``float_only`` mode only:
    nothing failed, but some condition is within rounding of its boundary, exit 3:
    undecided, not rejected).
    """

    method: str
    mode: str
    results: list[ConditionResult] = field(default_factory=list)
    certified: str = ""
    slacks: list[dict[str, Any]] = field(default_factory=list)
    #: What the embedded problem's own check found (e.g. a parametric entry that is not
    #: multi-affine: its vertices may not cover the parameter box), as design prints it.
    warnings: list[str] = field(default_factory=list)
    #: ``barrier`` (a feasibility certificate: a controller and a barrier) or
    #: ``infeasibility`` (a Farkas proof that the method's LMIs have no solution).
    kind: str = "barrier"

    @property
    def valid(self) -> bool:
        return bool(self.results) and all(r.ok for r in self.results)

    @property
    def status(self) -> Status:
        if self.valid:
            return Status.VALID
        bad = (Status.FAIL, Status.VIOLATED)
        if any(r.status in bad for r in self.results) or not self.results:
            return Status.REJECTED
        return Status.INCONCLUSIVE

    @property
    def return_code(self) -> int:
        return self.status.exit_code

    @property
    def failures(self) -> list[ConditionResult]:
        """The conditions that did not pass, failed ones first."""
        bad = [r for r in self.results if not r.ok]
        return sorted(bad, key=lambda r: r.status is Status.INCONCLUSIVE)

    @property
    def min_margin(self) -> float:
        return min((r.min_eig for r in self.results), default=math.nan)

    @property
    def message(self) -> str:
        n = len(self.results)
        what = "infeasibility certificate" if self.kind == "infeasibility" else "certificate"
        if self.valid:
            verb = "proved exactly" if self.mode == "exact" else "hold"
            if self.kind == "infeasibility":
                return (
                    f"{what} valid ({self.mode}): all {n} conditions of its Farkas proof "
                    f"{verb}, so no barrier certificate exists for its problem with this "
                    "method (the file proves a no; it holds no controller)"
                )
            return f"{what} valid ({self.mode}): all {n} conditions {verb}"
        if not self.results:
            return f"certificate rejected ({self.mode}): the method has no conditions"
        bad = self.failures
        parts = [r.describe() for r in bad[:5]]
        more = f" and {len(bad) - 5} more" if len(bad) > 5 else ""
        if self.status is Status.INCONCLUSIVE:
            return (
                f"{what} not confirmed ({self.mode}): " + "; ".join(parts) + more + "; "
                "within float rounding of the boundary (float only): verify without "
                "--float-only, or with --exact, for a proof either way"
            )
        return f"{what} rejected ({self.mode}): " + "; ".join(parts) + more

    def to_dict(self) -> dict[str, Any]:
        return {
            "kind": self.kind,
            "method": self.method,
            "mode": self.mode,
            "status": self.status,
            "valid": self.valid,
            "message": self.message,
            "certified": self.certified if self.valid else "",
            "conditions": [r.to_dict() for r in self.results],
            "slacks": self.slacks,
            "warnings": self.warnings,
        }

    def _repr_html_(self) -> str:  # Jupyter
        from lmisafe.checking.html import report_html

        return report_html(self)


# --------------------------------------------------------------------------- values


def certificate_values(
    cert: Mapping[str, Any] | Certificate, source: str = "<certificate>"
) -> tuple[Method, Problem, dict[str, Any]]:
    """The method, the embedded problem and the numbers (float64) the conditions read.

    The values mapping has the problem data (``A``, ``B`` lists of vertex arrays, ``H``,
    ``h``, ``S``, ``s``, ``u_max``, ``K_given`` for a given gain) and one entry per
    :class:`~lmisafe.methods.Field` of the method.

    Raises
    ------
    InputError
        (exit 2) The certificate is malformed: wrong format or version, unknown method,
        missing keys, wrong shapes, non-finite numbers, an asymmetric P, a problem that does
        not validate for the method.
    """
    c = cert if isinstance(cert, Certificate) else Certificate.of(cert, source)
    method = get_method(c.method, source=c.source)
    problem = c.embedded_problem(method.name)
    dims = {"nx": problem.n_x, "nu": problem.n_u, "N": problem.N, "J": problem.design.pieces}
    if problem.loop is not None:  # what is measured, y = C x (lmisafe.model.loop)
        dims["ny"] = problem.loop.n_y
    v: dict[str, Any] = {
        "A": list(problem.A),
        "B": list(problem.B),
        "H": problem.H,
        "h": problem.h,
        "S": problem.S,
        "s": problem.s,
        "u_max": problem.u_max,
    }
    if problem.discrete:  # read by the slacks only (the conditions are the method's)
        v["discrete"] = True
    # the set kinds (lmisafe.model.polyhedra): the containment builders of
    # lmisafe.methods.conditions ask these, so that no method branches on a kind
    if problem.initial_polytope is not None:
        v["I_points"] = problem.initial_polytope.points
    v["S_given"] = problem.S_given
    if problem.safe_faces is not None:
        v["S_faces_F"], v["S_faces_g"] = problem.safe_faces.F, problem.safe_faces.g
        v["S_faces_labels"] = problem.safe_faces.labels()
    if problem.time.sampled:  # the hold period and the cover's rule (sd-theorem4 recomputes it)
        v["sampled"] = (problem.time.step, problem.time.degree, problem.time.grid)
    if problem.K is not None:
        v["K_given"] = problem.K
    if problem.loop is not None:
        v["C"] = problem.loop.C
    formulation = c.formulation
    if formulation not in method.formulations or formulation != problem.design.formulation:
        raise InputError(
            "",
            source=c.source,
            field="formulation",
            expected=f"one of {', '.join(method.formulations)} for {method.name}, the same "
            f"as problem.design.formulation ({problem.design.formulation!r})",
            found=repr(formulation),
        )
    found_multipliers = _missing_sigmas(c, method.fields_for(formulation), problem)
    for name, fld in method.fields_for(formulation).items():
        if name in found_multipliers:
            v[name] = found_multipliers[name]
            continue
        shape = tuple(dims[d] if isinstance(d, str) else d for d in fld.shape)
        if fld.per_piece:
            v[name] = _per_piece(c, fld, shape, problem)
        elif fld.per_vertex:
            what = "matrices (one per vertex)"
            raw = _matrix_list(c, c.lookup(fld.path), problem.N, what, fld.path)
            mats = [matrix(m, shape, c.source, f"{fld.path}[{i}]") for i, m in enumerate(raw)]  # type: ignore[arg-type]
            if fld.symmetric:
                for i, m in enumerate(mats):
                    check_symmetric(m, c.source, f"{fld.path}[{i}]")
            v[name] = mats
        elif shape == ():
            v[name] = c.number(fld.path)
        else:
            m = c.matrix(fld.path, shape)  # type: ignore[arg-type]
            if fld.symmetric:
                check_symmetric(m, c.source, fld.path)
            v[name] = m
    if method.saturation == USES and problem.u_max is None:
        raise InputError(
            "",
            source=c.source,
            field="problem.saturation",
            expected=f"saturation limits for {method.name}",
            found="none",
        )
    if problem.disturbance is not None:  # the blocks of lmisafe.methods.disturbance
        v.update(disturbance_values(c.number, problem))
    v["formulation"] = formulation
    return method, problem, v


def _matrix_list(c: Certificate, raw: Any, count: int, what: str, path: str) -> list[Any]:
    """``raw`` as a list of ``count`` items (InputError naming ``path`` otherwise)."""
    if not isinstance(raw, list) or len(raw) != count:
        found = f"{len(raw)} items" if isinstance(raw, list) else type(raw).__name__
        raise InputError(
            "", source=c.source, field=path, expected=f"a list of {count} {what}", found=found
        )
    return raw


def _per_piece(c: Certificate, fld: Any, shape: tuple[int, ...], problem: Problem) -> list[Any]:
    """A ``per_piece`` field: J = design.pieces matrices, or (``per_vertex``) J lists of N."""
    J = problem.design.pieces
    what = "lists of matrices (one per piece)" if fld.per_vertex else "matrices (one per piece)"
    raw = _matrix_list(c, c.lookup(fld.path), J, what, fld.path)

    def one(m: Any, path: str) -> np.ndarray:
        M = matrix(m, shape, c.source, path)  # type: ignore[arg-type]
        if fld.symmetric:
            check_symmetric(M, c.source, path)
        return M

    if not fld.per_vertex:
        return [one(m, f"{fld.path}[{k}]") for k, m in enumerate(raw)]
    out = []
    for k, item in enumerate(raw):
        path = f"{fld.path}[{k}]"
        row = _matrix_list(c, item, problem.N, "matrices (one per vertex)", path)
        out.append([one(m, f"{path}[{i}]") for i, m in enumerate(row)])
    return out


def _gen_eig_range(P: np.ndarray, Q: np.ndarray) -> tuple[float, float]:
    """(smallest, largest) generalized eigenvalue of P x = lambda Q x, Q positive definite."""
    L = np.linalg.cholesky(Q)
    Li = np.linalg.inv(L)
    lam = np.linalg.eigvalsh(Li @ P @ Li.T)
    return float(lam.min()), float(lam.max())


def _missing_sigmas(c: Certificate, fields: Mapping[str, Any], problem: Problem) -> dict:
    """sigma1, sigma2 absent from a certificate (the paper formulation's scalar S-procedure
    multipliers): each lies in the open interval its conditions allow, (23) and (25) for
    sigma1 (p/s < sigma1 < lambda_min(P, S)), (22) and (24) for sigma2
    (lambda_max(P, H) < sigma2 < p/h); verify takes a rational inside (the midpoint, rounded to
    a short decimal) and the conditions are then checked as usual: an empty interval shows as
    a failing condition (the report says which were found)."""
    missing = [n for n in ("sigma1", "sigma2") if n in fields and n not in c.section("multipliers")]
    if not missing:
        return {}
    try:
        P = np.asarray(c.lookup("barrier.P"), dtype=float)
        p = c.number("barrier.p")
        lo1, hi1 = p / problem.s, _gen_eig_range(P, problem.S)[0]
        lo2, hi2 = _gen_eig_range(P, problem.H)[1], p / problem.h
    except (np.linalg.LinAlgError, ValueError, TypeError):
        return {}  # the missing key is then reported as missing
    out: dict[str, float] = {}
    for name, (lo, hi) in (("sigma1", (lo1, hi1)), ("sigma2", (lo2, hi2))):
        if name in missing:
            out[name] = float(f"{(lo + hi) / 2:.12g}")
    return out


# --------------------------------------------------------------------------- checking


def _decide_float(c: Condition) -> ConditionResult:
    lam, bound = float_min_eig(c.matrix)
    if not (lam > bound or lam < -bound) and np.ndim(c.matrix) == 2 and len(c.matrix) > 1:
        # rows on very different scales (mixed units): decide on the equilibrated matrix,
        # a congruence with the same definiteness (the shown margin stays M's own)
        lam_e, bound_e = float_min_eig_equilibrated(c.matrix)
        if lam_e > bound_e or lam_e < -bound_e:
            status = Status.PASS if lam_e > bound_e else Status.FAIL
            return ConditionResult(
                c.name, c.equation, c.kind, c.strict, status, lam, bound, None, (lam_e, bound_e)
            )
    if lam > bound:
        status = Status.PASS
    elif lam < -bound:
        status = Status.FAIL
    else:  # within rounding of the boundary (or non-finite): only the exact check decides
        status = Status.INCONCLUSIVE
    return ConditionResult(c.name, c.equation, c.kind, c.strict, status, lam, bound)


def _float_estimate(M: np.ndarray) -> float:
    try:
        Mf = np.array([[float(x) for x in row] for row in M.tolist()], dtype=float)
    except OverflowError:
        return math.nan
    if not np.all(np.isfinite(Mf)):
        return math.nan
    return float(np.linalg.eigvalsh(Mf).min())


def _decide_exact(c: Condition) -> ConditionResult:
    ok, piv = (exact_pd if c.strict else exact_psd)(c.matrix)
    try:
        pivot = float(piv)
    except OverflowError:  # a pivot beyond the float range: keep its sign (JSON has no inf)
        pivot = sys.float_info.max if piv > 0 else -sys.float_info.max
    return ConditionResult(
        c.name,
        c.equation,
        c.kind,
        c.strict,
        Status.PROVED if ok else Status.VIOLATED,
        _float_estimate(c.matrix),
        0.0,
        pivot,
    )


def check_conditions(conds: list[Condition], exact: bool) -> list[ConditionResult]:
    """Decide each condition: exactly (Fraction matrices) or in bounded float arithmetic."""
    decide = _decide_exact if exact else _decide_float
    return [decide(c) for c in conds]


def _sets_in_words(problem: Problem) -> str:
    """The claim's I and S in words when they are not the ellipsoids it names."""
    poly, faces = problem.initial_polytope, problem.safe_faces
    initial = None
    if poly is not None:
        if poly.box is not None:
            initial = f"sqrt(h) times the box |x_k| <= b_k, b = {poly.box.tolist()}"
        else:
            initial = f"sqrt(h) times the convex hull of the {len(poly.points)} listed vertices"
    safe = []
    if faces is not None:
        if faces.box is not None:
            safe.append(f"the box |x_k| <= b_k, b = {faces.box.tolist()}")
        if faces.halfspaces is not None:
            safe.append(f"the {len(faces.halfspaces[1])} half-spaces F x <= g")
    return set_scope(initial, safe, problem.S_given)


# --------------------------------------------------------------------------- gain radius


def _stated_radius(c: Certificate) -> float:
    """The certificate's gain radius r (``gain_radius.r``; 0 when absent)."""
    sec = c.section("gain_radius")
    if not sec or sec.get("r") in (None, 0, 0.0):
        return 0.0
    r = c.number("gain_radius.r")
    if not r >= 0:
        raise InputError(
            "", source=c.source, field="gain_radius.r", expected="a number >= 0", found=repr(r)
        )
    return r


def _radius_conditions(
    method: Method, values: Mapping[str, Any], r: float, exact: bool
) -> list[Condition]:
    """The conditions that the gain radius r holds (:mod:`lmisafe.checking.gain_radius`):
    exact, M_c(K) - r D_c; float, the conditions at K widened by r.  A method whose
    conditions are not affine in K cannot state one (a failing condition)."""
    from lmisafe.methods.conditions import scalar

    one = values["p"] * 0 + 1
    if _gain_affine(method, values):
        try:
            if exact:
                return radius_conditions(method.conditions, values, to_fractions(r))
            return interval_conditions(method.conditions, values, r)
        except ValueError as e:
            why = str(e)
    elif "K" not in values:
        why = f"{method.name}'s certificate has no static gain K (a dynamic controller)"
    else:
        why = f"{method.name}'s conditions are not affine in K"
    name = f"gain radius r > 0 stated ({why})"
    return [Condition(name, RADIUS_EQUATION, "scalar", scalar(-one))]


def _gain_affine(method: Method, values: Mapping[str, Any]) -> bool:
    """The certificate has a static gain K, the method's conditions are affine in it, and
    the problem adds no term quadratic in K (issue 29: the L2 gain's z = (Cz + Dz K) x +
    Dz psi enters as -Fz'Fz, quadratic in K when Dz != 0)."""
    if "K" not in values:  # a designed dynamic controller: no static gain to move
        return False
    Dz = values.get("Dz")
    if Dz is None:
        return method.gain_affine
    try:
        zero = not np.any(np.asarray(Dz, dtype=float) != 0)
    except (TypeError, ValueError):
        zero = False
    return method.gain_affine and zero


def with_gain_radius(cert: Certificate) -> Certificate:
    """``cert`` with its gain radius stated (section ``gain_radius``): the largest r the
    float margins give (:func:`~lmisafe.checking.gain_radius.largest_radius`), halved until
    its radius conditions pass the float check (at most four times), else 0."""
    method, _problem, values = certificate_values(cert)
    r = largest_radius(method.conditions, values) if _gain_affine(method, values) else 0.0
    for _ in range(8):
        if r <= 0:
            break
        vb = {k: to_bounded(x) for k, x in values.items()}
        res = check_conditions(interval_conditions(method.conditions, vb, r), False)
        if all(x.status is Status.PASS for x in res):
            break
        r = float(f"{r / 2:.2g}")
    else:
        r = 0.0
    claim = (
        f"the same certificate holds for every gain K + dK with |dK_ij| <= {r:g} (every "
        "entry, in K's units)"
        if r > 0
        else "no gain radius stated: the certificate is for K exactly"
    )
    return cert.with_sections(gain_radius={"r": r, "claim": claim})


# --------------------------------------------------------------------------- entry point

#: Report.mode of a float check whose open conditions were decided exactly.
FLOAT_THEN_EXACT = "float+exact"


def verify_certificate(
    cert: Mapping[str, Any] | Certificate,
    *,
    exact: bool = False,
    float_only: bool = False,
    source: str = "<certificate>",
) -> Report:
    """Re-check a certificate (a parsed JSON mapping) without any solver.

    Parameters
    ----------
    cert : mapping
        The certificate, e.g. from :func:`lmisafe.checking.certificate.read_certificate`.
    exact : bool
        Decide every condition in exact rational arithmetic (a proof for the numbers as
        stored) instead of bounded float arithmetic.
    float_only : bool
        Float mode only: leave a condition that float rounding cannot decide
        ``inconclusive`` (exit 3).  By default (issue 26) such a condition, and only such
        a condition, is decided exactly, so the verdict is ``valid`` or ``rejected``
        whenever the numbers allow one (mode ``float+exact`` when it was needed).
    source : str
        Name used in error messages (the file).

    Returns
    -------
    Report
        ``valid`` / ``status`` / ``return_code``, the verdict on each condition and the
        semantic slacks.

    Raises
    ------
    InputError
        The certificate is malformed (exit 2).

    References
    ----------
    Lacerda & Silva, Theorem 4 and Corollary 5 (the method's conditions, in P-coordinates).
    """
    c = cert if isinstance(cert, Certificate) else Certificate.of(cert, source)
    if c.kind == "infeasibility":
        report = verify_infeasibility(c, exact=exact)
        if report.status is Status.INCONCLUSIVE and not float_only:
            report = verify_infeasibility(c, exact=True)
            report.mode = FLOAT_THEN_EXACT
        return report
    method, problem, values = certificate_values(c, source)
    convert = to_fractions if exact else to_bounded
    claim = method.certified_for(c.formulation, problem.N)
    claim += time_scope(problem.time.kind, problem.time.step)
    claim += _sets_in_words(problem)
    claim += disturbance_scope(problem.disturbance, problem.discrete, problem.performance)
    report = Report(method.name, "exact" if exact else "float", certified=claim)
    radius = _stated_radius(c)

    def build(conv: Any) -> list[Condition]:
        vc = {k: conv(x) for k, x in values.items()}
        out = method.conditions(vc)
        if radius:  # exact: M_c - r D_c; float: the conditions at K widened by r
            out += _radius_conditions(method, vc, radius, conv is to_fractions)
        return out

    try:
        conds = build(convert)
    except ZeroDivisionError:
        # only the barrier level p can divide (h, s > 0 are checked on input): p = 0 is the
        # empty-interior barrier E(P, 0) = {0}, which cannot contain I = E(H, h), h > 0
        status = Status.VIOLATED if exact else Status.FAIL
        report.results = [ConditionResult("p > 0", "12", "scalar", True, status, 0.0, 0.0)]
        return report
    report.results = check_conditions(conds, exact)
    open_ = [i for i, r in enumerate(report.results) if r.status is Status.INCONCLUSIVE]
    if open_ and not float_only:
        # what float rounding leaves open, decided exactly (the same conditions, built from
        # the same stored numbers read as rationals; only the open ones are eliminated)
        exact_conds = build(to_fractions)
        if [e.name for e in exact_conds] == [r.name for r in report.results]:
            for i in open_:
                report.results[i] = _decide_exact(exact_conds[i])
        else:  # a method whose list depends on the numbers: every condition exactly
            report.results = check_conditions(exact_conds, True)
        report.mode = FLOAT_THEN_EXACT
    report.warnings = list(problem.warnings)
    c = cert if isinstance(cert, Certificate) else Certificate.of(cert, source)
    absent = [n for n in ("sigma1", "sigma2") if n in values and n not in c.section("multipliers")]
    if absent:
        report.warnings.append(
            "not in the certificate, found by verify inside the interval its conditions "
            "allow: " + ", ".join(f"{n} = {values[n]!r}" for n in absent)
        )
    if method.saturation == IGNORES and problem.u_max is not None:
        # a certificate is about the whole problem it embeds: this method's conditions say
        # nothing about the saturated loop its problem describes (u = sat(Kx))
        bad = Status.VIOLATED if exact else Status.FAIL
        report.results.append(
            ConditionResult(
                f"problem.saturation is certified ({method.name} ignores it: its conditions "
                "are for u = Kx)",
                "scope",
                "scalar",
                True,
                bad,
                -1.0,
                0.0,
            )
        )
    report.slacks = semantic_slacks(values)
    return report


# --------------------------------------------------------------------------- infeasibility


def verify_infeasibility(cert: Certificate, *, exact: bool = False) -> Report:
    """Re-check an infeasibility certificate (``kind: infeasibility``): rebuild the method's
    program for the embedded problem in the recorded balanced coordinates (cvxpy builds the
    expressions; no solver is called), read its affine operator
    (:func:`lmisafe.methods.operator.formulation_program`) and decide the stored Farkas
    duals for the stored radius (:func:`lmisafe.checking.infeasibility.check_farkas`).

    The report's conditions are one per dual (in its cone) and the Farkas inequality; a
    valid report certifies that no point satisfies the method's LMIs for this problem with
    the stated margin, bounds and box radius.
    """
    from lmisafe.checking.infeasibility import check_farkas, proof_scope
    from lmisafe.methods.operator import formulation_program
    from lmisafe.methods.scaling import Scaling, canonical_scaling, scaling_from_dict

    def fail(fld: str, expected: str, found: str) -> InputError:
        return InputError("", source=cert.source, field=fld, expected=expected, found=found)

    method = get_method(cert.method, source=cert.source)
    problem = cert.embedded_problem(method.name)
    farkas = cert.section("farkas")
    bounded = farkas.get("bounded", False)
    if not isinstance(bounded, bool):
        raise fail("farkas.bounded", "true or false", repr(bounded))
    radius = cert.number("farkas.radius")
    if not radius > 0:
        raise fail("farkas.radius", "a radius > 0", repr(radius))
    refused = proof_scope(problem, bounded, radius)
    duals = farkas.get("duals")
    require_mapping(duals, cert.source, "farkas.duals")
    assert isinstance(duals, Mapping)
    # The program's coordinates come from the embedded problem alone (issue 26): the margin
    # of the claim means what balance() makes of this problem, never what the file says.
    # A recorded scaling is read only to refuse one that differs.
    try:
        scaling = canonical_scaling(problem)
        scaled = scaling.scale(problem)
    except (ValueError, np.linalg.LinAlgError) as e:
        found = f"{type(e).__name__}: {e}"[:80]
        raise fail("problem", "a problem whose balanced coordinates exist", found) from None
    raw_scaling = cert.section("scaling")
    try:
        recorded = (
            scaling_from_dict(raw_scaling)
            if raw_scaling
            else Scaling.identity(problem.n_x, problem.n_u)
        )
    except (KeyError, ValueError, TypeError, np.linalg.LinAlgError) as e:
        found = f"{type(e).__name__}: {e}"[:80]
        raise fail("scaling", "T, T_inv and D of the problem", found) from None
    differs = recorded.differs_from(scaling)
    if refused:
        report = Report(method.name, "exact" if exact else "float", kind="infeasibility")
        report.results = [ConditionResult(refused, "scope", "scalar", False, Status.FAIL, 0.0, 0.0)]
        return report
    if differs:
        report = Report(method.name, "exact" if exact else "float", kind="infeasibility")
        report.results = [
            ConditionResult(
                f"scaling: {differs}", "balance", "coordinates", False, Status.FAIL, 0.0, 0.0
            )
        ]
        return report
    form = method.formulate(scaled)
    if bounded and not form.has_bounded_variant:
        raise fail("farkas.bounded", f"false ({method.name} has no bounded variant)", "true")
    program = formulation_program(form, bounded)
    chk = check_farkas(program, duals, radius, exact=exact, source=cert.source)
    bounds = f", {form.bounded_note}" if bounded and form.bounded_note else ""
    balanced = (
        ""
        if scaling.is_identity
        else " (in the balanced coordinates that lmisafe.methods.scaling.canonical_scaling "
        "derives from the problem)"
    )
    claim = (
        f"the LMIs of {method.name} ({method.title}) for this problem have no solution: no "
        "point satisfies "
        f"them with margin {problem.design.margin:g}{balanced}{bounds} and every variable "
        f"entry in [-{radius:g}, {radius:g}] (a Farkas certificate, residual radius "
        f"{chk.largest_radius:.3g})"
    )
    report = Report(method.name, chk.mode, certified=claim, kind="infeasibility")
    report.results = [
        ConditionResult(e.name, "Farkas", e.kind, False, e.status, e.value, e.bound, e.pivot)
        for e in chk.entries
    ]
    return report
