"""``hull`` (lmisafe/methods/hull.py): the convex hull of J ellipsoids, invariant for
time-varying alpha (issue 17, part 3).

Beyond the verifier (float and exact): the un-dilated hull condition (H_ki) and the input
region at sampled alpha, the decrease of Hu & Lin's gauge V at points of the hull's boundary
at every vertex (the derivation's conclusion, checked directly), saturated simulation from
the hull's boundary at vertices and random constant alpha, a switching-alpha attack that at
every step picks the vertex of fastest growth of V, tampering, and ``design.pieces`` input
errors.
"""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest
from simplex import sample_alphas
from typer.testing import CliRunner

import lmisafe
from lmisafe.cli.app import app
from lmisafe.methods import get_method
from lmisafe.model.hull_sets import (
    hull_boundary_points,
    hull_gauge,
    hull_levels,
    hull_volume_estimate,
)
from lmisafe.model.sets import volume

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"
METHOD = "hull"
#: max-h answers compared across methods differ by solver noise and the 6-digit rounding.
NOISE = 1e-5
#: The un-dilated matrices at sampled alpha must be negative definite by this much (their
#: vertex values carry the design margin 1e-6 through a congruence; eigvalsh ~1e-14).
EIG_TOL = 1e-10
#: V along a simulated trajectory may exceed 1 by the integrator's and the gauge's error.
V_TOL = 1e-6


def _load(name: str, method: str, pieces: int = 1) -> lmisafe.Problem:
    sets = [f"design.method={method}", "design.formulation=exact", "design.objective=max-h"]
    if pieces != 1:
        sets.append(f"design.pieces={pieces}")
    return lmisafe.load_problem(PROBLEMS / name, sets)


def _max_h(problem: lmisafe.Problem) -> tuple[float, dict]:
    res = lmisafe.design(problem)
    assert res.feasible and res.certificate is not None, res.message
    cert = res.certificate
    return float(cert["problem"]["initial"]["h"]), cert


@pytest.fixture(scope="module")
def ex1_j4() -> dict:
    return _max_h(_load("example1.yaml", METHOD, 4))[1]


@pytest.fixture(scope="module")
def ex2_j2() -> dict:
    return _max_h(_load("example2.yaml", METHOD, 2))[1]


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
        "W": [np.array(w, dtype=float) for w in cert["barrier"]["W_pieces"]],
        "J": [[np.array(j, dtype=float) for j in js] for js in cert["multipliers"]["J_pieces"]],
        "Y": np.array(cert["multipliers"]["Y"], dtype=float),
        "lam": float(cert["multipliers"]["lambda"]),
        "Gs": np.array(cert["variables"]["G_slack"], dtype=float),
        "u": np.array(pr["saturation"]["u_max"], dtype=float),
        "H": np.array(pr["initial"]["H"], dtype=float),
        "h": float(pr["initial"]["h"]),
        "S": np.array(pr["safe"]["S"], dtype=float),
        "s": float(pr["safe"]["s"]),
    }


def _field(v: dict, x: np.ndarray, i: int) -> np.ndarray:
    """dx/dt of the saturated loop (7) at vertex i."""
    u = np.clip(v["K"] @ x, -v["u"], v["u"])
    return v["A"][i] @ x + v["B"][i] @ u


def _field_at(v: dict, x: np.ndarray, a: np.ndarray) -> np.ndarray:
    return sum(ai * _field(v, x, i) for i, ai in enumerate(a))


def test_example1_beats_every_ellipsoid(ex1_j4, theorem4_h):
    """The ellipsoid limit on Example 1 is Theorem 4's 0.6926; the hull of 4 reaches 0.72."""
    h = ex1_j4["problem"]["initial"]["h"]
    assert 0.692 < theorem4_h["example1.yaml"] < 0.693
    assert h >= 0.72
    assert ex1_j4["method"] == METHOD and ex1_j4["formulation"] == "exact"
    assert ex1_j4["problem"]["design"]["pieces"] == 4
    assert len(ex1_j4["barrier"]["W_pieces"]) == 4 and ex1_j4["barrier"]["p"] == 1
    assert lmisafe.verify_certificate(ex1_j4).valid
    assert lmisafe.verify_certificate(ex1_j4, exact=True).valid


