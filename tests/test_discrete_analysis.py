"""Discrete-time analysis for a given gain (issue 18): ``dt-theorem3`` (no saturation,
vertex P_i with a common slack) and ``dt-theorem4-analysis`` (saturation, common W)."""

from __future__ import annotations

import copy

import numpy as np
import pytest
from simplex import sample_alphas
from test_discrete import design, zoh_problem

import lmisafe


@pytest.fixture(scope="module")
def gain() -> list:
    return design(zoh_problem("example2.yaml", 0.05))["controller"]["K"]


def _given(K: list, saturated: bool) -> dict:
    d = zoh_problem("example2.yaml", 0.05)
    if not saturated:
        d.pop("saturation")
    d["controller"] = {"K": K}
    d["design"] = {"objective": "max-h"}
    return d


def test_dt_theorem3_is_the_default_and_checks_independently(gain) -> None:
    """At the vertices, edge points and 100 random alpha, with P(alpha) = sum alpha_i P_i:
    P - A_cl'P A_cl > 0 (the discrete Lyapunov decrease), H/h - P >= 0 and P - S/s >= 0."""
    p = lmisafe.problem_from_dict(_given(gain, saturated=False))
    assert p.method == "dt-theorem3"
    cert = design(_given(gain, saturated=False))
    assert lmisafe.verify_certificate(cert, exact=True).valid
    pr = cert["problem"]
    h = pr["initial"]["h"]
    As = [np.array(v["A"], float) for v in pr["system"]["vertices"]]
    Bs = [np.array(v["B"], float) for v in pr["system"]["vertices"]]
    Ps = [np.array(P, float) for P in cert["barrier"]["P_vertices"]]
    K = np.array(gain, float)
    for a in sample_alphas(len(As), np.random.default_rng(5), random=100):
        A = sum(w * M for w, M in zip(a, As, strict=True))
        B = sum(w * M for w, M in zip(a, Bs, strict=True))
        P = sum(w * M for w, M in zip(a, Ps, strict=True))
        Acl = A + B @ K
        assert np.linalg.eigvalsh(P - Acl.T @ P @ Acl).min() > 1e-9
        assert np.linalg.eigvalsh(np.eye(2) / h - P).min() >= -1e-9
        assert np.linalg.eigvalsh(P - np.eye(2)).min() >= -1e-9


def test_a_destabilizing_gain_is_infeasible_with_a_proof() -> None:
    """K = [5, 5] makes A_i + B_i K not Schur at some vertex: the exact pre-check says so
    without a solve (for dt-theorem3 and dt-theorem4-analysis alike)."""
    for saturated in (False, True):
        d = _given([[5.0, 5.0]], saturated=saturated)
        res = lmisafe.design(lmisafe.problem_from_dict(d))
        assert res.status == "infeasible"
        assert "not Schur" in res.message and "nothing was solved" in res.message
        As = [
            np.array(v["A"]) + np.array(v["B"]) @ np.array([[5.0, 5.0]])
            for v in d["system"]["vertices"]
        ]
        assert max(max(abs(np.linalg.eigvals(A))) for A in As) >= 1


def test_schur_stable_against_eigenvalues() -> None:
    """linalg.schur_stable on exact characteristic polynomials agrees with numpy's spectral
    radius on random 3x3 matrices (away from the circle), and on boundary cases."""
    from fractions import Fraction

    from lmisafe.linalg import exact_charpoly, schur_stable, to_fractions

    F = Fraction
    assert schur_stable([F(1), F(-1, 2)])
    assert not schur_stable([F(1), F(-1)])  # z = 1
    assert not schur_stable([F(1), F(1)])  # z = -1
    assert schur_stable([F(1), F(0), F(1, 4)])  # +-i/2
    assert not schur_stable([F(1), F(0), F(1)])  # +-i
    rng = np.random.default_rng(1)
    seen = set()
    for _ in range(60):
        M = rng.normal(size=(3, 3)) * 0.6
        rho = max(abs(np.linalg.eigvals(M)))
        if abs(rho - 1) < 1e-6:
            continue
        assert schur_stable(exact_charpoly(to_fractions(M))) == (rho < 1)
        seen.add(rho < 1)
    assert seen == {True, False}


def test_dt_theorem3_certificate_with_another_gain_is_rejected(gain) -> None:
    cert = design(_given(gain, saturated=False))
    bad = copy.deepcopy(cert)
    bad["controller"]["K"] = [[5.0, 5.0]]
    bad["problem"]["controller"]["K"] = [[5.0, 5.0]]
    for exact in (False, True):
        rep = lmisafe.verify_certificate(bad, exact=exact)
        assert not rep.valid
        assert any("(dt-L)" in r.name and not r.status.ok for r in rep.results)


def test_dt_theorem4_analysis_certifies_the_designed_gain(gain) -> None:
    d = _given(gain, saturated=True)
    assert lmisafe.problem_from_dict(d).method == "dt-theorem4-analysis"
    cert = design(d)
    assert cert["problem"]["initial"]["h"] == pytest.approx(0.4955, abs=1e-3)
    assert lmisafe.verify_certificate(cert, exact=True).valid


@pytest.mark.parametrize("method", ["dt-theorem4", "dt-dilated", "dt-theorem3"])
def test_same_answer_in_other_units(gain, method) -> None:
    """x = T x~ with T = diag(1e3, 1e-2), u = 1e3 u~: the same plant, so the same largest h
    (the solve runs in balanced coordinates; the certificate is checked in the user's)."""
    if method == "dt-theorem3":
        d = _given(gain, saturated=False)
    else:
        d = zoh_problem("example2.yaml", 0.05, method=method)
    h0 = design(d)["problem"]["initial"]["h"]
    Tm, du = np.diag([1e3, 1e-2]), 1e3
    Ti = np.linalg.inv(Tm)
    for v in d["system"]["vertices"]:
        v["A"] = (Ti @ np.array(v["A"]) @ Tm).tolist()
        v["B"] = (Ti @ np.array(v["B"]) * du).tolist()
    if "saturation" in d:
        d["saturation"] = {"u_max": [0.5 / du]}
    if "controller" in d:
        d["controller"]["K"] = (np.array(d["controller"]["K"]) @ Tm / du).tolist()
    for sec, key in (("initial", "H"), ("safe", "S")):
        d[sec][key] = (Tm.T @ np.array(d[sec][key], float) @ Tm).tolist()
    cert = design(d)
    assert cert["problem"]["initial"]["h"] == pytest.approx(h0, rel=1e-4)
    assert lmisafe.verify_certificate(cert, exact=True).valid
