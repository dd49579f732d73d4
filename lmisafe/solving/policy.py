"""Solving policy: the only place that reads solver statuses.

A solver's "optimal" is a hint, not a verdict.  The policy, for one formulation:

1. the first solver (``solver.name``; ``auto``, the default, picks Clarabel or lmisafe's
   ipm by size: :func:`choose_solver`) on the plain problem;
2. if it did not return a verified point, the same solver on the *bounded* variant when the
   method has one (Theorem 4: Y <= y_max I, i.e. T >= I / y_max).  Past the feasibility
   boundary Theorem 4 is only asymptotically infeasible (the solver drives T -> 0), which is
   why Clarabel stalls there; with the bound it proves infeasibility quickly;
3. if still nothing, the second solver (SCS, warm start off) on the plain problem.

Every returned point goes through ``gate`` (the independent re-check); only a point that
passes is *feasible*.  A solver's "infeasible" goes through ``refute``: *infeasible* means
a dual (Farkas) certificate for exactly the program of that attempt (the plain problem, or
the bounded variant, whose bound is then named) passed the independent check
(:mod:`lmisafe.checking.infeasibility`); an unproved "infeasible" does not end the plan (the
next attempt runs), and a run that ends with one is *undecided*.  Anything else is a
numerical *failure*.

The solvers' options come in as one value, :class:`~lmisafe.solving.settings.SolverSettings`
(``run_policy(..., settings=...)``).  An auxiliary program of a method's extraction (Theorem
3's OP1 (21)) is solved by :func:`solve_auxiliary`, which the policy hands the formulation
(:attr:`~lmisafe.methods.formulation.Formulation.aux_solve`) before it extracts a candidate:
the statuses of every solve are read here.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from lmisafe.methods import get_method
from lmisafe.methods.formulation import AuxSolve, Formulation
from lmisafe.model.problem import Problem
from lmisafe.solving.settings import DEFAULT_SETTINGS, SolverSettings

__all__ = ["Attempt", "SolveOutcome", "run_policy", "solve_auxiliary"]

#: Statuses with a point worth handing to the independent check.
POINT_STATUSES = ("optimal", "optimal_inaccurate")
#: Statuses that claim infeasibility: a hint, turned into a verdict only by evidence.
INFEASIBLE_STATUSES = ("infeasible", "infeasible_inaccurate")


@dataclass
class Attempt:
    """One solver call and what became of it."""

    solver: str
    bounded: bool
    status: str
    wall_time: float = 0.0
    solve_time: float | None = None
    compile_time: float | None = None
    iterations: int | None = None
    message: str = ""
    verified: bool | None = None
    #: the solver's own dual ray for an "infeasible" (ipm's or Clarabel's), checked first
    ray: Any = field(default=None, repr=False, compare=False)

    def to_dict(self) -> dict[str, Any]:
        return {
            "solver": self.solver,
            "bounded": self.bounded,
            "status": self.status,
            "wall_time": self.wall_time,
            "solve_time": self.solve_time,
            "compile_time": self.compile_time,
            "iterations": self.iterations,
            "message": self.message,
            "verified": self.verified,
        }


@dataclass
class SolveOutcome:
    """Verdict of the policy: ``feasible`` (with the accepted candidate), ``infeasible``
    (with the ``evidence`` that proved it), ``undecided`` (a solver said infeasible, nothing
    proved it) or ``failed``."""

    verdict: str
    attempts: list[Attempt] = field(default_factory=list)
    accepted: Any = None
    message: str = ""
    auto: dict[str, str] | None = None
    evidence: Any = None
    timed_out: bool = False  # solver.time_limit was spent before the plan's end


def _call(
    form: Formulation,
    solver: str,
    bounded: bool,
    verbose: bool,
    settings: SolverSettings = DEFAULT_SETTINGS,
) -> Attempt:
    """One solver call. cvxpy's warnings ("Solution may be inaccurate", DPP notes) are hints
    about this one attempt: they go into its record instead of the user's stderr."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        att = _solve_once(form, solver, bounded, verbose, settings)
    notes = sorted({str(w.message).split(".")[0] for w in caught})
    if notes:
        att.message = "; ".join(
            ([att.message] if att.message else []) + [f"cvxpy: {n}" for n in notes]
        )
    return att


