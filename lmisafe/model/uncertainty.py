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

The entries are checked and evaluated by the safe expression evaluator of
:mod:`lmisafe.model.expressions` (an :mod:`ast` allow-list, never ``eval``), which also gives
their symbolic form.

References
----------
Lacerda & Silva, polytopic model (1)-(4) and Example 2, eq. (31).
"""

from __future__ import annotations

import itertools
import keyword
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from lmisafe.errors import InputError
from lmisafe.model.expressions import (
    FUNCTIONS,
    EvalFailure,
    Expression,
    Laurent,
    compile_expression,
    exponents,
    shorten,
)

__all__ = [
    "PARAMETER_LIMITS",
    "Interval",
    "ParametricSystem",
    "box_corners",
    "expand",
]

#: Bounds on the parameter declaration: ``uncertain`` = parameters with lo < hi (2^12 = 4096
#: vertices, the vertex limit of a problem file); ``declared`` counts constants too.
PARAMETER_LIMITS = {"uncertain": 12, "declared": 64}

_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]{0,31}$")
# Line fractions t at which the numerical check compares f(lo + t (hi - lo)) with the
# interpolation (1 - t) f(lo) + t f(hi): the edge midpoint, the quarter points, and two
# irrational fractions (1/pi, the golden-ratio conjugate) that a hand-made entry is unlikely
# to vanish at (a product of (m - t_k) factors can be zero at every rational test point).
_FRACTIONS = (0.5, 0.25, 0.75, 0.3183098861837907, 0.6180339887498949)
_MAX_BASES = 64  # corners of the other parameters used as line bases (all when fewer)
_INTERIOR_BASES = 3
_RTOL = 1e-9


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
                shorten(repr(name)),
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
    except EvalFailure as e:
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
    except EvalFailure as e:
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
            e_set = exponents(p, iv.name)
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
                if not exponents(p, iv.name) <= {0, 1}:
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
            powers |= exponents(p, iv.name) - {0}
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
    p: Laurent | None,
    sym: Mapping[str, Laurent | None],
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
    powers = (exponents(p, iv.name) - {0}) if p is not None else None
    all_powers: set[int] = set()
    for u in users:
        pu = sym.get(u)
        if pu is not None:
            all_powers |= exponents(pu, iv.name) - {0}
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
