"""Parametric sweeps: one numeric field over a grid, or bisection for the feasibility boundary.

One process, one compiled problem.  Every point is the base problem (a raw YAML mapping, or a
:class:`~lmisafe.problem.Problem`) with one override applied by
:func:`~lmisafe.problem.apply_overrides` and validated by
:func:`~lmisafe.problem.problem_from_dict`, exactly as ``lmisafe design --set PATH=VALUE``
would, then solved by :func:`lmisafe.studies.pipeline.design_once` (the core solve policy and the
independent check: a ``feasible`` row always passed it).

Which program is solved at each point (``path``)
------------------------------------------------
The formulations hold the problem data that a sweep may change (h, H, sigma1 s, sigma1 S,
mu_0^2, a given K...) as cvxpy Parameters.  Whether the swept field is one of them is decided,
for the method at hand, by building the program at two values of the sweep (the first and
the farthest one) and comparing the two expression trees node by node (:func:`same_program`):
same atoms, same variables, the same Parameters in the same places and *equal constants*.

* ``parameter``: the trees are equal and the program is DPP (``is_dpp()``, plain and bounded
  variants): the value only reaches Parameters, so the program built once is re-solved with
  new Parameter values (cvxpy keeps its compilation).
* ``rebuild``: a constant differs (``design.margin``, an entry of a vertex A_i / B_i,
  ``design.y_max`` are constants of the program) or the program is not DPP: the program is
  built anew at every point.

Monotonicity (``implied`` rows)
-------------------------------
For the methods whose programs are the paper's (``theorem4``, ``theorem4-analysis``,
``corollary5``, formulation ``paper``), feasibility of the LMIs is monotone in some fields:
``initial.h``, ``design.margin`` (decreasing), ``safe.s``, ``saturation.u_max`` and
``saturation.u_max[j]`` (increasing).  Each method declares them with the equation that
proves each (``Method.monotone``: :data:`lmisafe.methods.containment.SET_MONOTONE` and
``U_MAX_MONOTONE``, (22)-(27)), read here by :func:`monotonicity`; they hold for the
Y-bounded variant of the solve policy too (the bound does not involve these fields).

So an ``infeasible`` verdict at one value implies it, with the same meaning, at
every harder value.  A grid is therefore solved from the easiest value to the hardest, and
once a value is *proved* infeasible the harder ones are reported ``infeasible`` with
``implied`` set (and ``implied_by`` the proving value) instead of being solved.  No other
field is treated as monotone (``design.sigma1`` is not: it relaxes (23) and tightens (25)).

Bisection (:func:`bisect`, on :func:`lmisafe.studies.bisection.find_boundary`, the one
bisection of lmisafe) assumes feasibility is monotone in the field over ``[lo, hi]``.  For a
field in the method's ``monotone``, end points that contradict the known direction are
reported as a contradiction (a verdict must be numerically wrong: exit 3); for another field
the direction is read off the end points.

References
----------
Lacerda & Silva, Theorem 4, eqs. (22)-(27); Corollary 5, (29); Remark 2 (sigma1 fixed).
"""

from __future__ import annotations

import csv
import io
import math
import re
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from lmisafe.errors import InputError
from lmisafe.methods import get_method
from lmisafe.methods.loading import problem_from_dict
from lmisafe.model.overrides import apply_overrides
from lmisafe.model.problem import Problem
from lmisafe.status import Status, worst
from lmisafe.studies.bisection import Stop, feasible_side, find_boundary

if TYPE_CHECKING:
    from lmisafe.methods.formulation import Formulation

__all__ = [
    "CSV_COLUMNS",
    "BisectResult",
    "SweepResult",
    "SweepRow",
    "Sweeper",
    "bisect",
    "monotonicity",
    "parse_bisect",
    "parse_values",
    "same_program",
    "sweep_grid",
]

#: Most points one grid may have (a typo in STEP should not start a million solves).
MAX_POINTS = 100_000


