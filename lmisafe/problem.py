"""The problem: domain model, YAML loader, ``--set`` overrides and all input validation.

A problem file describes an uncertain polytopic continuous-time system (1)/(4) of the paper
(Lacerda & Silva) by its vertices (A_i, B_i), the initial set I = E(H, h) (10), the safe set
S = E(S, s) (11), the actuator limits mu_0(j), an optional given gain K (problem P1), and the
design and solver options.  :func:`load_problem` turns untrusted YAML into an immutable
:class:`Problem` with checked shapes, or raises :class:`~lmisafe.errors.InputError` naming the
file, the field, what was expected and what was found.

This module never imports cvxpy: it is on the start-up path of every command.
"""

from __future__ import annotations

import copy
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from .errors import InputError

__all__ = [
    "LIMITS",
    "DesignOptions",
    "Problem",
    "SolverOptions",
    "apply_overrides",
    "load_problem",
    "problem_from_dict",
    "read_problem_dict",
]

#: Documented limits on a problem file (checked before any numerical work).
LIMITS = {
    "file_bytes": 10 * 1024 * 1024,
    "states": 64,
    "inputs": 16,
    "vertices": 4096,
    "nesting": 32,
    "values": 1_000_000,
}

METHODS = ("theorem4", "corollary5", "theorem3", "theorem4-analysis")
OBJECTIVES = ("max-trace", "feasibility")
FORMULATIONS = ("paper",)
SOLVERS = ("clarabel", "scs")

# The allowed keys of each section: anything else is a typo and an error.
SCHEMA: dict[str, Any] = {
    "name": None,
    "description": None,
    "system": {"vertices": None, "A": None, "B": None, "parameters": None},
    "saturation": {"u_max": None},
    "initial": {"H": None, "h": None},
    "safe": {"S": None, "s": None},
    "controller": {"K": None},
    "design": {
        "method": None,
        "objective": None,
        "formulation": None,
        "sigma1": None,
        "margin": None,
        "input_bound": None,
        "y_max": None,
    },
    "solver": {"name": None, "fallback": None, "verbose": None},
}
VERTEX_KEYS = ("A", "B", "params")

#: libyaml's safe loader when PyYAML has it (the same safe constructor, ~100x faster on large
#: files: pure-Python PyYAML needs seconds per megabyte of numbers), else the pure-Python one.
SAFE_LOADER: Any = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


@dataclass(frozen=True)
class DesignOptions:
    """What to solve and how strictly.

    Attributes
    ----------
    method : str or None
        ``theorem4``, ``corollary5``, ``theorem3`` or ``theorem4-analysis``; ``None`` picks the
        default from the problem (see :attr:`Problem.method`).
    objective : str
        ``max-trace`` (OP2, eq. 28) or ``feasibility``.
    formulation : str
        ``paper`` (the paper's LMIs as printed).
    sigma1 : float
        The fixed S-procedure multiplier of (23) and (25) (Remark 2: the paper uses 1).
    margin : float
        Every strict LMI ``M > 0`` is imposed as ``M >= margin * I`` (recorded in the certificate).
    input_bound : float
        Corollary 5 only: bound on every input over the unit level set, ``|K_(j) x| <= input_bound``
        for ``x`` in E(P, 1), imposed as an LMI of the form (27). Without it max-trace lets the
        gain run away.
    y_max : float
        Theorem 4 only: the bound ``Y <= y_max I`` (equivalently ``T >= I / y_max``) used in the
        retry that lets the solver prove infeasibility; an "infeasible" verdict from that retry
        means "no certificate with T >= I / y_max".
    """

    method: str | None = None
    objective: str = "max-trace"
    formulation: str = "paper"
    sigma1: float = 1.0
    margin: float = 1e-6
    input_bound: float = 10.0
    y_max: float = 1e3


@dataclass(frozen=True)
class SolverOptions:
    """Which solver first (the other one is the fallback), and how chatty."""

    name: str = "clarabel"
    fallback: bool = True
    verbose: bool = False