def test_one_piece_is_one_ellipsoid_and_never_better_than_it(theorem4_h):
    """J = 1: the dilated LMIs with one common W; their xi -> 0 limit is Theorem 4."""
    h, cert = _max_h(_load("example1.yaml", METHOD, 1))
    t4 = theorem4_h["example1.yaml"]
    assert t4 * (1 - NOISE) <= h <= t4 * (1 + NOISE), (h, t4)
    assert len(cert["barrier"]["W_pieces"]) == 1
    assert "pieces" not in cert["problem"]["design"]
    assert lmisafe.verify_certificate(cert, exact=True).valid


def test_example2_common_pieces(ex2_j2, theorem4_h):
    """Example 2 with two common pieces: well above Theorem 4 (0.503), for time-varying
    alpha (the vertex-dependent variant of the issue is not implemented)."""
    h = ex2_j2["problem"]["initial"]["h"]
    assert theorem4_h["example2.yaml"] < 0.51 and h >= 0.77
    assert len(ex2_j2["multipliers"]["J_pieces"]) == 2
    assert all(len(js) == 8 for js in ex2_j2["multipliers"]["J_pieces"])
    assert lmisafe.verify_certificate(ex2_j2, exact=True).valid


def test_max_logdet_piece_one_beats_the_largest_invariant_ellipsoid():
    """Example 1, h = 0.16: max log det W_1 with a helper piece exceeds the one-piece optimum
    (the largest invariant ellipsoid of the dilated LMIs)."""
    sets = ["design.method=hull", "design.formulation=exact", "design.objective=max-logdet"]
    logdets = []
    for J in (1, 2):
        p = lmisafe.load_problem(PROBLEMS / "example1.yaml", [*sets, f"design.pieces={J}"])
        res = lmisafe.design(p)
        assert res.feasible and res.certificate is not None, res.message
        cert = res.certificate
        assert lmisafe.verify_certificate(cert, exact=True).valid
        logdets.append(float(np.linalg.slogdet(np.array(cert["barrier"]["W_pieces"][0]))[1]))
    assert logdets[1] > logdets[0] + 0.01, logdets


def test_registry_entry():
    m = get_method(METHOD)
    assert m.formulations == ("exact",) and m.default_rank is None and m.pieces
    assert "TIME-VARYING" in m.certified
    assert {"max-h", "max-logdet", "feasibility"} <= set(m.objectives)


@pytest.mark.parametrize("fixture", ["ex1_j4", "ex2_j2"])
def test_undilated_hull_condition_at_sampled_alpha(fixture, request):
    """(H_ki) [[He(A_cl W_k) - lambda D_k, B Y - Z_k'], [*, -2Y]] < 0 with Z_k = G_k W_k,
    G_k(alpha) = J_k(alpha) G^-1, and max over E(W_k^-1, 1) of |(K - G_k)_j x| < mu_0(j)."""
    v = _arrays(request.getfixturevalue(fixture))
    K, Y, Gi, Ws, lam = v["K"], v["Y"], np.linalg.inv(v["Gs"]), v["W"], v["lam"]
    worst = worst_du = -np.inf
    for a in sample_alphas(len(v["A"]), np.random.default_rng(0), random=15):
        A = sum(ai * Ai for ai, Ai in zip(a, v["A"], strict=True))
        B = sum(ai * Bi for ai, Bi in zip(a, v["B"], strict=True))
        for k, W in enumerate(Ws):
            Gk = sum(ai * Ji for ai, Ji in zip(a, v["J"][k], strict=True)) @ Gi
            D = sum((Wl - W for l, Wl in enumerate(Ws) if l != k), np.zeros_like(W))
            Acl = A + B @ K
            top = Acl @ W + W @ Acl.T - lam * D
            off = B @ Y - W @ Gk.T
            M = np.block([[top, off], [off.T, -2 * Y]])
            worst = max(worst, float(np.linalg.eigvalsh((M + M.T) / 2).max()))
            for j in range(K.shape[0]):
                c = (K - Gk)[j]
                worst_du = max(worst_du, float(np.sqrt(c @ W @ c)) - v["u"][j])
    assert worst < -EIG_TOL
    assert worst_du < 0


@pytest.mark.parametrize("fixture", ["ex1_j4", "ex2_j2"])
def test_gauge_decreases_on_the_boundary_at_every_vertex(fixture, request):
    """At points x of the boundary V(x) = 1: 2 xi'f_i(x) < 0 for every vertex i (the upper
    Dini derivative of V along the saturated loop), xi = Q(gamma*)^-1 x."""
    v = _arrays(request.getfixturevalue(fixture))
    Ws = v["W"]
    worst = -np.inf
    for x in hull_boundary_points(Ws, 60, np.random.default_rng(1)):
        V, g = hull_gauge(x, Ws)
        assert abs(V - 1) < 1e-8
        xi = np.linalg.solve(sum(gk * Wk for gk, Wk in zip(g, Ws, strict=True)), x)
        for i in range(len(v["A"])):
            worst = max(worst, float(2 * xi @ _field(v, x, i)))
        assert x @ v["S"] @ x <= v["s"] * (1 + 1e-9)
    assert worst < 0


