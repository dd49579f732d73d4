"""Interval parameters -> the vertices of the polytope (1), and a check that they cover.

A parametric system file declares uncertain parameters by intervals and writes the entries of
A and B as numbers or expressions over them::

    system:
      parameters: {m: [0.5, 1.5], Ke: [0.5, 1.5], Kv: [0.5, 1.5]}
      A: [[0, 1], ["-Ke/m", "-Kv/m"]]
      B: [[0], ["1/m"]]

:func:`expand` evaluates the entries at all 2^k corners of the parameter box (k = the number
of parameters with lo < hi; a parameter with lo = hi is a constant).  **Vertex order**:
parameters in the order they are declared, the first one varying slowest and the last one
fastest, each taking its lower bound before its upper bound (binary counting with the first
parameter as the most significant digit, 0 = lo, 1 = hi) -- the order of
``problems/example2.yaml``.

Why corners suffice, and when they do not: the polytope spanned by the corner matrices holds
(A(theta), B(theta)) for every theta in the box when every entry is *multi-affine* (affine in
each parameter when the others are held fixed), because a multi-affine function is the
convex combination of its corner values with the weights prod_j (1 - t_j or t_j).  Otherwise
the corners can miss part of the range ((k - 1.5)**2 on k in [1, 2] is 0 at k = 1.5, 1/4 at
both corners).  :func:`expand` therefore checks each entry numerically (each edge midpoint and
quarter points against the interpolation of the end corners, along edges and along lines
through interior points) and symbolically (the entry as a Laurent polynomial in the
parameters, when it is one), and returns a warning per (entry, parameter) that is not affine.

The one exception it proves rather than warns about: a parameter p that enters *every* entry
only through one power q = p**e (exponents of p in {0, e}, e.g. e = -1: only through 1/m) with
p**e monotone on the interval.  Then the entries are multi-affine in q, q's interval has the
images of p's corners as its corners, and the same vertices are exactly right.  The paper's
Example 2 is this case: A and B depend on m only through 1/m, and 1/m maps [0.5, 1.5] onto
[2/3, 2].

Expressions are untrusted input, parsed by :func:`compile_expression` with :mod:`ast` and an
allow-list -- never ``eval``/``exec``: numbers, declared parameter names, ``+ - * / **``,
unary minus/plus, parentheses and ``sqrt(...)``; nothing else (no attribute access, calls,
subscripts, strings, comprehensions, lambdas).  Work is bounded: at most
``EXPR_LIMITS["length"]`` characters, nesting depth ``EXPR_LIMITS["depth"]``, exponents of
absolute value at most ``EXPR_LIMITS["exponent"]``, every intermediate value finite.  Each
refusal is an :class:`~lmisafe.errors.InputError` naming the entry (``system.A[1][0]``) and
why.

References
----------
Lacerda & Silva, polytopic model (1)-(4) and Example 2, eq. (31).
"""

from __future__ import annotations

import ast
import itertools
import keyword
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Any

import numpy as np

from lmisafe.errors import InputError

__all__ = [
    "EXPR_LIMITS",
    "FUNCTIONS",
    "PARAMETER_LIMITS",
    "Expression",
    "Interval",
    "ParametricSystem",
    "box_corners",
    "compile_expression",
    "expand",
]

#: Bounds on one expression (checked before any evaluation).
EXPR_LIMITS = {"length": 256, "depth": 32, "exponent": 64}
#: Bounds on the parameter declaration: ``uncertain`` = parameters with lo < hi (2^12 = 4096
#: vertices, the vertex limit of a problem file); ``declared`` counts constants too.
PARAMETER_LIMITS = {"uncertain": 12, "declared": 64}
#: The functions an expression may call (added deliberately, one by one).
FUNCTIONS = {"sqrt": np.sqrt}

_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]{0,31}$")
_OPS = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/", ast.Pow: "**"}
_ALLOWED = "numbers, parameter names, + - * / **, parentheses and sqrt(...)"
# Line fractions t at which the numerical check compares f(lo + t (hi - lo)) with the
# interpolation (1 - t) f(lo) + t f(hi): the edge midpoint, the quarter points, and two
# irrational fractions (1/pi, the golden-ratio conjugate) that a hand-made entry is unlikely
# to vanish at (a product of (m - t_k) factors can be zero at every rational test point).
_FRACTIONS = (0.5, 0.25, 0.75, 0.3183098861837907, 0.6180339887498949)
_MAX_BASES = 64  # corners of the other parameters used as line bases (all when fewer)
_INTERIOR_BASES = 3
_RTOL = 1e-9
# Bounds on the symbolic (Laurent polynomial) form; beyond them it is not attempted.
_MAX_TERMS = 256
_MAX_BITS = 4096


