"""``dt-dilated`` (issue 18): vertex-dependent W_i with a common slack X, checked against
independent computations at constant alpha, against ``dt-theorem4`` and the issue's
reference number."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest
from simplex import sample_alphas
from test_discrete import decrease_form, design, zoh_problem
from typer.testing import CliRunner

import lmisafe
from lmisafe.checking.certificate import Certificate
from lmisafe.cli.app import app

runner = CliRunner()


@pytest.fixture(scope="module")
def dd_cert() -> dict:
    return design(zoh_problem("example2.yaml", 0.05, method="dt-dilated"))


def test_reference_number_and_exact_verification(dd_cert) -> None:
    """Issue 18: Example 2, ZOH per vertex, T = 0.05, dilated max-h -> 0.6165."""
    assert dd_cert["problem"]["initial"]["h"] == pytest.approx(0.6165, abs=1e-3)
    assert lmisafe.verify_certificate(dd_cert).valid
    assert lmisafe.verify_certificate(dd_cert, exact=True).valid


def test_never_worse_than_common_w_and_the_advantage_shrinks_with_T() -> None:
    """dt-theorem4's points are dt-dilated points (W_i = X = W), so h_dilated >= h_common;
    the advantage is smaller at T = 0.01 than at T = 0.05 (the slack gap is O(1), the
    decrease O(T))."""
    gaps = []
    for T in (0.05, 0.01):
        hc = design(zoh_problem("example2.yaml", T))["problem"]["initial"]["h"]
        hd = design(zoh_problem("example2.yaml", T, method="dt-dilated"))["problem"]["initial"]["h"]
        assert hd >= hc * (1 - 1e-5)
        gaps.append(hd - hc)
    assert gaps[1] < gaps[0]


def test_independent_checks_at_constant_alpha(dd_cert) -> None:
    """At the vertices, edge points and 100 random alpha, with P(alpha) = W(alpha)^-1: the
    spectral radius of A + B K is < 1, V(x+) - V(x) - 2 psi'T(psi + G x) is negative definite
    in (x, psi), and max over B(alpha) of |(K - G)_j x| <= mu_0."""
    verts = dd_cert["problem"]["system"]["vertices"]
    As = [np.array(v["A"], float) for v in verts]
    Bs = [np.array(v["B"], float) for v in verts]
    K = np.array(dd_cert["controller"]["K"], float)
    Ws = [np.array(W, float) for W in dd_cert["barrier"]["W_vertices"]]
    X = np.array(dd_cert["variables"]["X_slack"], float)
    Z = np.array(dd_cert["multipliers"]["Z"], float)
    T = np.linalg.inv(np.array(dd_cert["multipliers"]["Y"], float))
    G = Z @ np.linalg.inv(X)
    for a in sample_alphas(len(As), np.random.default_rng(2), random=100):
        A = sum(w * M for w, M in zip(a, As, strict=True))
        B = sum(w * M for w, M in zip(a, Bs, strict=True))
        W = sum(w * M for w, M in zip(a, Ws, strict=True))
        P = np.linalg.inv(W)
        Acl = A + B @ K
        assert max(abs(np.linalg.eigvals(Acl))) < 1 - 1e-9
        assert np.linalg.eigvalsh(decrease_form(Acl, B, P, P, G, T)).max() < -1e-9
        c = (K - G)[0]
        assert np.sqrt(c @ W @ c) <= 0.5 * (1 + 1e-9)


def test_a_wrong_gain_is_rejected(dd_cert, tmp_path) -> None:
    bad = copy.deepcopy(dd_cert)
    bad["controller"]["K"] = (3.0 * np.array(bad["controller"]["K"])).tolist()
    f = tmp_path / "bad.json"
    Certificate.of(bad).write(f)
    for extra in ([], ["--exact"]):
        r = runner.invoke(app, ["verify", str(f), *extra])
        assert r.exit_code == 1, r.output


def test_simulation_constant_alpha_only(dd_cert, tmp_path) -> None:
    """No switching attack: the method claims constant alpha only."""
    f = tmp_path / "dd.json"
    Certificate.of(dd_cert).write(f)
    r = runner.invoke(app, ["simulate", str(f), "--samples", "2", "--steps", "300", "--json"])
    assert r.exit_code == 0, r.output
    assert "switching" not in r.output


@pytest.fixture(scope="module")
def tv_cert() -> dict:
    return design(zoh_problem("example2.yaml", 0.05, method="dt-dilated-tv"))


def test_pairwise_form_sits_between_common_w_and_constant_alpha(tv_cert, dd_cert) -> None:
    """dt-dilated-tv contains dt-theorem4 (W_i = X = W) and is contained in dt-dilated (its
    i = j LMIs are dt-dilated's): 0.4955 <= h_tv <= 0.6165 on Example 2 at T = 0.05."""
    assert lmisafe.verify_certificate(tv_cert, exact=True).valid
    h = tv_cert["problem"]["initial"]["h"]
    assert 0.4955 - 1e-4 <= h <= dd_cert["problem"]["initial"]["h"] + 1e-6
    assert h > 0.5  # strictly better than one common W here (measured 0.5159)


def test_pairwise_independent_check_for_switching(tv_cert) -> None:
    """For random pairs (alpha, beta) (alpha(k), alpha(k+1)), with P(.) = W(.)^-1:
    V_beta(x+) - V_alpha(x) - 2 psi'T(psi + G x) < 0, x+ = A_cl(alpha) x + B(alpha) psi."""
    verts = tv_cert["problem"]["system"]["vertices"]
    As = [np.array(v["A"], float) for v in verts]
    Bs = [np.array(v["B"], float) for v in verts]
    K = np.array(tv_cert["controller"]["K"], float)
    Ws = [np.array(W, float) for W in tv_cert["barrier"]["W_vertices"]]
    X = np.array(tv_cert["variables"]["X_slack"], float)
    G = np.array(tv_cert["multipliers"]["Z"], float) @ np.linalg.inv(X)
    T = np.linalg.inv(np.array(tv_cert["multipliers"]["Y"], float))
    rng = np.random.default_rng(9)
    alphas = sample_alphas(len(As), rng, random=30)
    for a in alphas:
        b = alphas[int(rng.integers(len(alphas)))]
        A = sum(w * M for w, M in zip(a, As, strict=True))
        B = sum(w * M for w, M in zip(a, Bs, strict=True))
        Pa = np.linalg.inv(sum(w * M for w, M in zip(a, Ws, strict=True)))
        Pb = np.linalg.inv(sum(w * M for w, M in zip(b, Ws, strict=True)))
        Q = decrease_form(A + B @ K, B, Pa, Pb, G, T)
        assert np.linalg.eigvalsh(Q).max() < -1e-9


def test_pairwise_simulation_includes_switching_attacks(tv_cert, tmp_path) -> None:
    f = tmp_path / "tv.json"
    Certificate.of(tv_cert).write(f)
    r = runner.invoke(app, ["simulate", str(f), "--samples", "2", "--steps", "300", "--json"])
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    assert {"switching random", "switching greedy"} <= {x["label"] for x in d["per_run"]}
    assert d["max_barrier_level"] <= 1 + 1e-9


def test_simulate_reads_only_what_verify_checked(dd_cert, tmp_path) -> None:
    """Issue 26: barrier.P_vertices (= W_i^-1) and multipliers.G (= Z X^-1) are copies that
    verify never checks.  Scaled by 0.2, the certificate still verified --exact and simulate
    (which read the copy) reported half its runs leaving the barrier; now simulate reads the
    checked W_i, Z and X, so the spoiled copies change nothing."""
    from lmisafe.studies.trajectories import closed_loop_from_certificate

    spoiled = copy.deepcopy(dd_cert)
    spoiled["barrier"]["P_vertices"] = [
        (0.2 * np.asarray(P)).tolist() for P in spoiled["barrier"]["P_vertices"]
    ]
    spoiled["multipliers"]["G"] = (5.0 * np.asarray(spoiled["multipliers"]["G"])).tolist()
    assert lmisafe.verify_certificate(spoiled, exact=True).valid  # the copies are not checked
    good, bad = closed_loop_from_certificate(dd_cert), closed_loop_from_certificate(spoiled)
    assert good.P_vertices is not None and bad.P_vertices is not None
    for Pg, Pb, W in zip(
        good.P_vertices, bad.P_vertices, dd_cert["barrier"]["W_vertices"], strict=True
    ):
        np.testing.assert_allclose(Pb, Pg)
        np.testing.assert_allclose(Pb @ np.asarray(W), np.eye(len(W)), atol=1e-9)
    np.testing.assert_allclose(bad.G, good.G)
    outs = []
    for cert, name in ((dd_cert, "good.json"), (spoiled, "spoiled.json")):
        f = tmp_path / name
        Certificate.of(cert).write(f)
        r = runner.invoke(app, ["simulate", str(f), "--samples", "4", "--steps", "200", "--json"])
        assert r.exit_code == 0, r.output
        outs.append(json.loads(r.stdout))
    assert outs[0]["max_barrier_level"] == outs[1]["max_barrier_level"] <= 1 + 1e-9


def test_export_and_simulate_ignore_unchecked_copies(dd_cert, tmp_path) -> None:
    """Review of issue 26: a stray barrier.P beside W_vertices (verify does not read it) was
    what simulate used; export --latex printed the P_vertices and G copies."""
    from lmisafe.checking.export import to_latex
    from lmisafe.studies.trajectories import closed_loop_from_certificate

    forged = copy.deepcopy(dd_cert)
    forged["barrier"]["P"] = (100.0 * np.eye(2)).tolist()
    forged["barrier"]["P_vertices"] = [
        (0.2 * np.asarray(P)).tolist() for P in forged["barrier"]["P_vertices"]
    ]
    assert lmisafe.verify_certificate(forged, exact=True).valid  # the extra keys are not read
    loop = closed_loop_from_certificate(forged)
    assert loop.P is None and loop.P_vertices is not None
    for P, W in zip(loop.P_vertices, dd_cert["barrier"]["W_vertices"], strict=True):
        np.testing.assert_allclose(P @ np.asarray(W), np.eye(2), atol=1e-9)
    tex = to_latex(forged)
    assert "W_{1}" in tex and "P_{1}" not in tex and "P =" not in tex and "G =" not in tex
