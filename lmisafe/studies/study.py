"""Studies: many problems x a grid of overrides x methods, one task per (problem, point, method).

This module is the pure task logic of ``lmisafe study`` (no scheduler, no files written):

* :func:`read_study` / :func:`study_from_dict` validate a study file (every error names the
  file and the field: exit 2) into a :class:`Study`, whose :attr:`Study.tasks` are planned and
  validated before anything is solved (every (problem, point, variant) is loaded as
  ``lmisafe design --set ...`` would load it);
* a :class:`Task` is keyed by a content hash of (the problem's data, the point's overrides,
  the variant's method / formulation / objective, what is recorded, the lmisafe version):
  :func:`task_key`; ``--resume`` skips the keys already in the results;
* :func:`run_task` runs one task through :func:`lmisafe.studies.design.design` (the solve
  policy and the independent check: ``feasible`` means a certificate that passed
  :func:`~lmisafe.checking.verify.verify_certificate`; ``infeasible`` needs a checked Farkas
  certificate, else ``undecided``) and returns one row (a flat mapping) and the certificates
  to write.  Whatever it raises becomes a ``failed`` row with the message.

Compiled programs are kept between tasks of the same (problem, variant, grid fields) in one
process (:class:`Programs`): the first task builds the program; a later task whose point
differs in fields not yet known to enter only through cvxpy Parameters builds its own and
compares the two node by node (:func:`lmisafe.studies.sweep.same_program`, the test
``lmisafe sweep`` uses); equal programs mean those fields are Parameters and the compiled
program is re-solved from then on (``path = parameter``), else every later task of the group
builds its own (``rebuild``).  Searched designs (paper formulation with ``max-h`` or
``sigma1: auto``) run their own searches (``search``).

The Dask driver is :mod:`lmisafe.studies.distributed`; the results table and the summary are
:mod:`lmisafe.studies.results` and :mod:`lmisafe.studies.summary`.

Study file (YAML)::

    name: conservatism                 # optional
    problems:                          # files or globs (relative to the study file), generators
      - ../example1.yaml
      - {file: "../example*.yaml"}
      - {generate: {n_x: "2:8:1", n_u: 1, N: 2, count: 10, seed: 0, h: 0.001, u_max: 10}}
    set: ["solver.name=clarabel"]      # overrides applied to every problem (optional)
    grid:                              # optional; every combination is a point
      initial.h: "0.1:0.7:0.1"         # START:STOP:STEP (STOP included) or a list
      saturation.u_max[0]: [0.5, 1.0]
    methods:                           # optional; the variants compared (default: the file's)
      - {label: paper, method: ..., formulation: paper, objective: max-trace}
      - NAME                           # a method name alone
    objective: max-trace               # the variants' default objective (optional)
    record: {largest_h: true}          # also the largest certified h (max-h), optional
"""

from __future__ import annotations

import glob
import hashlib
import itertools
import json
import math
import os
import time
from collections import OrderedDict
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from lmisafe import __version__
from lmisafe.errors import InputError, describe
from lmisafe.model.loading import _Checker, read_problem_dict
from lmisafe.model.overrides import apply_overrides
from lmisafe.model.problem import FORMULATIONS, OBJECTIVES
from lmisafe.status import Status

if TYPE_CHECKING:
    from lmisafe.methods.formulation import Formulation
    from lmisafe.model.problem import Problem

__all__ = [
    "RECORDED",
    "Programs",
    "Study",
    "Task",
    "TaskOutput",
    "Variant",
    "failed_row",
    "objective_value",
    "read_study",
    "run_task",
    "study_from_dict",
    "task_key",
]