@dataclass(frozen=True, eq=False)
class Problem:
    """An immutable, validated problem (numpy arrays with checked shapes).

    Attributes
    ----------
    name : str
    A, B : tuple of ndarray
        The vertices A_i (n_x x n_x) and B_i (n_x x n_u), i = 1..N, of the polytope (1).
    H, h : ndarray, float
        Initial set I = E(H, h) = {x : x'Hx <= h}, eq. (10).
    S, s : ndarray, float
        Safe set S = E(S, s), eq. (11).
    u_max : ndarray or None
        mu_0(j), j = 1..n_u; ``None`` when there is no saturation.
    K : ndarray or None
        A given gain (problem P1), ``None`` for co-design (problem P2).
    vertex_params : tuple of dict or None
        For a parametric system, each vertex's parameter values.
    parameters : dict or None
        For a parametric system, the declared intervals and the A/B expressions.
    """

    name: str
    A: tuple[np.ndarray, ...]
    B: tuple[np.ndarray, ...]
    H: np.ndarray
    h: float
    S: np.ndarray
    s: float
    u_max: np.ndarray | None = None
    K: np.ndarray | None = None
    design: DesignOptions = field(default_factory=DesignOptions)
    solver: SolverOptions = field(default_factory=SolverOptions)
    description: str | None = None
    parameters: dict[str, Any] | None = None
    vertex_params: tuple[dict[str, float], ...] | None = None
    source: str = "<problem>"

    @property
    def n_x(self) -> int:
        """Number of states."""
        return int(self.A[0].shape[0])

    @property
    def n_u(self) -> int:
        """Number of inputs."""
        return int(self.B[0].shape[1])

    @property
    def N(self) -> int:
        """Number of vertices of the polytope (1 for a nominal system, Remark 4)."""
        return len(self.A)

    @property
    def saturated(self) -> bool:
        return self.u_max is not None

    @property
    def method(self) -> str:
        """The method to run: the explicit one, else the default for this problem.

        Defaults: a given K selects analysis (``theorem3`` without saturation,
        ``theorem4-analysis`` with it); otherwise ``theorem4`` with saturation and
        ``corollary5`` without.
        """
        if self.design.method is not None:
            return self.design.method
        if self.K is not None:
            return "theorem4-analysis" if self.saturated else "theorem3"
        return "theorem4" if self.saturated else "corollary5"

    def to_dict(self) -> dict[str, Any]:
        """The problem in the YAML file's shape, vertices listed explicitly (plain lists)."""
        system: dict[str, Any] = {
            "vertices": [
                {"A": a.tolist(), "B": b.tolist()}
                | ({"params": dict(self.vertex_params[i])} if self.vertex_params else {})
                for i, (a, b) in enumerate(zip(self.A, self.B, strict=True))
            ]
        }
        if self.parameters is not None:
            system["parameters"] = copy.deepcopy(self.parameters)
        out: dict[str, Any] = {"name": self.name}
        if self.description:
            out["description"] = self.description
        out["system"] = system
        if self.u_max is not None:
            out["saturation"] = {"u_max": self.u_max.tolist()}
        out["initial"] = {"H": self.H.tolist(), "h": self.h}
        out["safe"] = {"S": self.S.tolist(), "s": self.s}
        if self.K is not None:
            out["controller"] = {"K": self.K.tolist()}
        d = self.design
        out["design"] = {
            "method": self.method,
            "objective": d.objective,
            "formulation": d.formulation,
            "sigma1": d.sigma1,
            "margin": d.margin,
            "input_bound": d.input_bound,
            "y_max": d.y_max,
        }
        out["solver"] = {
            "name": self.solver.name,
            "fallback": self.solver.fallback,
            "verbose": self.solver.verbose,
        }
        return out

    def with_changes(self, **changes: Any) -> Problem:
        """A copy with some fields replaced (no re-validation: use for derived problems)."""
        return replace(self, **changes)


# --------------------------------------------------------------------------- readers


