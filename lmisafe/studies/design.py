"""``design()``: the Python API the ``lmisafe design`` command is a thin layer over::

    import lmisafe
    prob = lmisafe.load_problem("problems/example2.yaml")
    res = lmisafe.design(prob)
    res.status, res.certificate["barrier"]["P"]

One convex program when the problem is one (:func:`lmisafe.studies.pipeline.design_once`);
a search over programs when a scalar cannot be a variable of one SDP (paper formulation with
``max-h`` or ``design.sigma1: auto``: :mod:`lmisafe.studies.search`; a disturbance's rho or
lambda: :mod:`lmisafe.studies.disturbance`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from lmisafe.checking.certificate import jsonable
from lmisafe.errors import InputError
from lmisafe.solving.settings import DEFAULT_SETTINGS, SolverSettings
from lmisafe.status import Status
from lmisafe.studies.pipeline import DesignResult, closed_loop_precheck, design_once
from lmisafe.studies.search import design_searched

if TYPE_CHECKING:
    from lmisafe.methods.formulation import Formulation
    from lmisafe.model.problem import Problem

__all__ = [
    "DesignResult",
    "design",
    "design_max_h",
    "design_rounded",
    "round_significant",
    "searched",
]


def searched(problem: Problem) -> bool:
    """Whether the problem needs a sequence of programs (:mod:`lmisafe.studies.search`)."""
    d = problem.design
    return d.formulation == "paper" and (d.sigma1_auto or d.objective == "max-h")


def design(
    problem: Problem,
    formulation: Formulation | None = None,
    *,
    solver_margins: bool = True,
    settings: SolverSettings = DEFAULT_SETTINGS,
) -> DesignResult:
    """Solve the problem's method and return a verified certificate, or say why not.

    Parameters
    ----------
    problem : Problem
        From :func:`lmisafe.load_problem` (or :func:`lmisafe.problem_from_dict`).
    formulation : Formulation, optional
        A formulation built earlier for a problem of the same structure (a sweep re-uses
        it); its data are reset to ``problem``'s.  Given, exactly that one program is solved.
    solver_margins : bool
        Record each LMI's smallest eigenvalue in the solver's coordinates (see
        :func:`~lmisafe.studies.pipeline.design_once`).
    settings : SolverSettings
        The solvers' options and the direct path (:mod:`lmisafe.solving.settings`).

    Returns
    -------
    DesignResult
        ``status`` is ``feasible`` only if the certificate passed the independent check.
    """
    res = _design(problem, formulation, solver_margins=solver_margins, settings=settings)
    if not res.feasible:
        why = initial_outside_safe(problem)
        if why and why not in res.message:
            res.message = f"{why}; {res.message}"
    return res


def initial_outside_safe(problem: Problem) -> str | None:
    """Why no barrier can exist for any gain when I is not inside S (every method needs
    I ⊆ B ⊆ S), in words, or None: for an ellipsoid I, max over I of x'Sx/s > 1 or of f'x
    over a face's g; for a polytope I, a vertex outside.  Said directly (issue 31) next to
    whatever proved or failed to prove the verdict."""
    from lmisafe.model.sets import containment_ratio, farthest_point, support_point

    tol = 1e-9
    poly = problem.initial_polytope
    try:
        if poly is None:
            H, h = problem.H, problem.h
            if problem.S_given:
                ratio = containment_ratio(H, h, problem.S, problem.s)
                if ratio > 1 + tol:
                    x = farthest_point(problem.S / problem.s, H, h)
                    return (
                        f"I is not inside S: max over I of x'Sx/s = {ratio:.6g} > 1 (at x = "
                        f"{np.array2string(x, precision=4)}), so no barrier with I ⊆ B ⊆ S "
                        f"exists for any gain (I fits in S up to initial.h = "
                        f"{h / ratio:.6g})"
                    )
            pts = []
            if problem.safe_faces is not None:
                F, g = problem.safe_faces.inequalities()
                for k in range(len(g)):
                    pts.append(support_point(F[k], H, h))
        else:
            r = float(np.sqrt(problem.h))
            pts = [r * v for v in poly.points]
            if poly.box is not None:
                pts += [-x for x in pts]
        levels_outside = [x for x in pts if _outside(problem, x, tol)]
        if levels_outside:
            x = levels_outside[0]
            return (
                f"I is not inside the safe set: the point x = {np.array2string(x, precision=4)} "
                "of I is outside it, so no barrier with I ⊆ B ⊆ S exists for any gain"
            )
    except (np.linalg.LinAlgError, ValueError):
        return None
    return None


def _outside(problem: Problem, x: np.ndarray, tol: float) -> bool:
    if problem.S_given and float(x @ problem.S @ x) / problem.s > 1 + tol:
        return True
    if problem.safe_faces is not None:
        F, g = problem.safe_faces.inequalities()
        return bool(np.any(F @ x > g * (1 + tol)))
    return False


def _design(
    problem: Problem,
    formulation: Formulation | None = None,
    *,
    solver_margins: bool = True,
    settings: SolverSettings = DEFAULT_SETTINGS,
) -> DesignResult:
    """:func:`design` without the I ⊄ S explanation."""
    dist = problem.disturbance
    if dist is not None and dist.scalar is None:  # rho / lambda searched (issue 29)
        from dataclasses import replace

        from lmisafe.studies.disturbance import design_disturbance

        # a probe's "infeasible" is never a verdict (one scalar says nothing of the
        # others): no Farkas proof is sought for it
        quick = replace(settings, prove_infeasibility=False)

        def run(pr: Problem, form: Formulation | None) -> DesignResult:
            return design(pr, form, solver_margins=solver_margins, settings=quick)

        return design_disturbance(problem, run, formulation)
    if formulation is None and problem.design.gain_digits is not None:
        return design_rounded(problem, solver_margins=solver_margins, settings=settings)
    if formulation is None and searched(problem):
        pre = closed_loop_precheck(problem)
        if pre is not None:
            return DesignResult(Status.INFEASIBLE, pre[0], problem, evidence=pre[1])
        return design_searched(problem, settings)
    if formulation is None and problem.design.objective == "max-h":
        return design_max_h(problem, solver_margins=solver_margins, settings=settings)
    return design_once(problem, formulation, solver_margins=solver_margins, settings=settings)


#: At most this many max-h programs (the ladder to a first answer, then each balanced at
#: the previous answer).
MAX_H_ROUNDS = 12
#: The ladder's levels: h_S, 10^-3 h_S, ..., 10^-(3 MAX_H_LADDER) h_S.
MAX_H_LADDER = 8
#: Two successive max-h answers within this (relative) have settled.
MAX_H_SETTLED = 1e-5


def _accepted_bounded(res: DesignResult) -> bool:
    """Whether the accepted attempt solved under the auxiliary bound (the bounded retry)."""
    cert = res.certificate or {}
    return bool(cert.get("solver", {}).get("bounded"))


def design_max_h(
    problem: Problem,
    *,
    solver_margins: bool = True,
    settings: SolverSettings = DEFAULT_SETTINGS,
) -> DesignResult:
    """``max-h`` in one SDP per round, balanced at the scale of the answer (issue 26).

    The file's ``initial.h`` is replaced by the optimum, so it must not set the coordinates
    the program is solved in (:func:`~lmisafe.methods.scaling.balance` reads H/h when the
    initial set lies far inside S): the first round balances at the containment level
    h_S = max {h : E(H, h) ⊆ S} (every answer is below it: I ⊆ B ⊆ S), each next round at
    the previous answer, until the coordinates stop changing or two answers agree to
    :data:`MAX_H_SETTLED` (at most :data:`MAX_H_ROUNDS` rounds).  When the round at h_S
    gives no verified certificate (a failure, or a proof of infeasibility in coordinates
    balanced at a level far from the answer), levels 10^-3, 10^-6, ... times h_S are tried
    until one does; "infeasible" only when no level certifies any h.  The answer of the
    last verified round (balanced at the answer before it) is returned, so that where the
    rounds start does not matter; one reached under the bounded retry's auxiliary bound is
    a verified lower bound, and the certificate's ``max_h`` section says so
    (``largest: false``).
    """
    from lmisafe.methods.scaling import balance, containment_level
    from lmisafe.studies.pipeline import build_formulation

    try:
        level = containment_level(problem)
    except np.linalg.LinAlgError:
        level = problem.h
    # h_S first, then a decade ladder down from it until one round verifies (where the
    # answer lies far below h_S, coordinates balanced at h_S can be too coarse for the
    # margin); never the file's h, which the optimum replaces
    ladder = [level * 10.0**-k for k in range(0, MAX_H_LADDER * 3 + 1, 3)]
    levels = list(ladder)
    tried: list[Any] = []
    rounds: list[dict[str, Any]] = []
    best: DesignResult | None = None  # the last verified round: balanced at the answer
    first: DesignResult | None = None
    proved: DesignResult | None = None
    while levels and len(rounds) < MAX_H_ROUNDS:
        level = levels.pop(0)
        scaling = balance(problem, h=level)[1]
        if any(not scaling.differs_from(t) for t in tried):
            continue  # the same coordinates as a round already solved: nothing new
        tried.append(scaling)
        form = build_formulation(problem, scaling)
        res = design_once(problem, form, solver_margins=solver_margins, settings=settings)
        first = first or res
        answer = res.problem.h if res.feasible else None
        rounds.append({"balanced_at": level, "h": answer, "status": str(res.status)})
        if not res.feasible:
            if best is not None:
                break  # a later round failed: keep the verified answer of an earlier one
            if res.status is Status.INFEASIBLE:
                # proved in the coordinates of this level (re-proved in the problem's own):
                # the next level of the ladder may still certify some h
                proved = proved or res
            continue
        assert answer is not None
        best = res
        if abs(answer - level) <= MAX_H_SETTLED * answer:
            break
        levels = [answer]
    if best is None:
        assert first is not None
        return proved or first
    largest = not _accepted_bounded(best)
    meaning = (
        "the largest h the method's LMIs certify, balanced at the scale of the answer"
        if largest
        else "a verified lower bound on the largest h: the accepted solve ran under the "
        "bounded retry's auxiliary bound, which may cap the answer"
    )
    assert best.certificate is not None
    best.certificate = {
        **best.certificate,
        "max_h": {"rounds": rounds, "largest": largest, "meaning": meaning},
    }
    if not largest:
        best.message = (best.message + " " + meaning).strip()
    return best


#: ``design.gain_digits``: when the gain rounded to d digits is not certified, d + 1, ...
#: up to this many are tried (and the report says so).
MAX_GAIN_DIGITS = 10


def round_significant(K: Any, digits: int) -> np.ndarray:
    """Every entry of ``K`` rounded to ``digits`` significant digits (the shortest decimal,
    so the stored number is what a person types)."""
    return np.vectorize(lambda x: float(f"{float(x):.{digits}g}"), otypes=[float])(
        np.asarray(K, dtype=float)
    )


def _measure(cert: dict[str, Any] | None, objective: str) -> tuple[str, float] | None:
    """(name, value) of what the objective measures on a certificate's barrier (larger is
    better): the certified h for max-h, vol(B)/vol(S) for max-logdet, else trace (P/p)^-1."""
    from lmisafe.checking.certificate import Certificate

    if cert is None:
        return None
    try:
        m = Certificate.of(cert, "design").barrier_measures()
    except (InputError, ValueError, np.linalg.LinAlgError):
        return None
    if objective == "max-h":
        return "h", m["h"]
    if objective == "max-logdet":
        return "vol(B)/vol(S)", m["volume_ratio"]
    return "trace (P/p)^-1", m["trace_B"]


def design_rounded(
    problem: Problem,
    *,
    solver_margins: bool = True,
    settings: SolverSettings = DEFAULT_SETTINGS,
) -> DesignResult:
    """``design.gain_digits: d``: a gain that survives implementation (issue 31).

    Designs K with the problem's method (unrounded), rounds every entry to d significant
    digits and certifies *that* K with the method's given-K counterpart
    (:attr:`lmisafe.methods.Method.analysis`, e.g. ``theorem4-analysis``), same objective,
    sets and limits: the certificate's K is the rounded one, and its ``rounding`` section
    records the digits, the unrounded K and what the rounding cost in the objective's
    measure.  When the rounded K is not certified, d + 1, d + 2, ... digits are tried (up
    to :data:`MAX_GAIN_DIGITS`) and the message says so; if none is, the result is the
    last analysis's verdict about the rounded gain.
    """
    from dataclasses import replace

    from lmisafe.methods import get_method

    d = problem.design
    digits = d.gain_digits
    assert digits is not None
    method = get_method(problem.method)
    unrounded = design(
        problem.with_changes(design=replace(d, gain_digits=None)),
        solver_margins=solver_margins,
        settings=settings,
    )
    if not unrounded.feasible or unrounded.certificate is None:
        return unrounded
    K = np.asarray(unrounded.certificate["controller"]["K"], dtype=float)
    before = _measure(unrounded.certificate, d.objective)
    assert method.analysis is not None
    tried: list[int] = []
    res = unrounded
    for n in range(digits, MAX_GAIN_DIGITS + 1):
        Kd = round_significant(K, n)
        analysed = problem.with_changes(
            K=Kd, design=replace(d, method=method.analysis, gain_digits=None)
        )
        res = design(analysed, solver_margins=solver_margins, settings=settings)
        tried.append(n)
        if res.feasible:
            break
    after = _measure(res.certificate, d.objective)
    more = (
        f"; K rounded to {digits} digits was not certified, so {tried[-1]} digits are used"
        if len(tried) > 1 and res.feasible
        else ""
    )
    if not res.feasible:
        res.message = (
            f"the designed gain rounded to {digits}..{tried[-1]} significant digits is not "
            f"certified by {method.analysis}: {res.message}"
        )
        return res
    cost = None
    if before and after and before[1] > 0:
        cost = 1.0 - after[1] / before[1]
    rounding = {
        "digits": tried[-1],
        "requested_digits": digits,
        "method": problem.method,
        "K_unrounded": K,
        "objective": d.objective,
        "measure": before[0] if before else None,
        "unrounded": before[1] if before else None,
        "rounded": after[1] if after else None,
        "cost": cost,
    }
    assert res.certificate is not None
    res.certificate = {**res.certificate, "rounding": jsonable(rounding)}
    cost_words = (
        f"; rounding cost {100 * cost:.3g} % of {before[0]} ({before[1]:.6g} unrounded, "
        f"{after[1]:.6g} rounded)"
        if cost is not None and before and after
        else ""
    )
    res.message = (
        f"{res.message} (K rounded to {tried[-1]} significant digits, certified with "
        f"{method.analysis}{cost_words}{more})"
    ).strip()
    return res
