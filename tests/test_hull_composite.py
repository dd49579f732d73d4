"""``hull-composite`` (lmisafe/methods/hull_composite.py): the convex hull of J ellipsoids
with Hu & Lin's composite nonlinear feedback, a gain per piece (issue 30, section 2).

Beyond the verifier (float and exact): the issue's target on Example 1 (h >= 0.75), the
one-piece case against Theorem 4, the law itself (it is F_k x where one piece is active,
homogeneous, its batch evaluation agrees with the controller's), the decrease of the hull's
gauge along simulated trajectories of the law, tampering, and the falsification search run
on the law (nothing below the certified h).
"""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import lmisafe
from lmisafe.cli.app import app
from lmisafe.model.composite import CompositeFeedback
from lmisafe.model.hull_sets import hull_gauge, hull_levels
from lmisafe.studies.trajectories import closed_loop_from_certificate, integrate

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"
#: The hull's gauge along a simulated trajectory may exceed its start by the integrator's
#: (rtol 1e-8) and the gauge's (1e-13) errors.
V_TOL = 1e-6


def _design(name: str, sets: list[str]) -> dict:
    res = lmisafe.design(lmisafe.load_problem(PROBLEMS / name, sets))
    assert res.feasible and res.certificate is not None, res.message
    return res.certificate


@pytest.fixture(scope="module")
def ex1() -> dict:
    return _design("example1-composite.yaml", [])


def _law(cert: dict) -> CompositeFeedback:
    return CompositeFeedback.of(cert["barrier"]["W_pieces"], cert["controller"]["F_pieces"])


def test_example1_reaches_the_issue_target(ex1):
    """Issue 30: h >= 0.75 on Example 1 (95.7 % of the limit 0.7835), verified in float
    and exactly; 0.7668 measured (J = 4), above hull's 0.7247 with one linear gain."""
    h = float(ex1["problem"]["initial"]["h"])
    assert h >= 0.75
    assert h == pytest.approx(0.7668, abs=2e-3)
    assert lmisafe.verify_certificate(ex1).valid
    assert lmisafe.verify_certificate(ex1, exact=True).valid
    lam = np.asarray(ex1["multipliers"]["lambda"])
    assert lam.shape == (4, 4) and np.all(np.diag(lam) == 0) and np.all(lam >= 0)


def test_one_piece_is_theorem4():
    """J = 1: no pieces' term, and (C), (U) are Theorem 4's LMIs in the exact formulation
    with one vertex: the same largest h (Example 1: 0.6926, the paper's)."""
    one = _design("example1-composite.yaml", ["design.pieces=1"])
    t4 = _design("example1.yaml", ["design.objective=max-h", "design.formulation=exact"])
    h1, h4 = (float(c["problem"]["initial"]["h"]) for c in (one, t4))
    assert h1 == pytest.approx(h4, abs=1e-4)
    assert h1 == pytest.approx(0.6926, abs=5e-4)
    assert lmisafe.verify_certificate(one, exact=True).valid


def test_the_law_is_each_pieces_gain_where_it_alone_is_active(ex1):
    """Where gamma* = e_k, u = F_k x; u is homogeneous of degree one; the batch evaluation
    (the falsification search's) agrees with the controller's from a cold start."""
    law = _law(ex1)
    rng = np.random.default_rng(3)
    X = rng.standard_normal((60, 2))
    seen = 0
    for x in X:
        u, g = law.evaluate(x)
        assert np.allclose(law(2.5 * x), 2.5 * u, rtol=1e-8, atol=1e-10)
        k = int(np.argmax(g))
        if g[k] > 1 - 1e-12:
            seen += 1
            assert np.allclose(u, law.F[k] @ x, rtol=1e-9, atol=1e-12)
    assert seen > 0  # some directions have a single active piece
    U, _G, gap = law.batch(X)
    ref = np.array([law(x) for x in X])
    assert np.all(gap >= -1e-12) and np.max(gap) < 1e-3
    assert np.allclose(U, ref, rtol=0.0, atol=1e-2 * np.abs(ref).max())