def _solve_once(
    form: Formulation, solver: str, bounded: bool, verbose: bool, settings: SolverSettings
) -> Attempt:
    import cvxpy as cp

    from lmisafe.solving.direct import solve_direct

    if solver not in ("clarabel", "ipm", "qics", "scs"):
        raise ValueError(f"no solver named {solver!r} (auto is resolved by run_policy)")
    prob = form.cvx_problem(bounded, solver)
    kwargs: dict[str, Any] = {"verbose": verbose, **settings.options(solver)}
    if solver == "qics":
        from lmisafe.solving.qics_backend import available

        if not available():
            return Attempt(
                solver,
                bounded,
                "solver_error",
                0.0,
                message="qics is not installed (pip install 'lmisafe[large]')",
            )
    if (solver == "clarabel" and settings.direct) or solver in ("ipm", "qics"):
        t0 = time.perf_counter()
        try:
            run = solve_direct(prob, settings, verbose, backend=solver)
        except cp.error.SolverError as e:
            wall = time.perf_counter() - t0
            return Attempt(solver, bounded, "solver_error", wall, message=str(e)[:200])
        except (ValueError, ArithmeticError) as e:  # numerical trouble inside the solver
            wall = time.perf_counter() - t0
            msg = f"{type(e).__name__}: {e}"[:200]
            return Attempt(solver, bounded, "solver_error", wall, message=msg)
        except MemoryError:  # ipm's dense data (or Clarabel's factor) does not fit
            wall = time.perf_counter() - t0
            return Attempt(solver, bounded, "solver_error", wall, message="out of memory")
        msg = run.note
        if run.status == "solver_error":
            msg = f"{solver}: no solution (numerical error)" + (f"; {msg}" if msg else "")
        return Attempt(
            solver,
            bounded,
            run.status,
            wall_time=run.wall_time,
            solve_time=run.solve_time,
            compile_time=run.compile_time,
            iterations=run.iterations,
            message=msg,
            ray=run.ray,
        )
    t0 = time.perf_counter()
    try:
        prob.solve(solver=cp.CLARABEL if solver == "clarabel" else cp.SCS, **kwargs)
        status = str(prob.status)
        msg = ""
    except cp.error.SolverError as e:
        status = "solver_error"
        msg = str(e).splitlines()[0][:200]
    except (ValueError, ArithmeticError) as e:  # numerical trouble inside the solver
        status = "solver_error"
        msg = f"{type(e).__name__}: {e}"[:200]
    wall = time.perf_counter() - t0
    att = Attempt(solver, bounded, status, wall_time=wall, message=msg)
    stats = getattr(prob, "solver_stats", None)
    if stats is not None and status != "solver_error":
        att.solve_time = stats.solve_time
        att.iterations = stats.num_iters
    ct = getattr(prob, "compilation_time", None)
    att.compile_time = float(ct) if isinstance(ct, int | float) else None
    return att


#: ``solver.name: auto`` picks lmisafe's ipm from this many states on (measured crossover).
IPM_FROM_NX = 12
#: ... unless its data would exceed this (estimate: :func:`_ipm_bytes_estimate`).  12 GiB:
#: Clarabel is no refuge above it -- at 64 x 16 it held 24 GiB itself (issue 21).
IPM_MAX_BYTES = 12 * 2**30


def _ipm_bytes_estimate(problem: Problem) -> int:
    """An estimate of ipm's data for the problem's LMIs, from the method's ``solver_size``
    (its variable count and PSD cone orders; 0 if it declares none), with every LMI read as
    congruence terms (:func:`lmisafe.solving.ipm.memory_bytes`)."""
    from lmisafe.solving.ipm import memory_bytes

    size = get_method(problem.method).solver_size
    if size is None:
        return 0
    m, orders = size(problem)
    return memory_bytes(m, orders)


