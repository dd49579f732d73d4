"""``max-h`` in the exact formulation: one SDP in h itself (W - h H^-1 ⪰ margin I, maximize h;
:mod:`lmisafe.methods.containment`), against the feasibility boundary that a bisection on
``initial.h`` finds with fixed-h feasibility programs, and its monotonicity when a safe set
that does not bind is relaxed (issue 15: the former g = 1/h block lowered the answer there).
"""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest

import lmisafe
from lmisafe.methods import CONTINUOUS, GIVEN, USES, all_methods, default_method, get_method
from lmisafe.methods.loading import problem_from_dict

#: max-h and the bisection's boundary agree to this (relative), the issue's bound.
REL = 1e-3
#: The bisection's tolerance, relative to the level it brackets.
BRACKET = 1e-4
#: Two max-h answers that the LMIs say are equal may differ by solver noise and by the
#: 6-digit rounding down of the certified level.
NOISE = 1e-5


def _with(problem: lmisafe.Problem, **design: object) -> lmisafe.Problem:
    from dataclasses import replace

    return problem.with_changes(design=replace(problem.design, **design))


def _max_h(problem: lmisafe.Problem, *, reduced: bool = True, own: bool = False) -> float | None:
    """The certified largest h (exact formulation), or None when the design is infeasible:
    ``lmisafe.design`` as a user runs it (in its balanced coordinates), or with the method's
    own formulation in the problem's coordinates (``own``; the full form, ``reduced=False``,
    always so)."""
    pr = _with(problem, formulation="exact", objective="max-h", sigma1_auto=False)
    if reduced and not own:
        res = lmisafe.design(pr)
    elif own:
        form = get_method(pr.method).formulate(pr, reduced=reduced)  # type: ignore[call-arg]
        res = lmisafe.design(pr, formulation=form)
    else:  # the full form in the coordinates design balances at (the reduced answer's)
        from lmisafe.methods.scaling import balance

        red = _max_h(problem)
        scaled, scaling = balance(pr, h=red)
        form = get_method(pr.method).formulate(scaled, reduced=False)  # type: ignore[call-arg]
        form.scaling = scaling
        res = lmisafe.design(pr, formulation=form)
    if res.status == "infeasible":
        return None
    assert res.feasible and res.certificate is not None, (problem.name, res.message)
    cert = res.certificate
    assert cert["objective"] == "max-h" and cert["formulation"] == "exact"
    h = cert["problem"]["initial"]["h"]
    assert res.problem.h == h  # the certificate states the level it certifies
    assert lmisafe.verify_certificate(cert).valid
    return float(h)


def _probes(problem: lmisafe.Problem, lo: float, hi: float, tol: float) -> list[tuple[float, str]]:
    """(h, status) of every program a bisection on ``initial.h`` solved (feasibility
    programs at fixed h, exact formulation, the same LMIs and margin as max-h)."""
    pr = _with(problem, formulation="exact", objective="feasibility", sigma1_auto=False)
    b = lmisafe.bisect(pr, "initial.h", lo, hi, tol=tol)
    assert b.contradiction is None, b.message
    return [(r.value, str(r.status)) for r in b.probes if not r.implied]