#: The study file's keys.
STUDY_KEYS = ("name", "description", "problems", "set", "grid", "methods", "objective", "record")
#: Keys of a ``generate:`` entry (the arguments of :func:`lmisafe.studies.generate.rand_problem`).
GENERATE_KEYS = ("n_x", "n_u", "N", "count", "seed", "h", "u_max", "saturation")
#: The most tasks one study plans (a typo in a grid should not plan a billion solves).
MAX_TASKS = 1_000_000
#: What ``record:`` may switch on (status, objective, margin, times and solver always are).
RECORDED = ("largest_h",)


# --------------------------------------------------------------------------- the study


@dataclass(frozen=True)
class Variant:
    """One method / formulation / objective to compare (``None``: the problem's own)."""

    label: str
    method: str | None = None
    formulation: str | None = None
    objective: str | None = None

    def overrides(self) -> list[str]:
        """The ``--set`` overrides that select it."""
        out = []
        for name in ("method", "formulation", "objective"):
            value = getattr(self, name)
            if value is not None:
                out.append(f"design.{name}={value}")
        return out


@dataclass(frozen=True)
class Task:
    """One (problem, point, variant): what a worker solves.

    ``data`` is the problem's raw mapping with the study's ``set`` applied; ``point`` the
    grid overrides as (field, value) pairs in the grid's order.
    """

    key: str
    index: int
    problem: str
    source: str
    data: dict[str, Any]
    point: tuple[tuple[str, float], ...]
    variant: Variant
    largest_h: bool = False

    def overrides(self) -> list[str]:
        return [f"{f}={v!r}" for f, v in self.point] + self.variant.overrides()

    def load(self, extra: Sequence[str] = ()) -> Problem:
        """The validated problem of this task (InputError naming the point if invalid)."""
        from lmisafe.methods.loading import problem_from_dict

        data = apply_overrides(self.data, [*self.overrides(), *extra])
        where = ", ".join([f"{f}={v!r}" for f, v in self.point] + [self.variant.label])
        return problem_from_dict(data, source=f"{self.source} ({where})")

    @property
    def group(self) -> str:
        """Tasks that may share one compiled program: same problem, variant and grid fields."""
        names = tuple(f for f, _ in self.point)
        return _digest([self.data, names, self.variant.overrides(), self.largest_h])


@dataclass
class Study:
    """A validated study file (:func:`study_from_dict`)."""

    name: str
    source: str
    problems: list[tuple[str, str, dict[str, Any]]]  # (label, source, raw mapping)
    grid: dict[str, list[float]]
    variants: list[Variant]
    largest_h: bool = False
    tasks: list[Task] = field(default_factory=list)

    @property
    def fields(self) -> list[str]:
        """The overridden fields (the results table's grid columns)."""
        return list(self.grid)


def _digest(obj: Any) -> str:
    text = json.dumps(obj, sort_keys=True, separators=(",", ":"), default=repr)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:20]


def task_key(
    data: Mapping[str, Any],
    point: Sequence[tuple[str, float]],
    variant: Variant,
    largest_h: bool,
    version: str = __version__,
) -> str:
    """Content hash of (problem data, overrides, method / formulation / objective, what is
    recorded, lmisafe version): the same task in another study or run has the same key; a
    changed problem file or another lmisafe version gives a new one.  The variant's label and
    the problem's position in the file are not part of it."""
    return _digest(
        {
            "problem": data,
            "point": [[f, float(v)] for f, v in point],
            "variant": [variant.method, variant.formulation, variant.objective],
            "record": {"largest_h": bool(largest_h)},
            "lmisafe": version,
        }
    )


def read_study(path: str | os.PathLike[str]) -> Study:
    """Read and validate a study file (the problem files' limits and duplicate-key check)."""
    data = read_problem_dict(path)
    return study_from_dict(data, source=str(path), base=Path(path).resolve().parent)


