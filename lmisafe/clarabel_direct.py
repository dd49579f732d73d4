"""Clarabel called on cvxpy's compiled data, primal values only: :func:`solve_clarabel`.

``cvxpy.Problem.solve`` does, per call: the compile (for a DPP program already compiled, only
the parameter application), the solver call, and then the *inversion* of the whole reduction
chain including every dual variable: for the PSD cones of these LMIs the dual recovery
(``cone2cone.exact.recover_dual``, triangle -> full matrices) alone costs more than
Clarabel's own solve on small problems (Example 1: ~1.5 ms against ~1.1 ms), and nothing in
lmisafe reads a dual.

:func:`solve_clarabel` uses the same pieces of cvxpy, in the same order, minus the duals:

1. ``Problem.get_problem_data(CLARABEL)`` -- cvxpy's own compile (a non-DPP program is
   recompiled at every call, as ``solve`` would).  For a DPP program, later calls do what
   cvxpy's cached path does -- every reduction's ``update_parameters`` (symmetric
   Parameters are lowered to their triangle), then the compiled program's
   ``apply_parameters()`` (the parameter-affine map, at the current values) and the sign
   convention of cvxpy's conic interface (A -> -A) -- without the cache-key and
   inverse-data bookkeeping around it;
2. ``clarabel.DefaultSolver(P, q, A, b, cones, settings)`` on exactly the data cvxpy would
   pass (the same construction as cvxpy's Clarabel interface), then ``solve()``;
3. the status through cvxpy's own Clarabel status map (with cvxpy's ``accept_unknown``
   reading: InsufficientProgress with an iterate is ``optimal_inaccurate``, a hint that the
   independent check then accepts or rejects, like every returned point); for a point, the primal
   vector is mapped back through the chain's inverse reductions (all but the solver's, which
   is where the duals are read) and loaded with ``Problem.unpack``.

The variables then hold the same values as after ``Problem.solve(solver=CLARABEL)`` with a
fresh solver object (``tests/test_perf.py`` compares the certificates of both paths); the
constraints' dual values are not set.  The plain path stays available (``DIRECT = False``
here, or ``solver.name: scs``, which always goes through ``Problem.solve``).

References
----------
cvxpy 1.9: ``Problem.get_problem_data``, ``reductions/solvers/conic_solvers/clarabel_conif.py``.
Goulart & Chen, *Clarabel: an interior-point solver for conic programs with quadratic
objectives* (2024).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from ._cvxpy import import_cvxpy

__all__ = ["DIRECT", "ClarabelRun", "solve_clarabel"]

#: Use this path for Clarabel in the solve policy (``lmisafe.solve``).
DIRECT = True


@dataclass
class ClarabelRun:
    """What one call returned: cvxpy's status string and the solver's statistics."""

    status: str
    solve_time: float | None
    iterations: int | None
    compile_time: float
    wall_time: float


def solve_clarabel(prob: Any, settings: dict[str, Any] | None = None, verbose: bool = False) -> Any:
    """Solve the cvxpy Problem ``prob`` with Clarabel (see the module docstring).

    Returns
    -------
    ClarabelRun
        ``status`` as cvxpy names it (``optimal``, ``optimal_inaccurate``, ``infeasible``,
        ``solver_error``, ...).  For a status with a solution the problem's variables and
        ``prob.value`` are set.
    """
    cp = import_cvxpy()
    import clarabel
    import cvxpy.settings as s
    import scipy.sparse as sp
    from cvxpy.reductions.solution import Solution, failure_solution
    from cvxpy.reductions.solvers.conic_solvers.clarabel_conif import dims_to_solver_cones
    from cvxpy.reductions.solvers.conic_solvers.conic_solver import ConicSolver

    opts = dict(settings or {})
    t0 = time.perf_counter()
    stash = getattr(prob, "_lmisafe_compiled", None)
    if stash is None:
        data, chain, inverse = prob.get_problem_data(cp.CLARABEL, solver_opts=opts)
        q, A, b, dims = data[s.C], data[s.A], data[s.B], data[ConicSolver.DIMS]
        offset, var_id = inverse[-1][s.OFFSET], inverse[-1][chain.solver.VAR_ID]
        program = prob._cache.param_prog
        if program is not None and s.P not in data and prob._cache.solving_chain is chain:
            prob._lmisafe_compiled = (chain, program, list(inverse[:-1]))  # DPP: re-apply
    else:  # what get_problem_data's cached path does, minus its bookkeeping
        chain, program, inv_chain = stash
        for red in chain.reductions:
            red.update_parameters(prob)
        q, offset, A, b = program.apply_parameters()
        A, dims, var_id = -A, program.cone_dims, program.x.id
        inverse = [*inv_chain, None]
    t1 = time.perf_counter()
    solver = chain.solver
    P = sp.triu(data[s.P]).tocsc() if stash is None and s.P in data else None
    if P is None:
        P = sp.csc_array((q.size, q.size))
    cones = dims_to_solver_cones(dims)
    conf = solver.parse_solver_opts(verbose, opts)
    result = clarabel.DefaultSolver(P, q, A, np.atleast_1d(b), cones, conf).solve()
    status = solver.STATUS_MAP.get(str(result.status), s.SOLVER_ERROR)
    if str(result.status) == solver.INSUFFICIENT_PROGRESS and len(result.x) == q.size:
        # cvxpy's accept_unknown: the last iterate, as "inaccurate"; the independent check
        # decides whether it is a certificate (it usually is not)
        status = s.OPTIMAL_INACCURATE
    attr = {s.SOLVE_TIME: result.solve_time, s.NUM_ITERS: result.iterations}
    if status in s.SOLUTION_PRESENT:
        sol = Solution(
            status,
            result.obj_val + offset,
            {var_id: np.asarray(result.x, dtype=float)},
            {},
            attr,
        )
        for red, inv in reversed(list(zip(chain.reductions[:-1], inverse[:-1], strict=True))):
            sol = red.invert(sol, inv)
        prob.unpack(sol)
    elif status in s.INF_OR_UNB:
        prob.unpack(failure_solution(status, attr))
    return ClarabelRun(
        str(status),
        float(result.solve_time),
        int(result.iterations),
        t1 - t0,
        time.perf_counter() - t0,
    )