CSV_COLUMNS = (
    "value",
    "status",
    "solver_objective",
    "min_margin",
    "solve_ms",
    "implied",
    "implied_by",
    "wall_ms",
    "path",
    "solver",
    "attempts",
    "certificate",
    "message",
)


def monotonicity(param: str, problem: Problem) -> tuple[str | None, str]:
    """Known monotonicity of feasibility in ``param`` for ``problem``'s method.

    Returns
    -------
    (direction, reason)
        ``direction`` is ``"decreasing"`` (feasible below a threshold), ``"increasing"``
        (feasible above one) or ``None`` (nothing is assumed; ``reason`` says why).
    """
    return get_method(problem.method).monotone_in(param, problem.formulation)


# --------------------------------------------------------------------------- parsing


def _number(text: str, option: str, what: str) -> float:
    try:
        x = float(text.strip())
    except ValueError:
        raise InputError("", source=option, expected=what, found=repr(text)) from None
    if not math.isfinite(x):
        raise InputError("", source=option, expected=what, found=repr(text))
    return x


def parse_values(text: str) -> list[float]:
    """``START:STOP:STEP`` (STOP included within rounding) or ``v1,v2,...`` -> values.

    Grid values are ``START + k STEP`` rounded to 12 significant digits, so 0.05:0.95:0.01
    gives 0.69, not 0.6900000000000001.
    """
    text = text.strip()
    if ":" in text:
        parts = text.split(":")
        if len(parts) != 3:
            raise InputError("", source="--values", expected="START:STOP:STEP", found=repr(text))
        start, stop, step = (_number(p, "--values", "START:STOP:STEP numbers") for p in parts)
        if step == 0 or (stop - start) * step < 0:
            raise InputError(
                "",
                source="--values",
                expected="a STEP that is nonzero and goes from START towards STOP",
                found=repr(text),
            )
        count = math.floor((stop - start) / step + 1e-9) + 1
        if count > MAX_POINTS:
            raise InputError(
                "", source="--values", expected=f"at most {MAX_POINTS} points", found=str(count)
            )
        return [float(f"{start + k * step:.12g}") for k in range(count)]
    items = [t for t in text.split(",")]
    if not text or any(not t.strip() for t in items):
        raise InputError(
            "", source="--values", expected="START:STOP:STEP or v1,v2,...", found=repr(text)
        )
    if len(items) > MAX_POINTS:
        raise InputError(
            "", source="--values", expected=f"at most {MAX_POINTS} points", found=str(len(items))
        )
    return [_number(t, "--values", "numbers v1,v2,...") for t in items]


def parse_bisect(text: str, tol: float = 1e-4) -> tuple[float, float, float]:
    """``LO:HI`` (LO < HI) and a tolerance > 0 -> (lo, hi, tol)."""
    parts = text.strip().split(":")
    if len(parts) != 2:
        raise InputError("", source="--bisect", expected="LO:HI", found=repr(text))
    lo, hi = (_number(p, "--bisect", "LO:HI numbers") for p in parts)
    if not lo < hi:
        raise InputError("", source="--bisect", expected="LO < HI", found=repr(text))
    if not (math.isfinite(tol) and tol > 0):
        raise InputError("", source="--tol", expected="a tolerance > 0", found=repr(tol))
    return lo, hi, tol


# --------------------------------------------------------------------------- structure