def _compare_with_bisection(problem: lmisafe.Problem, h: float | None = None) -> bool:
    """max-h's answer h against a bisection's probes.  Always: no probe above h (beyond REL)
    is feasible, no probe below h (beyond REL: the margin is relative to the coordinates a
    program is solved in) is anything else, and a probe above h that the bisection
    could not decide (failed, undecided) is not feasible either when designed afresh.
    Returns whether the probes pin h to REL from both sides: a verified certificate at
    h (1 - REL) or above, and no certificate found at h (1 + REL) or below.  A bisection
    stops at a probe it cannot decide (Theorem 4's fixed-h programs past the boundary are
    only asymptotically infeasible, as T -> 0, and a Farkas proof needs some distance from
    it); stopped so within REL above h, the lower side is finished with the probe it would
    have needed, a fresh design at h (1 - REL/2)."""
    if h is None:
        h = _max_h(problem)
    assert h is not None, problem.name
    probes = _probes(problem, h / 4, 4 * h, BRACKET * h)
    feasible = [v for v, st in probes if st == "feasible"]
    other = [(v, st) for v, st in probes if st != "feasible"]
    assert feasible and other, (problem.name, h, probes)
    assert max(feasible) <= h * (1 + REL), (problem.name, h, probes)
    assert min(v for v, _ in other) >= h * (1 - REL), (problem.name, h, probes)
    fixed = _with(problem, formulation="exact", objective="feasibility", sigma1_auto=False)
    for v, st in other:
        if st != "infeasible":
            again = lmisafe.design(fixed.with_changes(h=v))
            assert again.status != "feasible" or v <= h * (1 + REL), (problem.name, h, v)
    lower, upper = max(feasible), min(v for v, _ in other)
    if lower < h * (1 - REL) and upper <= h * (1 + REL):
        below = h * (1 - REL / 2)
        if lmisafe.design(fixed.with_changes(h=below)).feasible:
            lower = below
    return lower >= h * (1 - REL) and upper <= h * (1 + REL)


def _assert_matches_bisection(problem: lmisafe.Problem, h: float | None = None) -> None:
    assert _compare_with_bisection(problem, h), problem.name


# --------------------------------------------------------------------------- bundled


def _bundled_with_max_h(problems_dir) -> list[lmisafe.Problem]:
    out = []
    for f in sorted(problems_dir.glob("*.yaml")):
        pr = lmisafe.load_problem(f)
        m = get_method(pr.method)
        # a scalar search (hull-composite's multipliers) is no single SDP: not this test's
        if "exact" in m.formulations and "max-h" in m.objectives and not m.scalar_search:
            out.append(pr)
    return out


def test_max_h_equals_the_bisection_boundary_on_bundled_problems(problems_dir):
    problems = _bundled_with_max_h(problems_dir)
    names = {pr.source.rsplit("/", 1)[-1] for pr in problems}
    expected = {
        f"{x}.yaml"
        for x in (
            "aircraft-pitch",
            "cartpole",
            "cartpole-box",
            "dc-motor",
            "example1",
            "example2",
            "example2-analysis",
            "example2-observer",
            "nominal",
            "pi-windup",
            "two-mass",
        )
    }
    # all but Theorem 3's
    assert expected | {"example2-parametric.yaml", "example1-dt.yaml"} == names
    for pr in problems:
        if pr.name in ("cartpole", "example2-observer", "two-mass"):
            # soundness only: its bisection stops at an undecided probe 0.4% above h
            # (example2-observer: a failed one 1.2% above; the
            # fixed-h programs past the boundary are only asymptotically infeasible), so
            # the probes cannot pin h to REL from above (two-mass: the same, issue 31)
            _compare_with_bisection(pr)
            continue
        _assert_matches_bisection(pr)


def test_full_form_gives_the_reduced_forms_answer(problems_dir):
    """The full form's I ⊆ B block [[W, h I], [h I, h H]] (no inverse of H) describes the
    same feasible set as W - h H^-1; both are one SDP."""
    for pr in _bundled_with_max_h(problems_dir):
        red, full = _max_h(pr), _max_h(pr, reduced=False)
        assert red is not None and full is not None
        assert full == pytest.approx(red, rel=REL), pr.name


def test_example1_largest_h_is_the_papers_boundary(problems_dir):
    """Example 1 has s = 1 = 1/sigma1, where the paper's LMIs lose nothing: one exact max-h
    SDP gives the boundary 0.6926 that the paper formulation's bisection finds (issue 15)."""
    h = _max_h(lmisafe.load_problem(problems_dir / "example1.yaml"))
    assert h == pytest.approx(0.6926, abs=1e-4)


# --------------------------------------------------------------------------- random


SEED0, SPREAD, UMAX = 1000, 0.5, (1.0, 3.0)


