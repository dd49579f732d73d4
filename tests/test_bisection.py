"""lmisafe.studies.bisection: the one bisection, against stub oracles (no solver).

A stub oracle is feasible on one side of a known boundary b; the bracket must contain b and
meet the tolerance.  Also: failures (both policies, counted), contradicting ends, no boundary
in the range, max_probes, start / prune, resolution and floating-point precision, bad
arguments; and a hypothesis property: for any b in (lo, hi) the result brackets b.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lmisafe.methods import get_method
from lmisafe.status import Status
from lmisafe.studies.bisection import Bracket, Stop, feasible_side, find_boundary


def oracle(
    b: float, side: str = "below", fail_at: Iterable[float] = ()
) -> Callable[[float], Status]:
    """Feasible at v <= b (side below) or v >= b (above); ``failed`` at ``fail_at``."""
    fails = set(fail_at)

    def probe(v: float) -> Status:
        if v in fails:
            return Status.FAILED
        ok = v <= b if side == "below" else v >= b
        return Status.FEASIBLE if ok else Status.INFEASIBLE

    return probe


def counting(probe: Callable[[float], Status]) -> tuple[Callable[[float], Status], list[float]]:
    calls: list[float] = []

    def wrapped(v: float) -> Status:
        calls.append(v)
        return probe(v)

    return wrapped, calls


def assert_brackets(r: Bracket, b: float) -> None:
    """feasible and infeasible ends on the right sides of b, every probe consistent."""
    assert r.feasible is not None and r.infeasible is not None
    if r.side == "below":
        assert r.feasible <= b < r.infeasible
    else:
        assert r.infeasible < b <= r.feasible
    # the ends are the feasible / infeasible probes nearest the boundary
    feas = [v for v, s in r.probes if s is Status.FEASIBLE]
    inf = [v for v, s in r.probes if s is Status.INFEASIBLE]
    nearest = max if r.side == "below" else min
    farthest = min if r.side == "below" else max
    assert r.feasible == nearest(feas)
    assert r.infeasible == farthest(inf)


# --------------------------------------------------------------------------- boundary found


@pytest.mark.parametrize("side", ["below", "above"])
def test_known_side_absolute_tolerance(side):
    b, tol = 0.3141, 1e-3
    probe, calls = counting(oracle(b, side))
    r = find_boundary(probe, 0.0, 1.0, side=side, abs_tol=tol)
    assert r.stop is Stop.TOLERANCE and r.side == side and r.contradiction is None
    assert_brackets(r, b)
    assert r.width is not None and r.width <= tol
    assert calls[:2] == [0.0, 1.0]  # both ends first
    assert [v for v, _ in r.probes] == calls and r.failures == 0
    # halving from width 1 to <= 1e-3: exactly 10 steps
    assert len(calls) == 2 + 10


@pytest.mark.parametrize("side", ["below", "above"])
def test_relative_tolerance(side):
    b, rel = 1234.5, 1e-4
    r = find_boundary(oracle(b, side), 1000.0, 2000.0, side=side, rel_tol=rel)
    assert r.stop is Stop.TOLERANCE
    assert_brackets(r, b)
    assert r.feasible is not None and r.infeasible is not None
    assert r.width is not None
    assert r.width <= rel * max(abs(r.feasible), abs(r.infeasible))
    # one step fewer would not have met it
    assert 2 * r.width > rel * max(abs(r.feasible), abs(r.infeasible))


@pytest.mark.parametrize("side", ["below", "above"])
def test_side_read_from_the_ends(side):
    b = -2.75
    r = find_boundary(oracle(b, side), -10.0, 5.0, abs_tol=1e-6)
    assert r.side == side and r.stop is Stop.TOLERANCE and r.contradiction is None
    assert_brackets(r, b)
    assert r.width is not None and r.width <= 1e-6


def test_either_tolerance_stops_first():
    """Both tolerances given: the looser one decides."""
    a = find_boundary(oracle(500.3), 0.0, 1000.0, side="below", abs_tol=1.0, rel_tol=1e-9)
    r = find_boundary(oracle(500.3), 0.0, 1000.0, side="below", abs_tol=1e-9, rel_tol=1e-2)
    assert a.width is not None and 0.5 < a.width <= 1.0
    assert r.feasible is not None and r.infeasible is not None and r.width is not None
    assert 2.5 < r.width <= 1e-2 * r.infeasible  # relative: about 5, far above 1e-9
    assert len(r.probes) < len(a.probes)


# --------------------------------------------------------------------------- failures


def test_failure_stops_with_the_bracket_so_far():
    # probes 0, 1, then 0.5 (feasible), then 0.75 fails
    probe, calls = counting(oracle(0.6, fail_at=[0.75]))
    r = find_boundary(probe, 0.0, 1.0, side="below", abs_tol=1e-6, failures="stop")
    assert r.stop is Stop.FAILED and r.failures == 1
    assert calls == [0.0, 1.0, 0.5, 0.75]  # nothing probed after the failure
    assert r.probes[-1] == (0.75, Status.FAILED)
    assert (r.feasible, r.infeasible) == (0.5, 1.0)


def test_failure_at_an_end_leaves_no_bracket():
    probe, calls = counting(oracle(0.6, fail_at=[0.0]))
    r = find_boundary(probe, 0.0, 1.0, side="below", abs_tol=1e-6)
    assert r.stop is Stop.FAILED and r.failures == 1
    assert calls == [0.0, 1.0]  # both ends are probed, then it stops
    assert r.feasible is None and r.infeasible is None and r.width is None


def test_failures_counted_as_infeasible():
    b = 0.6
    fail_at = [0.75, 0.625]  # both above b: the bracket still contains it
    probe, calls = counting(oracle(b, fail_at=fail_at))
    r = find_boundary(probe, 0.0, 1.0, side="below", abs_tol=1e-3, failures="as-infeasible")
    assert r.stop is Stop.TOLERANCE and r.failures == 2
    assert set(fail_at) <= set(calls)
    assert [v for v, s in r.probes if s is Status.FAILED] == fail_at  # recorded as failed
    assert r.feasible is not None and r.infeasible is not None
    assert r.feasible <= b < r.infeasible and r.infeasible - r.feasible <= 1e-3


def test_failure_below_the_boundary_as_infeasible_narrows_the_result():
    """A failure where the truth is feasible makes the result lower, never wrong-sided: the
    feasible end is still a feasible probe."""
    b = 0.6
    r = find_boundary(
        oracle(b, fail_at=[0.5]), 0.0, 1.0, side="below", abs_tol=1e-3, failures="as-infeasible"
    )
    assert r.failures == 1 and r.infeasible == 0.5
    assert r.feasible is not None and r.feasible < 0.5
    assert dict(r.probes)[r.feasible] is Status.FEASIBLE


# --------------------------------------------------------------------------- ends


@pytest.mark.parametrize("side", ["below", "above"])
def test_contradicting_ends(side):
    other = "above" if side == "below" else "below"
    probe, calls = counting(oracle(0.5, other))
    r = find_boundary(
        probe, 0.1, 0.9, side=side, side_reason="feasibility is monotone (because)", abs_tol=1e-3
    )
    assert r.stop is Stop.CONTRADICTION and calls == [0.1, 0.9]
    assert r.side == other  # what the ends say
    assert r.feasible is None and r.infeasible is None
    assert r.contradiction is not None
    assert "feasibility is monotone (because)" in r.contradiction
    first, second = ("feasible", "infeasible") if other == "below" else ("infeasible", "feasible")
    assert r.contradiction.startswith(f"{first} at 0.1 but {second} at 0.9, while ")
    assert r.contradiction.endswith("a verdict is numerically wrong")


@pytest.mark.parametrize(
    "side,b,want",
    [
        ("below", 2.0, (0.9, None)),  # feasible everywhere: the largest value
        ("below", -1.0, (None, 0.1)),  # infeasible everywhere: the smallest value
        ("above", -1.0, (0.1, None)),
        ("above", 2.0, (None, 0.9)),
        (None, 2.0, (0.9, None)),  # unknown side: reported as for "below"
        (None, -1.0, (None, 0.1)),
    ],
)
def test_no_boundary_in_the_range(side, b, want):
    probe, calls = counting(oracle(b, side or "below"))
    r = find_boundary(probe, 0.1, 0.9, side=side, abs_tol=1e-3)
    assert r.stop is Stop.NO_BOUNDARY and calls == [0.1, 0.9]
    assert (r.feasible, r.infeasible) == want and r.side == side
    assert r.contradiction is None


# --------------------------------------------------------------------------- limits


@pytest.mark.parametrize("limit", [0, 1, 5])
def test_max_probes(limit):
    probe, calls = counting(oracle(0.123456))
    r = find_boundary(probe, 0.0, 1.0, side="below", abs_tol=1e-12, max_probes=limit)
    assert r.stop is Stop.MAX_PROBES
    assert len(calls) == 2 + limit  # the end probes are not counted
    assert_brackets(r, 0.123456)
    assert r.width == 2.0**-limit


def test_precision_stops_when_the_midpoint_is_an_end():
    b = 0.1
    r = find_boundary(oracle(b), 0.0, 1.0, side="below")  # no tolerance at all
    assert r.stop is Stop.PRECISION
    assert_brackets(r, b)
    assert r.infeasible == math.nextafter(r.feasible, math.inf)  # adjacent floats


# --------------------------------------------------------------------------- unprobed ends


def test_unprobed_ends_relative_tolerance_and_resolution():
    """The max-h shape: [0, h_geo], ends not solved, relative tolerance."""
    probe, calls = counting(oracle(0.7))
    r = find_boundary(probe, 0.0, 2.0, side="below", probe_ends=False, rel_tol=1e-3)
    assert 0.0 not in calls and 2.0 not in calls and calls[0] == 1.0
    assert r.stop is Stop.TOLERANCE
    assert_brackets(r, 0.7)
    assert r.infeasible is not None and r.width is not None
    assert r.width <= 1e-3 * r.infeasible
    # nothing feasible: the relative tolerance never holds, the resolution stops it
    probe, calls = counting(oracle(-1.0))
    r = find_boundary(
        probe, 0.0, 2.0, side="below", probe_ends=False, rel_tol=1e-3, resolution=1e-6
    )
    assert r.stop is Stop.RESOLUTION and r.feasible is None
    assert r.infeasible is not None and r.infeasible < 1e-6 <= 2 * r.infeasible
    assert len(calls) == math.ceil(math.log2(2.0 / 1e-6))


def test_unprobed_ends_everything_feasible_keeps_the_assumed_end():
    r = find_boundary(oracle(5.0), 0.0, 2.0, side="below", probe_ends=False, rel_tol=1e-2)
    assert r.infeasible == 2.0  # the range's end, never probed
    assert 2.0 not in dict(r.probes)
    assert r.feasible is not None and 2.0 - r.feasible <= 1e-2 * 2.0


def test_start_is_the_first_probe():
    probe, calls = counting(oracle(0.7))
    r = find_boundary(probe, 0.0, 1.0, side="below", probe_ends=False, abs_tol=1e-4, start=0.69)
    assert calls[0] == 0.69 and calls[1] == (0.69 + 1.0) / 2
    assert_brackets(r, 0.7)
    # outside the range: ignored, the midpoint instead
    for start in (0.0, 1.0, -3.0, 7.0):
        probe, calls = counting(oracle(0.7))
        find_boundary(probe, 0.0, 1.0, side="below", probe_ends=False, abs_tol=0.1, start=start)
        assert calls[0] == 0.5


def test_prune_gives_up_when_start_fails():
    probe, calls = counting(oracle(0.4))
    r = find_boundary(
        probe, 0.0, 1.0, side="below", probe_ends=False, rel_tol=1e-3, start=0.5, prune=True
    )
    assert r.stop is Stop.PRUNED and calls == [0.5]
    assert r.feasible is None and r.infeasible == 0.5
    # a numerical failure at start is not certified either: pruned, and counted
    r = find_boundary(
        oracle(0.9, fail_at=[0.5]),
        0.0,
        1.0,
        side="below",
        probe_ends=False,
        rel_tol=1e-3,
        failures="as-infeasible",
        start=0.5,
        prune=True,
    )
    assert r.stop is Stop.PRUNED and r.failures == 1 and len(r.probes) == 1
    # start feasible: the search goes on, and later infeasible probes do not prune it
    r = find_boundary(
        oracle(0.6), 0.0, 1.0, side="below", probe_ends=False, rel_tol=1e-3, start=0.5, prune=True
    )
    assert r.stop is Stop.TOLERANCE and len(r.probes) > 2
    assert_brackets(r, 0.6)


# --------------------------------------------------------------------------- arguments


@pytest.mark.parametrize(
    "kw",
    [
        {"lo": 1.0, "hi": 1.0},
        {"lo": 1.0, "hi": 0.0},
        {"lo": 0.0, "hi": math.inf},
        {"abs_tol": -1.0},
        {"rel_tol": math.nan},
        {"resolution": -1e-9},
        {"side": "left"},
        {"failures": "ignore"},
        {"probe_ends": False},  # the side is needed then
        {"max_probes": -1},
    ],
)
def test_bad_arguments(kw):
    args = {"lo": 0.0, "hi": 1.0} | kw
    lo, hi = args.pop("lo"), args.pop("hi")
    probe, calls = counting(oracle(0.5))
    with pytest.raises(ValueError):
        find_boundary(probe, lo, hi, **args)
    assert calls == []  # rejected before any probe


def test_an_outcome_that_is_not_a_verdict():
    with pytest.raises(ValueError, match="feasible, infeasible or failed"):
        find_boundary(lambda v: Status.VALID, 0.0, 1.0)
    with pytest.raises(ValueError):
        find_boundary(lambda v: "maybe", 0.0, 1.0)  # type: ignore[arg-type, return-value]


def test_string_outcomes_are_accepted():
    r = find_boundary(lambda v: "feasible" if v < 0.25 else "infeasible", 0.0, 1.0, abs_tol=0.01)
    assert r.side == "below" and r.feasible is not None and r.infeasible is not None
    assert r.feasible < 0.25 <= r.infeasible


def test_feasible_side_of_the_registry_directions():
    assert feasible_side("decreasing") == "below"
    assert feasible_side("increasing") == "above"
    assert feasible_side(None) is None
    # the registry's paper-formulation declarations map to the sides the searches assume
    method = get_method("theorem4")
    assert feasible_side(method.monotone_in("initial.h", "paper")[0]) == "below"
    assert feasible_side(method.monotone_in("safe.s", "paper")[0]) == "above"
    assert feasible_side(method.monotone_in("design.sigma1", "paper")[0]) is None


# --------------------------------------------------------------------------- property

PROPERTY = settings(max_examples=200, deadline=None)


@PROPERTY
@given(
    lo=st.floats(-1e3, 1e3),
    span=st.floats(1e-3, 1e3),
    frac=st.floats(0.0, 1.0, exclude_min=True, exclude_max=True),
    tol_frac=st.floats(1e-6, 1.0),
    side=st.sampled_from(["below", "above", None]),
    relative=st.booleans(),
)
def test_property_the_result_brackets_the_boundary(lo, span, frac, tol_frac, side, relative):
    hi = lo + span
    b = lo + frac * span
    if not lo < b < hi:  # rounding put b on an end
        b = (lo + hi) / 2
    truth = side or ("below" if frac < 0.5 else "above")
    tol = tol_frac * span
    if relative:
        rel = tol / max(abs(lo), abs(hi))
        r = find_boundary(oracle(b, truth), lo, hi, side=side, rel_tol=rel)
    else:
        r = find_boundary(oracle(b, truth), lo, hi, side=side, abs_tol=tol)
    assert r.side == truth and r.contradiction is None and r.failures == 0
    assert_brackets(r, b)
    assert r.feasible is not None and r.infeasible is not None and r.width is not None
    if r.stop is Stop.PRECISION:
        # only a relative tolerance can be unreachable: a boundary at (or rounding to) 0
        assert relative and min(abs(r.feasible), abs(r.infeasible)) < tol
        assert r.infeasible == math.nextafter(r.feasible, r.infeasible)
        return
    assert r.stop is Stop.TOLERANCE
    if relative:
        assert r.width <= rel * max(abs(r.feasible), abs(r.infeasible))
    else:
        assert r.width <= tol
    # no probe wasted: halving a width span down to tol takes at most log2(span / tol) + 1
    # steps (relative: tol is met at the latest when the width is rel * min magnitude)
    if not relative:
        assert len(r.probes) <= 2 + math.ceil(math.log2(1 / tol_frac)) + 1


@PROPERTY
@given(
    b=st.floats(1e-6, 10.0, exclude_max=True),  # above the resolution: b is found
    fails=st.lists(st.floats(0.0, 10.0), max_size=5),
    rel=st.floats(1e-6, 0.1),
)
def test_property_failures_as_infeasible_never_overstate(b, fails, rel):
    """max-h's rule: whatever fails, the feasible end is a feasible probe at or below b."""
    r = find_boundary(
        oracle(b, fail_at=fails),
        0.0,
        10.0,
        side="below",
        probe_ends=False,
        rel_tol=rel,
        resolution=1e-9,
        failures="as-infeasible",
    )
    assert r.failures == sum(s is Status.FAILED for _, s in r.probes)
    assert r.stop in (Stop.TOLERANCE, Stop.RESOLUTION)
    if r.feasible is not None:
        assert r.feasible <= b and dict(r.probes)[r.feasible] is Status.FEASIBLE
    assert r.infeasible is not None
    if not r.failures:
        assert r.feasible is not None and r.feasible <= b < r.infeasible
