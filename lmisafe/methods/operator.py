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
    from lmisafe._cvxpy import import_cvxpy

    cp = import_cvxpy()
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


def affine_program(constraints: Sequence[Any], names: Sequence[str]) -> AffineProgram:
    """The affine operator of ``constraints`` (cvxpy PSD and inequality constraints whose
    data Parameters hold their values), named ``names``.

    The variables' values are set during the evaluation and restored afterwards.
    """
    exprs = [_slack(c) for c in constraints]
    variables: dict[int, Any] = {}
    for c in constraints:
        for v in c.variables():
            variables.setdefault(v.id, v)
    order = sorted(variables.values(), key=lambda v: (v.name(), v.id))
    saved = {v.id: v.value for v in order}
    try:
        for v in order:
            v.value = np.zeros(v.shape)

        def values() -> list[np.ndarray]:
            out = []
            for e, cone in exprs:
                val = np.asarray(e.value, dtype=float)
                out.append(val if cone == "psd" else np.atleast_1d(val).reshape(-1))
            return out

        base = values()
        coords = _coordinates(order)
        coefs: list[list[np.ndarray]] = [[] for _ in exprs]
        for v, E, _label in coords:
            v.value = E
            for k, val in enumerate(values()):
                coefs[k].append(val - base[k])
            v.value = np.zeros(v.shape)
    finally:
        for v in order:
            v.value = saved[v.id]
    blocks = []
    for k, ((_, cone), name) in enumerate(zip(exprs, names, strict=True)):
        const = base[k]
        if cone == "psd":
            const = (const + const.T) / 2
            stack = np.array([(c + c.T) / 2 for c in coefs[k]]).reshape(len(coords), *const.shape)
        else:
            stack = np.array(coefs[k]).reshape(len(coords), const.size)
        blocks.append(AffineBlock(name, cone, const, stack))
    return AffineProgram(tuple(label for _, _, label in coords), tuple(blocks))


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