def _values(c: _Checker, value: Any, fld: str) -> list[float]:
    """A grid axis: ``START:STOP:STEP``, a list of numbers, or one number."""
    from lmisafe.studies.sweep import parse_values

    if isinstance(value, str):
        try:
            return parse_values(value)
        except InputError as e:
            raise c.fail(fld, e.expected or "START:STOP:STEP", e.found or repr(value)) from None
    if isinstance(value, list):
        if not value:
            raise c.fail(fld, "a non-empty list of numbers", "an empty list")
        return [c.number(x, f"{fld}[{i}]") for i, x in enumerate(value)]
    return [c.number(value, fld)]


def _ints(c: _Checker, value: Any, fld: str, lo: int, hi: int) -> list[int]:
    vals = _values(c, value, fld)
    out = []
    for x in vals:
        if not (x == int(x) and lo <= x <= hi):
            raise c.fail(fld, f"integers from {lo} to {hi}", repr(x))
        out.append(int(x))
    return out


def _generated(c: _Checker, spec: Any, fld: str) -> list[tuple[str, str, dict[str, Any]]]:
    """The problems of a ``generate:`` entry: every (n_x, n_u, N) x ``count`` seeds."""
    from lmisafe.model.problem import LIMITS
    from lmisafe.studies.generate import rand_problem

    spec = c.mapping(spec, fld, GENERATE_KEYS)
    for req in ("n_x", "n_u", "N"):
        if req not in spec:
            raise c.fail(f"{fld}.{req}", "an integer, a list or START:STOP:STEP", "nothing")
    nx = _ints(c, spec["n_x"], f"{fld}.n_x", 1, LIMITS["states"])
    nu = _ints(c, spec["n_u"], f"{fld}.n_u", 1, LIMITS["inputs"])
    nv = _ints(c, spec["N"], f"{fld}.N", 1, LIMITS["vertices"])
    count, seed = (
        _ints(c, spec.get(name, d), f"{fld}.{name}", lo, hi)
        for name, d, lo, hi in (("count", 1, 1, MAX_TASKS), ("seed", 0, 0, 2**63 - 1))
    )
    for name, v in (("count", count), ("seed", seed)):
        if len(v) != 1:
            raise c.fail(f"{fld}.{name}", "one integer", f"{len(v)} values")
    h = c.number(spec.get("h", 1e-3), f"{fld}.h", positive=True)
    u_max = c.number(spec.get("u_max", 10.0), f"{fld}.u_max", positive=True)
    sat = c.boolean(spec.get("saturation", True), f"{fld}.saturation")
    if len(nx) * len(nu) * len(nv) * count[0] > MAX_TASKS:
        raise c.fail(fld, f"at most {MAX_TASKS} problems", "more")
    out = []
    for n, m, N in itertools.product(nx, nu, nv):
        for k in range(count[0]):
            s = seed[0] + k
            d = rand_problem(n, N, m, seed=s, saturation=sat, h=h, u_max=u_max)
            d["name"] = f"{d['name']}-s{s}"
            out.append((d["name"], f"{c.source}: {fld} (seed {s})", d))
    return out


def _files(c: _Checker, pattern: Any, fld: str, base: Path) -> list[tuple[str, str, dict]]:
    if not isinstance(pattern, str) or not pattern.strip():
        raise c.fail(fld, "a file path or glob", describe(pattern))
    full = pattern if os.path.isabs(pattern) else str(base / pattern)
    paths = sorted(glob.glob(full)) if glob.has_magic(full) else [full]
    if not paths:
        raise c.fail(fld, "a glob that matches problem files", f"no match for {pattern!r}")
    out = []
    for p in paths:
        try:
            d = read_problem_dict(p)
        except InputError as e:
            raise c.fail(fld, "a readable problem file", str(e)) from None
        out.append((str(d.get("name") or Path(p).stem), p, d))
    return out