def _equal_values(a: Any, b: Any) -> bool:
    import numpy as np
    import scipy.sparse as sp

    if sp.issparse(a) or sp.issparse(b):
        if not (sp.issparse(a) and sp.issparse(b)) or a.shape != b.shape:
            return False
        return bool((a != b).nnz == 0)
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return bool(np.shape(a) == np.shape(b) and np.array_equal(a, b))
    if isinstance(a, list | tuple) and isinstance(b, list | tuple):
        return len(a) == len(b) and all(_equal_values(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_equal_values(a[k], b[k]) for k in a)
    return bool(type(a) is type(b) and a == b)


def _same_tree(a: Any, b: Any, ids: dict[int, int]) -> str | None:
    """None when ``a`` and ``b`` are the same expression (or constraint) up to Parameter
    values, else a description of the first difference."""
    import cvxpy as cp
    from cvxpy.constraints.constraint import Constraint
    from cvxpy.expressions.constants.constant import Constant

    stack = [(a, b)]
    while stack:
        x, y = stack.pop()
        if type(x) is not type(y):
            return f"{type(x).__name__} vs {type(y).__name__}"
        if getattr(x, "shape", None) != getattr(y, "shape", None):
            return f"shape {x.shape} vs {y.shape}"
        if isinstance(x, cp.Variable | cp.Parameter):
            if ids.setdefault(x.id, y.id) != y.id:
                return f"leaf {x.name()} used inconsistently"
            if x.name() != y.name() or not _equal_values(x.attributes, y.attributes):
                return f"leaf {x.name()} vs {y.name()}"
            continue
        if isinstance(x, Constant):
            if not _equal_values(x.value, y.value):
                return f"a constant of shape {x.shape} differs"
            continue
        if not isinstance(x, Constraint) and not _equal_values(x.get_data(), y.get_data()):
            return f"{type(x).__name__} data differ"
        if len(x.args) != len(y.args):
            return f"{type(x).__name__} arity differs"
        stack.extend(zip(x.args, y.args, strict=True))
    return None


def same_program(fa: Formulation, fb: Formulation) -> str | None:
    """Whether two formulations are the same program up to their Parameters' values.

    Compares, node by node, the objective, the constraints and the bounded-variant
    constraints: atom types and their data, variables and Parameters (consistently matched
    by name, shape and attributes), and the values of all constants.  If they agree, the
    program built for one problem, loaded with the other's data by ``set_data``, *is* the
    other's program.

    Returns
    -------
    None if they are the same, else a description of the first difference.
    """
    if fa.method != fb.method:
        return f"method {fa.method} vs {fb.method}"
    if list(fa.lmis) != list(fb.lmis) or list(fa.params) != list(fb.params):
        return "different named conditions or Parameters"
    if len(fa.constraints) != len(fb.constraints) or len(fa.bounded_constraints) != len(
        fb.bounded_constraints
    ):
        return "a different number of constraints"
    if type(fa.objective) is not type(fb.objective):
        return "objective sense differs"
    ids: dict[int, int] = {}
    pairs = [(fa.objective.args[0], fb.objective.args[0])]
    pairs += list(zip(fa.constraints, fb.constraints, strict=True))
    pairs += list(zip(fa.bounded_constraints, fb.bounded_constraints, strict=True))
    for x, y in pairs:
        diff = _same_tree(x, y, ids)
        if diff is not None:
            return diff
    return None


# --------------------------------------------------------------------------- results


@dataclass
class SweepRow:
    """One point of a sweep.

    Attributes
    ----------
    value : float
        The swept field's value.
    status : str
        ``feasible`` (a certificate that passed the independent check), ``infeasible`` or
        ``failed`` (numerical failure after the fallback).
    implied : bool
        Infeasible by monotonicity from ``implied_by`` (proved infeasible), not solved.
    objective : float or None
        The solver's objective value of a feasible point, in the program's balanced
        coordinates (:mod:`lmisafe.methods.scaling`): trace W~ = trace(W S) / s for
        max-trace (trace W when S/s = I).  Written as ``solver_objective`` (CSV, JSON):
        not ``lmisafe study``'s ``objective_value``, the size of the certified set in the
        user's coordinates (:func:`lmisafe.studies.study.objective_value`), which is
        comparable across methods; this one is comparable only along one sweep.
    min_margin : float or None
        Smallest margin of the independent check (P-coordinates) of a feasible point.
    solve_ms : float or None
        The solvers' own time (``solver_stats.solve_time``), summed over the attempts.
    wall_ms : float or None
        Wall time of the point: data or rebuild, solve policy, certificate and check.
    path : str
        ``parameter`` (re-solve of the program built once), ``rebuild`` or ``implied``.
    solver : str
        The attempt that decided (``clarabel``, ``clarabel+ybound``, ``scs``).
    """

    value: float
    status: str
    implied: bool = False
    implied_by: float | None = None
    objective: float | None = None
    min_margin: float | None = None
    solve_ms: float | None = None
    wall_ms: float | None = None
    path: str = ""
    solver: str = ""
    attempts: int = 0
    certificate_file: str | None = None
    message: str = ""
    certificate: dict[str, Any] | None = field(default=None, repr=False, compare=False)

    def to_dict(self) -> dict[str, Any]:
        return {
            "value": self.value,
            "status": self.status,
            "solver_objective": self.objective,
            "min_margin": self.min_margin,
            "solve_ms": _ms(self.solve_ms),
            "implied": self.implied,
            "implied_by": self.implied_by,
            "wall_ms": _ms(self.wall_ms),
            "path": self.path,
            "solver": self.solver,
            "attempts": self.attempts,
            "certificate": self.certificate_file,
            "message": self.message,
        }


def _ms(x: float | None) -> float | None:
    """Milliseconds to the microsecond (the clocks are not finer)."""
    return None if x is None else round(x, 3)


def _return_code(rows: Sequence[SweepRow]) -> int:
    return worst([Status(r.status).exit_code for r in rows])


@dataclass
class SweepResult:
    """A grid sweep: rows in the order of the values given."""

    param: str
    path: str
    path_reason: str
    monotone: str | None
    monotone_reason: str
    rows: list[SweepRow] = field(default_factory=list)
    contradictions: list[str] = field(default_factory=list)

    @property
    def return_code(self) -> int:
        """0 when it ran (whatever the verdicts), 3 if any point failed numerically or the
        verdicts contradict a known monotonicity (a verdict is then numerically wrong)."""
        return 3 if self.contradictions else _return_code(self.rows)

    @property
    def boundary(self) -> tuple[float | None, float | None]:
        """For a monotone field: (last feasible, first infeasible) in the easy-to-hard
        order (``None`` when absent)."""
        if self.monotone is None:
            return None, None
        sign = 1.0 if self.monotone == "decreasing" else -1.0
        feas = [r.value for r in self.rows if r.status == "feasible"]
        inf = [r.value for r in self.rows if r.status == "infeasible"]
        last = max(feas, key=lambda v: sign * v) if feas else None
        first = min(inf, key=lambda v: sign * v) if inf else None
        return last, first

    def to_dict(self) -> dict[str, Any]:
        return {
            "param": self.param,
            "path": self.path,
            "path_reason": self.path_reason,
            "monotone": self.monotone,
            "monotone_reason": self.monotone_reason,
            "contradictions": list(self.contradictions),
            "counts": {
                s: sum(r.status == s for r in self.rows)
                for s in ("feasible", "infeasible", "undecided", "failed")
            }
            | {"implied": sum(r.implied for r in self.rows)},
            "rows": [r.to_dict() for r in self.rows],
        }

    def to_csv(self) -> str:
        return rows_to_csv(self.rows)


@dataclass
class BisectResult:
    """Bisection for the feasibility boundary of one field.

    ``lower < upper`` bracket the boundary.  For a field feasible below it
    (``feasible_side == "below"``, e.g. ``initial.h``) ``lower`` is the largest value found
    feasible (and verified) and ``upper`` the smallest found infeasible; for one feasible
    above it (``safe.s``, ``saturation.u_max``) the other way round.  ``feasible`` and
    ``infeasible`` name the two ends whichever way.  Either may be ``None`` when the range
    does not contain the boundary.
    """

    param: str
    lo: float
    hi: float
    tol: float
    path: str
    path_reason: str
    monotone: str | None
    feasible_side: str | None = None
    feasible: float | None = None
    infeasible: float | None = None
    contradiction: str | None = None
    message: str = ""
    probes: list[SweepRow] = field(default_factory=list)

    @property
    def lower(self) -> float | None:
        if self.feasible_side == "above":
            return self.infeasible
        return self.feasible

    @property
    def upper(self) -> float | None:
        if self.feasible_side == "above":
            return self.feasible
        return self.infeasible

    @property
    def trusted(self) -> bool:
        """Whether ``lower, upper`` is a trusted bracket: one end verified feasible, the other
        proved infeasible (a checked Farkas or Hurwitz certificate), no contradiction."""
        if self.contradiction or self.feasible is None or self.infeasible is None:
            return False
        status = {r.value: Status(r.status) for r in self.probes}
        return (
            status.get(self.feasible) is Status.FEASIBLE
            and status.get(self.infeasible) is Status.INFEASIBLE
        )

    @property
    def return_code(self) -> int:
        """0 when it ran and, if a probe failed numerically (undecided), the bracket is still
        trusted (a result: its width and the undecided probe are in the message); 3 if a
        probe failed and no trusted bracket exists, or a verdict contradicted a known
        monotonicity (issue 26)."""
        if self.contradiction:
            return 3
        if _return_code(self.probes) and not self.trusted:
            return 3
        return 0

    def to_dict(self) -> dict[str, Any]:
        return {
            "param": self.param,
            "lower": self.lower,
            "upper": self.upper,
            "feasible": self.feasible,
            "infeasible": self.infeasible,
            "feasible_side": self.feasible_side,
            "tol": self.tol,
            "range": [self.lo, self.hi],
            "monotone": self.monotone,
            "contradiction": self.contradiction,
            "message": self.message,
            "trusted": self.trusted,
            "path": self.path,
            "path_reason": self.path_reason,
            "probes": [r.to_dict() for r in self.probes],
        }

    def to_csv(self) -> str:
        return rows_to_csv(self.probes)


def decimals(resolution: float) -> int:
    """The decimals that show a value to one digit below ``resolution`` (a bisection's
    tolerance, a grid's step): 1e-3 -> 4, 0.05 -> 3."""
    return max(0, math.ceil(-math.log10(resolution))) + 1 if resolution > 0 else 12


def rows_to_csv(rows: Sequence[SweepRow]) -> str:
    """Rows as CSV text (header :data:`CSV_COLUMNS`; empty cells for missing values)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_COLUMNS)
    for r in rows:
        d = r.to_dict()
        w.writerow(["" if d[c] is None else d[c] for c in CSV_COLUMNS])
    return buf.getvalue()


# --------------------------------------------------------------------------- the engine


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", text).strip("_") or "value"


class Sweeper:
    """Points of one field of one problem, solved in one process.

    Parameters
    ----------
    base : Problem or mapping
        The problem (a validated Problem, or the raw YAML mapping with ``--set`` overrides
        already applied).
    param : str
        Dotted path of the swept field, as for ``--set`` (``initial.h``,
        ``saturation.u_max[1]``).
    source : str, optional
        Name used in error messages (the file).
    certs_dir : path, optional
        Write each feasible point's certificate there (atomically).
    keep_certificates : bool
        Keep each feasible point's certificate in its row (``SweepRow.certificate``).
    """

    def __init__(
        self,
        base: Problem | Mapping[str, Any],
        param: str,
        *,
        source: str | None = None,
        certs_dir: str | Path | None = None,
        keep_certificates: bool = True,
    ) -> None:
        self.keep_certificates = keep_certificates
        if isinstance(base, Problem):
            self.base: dict[str, Any] = base.to_dict()
            self.source = source or base.source
        else:
            self.base = dict(base)
            self.source = source or "<problem>"
        self.param = param.strip()
        if not self.param:
            raise InputError("", source="--param", expected="a dotted field path", found="''")
        self.certs_dir = Path(certs_dir) if certs_dir is not None else None
        self.form: Formulation | None = None
        self.path = "parameter"
        self.path_reason = ""
        self.monotone: str | None = None
        self.monotone_reason = ""

    def problem(self, value: float) -> Problem:
        """The validated problem at ``value`` (InputError naming the field if invalid)."""
        data = apply_overrides(self.base, [f"{self.param}={value!r}"])
        return problem_from_dict(data, source=f"{self.source} ({self.param}={value!r})")

    def prepare(self, first: Problem, other: Problem | None) -> None:
        """Build the program at ``first`` and decide the path by comparing it with the one
        built at ``other`` (see the module docstring); set the monotonicity."""
        from lmisafe.studies.pipeline import build_formulation, scaling_of

        if self.param == "initial.h" and first.design.objective == "max-h":
            # each point would report the largest h, not a verdict at the swept h
            raise InputError(
                "",
                source=self.source,
                field="design.objective",
                expected="an objective that takes initial.h as given (feasibility, "
                "max-trace or max-logdet) to sweep initial.h: add --set "
                "design.objective=feasibility",
                found="max-h, which maximizes initial.h itself (lmisafe design gives the "
                "largest certified h)",
            )
        self.form = build_formulation(first)
        self.monotone, self.monotone_reason = monotonicity(self.param, first)
        if other is not None and other.method != first.method:
            self.monotone, self.monotone_reason = None, "the method changes along the sweep"
        dpp = all(
            self.form.cvx_problem(b).is_dpp()
            for b in ((False, True) if self.form.has_bounded_variant else (False,))
        )
        if not dpp:
            self.path, self.path_reason = "rebuild", "the program is not DPP"
            return
        if other is None:
            self.path, self.path_reason = "parameter", "one value: the program built once"
            return
        # in the coordinates of the program that will be re-solved (fixed for its lifetime)
        diff = same_program(self.form, build_formulation(other, scaling_of(self.form, first)))
        if diff is None:
            self.path = "parameter"
            self.path_reason = f"{self.param} enters the program only through Parameters (DPP)"
        else:
            self.path = "rebuild"
            self.path_reason = f"{self.param} changes the program's constants ({diff})"

    def harder(self, v: float, than: float) -> bool:
        """``v`` is at least as hard as ``than`` under the known monotonicity."""
        if self.monotone == "decreasing":
            return v >= than
        if self.monotone == "increasing":
            return v <= than
        return False

    def implied_row(self, value: float, by: float) -> SweepRow:
        return SweepRow(
            value,
            "infeasible",
            implied=True,
            implied_by=by,
            path="implied",
            message=f"implied by {self.param}={by!r} proved infeasible ({self.monotone_reason})",
        )

    def solve(self, value: float, problem: Problem | None = None) -> SweepRow:
        """Solve one point with the core policy and the independent check."""
        from lmisafe.studies.pipeline import build_formulation, design_once

        if self.form is None:
            raise RuntimeError("Sweeper.prepare() was not called")
        t0 = time.perf_counter()
        prob = problem if problem is not None else self.problem(value)
        form = self.form if self.path == "parameter" else build_formulation(prob)
        keep = self.certs_dir is not None
        if prob.disturbance is not None and prob.disturbance.scalar is None:
            # the disturbance's rho / lambda is searched (lmisafe.studies.disturbance): one
            # program's "infeasible" at one scalar is no verdict
            from lmisafe.studies.design import design

            res = design(prob, formulation=form, solver_margins=keep)
        else:
            res = design_once(prob, formulation=form, solver_margins=keep)
        wall = (time.perf_counter() - t0) * 1e3
        times = [a.solve_time for a in res.attempts if a.solve_time is not None]
        last = res.attempts[-1] if res.attempts else None
        row = SweepRow(
            value,
            res.status,
            solve_ms=sum(times) * 1e3 if times else None,
            wall_ms=wall,
            path=self.path,
            solver=(last.solver + ("+ybound" if last.bounded else "")) if last else "",
            attempts=len(res.attempts),
            message=res.message,
        )
        if res.status == "feasible" and res.report is not None and res.certificate is not None:
            assert last is not None
            row.min_margin = res.report.min_margin
            obj = form.cvx_problem(last.bounded, last.solver).value
            row.objective = float(obj) if obj is not None else None
            if self.keep_certificates:
                row.certificate = res.certificate
            if self.certs_dir is not None:
                from lmisafe.checking.certificate import atomic_write_text, certificate_to_json

                target = self.certs_dir / f"{_slug(prob.name)}.{_slug(self.param)}={value!r}.json"
                atomic_write_text(target, certificate_to_json(res.certificate))
                row.certificate_file = str(target)
        return row


def _check_certs_dir(certs_dir: str | Path | None) -> None:
    if certs_dir is None:
        return
    d = Path(certs_dir)
    try:
        d.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise InputError(
            "", source=str(d), field="--certs", expected="a directory", found=str(e.strerror)
        ) from None


def sweep_grid(
    base: Problem | Mapping[str, Any],
    param: str,
    values: Sequence[float],
    *,
    source: str | None = None,
    implied: bool = True,
    certs_dir: str | Path | None = None,
    keep_certificates: bool = True,
    on_row: Callable[[SweepRow], None] | None = None,
) -> SweepResult:
    """Solve ``base`` at every value of ``param``.

    Every point is validated before anything is solved (a bad value is an InputError).
    With ``implied`` and a field in the method's ``monotone``, values are solved from the
    easiest to the hardest and those harder than a value proved infeasible are reported
    ``infeasible`` with ``implied`` set, without solving.

    Returns
    -------
    SweepResult
        Rows in the order of ``values``; ``return_code`` 0, or 3 if a point failed.
    """
    if not values:
        raise InputError("", source="--values", expected="at least one value", found="none")
    sw = Sweeper(
        base, param, source=source, certs_dir=certs_dir, keep_certificates=keep_certificates
    )
    problems = [sw.problem(float(v)) for v in values]
    _check_certs_dir(certs_dir)
    order = list(range(len(values)))
    direction, _ = monotonicity(sw.param, problems[0])
    if implied and direction is not None:
        order.sort(key=lambda i: values[i] if direction == "decreasing" else -values[i])
    far = max(order, key=lambda i: abs(values[i] - values[order[0]]))
    probe = problems[far] if values[far] != values[order[0]] else None
    sw.prepare(problems[order[0]], probe)
    rows: list[SweepRow | None] = [None] * len(values)
    proved: list[float] = []
    for i in order:
        v = float(values[i])
        by = next((p for p in proved if sw.harder(v, p)), None) if implied else None
        if by is not None:
            row = sw.implied_row(v, by)
        else:
            row = sw.solve(v, problems[i])
            if row.status == "infeasible":
                proved.append(v)
        rows[i] = row
        if on_row is not None:
            on_row(row)
    result = SweepResult(
        sw.param,
        sw.path,
        sw.path_reason,
        sw.monotone,
        sw.monotone_reason,
        [r for r in rows if r is not None],
    )
    # solved verdicts must respect a known monotonicity (only possible with implied=False)
    for r in result.rows:
        if r.status != "feasible":
            continue
        by = next((p for p in proved if p != r.value and sw.harder(r.value, p)), None)
        if by is not None:
            result.contradictions.append(
                f"feasible at {r.value!r} but proved infeasible at the easier {by!r} "
                f"({sw.monotone_reason})"
            )
    return result


def bisect(
    base: Problem | Mapping[str, Any],
    param: str,
    lo: float,
    hi: float,
    tol: float = 1e-4,
    *,
    source: str | None = None,
    certs_dir: str | Path | None = None,
    keep_certificates: bool = True,
    on_probe: Callable[[SweepRow], None] | None = None,
    max_probes: int = 200,
) -> BisectResult:
    """Bisection for the feasibility boundary of ``param`` in ``[lo, hi]``.

    Assumes feasibility is monotone in ``param`` on the range.  Probes both ends, then
    halves the bracket until it is at most ``tol`` wide
    (:func:`lmisafe.studies.bisection.find_boundary`).  A field in the method's ``monotone``
    whose ends contradict its known direction is reported (``contradiction``, return code 3);
    for other fields the direction is taken from the ends.  A probe that fails numerically
    stops the search (return code 3) with the bracket found so far.

    Parameters
    ----------
    base, param, source, certs_dir, keep_certificates
        As for :class:`Sweeper`.
    lo, hi, tol : float
        The range (``lo < hi``) and the absolute tolerance (> 0) on the bracket's width.
    on_probe : callable, optional
        Called with each probe's row as it is solved.
    max_probes : int
        The most probes inside the range (the two end probes not counted).

    Returns
    -------
    BisectResult
        ``lower``/``upper`` bracket the boundary (see :class:`BisectResult`).
    """
    lo, hi, tol = parse_bisect(f"{lo!r}:{hi!r}", tol)
    sw = Sweeper(
        base, param, source=source, certs_dir=certs_dir, keep_certificates=keep_certificates
    )
    p_lo, p_hi = sw.problem(lo), sw.problem(hi)
    _check_certs_dir(certs_dir)
    sw.prepare(p_lo, p_hi)
    out = BisectResult(param, lo, hi, tol, sw.path, sw.path_reason, sw.monotone)
    ends = {lo: p_lo, hi: p_hi}  # validated above

    def probe(v: float) -> str:
        row = sw.solve(v, ends.get(v))
        out.probes.append(row)
        if on_probe is not None:
            on_probe(row)
        return row.status

    found = find_boundary(
        probe,
        lo,
        hi,
        side=feasible_side(sw.monotone),
        side_reason=f"feasibility is {sw.monotone} in {param} ({sw.monotone_reason})",
        abs_tol=tol,
        failures="stop",
        max_probes=max_probes,
        snap=lambda v: round(v, decimals(tol)),
    )
    if found.stop is Stop.FAILED and found.infeasible is None:
        out.message = "a probe at an end of the range failed numerically; no bracket"
        return out
    out.feasible, out.infeasible = found.feasible, found.infeasible
    if found.stop is Stop.NO_BOUNDARY:
        out.feasible_side = found.side or "below"
        out.message = (
            f"{out.probes[0].status} at both ends: the boundary is not in [{lo!r}, {hi!r}]"
        )
        return out
    out.feasible_side = found.side
    if found.contradiction is not None:
        out.contradiction = out.message = found.contradiction
        return out
    if found.stop is Stop.FAILED:
        at, status = found.probes[-1]
        if out.trusted:
            assert out.feasible is not None and out.infeasible is not None
            out.message = (
                f"feasible (verified) at {out.feasible!r}, proved infeasible at "
                f"{out.infeasible!r}: the boundary of {param} is within "
                f"{abs(out.feasible - out.infeasible):.3g} (a trusted bracket, wider than the "
                f"tolerance {tol:g}: the probe at {at!r} was {status}, nothing trusted either "
                "way, and the bisection stopped there)"
            )
        else:
            out.message = (
                f"probe at {at!r} was {status} (nothing trusted either way); stopped with a "
                "bracket that is not proved on both sides"
            )
        return out
    feas, infeas = found.feasible, found.infeasible
    assert feas is not None and infeas is not None
    out.message = (
        f"feasible (verified) at {feas!r}, infeasible at {infeas!r}: the boundary of "
        f"{param} is within {abs(feas - infeas):.3g}"
    )
    return out
