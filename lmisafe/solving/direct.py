"""A solver called on cvxpy's compiled data, primal values only: :func:`solve_direct`.

Three backends take the same data: Clarabel, lmisafe's own interior-point method
(:mod:`lmisafe.solving.ipm`, ``solver.name: ipm``) for the large LMI programs, where Clarabel's
sparse KKT factorization is the bottleneck, and QICS (:mod:`lmisafe.solving.qics_backend`,
``solver.name: qics``), ipm's fallback when installed.

``cvxpy.Problem.solve`` does, per call: the compile (for a DPP program already compiled, only
the parameter application), the solver call, and then the *inversion* of the whole reduction
chain including every dual variable: for the PSD cones of these LMIs the dual recovery
(``cone2cone.exact.recover_dual``, triangle -> full matrices) alone costs more than
Clarabel's own solve on small problems (Example 1: ~1.5 ms against ~1.1 ms), and nothing in
lmisafe reads a dual.

:func:`solve_direct` uses the same pieces of cvxpy, in the same order, minus the duals:

1. ``Problem.get_problem_data(CLARABEL)`` -- cvxpy's own compile (a non-DPP program is
   recompiled at every call, as ``solve`` would).  For a DPP program, what that first call
   returned (the solving chain, the compiled parameter-affine program
   ``data["param_prob"]``, the reductions' inverse data) is kept here, in a
   :class:`weakref.WeakKeyDictionary` keyed on the Problem object (:data:`_COMPILED`; no
   private state of cvxpy is read), and later calls do what cvxpy's cached path does --
   every reduction's ``update_parameters`` (symmetric Parameters are lowered to their
   triangle), then the compiled program's ``apply_parameters()`` (the parameter-affine map,
   at the current values) and the sign convention of cvxpy's conic interface (A -> -A) --
   without the cache-key and inverse-data bookkeeping around it.  A program is kept only
   when cvxpy itself would cache it (a ``param_prob`` and no ``EvalParams`` reduction) and
   has no quadratic objective;
2. ``clarabel.DefaultSolver(P, q, A, b, cones, settings)`` on exactly the data cvxpy would
   pass (the same construction as cvxpy's Clarabel interface), then ``solve()``; or
   ``ipm.solve(q, A, b, zero, nonneg, psd)`` on the same (q, A, b) (programs with other
   cones, e.g. max-logdet's exponential cones, raise ``SolverError`` for ``ipm``);
3. the status through cvxpy's own Clarabel status map (with cvxpy's ``accept_unknown``
   reading: InsufficientProgress with an iterate is ``optimal_inaccurate``, a hint that the
   independent check then accepts or rejects, like every returned point); for a point, the primal
   vector is mapped back through the chain's inverse reductions (all but the solver's, which
   is where the duals are read) and loaded with ``Problem.unpack``.

The variables then hold the same values as after ``Problem.solve(solver=CLARABEL)`` with a
fresh solver object (``tests/test_perf.py`` compares the certificates of both paths); the
constraints' dual values are not set.  The plain path stays available
(``SolverSettings(direct=False)``, :mod:`lmisafe.solving.settings`, or ``solver.name: scs``,
which always goes through ``Problem.solve``).

References
----------
cvxpy 1.9: ``Problem.get_problem_data``, ``reductions/solvers/conic_solvers/clarabel_conif.py``.
Goulart & Chen, *Clarabel: an interior-point solver for conic programs with quadratic
objectives* (2024).
"""

from __future__ import annotations

import time
import weakref
from dataclasses import dataclass
from typing import Any

import numpy as np

from lmisafe.solving.settings import DEFAULT_SETTINGS, SolverSettings

__all__ = ["DirectRun", "blas_threads", "ipm_threads", "solve_direct"]


@dataclass(frozen=True)
class _Compiled:
    """What the first ``get_problem_data`` of a DPP program returned, for the re-solves."""

    chain: Any  # SolvingChain
    program: Any  # ParamConeProg, data["param_prob"]
    inverse: list[Any]  # the reductions' inverse data (the solver's own is not kept)


#: Problem -> its compiled DPP program (an entry goes with its Problem).
_COMPILED: weakref.WeakKeyDictionary[Any, _Compiled] = weakref.WeakKeyDictionary()


