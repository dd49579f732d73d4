"""What binds: how far each ingredient of a problem must move for the method to certify it
(``lmisafe design --explain``).

Three one-parameter questions, each answered by verified designs (never a solver's word):

* **the initial set I = E(H, h)**: the largest certified h (objective ``max-h``: one SDP in
  the exact formulation, the bisection of :func:`lmisafe.studies.search.largest_h` in the
  paper's); the factor h*/h is how far I must shrink (its level; its radii shrink by the
  square root) -- or, for a feasible problem, how far it could grow;
* **the safe set S = E(S, s)**: the smallest factor c with S scaled to E(S, c s) certified;
* **the actuator limits mu_0**: the smallest factor c with every limit scaled to c mu_0(j)
  certified (methods that use saturation).

For S and mu_0, feasibility is monotone increasing in the factor when the method's registry
entry says so (:meth:`lmisafe.methods.Method.monotone_in` for ``safe.s`` and
``saturation.u_max``: the proofs are stated there); the search doubles (or halves) the factor
from 1 until the verdict changes, up to :data:`SCALE_RANGE`, then bisects the bracket with
:func:`lmisafe.studies.bisection.find_boundary` to a relative :data:`REL_TOL`.  The factor
reported is the feasible end of the final bracket, and its certificate is kept (verified);
the other end is "not certified" (search steps do not prove infeasibility: a step only asks
"certified or not"), so the true threshold lies in the bracket up to that caveat.  Where no
monotonicity is stated the search still runs and says that the bracket assumes it.

References
----------
Boyd et al., *LMIs in System and Control Theory* (1994), sec. 2.2.5 (quasi-convex problems:
bisection on the parameter, a convex feasibility problem at each step).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from dataclasses import field as dc_field
from typing import Any

from lmisafe.errors import LmisafeError
from lmisafe.methods import USES, get_method
from lmisafe.model.problem import Problem
from lmisafe.solving.settings import DEFAULT_SETTINGS, SolverSettings
from lmisafe.status import Status
from lmisafe.studies.bisection import find_boundary
from lmisafe.studies.design import design
from lmisafe.studies.pipeline import DesignResult
from lmisafe.studies.search import step_problem, step_settings

__all__ = ["REL_TOL", "SCALE_RANGE", "Explanation", "Move", "explain"]

#: The relative width of a final bracket.
REL_TOL = 1e-3
#: The factors tried: from 1/SCALE_RANGE to SCALE_RANGE.
SCALE_RANGE = 2.0**20
#: A search whose first this many probes all fail numerically stops without an answer.
FAILED_STOP = 3


@dataclass
class Move:
    """One ingredient's answer.

    ``factor``: the certified factor (h*/h for I; c for S and mu_0), None when nothing in
    the range certified; ``bracket``: (certified end, uncertified end) when bisected;
    ``certificate``: the verified certificate at ``factor``; ``note``: how it was found.
    """

    ingredient: str
    field: str
    factor: float | None
    bracket: tuple[float | None, float | None]
    solves: int
    note: str
    certificate: dict[str, Any] | None = dc_field(default=None, repr=False)

    def to_dict(self) -> dict[str, Any]:
        return {
            "ingredient": self.ingredient,
            "field": self.field,
            "factor": self.factor,
            "bracket": list(self.bracket),
            "solves": self.solves,
            "note": self.note,
        }


@dataclass
class Explanation:
    """The three moves for one problem, and whether the problem itself was certified."""

    problem: str
    feasible: bool
    moves: list[Move]

    def to_dict(self) -> dict[str, Any]:
        return {
            "problem": self.problem,
            "feasible": self.feasible,
            "moves": [m.to_dict() for m in self.moves],
        }


def _probe_problem(problem: Problem) -> Problem:
    """A search step: feasibility only, first solver (see :func:`step_problem`)."""
    return step_problem(
        problem.with_changes(design=replace(problem.design, objective="feasibility"))
    )


def _largest_h(problem: Problem, settings: SolverSettings) -> Move:
    if "max-h" not in get_method(problem.method).objectives:
        return Move(
            "initial set I",
            "initial.h",
            None,
            (None, None),
            0,
            f"not computed: {problem.method} has no max-h objective",
        )
    res = design(
        problem.with_changes(design=replace(problem.design, objective="max-h")), settings=settings
    )
    solves = int(((res.certificate or {}).get("search") or {}).get("solves", 1))
    if not res.feasible or res.certificate is None:
        return Move("initial set I", "initial.h", None, (None, None), solves, res.message)
    h_star = float(res.certificate["problem"]["initial"]["h"])
    factor = h_star / problem.h
    verb = "must shrink" if factor < 1 else "could grow"
    return Move(
        "initial set I",
        "initial.h",
        factor,
        (factor, None),
        solves,
        f"largest certified h = {h_star:.6g}: I {verb} to {factor:.4g}x its level "
        f"(radii x{factor**0.5:.4g})",
        res.certificate,
    )


def _smallest_scale(
    ingredient: str,
    fld: str,
    scaled: Callable[[float], Problem],
    feasible_at_one: bool,
    monotone_reason: str | None,
    settings: SolverSettings,
) -> Move:
    """The smallest factor c for which ``scaled(c)`` is certified (see the module
    docstring: doubling or halving from 1, then bisection)."""
    solved: dict[float, DesignResult] = {}

    failed = 0

    def probe(c: float) -> Status:
        nonlocal failed
        res = design(_probe_problem(scaled(c)), settings=step_settings(settings))
        solved[c] = res
        failed += res.status is Status.FAILED
        return Status.FEASIBLE if res.feasible else Status.INFEASIBLE

    # walk from 1 (doubling, or halving for a feasible problem) until the verdict changes
    good: float | None = 1.0 if feasible_at_one else None
    bad: float | None = None if feasible_at_one else 1.0
    c = 1.0
    while (bad if feasible_at_one else good) is None and 1 / SCALE_RANGE < c < SCALE_RANGE:
        c = c / 2 if feasible_at_one else c * 2
        if probe(c) is Status.FEASIBLE:
            good = c
        else:
            bad = c
        if failed >= FAILED_STOP and failed == len(solved):  # every probe failed: no answer
            return Move(
                ingredient,
                fld,
                None,
                (None, None),
                len(solved),
                f"not computed: the first {failed} probes failed numerically",
            )
    assumed = "" if monotone_reason else " (assuming feasibility monotone in the factor)"
    if failed:
        assumed += (
            f"; {failed} of {len(solved)} probes failed numerically (counted as not certified)"
        )
    if good is None:
        return Move(
            ingredient,
            fld,
            None,
            (None, bad),
            len(solved),
            f"nothing certified up to {SCALE_RANGE:.0f}x (2^20){assumed}",
        )
    if bad is None:
        return Move(
            ingredient,
            fld,
            good,
            (good, None),
            len(solved),
            f"certified down to {good:g}x (the end of the range){assumed}",
            solved[good].certificate if good in solved else None,
        )
    found = find_boundary(
        probe,
        min(good, bad),
        max(good, bad),
        side="above",
        probe_ends=False,
        rel_tol=REL_TOL,
        failures="as-infeasible",
    )
    lo, hi = found.feasible, found.infeasible
    assert lo is not None
    return Move(
        ingredient,
        fld,
        lo,
        (lo, hi),
        len(solved),
        "certified at {}x, not at {}x".format(*distinct(lo, hi if hi is not None else lo))
        + assumed,
        solved[lo].certificate if lo in solved else None,
    )


def distinct(lo: float, hi: float, digits: int = 4) -> tuple[str, str]:
    """``lo`` and ``hi`` with the fewest significant digits (at least ``digits``) that tell
    them apart ("certified at 1.4791x, not at 1.4792x", never "1.479x, not at 1.479x")."""
    for d in range(digits, 18):
        a, b = f"{lo:.{d}g}", f"{hi:.{d}g}"
        if a != b or lo == hi:
            return a, b
    return repr(lo), repr(hi)


def explain(
    problem: Problem,
    feasible: bool,
    settings: SolverSettings = DEFAULT_SETTINGS,
) -> Explanation:
    """How far I, S and mu_0 must move for ``problem`` to be certified (or could move, for a
    feasible one), each answer a verified design (see the module docstring).

    ``feasible``: whether the problem as given was certified (the caller designed it).
    """
    method = get_method(problem.method)
    moves = [_guarded("initial set I", "initial.h", lambda: _largest_h(problem, settings))]
    s_dir, s_reason = method.monotone_in("safe.s", problem.formulation)
    moves.append(
        _guarded(
            "safe set S",
            "safe.s",
            lambda: _smallest_scale(
                "safe set S",
                "safe.s",
                lambda c: problem.with_safe_scaled(c),
                feasible,
                s_reason if s_dir == "increasing" else None,
                settings,
            ),
        )
    )
    faces = problem.safe_faces
    if faces is not None:  # each box limit and half-space alone: the factor on its g
        nb = 0 if faces.box is None else len(faces.box)
        for k, label in enumerate(faces.labels()):
            fld = f"safe.box[{k}]" if k < nb else f"safe.halfspaces.g[{k - nb}]"
            moves.append(
                _guarded(
                    f"safe set S: {label}",
                    fld,
                    _face_move(problem, k, label, fld, feasible, settings),
                )
            )
    if problem.u_max is not None and method.saturation == USES:
        u_dir, u_reason = method.monotone_in("saturation.u_max", problem.formulation)
        u_max = problem.u_max
        moves.append(
            _guarded(
                "limits u_max",
                "saturation.u_max",
                lambda: _smallest_scale(
                    "limits u_max",
                    "saturation.u_max",
                    lambda c: problem.with_changes(u_max=u_max * c),
                    feasible,
                    u_reason if u_dir == "increasing" else None,
                    settings,
                ),
            )
        )
    return Explanation(problem.name, feasible, moves)


def _face_move(
    problem: Problem, k: int, label: str, fld: str, feasible: bool, settings: SolverSettings
) -> Callable[[], Move]:
    """The search for the smallest factor on face k's g alone (a box limit, a half-space)."""

    def run() -> Move:
        return _smallest_scale(
            f"safe set S: {label}",
            fld,
            lambda c: problem.with_face_scaled(k, c),
            feasible,
            f"a larger g_k only relaxes g_k^2 - f_k'W f_k >= 0 ({label})",
            settings,
        )

    return run


def _guarded(ingredient: str, fld: str, run: Callable[[], Move]) -> Move:
    """One row: what cannot be computed for this method (a search it does not support, a
    solver error) is said in the row, never raised: the design itself stands."""
    try:
        return run()
    except (LmisafeError, RuntimeError, ValueError) as e:
        return Move(ingredient, fld, None, (None, None), 0, f"not computed: {e}")
