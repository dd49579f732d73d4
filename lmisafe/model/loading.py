"""Untrusted YAML -> a validated :class:`~lmisafe.model.problem.Problem` (method-agnostic).

:func:`read_problem_dict` reads a file under the documented :data:`LIMITS`;
:func:`build_problem` checks every field and returns a Problem whose ``design.method`` is what
the file says (or ``None``).  Method-specific checks and the default method are the
registry's (:func:`lmisafe.methods.loading.problem_from_dict`, the public loader).
"""

from __future__ import annotations

import copy
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from lmisafe.errors import InputError, describe
from lmisafe.model import uncertainty
from lmisafe.model.disturbance import Disturbance, Performance
from lmisafe.model.loop import DynamicController, Loop
from lmisafe.model.overrides import apply_overrides
from lmisafe.model.problem import (
    FORMULATIONS,
    LIMITS,
    MAGNITUDE,
    OBJECTIVES,
    SCHEMA,
    SOLVERS,
    TIME_KINDS,
    VERTEX_KEYS,
    DesignOptions,
    Problem,
    Signal,
    SolverOptions,
    TimeModel,
)

__all__ = ["build_problem", "problem_text", "read_problem", "read_problem_dict", "safe_loader"]


#: libyaml's safe loader when PyYAML has it (the same safe constructor, ~100x faster on large
#: files: pure-Python PyYAML needs seconds per megabyte of numbers), else the pure-Python one.
def safe_loader() -> Any:
    """The YAML loader to use (yaml is imported here: the verify path never needs it): the
    safe loader that also refuses a repeated key in a mapping (YAML's "last one wins" would
    let an appended second ``initial:`` silently change the design)."""
    global _LOADER
    if _LOADER is None:
        import yaml

        base = getattr(yaml, "CSafeLoader", yaml.SafeLoader)

        class _UniqueKeys(base):  # type: ignore[misc, valid-type]
            def construct_mapping(self, node: Any, deep: bool = False) -> Any:
                seen: dict[Any, int] = {}
                for key_node, _value in node.value:
                    if key_node.tag == "tag:yaml.org,2002:merge":
                        continue
                    key = self.construct_object(key_node, deep=True)
                    line = key_node.start_mark.line + 1
                    try:
                        first = seen.setdefault(key, line)
                    except TypeError:  # an unhashable key: the base class reports it
                        break
                    if first != line:
                        raise yaml.constructor.ConstructorError(
                            None,
                            None,
                            f"duplicate key {key!r} (lines {first} and {line})",
                            key_node.start_mark,
                        )
                return super().construct_mapping(node, deep=deep)

        _LOADER = _UniqueKeys
    return _LOADER


_LOADER: Any = None


def problem_text(data: Mapping[str, Any], comments: Sequence[str] = ()) -> str:
    """A problem mapping as the text of a problem file: ``comments`` as ``#`` lines, then
    the mapping in YAML (floats written by ``repr``, so the file re-reads to the same binary
    numbers; short lists on one line)."""
    import yaml

    head = "".join(f"# {line}\n" for line in comments)
    return head + yaml.safe_dump(dict(data), sort_keys=False, default_flow_style=None, width=100)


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
    import stat

    if not stat.S_ISREG(p.stat().st_mode):  # a FIFO would block, /dev/zero never end
        raise InputError("expected a regular YAML file but found a special file", source=src)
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
    import yaml  # here, not at the top: verify reads JSON and should not pay for PyYAML

    try:
        data = yaml.load(text, Loader=safe_loader())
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
            found=describe(data),
        )
    return data


