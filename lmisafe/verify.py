"""Solver-free re-check of a certificate: float eigenvalues or an exact rational proof.

:func:`verify_certificate` rebuilds every condition of the certificate's method (the
registry in ``methods/``) from the certificate's own ``problem`` and matrices, and decides
each one:

* ``float`` mode: smallest eigenvalue of each condition matrix (``numpy.linalg.eigvalsh``)
  against a rounding bound (the eigensolver's, plus the estimated rounding error of forming
  the matrix, :func:`forming_errors`). A condition passes only when its eigenvalue is above
  the bound; within the bound it is *inconclusive* (not a pass: run the exact mode).
* ``exact`` mode: every stored number is read as the rational of its shortest decimal
  representation and each condition is decided by LDL^T elimination in
  :class:`fractions.Fraction` arithmetic: *proved* or *violated*.

What the exact mode proves: the matrices *as stored in the file* satisfy the method's
conditions for the problem data *as stored in the file* (its vertices, H, h, S, s, mu_0),
hence, by the paper's theorem, the safety statement in ``Report.certified``.  It does not
prove that the stored vertices describe the physical plant, nor that a rounding of the data
(e.g. a parametric system expanded in floating point) is the intended data.

This module imports neither cvxpy nor any solver.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .conditions import Condition
from .errors import InputError
from .linalg import EPS, exact_pd, exact_psd, float_min_eig, to_fractions
from .methods import Method, get_method
from .problem import Problem, problem_from_dict

__all__ = [
    "ConditionResult",
    "Report",
    "certificate_values",
    "check_conditions",
    "verify_certificate",
]


@dataclass(frozen=True)
class ConditionResult:
    """The verdict on one condition.

    ``value`` is the smallest eigenvalue (float mode) or the smallest LDL^T pivot (exact
    mode; same sign as the smallest eigenvalue), ``bound`` the rounding bound of the float
    mode, ``status`` one of ``pass``, ``fail``, ``inconclusive`` (float) or ``proved``,
    ``violated`` (exact).
    """

    name: str
    equation: str
    kind: str
    strict: bool
    value: float
    bound: float
    status: str

    @property
    def ok(self) -> bool:
        return self.status in ("pass", "proved")

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "equation": self.equation,
            "kind": self.kind,
            "strict": self.strict,
            "min_eig"
            if self.status in ("pass", "fail", "inconclusive")
            else "min_pivot": self.value,
            "bound": self.bound,
            "status": self.status,
        }


@dataclass
class Report:
    """Result of a verification: per-condition verdicts and the overall one."""

    method: str
    mode: str
    results: list[ConditionResult] = field(default_factory=list)
    certified: str = ""

    @property
    def valid(self) -> bool:
        return bool(self.results) and all(r.ok for r in self.results)

    @property
    def status(self) -> str:
        return "valid" if self.valid else "rejected"

    @property
    def return_code(self) -> int:
        return 0 if self.valid else 1

    @property
    def failures(self) -> list[ConditionResult]:
        return [r for r in self.results if not r.ok]

    @property
    def min_margin(self) -> float:
        return min((r.value for r in self.results), default=float("nan"))

    @property
    def message(self) -> str:
        if self.valid:
            return f"certificate valid ({self.mode}): all {len(self.results)} conditions hold"
        worst = self.failures
        parts = [f"{r.name} {r.status} (margin {r.value:.3g})" for r in worst[:5]]
        more = f" and {len(worst) - 5} more" if len(worst) > 5 else ""
        hint = ""
        if any(r.status == "inconclusive" for r in worst):
            hint = "; within float rounding: run with --exact for a proof either way"
        return f"certificate rejected ({self.mode}): " + "; ".join(parts) + more + hint

    def to_dict(self) -> dict[str, Any]:
        return {
            "method": self.method,
            "mode": self.mode,
            "status": self.status,
            "valid": self.valid,
            "message": self.message,
            "certified": self.certified,
            "conditions": [r.to_dict() for r in self.results],
        }


# --------------------------------------------------------------------------- values


def _lookup(cert: Mapping[str, Any], path: str, source: str) -> Any:
    node: Any = cert
    for part in path.split("."):
        if not isinstance(node, Mapping) or part not in node:
            raise InputError(
                "", source=source, field=path, expected="a value", found="nothing (missing key)"
            )
        node = node[part]
    return node


def _number(x: Any, source: str, path: str) -> float:
    bad = isinstance(x, bool) or not isinstance(x, int | float)
    if not bad:
        try:
            x = float(x)  # a huge JSON integer overflows here
        except OverflowError:
            bad = True
    if bad or not math.isfinite(x):
        raise InputError(
            "", source=source, field=path, expected="a finite number", found=repr(x)[:40]
        )
    return float(x)


def _matrix(x: Any, shape: tuple[int, int], source: str, path: str) -> np.ndarray:
    if (
        not isinstance(x, list)
        or len(x) != shape[0]
        or not all(isinstance(r, list) and len(r) == shape[1] for r in x)
    ):
        found = "not a list of lists"
        if isinstance(x, list) and all(isinstance(r, list) for r in x):
            found = f"{len(x)} rows of lengths {sorted({len(r) for r in x})}"
        raise InputError(
            "", source=source, field=path, expected=f"a matrix of shape {shape}", found=found
        )
    return np.array(
        [
            [_number(v, source, f"{path}[{i}][{j}]") for j, v in enumerate(r)]
            for i, r in enumerate(x)
        ],
        dtype=float,
    )


def certificate_values(
    cert: Mapping[str, Any], source: str = "<certificate>", exact: bool = False
) -> tuple[Method, Problem, dict[str, Any]]:
    """The method, the embedded problem and the numbers the method's conditions read.

    Raises InputError (exit 2) for a malformed certificate: missing keys, wrong shapes,
    non-finite numbers, an unknown method.
    """
    method_name = cert.get("method")
    if not isinstance(method_name, str):
        raise InputError(
            "", source=source, field="method", expected="a method name", found=repr(method_name)
        )
    method = get_method(method_name, source=source)
    raw_problem = _lookup(cert, "problem", source)
    if not isinstance(raw_problem, Mapping):
        raise InputError(
            "",
            source=source,
            field="problem",
            expected="a mapping",
            found=type(raw_problem).__name__,
        )
    problem = problem_from_dict(raw_problem, source=f"{source}: problem")
    dims = {"nx": problem.n_x, "nu": problem.n_u, "N": problem.N}
    v: dict[str, Any] = {
        "A": list(problem.A),
        "B": list(problem.B),
        "H": problem.H,
        "h": problem.h,
        "S": problem.S,
        "s": problem.s,
        "u_max": problem.u_max,
    }
    if problem.K is not None:
        v["K_given"] = problem.K
    for name, fld in method.fields.items():
        raw = _lookup(cert, fld.path, source)
        shape = tuple(dims[d] if isinstance(d, str) else d for d in fld.shape)
        if fld.per_vertex:
            if not isinstance(raw, list) or len(raw) != problem.N:
                raise InputError(
                    "",
                    source=source,
                    field=fld.path,
                    expected=f"a list of {problem.N} matrices (one per vertex)",
                    found=repr(type(raw).__name__),
                )
            v[name] = [
                _matrix(m, shape, source, f"{fld.path}[{i}]")  # type: ignore[arg-type]
                for i, m in enumerate(raw)
            ]
        elif shape == ():
            v[name] = _number(raw, source, fld.path)
        else:
            v[name] = _matrix(raw, shape, source, fld.path)  # type: ignore[arg-type]
    if method.name.startswith("theorem4") and problem.u_max is None:
        raise InputError(
            "",
            source=source,
            field="problem.saturation",
            expected=f"saturation limits for {method.name}",
            found="none",
        )
    if exact:
        v = {k: to_fractions(x) for k, x in v.items()}
    return method, problem, v


# --------------------------------------------------------------------------- checking


def _perturbed(values: Mapping[str, Any], rng: np.random.Generator) -> dict[str, Any]:
    """Every float of ``values`` times (1 + u eps), u uniform in [-1, 1]."""

    def one(x: Any) -> Any:
        if isinstance(x, np.ndarray) and x.dtype.kind == "f":
            return x * (1 + EPS * rng.uniform(-1, 1, x.shape))
        if isinstance(x, float):
            return x * (1 + EPS * rng.uniform(-1, 1))
        if isinstance(x, list):
            return [one(y) for y in x]
        return x

    return {k: one(x) for k, x in values.items()}


def forming_errors(
    method: Method, values: Mapping[str, Any], conds: list[Condition], samples: int = 2
) -> list[float]:
    """Estimated rounding error made while *forming* each float condition matrix.

    A condition like H/h - P/p or A_cl'P + P A_cl can be tiny while its terms are not
    (cancellation); the rounding error of forming it is then ~eps times the terms, far above
    eps times the result.  Estimated (deterministically seeded) as the largest entry change
    when every input number is perturbed by one rounding, over ``samples`` perturbations.
    """
    rng = np.random.default_rng(0)
    err = [0.0] * len(conds)
    with np.errstate(all="ignore"):
        for _ in range(samples):
            other = method.conditions(_perturbed(values, rng))
            for i, (a, b) in enumerate(zip(conds, other, strict=True)):
                d = np.abs(np.asarray(a.matrix, dtype=float) - np.asarray(b.matrix, dtype=float))
                if d.size and np.all(np.isfinite(d)):
                    err[i] = max(err[i], float(d.max()))
    return err


def _decide_float(c: Condition, forming: float = 0.0) -> ConditionResult:
    M = np.asarray(c.matrix, dtype=float)
    if not np.all(np.isfinite(M)):
        # float overflow while forming the condition: float cannot decide, the exact mode can
        return ConditionResult(c.name, c.equation, c.kind, c.strict, 0.0, 0.0, "inconclusive")
    lam, bound = float_min_eig(M)
    bound += 64.0 * M.shape[0] * forming
    if lam > bound:
        status = "pass"
    elif lam < -bound or (c.strict and lam <= 0 and lam < -bound):
        status = "fail"
    else:
        status = "inconclusive"
    return ConditionResult(c.name, c.equation, c.kind, c.strict, lam, bound, status)


def _decide_exact(c: Condition) -> ConditionResult:
    ok, piv = (exact_pd if c.strict else exact_psd)(c.matrix)
    try:
        value = float(piv)
    except OverflowError:  # a pivot beyond the float range: keep its sign
        value = sys.float_info.max if piv > 0 else -sys.float_info.max
    return ConditionResult(
        c.name, c.equation, c.kind, c.strict, value, 0.0, "proved" if ok else "violated"
    )


def check_conditions(
    conds: list[Condition], exact: bool, forming: list[float] | None = None
) -> list[ConditionResult]:
    """Decide each condition in float (``forming``: see :func:`forming_errors`) or exactly."""
    if exact:
        return [_decide_exact(c) for c in conds]
    return [_decide_float(c, f) for c, f in zip(conds, forming or [0.0] * len(conds), strict=True)]


def verify_certificate(
    cert: Mapping[str, Any], *, exact: bool = False, source: str = "<certificate>"
) -> Report:
    """Re-check a certificate (a parsed JSON mapping) without any solver.

    Parameters
    ----------
    cert : mapping
        The certificate, e.g. from :func:`lmisafe.certificate.read_certificate`.
    exact : bool
        Decide every condition in exact rational arithmetic (a proof) instead of float.
    source : str
        Name used in error messages (the file).

    Returns
    -------
    Report
        ``valid`` / ``return_code`` and the verdict on each condition.

    Raises
    ------
    InputError
        The certificate is malformed (exit 2).
    """
    method, _problem, values = certificate_values(cert, source, exact=exact)
    report = Report(method.name, "exact" if exact else "float", certified=method.certified)
    try:
        conds = method.conditions(values)
    except ZeroDivisionError:
        # only the barrier level p divides (h, s > 0 are checked on input): p = 0 is an
        # empty-interior barrier E(P, 0) = {0}, which cannot contain I = E(H, h), h > 0
        status = "violated" if exact else "fail"
        report.results = [ConditionResult("p > 0", "12", "scalar", True, 0.0, 0.0, status)]
        return report
    forming = None if exact else forming_errors(method, values, conds)
    report.results = check_conditions(conds, exact, forming)
    return report
