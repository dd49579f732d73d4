"""A formulation's constraints as an affine operator in the method's own variables.

Every constraint a method imposes is affine in its variables x (W, Y, Z, R, ... entry by
entry): an LMI ``S(x) = S_0 + sum_j x_j S_j >= 0`` or a vector inequality
``s(x) = s_0 + sum_j x_j s_j >= 0``.  :func:`affine_program` reads S_0 and every S_j off the
cvxpy expressions by evaluating them (numpy, no solver) at x = 0 and at each unit vector
e_j, one variable coordinate at a time (a symmetric variable's coordinates are its entries
on and above the diagonal, with the basis matrix E_ab + E_ba).  Each coefficient is then one
entry of the data (or a sum of a few), so the evaluation reproduces the program the solver
was given; :mod:`lmisafe.checking.infeasibility` decides a dual (Farkas) certificate against
it.

That is one evaluation of every expression per coordinate: at 64 states and 16 vertices
(2,338 coordinates, 20 LMIs of order up to 66) 37 s.  So an LMI whose expression reads as
congruence terms (:mod:`lmisafe.methods.terms`) gets its S_j from them instead, and keeps
them only if they reproduce the expression's own value at two random points, each entry to
2e-14 of its own magnitude sum_j x_j |S_j| + |S_0| (two linear maps that differ agree at a
random point with probability 0, and the terms differ from the evaluation by rounding
only, ~20 units in the last place); any other constraint is evaluated, at the coordinates
of its own variables only.

Imports cvxpy (through the formulation); the verify path needs it only for infeasibility
certificates.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from lmisafe.methods.formulation import Formulation

__all__ = [
    "AffineBlock",
    "AffineProgram",
    "affine_program",
    "constraint_names",
    "formulation_program",
]


@dataclass(frozen=True)
class AffineBlock:
    """One constraint ``S_0 + sum_j x_j S_j`` in the cone ``cone``.

    ``cone`` is ``psd`` (``constant`` k x k, ``coefficients`` (m, k, k)) or ``nonneg``
    (``constant`` (k,), ``coefficients`` (m, k)).  The constant includes the margin the
    constraint imposes (``- margin * I``).
    """

    name: str
    cone: str
    constant: np.ndarray
    coefficients: np.ndarray


@dataclass(frozen=True)
class AffineProgram:
    """The constraints of one program: blocks over the coordinates ``coordinates``."""

    coordinates: tuple[str, ...]
    blocks: tuple[AffineBlock, ...]


def _slack(con: Any) -> tuple[Any, str]:
    """(expression that must lie in the cone, cone) of a cvxpy constraint."""
    import cvxpy as cp
    from cvxpy.constraints.psd import PSD

    if isinstance(con, PSD):  # ``A >> B`` is PSD(A - B)
        return con.args[0], "psd"
    if isinstance(con, cp.constraints.Inequality):
        small, big = con.args  # small <= big
        return big - small, "nonneg"
    raise TypeError(f"no affine reading of a {type(con).__name__} constraint")


def _coordinates(variables: Sequence[Any]) -> list[tuple[Any, np.ndarray, str]]:
    out = []
    for v in variables:
        shape = v.shape
        name = v.name()
        if len(shape) == 2 and v.is_symmetric():
            n = shape[0]
            for a in range(n):
                for b in range(a, n):
                    E = np.zeros(shape)
                    E[a, b] = E[b, a] = 1.0
                    out.append((v, E, f"{name}[{a},{b}]"))
        else:
            size = int(np.prod(shape)) if shape else 1
            for k in range(size):
                E = np.zeros(size)
                E[k] = 1.0
                idx = np.unravel_index(k, shape) if shape else ()
                out.append((v, E.reshape(shape), f"{name}{list(idx) if idx else ''}"))
    return out


def affine_program(
    constraints: Sequence[Any], names: Sequence[str], *, use_terms: bool = True
) -> AffineProgram:
    """The affine operator of ``constraints`` (cvxpy PSD and inequality constraints whose
    data Parameters hold their values), named ``names``.

    The variables' values are set during the evaluation and restored afterwards.
    ``use_terms=False`` evaluates every constraint per coordinate (the reference reading).
    """
    exprs = [_slack(c) for c in constraints]
    variables: dict[int, Any] = {}
    for c in constraints:
        for v in c.variables():
            variables.setdefault(v.id, v)
    order = sorted(variables.values(), key=lambda v: (v.name(), v.id))
    saved = {v.id: v.value for v in order}
    coords = _coordinates(order)
    maps = _coordinate_maps(order, coords)
    try:
        for v in order:
            v.value = np.zeros(v.shape)

        def value(e: Any, cone: str) -> np.ndarray:
            val = np.asarray(e.value, dtype=float)
            return val if cone == "psd" else np.atleast_1d(val).reshape(-1)

        base = [value(e, cone) for e, cone in exprs]
        stacks: list[np.ndarray | None] = [
            _from_terms(e, base[k], maps, order, len(coords))
            if cone == "psd" and use_terms
            else None
            for k, (e, cone) in enumerate(exprs)
        ]
        for k, (e, cone) in enumerate(exprs):
            if stacks[k] is not None:
                continue
            mine = {v.id for v in e.variables()}
            rows = np.zeros((len(coords), *base[k].shape))
            for j, (v, E, _label) in enumerate(coords):
                if v.id in mine:
                    v.value = E
                    rows[j] = value(e, cone) - base[k]
                    v.value = np.zeros(v.shape)
            stacks[k] = rows
    finally:
        for v in order:
            v.value = saved[v.id]
    blocks = []
    for k, ((_, cone), name) in enumerate(zip(exprs, names, strict=True)):
        const, stack = base[k], stacks[k]
        assert stack is not None
        if cone == "psd":
            const = (const + const.T) / 2
            stack += stack.transpose(0, 2, 1)  # in place: at 64 states these are GiBs
            stack *= 0.5
        else:
            stack = stack.reshape(len(coords), const.size)
        blocks.append(AffineBlock(name, cone, const, stack))
    return AffineProgram(tuple(label for _, _, label in coords), tuple(blocks))


def _coordinate_maps(
    order: Sequence[Any], coords: Sequence[tuple[Any, np.ndarray, str]]
) -> dict[int, np.ndarray]:
    """Variable id -> the coordinate of each of its entries (a symmetric variable's (a, b)
    and (b, a) share one), as :func:`_coordinates` numbers them."""
    maps: dict[int, np.ndarray] = {}
    j = 0
    for v in order:
        shape = v.shape
        if len(shape) == 2 and v.is_symmetric():
            n = shape[0]
            em = np.zeros(shape, dtype=np.intp)
            for a in range(n):
                for b in range(a, n):
                    em[a, b] = em[b, a] = j
                    j += 1
        else:
            size = int(np.prod(shape)) if shape else 1
            em = np.arange(j, j + size, dtype=np.intp).reshape(shape)
            j += size
        maps[v.id] = em
    assert j == len(coords)
    return maps


def _from_terms(
    e: Any, base: np.ndarray, maps: dict[int, np.ndarray], order: Sequence[Any], m: int
) -> np.ndarray | None:
    """The coefficients S_j (m, k, k) of the LMI expression ``e`` from its congruence terms,
    or None when it has none or they do not reproduce ``e`` at two random points.  The
    variables hold zeros on entry and on return."""
    from lmisafe.methods.terms import Unsupported, expression_terms, occurrences

    try:
        terms = expression_terms(e, maps)
    except Unsupported:
        return None
    if not terms or base.ndim != 2:
        return None
    k = base.shape[0]
    S = np.zeros((m, k, k))
    for L, em, M in terms:
        if L.shape[0] != k or M.shape[0] != k:
            return None
        u, occ = occurrences(em)
        for rows, I, J in occ:  # S_c += L[:, i] M[:, j]' for each entry (i, j) of c
            S[u[rows]] += L[:, I].T[:, :, None] * M[:, J].T[:, None, :]
    rng = np.random.default_rng(97)
    mine = [v for v in order if v.id in {x.id for x in e.variables()}]
    ok = True
    try:
        for _ in range(2):
            x = rng.uniform(0.5, 1.5, m)  # positive: a nonneg variable accepts it too
            for v in mine:
                v.value = x[maps[v.id]]
            want = np.asarray(e.value, dtype=float) - base
            got = np.tensordot(x, S, axes=1)
            # entry by entry, against that entry's own magnitude (the sum of |x_j S_j| and
            # the constant): a wrong coefficient small next to the LMI's largest entry shows
            scale = np.tensordot(x, np.abs(S), axes=1) + np.abs(base)
            ok = ok and bool(np.all(np.abs(want - got) <= 2e-14 * scale + 1e-300))
    except ValueError:  # a value the variable refuses (an attribute): no shortcut
        ok = False
    for v in mine:
        v.value = np.zeros(v.shape)
    return S if ok else None


def constraint_names(form: Formulation, bounded: bool) -> list[str]:
    """The names of a formulation's constraints in order, the added bounds last."""
    names = list(form.lmis)
    if bounded:
        n = len(form.bounded_constraints)
        names += [f"bound {i + 1}" for i in range(n)]  # what it bounds: form.bounded_note
    return names


def formulation_program(form: Formulation, bounded: bool) -> AffineProgram:
    """The affine operator of a formulation's constraints (plain, or with its bounds)."""
    cons = form.constraints + (form.bounded_constraints if bounded else [])
    return affine_program(cons, constraint_names(form, bounded))