def _rk4(v: dict, x: np.ndarray, a: np.ndarray, dt: float) -> np.ndarray:
    k1 = _field_at(v, x, a)
    k2 = _field_at(v, x + dt / 2 * k1, a)
    k3 = _field_at(v, x + dt / 2 * k2, a)
    k4 = _field_at(v, x + dt * k3, a)
    return x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


@pytest.mark.parametrize("fixture", ["ex1_j4", "ex2_j2"])
def test_saturated_simulation_from_the_hull_boundary_stays_in_the_hull(fixture, request):
    """Constant alpha (vertices and random): V(x(t)) <= 1 and x in S for t in [0, 4]."""
    v = _arrays(request.getfixturevalue(fixture))
    Ws, N = v["W"], len(v["A"])
    rng = np.random.default_rng(2)
    alphas = list(np.eye(N)) + list(rng.dirichlet(np.ones(N), size=2))
    worst_v = worst_s = 0.0
    for x0 in hull_boundary_points(Ws, 3, rng):
        for a in alphas:
            xs = [x0]
            for _ in range(160):
                xs.append(_rk4(v, xs[-1], a, 0.025))
            X = np.array(xs)
            worst_v = max(worst_v, float(hull_levels(X, Ws).max()))  # the exact maximum of V
            worst_s = max(worst_s, float(np.einsum("ij,jk,ik->i", X, v["S"], X).max()) / v["s"])
    assert worst_v <= 1 + V_TOL
    assert worst_s <= 1 + V_TOL


def test_switching_alpha_attack_never_leaves_the_hull(ex2_j2):
    """Time-varying alpha chosen adversarially: at every step the vertex that maximizes the
    growth 2 xi'f_i(x) of the gauge (Example 2: mass, stiffness, damping each switching
    within +-50%), from points of the hull's boundary.  The hull must hold V <= 1 (and so
    x in S) at every step."""
    v = _arrays(ex2_j2)
    Ws, N = v["W"], len(v["A"])
    eye = np.eye(N)
    worst_v = worst_s = 0.0
    switches = 0
    for x0 in hull_boundary_points(Ws, 4, np.random.default_rng(3)):
        x, g, last = x0, None, -1
        for _ in range(300):
            V, g = hull_gauge(x, Ws, g)
            worst_v = max(worst_v, V)
            worst_s = max(worst_s, float(x @ v["S"] @ x) / v["s"])
            xi = np.linalg.solve(sum(gk * Wk for gk, Wk in zip(g, Ws, strict=True)), x)
            i = int(np.argmax([xi @ _field(v, x, j) for j in range(N)]))
            switches += i != last
            last = i
            x = _rk4(v, x, eye[i], 0.01)
    assert switches > 8  # the attack does switch
    assert worst_v <= 1 + V_TOL
    assert worst_s <= 1 + V_TOL


def test_volume_estimate_of_one_ellipsoid_is_its_volume():
    W = np.array([[0.7, -0.1], [-0.1, 0.9]])
    est, err = hull_volume_estimate([W], samples=4000)
    exact = volume(np.linalg.inv(W), 1.0)
    assert abs(est - exact) < 5 * err + 1e-12
    # a hull of two contains each piece: its volume is at least the larger one's
    W2 = np.array([[0.9, 0.2], [0.2, 0.5]])
    est2, err2 = hull_volume_estimate([W, W2], samples=2000)
    assert est2 - 4 * err2 >= max(exact, volume(np.linalg.inv(W2), 1.0))


@pytest.mark.parametrize("exact", [False, True])
@pytest.mark.parametrize("field", ["W", "J", "lambda"])
def test_tampering_is_rejected(ex1_j4, exact, field):
    bad = copy.deepcopy(ex1_j4)
    if field == "W":
        W = np.array(bad["barrier"]["W_pieces"][2])
        bad["barrier"]["W_pieces"][2] = (W * 1.2).tolist()
        where = "piece 3"
    elif field == "J":
        J = np.array(bad["multipliers"]["J_pieces"][1][0])
        bad["multipliers"]["J_pieces"][1][0] = (J + 0.5).tolist()
        where = "piece 2"
    else:
        bad["multipliers"]["lambda"] = -0.1
        where = "lambda"
    rep = lmisafe.verify_certificate(bad, exact=exact)
    assert not rep.valid
    assert any(where in r.name for r in rep.failures), [r.name for r in rep.failures]


