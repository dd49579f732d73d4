"""Sampled-data certification (issue 26, point 6): ``time: {kind: sampled, step: T}``, the
cover of the sampled plant (:mod:`lmisafe.model.sampled`), ``sd-theorem4`` (samples and the
continuous time between them), verify, simulate with the input held, and the counterexample
of a certificate of the discretized problem, which covers the samples only.

The oscillator of the issue: A_i = [[0, 1], [-w_i^2, 0]], w^2 in [4, 6], B = [[0], [1]],
|u| <= 1, S = I, s = 1, T = 0.8.
"""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import scipy.linalg
import yaml
from scipy.integrate import solve_ivp
from typer.testing import CliRunner

import lmisafe
from lmisafe.checking.verify import verify_certificate
from lmisafe.cli.app import app
from lmisafe.linalg import to_bounded, to_fractions
from lmisafe.model.sampled import bernstein_taylor, default_rule, sampled_cover
from lmisafe.model.sets import boundary_points
from lmisafe.studies.trajectories import closed_loop_from_certificate, hold

runner = CliRunner()

T = 0.8
W2 = (4.0, 6.0)
OSCILLATOR: dict[str, Any] = {
    "name": "oscillator-sampled",
    "system": {
        "vertices": [{"A": [[0, 1], [-w, 0]], "B": [[0], [1]]} for w in W2],
    },
    "saturation": {"u_max": [1]},
    "initial": {"H": [[1, 0], [0, 1]], "h": 0.1},
    "safe": {"S": [[1, 0], [0, 1]], "s": 1},
    "design": {"objective": "max-h"},
    "time": {"kind": "sampled", "step": T},
}
#: The fast tests' cover: 16 sub-intervals between samples (the default rule's 64 certifies
#: h = 0.3095 in ~12 s, :func:`test_default_cover_design`; 16 gives h = 0.2522 in ~5 s).
FAST_GRID = 16
#: Tolerance on x'Sx/s of a simulated run (the exact flow on 200 points per period: the
#: level between two points differs from theirs by O((T/200)^2 ||A||^2) ~ 1e-3 relative at
#: most, and the certificate leaves a margin; runs start on the boundary of B).
SIM_TOL = 1e-6


def _A(a: float) -> np.ndarray:
    w = a * W2[0] + (1 - a) * W2[1]
    return np.array([[0.0, 1.0], [-w, 0.0]])


B0 = np.array([[0.0], [1.0]])


def _write(tmp: Path, doc: dict[str, Any], name: str = "p.yaml") -> Path:
    path = tmp / name
    path.write_text(yaml.safe_dump(doc))
    return path


@pytest.fixture(scope="module")
def designed(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, Any]]:
    """The oscillator designed with time.kind sampled (max-h): the certificate file."""
    tmp = tmp_path_factory.mktemp("sampled")
    out = tmp / "cert.json"
    doc = copy.deepcopy(OSCILLATOR)
    doc["time"]["grid"] = FAST_GRID
    r = runner.invoke(app, ["design", str(_write(tmp, doc)), "--out", str(out)])
    assert r.exit_code == 0, r.output
    return out, json.loads(out.read_text())


@pytest.mark.slow
def test_default_cover_design(tmp_path: Path) -> None:
    """The default rule (Taylor degree 28 at T, 64 sub-intervals): h = 0.3095, verified
    exactly; below the discretized problem's dt-theorem4 answer, which leaves S between
    samples (:func:`test_the_discretized_problem_certificate_leaves_S_between_samples`)."""
    out = tmp_path / "cert.json"
    r = runner.invoke(app, ["design", str(_write(tmp_path, OSCILLATOR)), "--out", str(out)])
    assert r.exit_code == 0, r.output
    cert = json.loads(out.read_text())
    assert cert["problem"]["time"] == {"kind": "sampled", "step": T, "degree": 28, "grid": 64}
    assert cert["problem"]["initial"]["h"] == pytest.approx(0.3095, abs=2e-3)
    r = runner.invoke(app, ["verify", "--exact", str(out)])
    assert r.exit_code == 0, r.output


