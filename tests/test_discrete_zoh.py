"""``lmisafe discretize`` (issue 18): the zero-order hold per vertex, the measured gap between
the ZOH of the polytope and the hull of the ZOH'd vertices, the lattice refinement, and the
command's file handling."""

from __future__ import annotations

import json

import numpy as np
import pytest
import scipy.linalg
import yaml
from conftest import PROBLEMS
from scipy.optimize import minimize
from typer.testing import CliRunner

import lmisafe
from lmisafe.cli.app import app
from lmisafe.model.discretize import _hull_distance, discretize, simplex_lattice, zoh

runner = CliRunner()


def test_zoh_matches_the_closed_form_for_invertible_A() -> None:
    """A_d = e^{AT}, B_d = A^-1 (e^{AT} - I) B (A invertible)."""
    A = np.array([[0.8, 0.7], [-0.4, -0.6]])
    B = np.array([[1.0, 0.5], [1.0, -1.0]])
    Ad, Bd = zoh(A, B, 0.2)
    E = scipy.linalg.expm(0.2 * A)
    np.testing.assert_allclose(Ad, E, rtol=1e-13, atol=1e-14)
    np.testing.assert_allclose(Bd, np.linalg.solve(A, (E - np.eye(2)) @ B), rtol=1e-12)


def test_simplex_lattice() -> None:
    pts = simplex_lattice(3, 2)
    assert len(pts) == 6
    np.testing.assert_array_equal(np.array(pts[:3]), np.eye(3))
    for a in pts:
        assert a.sum() == pytest.approx(1.0) and np.all(a >= 0)
        np.testing.assert_allclose(a * 2, np.round(a * 2))


def test_hull_distance_against_a_second_solver() -> None:
    """The NNLS distance is attained by a hull point (an upper bound) and agrees with SLSQP
    on the simplex to 1e-7; a point of the hull has distance ~0."""
    rng = np.random.default_rng(4)
    V = rng.normal(size=(6, 5))
    inside = V @ rng.dirichlet(np.ones(5))
    assert _hull_distance(V, inside, 1e3) < 1e-9
    for _ in range(5):
        v = 2 * rng.normal(size=6)
        d = _hull_distance(V, v, 1e3)
        res = minimize(
            lambda lam, v=v: float(np.sum((V @ lam - v) ** 2)),
            np.full(5, 0.2),
            method="SLSQP",
            bounds=[(0, 1)] * 5,
            constraints=[{"type": "eq", "fun": lambda lam: lam.sum() - 1}],
            options={"ftol": 1e-14, "maxiter": 500},
        )
        ref = float(np.sqrt(res.fun))
        assert d >= ref - 1e-7
        assert d == pytest.approx(ref, abs=1e-7)


def test_gap_is_measured_and_the_refinement_shrinks_it() -> None:
    """Example 2 at T = 0.05: the ZOH at an edge midpoint is outside the hull of the ZOH'd
    vertices (independently: its distance, recomputed here, is the reported one); the
    order-2 lattice cuts the gap by about 4 (1/m^2)."""
    pr = lmisafe.load_problem(PROBLEMS / "example2.yaml")
    data, rep = discretize(pr, 0.05, samples=50)
    assert rep.vertices_out == 8 and rep.max_distance_vertices > 1e-6
    a = np.array(rep.worst_alpha_vertices)
    A = sum(w * Ai for w, Ai in zip(a, pr.A, strict=True))
    B = sum(w * Bi for w, Bi in zip(a, pr.B, strict=True))
    Ad, Bd = zoh(A, B, 0.05)
    V = np.column_stack(
        [np.concatenate([np.ravel(v["A"]), np.ravel(v["B"])]) for v in data["system"]["vertices"]]
    )
    d = _hull_distance(V, np.concatenate([Ad.ravel(), Bd.ravel()]), 1e3)
    assert d == pytest.approx(rep.max_distance_vertices, rel=1e-6)
    _, rep2 = discretize(pr, 0.05, refine=2, samples=50)
    assert rep2.vertices_out == 36
    assert rep2.max_distance_out < 0.4 * rep.max_distance_vertices
    # the gap is O(T^2): a step 4x smaller, a gap about 16x smaller
    _, rep3 = discretize(pr, 0.0125, samples=50)
    assert rep3.max_distance_vertices < rep.max_distance_vertices / 10