@dataclass
class DirectRun:
    """What one call returned: cvxpy's status string and the solver's statistics."""

    status: str
    solve_time: float | None
    iterations: int | None
    compile_time: float
    wall_time: float
    note: str = ""
    #: an "infeasible" from ipm (its dual iterate) or Clarabel (its certificate z): the dual
    #: over the compiled program's rows (orthant, then the PSD svec blocks), the proposal
    #: :func:`lmisafe.solving.farkas.dual_ray` checks first
    ray: Any = None


#: ipm's BLAS threads on a machine of at most this many cores: one.  bench/bench_threads.py,
#: 16 x 16, 2 cores: quiet, two threads took 0.89x one thread's time; beside two busy
#: processes, 1.51x (the issue measured up to 5x): one thread gives up 11% when the machine
#: is idle to avoid 50% and more when it is not.
IPM_ONE_THREAD_UP_TO_CORES = 2


def ipm_threads() -> int | None:
    """The rule for ipm's BLAS threads: one on a machine of at most
    :data:`IPM_ONE_THREAD_UP_TO_CORES` cores (a second thread there competes with every
    other process for the same two cores, and the Schur products are memory-bound), the
    library's default (None: all cores) above.  ``settings.ipm["threads"]`` or the
    environment variable ``LMISAFE_IPM_THREADS`` overrides it."""
    import os

    env = os.environ.get("LMISAFE_IPM_THREADS", "").strip()
    if env.isdigit() and int(env) > 0:
        return int(env)
    return 1 if (os.cpu_count() or 1) <= IPM_ONE_THREAD_UP_TO_CORES else None


def blas_threads(threads: int | None) -> Any:
    """A context limiting the BLAS thread pools to ``threads`` (threadpoolctl); a no-op
    context for None."""
    import contextlib

    if threads is None:
        return contextlib.nullcontext()
    from threadpoolctl import threadpool_limits

    return threadpool_limits(limits=threads, user_api="blas")