# --------------------------------------------------------------------------- the cover


def _X(a: float, tau: float) -> np.ndarray:
    M = np.zeros((3, 3))
    M[:2, :2], M[:2, 2:] = _A(a), B0
    return scipy.linalg.expm(M * tau)[:2]


def _bernstein_eval(items: list[tuple[tuple[int, ...], np.ndarray]], a: float) -> np.ndarray:
    p = sum(items[0][0])
    return sum(math.comb(p, b[0]) * a ** b[0] * (1 - a) ** b[1] * C for b, C in items)


def test_bernstein_coefficients_interpolate_the_vertices_and_sum_to_the_taylor_polynomial() -> None:
    """C_(p e_i) is the Taylor polynomial at vertex i; the Bernstein sum at any alpha is the
    Taylor polynomial of exp(M(alpha) tau) (against scipy's expm, degree 30: < 1e-12)."""
    A = [_A(1.0), _A(0.0)]
    items = bernstein_taylor(A, [B0, B0], T, 30)
    assert len(items) == 31
    np.testing.assert_allclose(dict(items)[(30, 0)], _X(1.0, T), atol=1e-12)
    np.testing.assert_allclose(dict(items)[(0, 30)], _X(0.0, T), atol=1e-12)
    for a in (0.1, 0.37, 0.5, 0.9):
        np.testing.assert_allclose(_bernstein_eval(items, a), _X(a, T), atol=1e-12)


def test_the_cover_contains_the_sampled_plant_and_the_flow_between_samples() -> None:
    """For alpha and tau on a fine grid, X(tau, alpha) (scipy) is within the remainder of
    the cover at the samples and within between_radius of the chord of the Bernstein
    polynomials at the two grid points around tau; the radii are small (the rule)."""
    A = [_A(1.0), _A(0.0)]
    degree, grid = default_rule(A, [B0, B0], T)
    cov = sampled_cover(A, [B0, B0], T, degree, grid)
    items = {j: bernstein_taylor(A, [B0, B0], cov.taus[j], cov.degrees[j]) for j in range(grid + 1)}
    assert cov.sample_radius < 1e-9
    assert max(cov.between_radius) < 1e-2
    rng = np.random.default_rng(0)
    for a in rng.uniform(0, 1, 12):
        dist = np.linalg.norm(_bernstein_eval(items[grid], a) - _X(a, T), 2)
        assert dist <= cov.sample_radius
        for tau in rng.uniform(0, T, 6):
            g = min(int(tau / (T / grid)), grid - 1)
            lam = tau / (T / grid) - g
            chord = (1 - lam) * _bernstein_eval(items[g], a) + lam * _bernstein_eval(
                items[g + 1], a
            )
            err = np.linalg.norm(_X(a, tau) - chord, 2)
            assert err <= min(cov.between_radius[g], cov.between_radius[g + 1])


def test_the_cover_in_bounded_and_exact_arithmetic_agrees_with_float() -> None:
    A = [_A(1.0), _A(0.0)]
    cf = sampled_cover(A, [B0, B0], T, 12, 4)
    cb = sampled_cover(to_bounded(A), to_bounded([B0, B0]), to_bounded(T), 12, 4)
    ce = sampled_cover(to_fractions(A), to_fractions([B0, B0]), to_fractions(T), 12, 4)
    for j in range(5):
        for Cf, Cb, Ce in zip(cf.points[j], cb.points[j], ce.points[j], strict=True):
            np.testing.assert_allclose(np.vectorize(float)(Cb), Cf, rtol=1e-13, atol=1e-15)
            np.testing.assert_allclose(np.vectorize(float)(Ce), Cf, rtol=1e-13, atol=1e-15)
        assert float(ce.between_radius[j]) == pytest.approx(cf.between_radius[j], rel=1e-9)
        assert float(cb.between_radius[j]) == pytest.approx(cf.between_radius[j], rel=1e-9)