# --------------------------------------------------------------------------- parameters


@dataclass(frozen=True)
class Interval:
    """A declared parameter ``name`` in ``[lo, hi]`` (a constant when ``lo == hi``)."""

    name: str
    lo: float
    hi: float

    @property
    def uncertain(self) -> bool:
        return self.lo < self.hi


def box_corners(intervals: Sequence[Interval]) -> list[dict[str, float]]:
    """The 2^k corners of the parameter box, in the documented vertex order.

    Parameters in declaration order, the first varying slowest, each lower bound before its
    upper bound; a constant (lo = hi) takes its one value in every corner.
    """
    choices = [(iv.lo, iv.hi) if iv.uncertain else (iv.lo,) for iv in intervals]
    names = [iv.name for iv in intervals]
    return [dict(zip(names, combo, strict=True)) for combo in itertools.product(*choices)]


# --------------------------------------------------------------------------- expressions


class _Refused(Exception):
    """An expression refused while parsing or evaluating (converted to InputError)."""


class _EvalFailure(Exception):
    def __init__(self, why: str, index: int) -> None:
        super().__init__(why)
        self.why = why
        self.index = index


_Laurent = dict[tuple[tuple[str, int], ...], Fraction]


@dataclass(frozen=True)
class Expression:
    """One checked entry of A or B: a number or an allow-listed expression tree.

    Attributes
    ----------
    text : str
        The entry as written (numbers as ``repr``).
    names : frozenset of str
        The parameter names it uses.
    """

    text: str
    tree: ast.expr
    names: frozenset[str]

    def evaluate(self, values: Mapping[str, np.ndarray], size: int) -> np.ndarray:
        """The entry at ``size`` points (``values[name]`` of shape ``(size,)``).

        Raises ``_EvalFailure`` (why, first bad point) on a non-finite or non-real result.
        """
        with np.errstate(all="ignore"):
            out = _eval(self.tree, values, size)
        return np.broadcast_to(out, (size,)).astype(float, copy=True)

    def laurent(self, constants: Mapping[str, float]) -> _Laurent | None:
        """The entry as a Laurent polynomial in the uncertain parameters, exact rational
        coefficients (constants substituted), or ``None`` when it is not one (sqrt, division
        by a sum) or is too large to expand."""
        try:
            return _laurent(self.tree, constants)
        except _GiveUp:
            return None


def _nodes_depth(tree: ast.Expression) -> int:
    """Nesting depth of the sub-expressions (``m`` is 1, ``-m`` 2, ``-(m + 1)`` 3)."""
    deepest, stack = 0, [(tree.body, 1)]
    while stack:
        node, d = stack.pop()
        deepest = max(deepest, d)
        if deepest > EXPR_LIMITS["depth"]:
            return deepest
        stack.extend(
            (child, d + 1) for child in ast.iter_child_nodes(node) if isinstance(child, ast.expr)
        )
    return deepest