def test_malformed_piece_lists_are_input_errors(ex1_j4):
    short = copy.deepcopy(ex1_j4)
    del short["barrier"]["W_pieces"][0]
    with pytest.raises(lmisafe.InputError, match=r"barrier\.W_pieces"):
        lmisafe.verify_certificate(short)
    short = copy.deepcopy(ex1_j4)
    short["multipliers"]["J_pieces"][3] = []
    with pytest.raises(lmisafe.InputError, match=r"J_pieces\[3\]"):
        lmisafe.verify_certificate(short)
    fewer = copy.deepcopy(ex1_j4)
    fewer["problem"]["design"]["pieces"] = 3  # the lists hold 4
    with pytest.raises(lmisafe.InputError):
        lmisafe.verify_certificate(fewer)
    bad = copy.deepcopy(ex1_j4)
    bad["controller"]["K"] = (np.array(bad["controller"]["K"]) * 1.3).tolist()
    assert not lmisafe.verify_certificate(bad).valid


@pytest.mark.parametrize(
    ("method", "value"),
    [("hull", "0"), ("hull", "2.5"), ("hull", "true"), ("hull", "two"), ("theorem4", "2")],
)
def test_bad_pieces_exit_2(method, value, tmp_path):
    out = tmp_path / "c.json"
    res = CliRunner().invoke(
        app,
        [
            "design",
            str(PROBLEMS / "example1.yaml"),
            "--set",
            f"design.method={method}",
            "--set",
            f"design.pieces={value}",
            "-o",
            str(out),
        ],
    )
    assert res.exit_code == 2, res.output
    assert "design.pieces" in res.output and "Traceback" not in res.output
    assert not out.exists()


def test_simulate_starts_on_the_hull_boundary(ex2_j2):
    """``simulate`` on a hull certificate: starts on ∂B (V = 1) and ∂I, no run leaves S and
    the barrier level (the gauge V) stays at most 1."""
    from lmisafe.studies.simulate import simulate
    from lmisafe.studies.trajectories import closed_loop_from_certificate

    loop = closed_loop_from_certificate(ex2_j2)
    assert loop.W_pieces is not None and len(loop.W_pieces) == 2
    rep = simulate(loop, samples=2, alpha="both", t_final=6.0, seed=4)
    assert rep.safe and rep.return_code == 0
    starts = [r for r in rep.runs if r.start.startswith("B")]
    assert starts and {r.start[0] for r in rep.runs} == {"B", "I"}
    assert any("max |u1|" in r.start for r in starts)  # the hull's worst-case starts
    for r in starts:
        assert abs(hull_gauge(np.array(r.x0), loop.W_pieces)[0] - 1) < 1e-8
    assert rep.max_barrier_level <= 1 + V_TOL
    bad = copy.deepcopy(ex2_j2)
    bad["barrier"]["W_pieces"] = []
    with pytest.raises(lmisafe.InputError, match="W_pieces"):
        closed_loop_from_certificate(bad)


def test_plot_draws_the_hull_and_its_pieces(ex1_j4, tmp_path):
    from lmisafe.cli.plot import plot_certificates
    from lmisafe.studies.trajectories import closed_loop_from_certificate

    loop = closed_loop_from_certificate(ex1_j4)
    out = plot_certificates([loop], tmp_path / "hull.png", trajectories=2, t_final=5.0)
    labels = " | ".join(out["labels"])
    assert "co{E(W_k⁻¹, 1)}" in labels and "k = 1..4" in labels
    assert out["trajectories"] == 2 and (tmp_path / "hull.png").stat().st_size > 0