def test_a_degree_too_low_for_the_plant_is_refused() -> None:
    A = [_A(1.0), _A(0.0)]
    with pytest.raises(ValueError, match="too low"):
        sampled_cover(A, [B0, B0], T, 2, 4)


# --------------------------------------------------------------------------- design, verify


def test_design_gives_a_verified_certificate_that_says_what_it_covers(designed) -> None:
    path, cert = designed
    assert cert["method"] == "sd-theorem4"
    assert cert["problem"]["time"]["kind"] == "sampled"
    assert cert["problem"]["time"]["step"] == T
    h = cert["problem"]["initial"]["h"]
    # below the discretized problem's answer (which is unsafe between samples), not tiny
    assert 0.24 < h < 0.3555
    r = runner.invoke(app, ["verify", str(path)])
    assert r.exit_code == 0, r.output
    rep = verify_certificate(cert)
    assert rep.valid
    assert "between them" in rep.certified and "held" in rep.certified
    assert "constant over each hold period" in rep.certified
    names = [c.name for c in rep.results]
    assert any(n.startswith("(sd-26)") for n in names)
    assert sum(n.startswith("(sd-S)") for n in names) > 100  # 17 grid points x C_beta


@pytest.mark.parametrize(("u_max", "h_min"), [(4.0, 0.9), (0.05, 0.005)])
def test_other_units_agree_between_design_and_verify(
    tmp_path: Path, u_max: float, h_min: float
) -> None:
    """S = diag(1, 1/4) (balanced: T'(S/s)T = I) and u_max = 4 (D = I) or 0.05 (D =
    diag(u_max)): the design works in balanced coordinates and verify in the user's; the
    cover's power-of-two scales and the margin matrices diag(E^2, D^2, ...) make them the
    same condition, so max-h is certified in its first round (before: the first round failed
    the check and max-h fell to h = 0.002 at u_max = 1)."""
    doc = copy.deepcopy(OSCILLATOR)
    doc["safe"]["S"] = [[1, 0], [0, 0.25]]
    doc["saturation"]["u_max"] = [u_max]
    doc["time"]["grid"] = FAST_GRID
    out = tmp_path / "c.json"
    r = runner.invoke(app, ["design", str(_write(tmp_path, doc)), "--out", str(out)])
    assert r.exit_code == 0, r.output
    cert = json.loads(out.read_text())
    assert cert["max_h"]["rounds"][0]["status"] == "feasible"
    assert cert["problem"]["initial"]["h"] > h_min


def test_verify_exact_passes(designed) -> None:
    path, _ = designed
    r = runner.invoke(app, ["verify", "--exact", str(path)])
    assert r.exit_code == 0, r.output


def _tampered(cert: dict[str, Any], edit: Any) -> dict[str, Any]:
    c = copy.deepcopy(cert)
    edit(c)
    return c


@pytest.mark.parametrize(
    "what",
    [
        "gain",  # K moved: the samples' and between-sample LMIs fail
        "step",  # a longer hold period in the embedded problem: the recomputed cover moves
        "grid",  # a coarser grid: the recomputed chord radius is too large for the margins
        "degree",  # a degree too low for ||M|| T: no remainder bound (a failing condition)
        "barrier",  # barrier.P (what simulate reads) not the inverse of W
        "huge",  # a cover too large to build: refused at once, not computed
    ],
)
def test_a_tampered_certificate_is_rejected(designed, what: str) -> None:
    _, cert = designed

    def edit(c: dict[str, Any]) -> None:
        if what == "gain":
            c["controller"]["K"][0][0] *= 1.3
        elif what == "step":
            c["problem"]["time"]["step"] = 1.2
        elif what == "grid":
            c["problem"]["time"]["grid"] = 4
        elif what == "degree":
            c["problem"]["time"]["degree"] = 2
        elif what == "huge":
            c["problem"]["time"].update(degree=60, grid=1024)
        else:
            c["barrier"]["P"] = (0.5 * np.array(c["barrier"]["P"])).tolist()

    rep = verify_certificate(_tampered(cert, edit))
    assert not rep.valid
    assert rep.return_code == 1


