"""Discrete-time problems (issue 18): the ``time`` section, the registry's time kind, and
``dt-theorem4`` checked against independent computations (spectral radii, the discrete
Lyapunov and sector matrices at random alpha, iteration of the saturated map, the scalar
closed form, the issue's reference numbers)."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest
import scipy.linalg
from conftest import PROBLEMS
from simplex import sample_alphas
from typer.testing import CliRunner

import lmisafe
from lmisafe.cli.app import app

runner = CliRunner()


def zoh(A: np.ndarray, B: np.ndarray, T: float) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order hold by the augmented exponential (written here, independently of
    lmisafe's converter)."""
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n], M[:n, n:] = A * T, B * T
    E = scipy.linalg.expm(M)
    return E[:n, :n], E[:n, n:]


def zoh_problem(name: str, T: float, **design: object) -> dict:
    """A bundled continuous problem, each vertex ZOH'd, as a discrete problem dict."""
    import yaml

    d = yaml.safe_load((PROBLEMS / name).read_text())
    for v in d["system"]["vertices"]:
        Ad, Bd = zoh(np.array(v["A"], float), np.array(v["B"], float), T)
        v["A"], v["B"] = Ad.tolist(), Bd.tolist()
    d["time"] = {"kind": "discrete", "step": T}
    d["design"] = {"method": "dt-theorem4", "objective": "max-h", **design}
    d.pop("solver", None)
    return d


def decrease_form(
    Acl: np.ndarray, B: np.ndarray, P: np.ndarray, P_next: np.ndarray, G: np.ndarray, T: np.ndarray
) -> np.ndarray:
    """The symmetric matrix of V_next(x+) - V(x) - 2 psi'T(psi + G x) as a quadratic form in
    (x, psi), x+ = Acl x + B psi, V(x) = x'P x, V_next(x) = x'P_next x (computed here from
    its definition, independently of lmisafe's conditions)."""
    n = P.shape[0]
    M = np.hstack([Acl, B])
    Q = M.T @ P_next @ M
    Q[:n, :n] -= P
    Q[n:, n:] -= 2 * T
    Q[n:, :n] -= T @ G
    Q[:n, n:] -= G.T @ T
    return (Q + Q.T) / 2


def design(d: dict) -> dict:
    res = lmisafe.design(lmisafe.problem_from_dict(d))
    assert res.status == "feasible", res.message
    assert res.certificate is not None
    return res.certificate


@pytest.fixture(scope="module")
def ex2_cert() -> dict:
    return design(zoh_problem("example2.yaml", 0.05))


# --------------------------------------------------------------------------- the model


def test_time_defaults_to_continuous_and_is_not_written() -> None:
    p = lmisafe.load_problem(PROBLEMS / "example1.yaml")
    assert p.time.kind == "continuous" and not p.discrete
    assert "time" not in p.to_dict()  # continuous files and certificates are unchanged


def test_discrete_problem_round_trips_and_defaults_to_a_discrete_method() -> None:
    p = lmisafe.load_problem(PROBLEMS / "example1-dt.yaml", overrides=["design.method=auto"])
    assert p.discrete and p.time.step == 0.1
    assert p.method == "dt-theorem4"
    assert p.to_dict()["time"] == {"kind": "discrete", "step": 0.1}
    q = lmisafe.problem_from_dict(p.to_dict())
    assert q.time == p.time


@pytest.mark.parametrize(
    ("sets", "field", "found"),
    [
        (["time.kind=discret"], "time.kind", "discret"),
        (["time.step=-1"], "time.step", "-1"),
        (["time.step=0"], "time.step", "0"),
        (["time.kind=continuous"], "time.step", "0.1"),  # a step without a discrete model
        (["time.rate=3"], "time.rate", "rate"),
        (["design.method=theorem4"], "design.method", "theorem4"),
    ],
)
def test_bad_time_section_is_exit_2_naming_the_field(sets, field, found) -> None:
    args = ["design", str(PROBLEMS / "example1-dt.yaml")]
    for s in sets:
        args += ["--set", s]
    r = runner.invoke(app, args)
    assert r.exit_code == 2, r.output
    assert field in r.output and found in r.output
    assert "Traceback" not in r.output


def test_discrete_method_on_a_continuous_problem_is_exit_2() -> None:
    r = runner.invoke(
        app, ["design", str(PROBLEMS / "example1.yaml"), "--set", "design.method=dt-theorem4"]
    )
    assert r.exit_code == 2
    assert "design.method" in r.output and "time.kind continuous" in r.output