def _check_tree(node: ast.AST, names: Sequence[str], used: set[str]) -> None:
    """Refuse anything outside the allow-list (recursion depth bounded by the depth check)."""
    if isinstance(node, ast.Expression):
        _check_tree(node.body, names, used)
    elif isinstance(node, ast.Constant):
        v = node.value
        if isinstance(v, bool) or not isinstance(v, int | float):
            kind = "text" if isinstance(v, str | bytes) else type(v).__name__
            raise _Refused(f"{kind} {_short(repr(v))} is not allowed (only {_ALLOWED})")
        try:
            x = float(v)
        except OverflowError:
            raise _Refused("a number too large") from None
        if not math.isfinite(x):
            raise _Refused(f"the number {_short(repr(v))} is not finite")
    elif isinstance(node, ast.Name):
        if node.id not in names:
            if node.id in FUNCTIONS:
                raise _Refused(f"{node.id} is a function: write {node.id}(...)")
            declared = ", ".join(names) if names else "none"
            raise _Refused(
                f"unknown name {node.id!r} (declared parameters: {declared}; "
                f"an expression may use only {_ALLOWED})"
            )
        used.add(node.id)
    elif isinstance(node, ast.BinOp):
        if type(node.op) not in _OPS:
            hint = "; write ** for a power" if isinstance(node.op, ast.BitXor) else ""
            raise _Refused(
                f"the operator {type(node.op).__name__} is not allowed (only + - * / **){hint}"
            )
        _check_tree(node.left, names, used)
        _check_tree(node.right, names, used)
    elif isinstance(node, ast.UnaryOp):
        if not isinstance(node.op, ast.USub | ast.UAdd):
            raise _Refused(f"the operator {type(node.op).__name__} is not allowed")
        _check_tree(node.operand, names, used)
    elif isinstance(node, ast.Call):
        func = node.func
        if not isinstance(func, ast.Name) or func.id not in FUNCTIONS:
            what = func.id if isinstance(func, ast.Name) else "this expression"
            if isinstance(func, ast.Attribute):
                what = "a method (a.b(...))"
            raise _Refused(
                f"calling {what} is not allowed (the only function is "
                + ", ".join(f"{f}(...)" for f in FUNCTIONS)
                + ")"
            )
        if node.keywords or len(node.args) != 1 or isinstance(node.args[0], ast.Starred):
            raise _Refused(f"{func.id}(...) takes exactly one argument")
        _check_tree(node.args[0], names, used)
    else:
        what = {
            ast.Attribute: "attribute access (a.b)",
            ast.Subscript: "indexing (a[i])",
            ast.Lambda: "a lambda",
            ast.ListComp: "a comprehension",
            ast.SetComp: "a comprehension",
            ast.DictComp: "a comprehension",
            ast.GeneratorExp: "a comprehension",
            ast.Compare: "a comparison",
            ast.BoolOp: "and/or",
            ast.IfExp: "if/else",
            ast.NamedExpr: "an assignment (:=)",
            ast.JoinedStr: "an f-string",
            ast.List: "a list",
            ast.Tuple: "a tuple",
            ast.Dict: "a mapping",
            ast.Set: "a set",
        }.get(type(node), type(node).__name__)
        raise _Refused(f"{what} is not allowed (only {_ALLOWED})")


def _short(text: str, n: int = 40) -> str:
    return text if len(text) <= n else text[: n - 3] + "..."


def compile_expression(
    entry: Any, names: Sequence[str], *, field: str, source: str | None = None
) -> Expression:
    """Check one matrix entry (a number or an expression string) against the allow-list.

    Parameters
    ----------
    entry : int, float or str
        As read from the problem file.
    names : sequence of str
        The declared parameter names (the only names an expression may use).
    field, source : str
        Where the entry comes from, for the error message (``system.A[1][0]``, the file).

    Raises
    ------
    InputError
        Naming the entry and why (not a number or expression, too long, too deep, a
        construct outside the allow-list, an unknown name).
    """

    def refuse(why: str) -> InputError:
        return InputError(why, source=source, field=field)

    if isinstance(entry, bool) or not isinstance(entry, int | float | str):
        kind = "a boolean" if isinstance(entry, bool) else type(entry).__name__
        if entry is None:
            kind = "nothing (null)"
        elif isinstance(entry, list | dict):
            kind = "a list" if isinstance(entry, list) else "a mapping"
        raise refuse(f"expected a number or an expression string but found {kind}")
    if not isinstance(entry, str):  # a YAML number: no parsing needed
        try:
            x = float(entry)
        except OverflowError:
            raise refuse("expected a finite number but found a number too large") from None
        if not math.isfinite(x):
            raise refuse(f"expected a finite number but found {entry!r}")
        return Expression(text=repr(entry), tree=ast.Constant(x), names=frozenset())
    text = entry
    if len(text) > EXPR_LIMITS["length"]:
        raise refuse(
            f"the expression is {len(text)} characters long, over the limit of "
            f"{EXPR_LIMITS['length']}"
        )
    text = text.strip()
    if not text:
        raise refuse("expected a number or an expression but found an empty string")
    try:
        tree = ast.parse(text, mode="eval")
    except SyntaxError as e:
        raise refuse(f"{_short(text)!r} is not a valid expression ({e.msg})") from None
    except (ValueError, RecursionError, MemoryError):
        raise refuse(f"{_short(text)!r} is not a valid expression") from None
    if _nodes_depth(tree) > EXPR_LIMITS["depth"]:
        raise refuse(f"the expression is nested deeper than {EXPR_LIMITS['depth']} levels")
    used: set[str] = set()
    try:
        _check_tree(tree, names, used)
    except _Refused as e:
        raise refuse(f"{_short(text)!r}: {e}") from None
    return Expression(text=text, tree=tree.body, names=frozenset(used))