def _exact_methods() -> list[str]:
    """The continuous-time methods with the exact formulation and max-h (Theorem 4 and its
    variants, Corollary 5), by name (the random plants are continuous); not those whose
    max-h also searches scalars fixed in each program (``Method.scalar_search``:
    pd-dilated, hull), whose answer can exceed the boundary of the one fixed-h program that
    a bisection probes."""
    return sorted(
        m.name
        for m in all_methods()
        if "exact" in m.formulations
        and "max-h" in m.objectives
        and m.time == CONTINUOUS
        and not m.scalar_search
        and "state" in m.structures  # full-state plants (the random ones)
    )


def _random_problem(seed: int) -> lmisafe.Problem:
    """Small random problems: n 2-3, 1-2 inputs, 1-3 vertices, unstable A; the method cycles
    through :func:`_exact_methods` (a given K is designed first, by the default co-design
    method for the plant, with the exact formulation)."""
    rng = np.random.default_rng(SEED0 + seed)
    n, N = int(rng.integers(2, 4)), int(rng.integers(1, 4))
    nu = int(rng.integers(1, 3)) if n == 2 else 2
    A0 = SPREAD * rng.normal(size=(n, n)) + 0.2 * np.eye(n)
    B0 = rng.normal(size=(n, nu))
    verts = [
        {
            "A": (A0 + 0.1 * rng.normal(size=(n, n))).tolist(),
            "B": (B0 + 0.05 * rng.normal(size=(n, nu))).tolist(),
        }
        for _ in range(N)
    ]
    M = rng.normal(size=(n, n)) / np.sqrt(n)
    S = M @ M.T + 0.5 * np.eye(n)
    G = rng.normal(size=(n, n)) / np.sqrt(n)
    H = G @ G.T + np.eye(n)
    u_max = rng.uniform(*UMAX, size=nu).tolist()
    method = get_method(_exact_methods()[seed % len(_exact_methods())])
    data: dict = {
        "name": f"random{seed}",
        "system": {"vertices": verts},
        "initial": {"H": H.tolist(), "h": 0.01},
        "safe": {"S": S.tolist(), "s": float(rng.choice([0.3, 1.0, 5.0]))},
        "design": {"formulation": "exact", "objective": "feasibility"},
        "solver": {"fallback": False},  # SCS at 1e-9 on infeasible ones costs seconds
    }
    if method.saturation == USES:
        data["saturation"] = {"u_max": u_max}
    if method.gain == GIVEN:
        res = lmisafe.design(problem_from_dict(data, source=f"random{seed}"))
        if res.feasible and res.certificate is not None:
            data["controller"] = {"K": res.certificate["controller"]["K"]}
        else:
            method = default_method(problem_from_dict(data))  # no gain to give
    data["design"] = {"formulation": "exact", "method": method.name}
    return problem_from_dict(data, source=f"random{seed}")


def test_max_h_equals_the_bisection_boundary_on_random_problems():
    """20 seeded problems; the bisection reaches max-h's answer on nearly all (see
    :func:`_compare_with_bisection` for the others, where it is not contradicted)."""
    methods, reached, answered = set(), 0, 0
    for seed in range(20):
        pr = _random_problem(seed)
        h = _max_h(pr)
        if h is None:
            # no level h >= margin is certifiable: neither is the smallest one
            tiny = _with(pr, objective="feasibility").with_changes(h=pr.design.margin)
            assert lmisafe.design(tiny).status != "feasible", pr.name
            continue
        answered += 1
        if _compare_with_bisection(pr, h):
            reached += 1
            methods.add(pr.method)
    assert answered >= 18 and reached >= answered - 2, (answered, reached)  # not vacuous
    assert methods == set(_exact_methods())


# ------------------------------------------------------------ the file's h (issue 26)

#: The file's initial.h, as multiples of the answer: max-h must not depend on it.
FILE_H = (1e-6, 1e-2, 1.0, 1e2)
#: Answers that differ only by the coordinates they were solved in agree to this.
SAME = 1e-4


def _answers_at_file_h(problem: lmisafe.Problem, ref: float) -> list[float | None]:
    return [_max_h(problem.with_changes(h=f * ref)) for f in FILE_H]