def _variants(c: _Checker, value: Any, objective: str | None) -> list[Variant]:
    from lmisafe.methods import get_method

    if value is None:
        return [Variant(label=objective or "default", objective=objective)]
    if not isinstance(value, list) or not value:
        raise c.fail("methods", "a non-empty list of method names or mappings", describe(value))
    out: list[Variant] = []
    for i, item in enumerate(value):
        fld = f"methods[{i}]"
        if isinstance(item, str):
            item = {"method": item}
        item = c.mapping(item, fld, ("label", "method", "formulation", "objective"))
        method = item.get("method")
        if method is not None:
            if not isinstance(method, str):
                raise c.fail(f"{fld}.method", "a method name", describe(method))
            get_method(method, c.source, field=f"{fld}.method")
        form = item.get("formulation")
        if form is not None:
            form = c.choice(form, f"{fld}.formulation", FORMULATIONS)
        obj = item.get("objective", objective)
        if obj is not None:
            obj = c.choice(obj, f"{fld}.objective", OBJECTIVES)
        label = item.get("label")
        if label is None:
            label = "/".join(str(x) for x in (method, form, obj) if x is not None) or "default"
        if not isinstance(label, str) or not label.strip():
            raise c.fail(f"{fld}.label", "a non-empty string", describe(label))
        v = Variant(label, method, form, obj)
        for j, w in enumerate(out):
            if w.label == v.label:
                raise c.fail(f"{fld}.label", f"a label other than methods[{j}]'s", repr(label))
            if w.overrides() == v.overrides():
                raise c.fail(fld, f"a variant other than methods[{j}]", "the same one")
        out.append(v)
    return out


def study_from_dict(
    data: Mapping[str, Any], source: str = "<study>", base: Path | None = None
) -> Study:
    """Validate a study mapping and plan its tasks (every task's problem is loaded, so a bad
    field, path, value or method is an InputError before anything is solved)."""
    c = _Checker(source)
    data = c.mapping(data, "", STUDY_KEYS)
    base = base if base is not None else Path(".")
    name = data.get("name", Path(source).stem)
    if not isinstance(name, str):
        raise c.fail("name", "a string", describe(name))
    sets = data.get("set") or []
    if not isinstance(sets, list) or not all(isinstance(s, str) for s in sets):
        raise c.fail("set", "a list of PATH=VALUE strings", describe(sets))
    raw = data.get("problems")
    if not isinstance(raw, list) or not raw:
        raise c.fail("problems", "a non-empty list of files, globs or generators", describe(raw))
    problems: list[tuple[str, str, dict[str, Any]]] = []
    for i, item in enumerate(raw):
        fld = f"problems[{i}]"
        if isinstance(item, dict) and "generate" in item:
            c.mapping(item, fld, ("generate",))
            problems += _generated(c, item["generate"], f"{fld}.generate")
        elif isinstance(item, dict):
            c.mapping(item, fld, ("file", "generate"))
            problems += _files(c, item.get("file"), f"{fld}.file", base)
        else:
            problems += _files(c, item, fld, base)
    grid_raw = data.get("grid") or {}
    if not isinstance(grid_raw, dict):
        raise c.fail("grid", "a mapping of field -> values", describe(grid_raw))
    grid = {str(f): _values(c, v, f"grid.{f}") for f, v in grid_raw.items()}
    objective = data.get("objective")
    if objective is not None:
        objective = c.choice(objective, "objective", OBJECTIVES)
    variants = _variants(c, data.get("methods"), objective)
    record = c.mapping(data.get("record") or {}, "record", RECORDED)
    largest_h = c.boolean(record.get("largest_h", False), "record.largest_h")
    size = len(problems) * len(variants) * math.prod(len(v) for v in grid.values())
    if size > MAX_TASKS:
        raise c.fail("(top level)", f"at most {MAX_TASKS} tasks", f"{size} tasks")
    study = Study(name, source, [], grid, variants, largest_h)
    labels: dict[str, int] = {}
    seen: dict[str, str] = {}
    for label, src, d in problems:
        try:
            d = apply_overrides(d, sets)
        except InputError as e:
            raise c.fail("set", "overrides valid for every problem", f"{src}: {e}") from None
        k = labels[label] = labels.get(label, 0) + 1
        unique = label if k == 1 else f"{label}#{k}"
        content = _digest(d)
        if content in seen:
            raise c.fail("problems", "each problem once", f"{src} repeats {seen[content]}")
        seen[content] = src
        study.problems.append((unique, src, d))
    points = list(itertools.product(*[[(f, v) for v in vals] for f, vals in grid.items()]))
    for (label, src, d), point, variant in itertools.product(study.problems, points, variants):
        key = task_key(d, point, variant, largest_h)
        task = Task(key, len(study.tasks), label, src, d, tuple(point), variant, largest_h)
        try:  # every task loads: an InputError names the study, the task and the field
            task.load()
            if largest_h:
                task.load(["design.objective=max-h"])
        except InputError as e:
            where = ", ".join([f"{f}={v!r}" for f, v in point] + [f"variant {variant.label}"])
            fld = f"problem {label} ({where}): {e.field or '(top level)'}"
            if e.expected is not None:
                raise c.fail(fld, e.expected, e.found or "") from None
            raise InputError(e.detail, source=source, field=fld) from None
        study.tasks.append(task)
    return study