def read_problem(
    path: str | os.PathLike[str], overrides: Sequence[str] = (), *, strict: bool = False
) -> Problem:
    """Load, override and validate a problem file.

    Parameters
    ----------
    path : path-like
        The YAML problem file.
    overrides : sequence of str
        ``PATH=VALUE`` strings as given to ``--set``; VALUE is parsed as a YAML scalar.
    strict : bool
        Refuse a parametric system whose entries are not multi-affine (``--strict``) instead
        of recording a warning in :attr:`Problem.warnings`.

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
    return build_problem(data, source=str(path), strict=strict)


class _Checker:
    """Validation helpers bound to one source (file) so every message names it."""

    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, fld: str, expected: str, found: str, message: str = "") -> InputError:
        return InputError(message, source=self.source, field=fld, expected=expected, found=found)

    def mapping(self, value: Any, fld: str, allowed: Sequence[str]) -> dict[str, Any]:
        if not isinstance(value, dict):
            raise self.fail(fld, "a mapping", describe(value))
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
            raise self.fail(fld, "a finite number", describe(value))
        if isinstance(value, str):
            try:
                x = float(value.strip())
            except ValueError:
                raise self.fail(fld, "a finite number", describe(value)) from None
        elif isinstance(value, int | float):
            try:
                x = float(value)
            except OverflowError:
                raise self.fail(fld, "a finite number", "a number too large") from None
        else:
            raise self.fail(fld, "a finite number", describe(value))
        if not math.isfinite(x):
            raise self.fail(fld, "a finite number", repr(value))
        big = MAGNITUDE
        if abs(x) > big:
            raise self.fail(fld, f"a number of magnitude at most {big:g}", repr(value))
        if positive and x > 0 and x < 1 / big:  # a level or a limit: its inverse must be finite
            raise self.fail(fld, f"a number between {1 / big:g} and {big:g}", repr(value))
        if positive and not x > 0:
            raise self.fail(fld, "a number > 0", repr(value))
        return x

    def matrix(
        self, value: Any, fld: str, shape: tuple[int | None, int | None] = (None, None)
    ) -> np.ndarray:
        if not isinstance(value, list) or not value:
            raise self.fail(fld, "a non-empty list of rows (a matrix)", describe(value))
        rows = []
        for i, row in enumerate(value):
            if not isinstance(row, list) or not row:
                raise self.fail(f"{fld}[{i}]", "a non-empty list of numbers (a row)", describe(row))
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
        # Cholesky of the power-of-two equilibrated E M E (a congruence, exact in float64):
        # positive definiteness of a matrix written in mixed units (entries 1e-12 and 1e12)
        # is decided on its shape, not lost to the spread of its entries
        d = np.abs(np.diag(M))
        e = np.ldexp(1.0, (-np.round(np.log2(np.where(d > 0, d, 1.0)) / 2)).astype(int))
        try:
            np.linalg.cholesky(M * np.outer(e, e))
        except np.linalg.LinAlgError:
            lam = float(np.linalg.eigvalsh(M).min())
            raise self.fail(
                fld, "a positive definite matrix", f"smallest eigenvalue {lam:.6g}"
            ) from None
        return M

    def count(self, value: Any, fld: str, *, limit: int = 64) -> int:
        """An integer in [1, limit] (a float such as 2.0 or a bool is refused)."""
        if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= limit:
            raise self.fail(fld, f"an integer between 1 and {limit}", describe(value))
        return value

    def choice(self, value: Any, fld: str, options: Sequence[str]) -> str:
        if not isinstance(value, str) or value not in options:
            raise self.fail(fld, "one of " + ", ".join(options), describe(value))
        return value

    def boolean(self, value: Any, fld: str) -> bool:
        if not isinstance(value, bool):
            raise self.fail(fld, "true or false", describe(value))
        return value


#: The largest Taylor degree and number of sub-intervals a sampled model's cover may ask for.
MAX_SAMPLED_DEGREE, MAX_SAMPLED_GRID = 60, 1024


def _positive_vector(c: _Checker, value: Any, fld: str, n: int) -> np.ndarray:
    """n numbers > 0 (a box's half-widths)."""
    if not isinstance(value, list) or len(value) != n:
        found = f"{len(value)} entries" if isinstance(value, list) else describe(value)
        raise c.fail(fld, f"a list of {n} half-widths b_k > 0 (one per state)", found)
    return np.array([c.number(x, f"{fld}[{k}]", positive=True) for k, x in enumerate(value)])


def _initial_set(c: _Checker, d: dict[str, Any], n: int) -> tuple[np.ndarray, float, Any]:
    """``initial``: one of ``H`` (the ellipsoid E(H, h)), ``box`` (|x_k| <= b_k) or
    ``vertices`` (their convex hull), each scaled by ``h`` (I(h) = sqrt(h) I(1)).  Returns
    (H, h, polytope): for a polytope, H is its enclosing ellipsoid
    (:mod:`lmisafe.model.polyhedra`)."""
    from lmisafe.model import polyhedra

    kinds = [k for k in ("H", "box", "vertices") if k in d]
    if len(kinds) != 1:
        raise c.fail(
            "initial",
            "exactly one of H (an ellipsoid), box or vertices",
            ", ".join(kinds) if kinds else "none of them",
        )
    if "h" not in d:
        raise c.fail("initial.h", "a value", "nothing (missing)")
    h = c.number(d["h"], "initial.h", positive=True)
    if kinds[0] == "H":
        return c.spd(d["H"], "initial.H", n), h, None
    if kinds[0] == "box":
        if n > polyhedra.MAX_BOX_STATES:
            raise c.fail(
                "initial.box",
                f"at most {polyhedra.MAX_BOX_STATES} states for a box initial set (2^(n-1) "
                "conditions): write the ellipsoid H, or the vertices that matter",
                f"{n} states",
            )
        poly = polyhedra.initial_from_box(_positive_vector(c, d["box"], "initial.box", n))
        return poly.outer, h, poly
    V = c.matrix(d["vertices"], "initial.vertices", (None, n))
    if len(V) > MAX_INITIAL_VERTICES:
        raise c.fail(
            "initial.vertices", f"at most {MAX_INITIAL_VERTICES} points", f"{len(V)} points"
        )
    if np.linalg.matrix_rank(V) < n:
        raise c.fail(
            "initial.vertices",
            f"points that span the state space (rank {n}: at least {n} points, not all in "
            "one hyperplane through 0)",
            f"rank {np.linalg.matrix_rank(V)}",
        )
    poly = polyhedra.initial_from_vertices(V)
    return poly.outer, h, poly


#: The most points an initial polytope may list (one condition each).
MAX_INITIAL_VERTICES = 4096


def _safe_set(c: _Checker, d: dict[str, Any], n: int) -> tuple[np.ndarray, float, Any, bool]:
    """``safe``: any of ``S`` (with ``s``, default 1: the ellipsoid E(S, s)), ``box`` and
    ``halfspaces`` ({F, g}: F x <= g, g > 0), intersected.  Returns (S, s, faces, S_given):
    without S, S is an enclosing ellipsoid of the faces (:mod:`lmisafe.model.polyhedra`)."""
    from lmisafe.model import polyhedra

    if not any(k in d for k in ("S", "box", "halfspaces")):
        raise c.fail("safe", "at least one of S (an ellipsoid), box or halfspaces", "none")
    if "s" in d and "S" not in d:
        raise c.fail("safe.s", "no level without the ellipsoid S", repr(d["s"]))
    box = _positive_vector(c, d["box"], "safe.box", n) if "box" in d else None
    half = None
    if "halfspaces" in d:
        hs = c.mapping(d["halfspaces"], "safe.halfspaces", ["F", "g"])
        for key in ("F", "g"):
            if key not in hs:
                raise c.fail(f"safe.halfspaces.{key}", "a value", "nothing (missing)")
        F = c.matrix(hs["F"], "safe.halfspaces.F", (None, n))
        g_raw = hs["g"]
        if not isinstance(g_raw, list) or len(g_raw) != len(F):
            found = f"{len(g_raw)} entries" if isinstance(g_raw, list) else describe(g_raw)
            raise c.fail("safe.halfspaces.g", f"{len(F)} numbers (one per row of F)", found)
        g = np.zeros(len(F))
        for k, x in enumerate(g_raw):
            v = c.number(x, f"safe.halfspaces.g[{k}]")
            if not v > 0:
                raise c.fail(
                    f"safe.halfspaces.g[{k}]",
                    "g > 0 (the origin strictly inside: a centred barrier needs it)",
                    repr(x),
                )
            g[k] = v
        for k, row in enumerate(F):
            if not np.any(row != 0):
                raise c.fail(f"safe.halfspaces.F[{k}]", "a non-zero row", "a zero row")
        half = (F, g)
    faces = polyhedra.safe_faces(box, half)
    if "S" in d:
        S = c.spd(d["S"], "safe.S", n)
        s = c.number(d.get("s", 1.0), "safe.s", positive=True)
        return S, s, faces, True
    assert faces is not None
    if not np.all(np.isfinite(faces.bound)):
        raise c.fail(
            "safe.halfspaces",
            "a bounded safe set (add a box or an ellipsoid S, or faces on every side)",
            "half-spaces that leave a state unbounded",
        )
    return faces.outer(), 1.0, faces, False


#: Solvers that come with an extra rather than with lmisafe itself: (module, extra).
OPTIONAL_SOLVERS = {"qics": ("qics", "large")}


def solver_installed(name: str) -> bool:
    """Whether a solver is importable (without importing it: QICS compiles with numba);
    the ones lmisafe depends on always are."""
    import importlib.util

    if name not in OPTIONAL_SOLVERS:
        return True
    return importlib.util.find_spec(OPTIONAL_SOLVERS[name][0]) is not None


def _check_installed(c: _Checker, name: str) -> None:
    """A solver asked for by name that is not installed is bad input (not a silent fallback
    to another solver, which can take minutes where the named one takes seconds)."""
    if name in OPTIONAL_SOLVERS:
        _module, extra = OPTIONAL_SOLVERS[name]
        if not solver_installed(name):
            raise c.fail(
                "solver.name",
                f"an installed solver ({name} needs pip install 'lmisafe[{extra}]')",
                f"{name}, which is not installed",
            )


#: The longest name or unit of a state or input (they label tables and plot axes).
SIGNAL_TEXT_MAX = 64


def _signals(c: _Checker, value: Any, fld: str, count: int, what: str) -> tuple[Signal, ...]:
    """``states:`` / ``inputs:``: one entry per state (input), each ``{name, unit}`` or just
    the name; names non-empty and distinct.  ``None`` (absent): no names (x1.., u1..)."""
    if value is None:
        return ()
    if not isinstance(value, list) or len(value) != count:
        found = f"{len(value)} entries" if isinstance(value, list) else describe(value)
        raise c.fail(fld, f"a list of {count} {what} (one per {what[:-1]})", found)
    out: list[Signal] = []
    for i, entry in enumerate(value):
        at = f"{fld}[{i}]"
        if isinstance(entry, str):
            entry = {"name": entry}
        entry = c.mapping(entry, at, ["name", "unit"])
        texts: dict[str, str | None] = {}
        for key in ("name", "unit"):
            v = entry.get(key)
            if v is None and key == "unit":
                texts[key] = None
                continue
            if not (
                isinstance(v, str) and v.strip() and len(v) <= SIGNAL_TEXT_MAX and v.isprintable()
            ):
                raise c.fail(
                    f"{at}.{key}",
                    f"a non-empty printable string of at most {SIGNAL_TEXT_MAX} characters",
                    describe(v) if not isinstance(v, str) else repr(v[:80]),
                )
            texts[key] = v.strip()
        name = texts["name"]
        assert name is not None
        if any(sig.name == name for sig in out):
            raise c.fail(f"{at}.name", f"distinct {what[:-1]} names", f"{name!r} twice")
        out.append(Signal(name, texts["unit"]))
    return tuple(out)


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


def _system(
    c: _Checker, raw: Any, strict: bool = False
) -> tuple[list[np.ndarray], list[np.ndarray], Any, Any]:
    """Vertices of the polytope: explicit ``vertices``, a nominal ``A``/``B`` (Remark 4), or
    interval ``parameters`` with A/B expressions (:func:`_parametric_system`)."""
    sysd = c.mapping(raw, "system", list(SCHEMA["system"]))
    if "parameters" in sysd:
        return _parametric_system(c, sysd, strict)
    if "vertices" in sysd:
        if "A" in sysd or "B" in sysd:
            raise c.fail("system", "either vertices or a nominal A and B, not both", "both")
        verts = sysd["vertices"]
        if not isinstance(verts, list) or not verts:
            raise c.fail("system.vertices", "a non-empty list of {A, B} vertices", describe(verts))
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


def _entry_rows(c: _Checker, value: Any, fld: str) -> list[list[Any]]:
    """A matrix of raw entries (numbers or expression strings): non-empty equal rows."""
    if not isinstance(value, list) or not value:
        raise c.fail(fld, "a non-empty list of rows (a matrix)", describe(value))
    for i, row in enumerate(value):
        if not isinstance(row, list) or not row:
            raise c.fail(
                f"{fld}[{i}]", "a non-empty list of numbers or expressions (a row)", describe(row)
            )
    if len({len(r) for r in value}) != 1:
        raise c.fail(
            fld, "rows of equal length", "row lengths " + ", ".join(str(len(r)) for r in value)
        )
    return value


def _parametric_system(
    c: _Checker, sysd: dict[str, Any], strict: bool
) -> tuple[list[np.ndarray], list[np.ndarray], Any, Any]:
    """Vertices from interval ``parameters`` and A/B entries over them (lmisafe.uncertainty).

    With ``vertices`` as well (the form a certificate embeds, see :meth:`Problem.to_dict`),
    the listed vertices are used as stored, after checking that the parameters generate them.
    """
    for key in ("A", "B"):
        if key not in sysd:
            raise c.fail(
                f"system.{key}",
                "a matrix of numbers or expressions over system.parameters",
                "nothing (missing)",
            )
    intervals = uncertainty.parse_intervals(
        sysd["parameters"], source=c.source, fld="system.parameters"
    )
    rows_a = _entry_rows(c, sysd["A"], "system.A")
    n = len(rows_a)
    if len(rows_a[0]) != n:
        raise c.fail("system.A", "a square matrix", f"shape ({n}, {len(rows_a[0])})")
    if n > LIMITS["states"]:
        raise c.fail("system.A", f"at most {LIMITS['states']} states", f"{n}")
    rows_b = _entry_rows(c, sysd["B"], "system.B")
    if len(rows_b) != n:
        raise c.fail("system.B", f"shape ({n}, n)", f"shape ({len(rows_b)}, {len(rows_b[0])})")
    if len(rows_b[0]) > LIMITS["inputs"]:
        raise c.fail("system.B", f"at most {LIMITS['inputs']} inputs", f"{len(rows_b[0])}")
    gen = uncertainty.expand(intervals, {"A": rows_a, "B": rows_b}, source=c.source)
    if strict and gen.offending:
        fld, _, body = gen.offending[0]
        raise InputError(
            body + " (--strict refuses vertices that may not cover the parameters)",
            source=c.source,
            field=fld,
        )
    As, Bs, vparams = list(gen.A), list(gen.B), gen.vertex_params
    if "vertices" in sysd:
        As, Bs, stored_params, _ = _system(c, {"vertices": sysd["vertices"]})
        _check_generated(c, gen, As, Bs, stored_params)
        vparams = stored_params or vparams
    meta = {
        "intervals": {iv.name: [iv.lo, iv.hi] for iv in gen.intervals},
        "A": copy.deepcopy(rows_a),
        "B": copy.deepcopy(rows_b),
        "warnings": list(gen.warnings),
        "notes": list(gen.notes),
    }
    return As, Bs, vparams, meta


def _check_generated(
    c: _Checker,
    gen: uncertainty.ParametricSystem,
    As: list[np.ndarray],
    Bs: list[np.ndarray],
    stored_params: Any,
) -> None:
    """Listed vertices must be those the parameters generate, to rounding: matched by their
    recorded ``params`` when every vertex has them (so key order does not matter), else by
    position in the documented order."""
    if len(As) != len(gen.A):
        raise c.fail(
            "system.vertices",
            f"the {len(gen.A)} vertices that system.parameters generate",
            f"{len(As)} vertices",
        )
    names = [iv.name for iv in gen.intervals]

    def key(p: Mapping[str, float]) -> tuple[float, ...] | None:
        return tuple(p[n] for n in names) if set(p) == set(names) else None

    index = {key(p): j for j, p in enumerate(gen.vertex_params)}
    for i in range(len(As)):
        j = i
        if stored_params is not None:
            k = key(stored_params[i])
            if k not in index:
                raise c.fail(
                    f"system.vertices[{i}].params",
                    "a corner of the box declared in system.parameters",
                    f"{stored_params[i]}",
                )
            j = index[k]
        for name, mine, theirs in (("A", As[i], gen.A[j]), ("B", Bs[i], gen.B[j])):
            if mine.shape != theirs.shape or not np.allclose(mine, theirs, rtol=1e-9, atol=1e-12):
                raise c.fail(
                    f"system.vertices[{i}].{name}",
                    f"the vertex that system.parameters give at {gen.vertex_params[j]}"
                    " (remove system.vertices to regenerate them)",
                    "a different matrix",
                )
    if stored_params is not None and len({key(p) for p in stored_params}) != len(As):
        raise c.fail("system.vertices", "each corner of the parameter box once", "a repeat")


def build_problem(
    data: Mapping[str, Any], source: str = "<problem>", *, strict: bool = False
) -> Problem:
    """Validate a raw problem mapping (as read from YAML or a certificate) into a Problem.

    ``strict``: a parametric system whose entries are not multi-affine is an error.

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
        raise c.fail("name", "a non-empty string", describe(name))
    description = top.get("description")
    if description is not None and not isinstance(description, str):
        raise c.fail("description", "a string", describe(description))

    As, Bs, vparams, parameters = _system(c, top["system"], strict)
    n, nu = As[0].shape[0], Bs[0].shape[1]

    state_signals = _signals(c, top.get("states"), "states", n, "states")
    input_signals = _signals(c, top.get("inputs"), "inputs", nu, "inputs")

    init = c.mapping(top["initial"], "initial", list(SCHEMA["initial"]))
    safe = c.mapping(top["safe"], "safe", list(SCHEMA["safe"]))
    H, h, polytope = _initial_set(c, init, n)
    S, s, faces, S_given = _safe_set(c, safe, n)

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

    loop, K = _loop(c, top, init, As, Bs)
    aw_input = None
    output_C = None
    if loop is not None:
        As, Bs = loop.vertices()
        if loop.Ec_design:
            aw_input = loop.aw_input()
        if loop.dynamic is None and loop.K_output is None:  # an output gain to design
            output_C = loop.C

    dd = c.mapping(top.get("design") or {}, "design", list(SCHEMA["design"]))
    defaults = DesignOptions()
    method = dd.get("method")
    if method == "auto":
        method = None
    elif method is not None and not isinstance(method, str):
        raise c.fail("design.method", "a method name", describe(method))
    formulation = dd.get("formulation")  # none (or auto): the registry chooses
    if formulation == "auto":
        formulation = None
    elif formulation is not None:
        formulation = c.choice(formulation, "design.formulation", FORMULATIONS)
    design = DesignOptions(
        method=method,
        objective=c.choice(dd.get("objective", defaults.objective), "design.objective", OBJECTIVES),
        formulation=formulation,
        sigma1=defaults.sigma1
        if dd.get("sigma1") == "auto"
        else c.number(dd.get("sigma1", defaults.sigma1), "design.sigma1", positive=True),
        sigma1_auto=dd.get("sigma1") == "auto",
        margin=c.number(dd.get("margin", defaults.margin), "design.margin", positive=True),
        input_bound=c.number(
            dd.get("input_bound", defaults.input_bound), "design.input_bound", positive=True
        ),
        y_max=c.number(dd.get("y_max", defaults.y_max), "design.y_max", positive=True),
        pieces=c.count(dd.get("pieces", defaults.pieces), "design.pieces"),
        gain_digits=None
        if dd.get("gain_digits") is None
        else c.count(dd["gain_digits"], "design.gain_digits", limit=17),
    )
    sd = c.mapping(top.get("solver") or {}, "solver", list(SCHEMA["solver"]))
    solver_name = c.choice(sd.get("name", "auto"), "solver.name", SOLVERS)
    _check_installed(c, solver_name)
    solver = SolverOptions(
        name=solver_name,
        fallback=c.boolean(sd.get("fallback", True), "solver.fallback"),
        verbose=c.boolean(sd.get("verbose", False), "solver.verbose"),
        time_limit=None
        if sd.get("time_limit") is None
        else c.number(sd["time_limit"], "solver.time_limit", positive=True),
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
        state_signals=state_signals,
        input_signals=input_signals,
        time=_time(c, top.get("time"), Ak=As, Bk=Bs),
        initial_polytope=polytope,
        safe_faces=faces,
        S_given=S_given,
        loop=loop,
        aw_input=aw_input,
        output_C=output_C,
        disturbance=_disturbance(c, top.get("disturbance"), Bs, vparams, parameters),
        performance=_performance(c, top.get("performance"), n, nu),
    )
    return prob


def _loop(
    c: _Checker,
    top: Mapping[str, Any],
    init: Mapping[str, Any],
    As: Sequence[np.ndarray],
    Bs: Sequence[np.ndarray],
) -> tuple[Loop | None, np.ndarray | None]:
    """The ``output``, ``controller`` and ``anti_windup`` sections (:mod:`lmisafe.model.loop`):
    ``(loop, K)``, the loop (None for full-state feedback without a dynamic controller) and
    the closed loop's given gain K~ (None when the gain is designed)."""
    n, nu = As[0].shape[0], Bs[0].shape[1]
    C = None
    if top.get("output") is not None:
        out = c.mapping(top["output"], "output", list(SCHEMA["output"]))
        if "C" not in out:
            raise c.fail("output.C", f"a matrix with {n} columns (y = C x)", "nothing (missing)")
        if not isinstance(out["C"], list) or any(
            isinstance(x, str) for row in out["C"] if isinstance(row, list) for x in row
        ):
            raise c.fail(
                "output.C",
                f"a matrix of numbers with {n} columns (constant: parameters in C "
                "are not supported)",
                describe(out["C"]),
            )
        C = c.matrix(out["C"], "output.C", (None, n))
        if np.linalg.matrix_rank(C) < C.shape[0]:
            raise c.fail(
                "output.C",
                "full row rank (no redundant measurement)",
                f"rank {np.linalg.matrix_rank(C)} for {C.shape[0]} rows",
            )
    ctl = {}
    if top.get("controller") is not None:
        ctl = c.mapping(top["controller"], "controller", list(SCHEMA["controller"]))
        if "K" in ctl and "dynamic" in ctl:
            raise c.fail("controller", "one of K (a static gain) or dynamic", "both")
        if not ctl:
            raise c.fail("controller", "K (a static gain) or dynamic", "nothing")
    Cy = np.eye(n) if C is None else C
    ny = Cy.shape[0]
    dynamic = None
    K_out = None
    K = None
    if "K" in ctl:
        if C is None:
            K = c.matrix(ctl["K"], "controller.K", (nu, n))
        else:
            K_out = c.matrix(ctl["K"], "controller.K", (nu, ny))
    if "dynamic" in ctl:
        dd = c.mapping(ctl["dynamic"], "controller.dynamic", list(SCHEMA["controller"]["dynamic"]))
        for key in ("Ac", "Bc", "Cc"):
            if key not in dd:
                raise c.fail(f"controller.dynamic.{key}", "a matrix", "nothing (missing)")
        Ac = c.matrix(dd["Ac"], "controller.dynamic.Ac", (None, None))
        nc = Ac.shape[0]
        if Ac.shape != (nc, nc):
            raise c.fail("controller.dynamic.Ac", "a square matrix", f"shape {Ac.shape}")
        Bc = c.matrix(dd["Bc"], "controller.dynamic.Bc", (nc, ny))
        Cc = c.matrix(dd["Cc"], "controller.dynamic.Cc", (nu, nc))
        Dc = (
            c.matrix(dd["Dc"], "controller.dynamic.Dc", (nu, ny))
            if dd.get("Dc") is not None
            else np.zeros((nu, ny))
        )
        dynamic = DynamicController(Ac, Bc, Cc, Dc)
    Ec, Ec_design = None, False
    if top.get("anti_windup") is not None:
        aw = c.mapping(top["anti_windup"], "anti_windup", list(SCHEMA["anti_windup"]))
        if dynamic is None:
            raise c.fail(
                "anti_windup", "a dynamic controller (controller.dynamic) to act on", "none"
            )
        if top.get("saturation") is None:
            raise c.fail("anti_windup", "a saturation section (anti-windup acts on it)", "none")
        if aw.get("Ec") == "design":
            Ec_design = True
        elif aw.get("Ec") is not None:
            Ec = c.matrix(aw["Ec"], "anti_windup.Ec", (dynamic.n_c, nu))
        else:
            raise c.fail("anti_windup.Ec", "design or a matrix", "nothing (missing)")
    start = init.get("controller", "zero")
    if start != "zero":
        raise c.fail(
            "initial.controller",
            "zero (the controller starts at rest, xc(0) = 0; a set on xc(0) is not supported)",
            describe(start),
        )
    if C is None and dynamic is None:
        return None, K
    if dynamic is None and "controller" in top and K_out is None:
        raise c.fail("controller", "K (the static output gain)", "nothing")
    loop = Loop(tuple(As), tuple(Bs), Cy, dynamic, K_out, Ec, Ec_design, output_given=C is not None)
    return loop, loop.gain()


def _performance(c: _Checker, raw: Any, n: int, nu: int) -> Performance | None:
    """The ``performance`` section (issue 29): z = Cz x + Dz sat(u), Cz (n_z x n_x) and Dz
    (n_z x n_u, default 0)."""
    from lmisafe.model.disturbance import Performance

    if raw is None:
        return None
    d = c.mapping(raw, "performance", list(SCHEMA["performance"]))
    if "Cz" not in d:
        raise c.fail("performance.Cz", f"a matrix with {n} columns (n_x)", "nothing (missing)")
    Cz = c.matrix(d["Cz"], "performance.Cz", (None, n))
    nz = Cz.shape[0]
    if nz > LIMITS["states"]:
        raise c.fail("performance.Cz", f"at most {LIMITS['states']} rows", f"{nz}")
    Dz = (
        np.zeros((nz, nu)) if d.get("Dz") is None else c.matrix(d["Dz"], "performance.Dz", (nz, nu))
    )
    return Performance(Cz=Cz, Dz=Dz)


def _disturbance(
    c: _Checker,
    raw: Any,
    Bs: Sequence[np.ndarray],
    vparams: Any,
    parameters: Mapping[str, Any] | None,
) -> Disturbance | None:
    """The ``disturbance`` section (issue 29, :mod:`lmisafe.model.disturbance`): ``E``
    (``input``: E_i = B_i, or an n_x x n_w matrix of numbers or, for a parametric system,
    expressions over its parameters, evaluated at each vertex), exactly one of ``energy``
    (delta > 0) and ``amplitude`` (wbar > 0), and the searched scalar of its class (``rho``
    in (0, 1) for energy, ``lambda`` > 0 for amplitude; ``auto`` or absent: searched)."""
    from lmisafe.model.disturbance import AMPLITUDE, ENERGY

    if raw is None:
        return None
    d = c.mapping(raw, "disturbance", list(SCHEMA["disturbance"]))
    n = Bs[0].shape[0]
    kinds = [k for k in (ENERGY, AMPLITUDE) if d.get(k) is not None]
    if len(kinds) != 1:
        raise c.fail(
            "disturbance",
            "exactly one of energy (delta: int w'w <= delta) and amplitude (wbar: w'w <= wbar^2)",
            ", ".join(kinds) if kinds else "none of them",
        )
    kind = kinds[0]
    level = c.number(d[kind], f"disturbance.{kind}", positive=True)
    if "E" not in d:
        raise c.fail("disturbance.E", "input or a matrix with n_x rows", "nothing (missing)")
    spec = d["E"]
    if isinstance(spec, str):
        if spec != "input":
            raise c.fail("disturbance.E", "input or a matrix with n_x rows", repr(spec))
        E = tuple(np.array(B, dtype=float) for B in Bs)
    else:
        E = _disturbance_matrix(c, spec, n, len(Bs), vparams, parameters)
    other = "lambda" if kind == ENERGY else "rho"
    if d.get(other) is not None:
        raise c.fail(
            f"disturbance.{other}",
            f"no {other} with a disturbance of class {kind} (rho: energy; lambda: amplitude)",
            repr(d[other]),
        )
    key = "rho" if kind == ENERGY else "lambda"
    scalar = None
    if d.get(key) is not None and d[key] != "auto":
        scalar = c.number(d[key], f"disturbance.{key}", positive=True)
        if kind == ENERGY and not scalar < 1:
            raise c.fail("disturbance.rho", "a level 0 < rho < 1 (or auto)", repr(d[key]))
    return Disturbance(kind=kind, level=level, E=E, spec=spec, scalar=scalar)


def _disturbance_matrix(
    c: _Checker,
    spec: Any,
    n: int,
    count: int,
    vparams: Any,
    parameters: Mapping[str, Any] | None,
) -> tuple[np.ndarray, ...]:
    """E as written: numbers (one matrix for every vertex), or expressions over the system's
    parameters evaluated at each vertex's values (the LMIs are affine in (A_i, B_i, E_i))."""
    from lmisafe.model.expressions import EvalFailure, compile_expression

    fld = "disturbance.E"
    rows = _entry_rows(c, spec, fld)
    if len(rows) != n:
        raise c.fail(fld, f"a matrix with {n} rows (n_x)", f"{len(rows)} rows")
    if len(rows[0]) > LIMITS["inputs"]:
        raise c.fail(fld, f"at most {LIMITS['inputs']} columns", f"{len(rows[0])}")
    if all(isinstance(x, int | float) and not isinstance(x, bool) for r in rows for x in r):
        E = c.matrix(spec, fld, (n, None))
        return tuple(E.copy() for _ in range(count))
    names = list((parameters or {}).get("intervals", {}))
    if not names or not vparams:
        raise c.fail(fld, "numbers (expressions need system.parameters)", "an expression")
    values = {k: np.array([vp[k] for vp in vparams], dtype=float) for k in names}
    out = np.zeros((count, n, len(rows[0])))
    for i, row in enumerate(rows):
        for j, entry in enumerate(row):
            where = f"{fld}[{i}][{j}]"
            expr = compile_expression(entry, names, field=where, source=c.source)
            try:
                out[:, i, j] = expr.evaluate(values, count)
            except EvalFailure as e:
                raise c.fail(where, "an expression defined at every vertex", e.why) from None
    if not np.all(np.isfinite(out)):
        raise c.fail(fld, "finite entries at every vertex", "a non-finite value")
    return tuple(out[k] for k in range(count))


def _time(
    c: _Checker, raw: Any, *, Ak: Sequence[np.ndarray] = (), Bk: Sequence[np.ndarray] = ()
) -> TimeModel:
    """The ``time`` section: ``kind`` continuous (default), discrete or sampled; ``step``
    T > 0, optional and informational for a discrete model, required for a sampled one (the
    hold period), refused for a continuous one (a continuous model has no step; ``lmisafe
    discretize --step T`` makes a discrete one)."""
    if raw is None:
        return TimeModel()
    t = c.mapping(raw, "time", list(SCHEMA["time"]))
    kind = c.choice(t.get("kind", "continuous"), "time.kind", TIME_KINDS)
    step = None
    if t.get("step") is not None:
        if kind == "continuous":
            raise c.fail(
                "time.step",
                "no step for time.kind continuous (a step belongs to a discrete or sampled "
                "model; lmisafe discretize --step T converts one)",
                repr(t["step"]),
            )
        step = c.number(t["step"], "time.step", positive=True)
    elif kind == "sampled":
        raise c.fail(
            "time.step",
            "the hold period T > 0 of a sampled model (time: {kind: sampled, step: T})",
            "nothing (missing)",
        )
    cover: dict[str, int | None] = {"degree": None, "grid": None}
    for key, limit in (("degree", MAX_SAMPLED_DEGREE), ("grid", MAX_SAMPLED_GRID)):
        if t.get(key) is None:
            continue
        if kind != "sampled":
            raise c.fail(f"time.{key}", f"no {key} for time.kind {kind} (a sampled model's)", "")
        cover[key] = c.count(t[key], f"time.{key}", limit=limit)
    if kind == "sampled" and (cover["degree"] is None or cover["grid"] is None) and Ak:
        from lmisafe.model.sampled import default_rule

        assert step is not None
        deg, grid = default_rule(Ak, Bk, step)
        cover["degree"] = cover["degree"] or deg
        cover["grid"] = cover["grid"] or grid
    return TimeModel(kind=kind, step=step, degree=cover["degree"], grid=cover["grid"])