def test_max_h_does_not_depend_on_the_files_h(problems_dir):
    """Every bundled problem with max-h: the file's h at 10^-6 .. 10^2 times the answer gives
    the same answer.  Before issue 26 the aircraft pitch model (S = I) with h = 10^-6 times
    the answer was balanced at that h and answered 0.00116 for 0.0341 (29x low), status
    optimal and nothing in the output hinting at it."""
    for pr in _bundled_with_max_h(problems_dir):
        ref = _max_h(pr)
        assert ref is not None, pr.name
        for f, h in zip(FILE_H, _answers_at_file_h(pr, ref), strict=True):
            assert h == pytest.approx(ref, rel=SAME), (pr.name, f, h, ref)


def _pitch(S_scale: float) -> lmisafe.Problem:
    pr = lmisafe.load_problem("problems/aircraft-pitch.yaml")
    return pr.with_changes(S=S_scale * pr.S)


@pytest.mark.parametrize("S_scale", [1e-2, pytest.param(1e-4, marks=pytest.mark.slow)])
def test_max_h_with_a_safe_set_far_larger_than_the_answer(S_scale):
    """S enlarged 10^2 and 10^4 times (radius 10, 100 rad): the initial set is then far
    inside S at the answer, where balance() uses H/h; at every file h the same answer,
    and a relaxed S never lowers it."""
    base = _max_h(_pitch(1.0))
    pr = _pitch(S_scale)
    ref = _max_h(pr)
    assert ref is not None and base is not None and ref >= base
    for f, h in zip(FILE_H, _answers_at_file_h(pr, ref), strict=True):
        assert h == pytest.approx(ref, rel=SAME), (S_scale, f, h, ref)


def test_max_h_records_its_rounds_and_what_the_answer_is():
    res = lmisafe.design(_pitch(1.0).with_changes(h=1e-8))
    assert res.feasible and res.certificate is not None
    note = res.certificate["max_h"]
    assert note["largest"] is True and "largest h" in note["meaning"]
    rounds = note["rounds"]
    assert rounds[0]["balanced_at"] == pytest.approx(1.0)  # h_S: H/h = S at h = 1 here
    assert all(r["balanced_at"] != 1e-8 for r in rounds)  # never the file's h
    assert res.problem.h == max(r["h"] for r in rounds if r["h"] is not None)
    assert lmisafe.verify_certificate(res.certificate).valid


@pytest.mark.slow
def test_max_h_does_not_depend_on_the_files_h_on_random_problems():
    """The campaign of issue 26: 20 generated problems, the file's h at 10^-6 .. 10^2 times
    the answer and S scaled by 1, 10^-2, 10^-4 where it does not bind (the answer no
    longer grows when S is relaxed further), against each other and the bisection."""
    checked = 0
    for seed in range(20):
        pr = _random_problem(seed)
        ref = _max_h(pr)
        if ref is None:
            continue
        for f, h in zip(FILE_H, _answers_at_file_h(pr, ref), strict=True):
            assert h == pytest.approx(ref, rel=SAME), (pr.name, seed, f, h, ref)
        relaxed = [_max_h(pr.with_changes(S=sc * pr.S)) for sc in (1e-2, 1e-4)]
        assert all(r is not None and r >= ref * (1 - SAME) for r in relaxed), (seed, relaxed)
        if relaxed[0] == pytest.approx(relaxed[1], rel=SAME):  # S no longer binds
            big = pr.with_changes(S=1e-4 * pr.S)
            for f, h in zip(FILE_H, _answers_at_file_h(big, relaxed[1]), strict=True):
                assert h == pytest.approx(relaxed[1], rel=SAME), (seed, f, h)
        _compare_with_bisection(pr, ref)
        checked += 1
    assert checked >= 18


# --------------------------------------------------------------------------- monotone


