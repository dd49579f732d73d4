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
from typing import TYPE_CHECKING, Any

import numpy as np

from lmisafe._cvxpy import import_cvxpy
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


def dual_ray(form: Formulation, bounded: bool) -> dict[str, Any] | None:
    """Name -> dual (lists) for the formulation's program (plain or ``bounded``), normalized
    to c_0 = -1, or ``None`` when Clarabel returns no infeasibility ray for it."""
    cp = import_cvxpy()
    from cvxpy.constraints.psd import PSD

    cons = form.constraints + (form.bounded_constraints if bounded else [])
    program = formulation_program(form, bounded)
    names = constraint_names(form, bounded)
    for solver, opts in RAY_SOLVERS:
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
        Zs = [_into_cone(r, isinstance(c, PSD)) for r, c in zip(raw, cons, strict=True)]
        c0 = sum(float(np.sum(Z * b.constant)) for Z, b in zip(Zs, program.blocks, strict=True))
        if c0 < 0:
            return {n: (Z / -c0).tolist() for n, Z in zip(names, Zs, strict=True)}
    return None
