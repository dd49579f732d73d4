"""The congruence terms of a cvxpy Problem's LMIs over the compiled program's columns, for
ipm's structured Schur complement: :func:`lmi_terms`.

The terms are read off each PSD constraint's expression (:mod:`lmisafe.methods.terms`).
The index map of a variable -- which column of cvxpy's compiled program holds each entry --
is read by pushing the vector x = (1, 2, ..., m) back through the solving chain's own
inverse reductions (the same ones that map a solution back): an entry whose value is an
exact integer p is column p - 1.  A symmetric variable's (i, j) and (j, i) come out equal.

Nothing here is trusted: ipm checks each LMI's terms against its own compiled data
(:func:`~lmisafe.solving.congruence.check_terms`) before using them.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from lmisafe.methods.terms import Term, Unsupported, expression_terms

__all__ = ["lmi_terms", "variable_maps"]


def variable_maps(chain: Any, inverse: list[Any], var_id: int, m: int) -> dict[int, np.ndarray]:
    """Variable id -> integer array of its entries' columns (-1: not a column), from the
    chain's inverse reductions applied to x = (1, ..., m)."""
    import cvxpy.settings as s
    from cvxpy.reductions.solution import Solution

    probe = np.arange(1, m + 1, dtype=float)
    sol = Solution(s.OPTIMAL, 0.0, {var_id: probe}, {}, {})
    for red, inv in reversed(list(zip(chain.reductions[:-1], inverse[:-1], strict=True))):
        sol = red.invert(sol, inv)
    maps: dict[int, np.ndarray] = {}
    for vid, val in sol.primal_vars.items():
        v = np.asarray(val, dtype=float)
        r = np.rint(v)
        ok = (r == v) & (r >= 1) & (r <= m)
        maps[vid] = np.where(ok, r - 1, -1).astype(np.intp)
    return maps


def lmi_terms(
    prob: Any, chain: Any, inverse: list[Any], var_id: int, m: int, n_psd: int
) -> list[list[Term] | None]:
    """Per PSD cone of the compiled program (in order), its linear part as congruence terms,
    or None where the walk does not apply; all None when the PSD constraints of ``prob`` do
    not match the program's ``n_psd`` cones one to one."""
    from cvxpy.constraints.psd import PSD

    cons = [c for c in prob.constraints if isinstance(c, PSD)]
    if len(cons) != n_psd:
        return [None] * n_psd
    try:
        maps = variable_maps(chain, inverse, var_id, m)
    except Exception:
        return [None] * n_psd
    out: list[list[Term] | None] = []
    for c in cons:
        try:
            out.append(expression_terms(c.args[0], maps) or None)
        except Unsupported:
            out.append(None)
    return out
