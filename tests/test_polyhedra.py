"""Boxes, half-spaces and polytopes for the initial and safe sets (issue 27).

Oracles: the issue's reference values of the largest certified scale beta = sqrt(h)
(computed independently with Theorem 4's LMIs and these containments), every answer proved
with ``verify --exact``; and checks that read the certificate's numbers directly, without any
LMI: sqrt(h) v_j'P sqrt(h) v_j <= 1 at the corners of the initial box, max over B of |x_k|
= sqrt(W_kk) <= b_k, the closed loop's eigenvalues at sampled alpha, and a saturated
simulation from the corners of I that stays inside the safe box.
"""

from __future__ import annotations

import copy
import itertools
import json
import math

import numpy as np
import pytest
import yaml
from simplex import sample_alphas
from typer.testing import CliRunner

import lmisafe
from lmisafe.cli.app import app
from lmisafe.errors import InputError

runner = CliRunner()

CART_SAFE = "safe={box: [1.0, 2.0, 0.35, 2.0]}"
CART_INIT = "initial={box: [0.1, 0.1, 0.05, 0.1], h: 1.0}"
EX1 = ["safe={box: [1.0, 1.0]}", "initial={box: [0.4, 0.4], h: 1.0}"]


def _beta(name: str, *overrides: str, method: str | None = None) -> tuple[float, dict]:
    extra = [f"design.method={method}"] if method else []
    ov = ["design.objective=max-h", "design.formulation=exact", *overrides, *extra]
    res = lmisafe.design(lmisafe.load_problem(f"problems/{name}", ov))
    assert res.feasible and res.certificate is not None, res.message
    assert lmisafe.verify_certificate(res.certificate, exact=True).valid
    return math.sqrt(res.problem.h), res.certificate


@pytest.mark.parametrize(
    "name,overrides,beta",
    [
        ("cartpole.yaml", (CART_SAFE, CART_INIT), 1.7881),
        ("cartpole.yaml", (), 2.9271),
        ("cartpole.yaml", (CART_SAFE,), 2.9678),
        ("example1.yaml", tuple(EX1), 1.5236),
    ],
    ids=["cartpole box-box", "cartpole ellipsoids", "cartpole box-ellipsoid", "example1 boxes"],
)
def test_reference_scales(name, overrides, beta):
    got, _ = _beta(name, *overrides)
    assert got == pytest.approx(beta, rel=1e-3)


def test_a_box_certificate_holds_by_direct_computation():
    """The numbers of a box-box certificate, checked without any LMI."""
    _, cert = _beta("cartpole.yaml", CART_SAFE, CART_INIT)
    P = np.array(cert["barrier"]["P"])
    p = cert["barrier"]["p"]
    h = cert["problem"]["initial"]["h"]
    b0 = np.array([0.1, 0.1, 0.05, 0.1])
    bs = np.array([1.0, 2.0, 0.35, 2.0])
    corners = [np.array(s) * b0 for s in itertools.product((1, -1), repeat=4)]
    assert max(h * c @ P @ c for c in corners) <= p * (1 + 1e-9)  # I(h) ⊆ B
    W = np.linalg.inv(P) * p
    assert np.all(np.sqrt(np.diag(W)) <= bs * (1 + 1e-9))  # B ⊆ the safe box
    # a corner binds (max-h): the largest corner value is at the level
    assert max(h * c @ P @ c for c in corners) == pytest.approx(p, rel=1e-4)
    # the closed loop is Hurwitz at sampled alpha
    As = [np.array(v["A"]) for v in cert["problem"]["system"]["vertices"]]
    Bs = [np.array(v["B"]) for v in cert["problem"]["system"]["vertices"]]
    K = np.array(cert["controller"]["K"])
    for a in sample_alphas(len(As), np.random.default_rng(0), random=20):
        A = sum(w * M for w, M in zip(a, As, strict=True))
        B = sum(w * M for w, M in zip(a, Bs, strict=True))
        assert np.linalg.eigvals(A + B @ K).real.max() < 0