def _number(node: ast.Constant) -> float:
    """A checked numeric constant as a float (the allow-list admits only int and float)."""
    assert isinstance(node.value, int | float)
    return float(node.value)


def _fail_at(mask: np.ndarray, why: str) -> _EvalFailure:
    return _EvalFailure(why, int(np.flatnonzero(np.broadcast_to(mask, mask.shape))[0]))


def _eval(node: ast.expr, values: Mapping[str, np.ndarray], size: int) -> np.ndarray:
    """Evaluate a checked tree on float arrays; every intermediate value must be finite."""
    if isinstance(node, ast.Constant):
        return np.asarray(_number(node))
    if isinstance(node, ast.Name):
        return values[node.id]
    if isinstance(node, ast.UnaryOp):
        x = _eval(node.operand, values, size)
        return -x if isinstance(node.op, ast.USub) else x
    if isinstance(node, ast.Call):
        x = _eval(node.args[0], values, size)
        bad = x < 0
        if np.any(bad):
            raise _fail_at(np.broadcast_to(bad, (size,)), "takes the square root of a negative")
        return np.asarray(FUNCTIONS["sqrt"](x))
    assert isinstance(node, ast.BinOp)
    a = _eval(node.left, values, size)
    b = _eval(node.right, values, size)
    if isinstance(node.op, ast.Add):
        r = a + b
    elif isinstance(node.op, ast.Sub):
        r = a - b
    elif isinstance(node.op, ast.Mult):
        r = a * b
    elif isinstance(node.op, ast.Div):
        zero = np.broadcast_to(b == 0, (size,))
        if np.any(zero):
            raise _fail_at(zero, "divides by zero")
        r = a / b
    else:
        big = np.broadcast_to(np.abs(b) > EXPR_LIMITS["exponent"], (size,))
        if np.any(big):
            e = float(np.broadcast_to(b, (size,))[np.flatnonzero(big)[0]])
            raise _fail_at(
                big,
                f"has the exponent {e:.6g}, larger than {EXPR_LIMITS['exponent']} "
                "in absolute value",
            )
        bb = np.broadcast_to(b, (size,))
        aa = np.broadcast_to(a, (size,))
        zero = (aa == 0) & (bb < 0)
        if np.any(zero):
            raise _fail_at(zero, "divides by zero (0 to a negative power)")
        frac = (aa < 0) & (bb != np.round(bb))
        if np.any(frac):
            raise _fail_at(frac, "is not a real number (a negative number to a fractional power)")
        r = np.power(a, b)
    r = np.asarray(r)
    bad = ~np.isfinite(np.broadcast_to(r, (size,)))
    if np.any(bad):
        raise _fail_at(bad, "overflows (a value too large for a float)")
    return r


# --------------------------------------------------------------------------- symbolic form


class _GiveUp(Exception):
    pass


def _lcheck(p: _Laurent) -> _Laurent:
    if len(p) > _MAX_TERMS:
        raise _GiveUp
    for mono, c in p.items():
        if c.numerator.bit_length() + c.denominator.bit_length() > _MAX_BITS:
            raise _GiveUp
        if any(abs(e) > EXPR_LIMITS["exponent"] for _, e in mono):
            raise _GiveUp
    return p


def _lmul(p: _Laurent, q: _Laurent) -> _Laurent:
    if len(p) * len(q) > 4 * _MAX_TERMS:
        raise _GiveUp
    out: dict[tuple[tuple[str, int], ...], Fraction] = {}
    for m1, c1 in p.items():
        for m2, c2 in q.items():
            exps = dict(m1)
            for name, e in m2:
                exps[name] = exps.get(name, 0) + e
            mono = tuple(sorted((n, e) for n, e in exps.items() if e))
            out[mono] = out.get(mono, Fraction(0)) + c1 * c2
    return _lcheck({m: c for m, c in out.items() if c})


def _ladd(p: _Laurent, q: _Laurent, sign: int = 1) -> _Laurent:
    out = dict(p)
    for m, c in q.items():
        out[m] = out.get(m, Fraction(0)) + sign * c
    return _lcheck({m: c for m, c in out.items() if c})