def read_problem_dict(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read a problem file as an untrusted YAML mapping (``yaml.safe_load``, size-limited)."""
    src = str(path)
    p = Path(path)
    try:
        size = p.stat().st_size
    except FileNotFoundError:
        raise InputError("file not found", source=src) from None
    except OSError as e:
        raise InputError(f"cannot read the file ({e.strerror})", source=src) from None
    if p.is_dir():
        raise InputError("is a directory, expected a YAML problem file", source=src)
    if size > LIMITS["file_bytes"]:
        raise InputError(
            f"file is {size} bytes, over the limit of {LIMITS['file_bytes']} bytes", source=src
        )
    try:
        raw = p.read_bytes()
    except OSError as e:
        raise InputError(f"cannot read the file ({e.strerror})", source=src) from None
    if b"\x00" in raw:
        raise InputError("expected a YAML text file but found binary data", source=src)
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise InputError("expected UTF-8 text but found undecodable bytes", source=src) from None
    try:
        data = yaml.load(text, Loader=SAFE_LOADER)
    except yaml.YAMLError as e:
        where = ""
        mark = getattr(e, "problem_mark", None)
        if mark is not None:
            where = f" at line {mark.line + 1}, column {mark.column + 1}"
        problem = getattr(e, "problem", None) or str(e).splitlines()[0]
        raise InputError(f"not valid YAML{where}: {problem}", source=src) from None
    except RecursionError:
        raise InputError("YAML nested too deeply", source=src) from None
    if data is None:
        raise InputError("the file is empty; expected a YAML mapping of sections", source=src)
    if not isinstance(data, dict):
        raise InputError(
            "",
            source=src,
            field="(top level)",
            expected="a mapping of sections",
            found=_describe(data),
        )
    return data


def load_problem(path: str | os.PathLike[str], overrides: Sequence[str] = ()) -> Problem:
    """Load, override and validate a problem file.

    Parameters
    ----------
    path : path-like
        The YAML problem file.
    overrides : sequence of str
        ``PATH=VALUE`` strings as given to ``--set``; VALUE is parsed as a YAML scalar.

    Returns
    -------
    Problem

    Raises
    ------
    InputError
        For anything wrong with the file or an override (exit code 2 on the CLI).
    """
    data = read_problem_dict(path)
    data = apply_overrides(data, overrides)
    return problem_from_dict(data, source=str(path))


# --------------------------------------------------------------------------- overrides


def _split_path(path: str) -> list[str | int]:
    parts: list[str | int] = []
    for piece in path.split("."):
        if not piece:
            raise InputError(
                "",
                source="--set",
                field=path,
                expected="a dotted path like initial.h",
                found=repr(path),
            )
        name, _, rest = piece.partition("[")
        if name:
            parts.append(int(name) if name.isdigit() else name)
        while rest:
            idx, close, rest = rest.partition("]")
            if not close or not idx.strip().isdigit():
                raise InputError(
                    "",
                    source="--set",
                    field=path,
                    expected="indices like u_max[0]",
                    found=repr(piece),
                )
            parts.append(int(idx))
            rest = rest[1:] if rest.startswith("[") else rest
            if rest:
                raise InputError(
                    "",
                    source="--set",
                    field=path,
                    expected="indices like u_max[0]",
                    found=repr(piece),
                )
    return parts


def apply_overrides(data: Mapping[str, Any], overrides: Sequence[str]) -> dict[str, Any]:
    """Apply ``PATH=VALUE`` overrides to a raw problem mapping (returns a new mapping).

    A path names a field of the schema (``initial.h``, ``solver.name``, ``design.margin``) or an
    existing list element (``saturation.u_max[1]``, ``system.vertices[0].A[1][0]``). A section
    that the file omits is created. An unknown path is an :class:`InputError`.
    """
    out = copy.deepcopy(dict(data))
    for item in overrides:
        if "=" not in item:
            raise InputError("", source="--set", expected="PATH=VALUE", found=repr(item))
        path, _, text = item.partition("=")
        path = path.strip()
        try:
            value = yaml.safe_load(text) if text.strip() else None
        except yaml.YAMLError:
            raise InputError(
                "", source="--set", field=path, expected="a YAML scalar or list", found=repr(text)
            ) from None
        set_path(out, path, value, source="--set")
    return out


def set_path(data: dict[str, Any], path: str, value: Any, source: str = "--set") -> None:
    """Set one dotted path in a raw problem mapping in place (validated against the schema)."""
    parts = _split_path(path)
    schema: Any = SCHEMA
    node: Any = data
    for k, part in enumerate(parts):
        last = k == len(parts) - 1
        here = ".".join(str(p) for p in parts[: k + 1])
        if isinstance(part, int):
            if not isinstance(node, list) or not -len(node) <= part < len(node):
                raise InputError(
                    "",
                    source=source,
                    field=path,
                    expected=f"an existing list element at {here}",
                    found="no such element",
                )
            if last:
                node[part] = value
                return
            node = node[part]
            schema = None
            continue
        if isinstance(schema, dict):
            if part not in schema:
                raise InputError(
                    "",
                    source=source,
                    field=path,
                    expected="one of " + ", ".join(sorted(schema)),
                    found=repr(part),
                )
            schema = schema[part]
        elif not isinstance(node, dict):
            raise InputError(
                "",
                source=source,
                field=path,
                expected="a mapping at " + here,
                found=_describe(node),
            )
        if not isinstance(node, dict):
            raise InputError(
                "",
                source=source,
                field=path,
                expected="a mapping at " + here,
                found=_describe(node),
            )
        if last:
            node[part] = value
            return
        if part not in node or node[part] is None:
            if isinstance(schema, dict):
                node[part] = {}
            else:
                raise InputError(
                    "",
                    source=source,
                    field=path,
                    expected=f"an existing field at {here}",
                    found="nothing",
                )
        node = node[part]


# --------------------------------------------------------------------------- validation


def _describe(value: Any) -> str:
    if value is None:
        return "nothing (null)"
    if isinstance(value, bool):
        return f"a boolean ({value})"
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, list):
        return f"a list of length {len(value)}"
    text = repr(value)
    if len(text) > 60:
        text = text[:57] + "..."
    return f"{type(value).__name__} {text}"


class _Checker:
    """Validation helpers bound to one source (file) so every message names it."""

    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, fld: str, expected: str, found: str, message: str = "") -> InputError:
        return InputError(message, source=self.source, field=fld, expected=expected, found=found)

    def mapping(self, value: Any, fld: str, allowed: Sequence[str]) -> dict[str, Any]:
        if not isinstance(value, dict):
            raise self.fail(fld, "a mapping", _describe(value))
        for key in value:
            if key not in allowed:
                raise self.fail(
                    f"{fld}.{key}" if fld else str(key),
                    "one of " + ", ".join(allowed),
                    f"unknown key {key!r}",
                )
        return value

    def number(self, value: Any, fld: str, *, positive: bool = False) -> float:
        if isinstance(value, bool) or value is None:
            raise self.fail(fld, "a finite number", _describe(value))
        if isinstance(value, str):
            try:
                x = float(value.strip())
            except ValueError:
                raise self.fail(fld, "a finite number", _describe(value)) from None
        elif isinstance(value, int | float):
            try:
                x = float(value)
            except OverflowError:
                raise self.fail(fld, "a finite number", "a number too large") from None
        else:
            raise self.fail(fld, "a finite number", _describe(value))
        if not math.isfinite(x):
            raise self.fail(fld, "a finite number", repr(value))
        if positive and not x > 0:
            raise self.fail(fld, "a number > 0", repr(value))
        return x

    def matrix(
        self, value: Any, fld: str, shape: tuple[int | None, int | None] = (None, None)
    ) -> np.ndarray:
        if not isinstance(value, list) or not value:
            raise self.fail(fld, "a non-empty list of rows (a matrix)", _describe(value))
        rows = []
        for i, row in enumerate(value):
            if not isinstance(row, list) or not row:
                raise self.fail(
                    f"{fld}[{i}]", "a non-empty list of numbers (a row)", _describe(row)
                )
            rows.append([self.number(x, f"{fld}[{i}][{j}]") for j, x in enumerate(row)])
        widths = {len(r) for r in rows}
        if len(widths) != 1:
            raise self.fail(
                fld, "rows of equal length", "row lengths " + ", ".join(str(len(r)) for r in rows)
            )
        arr = np.array(rows, dtype=float)
        exp = tuple("n" if d is None else d for d in shape)
        if any(d is not None and d != a for d, a in zip(shape, arr.shape, strict=True)):
            raise self.fail(fld, f"shape {exp}".replace("'", ""), f"shape {arr.shape}")
        return arr

    def spd(self, value: Any, fld: str, n: int) -> np.ndarray:
        M = self.matrix(value, fld, (n, n))
        if not np.allclose(M, M.T, rtol=1e-12, atol=1e-12):
            raise self.fail(fld, "a symmetric matrix", "an asymmetric one")
        M = (M + M.T) / 2
        lam = float(np.linalg.eigvalsh(M).min())
        if not lam > 0:
            raise self.fail(fld, "a positive definite matrix", f"smallest eigenvalue {lam:.6g}")
        return M

    def choice(self, value: Any, fld: str, options: Sequence[str]) -> str:
        if not isinstance(value, str) or value not in options:
            raise self.fail(fld, "one of " + ", ".join(options), _describe(value))
        return value

    def boolean(self, value: Any, fld: str) -> bool:
        if not isinstance(value, bool):
            raise self.fail(fld, "true or false", _describe(value))
        return value


def _depth(value: Any, limit: int, max_nodes: int | None = None) -> int:
    """Nesting depth (at most ``limit + 1``: the walk stops there).

    With ``max_nodes`` it also stops after that many nodes, returning ``-1``: YAML aliases
    can make a small file expand to billions of nodes ("billion laughs").
    """
    stack = [(value, 1)]
    deepest = 0
    nodes = 1
    while stack:
        v, d = stack.pop()
        deepest = max(deepest, d)
        if deepest > limit:
            return deepest
        kids = v.values() if isinstance(v, dict) else v if isinstance(v, list) else ()
        if kids:
            nodes += len(kids)
            if max_nodes is not None and nodes > max_nodes:
                return -1
            deepest = max(deepest, d + 1)
            stack.extend((x, d + 1) for x in kids if isinstance(x, dict | list))
    return deepest


def _system(c: _Checker, raw: Any) -> tuple[list[np.ndarray], list[np.ndarray], Any, Any]:
    """Vertices of the polytope: explicit ``vertices``, a nominal ``A``/``B`` (Remark 4)."""
    sysd = c.mapping(raw, "system", list(SCHEMA["system"]))
    if "parameters" in sysd:
        raise c.fail(
            "system.parameters",
            "explicit vertices (parametric systems are not supported by this version)",
            "a parameters section",
        )
    if "vertices" in sysd:
        if "A" in sysd or "B" in sysd:
            raise c.fail("system", "either vertices or a nominal A and B, not both", "both")
        verts = sysd["vertices"]
        if not isinstance(verts, list) or not verts:
            raise c.fail("system.vertices", "a non-empty list of {A, B} vertices", _describe(verts))
        if len(verts) > LIMITS["vertices"]:
            raise c.fail(
                "system.vertices", f"at most {LIMITS['vertices']} vertices", f"{len(verts)}"
            )
        items = [
            (c.mapping(v, f"system.vertices[{i}]", VERTEX_KEYS), f"system.vertices[{i}]")
            for i, v in enumerate(verts)
        ]
    else:
        items = [(sysd, "system")]
    As: list[np.ndarray] = []
    Bs: list[np.ndarray] = []
    params = []
    n = nu = None
    for v, where in items:
        for key in ("A", "B"):
            if key not in v:
                raise c.fail(f"{where}.{key}", "a matrix", "nothing (missing)")
        A = c.matrix(v["A"], f"{where}.A", (n, n))
        if A.shape[0] != A.shape[1]:
            raise c.fail(f"{where}.A", "a square matrix", f"shape {A.shape}")
        n = A.shape[0]
        if n > LIMITS["states"]:
            raise c.fail(f"{where}.A", f"at most {LIMITS['states']} states", f"{n}")
        B = c.matrix(v["B"], f"{where}.B", (n, nu))
        nu = B.shape[1]
        if nu > LIMITS["inputs"]:
            raise c.fail(f"{where}.B", f"at most {LIMITS['inputs']} inputs", f"{nu}")
        As.append(A)
        Bs.append(B)
        if "params" in v:
            raw_pv = v["params"]
            pv = c.mapping(
                raw_pv, f"{where}.params", list(raw_pv) if isinstance(raw_pv, dict) else []
            )
            params.append({str(k): c.number(x, f"{where}.params.{k}") for k, x in pv.items()})
    vparams = tuple(params) if params and len(params) == len(As) else None
    return As, Bs, vparams, None


def problem_from_dict(data: Mapping[str, Any], source: str = "<problem>") -> Problem:
    """Validate a raw problem mapping (as read from YAML or a certificate) into a Problem.

    Raises
    ------
    InputError
        Naming ``source``, the field, what was expected and what was found.
    """
    c = _Checker(source)
    depth = _depth(data, LIMITS["nesting"], LIMITS["values"])
    if depth > LIMITS["nesting"]:
        raise c.fail(
            "(top level)", f"nesting at most {LIMITS['nesting']} levels deep", "deeper nesting"
        )
    if depth < 0:
        raise c.fail(
            "(top level)",
            f"at most {LIMITS['values']} values in total (YAML aliases count each use)",
            "more",
        )
    top = c.mapping(data, "", list(SCHEMA))
    for section in ("system", "initial", "safe"):
        if section not in top:
            raise c.fail(section, f"a {section} section", "nothing (missing)")
    name = top.get("name", Path(source).stem if source else "problem")
    if not isinstance(name, str) or not name:
        raise c.fail("name", "a non-empty string", _describe(name))
    description = top.get("description")
    if description is not None and not isinstance(description, str):
        raise c.fail("description", "a string", _describe(description))

    As, Bs, vparams, parameters = _system(c, top["system"])
    n, nu = As[0].shape[0], Bs[0].shape[1]

    init = c.mapping(top["initial"], "initial", list(SCHEMA["initial"]))
    safe = c.mapping(top["safe"], "safe", list(SCHEMA["safe"]))
    for sec, d, keys in (("initial", init, ("H", "h")), ("safe", safe, ("S", "s"))):
        for key in keys:
            if key not in d:
                raise c.fail(f"{sec}.{key}", "a value", "nothing (missing)")
    H = c.spd(init["H"], "initial.H", n)
    h = c.number(init["h"], "initial.h", positive=True)
    S = c.spd(safe["S"], "safe.S", n)
    s = c.number(safe["s"], "safe.s", positive=True)

    u_max = None
    if top.get("saturation") is not None:
        sat = c.mapping(top["saturation"], "saturation", list(SCHEMA["saturation"]))
        if "u_max" not in sat:
            raise c.fail("saturation.u_max", "one limit mu_0(j) > 0 per input", "nothing (missing)")
        um = sat["u_max"]
        if isinstance(um, list):
            if len(um) != nu:
                raise c.fail("saturation.u_max", f"{nu} limits (one per input)", f"{len(um)}")
            u_max = np.array(
                [c.number(x, f"saturation.u_max[{j}]", positive=True) for j, x in enumerate(um)]
            )
        else:
            u_max = np.full(nu, c.number(um, "saturation.u_max", positive=True))

    K = None
    if top.get("controller") is not None:
        ctl = c.mapping(top["controller"], "controller", list(SCHEMA["controller"]))
        if "K" not in ctl:
            raise c.fail("controller.K", f"a gain matrix of shape ({nu}, {n})", "nothing (missing)")
        K = c.matrix(ctl["K"], "controller.K", (nu, n))

    dd = c.mapping(top.get("design") or {}, "design", list(SCHEMA["design"]))
    defaults = DesignOptions()
    method = dd.get("method")
    if method is not None and method != "auto":
        method = c.choice(method, "design.method", METHODS)
    else:
        method = None
    design = DesignOptions(
        method=method,
        objective=c.choice(dd.get("objective", defaults.objective), "design.objective", OBJECTIVES),
        formulation=c.choice(
            dd.get("formulation", defaults.formulation), "design.formulation", FORMULATIONS
        ),
        sigma1=c.number(dd.get("sigma1", defaults.sigma1), "design.sigma1", positive=True),
        margin=c.number(dd.get("margin", defaults.margin), "design.margin", positive=True),
        input_bound=c.number(
            dd.get("input_bound", defaults.input_bound), "design.input_bound", positive=True
        ),
        y_max=c.number(dd.get("y_max", defaults.y_max), "design.y_max", positive=True),
    )
    sd = c.mapping(top.get("solver") or {}, "solver", list(SCHEMA["solver"]))
    solver = SolverOptions(
        name=c.choice(sd.get("name", "clarabel"), "solver.name", SOLVERS),
        fallback=c.boolean(sd.get("fallback", True), "solver.fallback"),
        verbose=c.boolean(sd.get("verbose", False), "solver.verbose"),
    )
    prob = Problem(
        name=name,
        A=tuple(As),
        B=tuple(Bs),
        H=H,
        h=h,
        S=S,
        s=s,
        u_max=u_max,
        K=K,
        design=design,
        solver=solver,
        description=description,
        parameters=parameters,
        vertex_params=vparams,
        source=source,
    )
    _check_method(c, prob)
    return prob


def _check_method(c: _Checker, prob: Problem) -> None:
    """Usage errors that depend on the combination of method and problem."""
    m = prob.method
    if m in ("theorem4", "theorem4-analysis") and not prob.saturated:
        raise c.fail(
            "design.method",
            "a saturation section (mu_0) for " + m,
            "no saturation; use corollary5 (co-design) or theorem3 (given K)",
        )
    if m in ("theorem3", "theorem4-analysis") and prob.K is None:
        raise c.fail("controller.K", f"a given gain for {m} (problem P1)", "nothing (missing)")
    if m in ("theorem4", "corollary5") and prob.K is not None:
        raise c.fail(
            "controller.K",
            f"no given gain for {m} (it designs K)",
            "a gain; remove it or use theorem3 / theorem4-analysis",
        )