def test_gauge_is_the_minimum_on_the_simplex(ex1):
    """hull_gauge (active-set Newton) is never above x'Q(gamma)^-1 x at random gammas nor
    above the best piece, and satisfies the optimality conditions."""
    W = [np.asarray(w) for w in ex1["barrier"]["W_pieces"]]
    rng = np.random.default_rng(5)
    for _ in range(40):
        x = rng.standard_normal(2)
        V, g = hull_gauge(x, W)
        assert np.isclose(g.sum(), 1.0) and np.all(g >= 0)
        for gam in rng.dirichlet(np.ones(4), size=20):
            Q = sum(a * w for a, w in zip(gam, W, strict=True))
            assert x @ np.linalg.solve(Q, x) * (1 + 1e-12) >= V
        Q = sum(a * w for a, w in zip(g, W, strict=True))
        xi = np.linalg.solve(Q, x)
        q = np.array([xi @ w @ xi for w in W])
        assert q.max() <= V * (1 + 1e-9)


def test_simulated_law_keeps_the_gauge_decreasing(ex1):
    """Trajectories of x' = A x + B sat(u(x)) with the controller's law from the hull's
    boundary and from ∂I: V(x(t)) never rises above its start (the derivation's
    conclusion, by simulation), so nothing leaves S."""
    loop = closed_loop_from_certificate(ex1)
    assert loop.law is not None
    A, B = loop.system(np.array([1.0]))
    W = list(loop.law.W)
    rng = np.random.default_rng(0)
    h = float(ex1["problem"]["initial"]["h"])
    starts = list(loop.boundary(np.array([1.0]), 3, rng))
    starts += [np.sqrt(h) * np.array([np.cos(t), np.sin(t)]) for t in (0.4, 2.2)]
    for x0 in starts:
        tr = integrate(A, B, loop.controller, loop.problem.u_max, x0, 8.0, np.eye(2))
        V = hull_levels(tr.x, W, budget=len(tr.x))
        assert V.max() <= hull_gauge(x0, W)[0] + V_TOL
        assert tr.exit_time is None and tr.saturated_time > 0
        assert V[-1] < 0.5 * V[0]


@pytest.mark.parametrize("exact", [False, True])
def test_tampering_is_rejected(ex1, exact):
    """A piece's gain scaled by 1.5, or a multiplier made negative: rejected."""
    bad = copy.deepcopy(ex1)
    bad["controller"]["F_pieces"][1] = (1.5 * np.asarray(bad["controller"]["F_pieces"][1])).tolist()
    assert not lmisafe.verify_certificate(bad, exact=exact).valid
    bad = copy.deepcopy(ex1)
    lam = np.asarray(bad["multipliers"]["lambda"])
    k, j = np.unravel_index(np.argmax(lam), lam.shape)
    lam[k, j] = -1.0
    bad["multipliers"]["lambda"] = lam.tolist()
    assert not lmisafe.verify_certificate(bad, exact=exact).valid


def test_malformed_gain_lists_exit_2(ex1, tmp_path):
    """One gain fewer than pieces: verify and simulate name the field, exit 2."""
    from lmisafe.checking.certificate import certificate_to_json

    bad = copy.deepcopy(ex1)
    bad["controller"]["F_pieces"] = bad["controller"]["F_pieces"][:3]
    path = tmp_path / "bad.json"
    path.write_text(certificate_to_json(bad))
    for verb in ("verify", "simulate"):
        out = CliRunner().invoke(app, [verb, str(path)])
        assert out.exit_code == 2, out.output
        assert "controller.F_pieces" in out.output