def test_verify_needs_no_cover_numbers_from_the_file(designed) -> None:
    """The cover is not in the certificate: nothing but the embedded problem defines it."""
    _, cert = designed
    text = json.dumps({k: v for k, v in cert.items() if k != "gain_radius"})
    assert "C_beta" not in text and "radius" not in text
    assert cert["gain_radius"]["r"] == 0  # sd-theorem4's conditions are not affine in K
    assert set(cert["barrier"]) == {"W", "P", "p"}


def test_an_infeasible_level_is_proved_and_the_proof_verifies(tmp_path: Path) -> None:
    """h = 0.6 with the fast cover: no point satisfies the LMIs (a Farkas certificate of
    exactly the program, rebuilt by verify from the embedded problem)."""
    doc = copy.deepcopy(OSCILLATOR)
    doc["design"]["objective"] = "max-trace"
    doc["initial"]["h"] = 0.6
    doc["time"]["grid"] = FAST_GRID
    out = tmp_path / "inf.json"
    r = runner.invoke(app, ["design", str(_write(tmp_path, doc)), "--out", str(out)])
    assert r.exit_code == 1, r.output
    r = runner.invoke(app, ["verify", str(out)])
    assert r.exit_code == 0, r.output
    assert "have no solution" in r.output


# --------------------------------------------------------------------------- independent checks