def test_compare_rows_of_the_less_conservative_methods(monkeypatch):
    """``lmisafe compare`` on Example 1 (max-h): after the paper's variants come pd-sector,
    pd-dilated, hull and hull-vertex with J = 2, 3, 4, each with what it certifies (run
    here: the first three only, for time; the README's table has them all)."""
    from lmisafe.studies import compare as cmp

    problem = lmisafe.load_problem(PROBLEMS / "example1.yaml")
    labels = [label for label, _pr in cmp._alternatives(problem)]
    hulls = [f"{m}, J = {J}" for m in ("hull", "hull-composite", "hull-vertex") for J in (2, 3, 4)]
    assert labels == ["pd-sector", "pd-dilated", *hulls]
    alternatives = cmp._alternatives
    monkeypatch.setattr(cmp, "_variants", lambda _p: [])
    monkeypatch.setattr(cmp, "_alternatives", lambda p: alternatives(p)[:3])
    rows = cmp.compare(problem, "max-h")
    by = {r.variant: r for r in rows}
    assert [r.status for r in rows] == ["feasible"] * 3
    assert by["pd-dilated"].alpha == "constant" and by["hull, J = 2"].alpha == "time-varying"
    assert by["hull, J = 2"].largest_h > by["pd-sector"].largest_h + 0.01
    assert by["hull, J = 2"].volume_estimated and not by["pd-sector"].volume_estimated
    header, cells = cmp.table_rows(rows)
    assert "α certified" in header and cells[-1][0] == "hull (J = 2)"
    assert cells[-1][header.index("vol B / vol S")].startswith("≈")


def test_balanced_coordinates_map_the_piece_lists_back():
    """A safe set in mixed units makes the solver work in x = T x~ (T != I): the per-piece
    (and per-piece-per-vertex) fields are mapped back and verify exactly."""
    sets = [
        "design.method=hull",
        "design.formulation=exact",
        "design.objective=max-h",
        "design.pieces=2",
        "safe.S=[[4, 0], [0, 1]]",
    ]
    res = lmisafe.design(lmisafe.load_problem(PROBLEMS / "example1.yaml", sets))
    assert res.feasible and res.certificate is not None, res.message
    cert = res.certificate
    assert not cert["scaling"]["identity"]
    assert lmisafe.verify_certificate(cert, exact=True).valid


def test_hull_levels_maximum_is_the_exact_maximum():
    Ws = [np.array([[0.7, -0.1], [-0.1, 0.9]]), np.array([[0.9, 0.2], [0.2, 0.5]])]
    X = np.random.default_rng(5).standard_normal((300, 2))
    exact = [hull_gauge(x, Ws)[0] for x in X]
    lv = hull_levels(X, Ws)
    assert np.all(lv >= np.array(exact) - 1e-9)  # every entry an upper bound (or exact)
    assert abs(lv.max() - max(exact)) < 1e-9


def test_infeasible_program_has_a_checked_farkas_certificate(tmp_path):
    """Above the hull's reach (Example 1, J = 2, h = 0.75, the program at its first
    (xi, lambda)): "infeasible" (exit 1) comes with a Farkas certificate that verify
    re-checks in float and exactly."""
    out = tmp_path / "inf.json"
    sets = [
        "design.method=hull",
        "design.formulation=exact",
        "design.objective=feasibility",
        "design.pieces=2",
        "initial.h=0.75",
    ]
    args = ["design", str(PROBLEMS / "example1.yaml"), "-o", str(out)]
    for x in sets:
        args += ["--set", x]
    r = CliRunner().invoke(app, args)
    assert r.exit_code == 1 and "infeasibility certificate written" in r.output, r.output
    for mode in ([], ["--exact"]):
        v = CliRunner().invoke(app, ["verify", str(out), *mode])
        assert v.exit_code == 0 and "have no solution" in v.output, v.output


# ----------------------------------------------------------------- hull-vertex (constant alpha)


@pytest.fixture(scope="module")
def ex2_vertex() -> dict:
    return _max_h(_load("example2.yaml", "hull-vertex", 2))[1]


def _pieces_at(v: dict, a: np.ndarray) -> list[np.ndarray]:
    """W_k(alpha) = sum_i alpha_i W_ki of a hull-vertex certificate."""
    return [sum(ai * Wi for ai, Wi in zip(a, Wk, strict=True)) for Wk in v["Wv"]]


def _vertex_arrays(cert: dict) -> dict:
    v = _arrays({**cert, "barrier": {"W_pieces": [[[0.0]]]}})
    v["Wv"] = [[np.array(w, dtype=float) for w in wk] for wk in cert["barrier"]["W_pieces"]]
    return v


