"""One bisection for a feasibility boundary: pure logic, no solver (and no numpy).

Both searches that bisect call :func:`find_boundary`:

* :func:`lmisafe.studies.search.largest_h` -- objective ``max-h`` with the paper
  formulation: h in [0, h_geo], the ends not probed, feasible below the boundary, a relative
  tolerance, numerical failures counted as not certified, and pruning from a starting level;
* :func:`lmisafe.studies.sweep.bisect` -- ``lmisafe sweep --bisect``: both ends probed, the
  side read from them (a known side that they contradict is reported), an absolute
  tolerance, a numerical failure stops the search with the bracket found so far.

The caller supplies an oracle ``probe(value) -> Status`` (``feasible``, ``infeasible`` or
``failed``) and, when it knows it, the side of the boundary on which feasibility holds.  That
knowledge is the monotonicity of feasibility in the field, which the method registry states
with its proof (:meth:`lmisafe.methods.Method.monotone_in`, the paper formulation's fields
in :data:`lmisafe.methods.containment.SET_MONOTONE` and ``U_MAX_MONOTONE``);
:func:`feasible_side` turns its direction into a side.  Bisection is only exact when
feasibility is monotone on the range: nothing here checks that beyond the end points.

The bracket
-----------
The search keeps a *feasible end* f and an *infeasible end* i of a bracket that contains
the boundary, halving it at the midpoint (f + i) / 2.  It stops at the first of:

* ``tolerance``: ``|f - i| <= abs_tol`` or ``|f - i| <= rel_tol * max(|f|, |i|)``;
* ``resolution``: ``|i - e| < resolution``, where e is the range's end on the feasible side
  (nothing is feasible within ``resolution`` of it: the range is exhausted);
* ``precision``: the midpoint rounds to an end (floating point can halve no further);
* ``max-probes``: ``max_probes`` probes inside the range were made;
* ``failed`` (policy ``"stop"``), ``pruned``, ``contradiction``, ``no-boundary``: below.

References
----------
Boyd et al., *LMIs in System and Control Theory* (1994), sec. 2.2.5 (quasi-convex problems
such as GEVPs: bisection on the parameter, a convex feasibility problem at each step).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Literal

from lmisafe.status import Status

__all__ = ["Bracket", "FailurePolicy", "Side", "Stop", "feasible_side", "find_boundary"]

#: Where feasibility holds relative to the boundary: ``below`` (values smaller than it,
#: e.g. ``initial.h``) or ``above`` (``safe.s``, ``saturation.u_max``).
Side = Literal["below", "above"]

#: A probe that fails numerically: ``stop`` the search with the bracket found so far, or
#: count it ``as-infeasible`` (not certified: can only narrow the feasible result).
FailurePolicy = Literal["stop", "as-infeasible"]

_SIDES: dict[str, Side] = {"decreasing": "below", "increasing": "above"}
_VERDICTS = (Status.FEASIBLE, Status.INFEASIBLE, Status.FAILED, Status.UNDECIDED)


def feasible_side(direction: str | None) -> Side | None:
    """The side of a monotonicity ``direction`` as the method registry states it.

    Parameters
    ----------
    direction : {"decreasing", "increasing"} or None
        As returned by :meth:`lmisafe.methods.Method.monotone_in`.

    Returns
    -------
    "below", "above" or None
        ``decreasing`` feasibility holds below a threshold, ``increasing`` above one;
        ``None`` when nothing is known.
    """
    if direction is None:
        return None
    return _SIDES[direction]


class Stop(StrEnum):
    """Why :func:`find_boundary` stopped (see the module docstring)."""

    TOLERANCE = "tolerance"
    RESOLUTION = "resolution"
    PRECISION = "precision"
    MAX_PROBES = "max-probes"
    FAILED = "failed"
    PRUNED = "pruned"
    CONTRADICTION = "contradiction"
    NO_BOUNDARY = "no-boundary"


@dataclass
class Bracket:
    """The outcome of :func:`find_boundary`.

    Attributes
    ----------
    side : "below", "above" or None
        The side feasibility holds on: the known one, or the one read from the end probes
        (for a contradiction, the one the ends say).  ``None`` when it is not known and
        could not be read (an end failed, or both ends agree).
    feasible : float or None
        The bracket's feasible end: the feasible probe nearest the boundary.  ``None`` when
        no probe was feasible (with the ends not probed, the range's end is only assumed),
        after a contradiction, or when an end failed under ``"stop"``.
    infeasible : float or None
        The bracket's infeasible end: the not-feasible probe nearest the boundary, or, with
        the ends not probed, the range's end (assumed) if no probe was infeasible.  ``None``
        when every probe was feasible (ends probed), after a contradiction, or when an end
        failed under ``"stop"``.
    stop : Stop
        Why the search stopped.
    probes : list of (value, Status)
        Every probe made, in order.
    failures : int
        How many probes failed numerically (whatever the failure policy).
    contradiction : str or None
        With a known side, the ends' verdicts contradicting it (a verdict is wrong).
    """

    side: Side | None
    feasible: float | None
    infeasible: float | None
    stop: Stop
    probes: list[tuple[float, Status]] = field(default_factory=list)
    failures: int = 0
    contradiction: str | None = None

    @property
    def width(self) -> float | None:
        """``|feasible - infeasible|``, or None when either end is missing."""
        if self.feasible is None or self.infeasible is None:
            return None
        return abs(self.feasible - self.infeasible)


def _check(name: str, x: float) -> None:
    if not (math.isfinite(x) and x >= 0):
        raise ValueError(f"{name} must be finite and >= 0, got {x!r}")


def find_boundary(
    probe: Callable[[float], Status | str],
    lo: float,
    hi: float,
    *,
    side: Side | None = None,
    side_reason: str = "",
    probe_ends: bool = True,
    abs_tol: float = 0.0,
    rel_tol: float = 0.0,
    resolution: float = 0.0,
    failures: FailurePolicy = "stop",
    start: float | None = None,
    prune: bool = False,
    max_probes: int | None = None,
    snap: Callable[[float], float] | None = None,
) -> Bracket:
    """Bisect for the boundary between feasible and infeasible values in ``[lo, hi]``.

    Parameters
    ----------
    probe : callable
        ``value -> outcome``: ``feasible``, ``infeasible`` or ``failed`` (a
        :class:`~lmisafe.status.Status` or its string).  Called once per value.
    lo, hi : float
        The range, ``lo < hi``, both finite.
    side : "below", "above" or None
        The side of the boundary where feasibility holds, when it is known (see
        :func:`feasible_side`); ``None``: read it from the end probes.
    side_reason : str
        Why ``side`` holds, for the contradiction message (``"feasibility is decreasing in
        initial.h (...)"``).
    probe_ends : bool
        Probe ``lo`` and ``hi`` first.  Then different verdicts give the side (a known
        ``side`` they contradict stops the search: ``contradiction``) and equal ones stop it
        (``no-boundary``: the boundary is not in the range).  Without (``side`` required),
        the range's end on the feasible side is taken as feasible and the other end as
        infeasible, unprobed; at least one probe is made (unless the range is
        too narrow to halve in floating point).
    abs_tol, rel_tol : float
        Stop when the bracket is at most ``abs_tol`` wide, or at most ``rel_tol`` times the
        larger magnitude of its ends (>= 0; 0 disables one).
    resolution : float
        Stop when the infeasible end is closer than this to the range's end on the feasible
        side (>= 0; 0 disables it).  A relative tolerance alone never stops a search that
        finds nothing feasible above an unprobed end at 0.
    failures : "stop" or "as-infeasible"
        What a probe that fails numerically does (see :data:`FailurePolicy`).  An end that
        fails under ``"stop"`` leaves no bracket (both ends None).
    start : float, optional
        The first probe inside the range (ignored unless strictly inside it; default the
        midpoint).
    prune : bool
        Stop (``pruned``) when the first probe inside the range is not feasible: the caller
        only wants a result at least as far as ``start`` (a level found feasible elsewhere).
    max_probes : int, optional
        The most probes strictly inside the range (end probes not counted).
    snap : callable, optional
        Rounds each midpoint (e.g. to a decimal resolution, so that the values probed, and
        reported, are short numbers); a rounded value that is not strictly inside the
        bracket is not used (the plain midpoint is).

    Returns
    -------
    Bracket
        The bracket, the probes, the failures and why it stopped.

    Raises
    ------
    ValueError
        A bad range, tolerance or side, no side without end probes, or an outcome that is
        not a verdict.
    """
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise ValueError(f"the range must be finite with lo < hi, got [{lo!r}, {hi!r}]")
    for name, x in (("abs_tol", abs_tol), ("rel_tol", rel_tol), ("resolution", resolution)):
        _check(name, x)
    if side not in ("below", "above", None):
        raise ValueError(f"side must be 'below', 'above' or None, got {side!r}")
    if failures not in ("stop", "as-infeasible"):
        raise ValueError(f"failures must be 'stop' or 'as-infeasible', got {failures!r}")
    if not probe_ends and side is None:
        raise ValueError("without end probes the feasible side must be given")
    if max_probes is not None and max_probes < 0:
        raise ValueError(f"max_probes must be >= 0, got {max_probes!r}")

    made: list[tuple[float, Status]] = []
    failed = 0

    def ask(v: float) -> Status:
        """The outcome at v, recorded, and the verdict the search acts on."""
        nonlocal failed
        out = Status(probe(v))
        if out not in _VERDICTS:
            raise ValueError(f"a probe returns feasible, infeasible or failed, got {out!r}")
        made.append((v, out))
        if out is Status.UNDECIDED:  # nothing trusted either way: a failure for the search
            out = Status.FAILED
        if out is Status.FAILED:
            failed += 1
            if failures == "as-infeasible":
                return Status.INFEASIBLE
        return out

    def result(
        s: Side | None, f: float | None, i: float | None, stop: Stop, why: str | None = None
    ) -> Bracket:
        return Bracket(s, f, i, stop, made, failed, why)

    if probe_ends:
        a, b = ask(lo), ask(hi)
        if Status.FAILED in (a, b):
            return result(side, None, None, Stop.FAILED)
        if a == b:
            # no boundary in the range; an unknown side is reported as for "below"
            f_end, i_end = (hi, lo) if side != "above" else (lo, hi)
            if a is Status.FEASIBLE:
                return result(side, f_end, None, Stop.NO_BOUNDARY)
            return result(side, None, i_end, Stop.NO_BOUNDARY)
        read: Side = "below" if a is Status.FEASIBLE else "above"
        if side is not None and read != side:
            why = side_reason or f"feasibility holds {side} the boundary"
            (_, sa), (_, sb) = made[0], made[1]
            message = (
                f"{sa} at {lo!r} but {sb} at {hi!r}, while {why}: a verdict is numerically wrong"
            )
            return result(read, None, None, Stop.CONTRADICTION, message)
        side = read
    assert side is not None
    f, i = (lo, hi) if side == "below" else (hi, lo)
    edge = f
    certified = probe_ends  # is f a feasible probe (not just the range's end)?
    inside = 0
    while True:
        if probe_ends or inside:
            width = abs(f - i)
            if width <= abs_tol or width <= rel_tol * max(abs(f), abs(i)):
                stop = Stop.TOLERANCE
                break
            if abs(i - edge) < resolution:
                stop = Stop.RESOLUTION
                break
            if max_probes is not None and inside >= max_probes:
                stop = Stop.MAX_PROBES
                break
        if not inside and start is not None and lo < start < hi:
            mid = start
        else:
            mid = (f + i) / 2
            if mid in (f, i):
                stop = Stop.PRECISION
                break
            if snap is not None and min(f, i) < (snapped := snap(mid)) < max(f, i):
                mid = snapped
        verdict = ask(mid)
        inside += 1
        if verdict is Status.FAILED:  # policy "stop"
            stop = Stop.FAILED
            break
        if verdict is Status.FEASIBLE:
            f, certified = mid, True
        else:
            i = mid
            if prune and inside == 1:
                stop = Stop.PRUNED
                break
    return result(side, f if certified else None, i, stop)