def test_falsification_of_the_law_finds_nothing_below_the_certificate(ex1):
    """The witness search run on the composite law (batched, then replayed as a controller
    would) from ∂I(h_certified): no start leaves S (a single probe of the search)."""
    from lmisafe.studies import bounds

    loop = closed_loop_from_certificate(ex1)
    prob = loop.problem
    h = float(prob.h)
    rng = np.random.default_rng(1)
    X0 = np.sqrt(h) * bounds.start_points(prob, 48, rng)
    dt = bounds._step_size(prob, loop.controller)
    As, Bs = np.stack(prob.A), np.stack(prob.B)
    peak, _ = bounds._rk4_batch(
        prob,
        loop.controller,
        np.repeat(As, len(X0), axis=0),
        np.repeat(Bs, len(X0), axis=0),
        X0,
        dt,
        int(6.0 / dt),
    )
    assert peak.max() <= 1.0


@pytest.mark.slow
def test_bound_on_the_law_brackets_it_at_the_physical_limit(ex1):
    """``lmisafe bound`` on the certificate: the law is falsified only near the physical
    limit (0.78357 measured, against 0.7835 for any controller), never below its h."""
    from lmisafe.checking.certificate import Certificate
    from lmisafe.studies.bounds import gain_bound, gain_from_certificate

    src = gain_from_certificate(Certificate.of(ex1))
    assert src.h_certified == pytest.approx(float(ex1["problem"]["initial"]["h"]))
    assert isinstance(src.K, CompositeFeedback)
    gb = gain_bound(src.problem, src.K, h_certified=src.h_certified, directions=90)
    assert gb.h_upper is None or gb.h_upper > src.h_certified
    if gb.h_upper is not None:
        assert gb.witness is not None and all(r["leaves_safe_set"] for r in gb.witness.peaks)
        assert all(r["max_safe_level"] > 1 for r in gb.witness.peaks)


def test_cartpole_box_design_report_on_a_faces_only_safe_set():
    """The hull report's volume reads the safe set's polytope when the file gives only
    faces (it raised KeyError 'S' for hull and hull-composite on cartpole-box.yaml); the
    composite law certifies more than hull's linear gain there (4.385 against 3.42, J = 4)."""
    sets = ["--set", "design.method=hull-composite", "--set", "design.pieces=2"]
    out = CliRunner().invoke(app, ["design", str(PROBLEMS / "cartpole-box.yaml"), *sets])
    assert out.exit_code == 0, out.output
    assert "hull volume / vol(S)" in out.output
    h = float(out.output.split("initial level h = ")[1].split()[0])
    assert h == pytest.approx(4.3847, rel=2e-3)


def test_review_fixes_diagonal_multiplier_stray_keys_and_export(ex1, tmp_path):
    """From the adversarial review: a nonzero lambda_kk (unused by the LMIs) is malformed;
    a stray controller.K is neither checked nor exported (LaTeX prints the F_k and Lambda);
    a stray barrier.P does not displace the pieces in simulate."""
    from lmisafe.checking.certificate import certificate_to_json
    from lmisafe.checking.export import to_latex

    bad = copy.deepcopy(ex1)
    lam = np.asarray(bad["multipliers"]["lambda"])
    lam[0, 0] = -100.0
    bad["multipliers"]["lambda"] = lam.tolist()
    rep = lmisafe.verify_certificate(bad)
    assert not rep.valid and any(r.name == "lambda_kk = 0" for r in rep.results)
    stray = copy.deepcopy(ex1)
    stray["controller"]["K"] = [[1.0, 2.0], [3.0, 4.0]]
    stray["barrier"]["P"] = np.eye(2).tolist()
    assert lmisafe.verify_certificate(stray).valid  # neither is read
    tex = to_latex(stray)
    assert "F_{4}" in tex and "\\Lambda" in tex and "K =" not in tex
    path = tmp_path / "stray.json"
    path.write_text(certificate_to_json(stray))
    loop = closed_loop_from_certificate(lmisafe.read_certificate(path))
    assert loop.law is not None and loop.W_pieces is not None and loop.P is None
    x0 = loop.boundary(np.array([1.0]), 1, np.random.default_rng(0))[0]
    A, B = loop.system(np.array([1.0]))
    tr = integrate(A, B, loop.controller, loop.problem.u_max, x0, 2.0, np.eye(2))
    assert tr.exit_time is None