def choose_solver(problem: Problem) -> tuple[str, str]:
    """``solver.name: auto`` (the default): the first solver for the problem's size, and why.

    Measured on random stabilizable systems (``bench/bench_suite.py --cell``, time to a
    verified certificate, docs/benchmarks.md): below n_x = 12 Clarabel is as fast or faster
    (4/64: 1.1 s against ipm's 1.7 s; its per-iteration cost is lower on small LMIs); from
    n_x = 12 on lmisafe's dense interior-point method is (12/64: 2.8 s against 3.2 s, 16/64:
    4.1 against 7.3 s, 24/16: 2.8 against 28 s, 32/16: 9.1 s against Clarabel's 238 s).  ipm
    takes linear objectives over LMIs only, so max-logdet (exponential cones) stays with
    Clarabel.  SCS verified only for n_x <= 4 and was slower there; it is Clarabel's fallback,
    and Clarabel is ipm's.
    """
    size = f"n_x = {problem.n_x}, N = {problem.N}, n_u = {problem.n_u}"
    need = _ipm_bytes_estimate(problem)
    if problem.n_x >= IPM_FROM_NX and need > IPM_MAX_BYTES:
        return "clarabel", (
            f"{size}: lmisafe's ipm would hold ~{need / 2**30:.1f} GiB of data "
            f"(> {IPM_MAX_BYTES / 2**30:g} GiB); Clarabel keeps it sparse"
        )
    if problem.design.objective == "max-logdet":
        return "clarabel", (
            f"{size}: max-logdet needs exponential cones, which lmisafe's ipm does not take"
        )
    if problem.n_x >= IPM_FROM_NX:
        return "ipm", (
            f"{size}: from n_x = {IPM_FROM_NX} on lmisafe's dense interior-point method (ipm) "
            "reached a verified certificate faster than Clarabel (e.g. 16/64: 4.1 s vs 7.3 s, "
            "32/16: 9 s vs 238 s; docs/benchmarks.md); QICS (if installed) or Clarabel is the "
            "fallback"
        )
    return "clarabel", (
        f"{size}: below n_x = {IPM_FROM_NX} Clarabel was as fast as lmisafe's ipm or faster "
        "(docs/benchmarks.md); SCS is the fallback"
    )


def solve_auxiliary(
    prob: Any, solver: str, settings: SolverSettings = DEFAULT_SETTINGS
) -> tuple[bool, str]:
    """Solve an auxiliary cvxpy Problem of a method's extraction (Theorem 3's OP1 (21)).

    Parameters
    ----------
    prob : cvxpy.Problem
        A small program built by the method (a fresh one per call).
    solver : str
        The problem's ``solver.name``: SCS for ``scs``, Clarabel otherwise (``auto`` and
        ``ipm`` included), through ``Problem.solve`` with ``settings``' options.
    settings : SolverSettings
        The policy's settings.

    Returns
    -------
    usable : bool
        Whether the variables hold a point: status ``optimal`` or ``optimal_inaccurate``.
        A solver error (or numerical trouble inside the solver) is not usable; the method
        then falls back to a point it can build without a solver.
    status : str
        The solver's status (``solver_error`` after an error), for the record.
    """
    import cvxpy as cp

    name = "scs" if solver == "scs" else "clarabel"
    try:
        prob.solve(solver=cp.SCS if name == "scs" else cp.CLARABEL, **settings.options(name))
    except (cp.error.SolverError, ValueError, ArithmeticError):
        return False, "solver_error"
    status = str(prob.status)
    return status in POINT_STATUSES, status


def _auxiliary_solver(settings: SolverSettings) -> AuxSolve:
    """:func:`solve_auxiliary` with ``settings`` (what the policy hands a formulation)."""

    def solve(prob: Any, solver: str) -> tuple[bool, str]:
        return solve_auxiliary(prob, solver, settings)

    return solve


def fallback_for(first: str) -> str:
    """The second solver of the plan: SCS after Clarabel; after ipm, QICS when it is
    installed (1.2-1.8x ipm's time on these programs, where Clarabel takes 25x at
    32 x 16), else Clarabel; Clarabel after QICS or SCS."""
    if first == "clarabel":
        return "scs"
    if first == "ipm":
        from lmisafe.solving.qics_backend import available

        return "qics" if available() else "clarabel"
    return "clarabel"