def test_saturated_simulation_from_the_corners_stays_in_the_box():
    from scipy.integrate import solve_ivp

    _, cert = _beta("cartpole.yaml", CART_SAFE, CART_INIT)
    h = cert["problem"]["initial"]["h"]
    K = np.array(cert["controller"]["K"])
    u_max = np.array(cert["problem"]["saturation"]["u_max"])
    verts = cert["problem"]["system"]["vertices"]
    bs = np.array([1.0, 2.0, 0.35, 2.0])
    b0 = np.array([0.1, 0.1, 0.05, 0.1]) * math.sqrt(h)
    worst = 0.0
    for v in verts:
        A, B = np.array(v["A"]), np.array(v["B"])

        def f(_t, x, A=A, B=B):
            return A @ x + B @ np.clip(K @ x, -u_max, u_max)

        for s in itertools.product((1, -1), repeat=4):
            sol = solve_ivp(f, (0, 15), np.array(s) * b0, max_step=0.01, rtol=1e-9, atol=1e-12)
            worst = max(worst, float(np.max(np.abs(sol.y).T / bs)))
    assert worst <= 1.0  # measured about 0.6: the box is never left


def test_other_methods_take_boxes_and_do_at_least_as_well_as_theorem4():
    base, _ = _beta("example1.yaml", *EX1)
    for method in ("pd-sector", "hull"):
        got, cert = _beta("example1.yaml", *EX1, method=method)
        assert cert["method"] == method
        assert got >= base * (1 - 1e-4), (method, got, base)


def test_a_discrete_method_takes_boxes():
    cont, _ = _beta("example1.yaml", *EX1)
    got, cert = _beta("example1-dt.yaml", *EX1)
    assert cert["method"] == "dt-theorem4"
    assert 0.9 * cont < got < 1.1 * cont


def test_vertices_and_halfspaces():
    """A listed polytope (the box's corners) gives the box's answer; a half-space that
    does not bind leaves it; one that binds lowers it, and its face is the one that binds."""
    corners = [[0.4 * a, 0.4 * b] for a, b in itertools.product((1, -1), repeat=2)]
    verts = f"initial={{vertices: {corners}, h: 1.0}}"
    box, _ = _beta("example1.yaml", *EX1)
    got, _ = _beta("example1.yaml", EX1[0], verts)
    assert got == pytest.approx(box, rel=1e-4)
    loose = "safe={box: [1.0, 1.0], halfspaces: {F: [[1.0, 1.0]], g: [10.0]}}"
    assert _beta("example1.yaml", loose, EX1[1])[0] == pytest.approx(box, rel=1e-4)
    tight = "safe={box: [1.0, 1.0], halfspaces: {F: [[1.0, 1.0]], g: [0.5]}}"
    got, cert = _beta("example1.yaml", tight, EX1[1])
    assert got < box * 0.9
    W = np.linalg.inv(np.array(cert["barrier"]["P"]))
    f = np.array([1.0, 1.0])
    assert math.sqrt(f @ W @ f) == pytest.approx(0.5, rel=1e-4)  # the half-space binds
    # half-spaces alone (bounded on every side), no box and no ellipsoid
    only = "safe={halfspaces: {F: [[1, 0], [0, 1], [1, 1]], g: [1.0, 1.0, 0.5]}}"
    assert _beta("example1.yaml", only, EX1[1])[0] == pytest.approx(got, rel=1e-4)


