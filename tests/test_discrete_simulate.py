"""Simulation and plotting of discrete-time certificates (issue 18): the saturated map is
iterated from the boundaries of B and I, at vertices and random alpha, and under the
switching-alpha attacks for a method that claims time-varying alpha."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest
from test_discrete import design, zoh_problem
from typer.testing import CliRunner

from lmisafe.checking.certificate import Certificate
from lmisafe.cli.app import app
from lmisafe.studies.simulate import simulate
from lmisafe.studies.trajectories import closed_loop_from_certificate, iterate

runner = CliRunner()


@pytest.fixture(scope="module")
def ex2_file(tmp_path_factory) -> str:
    cert = design(zoh_problem("example2.yaml", 0.05))
    f = tmp_path_factory.mktemp("dt") / "ex2-dt.json"
    Certificate.of(cert).write(f)
    return str(f)


def test_iterate_is_the_saturated_map() -> None:
    """Two steps by hand: x1 = A x0 + B sat(K x0)."""
    A, B, K = np.array([[1.1, 0.2], [0.0, 0.9]]), np.array([[0.0], [1.0]]), np.array([[-2.0, -1.0]])
    x0 = np.array([1.0, 1.0])
    tr = iterate([(A, B)], K, np.array([0.5]), x0, 2, np.eye(2))
    x1 = A @ x0 + B @ np.array([-0.5])  # K x0 = -3 saturates at -0.5
    u1 = float(np.clip(K @ x1, -0.5, 0.5)[0])
    x2 = A @ x1 + B @ np.array([u1])
    np.testing.assert_array_equal(tr.x, np.vstack([x0, x1, x2]))
    assert tr.saturated_time == 1.0 + (abs(float((K @ x1)[0])) > 0.5)
    assert tr.exit_time == 0.0  # x0'x0 = 2 > 1 already


def test_valid_certificate_simulates_safe_with_switching_attacks(ex2_file) -> None:
    r = runner.invoke(app, ["simulate", ex2_file, "--samples", "2", "--steps", "400", "--json"])
    assert r.exit_code == 0, r.output
    d = json.loads(r.output)
    assert d["safe"] and d["time"] == "discrete" and d["steps"] == 400
    labels = {run["label"] for run in d["per_run"]}
    assert {"switching random", "switching greedy", "vertex 8"} <= labels
    assert d["max_barrier_level"] <= 1 + 1e-9
    assert d["max_safe_level"] <= 1


def test_the_greedy_switching_attack_has_teeth(ex2_file, tmp_path) -> None:
    """Two vertices whose convex combinations are all Schur stable (spectral radius at most
    0.96) but whose alternation is not (radius 1.036): a (false) certificate claiming
    time-varying alpha passes every constant-alpha run and is falsified by the switching
    attack."""
    c = json.loads(Path(ex2_file).read_text())
    lam = 0.64
    A1, A2 = lam * np.array([[1.0, 1.0], [0.0, 1.0]]), lam * np.array([[1.0, 0.0], [1.0, 1.0]])
    for a in np.linspace(0, 1, 21):
        assert max(abs(np.linalg.eigvals(a * A1 + (1 - a) * A2))) < 0.961
    assert max(abs(np.linalg.eigvals(A1 @ A2))) ** 0.5 > 1.03
    fake = copy.deepcopy(c)
    fake["problem"]["system"]["vertices"] = [
        {"A": A1.tolist(), "B": [[0.0], [0.0]]},
        {"A": A2.tolist(), "B": [[0.0], [0.0]]},
    ]
    fake["problem"]["safe"]["s"] = 1e4
    fake["controller"]["K"] = [[0.0, 0.0]]
    fake["barrier"]["P"] = [[1.0, 0.0], [0.0, 1.0]]
    fake.pop("variables", None)
    rep = simulate(closed_loop_from_certificate(Certificate(fake, "fake")), samples=2, steps=300)
    assert not rep.safe
    assert {r.label for r in rep.violations} == {"switching greedy"}
    f = tmp_path / "fake.json"
    Certificate.of(fake).write(f)
    r = runner.invoke(app, ["simulate", str(f), "--samples", "2", "--steps", "300"])
    assert r.exit_code == 1
    assert "switching greedy" in r.output


def test_bad_steps_is_exit_2(ex2_file) -> None:
    r = runner.invoke(app, ["simulate", ex2_file, "--steps", "0"])
    assert r.exit_code == 2
    assert "--steps" in r.output


def test_plot_of_a_discrete_certificate(ex2_file, tmp_path) -> None:
    out = tmp_path / "dt.png"
    r = runner.invoke(app, ["plot", ex2_file, "--out", str(out), "--trajectories", "3"])
    assert r.exit_code == 0, r.output
    raw = out.read_bytes()
    assert raw[:8] == b"\x89PNG\r\n\x1a\n" and len(raw) > 20_000