# --------------------------------------------------------------------------- one task


#: The columns of every row, in order (the grid's fields follow ``source``).
COLUMNS = (
    "key",
    "index",
    "problem",
    "source",
    "variant",
    "method",
    "formulation",
    "objective",
    "n_x",
    "n_u",
    "N",
    "status",
    "objective_value",
    "largest_h",
    "largest_h_status",
    "min_margin",
    "solve_ms",
    "wall_ms",
    "started",
    "solver",
    "attempts",
    "path",
    "certificate",
    "infeasibility",
    "message",
    "worker",
)


def objective_value(cert: Mapping[str, Any], objective: str) -> float:
    """The size of the certified barrier set, comparable across methods and formulations
    (larger is better): trace (P/p)^-1 for ``max-trace`` and ``feasibility``, vol(B)/vol(S)
    for ``max-logdet``, the certified h for ``max-h``
    (:meth:`~lmisafe.checking.certificate.Certificate.barrier_measures`)."""
    from lmisafe.checking.certificate import Certificate

    m = Certificate.of(cert, "study").barrier_measures()
    if objective == "max-h":
        return m["h"]
    if objective == "max-logdet":
        return m["volume_ratio"]
    return m["trace_B"]


@dataclass
class TaskOutput:
    """A task's row and the documents to write (name -> certificate)."""

    row: dict[str, Any]
    documents: dict[str, dict[str, Any]] = field(default_factory=dict)


def _base_row(task: Task) -> dict[str, Any]:
    row: dict[str, Any] = dict.fromkeys(COLUMNS)
    row.update(
        key=task.key,
        index=task.index,
        problem=task.problem,
        source=task.source,
        variant=task.variant.label,
        method=task.variant.method,
        formulation=task.variant.formulation,
        objective=task.variant.objective,
        worker=os.getpid(),
    )
    row.update({f: v for f, v in task.point})
    return row


def failed_row(task: Task, message: str) -> dict[str, Any]:
    """The row of a task that raised or whose worker died too often: ``failed``."""
    row = _base_row(task)
    row.update(status=str(Status.FAILED), message=message[:2000])
    return row


@dataclass
class _Program:
    form: Formulation
    problem: Problem
    point: dict[str, float]
    verified: set[str] = field(default_factory=set)
    rebuild: bool = False