def _laurent(node: ast.expr, constants: Mapping[str, float]) -> _Laurent:
    if isinstance(node, ast.Constant):
        c = Fraction(_number(node))
        return {(): c} if c else {}
    if isinstance(node, ast.Name):
        if node.id in constants:
            c = Fraction(constants[node.id])
            return {(): c} if c else {}
        return {((node.id, 1),): Fraction(1)}
    if isinstance(node, ast.UnaryOp):
        x = _laurent(node.operand, constants)
        return {m: -c for m, c in x.items()} if isinstance(node.op, ast.USub) else x
    if isinstance(node, ast.BinOp):
        a = _laurent(node.left, constants)
        b = _laurent(node.right, constants)
        if isinstance(node.op, ast.Add | ast.Sub):
            return _ladd(a, b, 1 if isinstance(node.op, ast.Add) else -1)
        if isinstance(node.op, ast.Mult):
            return _lmul(a, b)
        if isinstance(node.op, ast.Div):
            return _lmul(a, _linverse(b))
        if isinstance(node.op, ast.Pow):
            if not b:
                return {(): Fraction(1)}
            if len(b) != 1 or () not in b or b[()].denominator != 1:
                raise _GiveUp  # not a constant integer exponent
            e = int(b[()])
            if abs(e) > EXPR_LIMITS["exponent"]:
                raise _GiveUp
            base = a if e >= 0 else _linverse(a)
            out: _Laurent = {(): Fraction(1)}
            for _ in range(abs(e)):
                out = _lmul(out, base)
            return out
    if isinstance(node, ast.Call):  # sqrt: only of a constant (taken at float precision)
        x = _laurent(node.args[0], constants)
        if set(x) <= {()} and x.get((), 0) >= 0:
            c = Fraction(math.sqrt(x.get((), Fraction(0))))
            return {(): c} if c else {}
    raise _GiveUp  # sqrt of a parameter: not a Laurent polynomial


def _linverse(p: _Laurent) -> _Laurent:
    if len(p) != 1:
        raise _GiveUp  # division by zero or by a sum: not a Laurent polynomial
    ((mono, c),) = p.items()
    return _lcheck({tuple((n, -e) for n, e in mono): 1 / c})


def _exponents(p: _Laurent, name: str) -> set[int]:
    return {dict(mono).get(name, 0) for mono in p}


# --------------------------------------------------------------------------- expansion


@dataclass(frozen=True)
class ParametricSystem:
    """The vertices generated from interval parameters, and what the checks found.

    Attributes
    ----------
    A, B : tuple of ndarray
        The vertex matrices, in the documented corner order.
    vertex_params : tuple of dict
        Each vertex's parameter values (constants included).
    intervals : tuple of Interval
    warnings : tuple of str
        One per (entry, parameter) that is not affine: the corners may not cover the box.
    notes : tuple of str
        Facts proven about coverage (a parameter entering only through one monotone power).
    offending : tuple of (str, str, str)
        (entry field, parameter, message without the field) behind each warning, for
        ``--strict``.
    """

    A: tuple[np.ndarray, ...]
    B: tuple[np.ndarray, ...]
    vertex_params: tuple[dict[str, float], ...]
    intervals: tuple[Interval, ...]
    warnings: tuple[str, ...] = ()
    notes: tuple[str, ...] = ()
    offending: tuple[tuple[str, str, str], ...] = field(default=())


def parse_intervals(raw: Any, *, source: str | None = None, fld: str) -> tuple[Interval, ...]:
    """Check a ``parameters`` mapping ``name: [lo, hi]`` (or ``name: value``, a constant).

    Bounds are numbers or constant expressions (``"1/1.5"``).  ``lo > hi``, a bad name, more
    than ``PARAMETER_LIMITS`` parameters are :class:`InputError`.
    """

    def fail(where: str, expected: str, found: str) -> InputError:
        return InputError("", source=source, field=where, expected=expected, found=found)

    if not isinstance(raw, dict) or not raw:
        found = "an empty mapping" if isinstance(raw, dict) else type(raw).__name__
        raise fail(fld, "a mapping of parameters, name: [lo, hi]", found)
    if len(raw) > PARAMETER_LIMITS["declared"]:
        raise fail(fld, f"at most {PARAMETER_LIMITS['declared']} parameters", f"{len(raw)}")
    out = []
    for name, value in raw.items():
        where = f"{fld}.{name}"
        if (
            not isinstance(name, str)
            or not _NAME.match(name)
            or keyword.iskeyword(name)
            or name in FUNCTIONS
        ):
            raise fail(
                where,
                "a parameter name: a letter, then letters, digits or _ (at most 32, "
                "not a Python keyword or " + ", ".join(FUNCTIONS) + ")",
                _short(repr(name)),
            )
        bounds = value if isinstance(value, list) else [value, value]
        if len(bounds) != 2:
            raise fail(where, "an interval [lo, hi] (two numbers) or one number", repr(value))
        lo, hi = (_constant(b, field=f"{where}[{i}]", source=source) for i, b in enumerate(bounds))
        if lo > hi:
            raise fail(where, "an interval with lo <= hi", f"[{lo:.6g}, {hi:.6g}]")
        out.append(Interval(name, lo, hi))
    k = sum(iv.uncertain for iv in out)
    if k > PARAMETER_LIMITS["uncertain"]:
        raise fail(
            fld,
            f"at most {PARAMETER_LIMITS['uncertain']} uncertain parameters "
            f"({2 ** PARAMETER_LIMITS['uncertain']} vertices)",
            f"{k} uncertain parameters, which would give {2**k} vertices",
        )
    return tuple(out)