def _two_input_given_K(S_scale: float) -> lmisafe.Problem:
    """Two saturated inputs (mu_0 = 10), two vertices, K given: h is limited by the inputs,
    and the safe set E(S_scale I, 1) (radius 1/sqrt(S_scale)) binds only when small."""
    return problem_from_dict(
        {
            "name": f"two-input-S{S_scale:g}",
            "system": {
                "vertices": [
                    {"A": [[0.1, 1.0], [0.0, 0.1]], "B": [[1.0, 0.0], [0.0, 1.0]]},
                    {"A": [[0.2, 1.0], [-0.5, 0.1]], "B": [[1.0, 0.0], [0.3, 1.0]]},
                ]
            },
            "saturation": {"u_max": [10.0, 10.0]},
            "initial": {"H": [[1, 0], [0, 1]], "h": 1.0},
            "safe": {"S": (S_scale * np.eye(2)).tolist(), "s": 1.0},
            "controller": {"K": [[-1.0, 0.0], [0.0, -1.0]]},
            "design": {"method": "theorem4-analysis", "formulation": "exact"},
            "solver": {"name": "clarabel"},
        }
    )


def _relaxed(own: bool) -> list[float]:
    """Through design the tolerance is SAME, not NOISE: design balances at the answer, and
    between S = 10^-4 I and 10^-6 I the coordinates there switch from T'(S/s)T = I to
    T'(H/h)T = I (T 100 I -> 24.4 I), which moves the margin's meaning and the answer by
    6e-5 (595.639 -> 595.677, both verified)."""
    tol = NOISE if own else SAME
    answers = [_max_h(_two_input_given_K(sc), own=own) for sc in SCALES]
    hs = [h for h in answers if h is not None]
    assert len(hs) == len(SCALES), answers
    for a, b in itertools.pairwise(hs):
        assert b >= a * (1 - tol), hs
    assert hs[0] == pytest.approx(100.0, rel=REL)  # binding: I = E(I, h) ⊆ E(I/100, 1)
    assert hs[0] < 0.5 * hs[1]
    for h in hs[2:]:  # not binding: the same level
        assert h == pytest.approx(hs[1], rel=tol)
    return hs


#: S = 10^-2 I binds (h = 100); from S = 10^-4 I on it does not (the inputs bind).
SCALES = [1e-2, 1e-4, 1e-6, 1e-8, 1e-10]


def test_relaxing_a_safe_set_never_lowers_the_max_h_sdp():
    """The SDP itself, in the problem's coordinates: S/100, S/10^4, S/10^6 from a
    non-binding S = 10^-4 I give the same answer; from a binding S = 10^-2 I it only grows.
    (The g = 1/h form gave 593.5, 585.6, 504.7 at S = 10^-6, 10^-8, 10^-10 I.)"""
    _relaxed(own=True)


def test_relaxing_a_safe_set_never_lowers_max_h_through_design():
    """The same through ``lmisafe.design`` (balanced coordinates), and the bisection's
    boundary at the largest safe set."""
    hs = _relaxed(own=False)
    _assert_matches_bisection(_two_input_given_K(SCALES[-1]), hs[-1])


# --------------------------------------------------------------------------- sigma1 trap


def _h_of(path, *overrides: str) -> float:
    res = lmisafe.design(lmisafe.load_problem(path, ["design.objective=max-h", *overrides]))
    assert res.feasible and res.certificate is not None, res.message
    return float(res.certificate["problem"]["initial"]["h"])


@pytest.mark.parametrize("s", [1e4, 0.25])
def test_sigma1_trap_warning_states_the_factor_and_the_fix(problems_dir, s):
    """Example 1's unit safe disc written as E(s I, s) with s != 1 (Theorem 4, paper,
    sigma1 = 1): the warning's factor f = min(sigma1 s, 1/(sigma1 s)) bounds what the paper
    formulation loses against the exact one (at s = 10^4 nearly all of it is lost), and its
    fix sigma1 = 1/s loses nothing."""
    f = problems_dir / "example1.yaml"
    same_disc = [f"safe.s={s!r}", f"safe.S=[[{s!r}, 0], [0, {s!r}]]"]
    pr = lmisafe.load_problem(f, ["design.formulation=paper", *same_disc])
    (w,) = get_method(pr.method).warnings(pr)
    factor = min(s, 1 / s)
    assert f"as small as {factor:.3g} times" in w and f"design.sigma1: {1 / s:g}" in w
    assert "design.sigma1: auto" in w and "design.formulation: exact" in w
    paper = _h_of(f, "design.formulation=paper", *same_disc)
    exact = _h_of(f, "design.formulation=exact", *same_disc)
    fixed = _h_of(f, "design.formulation=paper", *same_disc, f"design.sigma1={1 / s!r}")
    assert exact == pytest.approx(0.6926, abs=1e-4)  # the unit disc, as in the file
    assert factor * exact * (1 - REL) <= paper < 0.5 * exact  # a real loss, bounded by f
    assert fixed == pytest.approx(exact, rel=REL)


