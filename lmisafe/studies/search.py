"""Searches over a scalar that one convex program cannot optimize: h and sigma1 (paper).

* :func:`largest_h` — objective ``max-h`` with the paper's formulation.  h multiplies the
  variable sigma2 in (22), so h cannot be a variable of one SDP; but feasibility is monotone
  (decreasing) in h -- the method registry states it with its proof from (22)
  (:meth:`lmisafe.methods.Method.monotone_in` for ``initial.h``, see
  :data:`lmisafe.methods.containment.SET_MONOTONE`), and :func:`largest_h` reads it from
  there -- so bisection on [0, h_geo] (:func:`lmisafe.studies.bisection.find_boundary`) is
  exact up to its tolerance.  h_geo is the
  geometric bound E(H, h) ⊆ E(S, s) (no barrier fits between I and S beyond it).  Every step
  is a full :func:`lmisafe.studies.pipeline.design_once` (solver policy + independent
  check) on the same compiled formulation (h is a cvxpy Parameter); a numerical failure
  counts as "not certified" (said in the message).  The result is the verified certificate
  at the lower end of the final bracket: its ``problem.initial.h`` is the largest certified level.
  (The exact formulation does not need this: h enters linearly, one SDP.)
* :func:`best_sigma1` — ``design.sigma1: auto`` (paper formulation; Remark 2 fixes
  sigma1 = 1).  Each sigma1 > 0 is a convex problem.  The search is a grid on log sigma1,
  centred at 1/s (the value for which (23), (25) become the exact B ⊆ S at p = 1), over
  [10^-1.5, 10] / s in quarter decades (visited from the centre outwards), then a pattern
  refinement: four times, halve the
  step and try best * 10^(±step).  It compares the barrier *set* each certificate certifies
  (:meth:`~lmisafe.checking.certificate.Certificate.barrier_measures`: trace or log det of
  (P/p)^-1, or the largest h for max-h), not the raw W, which a smaller sigma1 inflates
  while shrinking p.  For
  ``feasibility`` it stops at the first sigma1 (from the centre outwards) that certifies.
  It is a heuristic: the result is the best sigma1 *evaluated*, and the certificate is a
  verified certificate of the paper's LMIs for that fixed sigma1.  For max-h, a candidate
  sigma1 is first probed at (1 + tol) times the best h so far (one solve) and bisected only
  if it certifies there.  Search steps use the first solver only (its bounded retry
  included, no second-solver fallback: see :func:`step_problem`).

A certificate from a search carries a ``search`` section (what was searched, the bracket or
grid, the number of solves); verification ignores it.  The bisection is the one
``lmisafe sweep --bisect`` uses (:mod:`lmisafe.studies.bisection`).

References
----------
Lacerda & Silva, Theorem 4 / Corollary 5 (22)-(25), Remark 2; Boyd et al., *LMIs in System
and Control Theory* (1994), sec. 2.2.5 (GEVPs are quasi-convex: bisection).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from lmisafe.checking.certificate import Certificate
from lmisafe.methods import get_method
from lmisafe.model.problem import Problem
from lmisafe.model.sets import containment_ratio
from lmisafe.solving.settings import DEFAULT_SETTINGS, SolverSettings
from lmisafe.status import Status
from lmisafe.studies.bisection import Side, feasible_side, find_boundary
from lmisafe.studies.pipeline import DesignResult, build_formulation, design_once

if TYPE_CHECKING:
    from lmisafe.methods.formulation import Formulation

__all__ = [
    "best_sigma1",
    "design_searched",
    "h_upper",
    "largest_h",
    "step_problem",
    "step_settings",
]

H_REL_TOL = 1e-3
#: The h search gives up when nothing is certified down to this fraction of h_geo.
H_RESOLUTION = 1e-9
SIGMA1_GRID = tuple(10.0 ** (k / 4) for k in range(-6, 5))  # times 1/s
SIGMA1_REFINE = 4


@dataclass
class _Counter:
    solves: int = 0
    statuses: dict[str, int] = field(default_factory=dict)

    def add(self, status: str) -> None:
        self.solves += 1
        self.statuses[status] = self.statuses.get(status, 0) + 1


def h_upper(problem: Problem) -> float:
    """The largest h with E(H, h) ⊆ E(S, s): 1 / max over x'Hx <= 1 of x'Sx / s."""
    return 1.0 / containment_ratio(problem.H, 1.0, problem.S, problem.s)


def _fixed(problem: Problem, **design: Any) -> Problem:
    return problem.with_changes(design=replace(problem.design, **design))


def step_problem(problem: Problem) -> Problem:
    """The problem as solved at a search step: first solver only (with its bounded retry).

    The second solver (SCS at tolerance 1e-9) is what makes a step slow (seconds) at the
    boundary, where a search spends most of its steps; a step it would have rescued counts
    as not certified, which can only lower the result, never make it unsound.
    """
    return problem.with_changes(solver=replace(problem.solver, fallback=False))


def _solve(
    problem: Problem,
    form: Formulation | None,
    count: _Counter,
    settings: SolverSettings = DEFAULT_SETTINGS,
) -> tuple[DesignResult, Formulation]:
    if form is None:
        form = build_formulation(problem)
    res = design_once(problem, formulation=form, settings=settings)
    count.add(res.status)
    return res, form


def step_settings(settings: SolverSettings) -> SolverSettings:
    """A search step's settings: no Farkas proof of an "infeasible" (a step's answer is only
    "certified or not"; the proof would double the cost of every uncertified step)."""
    return replace(settings, prove_infeasibility=False)


def _h_side(problem: Problem) -> Side:
    """``below``: feasibility decreases in h, as the problem's method declares (module
    docstring); a method whose paper formulation does not declare it cannot be bisected."""
    direction, reason = get_method(problem.method).monotone_in("initial.h", problem.formulation)
    side = feasible_side(direction)
    if side != "below":
        raise RuntimeError(f"bisection on h needs feasibility decreasing in h: {reason}")
    return side


def largest_h(
    problem: Problem,
    form: Formulation | None = None,
    rel_tol: float = H_REL_TOL,
    start: float | None = None,
    floor: float | None = None,
    count: _Counter | None = None,
    settings: SolverSettings = DEFAULT_SETTINGS,
) -> DesignResult:
    """Bisection on h for the paper formulation (see the module docstring).

    The bracket starts as [0, h_geo] (neither end solved) and is halved until it is at most
    ``rel_tol`` times its upper end wide (or the upper end is below ``H_RESOLUTION * h_geo``:
    nothing certified); a numerical failure counts as not certified and is counted.

    ``start`` is the first level probed (default: the problem's h, if below h_geo);
    ``floor`` a level known to be certified (its certificate is not kept: the search
    re-certifies ``floor * (1 + rel_tol)`` first and gives up early when that fails, which is
    how :func:`best_sigma1` prunes).  Returns the DesignResult at the largest certified h, or
    the last unsuccessful one.
    """
    count = count if count is not None else _Counter()
    problem = step_problem(problem)
    h_geo = h_upper(problem)
    if form is None:
        # one program for every step, balanced at the top of the bracket, not at the file's
        # h (which the search replaces, issue 26): its coordinates depend on the problem only
        from lmisafe.methods.scaling import balance

        form = build_formulation(problem, balance(problem, h=h_geo)[1])
    solved: dict[float, DesignResult] = {}
    last: DesignResult | None = None

    def probe(h: float) -> Status:
        nonlocal form, last
        res, form = _solve(problem.with_changes(h=h), form, count, step_settings(settings))
        solved[h] = last = res
        # a step only asks "certified or not": a solver's unproved "infeasible" is "not"
        return Status.INFEASIBLE if res.status is Status.UNDECIDED else res.status

    first = start if start is not None else problem.h
    if floor is not None:
        first = floor * (1 + rel_tol)
    found = find_boundary(
        probe,
        0.0,
        h_geo,
        side=_h_side(problem),
        probe_ends=False,
        rel_tol=rel_tol,
        resolution=H_RESOLUTION * h_geo,
        failures="as-infeasible",
        start=first,
        prune=floor is not None,
    )
    lo, hi, failed = found.feasible, found.infeasible, found.failures
    assert hi is not None  # the ends are not probed: h_geo at worst
    if lo is None:
        assert last is not None
        return DesignResult(
            last.status,
            f"no level h certified (down to {hi:.6g}): {last.message}",
            problem,
            attempts=last.attempts,
        )
    best = solved[lo]
    assert best.certificate is not None
    best.certificate["search"] = {
        "kind": "bisection on h (paper formulation, monotone feasibility)",
        "bracket": [lo, hi],
        "rel_tol": rel_tol,
        "solves": count.solves,
        "failed_steps": failed,
    }
    note = f" ({failed} numerical failures counted as not certified)" if failed else ""
    best.message = (
        f"largest certified h = {lo:.6g} (h in [{lo:.6g}, {hi:.6g}) by bisection, "
        f"{count.solves} solves){note}"
    )
    return best


def _score(res: DesignResult, objective: str) -> float:
    if not res.feasible or res.certificate is None:
        return -np.inf
    m = Certificate.of(res.certificate).barrier_measures()
    return {"max-trace": m["trace_B"], "max-logdet": m["logdet_B"], "max-h": m["h"]}.get(
        objective, 0.0
    )


def best_sigma1(problem: Problem, settings: SolverSettings = DEFAULT_SETTINGS) -> DesignResult:
    """``design.sigma1: auto`` for the paper formulation (see the module docstring)."""
    objective = problem.design.objective
    count = _Counter()
    center = 1.0 / problem.s
    form: Formulation | None = None
    best: tuple[float, float, DesignResult] | None = None  # (score, sigma1, result)
    tried: list[dict[str, Any]] = []
    last: DesignResult | None = None

    def evaluate(sigma1: float) -> DesignResult:
        nonlocal form, last
        pr = step_problem(_fixed(problem, sigma1=float(sigma1), sigma1_auto=False))
        if objective == "max-h":
            if form is None:
                form = build_formulation(pr)
            floor = best[0] if best is not None else None
            res = largest_h(pr, form, floor=floor, count=count, settings=settings)
        else:
            res, form = _solve(pr, form, count, step_settings(settings))
        last = res
        sc = _score(res, objective)
        tried.append(
            {"sigma1": float(sigma1), "status": res.status, "score": sc if res.feasible else None}
        )
        return res

    def consider(sigma1: float) -> bool:
        nonlocal best
        res = evaluate(sigma1)
        sc = _score(res, objective)
        if res.feasible and (best is None or sc > best[0]):
            best = (sc, sigma1, res)
            return True
        return False

    order: Callable[[float], float] = lambda k: abs(np.log10(k))  # noqa: E731
    # From the centre outwards: for max-h an early good sigma1 prunes the others to one
    # solve each; for feasibility the first that certifies is the answer.
    grid = sorted(SIGMA1_GRID, key=order)
    for k in grid:
        consider(center * k)
        if objective == "feasibility" and best is not None:
            break
    if best is not None and objective != "feasibility":
        step = 0.25
        for _ in range(SIGMA1_REFINE):
            step /= 2
            s0 = best[1]
            for cand in (s0 * 10.0**step, s0 * 10.0**-step):
                if consider(cand):
                    break
    if best is None:
        assert last is not None
        status = Status.INFEASIBLE if count.statuses.get("infeasible") else last.status
        lo, hi = center * min(SIGMA1_GRID), center * max(SIGMA1_GRID)
        return DesignResult(
            status,
            f"no sigma1 in [{lo:.3g}, {hi:.3g}] gave a certificate ({count.solves} solves; "
            f"{count.statuses}): {last.message}",
            problem,
            attempts=last.attempts,
        )
    score, sigma1, res = best
    assert res.certificate is not None
    inner = res.certificate.get("search")
    res.certificate["search"] = {
        "kind": "sigma1 (paper formulation): log grid then pattern refinement",
        "sigma1": sigma1,
        "score": score,
        "tried": tried,
        "solves": count.solves,
        **({"h_search": inner} if inner else {}),
    }
    res.message = f"sigma1 = {sigma1:.4g} chosen by search ({count.solves} solves); " + res.message
    return res


def design_searched(problem: Problem, settings: SolverSettings = DEFAULT_SETTINGS) -> DesignResult:
    """The searches of :func:`lmisafe.studies.design.design`: sigma1 auto, paper max-h."""
    if problem.design.sigma1_auto:
        return best_sigma1(problem, settings)
    return largest_h(problem, settings=settings)