def run_policy(
    form: Formulation,
    problem: Problem,
    gate: Callable[[Attempt], tuple[bool, Any]],
    settings: SolverSettings = DEFAULT_SETTINGS,
    refute: Callable[[Attempt], Any] | None = None,
) -> SolveOutcome:
    """Run the fallback policy on ``form`` (already loaded with ``problem``'s data).

    Parameters
    ----------
    form : Formulation
        The program; its :attr:`~lmisafe.methods.formulation.Formulation.aux_solve` is set
        to :func:`solve_auxiliary` with ``settings``, so that ``form.extract()`` inside
        ``gate`` solves an auxiliary program (Theorem 3's OP1) under this policy.
    problem : Problem
        The problem (its ``solver`` section: first solver, fallback, verbosity).
    gate : callable
        ``gate(attempt)`` is called after every solve that returned a point; it extracts
        the candidate, re-checks it independently and returns (passed, candidate).
    settings : SolverSettings
        Every solver call's options (default :data:`~lmisafe.solving.settings.DEFAULT_SETTINGS`).
    refute : callable, optional
        ``refute(attempt)`` is called after every solve that reported infeasibility; it
        returns evidence (an object with ``proved`` and ``claim(margin)``, e.g. a checked
        Farkas certificate) or ``None``.  Only proved evidence makes the verdict
        ``infeasible``; otherwise the next attempt of the plan runs, and a run where a
        solver said infeasible but nothing proved it ends ``undecided``.

    Returns
    -------
    SolveOutcome
    """
    first = problem.solver.name
    auto = None
    if first == "auto":
        first, reason = choose_solver(problem)
        auto = {"chose": first, "reason": reason}
    elif first in ("ipm", "qics") and problem.design.objective == "max-logdet":
        # ipm and qics (here) take no exponential cones: asking them anyway would skip the
        # bounded retry of the solver that can (an infeasible problem then ended in exit 3)
        auto = {
            "chose": "clarabel",
            "reason": f"max-logdet needs exponential cones; {first} has none here",
            "replaced": first,
        }
        first = "clarabel"
    second = fallback_for(first)
    plan = [(first, False)]
    if form.has_bounded_variant:
        plan.append((first, True))
    if problem.solver.fallback:
        plan.append((second, False))
    out = SolveOutcome("failed", auto=auto)
    form.aux_solve = _auxiliary_solver(settings)
    said: list[Attempt] = []
    tried_refute: dict[bool, Any] = {}
    budget = problem.solver.time_limit
    started = time.perf_counter()
    for solver, bounded in plan:
        if budget is not None:
            left = budget - (time.perf_counter() - started)
            if left <= 0:
                out.timed_out = True
                break
            settings = with_time_limit(settings, solver, left)
        att = _call(form, solver, bounded, problem.solver.verbose, settings)
        out.attempts.append(att)
        if att.status in POINT_STATUSES:
            ok, cand = gate(att)
            att.verified = ok
            if ok:
                out.verdict, out.accepted = "feasible", cand
                out.message = f"feasible: {solver} returned a point that passed the check"
                return out
        elif att.status in INFEASIBLE_STATUSES:
            said.append(att)
            if refute is not None and bounded not in tried_refute:
                tried_refute[bounded] = refute(att)
            ev = tried_refute.get(bounded)
            if ev is not None and ev.proved:
                out.verdict, out.evidence = "infeasible", ev
                out.message = (
                    f"infeasible: {solver} reported it and a dual (Farkas) certificate that "
                    f"passed the independent check proved it: {ev.claim(problem.design.margin)}"
                )
                return out
            att.message = (att.message + " no checked Farkas certificate").strip()
    spent = (
        f"; the time budget solver.time_limit = {budget:g} s was spent"
        if budget is not None and (out.timed_out or time.perf_counter() - started > budget)
        else ""
    )
    if said:
        names = (
            ", ".join(f"{a.solver}{' (bounded)' if a.bounded else ''}: {a.status}" for a in said)
            + spent
        )
        out.verdict = "undecided"
        out.message = (
            f"undecided: {names}, but no dual (Farkas) certificate passed the independent "
            "check, so infeasibility is not proved; nothing trusted was produced (try "
            "another solver, a smaller design.margin, or rescaling the data)"
        )
        return out
    tried = ", ".join(
        f"{a.solver}{' (bounded)' if a.bounded else ''}: {a.status}"
        + (" but failed the independent check" if a.verified is False else "")
        for a in out.attempts
    )
    out.message = (
        "numerical failure, nothing trusted was produced (" + tried + spent + "); try "
        "another solver (--solver), a smaller design.margin, or rescaling the data"
    )
    return out


#: Each solver's name for a time limit in seconds (cvxpy's SCS keyword, Clarabel's and
#: QICS's settings, ipm's option).
TIME_LIMIT_KEYS = {
    "clarabel": "time_limit",
    "scs": "time_limit_secs",
    "ipm": "max_time",
    "qics": "max_time",
}


def with_time_limit(settings: SolverSettings, solver: str, seconds: float) -> SolverSettings:
    """``settings`` with ``solver`` limited to ``seconds`` (the rest of a time budget)."""
    from dataclasses import replace

    key = TIME_LIMIT_KEYS[solver]
    current = settings.options(solver)
    limit = min(float(current.get(key, seconds) or seconds), seconds)
    changed: dict[str, Any] = {solver: {**current, key: limit}}
    return replace(settings, **changed)