def test_every_discrete_method_is_refused_on_continuous_problems_and_back() -> None:
    from lmisafe.methods import CONTINUOUS, DISCRETE, SAMPLED, all_methods

    cont = lmisafe.load_problem(PROBLEMS / "example1.yaml")
    disc = lmisafe.load_problem(PROBLEMS / "example1-dt.yaml")
    kinds = {m.time for m in all_methods()}
    assert kinds == {CONTINUOUS, DISCRETE, SAMPLED}
    for m in all_methods():
        wrong = cont if m.time != CONTINUOUS else disc
        assert not m.fits(wrong)
        with pytest.raises(lmisafe.InputError, match=r"time\.kind"):
            m.validate(wrong)


# --------------------------------------------------------------------------- dt-theorem4


def test_example1_dt_certificate_verifies_float_and_exact(tmp_path) -> None:
    out = tmp_path / "c.json"
    r = runner.invoke(app, ["design", str(PROBLEMS / "example1-dt.yaml"), "--out", str(out)])
    assert r.exit_code == 0, r.output
    for extra in ([], ["--exact"]):
        r = runner.invoke(app, ["verify", str(out), *extra])
        assert r.exit_code == 0, r.output
    cert = json.loads(out.read_text())
    assert cert["problem"]["time"] == {"kind": "discrete", "step": 0.1}
    import jsonschema

    from lmisafe.checking.schema import certificate_schema

    jsonschema.validate(cert, certificate_schema())