def test_one_vertex_has_no_gap() -> None:
    _, rep = discretize(lmisafe.load_problem(PROBLEMS / "example1.yaml"), 0.1)
    assert rep.max_distance_vertices == 0.0


def test_cli_writes_a_discrete_problem_that_designs(tmp_path) -> None:
    out = tmp_path / "ex1-dt.yaml"
    r = runner.invoke(
        app, ["discretize", str(PROBLEMS / "example1.yaml"), "--step", "0.01", "--out", str(out)]
    )
    assert r.exit_code == 0, r.output
    assert "not the ZOH of the polytope" in r.output
    p = lmisafe.load_problem(out, overrides=["design.objective=max-h"])
    assert p.discrete and p.time.step == 0.01 and p.method == "dt-theorem4"
    res = lmisafe.design(p)
    assert res.feasible
    assert res.certificate["problem"]["initial"]["h"] == pytest.approx(0.69261, abs=1e-3)


def test_cli_parametric_problem_is_discretized_as_its_vertex_polytope(tmp_path) -> None:
    out = tmp_path / "p.yaml"
    r = runner.invoke(
        app,
        [
            "discretize",
            str(PROBLEMS / "example2-parametric.yaml"),
            "--step",
            "0.05",
            "--out",
            str(out),
            "--json",
        ],
    )
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    assert d["parametric"] and d["vertices_out"] == 8
    data = yaml.safe_load(out.read_text())
    assert "parameters" not in data["system"] and len(data["system"]["vertices"]) == 8


@pytest.mark.parametrize(
    ("args", "field"),
    [
        (["--step", "0"], "--step"),
        (["--step", "-0.1"], "--step"),
        (["--step", "0.1", "--refine", "0"], "--refine"),
        (["--step", "0.1", "--refine", "9"], "--refine"),
        (["--step", "0.1", "--samples", "-1"], "--samples"),
        (["--step", "0.1", "--set", "time.kind=discrete"], "time.kind"),
    ],
)
def test_cli_bad_input_is_exit_2_and_writes_nothing(tmp_path, args, field) -> None:
    out = tmp_path / "o.yaml"
    r = runner.invoke(
        app, ["discretize", str(PROBLEMS / "example2.yaml"), *args, "--out", str(out)]
    )
    assert r.exit_code == 2, r.output
    assert field in r.output and "Traceback" not in r.output
    assert not out.exists()


def test_cli_bad_out_directory_is_exit_2(tmp_path) -> None:
    out = tmp_path / "missing" / "o.yaml"
    r = runner.invoke(
        app, ["discretize", str(PROBLEMS / "example1.yaml"), "--step", "0.1", "--out", str(out)]
    )
    assert r.exit_code == 2


def test_a_discretized_certificate_says_it_covers_the_sampling_instants_only(tmp_path):
    """Issue 26: the certificate of a discretized problem, its report and discretize's own
    output say it covers t = kT only (the continuous state can leave S between samples)."""
    import json

    from typer.testing import CliRunner

    from lmisafe.cli.app import app

    runner = CliRunner()
    out = tmp_path / "dt.yaml"
    r = runner.invoke(
        app, ["discretize", "problems/example1.yaml", "--step", "0.1", "--out", str(out)]
    )
    assert r.exit_code == 0, r.output
    assert "sampling instants t = kT only" in r.output
    r = runner.invoke(app, ["design", str(out), "--json"])
    assert r.exit_code == 0, r.output
    cert = json.loads(r.stdout)
    rep = lmisafe.verify_certificate(cert)
    assert rep.valid and "sampling instants t = kT, T = 0.1, only" in rep.certified
    assert "between them is not covered" in rep.certified