class Programs:
    """Compiled formulations kept between tasks of one group in this process (module
    docstring); at most ``size`` groups, least recently used dropped."""

    def __init__(self, size: int = 8) -> None:
        self.size = size
        self._entries: OrderedDict[str, _Program] = OrderedDict()

    def formulation(self, task: Task, problem: Problem) -> tuple[Formulation, str]:
        """The formulation to solve ``problem`` with and the path (``built``, ``parameter``,
        ``rebuild``)."""
        from lmisafe.studies.pipeline import build_formulation, scaling_of
        from lmisafe.studies.sweep import same_program

        point = dict(task.point)
        entry = self._entries.get(task.group)
        if entry is None:
            form = build_formulation(problem)
            variants = (False, True) if form.has_bounded_variant else (False,)
            entry = _Program(form, problem, point)
            entry.rebuild = not all(form.cvx_problem(b).is_dpp() for b in variants)
            self._entries[task.group] = entry
            while len(self._entries) > self.size:
                self._entries.popitem(last=False)
            return form, "built"
        self._entries.move_to_end(task.group)
        if entry.rebuild:
            return build_formulation(problem), "rebuild"
        changed = {f for f, v in point.items() if entry.point.get(f) != v}
        if changed <= entry.verified:
            return entry.form, "parameter"
        other = build_formulation(problem, scaling_of(entry.form, entry.problem))
        if same_program(entry.form, other) is None:
            entry.verified |= changed
            return entry.form, "parameter"
        entry.rebuild = True
        return build_formulation(problem), "rebuild"


#: The programs of this process (a Dask worker keeps them between tasks).
PROGRAMS = Programs()


def _attempts_summary(res: Any) -> tuple[float | None, str, int]:
    times = [a.solve_time for a in res.attempts if a.solve_time is not None]
    last = res.attempts[-1] if res.attempts else None
    solver = (last.solver + ("+ybound" if last.bounded else "")) if last else ""
    return (sum(times) * 1e3 if times else None), solver, len(res.attempts)


def run_task(task: Task, programs: Programs | None = None) -> TaskOutput:
    """Solve one task (module docstring); never raises for the task's own failures: a
    ``failed`` row carries the message."""
    try:
        return _run(task, PROGRAMS if programs is None else programs)
    except Exception as e:  # any failure of this task is its row, never a lost row
        return TaskOutput(failed_row(task, f"{type(e).__name__}: {e}"))


def _run(task: Task, programs: Programs) -> TaskOutput:
    from lmisafe.studies.design import design, searched

    t0 = time.perf_counter()
    row = _base_row(task)
    row["started"] = time.time()
    problem = task.load()
    row.update(
        method=problem.method,
        formulation=problem.formulation,
        objective=problem.design.objective,
        n_x=problem.n_x,
        n_u=problem.n_u,
        N=problem.N,
    )
    if searched(problem):
        res, path = design(problem), "search"
    else:
        form, path = programs.formulation(task, problem)
        res = design(problem, formulation=form)
    solve_ms, solver, attempts = _attempts_summary(res)
    out = TaskOutput(row)
    row.update(
        status=str(res.status),
        solve_ms=solve_ms,
        solver=solver,
        attempts=attempts,
        path=path,
        message=res.message[:2000],
    )
    if res.feasible and res.certificate is not None and res.report is not None:
        row["min_margin"] = res.report.min_margin
        row["objective_value"] = objective_value(res.certificate, problem.design.objective)
        row["certificate"] = f"certs/{task.key}.json"
        out.documents[row["certificate"]] = res.certificate
        if problem.design.objective == "max-h":
            row["largest_h"], row["largest_h_status"] = row["objective_value"], row["status"]
    if res.infeasibility is not None:
        row["infeasibility"] = f"certs/{task.key}.infeasibility.json"
        out.documents[row["infeasibility"]] = res.infeasibility
    if task.largest_h and problem.design.objective != "max-h":
        hres = design(task.load(["design.objective=max-h"]))
        row["largest_h_status"] = str(hres.status)
        if hres.feasible and hres.certificate is not None:
            row["largest_h"] = objective_value(hres.certificate, "max-h")
            name = f"certs/{task.key}.max-h.json"
            out.documents[name] = hres.certificate
    row["wall_ms"] = (time.perf_counter() - t0) * 1e3
    return out