def _arrays(cert: dict) -> tuple[list, list, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    pr = cert["problem"]["system"]["vertices"]
    As = [np.array(v["A"], float) for v in pr]
    Bs = [np.array(v["B"], float) for v in pr]
    K = np.array(cert["controller"]["K"], float)
    P = np.array(cert["barrier"]["P"], float) / cert["barrier"]["p"]
    G = np.array(cert["multipliers"]["G"], float)
    T = np.array(cert["multipliers"]["T"], float)
    return As, Bs, K, P, G, T


def test_independent_checks_at_vertices_and_random_alpha(ex2_cert) -> None:
    """At the vertices and 200 random alpha: the spectral radius of A + B K is < 1, the
    discrete Lyapunov difference A_cl'P A_cl - P is negative definite, and the quadratic form
    V(x+) - V(x) - 2 psi'T(psi + G x) in (x, psi) is negative definite (eigenvalues)."""
    As, Bs, K, P, G, T = _arrays(ex2_cert)
    nu = K.shape[0]
    alphas = sample_alphas(len(As), np.random.default_rng(7), random=200)
    for a in alphas:
        A = sum(w * Ai for w, Ai in zip(a, As, strict=True))
        B = sum(w * Bi for w, Bi in zip(a, Bs, strict=True))
        Acl = A + B @ K
        assert max(abs(np.linalg.eigvals(Acl))) < 1 - 1e-9
        assert np.linalg.eigvalsh(Acl.T @ P @ Acl - P).max() < -1e-9
        # x+ = Acl x + B psi: V(x+) - V(x) - 2 psi'T psi - 2 psi'T G x
        assert np.linalg.eigvalsh(decrease_form(Acl, B, P, P, G, T)).max() < -1e-9
    # B ⊆ D_u(G): max over E(P, 1) of |(K - G)_j x| <= mu_0
    W = np.linalg.inv(P)
    for j in range(nu):
        c = (K - G)[j]
        assert np.sqrt(c @ W @ c) <= 0.5 * (1 + 1e-9)


def test_saturated_iteration_from_the_boundary_of_I_stays_in_B(ex2_cert) -> None:
    """2,000 steps of x+ = A(alpha) x + B(alpha) sat(Kx) from 16 points of the boundary of I,
    at every vertex, 20 random constant alpha and a random switching alpha(k): x'Px never
    exceeds p (up to rounding) and the trajectory stays in S."""
    As, Bs, K, P, _G, _T = _arrays(ex2_cert)
    h = ex2_cert["problem"]["initial"]["h"]
    th = np.linspace(0, 2 * np.pi, 16, endpoint=False)
    X0 = np.sqrt(h) * np.vstack([np.cos(th), np.sin(th)])  # H = I
    rng = np.random.default_rng(11)
    consts = list(np.eye(len(As))) + list(rng.dirichlet(np.ones(len(As)), size=20))
    switching = list(rng.dirichlet(np.ones(len(As)), size=2000))
    schedules = [[a] for a in consts] + [switching]
    worst = 0.0
    for sched in schedules:
        X = X0.copy()
        for k in range(2000):
            a = sched[k % len(sched)]
            A = sum(w * Ai for w, Ai in zip(a, As, strict=True))
            B = sum(w * Bi for w, Bi in zip(a, Bs, strict=True))
            X = A @ X + B @ np.clip(K @ X, -0.5, 0.5)
            worst = max(worst, float(np.einsum("ij,ik,kj->j", X, P, X).max()))
    assert worst <= 1 + 1e-9
    assert worst > 0  # the iteration ran


def test_a_wrong_gain_is_rejected(ex2_cert, tmp_path) -> None:
    bad = copy.deepcopy(ex2_cert)
    bad["controller"]["K"] = (2.0 * np.array(bad["controller"]["K"])).tolist()
    from lmisafe.checking.certificate import Certificate

    f = tmp_path / "bad.json"
    Certificate.of(bad).write(f)
    for extra in ([], ["--exact"]):
        r = runner.invoke(app, ["verify", str(f), *extra])
        assert r.exit_code == 1, r.output
        assert "dt-26" in r.output


def test_example2_zoh_common_w_reference(ex2_cert) -> None:
    """Issue 18: Example 2, ZOH per vertex, T = 0.05, common W, max-h -> 0.4956."""
    assert ex2_cert["problem"]["initial"]["h"] == pytest.approx(0.4956, abs=1e-3)
    assert lmisafe.verify_certificate(ex2_cert, exact=True).valid


def test_example1_reference_at_small_step() -> None:
    """Issue 18: Example 1 at T = 0.01 -> 0.69261 (from above the continuous 0.6926).  The
    decrease in (dt-26) is O(T), so the margin of the strict LMIs costs O(margin / T): the
    default 1e-6 gives 0.69246 (within 1e-3), margin 1e-8 the reference to 1e-5."""
    cert = design(zoh_problem("example1.yaml", 0.01))
    assert cert["problem"]["initial"]["h"] == pytest.approx(0.69261, abs=1e-3)
    fine = design(zoh_problem("example1.yaml", 0.01, margin=1e-8))
    assert fine["problem"]["initial"]["h"] == pytest.approx(0.69261, abs=1e-5)
    assert fine["problem"]["initial"]["h"] > 0.6926  # above the continuous boundary
    for c in (cert, fine):
        assert lmisafe.verify_certificate(c, exact=True).valid


@pytest.mark.parametrize("a", [1.2, 1.5, -2.0])
def test_scalar_closed_form(a: float) -> None:
    """x+ = a x + b sat(u), |u| <= 1, |a| > 1: the null-controllable region is
    |x| < b/(|a| - 1).  The co-design's largest |x0| = sqrt(h) approaches it from below: the
    bound is an open set (at |x| = b/(|a| - 1) saturated control only holds x fixed), and
    the gap left is the margin 1e-6 of the strict LMIs (relative gap < 1e-4)."""
    b = 0.7
    d = {
        "system": {"vertices": [{"A": [[a]], "B": [[b]]}]},
        "time": {"kind": "discrete"},
        "saturation": {"u_max": [1.0]},
        "initial": {"H": [[1.0]], "h": 1.0},
        "safe": {"S": [[1.0]], "s": 1e4},
        "design": {"objective": "max-h"},
    }
    cert = design(d)
    r = np.sqrt(cert["problem"]["initial"]["h"])
    bound = b / (abs(a) - 1)
    assert r < bound
    assert (bound - r) / bound < 1e-4
    assert lmisafe.verify_certificate(cert, exact=True).valid


def _dt_max_h(T: float, margin: float) -> float:
    d = zoh_problem("example1.yaml", T, formulation="exact", margin=margin)
    res = lmisafe.design(lmisafe.problem_from_dict(d))
    assert res.feasible and res.certificate is not None, res.message
    assert lmisafe.verify_certificate(res.certificate).valid
    return float(res.problem.h)


def test_the_margin_scales_with_the_step_so_max_h_converges_to_continuous_time():
    """Issue 26: the decrease LMIs of a ZOH at step T are O(T) of the continuous ones, so a
    margin that ignores T meant 100x more at T = 0.01: Example 1 gave max-h 0.692461 with
    the default margin and 0.69261 with 1e-8.  With the margin times the program's own
    step scale (Formulation.decrease_margin) the two agree to 2e-5 at T = 0.01 and the
    answer tends to the continuous one, 0.692599."""
    cont = lmisafe.design(
        lmisafe.load_problem(
            PROBLEMS / "example1.yaml", ["design.formulation=exact", "design.objective=max-h"]
        )
    )
    h_c = float(cont.problem.h)
    assert h_c == pytest.approx(0.692599, rel=1e-5)
    h6, h8 = _dt_max_h(0.01, 1e-6), _dt_max_h(0.01, 1e-8)
    assert h6 == pytest.approx(h8, rel=2e-5)
    assert h6 == pytest.approx(h_c, rel=2e-5)  # was 0.692461: 2.0e-4 low
    assert _dt_max_h(0.001, 1e-6) == pytest.approx(h_c, rel=1e-5)
