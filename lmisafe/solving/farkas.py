"""The dual ray of a program a solver called infeasible (the raw material of a proof).

A solver's "infeasible" is a hint.  :func:`dual_ray` solves the *feasibility* version of
exactly the program that was solved (the same constraints, margins and added bounds,
objective 0) with Clarabel, then SCS (:data:`RAY_SOLVERS`), through cvxpy, which returns a
dual ray for an infeasible conic program and maps it back onto the named constraints (one
matrix per LMI, one vector per inequality).  Each dual is moved into its cone (eigenvalues
clipped at a small positive floor, negative multipliers set to 0) and the whole is
normalized so that c_0 = -1 (see :mod:`lmisafe.checking.infeasibility`, which decides
whether it proves anything: this module only proposes).
"""

from __future__ import annotations

import warnings
from collections.abc import Iterator
from typing import TYPE_CHECKING, Any

import numpy as np

from lmisafe.methods.operator import constraint_names, formulation_program

if TYPE_CHECKING:
    from lmisafe.methods.formulation import Formulation

__all__ = ["dual_ray"]

_FLOOR = 1e-12  # relative eigenvalue floor of a projected dual

#: Who is asked for a ray, in turn: Clarabel, then SCS (first-order, tighter than its
#: default so that its ray's residual leaves a useful radius).  Whichever ray it is, the
#: independent check decides.
RAY_SOLVERS: tuple[tuple[str, dict[str, Any]], ...] = (
    ("CLARABEL", {}),
    ("SCS", {"eps_abs": 1e-9, "eps_rel": 1e-9, "max_iters": 20_000}),
)


def _into_cone(value: Any, psd: bool) -> np.ndarray:
    Z = np.asarray(value, dtype=float)
    if psd:
        Z = (Z + Z.T) / 2
        lam, V = np.linalg.eigh(Z)
        floor = _FLOOR * max(1.0, float(np.abs(lam).max(initial=0.0)))
        Z = (V * np.maximum(lam, floor)) @ V.T
        return (Z + Z.T) / 2
    return np.maximum(np.atleast_1d(Z).reshape(-1), 0.0)


def rows_to_duals(cons: list[Any], rows: np.ndarray) -> list[np.ndarray] | None:
    """A dual vector over a compiled program's rows (orthant rows, then each PSD cone's svec,
    as cvxpy stuffs them: constraints in order within each cone type) as one dual per
    constraint, or None when the rows do not match the constraints one to one."""
    from cvxpy.constraints.nonpos import Inequality, NonNeg
    from cvxpy.constraints.psd import PSD

    from lmisafe.solving.ipm import smat

    lin = [c for c in cons if isinstance(c, (Inequality, NonNeg))]
    psd = [c for c in cons if isinstance(c, PSD)]
    if len(lin) + len(psd) != len(cons):
        return None
    sizes = [int(np.prod(c.shape)) if c.shape else 1 for c in lin]
    sizes += [c.shape[0] * (c.shape[0] + 1) // 2 for c in psd]
    if sum(sizes) != rows.size:
        return None
    out: dict[int, np.ndarray] = {}
    off = 0
    for c in lin:
        k = int(np.prod(c.shape)) if c.shape else 1
        out[id(c)] = rows[off : off + k].reshape(c.shape or (), order="F")
        off += k
    for p in psd:
        n = p.shape[0]
        d = n * (n + 1) // 2
        out[id(p)] = smat(rows[off : off + d], n)
        off += d
    return [out[id(c)] for c in cons]


def _normalized(
    raw: list[Any], cons: list[Any], program: Any, names: list[str]
) -> dict[str, Any] | None:
    """Each dual moved into its cone, the whole scaled to c_0 = -1 (None if c_0 >= 0)."""
    from cvxpy.constraints.psd import PSD

    Zs = [_into_cone(r, isinstance(c, PSD)) for r, c in zip(raw, cons, strict=True)]
    c0 = sum(float(np.sum(Z * b.constant)) for Z, b in zip(Zs, program.blocks, strict=True))
    if not c0 < 0:
        return None
    return {n: (Z / -c0).tolist() for n, Z in zip(names, Zs, strict=True)}


def dual_ray(
    form: Formulation, bounded: bool, rows: np.ndarray | None = None
) -> dict[str, Any] | None:
    """Name -> dual (lists) for the formulation's program (plain or ``bounded``), normalized
    to c_0 = -1, or ``None`` when no solver returns an infeasibility ray for it.

    ``rows``: a solver's own ray over the compiled rows (ipm's dual iterate, Clarabel's
    certificate); it is proposed
    first (:func:`rows_to_duals`), before Clarabel and SCS are asked, and at 48-64 states it
    is what saves their minutes (:func:`ray_proposals` gives them all, lazily).
    """
    for _, duals in ray_proposals(form, bounded, rows):
        return duals
    return None


def ray_proposals(
    form: Formulation,
    bounded: bool,
    rows: np.ndarray | None = None,
    solvers: bool = True,
    program: Any = None,
) -> Iterator[tuple[str, dict[str, Any]]]:
    """(who, ray) for the rays :func:`dual_ray` would propose, in turn: ``own`` (``rows``,
    the solver's own), then ``clarabel`` and ``scs`` unless ``solvers`` is false; lazily, so
    a caller stops at the first one that proves."""
    import cvxpy as cp

    cons = form.constraints + (form.bounded_constraints if bounded else [])
    if program is None:  # the caller's, if it has read it already
        program = formulation_program(form, bounded)
    names = constraint_names(form, bounded)
    if rows is not None:
        raw = rows_to_duals(cons, np.asarray(rows, dtype=float))
        own = _normalized(raw, cons, program, names) if raw is not None else None
        if own is not None:
            yield "own", own
    for solver, opts in RAY_SOLVERS if solvers else ():
        feas = cp.Problem(cp.Minimize(0), cons)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                feas.solve(solver=solver, **opts)
        except (cp.error.SolverError, ValueError, ArithmeticError):
            continue
        if feas.status not in ("infeasible", "infeasible_inaccurate"):
            continue
        raw = [c.dual_value for c in cons]
        if any(r is None for r in raw):
            continue
        duals = _normalized(raw, cons, program, names)
        if duals is not None:
            yield solver.lower(), duals