def test_the_certificate_keeps_the_sets_as_written_and_verify_checks_them(tmp_path):
    _, cert = _beta("cartpole.yaml", CART_SAFE, CART_INIT)
    assert cert["problem"]["initial"] == {
        "box": [0.1, 0.1, 0.05, 0.1],
        "h": cert["problem"]["initial"]["h"],
    }
    assert cert["problem"]["safe"] == {"box": [1.0, 2.0, 0.35, 2.0]}
    rep = lmisafe.verify_certificate(cert)
    names = [r.name for r in rep.results]
    assert sum("vertex" in n and n.startswith("I ⊆ B") for n in names) == 8  # 2^(4-1)
    assert sum("box |x" in n for n in names) == 4
    # a larger initial box or a smaller safe box is rejected, in both modes
    big = copy.deepcopy(cert)
    big["problem"]["initial"]["box"][2] = 0.06
    small = copy.deepcopy(cert)
    small["problem"]["safe"]["box"][2] = 0.3
    for bad in (big, small):
        for exact in (False, True):
            assert lmisafe.verify_certificate(bad, exact=exact).status == "rejected"
    f = tmp_path / "c.json"
    f.write_text(json.dumps(cert))
    assert runner.invoke(app, ["verify", str(f), "--exact", "-q"]).exit_code == 0


def _problem(**changes) -> dict:
    with open("problems/example1.yaml") as fh:
        d = yaml.safe_load(fh)
    d["design"] = {"formulation": "exact"}
    d.update(changes)
    return d


@pytest.mark.parametrize(
    "changes,field",
    [
        ({"initial": {"box": [0.4, 0.0], "h": 1}}, "initial.box[1]"),
        ({"initial": {"box": [0.4], "h": 1}}, "initial.box"),
        ({"initial": {"box": [0.4, 0.4], "H": [[1, 0], [0, 1]], "h": 1}}, "initial"),
        ({"initial": {"vertices": [[0.1, 0.1, 0.1]], "h": 1}}, "initial.vertices"),
        ({"initial": {"vertices": [[0.1, 0.1], [0.2, 0.2]], "h": 1}}, "initial.vertices"),
        ({"initial": {"box": [0.4, 0.4]}}, "initial.h"),
        ({"safe": {"halfspaces": {"F": [[1, 0]], "g": [0.0]}}}, "safe.halfspaces.g[0]"),
        ({"safe": {"halfspaces": {"F": [[1, 0]], "g": [1.0]}}}, "safe.halfspaces"),
        ({"safe": {"halfspaces": {"F": [[1, 0]], "g": [1.0, 2.0]}}}, "safe.halfspaces.g"),
        ({"safe": {"box": [1.0, -1.0]}}, "safe.box[1]"),
        ({"safe": {"s": 1.0}}, "safe"),
        ({"safe": {"box": [1, 1]}, "design": {"formulation": "paper"}}, "safe"),
        ({"initial": {"box": [0.4, 0.4], "h": 1}, "design": {"method": "theorem3"}}, "initial"),
    ],
    ids=[
        "box zero",
        "box length",
        "two kinds",
        "vertex length",
        "vertices span a line",
        "no h",
        "g not positive",
        "unbounded",
        "g length",
        "safe box negative",
        "s without S",
        "paper formulation",
        "method without polyhedral sets",
    ],
)
def test_bad_sets_name_the_field(tmp_path, changes, field):
    d = _problem(**changes)
    if "controller" not in d and changes.get("design", {}).get("method") == "theorem3":
        d["controller"] = {"K": [[-1.0, 0.0], [0.0, -1.0]]}
    f = tmp_path / "p.yaml"
    f.write_text(yaml.safe_dump(d))
    with pytest.raises(InputError) as ei:
        lmisafe.load_problem(f)
    assert ei.value.field == field, str(ei.value)
    r = runner.invoke(app, ["design", str(f)])
    assert r.exit_code == 2 and field in r.output and "Traceback" not in r.output, r.output


def test_simulate_starts_at_the_corners_and_checks_the_faces(tmp_path):
    _, cert = _beta("cartpole.yaml", CART_SAFE, CART_INIT)
    f = tmp_path / "c.json"
    f.write_text(json.dumps(cert))
    r = runner.invoke(app, ["simulate", str(f), "--samples", "4", "--t-final", "5", "--json"])
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    starts = [run["x0"] for run in d["per_run"] if run["start"] == "I"]
    h = cert["problem"]["initial"]["h"]
    corner = (math.sqrt(h) * np.array([0.1, 0.1, 0.05, 0.1])).tolist()
    assert any(np.allclose(x, corner) for x in starts)  # a vertex of I(h)
    assert d["max_safe_level"] <= 1.0
    # the faces are what simulate checks: a safe box 35x narrower in theta is left
    narrow = copy.deepcopy(cert)
    narrow["problem"]["safe"]["box"][2] = 0.01
    f.write_text(json.dumps(narrow))
    r = runner.invoke(app, ["simulate", str(f), "--samples", "4", "--t-final", "5", "--json"])
    assert r.exit_code == 1, r.output