def _loop(cert: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    loop = closed_loop_from_certificate(cert)
    return loop.K, np.array(cert["barrier"]["W"])


def test_simulation_of_the_continuous_plant_with_held_input_never_leaves_S(designed) -> None:
    """From the boundary of B, at 11 alpha, the continuous plant with u = sat(K x(kT)) held:
    x'Sx/s <= 1 between samples and x(kT)'P x(kT) <= 1 at them."""
    _, cert = designed
    K, W = _loop(cert)
    P = np.linalg.inv(W)
    rng = np.random.default_rng(1)
    worst = worst_b = 0.0
    for a in np.linspace(0, 1, 11):
        for x0 in boundary_points(P, 1.0, 16, rng):
            tr = hold(_A(a), B0, K, np.array([1.0]), x0, T, 10, np.eye(2), substeps=100)
            lv = np.einsum("ij,ij->i", tr.x, tr.x)
            worst = max(worst, float(lv.max()))
            xs = tr.x[tr.samples]
            worst_b = max(worst_b, float(np.einsum("ij,jk,ik->i", xs, P, xs).max()))
    assert worst <= 1 + SIM_TOL
    assert worst_b <= 1 + SIM_TOL
    assert worst > 0.6  # the runs reach far into S (B is not trivially small)


def test_hold_agrees_with_an_ode_solver() -> None:
    """The exact flow of :func:`hold` against solve_ivp (RK45, tight tolerances) on the
    held-input plant."""
    K = np.array([[1.7, -0.1]])
    x0 = np.array([0.5, -0.4])
    tr = hold(_A(0.3), B0, K, np.array([1.0]), x0, T, 5, np.eye(2), substeps=20)
    x = x0.copy()
    for k in range(5):
        u = np.clip(K @ x, -1, 1)
        sol = solve_ivp(
            lambda _t, y, u=u: _A(0.3) @ y + (B0 @ u),
            (0, T),
            x,
            rtol=1e-11,
            atol=1e-13,
            t_eval=np.linspace(0, T, 21)[1:],
        )
        np.testing.assert_allclose(sol.y.T, tr.x[1 + 20 * k : 21 + 20 * k], atol=1e-8)
        x = sol.y[:, -1]


def test_eigenvalues_at_sampled_alpha(designed) -> None:
    """Independent of the cover: at 101 alpha, the unsaturated sampled loop
    Phi + Gamma K (scipy's expm) decreases V = x'Px ((Phi + Gamma K)'P(Phi + Gamma K) < P,
    the psi = 0 part of (dt-26)) and is Schur."""
    _, cert = designed
    K, W = _loop(cert)
    P = np.linalg.inv(W)
    for a in np.linspace(0, 1, 101):
        X = _X(a, T)
        Acl = X[:, :2] + X[:, 2:] @ K
        assert np.max(np.abs(np.linalg.eigvals(Acl))) < 1
        assert np.linalg.eigvalsh(Acl.T @ P @ Acl - P).max() < 0


def test_simulate_cli_integrates_the_held_input(designed) -> None:
    path, _ = designed
    args = ["simulate", str(path), "--samples", "4", "--t-final", "8", "--json"]
    r = runner.invoke(app, args)
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    assert d["time"].startswith("sampled")
    assert d["max_safe_level"] <= 1 + SIM_TOL
    assert d["max_barrier_level"] <= 1 + SIM_TOL


def test_the_discretized_problem_certificate_leaves_S_between_samples(tmp_path: Path) -> None:
    """The issue's counterexample: ``discretize --step 0.8`` then dt-theorem4 max-h proves
    safety at the samples, but the continuous plant with the same K held leaves S between
    them (x'Sx/s ~ 1.2), while the samples stay in B."""
    cont = {k: v for k, v in OSCILLATOR.items() if k != "time"}
    src = _write(tmp_path, cont, "cont.yaml")
    dt = tmp_path / "dt.yaml"
    r = runner.invoke(app, ["discretize", str(src), "--step", str(T), "--out", str(dt)])
    assert r.exit_code == 0, r.output
    cert_path = tmp_path / "dt.json"
    args = ["design", str(dt), "--set", "design.method=dt-theorem4", "--out", str(cert_path)]
    r = runner.invoke(app, args)
    assert r.exit_code == 0, r.output
    cert = json.loads(cert_path.read_text())
    K = np.array(cert["controller"]["K"])
    P = np.array(cert["barrier"]["P"]) / cert["barrier"]["p"]
    rng = np.random.default_rng(0)
    worst = worst_b = 0.0
    for a in np.linspace(0, 1, 6):
        for x0 in boundary_points(P, 1.0, 16, rng):
            tr = hold(_A(a), B0, K, np.array([1.0]), x0, T, 8, np.eye(2), substeps=100)
            worst = max(worst, float(np.einsum("ij,ij->i", tr.x, tr.x).max()))
            xs = tr.x[tr.samples]
            worst_b = max(worst_b, float(np.einsum("ij,jk,ik->i", xs, P, xs).max()))
    assert worst > 1.1  # leaves S between samples
    assert worst_b <= 1 + 1e-6  # while the samples it certifies stay in B


# --------------------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    ("time", "field", "found"),
    [
        ({"kind": "sampled"}, "time.step", "missing"),
        ({"kind": "sampled", "step": 0}, "time.step", "0"),
        ({"kind": "sampled", "step": -0.5}, "time.step", "-0.5"),
        ({"kind": "sampled", "step": "soon"}, "time.step", "soon"),
        ({"kind": "sampled", "step": 0.8, "degree": 0}, "time.degree", "0"),
        ({"kind": "sampled", "step": 0.8, "grid": 2.5}, "time.grid", "2.5"),
        ({"kind": "sampled", "step": 0.8, "grid": 100000}, "time.grid", "100000"),
        ({"kind": "discrete", "step": 0.8, "degree": 10}, "time.degree", "discrete"),
        ({"kind": "continuous", "grid": 8}, "time.grid", "continuous"),
        ({"kind": "sampled", "step": 0.8, "hold": "foh"}, "time.hold", "hold"),
        ({"kind": "sampled", "step": 0.8, "degree": 60, "grid": 1024}, "time", "too large"),
    ],
)
def test_bad_time_section_exits_2_naming_the_field(
    tmp_path: Path, time: dict[str, Any], field: str, found: str
) -> None:
    doc = copy.deepcopy(OSCILLATOR) | {"time": time}
    r = runner.invoke(app, ["design", str(_write(tmp_path, doc))])
    assert r.exit_code == 2, r.output
    assert field in r.output and found in r.output, r.output
    assert "Traceback" not in r.output


