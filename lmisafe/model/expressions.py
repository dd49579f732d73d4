"""The safe expression evaluator: matrix entries written over uncertain parameters.

Expressions are untrusted input, parsed by :func:`compile_expression` with :mod:`ast` and an
allow-list -- never ``eval``/``exec``: numbers, declared parameter names, ``+ - * / **``,
unary minus/plus, parentheses and ``sqrt(...)``; nothing else (no attribute access, calls,
subscripts, strings, comprehensions, lambdas).  Work is bounded: at most
``EXPR_LIMITS["length"]`` characters, nesting depth ``EXPR_LIMITS["depth"]``, exponents of
absolute value at most ``EXPR_LIMITS["exponent"]``, every intermediate value finite.  Each
refusal is an :class:`~lmisafe.errors.InputError` naming the entry (``system.A[1][0]``) and
why.

A checked :class:`Expression` evaluates on arrays of parameter values (raising
:class:`EvalFailure` at the first point where a value is not finite or not real) and, when it
is one, gives its symbolic form: a Laurent polynomial in the parameters with exact rational
coefficients (:data:`Laurent`), which :mod:`lmisafe.model.uncertainty` uses to decide exactly
whether an entry is affine in each parameter.
"""

from __future__ import annotations

import ast
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import numpy as np

from lmisafe.errors import InputError

__all__ = [
    "EXPR_LIMITS",
    "FUNCTIONS",
    "EvalFailure",
    "Expression",
    "Laurent",
    "compile_expression",
    "exponents",
    "shorten",
]

#: Bounds on one expression (checked before any evaluation).
EXPR_LIMITS = {"length": 256, "depth": 32, "exponent": 64}
#: The functions an expression may call (added deliberately, one by one).
FUNCTIONS = {"sqrt": np.sqrt}

_OPS = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/", ast.Pow: "**"}
_ALLOWED = "numbers, parameter names, + - * / **, parentheses and sqrt(...)"
# Bounds on the symbolic (Laurent polynomial) form; beyond them it is not attempted.
_MAX_TERMS = 256
_MAX_BITS = 4096


# --------------------------------------------------------------------------- expressions


class _Refused(Exception):
    """An expression refused while parsing or evaluating (converted to InputError)."""


class EvalFailure(Exception):
    """An entry not finite or not real at point ``index``; ``why`` in words."""

    def __init__(self, why: str, index: int) -> None:
        super().__init__(why)
        self.why = why
        self.index = index


#: A Laurent polynomial: monomial ((name, exponent), ...) -> exact coefficient.
Laurent = dict[tuple[tuple[str, int], ...], Fraction]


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

        Raises ``EvalFailure`` (why, first bad point) on a non-finite or non-real result.
        """
        with np.errstate(all="ignore"):
            out = _eval(self.tree, values, size)
        return np.broadcast_to(out, (size,)).astype(float, copy=True)

    def laurent(self, constants: Mapping[str, float]) -> Laurent | None:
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
            raise _Refused(f"{kind} {shorten(repr(v))} is not allowed (only {_ALLOWED})")
        try:
            x = float(v)
        except OverflowError:
            raise _Refused("a number too large") from None
        if not math.isfinite(x):
            raise _Refused(f"the number {shorten(repr(v))} is not finite")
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


def shorten(text: str, n: int = 40) -> str:
    """``text`` cut to ``n`` characters (with ``...``) for a message."""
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
        raise refuse(f"{shorten(text)!r} is not a valid expression ({e.msg})") from None
    except (ValueError, RecursionError, MemoryError):
        raise refuse(f"{shorten(text)!r} is not a valid expression") from None
    if _nodes_depth(tree) > EXPR_LIMITS["depth"]:
        raise refuse(f"the expression is nested deeper than {EXPR_LIMITS['depth']} levels")
    used: set[str] = set()
    try:
        _check_tree(tree, names, used)
    except _Refused as e:
        raise refuse(f"{shorten(text)!r}: {e}") from None
    return Expression(text=text, tree=tree.body, names=frozenset(used))


def _number(node: ast.Constant) -> float:
    """A checked numeric constant as a float (the allow-list admits only int and float)."""
    assert isinstance(node.value, int | float)
    return float(node.value)


def _fail_at(mask: np.ndarray, why: str) -> EvalFailure:
    return EvalFailure(why, int(np.flatnonzero(np.broadcast_to(mask, mask.shape))[0]))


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


def _lcheck(p: Laurent) -> Laurent:
    if len(p) > _MAX_TERMS:
        raise _GiveUp
    for mono, c in p.items():
        if c.numerator.bit_length() + c.denominator.bit_length() > _MAX_BITS:
            raise _GiveUp
        if any(abs(e) > EXPR_LIMITS["exponent"] for _, e in mono):
            raise _GiveUp
    return p


def _lmul(p: Laurent, q: Laurent) -> Laurent:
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


def _ladd(p: Laurent, q: Laurent, sign: int = 1) -> Laurent:
    out = dict(p)
    for m, c in q.items():
        out[m] = out.get(m, Fraction(0)) + sign * c
    return _lcheck({m: c for m, c in out.items() if c})


def _laurent(node: ast.expr, constants: Mapping[str, float]) -> Laurent:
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
            out: Laurent = {(): Fraction(1)}
            for _ in range(abs(e)):
                out = _lmul(out, base)
            return out
    if isinstance(node, ast.Call):  # sqrt: only of a constant (taken at float precision)
        x = _laurent(node.args[0], constants)
        if set(x) <= {()} and x.get((), 0) >= 0:
            c = Fraction(math.sqrt(x.get((), Fraction(0))))
            return {(): c} if c else {}
    raise _GiveUp  # sqrt of a parameter: not a Laurent polynomial


def _linverse(p: Laurent) -> Laurent:
    if len(p) != 1:
        raise _GiveUp  # division by zero or by a sum: not a Laurent polynomial
    ((mono, c),) = p.items()
    return _lcheck({tuple((n, -e) for n, e in mono): 1 / c})


def exponents(p: Laurent, name: str) -> set[int]:
    """The exponents of ``name`` over the monomials of ``p`` (0 for those without it)."""
    return {dict(mono).get(name, 0) for mono in p}