def _constant(entry: Any, *, field: str, source: str | None) -> float:
    expr = compile_expression(entry, (), field=field, source=source)
    try:
        return float(expr.evaluate({}, 1)[0])
    except _EvalFailure as e:
        raise InputError(f"{expr.text!r} {e.why}", source=source, field=field) from None


def _where(intervals: Sequence[Interval], values: Mapping[str, np.ndarray], i: int) -> str:
    parts = [f"{iv.name} = {float(values[iv.name][i]):.6g}" for iv in intervals if iv.uncertain]
    return "at " + ", ".join(parts) if parts else "for the given constants"


def _evaluate(
    expr: Expression,
    values: Mapping[str, np.ndarray],
    size: int,
    intervals: Sequence[Interval],
    fld: str,
    source: str | None,
) -> np.ndarray:
    try:
        return expr.evaluate(values, size)
    except _EvalFailure as e:
        raise InputError(
            f"{expr.text!r} {e.why} {_where(intervals, values, e.index)}, inside the "
            "declared parameter box; the system must be defined for every parameter value",
            source=source,
            field=fld,
        ) from None


def _check_points(
    intervals: Sequence[Interval],
) -> tuple[dict[str, np.ndarray], dict[str, tuple[int, int, int]]]:
    """Points for the numerical multi-affinity check.

    For each uncertain parameter p: line bases (the corners of the other parameters, all
    when at most ``_MAX_BASES``, else a fixed sample; plus ``_INTERIOR_BASES`` interior
    points), and on each base line the points p = lo, hi, and lo + t (hi - lo) for t in
    ``_FRACTIONS``.  Returns the coordinates and, per parameter, (offset, bases, points per
    line).
    """
    unc = [iv for iv in intervals if iv.uncertain]
    rng = np.random.default_rng(20240531)  # fixed: the check is reproducible
    per_line = 2 + len(_FRACTIONS)
    cols: dict[str, list[np.ndarray]] = {iv.name: [] for iv in intervals}
    layout: dict[str, tuple[int, int, int]] = {}
    offset = 0
    for iv in unc:
        others = [o for o in unc if o.name != iv.name]
        ncorner = 2 ** len(others)
        if ncorner <= _MAX_BASES:
            combos = list(itertools.product((0.0, 1.0), repeat=len(others)))
            bits = np.array(combos, dtype=float).reshape(ncorner, len(others))
        else:
            bits = rng.integers(0, 2, size=(_MAX_BASES, len(others))).astype(float)
        interior = rng.uniform(0.1, 0.9, size=(_INTERIOR_BASES, len(others)))
        frac = np.vstack([bits, interior])  # (bases, len(others)) fractions of each interval
        nb = frac.shape[0]
        t = np.array([0.0, 1.0, *_FRACTIONS])
        for j, o in enumerate(others):
            cols[o.name].append(np.repeat(o.lo + frac[:, j] * (o.hi - o.lo), per_line))
        cols[iv.name].append(np.tile(iv.lo + t * (iv.hi - iv.lo), nb))
        for c in intervals:
            if not c.uncertain:
                cols[c.name].append(np.full(nb * per_line, c.lo))
        layout[iv.name] = (offset, nb, per_line)
        offset += nb * per_line
    values = {
        name: (np.concatenate(parts) if parts else np.zeros(0)) for name, parts in cols.items()
    }
    return values, layout


def _fmt(x: float) -> str:
    return f"{x + 0.0:.6g}"  # + 0.0: no "-0"


def _interval_text(iv: Interval) -> str:
    return f"[{_fmt(iv.lo)}, {_fmt(iv.hi)}]"


