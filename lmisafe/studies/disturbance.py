"""The one-scalar search of a design under disturbance (issue 29).

A disturbance's LMIs (:mod:`lmisafe.methods.disturbance`) are convex once one scalar is
fixed: the level rho of I inside B (energy: I ⊆ E(P, rho), kappa delta <= 1 - rho) or the
S-procedure multiplier lambda (amplitude).  When the problem names none
(``disturbance.rho`` / ``disturbance.lambda`` absent or ``auto``) it is searched here, every
probe a full design (solved, mapped back, verified: :func:`lmisafe.studies.pipeline.design_once`):

1. a grid (rho in (0, 1); lambda on a log grid spanning six decades around the plant's
   rates, the largest |eig(A_i)|), scored by the certified level of ``max-disturbance``
   (or, for ``max-h``, by the certified h);
2. a golden-section search between the grid neighbours of the best point (the level is
   quasi-concave in rho: the module doc of :mod:`lmisafe.methods.disturbance`);
   (``min-l2-gain``: by the smallest kappa = gamma^2);
3. for any other objective (max-trace, max-logdet, feasibility at the given level): one
   design with that objective at the best scalar.

The result is the best verified design; its certificate embeds the scalar it was built at
and records the probes (``search``).  What this search does not prove: a best level is a
verified lower bound on the largest level the LMIs certify over every scalar (a fine grid
and the quasi-concavity make it close, not a proof); no probe verified gives ``undecided``,
never ``infeasible`` (a Farkas certificate at one scalar says nothing about the others).

References
----------
Hu, Lin & Chen, Automatica 38(2) 2002 (the line search over the S-procedure multiplier);
Tarbouriech et al. (2011), ch. 5.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from typing import TYPE_CHECKING, Any

import numpy as np

from lmisafe.status import Status
from lmisafe.studies.pipeline import DesignResult

if TYPE_CHECKING:
    from lmisafe.methods.formulation import Formulation
    from lmisafe.model.problem import Problem

__all__ = ["GOLDEN_STEPS", "design_disturbance", "scalar_grid"]

#: Golden-section steps after the grid (each shrinks the bracket by 0.618: 14 steps take
#: the grid's spacing to about 1e-3 of it; the level is flat at its maximum).
GOLDEN_STEPS = 12
#: The energy grid for rho, and the amplitude grid's decades around the plant's rate.
RHO_GRID = tuple(float(x) for x in np.linspace(0.05, 0.95, 10))
LAMBDA_DECADES = (-4.0, 2.0)
LAMBDA_POINTS = 13

#: Runs one design of a problem whose scalar is fixed: (problem, formulation or None).
Run = Callable[["Problem", "Formulation | None"], DesignResult]


def scalar_grid(problem: Problem) -> tuple[list[float], bool]:
    """(the grid of the searched scalar, whether it is searched in log scale)."""
    dist = problem.disturbance
    assert dist is not None
    if dist.kind == "energy":
        low = _rho_low(problem)
        return [low + (1 - low) * x for x in RHO_GRID], False
    if problem.discrete:  # lambda is a per-step rate (lambda < 1): the size of one step
        n = problem.n_x
        rate = max(float(np.linalg.norm(np.asarray(A) - np.eye(n), 2)) for A in problem.A)
    else:
        rate = max(float(np.max(np.abs(np.linalg.eigvals(A)))) for A in problem.A)
    rate = max(rate, 1e-3)
    lo, hi = LAMBDA_DECADES
    return [rate * 10.0**e for e in np.linspace(lo, hi, LAMBDA_POINTS)], True


def _rho_low(problem: Problem) -> float:
    """I ⊆ E(P, rho) ⊆ E(P, 1) ⊆ S needs rho >= h / h_S (h_S: the largest h with
    E(H, h) ⊆ S): the low end of the energy grid (0 if h_S cannot be computed)."""
    from lmisafe.methods.scaling import containment_level

    try:
        return min(problem.h / containment_level(problem), 0.9)
    except (np.linalg.LinAlgError, ZeroDivisionError):
        return 0.0


def _with_scalar(problem: Problem, x: float, objective: str | None = None) -> Problem:
    dist = problem.disturbance
    assert dist is not None
    out = problem.with_changes(disturbance=dist.with_scalar(x))
    if objective is not None:
        out = out.with_changes(design=replace(out.design, objective=objective))
    return out


def _score(res: DesignResult, objective: str) -> float:
    if not res.feasible:
        return -np.inf
    if objective == "max-h":
        return float(res.problem.h)
    if objective == "min-l2-gain":  # the smallest gamma^2 = kappa scores best
        assert res.certificate is not None
        return -float(res.certificate["disturbance"]["kappa"])
    dist = res.problem.disturbance
    assert dist is not None
    return float(dist.level)


def design_disturbance(
    problem: Problem, run: Run, formulation: Formulation | None = None
) -> DesignResult:
    """The best verified design over the disturbance's scalar (see the module doc).

    ``run`` designs a problem with the scalar fixed (:func:`lmisafe.studies.design.design`
    is passed here, so that max-h keeps its rounds); ``formulation``, a program built for
    this problem's structure, is re-used for the probes of ``max-disturbance``.
    """
    from lmisafe.methods.scaling import balance, containment_level
    from lmisafe.studies.pipeline import build_formulation

    objective = problem.design.objective
    searched = objective if objective in ("max-h", "min-l2-gain") else "max-disturbance"
    probe_problem = problem if objective == searched else _with_scalar(problem, 0.5, searched)
    form = formulation if objective == searched else None
    if form is None:
        # balanced at the safe set's scale (h_S), not at the initial set's: B fills S
        # whatever I is (a tiny I, x(0) near 0, would otherwise set the coordinates); max-h's
        # rounds (each balanced at the answer before) run once, at the best scalar
        first = _with_scalar(probe_problem, scalar_grid(problem)[0][0])
        try:
            scaling = balance(first, h=containment_level(first))[1]
        except np.linalg.LinAlgError:
            scaling = None
        form = build_formulation(first, scaling)
    grid, log = scalar_grid(problem)
    low = _rho_low(problem)
    probes: list[dict[str, Any]] = []
    results: dict[float, DesignResult] = {}

    # a probe runs its first solver only (no second-solver fallback: an infeasible probe
    # is no verdict, and SCS's retry of one costs seconds); the best is re-run as given
    quick = probe_problem.with_changes(solver=replace(problem.solver, fallback=False))

    def probe(x: float) -> float:
        if x in results:
            return _score(results[x], searched)
        res = run(_with_scalar(quick, x), form)
        results[x] = res
        sc = _score(res, searched)
        probes.append(
            {"scalar": x, "score": sc if np.isfinite(sc) else None, "status": str(res.status)}
        )
        return sc

    scores = [probe(x) for x in grid]
    k = int(np.argmax(scores))
    if np.isfinite(scores[k]):
        # the bracket of the best grid point; at the grid's low end, down to its bound (the
        # optimum of a tiny initial set is rho -> h / h_S)
        a = grid[k - 1] if k > 0 else (grid[0] / 10.0 if log else low)
        b = grid[min(k + 1, len(grid) - 1)]
        _golden(probe, a, b, log)
    best_x, best = max(results.items(), key=lambda kv: _score(kv[1], searched))
    dist = problem.disturbance
    assert dist is not None
    name = dist.scalar_name
    record = {
        "scalar": name,
        "scored_by": searched,
        "probes": probes,
        "best": best_x,
        "meaning": f"{name} searched (a grid, then golden section); each probe a verified "
        "design; the best is a verified lower bound on what the LMIs certify over every "
        f"{name}",
    }
    if objective not in ("max-h", "max-disturbance", "min-l2-gain") and best.feasible:
        best = run(_with_scalar(problem, best_x), None)
    elif objective != "max-h" and best.feasible:  # the best probe, with the file's solver
        again = run(_with_scalar(problem, best_x), form)
        if again.feasible and _score(again, searched) >= _score(best, searched):
            best = again
    elif objective == "max-h" and best.feasible:  # max-h's own rounds at the best scalar
        final = run(_with_scalar(problem, best_x), None)
        if final.feasible and final.problem.h >= best.problem.h:
            best = final
    if not best.feasible:
        tried = results[grid[0]]
        status = Status.UNDECIDED if best.status is Status.INFEASIBLE else best.status
        msg = (
            f"undecided: no {name} probed gave a verified design under the disturbance "
            f"({len(probes)} probes; an infeasibility at one {name} is not a proof for the others)"
        )
        if status is not Status.UNDECIDED:
            msg = best.message
        return DesignResult(status, msg, problem, attempts=tried.attempts)
    assert best.certificate is not None
    best.certificate = {**best.certificate, "search": record}
    return best


def _golden(f: Callable[[float], float], a: float, b: float, log: bool) -> None:
    """Golden-section maximization of ``f`` on [a, b] (in log scale if ``log``); the probes
    are kept by ``f`` itself."""
    to = np.log if log else (lambda t: t)
    back = np.exp if log else (lambda t: t)
    lo, hi = float(to(a)), float(to(b))
    g = (np.sqrt(5.0) - 1.0) / 2.0
    c, d = hi - g * (hi - lo), lo + g * (hi - lo)
    fc, fd = f(float(back(c))), f(float(back(d)))
    for _ in range(GOLDEN_STEPS):
        if fc >= fd:
            hi, d, fd = d, c, fc
            c = hi - g * (hi - lo)
            fc = f(float(back(c)))
        else:
            lo, c, fc = c, d, fd
            d = lo + g * (hi - lo)
            fd = f(float(back(d)))