def test_no_sigma1_warning_where_nothing_is_lost(problems_dir):
    ex1, nominal = problems_dir / "example1.yaml", problems_dir / "nominal.yaml"
    for path, overrides in (
        (ex1, ["design.formulation=paper"]),  # s = 1 = 1/sigma1
        (ex1, ["design.formulation=paper", "safe.s=4", "design.sigma1=0.25"]),
        (ex1, ["design.formulation=paper", "safe.s=4", "design.sigma1=auto"]),
        (ex1, ["design.formulation=exact", "safe.s=4"]),
        (nominal, ["design.formulation=paper", "safe.s=4"]),  # Corollary 5: no p < 1
    ):
        pr = lmisafe.load_problem(path, overrides)
        assert get_method(pr.method).warnings(pr) == [], (path.name, overrides)


def test_sigma1_warning_goes_to_stderr_even_with_json(problems_dir):
    from typer.testing import CliRunner

    from lmisafe.cli.app import app

    args = ["design", str(problems_dir / "example1.yaml"), "--json", "--set", "safe.s=1e4"]
    r = CliRunner().invoke(app, [*args, "--set", "design.formulation=paper"])
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["formulation"] == "paper"  # stdout: the one JSON object
    assert "warning:" in r.stderr and "sigma1 s = 10000, not 1" in r.stderr


def test_an_answer_under_the_bounded_retrys_bound_is_called_a_lower_bound(monkeypatch):
    """Issue 26: an optimum reached under the bounded retry's auxiliary bound (Y <= y_max I)
    is a verified lower bound, not "the largest": the certificate's max_h section, the
    message and the report say so."""
    from rich.console import Console

    from lmisafe.cli.report import print_design
    from lmisafe.studies import design as design_mod

    real = design_mod.design_once

    def bounded_once(problem, formulation=None, **kw):
        res = real(problem, formulation, **kw)
        if res.certificate is not None:  # as if the accepted attempt was the bounded retry
            res.certificate = {
                **res.certificate,
                "solver": {**res.certificate["solver"], "bounded": True},
            }
        return res

    monkeypatch.setattr(design_mod, "design_once", bounded_once)
    res = lmisafe.design(_pitch(1.0))
    assert res.feasible and res.certificate is not None
    note = res.certificate["max_h"]
    assert note["largest"] is False and "lower bound" in note["meaning"]
    assert "lower bound" in res.message
    assert lmisafe.verify_certificate(res.certificate).valid
    console = Console(record=True, width=200)
    assert res.report is not None
    print_design(console, res.certificate, res.report, "t")
    text = console.export_text()
    assert "a verified lower bound" in text and "the largest certified" not in text


@pytest.mark.parametrize("name", ["example1.yaml", "example2.yaml"])
def test_paper_max_h_does_not_depend_on_the_files_h(problems_dir, name):
    """Review of issue 26: the paper formulation's max-h (a bisection on h) built its one
    program in coordinates balanced at the file's h: Example 1 with h = 1e-15 answered
    0.2737 for 0.6924.  It is now balanced at the top of the bracket."""
    from lmisafe.studies.search import H_REL_TOL

    answers = []
    for h in (0.16, 1e-9, 1e-15):
        pr = lmisafe.load_problem(problems_dir / name, [f"initial.h={h}", "design.objective=max-h"])
        assert pr.formulation == "paper"
        res = lmisafe.design(pr)
        assert res.feasible and res.certificate is not None, res.message
        assert lmisafe.verify_certificate(res.certificate).valid
        answers.append(res.problem.h)
    assert max(answers) <= min(answers) * (1 + 2 * H_REL_TOL), answers