def _power_name(name: str, e: int) -> str:
    if e == -1:
        return f"1/{name}"
    if e < 0:
        return f"1/{name}**{-e}"
    return f"{name}**{e}"


def _monotone_power(iv: Interval, e: int) -> bool:
    """Is p -> p**e monotone (and defined) on [lo, hi]?"""
    if e < 0:
        return iv.lo > 0 or iv.hi < 0
    if e % 2 == 0:
        return iv.lo >= 0 or iv.hi <= 0
    return True


def expand(
    intervals: Sequence[Interval],
    matrices: Mapping[str, Sequence[Sequence[Any]]],
    *,
    source: str | None = None,
    prefix: str = "system",
) -> ParametricSystem:
    """Evaluate the A and B entries at every corner of the parameter box, and check coverage.

    Parameters
    ----------
    intervals : sequence of Interval
        From :func:`parse_intervals`.
    matrices : mapping
        ``{"A": rows, "B": rows}``, each entry a number or an expression string (shapes
        already checked by the caller).
    source, prefix : str
        For messages: the file, and the field prefix (``system`` -> ``system.A[1][0]``).

    Returns
    -------
    ParametricSystem
        Vertices in the documented order, and the coverage warnings / notes.

    Raises
    ------
    InputError
        An entry refused by :func:`compile_expression`, or undefined somewhere in the box.
    """
    names = [iv.name for iv in intervals]
    constants = {iv.name: iv.lo for iv in intervals if not iv.uncertain}
    unc = [iv for iv in intervals if iv.uncertain]
    corners = box_corners(intervals)
    nv = len(corners)
    vvals = {n: np.array([c[n] for c in corners], dtype=float) for n in names}
    cvals, layout = _check_points(intervals)
    ncheck = len(next(iter(cvals.values()))) if cvals else 0

    exprs: dict[str, Expression] = {}
    out: dict[str, np.ndarray] = {}
    for key, rows in matrices.items():
        arr = np.zeros((nv, len(rows), len(rows[0])))
        for i, row in enumerate(rows):
            for j, entry in enumerate(row):
                fld = f"{prefix}.{key}[{i}][{j}]"
                ex = compile_expression(entry, names, field=fld, source=source)
                exprs[fld] = ex
                arr[:, i, j] = _evaluate(ex, vvals, nv, intervals, fld, source)
        out[key] = arr

    # Numerical check: per entry and uncertain parameter it uses, the interpolation error on
    # every check line, relative to the entry's magnitude over the box.
    witness: dict[tuple[str, str], str] = {}
    for fld, ex in exprs.items():
        used = [iv for iv in unc if iv.name in ex.names]
        if not used:
            continue
        vals = _evaluate(ex, cvals, ncheck, intervals, fld, source)
        scale = float(np.max(np.abs(vals))) if vals.size else 0.0
        for iv in used:
            off, nb, per = layout[iv.name]
            lines = vals[off : off + nb * per].reshape(nb, per)
            f0, f1 = lines[:, :1], lines[:, 1:2]
            t = np.array(_FRACTIONS)
            err = lines[:, 2:] - ((1 - t) * f0 + t * f1)
            if np.max(np.abs(err)) > _RTOL * scale:
                b = int(np.argmax(np.max(np.abs(err), axis=1)))
                k = int(np.argmax(np.abs(lines[b, 2:] - ((1 - t) * f0[b] + t * f1[b]))))
                row0 = off + b * per
                pt = {iv2.name: cvals[iv2.name][row0 + 2 + k] for iv2 in unc}
                at = ", ".join(f"{n} = {_fmt(v)}" for n, v in pt.items())
                tk = _FRACTIONS[k]
                witness[(fld, iv.name)] = (
                    f"at {at} it is {_fmt(lines[b, 2 + k])}, but interpolating its values at "
                    f"{iv.name} = {_fmt(iv.lo)} and {iv.name} = {_fmt(iv.hi)} gives "
                    f"{_fmt((1 - tk) * lines[b, 0] + tk * lines[b, 1])}"
                )

    # Symbolic check (exact, when the entry is a Laurent polynomial in the parameters).
    sym = {fld: ex.laurent(constants) for fld, ex in exprs.items() if ex.names}
    for fld, p in sym.items():
        if p is None:
            continue
        for iv in unc:
            e_set = _exponents(p, iv.name)
            if any(e < 0 for e in e_set) and iv.lo <= 0 <= iv.hi:
                raise InputError(
                    f"{exprs[fld].text!r} divides by {iv.name}, which is 0 inside its interval "
                    f"{_interval_text(iv)}; the system must be defined for every parameter value",
                    source=source,
                    field=fld,
                )

    warnings: list[str] = []
    notes: list[str] = []
    offending: list[tuple[str, str, str]] = []
    nverts = f"{nv} vertices" if nv != 1 else "1 vertex"
    for iv in unc:
        users = [fld for fld, ex in exprs.items() if iv.name in ex.names]
        bad = []
        for fld in users:
            p = sym.get(fld)
            # The exact symbolic form decides when there is one (a numerical witness against
            # it can only be rounding); otherwise the numerical check decides.
            if p is not None:
                if not _exponents(p, iv.name) <= {0, 1}:
                    bad.append(fld)
            elif (fld, iv.name) in witness:
                bad.append(fld)
        if not users:
            notes.append(
                f"parameter {iv.name} is declared with an interval but no entry of A or B uses "
                f"it; the {nverts} come in identical pairs (declare it as one number instead)"
            )
            continue
        if not bad:
            continue
        # The provable exception: every entry depends on the parameter only through one power.
        powers: set[int] = set()
        provable = True
        for fld in users:
            p = sym.get(fld)
            if p is None:
                provable = False
                break
            powers |= _exponents(p, iv.name) - {0}
        if provable and len(powers) == 1:
            (e,) = powers
            if e != 1 and _monotone_power(iv, e):
                q = _power_name(iv.name, e)
                qa, qb = sorted((iv.lo**e, iv.hi**e))
                notes.append(
                    f"the entries are not affine in {iv.name}, but every entry depends on "
                    f"{iv.name} only through q = {q}, in which they are multi-affine; q is "
                    f"monotone on {_interval_text(iv)} and maps its ends to the ends of "
                    f"[{_fmt(qa)}, {_fmt(qb)}], so the {nverts} cover every {iv.name} in "
                    f"{_interval_text(iv)}"
                )
                continue
        for fld in bad:
            body = _warning(exprs[fld], iv, witness.get((fld, iv.name)), sym.get(fld), sym, users)
            offending.append((fld, iv.name, body))
            warnings.append(f"{fld}: {body}")
    return ParametricSystem(
        A=tuple(out["A"]),
        B=tuple(out["B"]),
        vertex_params=tuple(corners),
        intervals=tuple(intervals),
        warnings=tuple(warnings),
        notes=tuple(notes),
        offending=tuple(offending),
    )