def test_vertex_pieces_reach_the_issue_target_on_example2(ex2_vertex):
    """Example 2, J = 2 pieces per vertex: h >= 0.81 (pd-dilated 0.794, common pieces 0.776),
    for constant alpha only."""
    h = ex2_vertex["problem"]["initial"]["h"]
    assert h >= 0.81
    W = ex2_vertex["barrier"]["W_pieces"]
    assert len(W) == 2 and all(len(wk) == 8 for wk in W)
    m = get_method("hull-vertex")
    assert not m.alpha_varying and "CONSTANT" in m.certified and m.pieces
    assert lmisafe.verify_certificate(ex2_vertex).valid
    assert lmisafe.verify_certificate(ex2_vertex, exact=True).valid


def test_vertex_pieces_undilated_condition_and_gauge_decrease_at_sampled_alpha(ex2_vertex):
    """At sampled constant alpha, with W_k(alpha): (H_k) < 0, the input region, and the
    gauge of B(alpha) decreasing on its boundary along the loop at that alpha."""
    v = _vertex_arrays(ex2_vertex)
    K, Y, Gi, lam = v["K"], v["Y"], np.linalg.inv(v["Gs"]), v["lam"]
    rng = np.random.default_rng(6)
    worst = worst_du = worst_dv = -np.inf
    for a in sample_alphas(len(v["A"]), rng, random=8)[::2]:
        A = sum(ai * Ai for ai, Ai in zip(a, v["A"], strict=True))
        B = sum(ai * Bi for ai, Bi in zip(a, v["B"], strict=True))
        Ws = _pieces_at(v, a)
        for k, W in enumerate(Ws):
            Gk = sum(ai * Ji for ai, Ji in zip(a, v["J"][k], strict=True)) @ Gi
            D = sum((Wl - W for l, Wl in enumerate(Ws) if l != k), np.zeros_like(W))
            Acl = A + B @ K
            off = B @ Y - W @ Gk.T
            M = np.block([[Acl @ W + W @ Acl.T - lam * D, off], [off.T, -2 * Y]])
            worst = max(worst, float(np.linalg.eigvalsh((M + M.T) / 2).max()))
            for j in range(K.shape[0]):
                c = (K - Gk)[j]
                worst_du = max(worst_du, float(np.sqrt(c @ W @ c)) - v["u"][j])
        for x in hull_boundary_points(Ws, 10, rng):
            _V, g = hull_gauge(x, Ws)
            xi = np.linalg.solve(sum(gk * Wk for gk, Wk in zip(g, Ws, strict=True)), x)
            worst_dv = max(worst_dv, float(2 * xi @ _field_at(v, x, a)))
    assert worst < -EIG_TOL
    assert worst_du < 0
    assert worst_dv < 0


def test_vertex_pieces_simulate_plot_and_tampering(ex2_vertex, tmp_path):
    from lmisafe.cli.plot import plot_certificates
    from lmisafe.studies.simulate import simulate
    from lmisafe.studies.trajectories import closed_loop_from_certificate

    loop = closed_loop_from_certificate(ex2_vertex)
    rep = simulate(loop, samples=2, alpha="both", t_final=6.0, seed=7)
    assert rep.safe and rep.max_barrier_level <= 1 + V_TOL
    for r in rep.runs:
        if r.start == "B":
            Ws = loop.hull_pieces(np.array(r.alpha))
            assert abs(hull_gauge(np.array(r.x0), Ws)[0] - 1) < 1e-8
    out = plot_certificates([loop], tmp_path / "hv.png")
    assert any("(e_i)$, i = 1..8" in lab for lab in out["labels"])
    bad = copy.deepcopy(ex2_vertex)
    W = np.array(bad["barrier"]["W_pieces"][1][3])
    bad["barrier"]["W_pieces"][1][3] = (W * 1.2).tolist()
    for exact in (False, True):
        rep_v = lmisafe.verify_certificate(bad, exact=exact)
        assert not rep_v.valid
        assert any("piece 2 vertex 4" in r.name for r in rep_v.failures)


def test_every_piece_is_positive_definite_regression():
    """A random system (tests/data/hull_indefinite_piece.yaml) on which max-h once returned
    an indefinite W_2 (the formulation bounded only W_1 below; verify rejected it and the
    design failed): now a verified certificate, every piece positive definite."""
    path = Path(__file__).resolve().parent / "data" / "hull_indefinite_piece.yaml"
    sets = ["design.method=hull", "design.objective=max-h", "design.pieces=2"]
    h, cert = _max_h(lmisafe.load_problem(path, sets))
    assert h > 0.26  # Theorem 4 certifies 0.266
    for W in cert["barrier"]["W_pieces"]:
        assert np.linalg.eigvalsh(np.array(W)).min() > 0
    assert lmisafe.verify_certificate(cert, exact=True).valid
