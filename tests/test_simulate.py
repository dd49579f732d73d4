"""lmisafe.studies.simulate and `lmisafe simulate`: the falsification tool on valid and broken
certificates, against closed forms and an independent integration of the kinked field."""

from __future__ import annotations

import copy
import json
import math

import numpy as np
import pytest
from typer.testing import CliRunner

from lmisafe.checking.certificate import atomic_write_text, certificate_to_json
from lmisafe.cli.app import app
from lmisafe.studies.simulate import SAFE_TOL, initial_points, simulate
from lmisafe.studies.trajectories import closed_loop_from_certificate, integrate

runner = CliRunner()


def write(tmp_path, cert, name="c.json"):
    f = tmp_path / name
    atomic_write_text(f, certificate_to_json(cert))
    return f


def theorem3_dict(cert: dict) -> dict:
    """A hand-built certificate with Theorem 3's keys (barrier.P_vertices, barrier.V, no G)."""
    c = copy.deepcopy(cert)
    c["method"] = "theorem3"
    c["problem"]["design"]["method"] = "theorem3"
    c["problem"]["controller"] = {"K": c["controller"]["K"]}
    P = np.asarray(c["barrier"]["P"])
    N = len(c["problem"]["system"]["vertices"])
    c["barrier"] = {
        "P_vertices": [(P * (1.0 + 0.05 * i)).tolist() for i in range(N)],
        "V": (P * (1.0 + 0.05 * N)).tolist(),
        "p": c["barrier"]["p"],
    }
    del c["multipliers"]["G"]
    return c


@pytest.mark.parametrize("name", ["example1_cert", "example2_cert"])
def test_valid_certificates_are_not_falsified(name, request):
    loop = closed_loop_from_certificate(request.getfixturevalue(name))
    rep = simulate(loop, samples=3, t_final=6.0, seed=1)
    N = loop.problem.N
    # ∂B and ∂I, vertices + random, and the worst-case starts: |K_j x|, |x_k| and x'Sx on ∂B,
    # x'Sx on ∂I, both signs (issue 31)
    worst = 2 * (loop.problem.n_u + loop.problem.n_x + 1) + 2
    assert len(rep.runs) == (2 * 3 + worst) * (N if N == 1 else 2 * N)
    assert rep.safe and rep.return_code == 0 and not rep.violations
    assert rep.max_safe_level < 1.0
    # The barrier: starts at level 1 on ∂B and never exceeds it (up to integration tolerance).
    assert rep.max_barrier_level <= 1.0 + SAFE_TOL
    for r in rep.runs:
        if r.start.startswith("B"):
            assert r.max_barrier_level == pytest.approx(1.0, abs=1e-9)
        assert r.final_distance < np.linalg.norm(r.x0)  # heading to the origin
        assert 0.0 <= r.saturation_fraction <= 1.0


def test_zero_gain_example1_leaves_safe_set(tmp_path, example1_cert):
    c = copy.deepcopy(example1_cert)
    c["controller"]["K"] = [[0.0, 0.0], [0.0, 0.0]]  # open loop: a saddle, unstable
    rep = simulate(closed_loop_from_certificate(c), samples=3, t_final=5.0)
    assert rep.return_code == 1 and rep.violations
    w = rep.worst
    assert w.max_safe_level > 1.0 and w.exit_time is not None and w.exit_time > 0
    f = write(tmp_path, c)
    r = runner.invoke(app, ["simulate", str(f), "--samples", "3", "--t-final", "5", "-q"])
    assert r.exit_code == 1
    assert "left S" in r.output and "x0 = [" in r.output


def test_cli_json_and_out(tmp_path, example2_cert):
    f = write(tmp_path, example2_cert)
    out = tmp_path / "sim.json"
    args = ["simulate", str(f), "--samples", "2", "--t-final", "4", "--alpha", "vertices"]
    r = runner.invoke(app, [*args, "--json", "--out", str(out)])
    assert r.exit_code == 0, (r.stdout[-500:], r.stderr, r.exception)
    d = json.loads(r.stdout)
    assert (
        d["safe"] is True and d["max_safe_level"] < 1 and d["runs"] == 8 * (2 * 2 + 10)
    )  # + the worst-case starts
    assert {"max_barrier_level", "max_final_distance", "saturation_fraction", "worst"} <= set(d)
    assert json.loads(out.read_text()) == d
    r = runner.invoke(app, args)
    assert r.exit_code == 0 and "no trajectory left S" in r.output


def test_seeded_run_is_reproducible(example2_cert):
    loop = closed_loop_from_certificate(example2_cert)
    a = simulate(loop, samples=2, alpha="random", t_final=3.0, seed=7).to_dict()
    b = simulate(loop, samples=2, alpha="random", t_final=3.0, seed=7).to_dict()
    c = simulate(loop, samples=2, alpha="random", t_final=3.0, seed=8).to_dict()
    assert a == b
    assert a["per_run"][0]["x0"] != c["per_run"][0]["x0"]
    assert a["per_run"][0]["alpha"] != c["per_run"][0]["alpha"]
    assert math.isclose(sum(a["per_run"][0]["alpha"]), 1.0) and min(a["per_run"][0]["alpha"]) >= 0


def test_saturated_scalar_against_closed_form():
    # x' = x/2 + sat(-2x), mu0 = 1/2, x0 = 0.8: saturated (u = -1/2) until x = 1/4 at
    # t1 = 2 ln(3.75), x = 1 - 0.2 e^(t/2); then linear x' = -1.5 x.
    A, B, K = np.array([[0.5]]), np.array([[1.0]]), np.array([[-2.0]])
    tr = integrate(A, B, K, np.array([0.5]), np.array([0.8]), 5.0, np.eye(1))
    t1 = 2 * math.log(3.75)
    assert tr.saturated_time == pytest.approx(t1, rel=1e-9)
    assert tr.segments == 2 and tr.tangent_steps == 0
    exact = np.where(tr.t <= t1, 1 - 0.2 * np.exp(tr.t / 2), 0.25 * np.exp(-1.5 * (tr.t - t1)))
    assert np.max(np.abs(tr.x[:, 0] - exact)) < 1e-9


