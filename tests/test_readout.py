"""Names and units in problem files, and the read-out of a certificate (bounds over B),
checked against independent computations: sampled points of the ellipsoid, a closed-form
support function, and the linear closed loop integrated by a matrix exponential."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.linalg import expm
from typer.testing import CliRunner

from lmisafe.checking.readout import readout
from lmisafe.cli.app import app
from lmisafe.methods.loading import load_problem, problem_from_dict
from lmisafe.model.sets import boundary_points
from lmisafe.studies.design import design

ROOT = Path(__file__).resolve().parent.parent
runner = CliRunner()

NAMED = {
    "name": "named",
    "states": [{"name": "x", "unit": "m"}, {"name": "theta", "unit": "rad"}],
    "inputs": [{"name": "F", "unit": "N"}],
    "system": {"vertices": [{"A": [[0.8, 0.7], [-0.4, -0.6]], "B": [[1.0], [1.0]]}]},
    "saturation": {"u_max": 0.3},
    "initial": {"H": [[1, 0], [0, 1]], "h": 0.1},
    "safe": {"S": [[1, 0], [0, 1]], "s": 1.0},
}


def write(tmp_path: Path, data: dict) -> Path:
    f = tmp_path / "p.yaml"
    f.write_text(yaml.safe_dump(data))
    return f


def test_names_and_units_are_loaded_embedded_and_ignored_by_verify(tmp_path: Path) -> None:
    prob = load_problem(write(tmp_path, NAMED))
    assert [s.label for s in prob.states] == ["x [m]", "theta [rad]"]
    assert [s.label for s in prob.inputs] == ["F [N]"]
    res = design(prob)
    assert res.feasible and res.certificate is not None
    cert = res.certificate
    assert cert["problem"]["states"] == NAMED["states"]
    assert cert["problem"]["inputs"] == NAMED["inputs"]
    f = tmp_path / "c.json"
    renamed = json.loads(json.dumps(cert))
    renamed["problem"]["states"] = [{"name": "a"}, {"name": "b", "unit": "furlong"}]
    f.write_text(json.dumps(renamed))
    r = runner.invoke(app, ["verify", str(f), "--json"])
    assert r.exit_code == 0, r.stdout
    out = json.loads(r.stdout)
    assert out["status"] == "valid"
    assert [s["name"] for s in out["readout"]["states"]] == ["a", "b"]
    # unnamed signals get x1.., u1..
    plain = problem_from_dict({k: v for k, v in NAMED.items() if k not in ("states", "inputs")})
    assert [s.name for s in plain.states] == ["x1", "x2"]
    assert [s.name for s in plain.inputs] == ["u1"]
    assert "states" not in plain.to_dict()


@pytest.mark.parametrize(
    ("states", "field", "found"),
    [
        (["a"], "states", "1 entries"),
        (["a", "a"], "states[1].name", "'a' twice"),
        ([{"name": "a", "units": "m"}, "b"], "states[0].units", "unknown key"),
        (["a", ""], "states[1].name", "''"),
        ("ab", "states", "str 'ab'"),
        (["a", {"name": "b", "unit": 3}], "states[1].unit", "int"),
    ],
)
def test_bad_names_are_exit_2_naming_the_field(tmp_path: Path, states, field, found) -> None:
    f = write(tmp_path, NAMED | {"states": states})
    r = runner.invoke(app, ["design", str(f), "--json"])
    assert r.exit_code == 2
    out = json.loads(r.stdout)
    assert out["status"] == "bad-input"
    assert out["field"] == field
    assert found in out["found"]


def test_bounds_over_B_match_sampled_points_and_closed_form() -> None:
    prob = load_problem(ROOT / "problems" / "example2.yaml")
    cert = design(prob).certificate
    assert cert is not None
    ro = readout(cert)
    P = np.asarray(cert["barrier"]["P"], dtype=float)
    p = float(cert["barrier"]["p"])
    K = np.asarray(cert["controller"]["K"], dtype=float)
    Pi = np.linalg.inv(P)
    pts = boundary_points(P, p, 20000, np.random.default_rng(0))
    for i, st in enumerate(ro.states):
        assert st["max_abs"] == pytest.approx(np.sqrt(p * Pi[i, i]), rel=1e-12)
        sampled = np.abs(pts[:, i]).max()
        assert sampled <= st["max_abs"] * (1 + 1e-12)
        assert sampled >= st["max_abs"] * (1 - 1e-3)
    kx = np.abs(pts @ K.T).max(axis=0)
    for j, inp in enumerate(ro.inputs):
        assert kx[j] <= inp["max_abs_Kx"] * (1 + 1e-12)
        assert kx[j] >= inp["max_abs_Kx"] * (1 - 1e-3)
        assert inp["saturation_possible"] == (inp["max_abs_Kx"] > inp["u_max"])
    # the semi-axes: P d = (p / a^2) d for each axis (length a, unit direction d)
    for ax in ro.axes[0]:
        d = np.asarray(ax["direction"])
        assert np.linalg.norm(d) == pytest.approx(1.0)
        np.testing.assert_allclose(P @ d, p / ax["length"] ** 2 * d, atol=1e-9)
    # Example 2's max-trace barrier touches S (OP2 pushes it out), not I
    active = {c["check"]: c["active"] for c in ro.containments}
    assert active == {"I ⊆ B": False, "B ⊆ S": True}


def test_decay_rate_holds_along_the_linear_closed_loop(tmp_path: Path) -> None:
    # generous limits: saturation cannot act inside B, the loop is linear on B
    data = NAMED | {"saturation": {"u_max": 50.0}}
    cert = design(load_problem(write(tmp_path, data))).certificate
    assert cert is not None
    ro = readout(cert)
    assert ro.saturation_possible is False
    rate = ro.decay_rate
    assert rate is not None and rate > 0
    P = np.asarray(cert["barrier"]["P"], dtype=float)
    K = np.asarray(cert["controller"]["K"], dtype=float)
    v = cert["problem"]["system"]["vertices"][0]
    Acl = np.asarray(v["A"]) + np.asarray(v["B"]) @ K
    rng = np.random.default_rng(1)
    worst = 0.0
    for x0 in boundary_points(P, 1.0, 50, rng):
        for t in (0.1, 0.5, 1.0, 3.0):
            x = expm(Acl * t) @ x0
            worst = max(worst, (x @ P @ x) / (x0 @ P @ x0) / np.exp(-rate * t))
    assert worst <= 1 + 1e-9
    assert worst >= 0.5  # the rate is not a loose bound: some direction nearly attains it


def test_unsaturated_method_has_no_limit_and_a_decay_rate() -> None:
    prob = load_problem(
        ROOT / "problems" / "example1.yaml", ["design.method=corollary5", "saturation=null"]
    )
    cert = design(prob).certificate
    assert cert is not None
    ro = readout(cert)
    assert all(i["u_max"] is None and i["saturation_possible"] is None for i in ro.inputs)
    assert ro.saturation_possible is None
    assert ro.decay_rate is not None and ro.decay_rate > 0


def test_design_json_has_the_status_key_and_still_verifies(tmp_path: Path) -> None:
    r = runner.invoke(app, ["design", str(ROOT / "problems" / "example1.yaml"), "--json"])
    assert r.exit_code == 0
    out = json.loads(r.stdout)
    assert next(iter(out)) == "status" and out["status"] == "feasible"
    assert out["readout"]["inputs"][0]["u_max"] == 0.3
    f = tmp_path / "c.json"
    f.write_text(r.stdout)
    v = runner.invoke(app, ["verify", str(f), "--quiet"])
    assert v.exit_code == 0, v.stderr


def test_design_report_prints_names_units_and_bounds(tmp_path: Path) -> None:
    r = runner.invoke(app, ["design", str(write(tmp_path, NAMED))])
    assert r.exit_code == 0, r.stderr
    assert "theta [rad]" in r.stdout
    assert "can saturate inside B" in r.stdout or "never saturates inside B" in r.stdout
    assert "active: B ⊆ S" in r.stdout or "active: none" in r.stdout


def test_certified_sentence_says_only_what_holds() -> None:
    from lmisafe.methods import all_methods, get_method

    t4 = get_method("theorem4")
    paper, exact = t4.certified_for("paper", 2), t4.certified_for("exact", 2)
    assert "p < 1" in paper and "at the level p itself" not in paper
    assert "at the level p itself" in exact and "p < 1" not in exact
    assert "time-varying" in paper and "converges to the origin" in paper
    nominal = t4.certified_for("paper", 1)
    assert "nominal system" in nominal and "simplex" not in nominal
    for m in all_methods():
        for form in m.formulations:
            one, many = m.certified_for(form, 1), m.certified_for(form, 3)
            assert one and many
            assert "simplex" not in one or isinstance(m.certified, str), m.name
    # the discrete methods too (their time variable is k)
    assert "nominal system" in get_method("dt-theorem4").certified_for("exact", 1)
    assert "alpha(k)" in get_method("dt-dilated").certified_for("exact", 2)
    # verify passes the certificate's own formulation and vertex count
    cert = design(load_problem(ROOT / "problems" / "example1.yaml")).certificate
    from lmisafe.checking.verify import verify_certificate

    claim = verify_certificate(cert).certified
    assert "nominal system" in claim and "p < 1" in claim  # example1: one vertex, paper


def test_cartpole_walkthrough_names_units_and_safety() -> None:
    """The README's walkthrough: the cart-pole with uncertain masses and a force limit."""
    from lmisafe.checking.certificate import Certificate
    from lmisafe.checking.verify import verify_certificate
    from lmisafe.studies.simulate import simulate
    from lmisafe.studies.trajectories import closed_loop_from_certificate

    prob = load_problem(ROOT / "problems" / "cartpole.yaml")
    assert prob.N == 4 and prob.notes  # 1/M: the four corners cover the box (a note)
    res = design(prob)
    assert res.feasible and res.certificate is not None
    cert = res.certificate
    assert verify_certificate(cert, exact=True).valid
    ro = readout(cert)
    assert [s["unit"] for s in ro.states] == ["m", "m/s", "rad", "rad/s"]
    theta = ro.states[2]["max_abs"]
    assert theta <= 0.35 * (1 + 1e-9)  # inside S: |theta| <= 0.35 rad
    assert ro.inputs[0]["name"] == "F" and ro.inputs[0]["saturation_possible"] is True
    rep = simulate(closed_loop_from_certificate(Certificate.of(cert)), samples=3, t_final=5.0)
    assert rep.safe and rep.runs