def test_readout_and_claim_name_the_sets_and_what_binds():
    from lmisafe.checking.readout import readout

    _, cert = _beta("cartpole.yaml", CART_SAFE, CART_INIT)
    ro = readout(cert)
    active = {c["check"] for c in ro.containments if c["active"]}
    assert "I ⊆ B" in active  # max-h: a vertex of I touches B
    assert any("box |x3| <= 0.35" in c for c in active), active  # the pole angle binds
    inner = next(c for c in ro.containments if c["check"] == "I ⊆ B")
    assert "vertex" in inner["quantity"]
    claim = lmisafe.verify_certificate(cert).certified
    assert "I = sqrt(h) times the box" in claim and "S = the box" in claim


def test_plot_draws_boxes_and_half_spaces(tmp_path):
    from lmisafe.model.polyhedra import faces_outline, safe_faces

    half = "safe={halfspaces: {F: [[1, 0], [0, 1], [1, 1]], g: [1.0, 1.0, 0.5]}}"
    for k, sets in enumerate(([CART_SAFE, CART_INIT], [half, EX1[1]])):
        name = "cartpole.yaml" if k == 0 else "example1.yaml"
        _, cert = _beta(name, *sets)
        f = tmp_path / f"c{k}.json"
        f.write_text(json.dumps(cert))
        out = tmp_path / f"p{k}.png"
        r = runner.invoke(app, ["plot", str(f), "-o", str(out), "--dims", "1,2"])
        assert r.exit_code == 0, r.output
        assert out.stat().st_size > 1000
    # the outline of |x1| <= 1, |x2| <= 2 is the rectangle, both sides of each box row
    ring = faces_outline(safe_faces(np.array([1.0, 2.0]), None), (0, 1))
    assert np.allclose(ring.min(axis=0), [-1, -2]) and np.allclose(ring.max(axis=0), [1, 2])


def test_explain_gives_the_factor_on_each_box_limit():
    from lmisafe.studies.explain import explain

    prob = lmisafe.load_problem("problems/cartpole-box.yaml", ["design.objective=feasibility"])
    why = explain(prob, True)
    fields = {m.field: m for m in why.moves}
    for k in range(4):
        m = fields[f"safe.box[{k}]"]
        assert m.factor is not None and 0 < m.factor < 1  # room left on every limit
        assert m.certificate is not None
        assert lmisafe.verify_certificate(m.certificate).valid
    # the pole angle's limit can shrink to about 0.18 of 0.35 rad at h = 1
    assert fields["safe.box[2]"].factor == pytest.approx(0.178, rel=0.02)


def test_compare_measures_a_safe_set_of_faces_only() -> None:
    """A safe set given by a box alone has the box's volume (the product of 2 b_k): compare's
    volume ratio reads against it (it failed with 'problem.safe.S: missing' before)."""
    from lmisafe.checking.certificate import Certificate

    ov = [*EX1, "design.objective=max-h", "design.formulation=exact"]
    prob = lmisafe.load_problem("problems/example1.yaml", ov)
    assert not prob.S_given
    assert prob.safe_volume() == pytest.approx(4.0, rel=1e-12)  # |x1|, |x2| <= 1
    res = lmisafe.design(prob)
    assert res.feasible and res.certificate is not None
    ratio = Certificate.of(res.certificate).barrier_measures()["volume_ratio"]
    assert 0.0 < ratio <= math.pi / 4 + 1e-9  # an ellipse inside the square
