"""``pd-dilated`` (lmisafe/methods/pd_dilated.py): vertex-dependent barriers W_i by dilated
LMIs with a common slack G, K = L G^-1 (issue 17, part 2).

Beyond the verifier (float and exact): eigenvalues of the Lyapunov/sector matrix with
W(alpha) = sum_i alpha_i W_i at sampled constant alpha (vertices, edges, random), the input
region and containments at those alpha, lmisafe's saturated simulation from the boundary of
I, and tampering.
"""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest
from simplex import sample_alphas

import lmisafe
from lmisafe.methods import get_method
from lmisafe.studies.simulate import simulate
from lmisafe.studies.trajectories import closed_loop_from_certificate

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"
METHOD = "pd-dilated"
#: max-h answers compared across methods differ by solver noise and by the 6-digit rounding
#: down of the certified level (relative).  On Example 1 the dilated LMIs at the smallest xi
#: of the grid (1e-3) reach Theorem 4's level to ~1.4e-6 (Theorem 4 is their xi -> 0 limit).
NOISE = 1e-5
#: The sector matrix at sampled alpha must be negative definite by at least this much (its
#: vertex values carry the design margin 1e-6 through a congruence; eigvalsh errors ~1e-14).
EIG_TOL = 1e-10


def _load(name: str, method: str) -> lmisafe.Problem:
    sets = [f"design.method={method}", "design.formulation=exact", "design.objective=max-h"]
    return lmisafe.load_problem(PROBLEMS / name, sets)


def _max_h(problem: lmisafe.Problem) -> tuple[float, dict]:
    res = lmisafe.design(problem)
    assert res.feasible and res.certificate is not None, res.message
    cert = res.certificate
    return float(cert["problem"]["initial"]["h"]), cert


@pytest.fixture(scope="module")
def ex2() -> dict:
    return _max_h(_load("example2.yaml", METHOD))[1]


@pytest.fixture(scope="module")
def theorem4_h() -> dict:
    return {e: _max_h(_load(e, "theorem4"))[0] for e in ("example1.yaml", "example2.yaml")}


def _arrays(cert: dict) -> dict:
    pr = cert["problem"]
    verts = pr["system"]["vertices"]
    return {
        "A": [np.array(v["A"], dtype=float) for v in verts],
        "B": [np.array(v["B"], dtype=float) for v in verts],
        "K": np.array(cert["controller"]["K"], dtype=float),
        "W": [np.array(w, dtype=float) for w in cert["barrier"]["W_vertices"]],
        "J": [np.array(j, dtype=float) for j in cert["multipliers"]["J_vertices"]],
        "Y": np.array(cert["multipliers"]["Y"], dtype=float),
        "Gs": np.array(cert["variables"]["G_slack"], dtype=float),
        "u": np.array(pr["saturation"]["u_max"], dtype=float),
        "H": np.array(pr["initial"]["H"], dtype=float),
        "h": float(pr["initial"]["h"]),
        "S": np.array(pr["safe"]["S"], dtype=float),
        "s": float(pr["safe"]["s"]),
    }


def test_example2_max_h_and_the_exact_verifier(ex2, theorem4_h):
    h = ex2["problem"]["initial"]["h"]
    assert h >= 0.79  # Theorem 4 (exact) certifies 0.503, pd-sector 0.776
    assert theorem4_h["example2.yaml"] < 0.51
    assert ex2["method"] == METHOD and ex2["formulation"] == "exact"
    assert len(ex2["barrier"]["W_vertices"]) == 8 and ex2["barrier"]["p"] == 1
    assert 1e-3 <= ex2["multipliers"]["xi"] <= 1
    assert lmisafe.verify_certificate(ex2).valid
    assert lmisafe.verify_certificate(ex2, exact=True).valid


@pytest.mark.parametrize("name", ["example1.yaml", "example2.yaml"])
def test_never_worse_than_theorem4(name, theorem4_h):
    h, cert = _max_h(_load(name, METHOD))
    assert h >= theorem4_h[name] * (1 - NOISE), (h, theorem4_h[name])
    assert lmisafe.verify_certificate(cert, exact=True).valid


def test_registry_entry():
    m = get_method(METHOD)
    assert m.formulations == ("exact",) and m.default_rank is None
    claim = m.certified_for("exact", 2)
    assert "time-varying" in claim and "CONSTANT" in claim
    assert "alpha" not in m.certified_for("exact", 1).split("(a nominal system")[0]
    assert {"max-h", "feasibility"} <= set(m.objectives)