def test_simulate_names_the_states(tmp_path: Path) -> None:
    cert = design(load_problem(write(tmp_path, NAMED))).certificate
    f = tmp_path / "c.json"
    f.write_text(json.dumps(cert))
    r = runner.invoke(app, ["simulate", str(f), "--samples", "2", "--t-final", "2", "--json"])
    assert r.exit_code == 0, r.stderr
    assert json.loads(r.stdout)["states"][1] == {"name": "theta", "unit": "rad"}
    r = runner.invoke(app, ["simulate", str(f), "--samples", "2", "--t-final", "2"])
    assert "theta [rad] = " in r.stdout


def test_named_certificate_and_design_json_match_the_schema(tmp_path: Path) -> None:
    import jsonschema

    from lmisafe.checking.schema import certificate_schema

    validator = jsonschema.Draft202012Validator(certificate_schema())
    r = runner.invoke(app, ["design", str(write(tmp_path, NAMED)), "--json"])
    assert r.exit_code == 0
    doc = json.loads(r.stdout)  # status, readout and the names: all in the schema
    errors = [e.message for e in validator.iter_errors(doc)]
    assert not errors, errors
    doc["problem"]["states"][0]["colour"] = "red"
    assert list(validator.iter_errors(doc))


@pytest.mark.parametrize("method", ["hull", "hull-vertex"])
def test_readout_of_hull_barriers(method: str) -> None:
    """Over a convex hull (of every B(alpha) for hull-vertex) max |c x| is the largest over
    the pieces (a linear function's maximum over a hull is at a piece): the read-out equals
    that maximum computed piece by piece."""
    prob = load_problem(
        ROOT / "problems" / "example2.yaml",
        [
            f"design.method={method}",
            "design.formulation=exact",
            "design.objective=feasibility",
            "design.pieces=2",
        ],
    )
    cert = design(prob).certificate
    assert cert is not None
    ro = readout(cert)
    assert ro.kind == method
    pieces = np.asarray(cert["barrier"]["P_pieces"], dtype=float)
    flat = pieces.reshape(-1, 2, 2)
    for i, st in enumerate(ro.states):
        want = max(np.sqrt(np.linalg.inv(P)[i, i]) for P in flat)
        assert st["max_abs"] == pytest.approx(want, rel=1e-12)
    assert ro.decay_rate is None and "hull" in ro.decay_note
    assert len(ro.axes) == len(flat)