def test_a_discrete_method_on_a_sampled_problem_exits_2(tmp_path: Path) -> None:
    path = _write(tmp_path, OSCILLATOR)
    r = runner.invoke(app, ["design", str(path), "--set", "design.method=dt-theorem4"])
    assert r.exit_code == 2, r.output
    assert "design.method" in r.output and "sd-theorem4" in r.output


def test_the_default_method_of_a_sampled_problem_is_sd_theorem4(tmp_path: Path) -> None:
    prob = lmisafe.load_problem(_write(tmp_path, OSCILLATOR))
    assert prob.time.sampled and prob.time.degree and prob.time.grid
    from lmisafe.methods import default_method

    assert default_method(prob).name == "sd-theorem4"


# --------------------------------------------------------------------------- many vertices

CHAIN = Path(__file__).parent / "data" / "chain4-sampled.yaml"


def _chain() -> tuple[list[np.ndarray], list[np.ndarray]]:
    prob = lmisafe.load_problem(CHAIN)
    return list(prob.A), list(prob.B)


def test_many_vertices_reduce_to_the_vertex_matrices_with_a_rigorous_gap() -> None:
    """4 vertices, degree 13: 560 Bernstein matrices at T; the cover keeps the 4 vertex
    Taylor polynomials and adds rho, and the Taylor polynomial at random alpha (evaluated
    from all 560) is within rho of the vertices' affine interpolant; the true X(T, alpha)
    (scipy) is within the cover's radius of it."""
    from lmisafe.model.sampled import MAX_FULL, _reduce

    A, B = _chain()
    items = bernstein_taylor(A, B, 0.3, 13)
    assert len(items) == 560 > MAX_FULL
    verts, rho = _reduce(items, "float")
    assert len(verts) == 4 and 0 < rho < 5e-3
    cov = sampled_cover(A, B, 0.3, 13, 16)
    assert len(cov.sample) == 4 and cov.sample_radius >= rho
    rng = np.random.default_rng(3)
    for a in rng.dirichlet(np.ones(4), 20):
        Fp = sum(
            math.factorial(13)
            / math.prod(math.factorial(b) for b in beta)
            * np.prod(a ** np.array(beta))
            * C
            for beta, C in items
        )
        lin = sum(ai * V for ai, V in zip(a, verts, strict=True))
        assert np.linalg.norm(Fp - lin, 2) <= rho
        M = np.zeros((5, 5))
        M[:4, :4] = sum(ai * Ai for ai, Ai in zip(a, A, strict=True))
        M[:4, 4:] = sum(ai * Bi for ai, Bi in zip(a, B, strict=True))
        X = scipy.linalg.expm(M * 0.3)[:4]
        assert np.linalg.norm(X - lin, 2) <= cov.sample_radius


@pytest.mark.slow
def test_a_four_state_four_vertex_plant(tmp_path: Path) -> None:
    """A two-mass chain (k1 in [1, 1.5], k2 in [0.5, 1], 4 vertices, T = 0.3): max-h
    certifies h = 0.2556 (157 conditions; ~8 s), verify --exact passes, and the continuous
    plant with the input held stays in S from the boundary of B at the vertices and random
    alpha."""
    out = tmp_path / "chain.json"
    r = runner.invoke(app, ["design", str(CHAIN), "--out", str(out)])
    assert r.exit_code == 0, r.output
    cert = json.loads(out.read_text())
    assert cert["problem"]["initial"]["h"] == pytest.approx(0.2556, abs=2e-3)
    r = runner.invoke(app, ["verify", "--exact", str(out)])
    assert r.exit_code == 0, r.output
    args = ["simulate", str(out), "--samples", "4", "--t-final", "9", "--json"]
    r = runner.invoke(app, args)
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["max_safe_level"] <= 1 + SIM_TOL