def test_gain_is_L_G_inverse(ex2):
    v = _arrays(ex2)
    L = np.array(ex2["variables"]["L"], dtype=float)
    assert np.allclose(v["K"] @ v["Gs"], L, rtol=1e-8, atol=1e-10)


def test_lyapunov_sector_inequality_at_sampled_constant_alpha(ex2):
    """With W(alpha) = sum alpha_i W_i, P = W(alpha)^-1, T = Y^-1, G_s = J(alpha) G^-1:
    [[A_cl'P + P A_cl, P B - G_s'T], [*, -2T]] < 0; max over B(alpha) of |(K - G_s)_j x|
    < mu_0(j); h H^-1 <= W(alpha) <= s S^-1."""
    v = _arrays(ex2)
    K, T, Gi = v["K"], np.linalg.inv(v["Y"]), np.linalg.inv(v["Gs"])
    worst = worst_du = worst_in = -np.inf
    for a in sample_alphas(len(v["A"]), np.random.default_rng(0)):
        A = sum(ai * Ai for ai, Ai in zip(a, v["A"], strict=True))
        B = sum(ai * Bi for ai, Bi in zip(a, v["B"], strict=True))
        W = sum(ai * Wi for ai, Wi in zip(a, v["W"], strict=True))
        Gs = sum(ai * Ji for ai, Ji in zip(a, v["J"], strict=True)) @ Gi
        P = np.linalg.inv(W)
        Acl = A + B @ K
        off = P @ B - Gs.T @ T
        M = np.block([[Acl.T @ P + P @ Acl, off], [off.T, -2 * T]])
        worst = max(worst, float(np.linalg.eigvalsh((M + M.T) / 2).max()))
        for j in range(K.shape[0]):
            c = (K - Gs)[j]
            worst_du = max(worst_du, float(np.sqrt(c @ W @ c)) - v["u"][j])
        lo = np.linalg.eigvalsh(W - v["h"] * np.linalg.inv(v["H"])).min()
        hi = np.linalg.eigvalsh(v["s"] * np.linalg.inv(v["S"]) - W).min()
        worst_in = max(worst_in, -float(min(lo, hi)))
    assert worst < -EIG_TOL
    assert worst_du < 0
    assert worst_in <= 1e-12


def test_saturated_simulation_from_the_boundary_of_I_stays_in_S(ex2):
    loop = closed_loop_from_certificate(ex2)
    rep = simulate(loop, samples=3, alpha="both", t_final=6.0, seed=3)
    assert rep.safe and rep.return_code == 0 and not rep.violations
    assert {r.start for r in rep.runs} >= {"I"}
    for r in rep.runs:
        if r.start == "I":
            assert r.max_safe_level <= 1.0


@pytest.mark.parametrize("exact", [False, True])
@pytest.mark.parametrize("field", ["W", "J"])
def test_tampering_is_rejected(ex2, exact, field):
    bad = copy.deepcopy(ex2)
    if field == "W":
        W = np.array(bad["barrier"]["W_vertices"][2])
        bad["barrier"]["W_vertices"][2] = (W * 1.5).tolist()
    else:
        J = np.array(bad["multipliers"]["J_vertices"][2])
        bad["multipliers"]["J_vertices"][2] = (J + 0.5).tolist()
    rep = lmisafe.verify_certificate(bad, exact=exact)
    assert not rep.valid
    assert any("vertex 3" in r.name for r in rep.failures)
    short = copy.deepcopy(ex2)
    del short["barrier"]["W_vertices"][0]
    with pytest.raises(lmisafe.InputError):
        lmisafe.verify_certificate(short, exact=exact)


def test_tampered_gain_and_xi_are_rejected(ex2):
    bad = copy.deepcopy(ex2)
    bad["controller"]["K"] = (np.array(bad["controller"]["K"]) * 1.3).tolist()
    assert not lmisafe.verify_certificate(bad).valid
    bad = copy.deepcopy(ex2)
    bad["multipliers"]["xi"] = -bad["multipliers"]["xi"]
    assert not lmisafe.verify_certificate(bad).valid
    bad = copy.deepcopy(ex2)
    bad["barrier"]["p"] = 0.5
    assert not lmisafe.verify_certificate(bad).valid
