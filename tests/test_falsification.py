"""Issue 31, section 2: falsification that looks where saturation acts -- starts evenly
spread in each set's own coordinates, plus the worst-case starts."""

from __future__ import annotations

import numpy as np
import pytest

import lmisafe
from lmisafe.model.hull_sets import hull_critical_points, hull_gauge
from lmisafe.model.sets import (
    boundary_points,
    containment_ratio,
    critical_points,
    farthest_point,
    max_linear,
)
from lmisafe.studies.simulate import initial_points, simulate
from lmisafe.studies.trajectories import closed_loop_from_certificate


def _loop(name: str):
    res = lmisafe.design(lmisafe.load_problem(f"problems/{name}.yaml"))
    assert res.feasible and res.certificate is not None
    return closed_loop_from_certificate(res.certificate)


@pytest.fixture(scope="module")
def pitch():
    return _loop("aircraft-pitch")


@pytest.fixture(scope="module")
def motor():
    return _loop("dc-motor")


def test_boundary_points_are_even_in_the_sets_own_coordinates() -> None:
    P = np.diag([1.0, 1e4])  # thin: semi-axes 1 and 0.01
    x = boundary_points(P, 2.0, 4000, np.random.default_rng(0))
    assert np.allclose(np.einsum("ij,jk,ik->i", x, P, x), 2.0)
    # in the ellipsoid's coordinates u = L'x / sqrt(p) the points are uniform on the circle:
    # |u_2| > 1/2 for 2/3 of them (uniform raw directions would give about 1 %)
    u2 = x[:, 1] * 100 / np.sqrt(2.0)
    assert np.mean(np.abs(u2) > 0.5) == pytest.approx(2 / 3, abs=0.03)


def test_critical_points_attain_the_maxima() -> None:
    rng = np.random.default_rng(3)
    A = rng.standard_normal((3, 3))
    P, p = A @ A.T + np.eye(3), 0.7
    c = rng.standard_normal((2, 3))
    S = np.diag([1.0, 2.0, 3.0])
    pts = dict(critical_points(P, p, c, S))
    for k in range(2):
        x = pts[str(k)]
        assert x @ P @ x == pytest.approx(p)
        assert abs(c[k] @ x) == pytest.approx(max_linear(c[k], P, p))
    x = farthest_point(S, P, p)
    assert x @ S @ x == pytest.approx(containment_ratio(P, p, S, 1.0))


def test_hull_critical_points_are_the_best_pieces() -> None:
    Ws = [np.diag([4.0, 0.25]), np.diag([0.25, 4.0])]
    c = np.array([[1.0, 1.0]])
    pts = hull_critical_points(Ws, c, np.eye(2))
    sup = max(np.sqrt(c[0] @ W @ c[0]) for W in Ws)
    for label, x in pts:
        assert abs(hull_gauge(x, Ws)[0] - 1) < 1e-8  # on the hull's boundary
        if label == "0":
            assert abs(c[0] @ x) == pytest.approx(sup)
        else:
            assert x @ x == pytest.approx(4.0)  # the farthest point of the hull: radius 2


def test_pitch_axis_saturates_at_every_vertex(pitch) -> None:
    """The issue's target: at least one saturated run per vertex (it had none in 320)."""
    rep = simulate(pitch, samples=2, alpha="vertices", t_final=5.0, seed=0)
    assert rep.safe
    for i in range(pitch.problem.N):
        runs = [r for r in rep.runs if r.label == f"vertex {i + 1}"]
        assert any(r.saturation_fraction > 0 for r in runs), f"vertex {i + 1}"
    worst = [r for r in rep.runs if r.start == "B (max |delta|)"]
    x = np.asarray(worst[0].x0)
    u = abs(float((pitch.K @ x)[0]))
    assert u == pytest.approx(max_linear(pitch.K, pitch.barrier_matrix(np.eye(8)[0]), pitch.p))
    assert u > pitch.problem.u_max[0]  # it starts saturated


def test_dc_motor_starts_reach_the_speed_bound_of_B(motor) -> None:
    """The issue's target: the starts reach |omega| >= 0.9 x its maximum over B."""
    a = motor.vertex_alpha(0)
    P = motor.barrier_matrix(a)
    omega_max = max_linear(np.array([0.0, 1.0, 0.0]), P, motor.p)
    starts = initial_points(motor, a, 10, seed=0)
    assert max(abs(x[1]) for _, x in starts) >= 0.9 * omega_max