def test_linear_case_against_expm():
    from scipy.linalg import expm

    A = np.array([[0.0, 1.0], [-2.0, -0.3]])
    B = np.array([[0.0], [1.0]])
    K = np.array([[-1.0, -1.0]])
    x0 = np.array([0.3, -0.2])
    tr = integrate(A, B, K, None, x0, 4.0, np.eye(2))
    assert tr.segments == 1 and tr.saturated_time == 0.0
    assert np.allclose(tr.x[-1], expm(4.0 * (A + B @ K)) @ x0, atol=1e-9)


def test_modes_agree_with_true_field(example1_cert):
    """The mode-by-mode integration against a plain integration of the kinked field with a
    small max_step (an independent, slower method)."""
    from scipy.integrate import solve_ivp

    loop = closed_loop_from_certificate(example1_cert)
    A, B = loop.system(np.ones(1))
    mu = loop.problem.u_max
    x0 = np.array([-0.75, 0.35])  # starts saturated
    tr = integrate(A, B, loop.K, mu, x0, 3.0, np.eye(2))
    assert tr.saturated_time > 0 and tr.segments >= 2
    ref = solve_ivp(
        lambda _t, x: A @ x + B @ np.clip(loop.K @ x, -mu, mu),
        (0, 3.0),
        x0,
        rtol=1e-11,
        atol=1e-13,
        max_step=1e-3,
    )
    assert np.allclose(tr.x[-1], ref.y[:, -1], atol=1e-7)


def test_theorem3_keys(example2_cert):
    c = theorem3_dict(example2_cert)
    loop = closed_loop_from_certificate(c)
    assert loop.P is None and loop.P_vertices is not None and loop.V is not None
    a = np.full(8, 1 / 8)
    assert np.allclose(loop.barrier_matrix(a), sum(a[i] * loop.P_vertices[i] for i in range(8)))
    # initial points on ∂B(α) lie on x'P(α)x = p
    for start, x in initial_points(loop, a, 3, seed=0):
        M, m = (
            (loop.barrier_matrix(a), loop.p)
            if start.startswith("B")
            else (loop.problem.H, loop.problem.h)
        )
        assert x @ M @ x == pytest.approx(m, rel=1e-12)
    rep = simulate(loop, samples=1, alpha="vertices", t_final=2.0)
    assert rep.method == "theorem3" and len(rep.runs) == 8 * (2 + 10)  # + 10 worst-case starts


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--samples", "0"], "--samples"),
        (["--t-final", "-1"], "--t-final"),
        (["--alpha", "edges"], "--alpha"),
    ],
)
def test_bad_options_exit_2(tmp_path, example1_cert, args, needle):
    f = write(tmp_path, example1_cert)
    r = runner.invoke(app, ["simulate", str(f), *args])
    assert r.exit_code == 2 and needle in r.output


def test_bad_certificates_exit_2(tmp_path, example1_cert):
    r = runner.invoke(app, ["simulate", str(tmp_path / "missing.json")])
    assert r.exit_code == 2 and "not found" in r.output
    c = copy.deepcopy(example1_cert)
    c["barrier"]["P"] = [[1.0, 0.0], [0.0, -1.0]]
    r = runner.invoke(app, ["simulate", str(write(tmp_path, c))])
    assert r.exit_code == 2 and "barrier.P" in r.output and "positive definite" in r.output
    c = copy.deepcopy(example1_cert)
    del c["barrier"]["P"]
    r = runner.invoke(app, ["simulate", str(write(tmp_path, c))])
    assert r.exit_code == 2 and "P_vertices" in r.output


def test_switching_both_signs_against_closed_form():
    # x' = [[0, 1], [-1, 0]] x (B = 0: the input does not act), u = x1, mu0 = 1, x0 = (0, r):
    # x1 = r sin t is saturated (|x1| > 1) for 2 (pi - 2 asin(1/r)) over one period: 4 switches.
    r = 1.5
    A, B, K = np.array([[0.0, 1.0], [-1.0, 0.0]]), np.zeros((2, 1)), np.array([[1.0, 0.0]])
    tr = integrate(A, B, K, np.array([1.0]), np.array([0.0, r]), 2 * math.pi, np.eye(2) / 4)
    assert tr.segments == 5 and tr.tangent_steps == 0
    assert tr.saturated_time == pytest.approx(2 * (math.pi - 2 * math.asin(1 / r)), rel=1e-9)
    assert np.allclose(tr.x[-1], [0.0, r], atol=1e-8)


def test_graze_inside_one_step_is_found_on_the_grid():
    """A double crossing between two step ends (no sign change there) is located on the dense
    grid and bisected to the true crossing time."""
    from lmisafe.studies.trajectories import _first_excursion

    def dense(t):
        return np.array([1.2 * np.sin(t), np.cos(t)])

    tt = np.linspace(0.0, math.pi, 9)  # both ends below the surface x1 = 1
    X = np.array([dense(t) for t in tt])
    K, mu = np.array([[1.0, 0.0]]), np.array([1.0])
    t_hit, (j, entered) = _first_excursion(dense, tt, X, K, mu, np.array([0]))
    assert (j, entered) == (0, 1)
    assert t_hit == pytest.approx(math.asin(1 / 1.2), abs=1e-10)
    assert _first_excursion(dense, tt, X, K, np.array([1.3]), np.array([0])) is None