def solve_direct(
    prob: Any,
    settings: SolverSettings = DEFAULT_SETTINGS,
    verbose: bool = False,
    backend: str = "clarabel",
) -> Any:
    """Solve the cvxpy Problem ``prob`` with Clarabel, or with lmisafe's own interior-point
    method (``backend="ipm"``, :mod:`lmisafe.solving.ipm`) on the same compiled data (see the module
    docstring).

    Parameters
    ----------
    prob : cvxpy.Problem
        The program (a DPP program is compiled once, on its first call).
    settings : SolverSettings
        The backend's options are ``settings.clarabel`` or ``settings.ipm``.
    verbose : bool
        The solver's own output.
    backend : str
        ``clarabel`` or ``ipm``.

    Returns
    -------
    DirectRun
        ``status`` as cvxpy names it (``optimal``, ``optimal_inaccurate``, ``infeasible``,
        ``solver_error``, ...).  For a status with a solution the problem's variables and
        ``prob.value`` are set.
    """
    import clarabel
    import cvxpy as cp
    import cvxpy.settings as s
    import scipy.sparse as sp
    from cvxpy.reductions.eval_params import EvalParams
    from cvxpy.reductions.solution import Solution, failure_solution
    from cvxpy.reductions.solvers.conic_solvers.clarabel_conif import dims_to_solver_cones
    from cvxpy.reductions.solvers.conic_solvers.conic_solver import ConicSolver

    from lmisafe.solving import ipm

    if backend not in ("clarabel", "ipm", "qics"):
        raise ValueError(f"solve_direct has no backend {backend!r} (clarabel, ipm or qics)")
    opts = settings.options(backend)
    t0 = time.perf_counter()
    stash = _COMPILED.get(prob)
    if stash is None:
        data, chain, inverse = prob.get_problem_data(cp.CLARABEL, solver_opts=opts)
        q, A, b, dims = data[s.C], data[s.A], data[s.B], data[ConicSolver.DIMS]
        offset, var_id = inverse[-1][s.OFFSET], inverse[-1][chain.solver.VAR_ID]
        program = data.get(s.PARAM_PROB)
        if (
            program is not None
            and s.P not in data
            and not any(isinstance(red, EvalParams) for red in chain.reductions)
        ):  # DPP, as cvxpy's own cache decides: re-apply the parameters next time
            _COMPILED[prob] = _Compiled(chain, program, list(inverse[:-1]))
    else:  # what get_problem_data's cached path does, minus its bookkeeping
        chain, program = stash.chain, stash.program
        for red in chain.reductions:
            red.update_parameters(prob)
        q, offset, A, b = program.apply_parameters()
        A, dims, var_id = -A, program.cone_dims, program.x.id
        inverse = [*stash.inverse, None]
    t1 = time.perf_counter()
    solver = chain.solver
    note = ""
    if backend in ("ipm", "qics"):
        if dims.exp or dims.soc or dims.p3d or dims.psd is None:
            raise cp.error.SolverError(
                f"{backend} solves linear objectives over LMIs (zero, orthant and PSD cones) "
                "only here; this program has other cones (e.g. max-logdet's exponential cones)"
            )
        terms = None  # the LMIs' congruence terms, for both solvers' Schur complements
        if opts.pop("structure", True):
            from lmisafe.solving.structure import lmi_terms

            terms = lmi_terms(prob, chain, inverse, var_id, q.size, len(dims.psd))
        if backend == "qics":
            from lmisafe.solving import qics_backend

            run: Any = qics_backend.solve
            threads = None  # QICS's numba threads are its own
        else:
            run = ipm.solve
            threads = opts.pop("threads", None) or ipm_threads()
        with blas_threads(threads):
            res = run(
                q,
                A,
                np.atleast_1d(b),
                dims.zero,
                dims.nonneg,
                list(dims.psd),
                opts,
                verbose,
                structure=terms,
            )
        status, x, n_it, t_solve = res.status, res.x, res.iterations, res.solve_time
        obj_val, ray = res.obj_val, getattr(res, "ray", None)
        if status == "infeasible" and backend == "ipm":
            note = (
                "ipm: Farkas test on the dual iterate, no solution with |x| < "
                f"{opts.get('infeasible_radius', ipm.SETTINGS['infeasible_radius']):g}"
                " in the solver's scaled variables"
            )
        elif res.info:
            note = (
                f"{backend}: relative gap {res.info['relgap']:.1e}, relative residuals primal "
                f"{res.info['pres']:.1e}, dual {res.info['dres']:.1e}"
            )
    else:
        ray = None
        P = sp.triu(data[s.P]).tocsc() if stash is None and s.P in data else None
        if P is None:
            P = sp.csc_array((q.size, q.size))
        cones = dims_to_solver_cones(dims)
        conf = solver.parse_solver_opts(verbose, opts)
        result = clarabel.DefaultSolver(P, q, A, np.atleast_1d(b), cones, conf).solve()
        status = solver.STATUS_MAP.get(str(result.status), s.SOLVER_ERROR)
        if str(result.status) == solver.INSUFFICIENT_PROGRESS and len(result.x) == q.size:
            # cvxpy's accept_unknown: the last iterate, as "inaccurate"; the independent
            # check decides whether it is a certificate (it usually is not)
            status = s.OPTIMAL_INACCURATE
        x, n_it, t_solve = np.asarray(result.x, dtype=float), result.iterations, result.solve_time
        if status in (s.INFEASIBLE, s.INFEASIBLE_INACCURATE) and not dims.zero:
            # Clarabel's certificate of primal infeasibility: z in the dual cone with A'z = 0
            # and b'z < 0, over the same rows as ipm's ray (no zero cone here)
            ray = np.asarray(result.z, dtype=float)
        obj_val = result.obj_val
    attr = {s.SOLVE_TIME: t_solve, s.NUM_ITERS: n_it}
    if status in s.SOLUTION_PRESENT:
        sol = Solution(
            status,
            obj_val + offset,
            {var_id: x},
            {},
            attr,
        )
        for red, inv in reversed(list(zip(chain.reductions[:-1], inverse[:-1], strict=True))):
            sol = red.invert(sol, inv)
        prob.unpack(sol)
    elif status in s.INF_OR_UNB:
        prob.unpack(failure_solution(status, attr))
    return DirectRun(
        str(status),
        float(t_solve),
        int(n_it),
        t1 - t0,
        time.perf_counter() - t0,
        note,
        ray if status in ("infeasible", "infeasible_inaccurate") else None,
    )