def _warning(
    ex: Expression,
    iv: Interval,
    witness: str | None,
    p: _Laurent | None,
    sym: Mapping[str, _Laurent | None],
    users: Sequence[str],
) -> str:
    """The coverage warning for one entry, in words, with a suggested fix."""
    head = f"{ex.text!r} is not affine in {iv.name}"
    head += f" ({witness})" if witness else f" (it has a power of {iv.name} other than 1)"
    why = (
        f"; the vertices (the system at the corners of the parameter box) then need not "
        f"contain its values in between, so a certificate may not hold for every {iv.name} "
        f"in {_interval_text(iv)}"
    )
    powers = (_exponents(p, iv.name) - {0}) if p is not None else None
    all_powers: set[int] = set()
    for u in users:
        pu = sym.get(u)
        if pu is not None:
            all_powers |= _exponents(pu, iv.name) - {0}
    analysed = all(sym.get(u) is not None for u in users)  # else: entries we cannot read
    if powers is not None and len(powers) == 1 and len(all_powers) > 1:
        (e,) = powers
        fix = (
            f". Fix: the entries use {iv.name} through different powers "
            f"({', '.join(_power_name(iv.name, x) for x in sorted(all_powers))}); declare a "
            f"separate parameter for each (e.g. q = {_power_name(iv.name, e)} with the interval "
            "it spans) and write the entries with them: the larger box covers every value"
        )
    elif powers is not None and len(powers) == 1 and analysed:
        (e,) = powers
        fix = (
            f". Fix: {_power_name(iv.name, e)} is not monotone on {_interval_text(iv)}, so its "
            "corners miss its range; split the interval at 0, or declare a parameter for it "
            "with an interval that contains its range"
        )
    else:
        fix = (
            f". Fix: declare a new parameter for the part of {ex.text!r} that is not affine in "
            f"{iv.name} (as for 1/m: q = 1/m, q in [1/m_hi, 1/m_lo]), with an interval that "
            "contains its range, so that every entry is affine in each parameter; or list "
            "explicit vertices that enclose the system"
        )
    return head + why + fix
