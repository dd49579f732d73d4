"""`lmisafe import --mat` (lmisafe.model.matfile): the inverse of `export --mat` on the
problem's fields, round-trip tested on the bundled problems, and MATLAB's own layouts."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import scipy.io
from typer.testing import CliRunner

import lmisafe
from lmisafe.checking.export import to_mat_dict
from lmisafe.cli.app import app
from lmisafe.errors import InputError
from lmisafe.model.bundled import bundled_examples
from lmisafe.model.loading import problem_text, read_problem_dict
from lmisafe.model.matfile import mat_problem_dict, read_mat, read_mat_problem

ROOT = Path(__file__).resolve().parent.parent
runner = CliRunner()

# every bundled problem (a loop's output and dynamic controller included)
ROUND_TRIP = [e.name for e in bundled_examples() if e.kind == "problem"]


def _same_problem(a: lmisafe.Problem, b: lmisafe.Problem) -> None:
    assert len(a.A) == len(b.A)
    for x, y in zip(a.A + a.B, b.A + b.B, strict=True):
        np.testing.assert_array_equal(x, y)  # binary-equal: the .mat holds doubles
    np.testing.assert_array_equal(a.H, b.H)
    np.testing.assert_array_equal(a.S, b.S)
    assert (a.h, a.s, a.S_given) == (b.h, b.s, b.S_given)
    assert (a.initial_polytope is None) == (b.initial_polytope is None)
    if a.initial_polytope is not None:
        assert a.initial_polytope.to_dict() == b.initial_polytope.to_dict()
    assert (a.safe_faces is None) == (b.safe_faces is None)
    if a.safe_faces is not None:
        assert a.safe_faces.to_dict() == b.safe_faces.to_dict()
    if a.u_max is None:
        assert b.u_max is None
    else:
        np.testing.assert_array_equal(a.u_max, b.u_max)
    assert [s.name for s in a.states] == [s.name for s in b.states]
    assert [s.name for s in a.inputs] == [s.name for s in b.inputs]
    assert (a.time.kind, a.time.step) == (b.time.kind, b.time.step)
    assert (a.loop is None) == (b.loop is None)
    if a.loop is not None:
        assert a.loop.to_dict() == b.loop.to_dict()


@pytest.mark.parametrize("name", ROUND_TRIP)
def test_export_then_import_gives_the_problem_back(name: str, tmp_path: Path) -> None:
    prob = lmisafe.load_problem(ROOT / "problems" / f"{name}.yaml")
    # the document export --mat reads: a certificate's problem, method and formulation
    doc = {"problem": prob.to_dict(), "method": prob.method, "formulation": prob.formulation}
    if prob.K is not None:
        doc["controller"] = {"K": prob.K.tolist()}
    mat = tmp_path / "p.mat"
    scipy.io.savemat(mat, to_mat_dict(doc), oned_as="column")
    gain = prob.K is not None and prob.loop is None
    data = read_mat_problem(mat, gain=gain)
    back = lmisafe.problem_from_dict(data, str(mat))
    _same_problem(prob, back)
    if gain:
        np.testing.assert_array_equal(back.K, prob.K)
        assert back.method == prob.method  # the default rule picks the analysis method
    else:
        assert (back.method, back.formulation) == (prob.method, prob.formulation)
    # and the YAML written re-reads to the same numbers
    yml = tmp_path / "p.yaml"
    yml.write_text(problem_text(data))
    _same_problem(prob, lmisafe.load_problem(yml))


def test_cli_design_export_import_design(tmp_path: Path) -> None:
    """The verbs end to end: a design, its .mat, the imported problem designs to the same K."""
    cert, mat, yml, cert2 = (tmp_path / f for f in ("a.json", "a.mat", "a.yaml", "b.json"))
    src = ROOT / "problems" / "example2.yaml"
    assert runner.invoke(app, ["design", str(src), "-q", "--out", str(cert)]).exit_code == 0
    assert runner.invoke(app, ["export", str(cert), "--mat", str(mat), "-q"]).exit_code == 0
    res = runner.invoke(app, ["import", "--mat", str(mat), "--out", str(yml)])
    assert res.exit_code == 0, res.output
    assert read_problem_dict(yml)["design"] == {"method": "theorem4", "formulation": "paper"}
    assert runner.invoke(app, ["design", str(yml), "-q", "--out", str(cert2)]).exit_code == 0
    assert runner.invoke(app, ["verify", str(cert2), "-q"]).exit_code == 0
    import json

    k1 = json.loads(cert.read_text())["controller"]["K"]
    k2 = json.loads(cert2.read_text())["controller"]["K"]
    np.testing.assert_allclose(k2, k1, rtol=1e-6)


def test_anti_windup_gain_round_trip(tmp_path: Path) -> None:
    """A designed anti-windup gain Ec: imported as the design problem it came from, or (with
    --gain) as the loop as implemented, whose analysis certifies the exported Ec."""
    cert, mat, yml = tmp_path / "aw.json", tmp_path / "aw.mat", tmp_path / "aw.yaml"
    src = ROOT / "problems" / "pi-windup.yaml"
    aw = ["--set", "anti_windup={Ec: design}"]
    res = runner.invoke(app, ["design", str(src), *aw, "-q", "--out", str(cert)])
    assert res.exit_code == 0, res.output
    assert runner.invoke(app, ["export", str(cert), "--mat", str(mat), "-q"]).exit_code == 0
    Ec = scipy.io.loadmat(mat)["Ec"]
    assert runner.invoke(app, ["import", "--mat", str(mat), "--out", str(yml), "-q"]).exit_code == 0
    same = lmisafe.load_problem(yml)
    assert same.method == lmisafe.load_problem(src, [aw[1]]).method
    assert read_problem_dict(yml)["anti_windup"] == {"Ec": "design"}
    assert (
        runner.invoke(
            app, ["import", "--mat", str(mat), "--out", str(yml), "--gain", "-q"]
        ).exit_code
        == 0
    )
    given = lmisafe.load_problem(yml)
    np.testing.assert_array_equal(given.loop.Ec, Ec)
    assert not given.loop.Ec_design and given.method != same.method
    assert lmisafe.design(given).feasible  # the exported Ec, analysed


def test_matlab_layouts(tmp_path: Path) -> None:
    """What a MATLAB user writes: a 2-D A (one vertex: MATLAB drops the trailing singleton
    dimension), names as a char matrix, no H or S (the identity), integer-typed numbers."""
    mat = tmp_path / "m.mat"
    scipy.io.savemat(
        mat,
        {
            "A": np.array([[0.0, 1.0], [-2.0, -3.0]]),
            "B": np.array([[0.0], [1.0]]),
            "h": 1,
            "s": np.int32(4),
            "u_max": 2.0,
            "states_names": np.array(["pos", "vel"]),
            "P": np.eye(2),  # a certificate's variable: ignored
        },
    )
    data = read_mat_problem(mat)
    prob = lmisafe.problem_from_dict(data, str(mat))
    assert len(prob.A) == 1 and prob.n_x == 2
    np.testing.assert_array_equal(prob.H, np.eye(2))
    assert (prob.h, prob.s) == (1.0, 4.0)
    np.testing.assert_array_equal(prob.u_max, [2.0])
    assert [s.name for s in prob.states] == ["pos", "vel"]
    assert data["name"] == "m"


def test_vertices_as_pages() -> None:
    A = np.stack([np.eye(2) * k for k in (1.0, 2.0, 3.0)], axis=2)  # A(:, :, i) = i I
    B = np.ones((2, 1, 3))
    data = mat_problem_dict({"A": A, "B": B, "h": 1.0, "s": 2.0})
    assert [v["A"][0][0] for v in data["system"]["vertices"]] == [1.0, 2.0, 3.0]


@pytest.mark.parametrize(
    ("variables", "field", "text"),
    [
        ({"B": np.ones((2, 1)), "h": 1.0, "s": 1.0}, "A", "a variable A"),
        ({"A": np.eye(2), "B": np.ones((2, 1)), "s": 1.0}, "h", "a variable h"),
        (
            {"A": np.eye(2), "B": np.ones((2, 1)), "h": 1.0, "Ac": np.eye(1), "Bc": np.ones(1)},
            "Cc",
            "Ac, Bc, Cc and Dc together",
        ),
        (
            {"A": np.eye(2), "B": np.ones((2, 1)), "h": 1.0, "safe_F": np.eye(2)},
            "safe_g",
            "safe_F and safe_g together",
        ),
        (
            {"A": np.ones((2, 2, 3)), "B": np.ones((2, 1, 2)), "h": 1.0, "s": 1.0},
            "B",
            "3 pages B(:, :, i)",
        ),
        ({"A": np.ones((2, 2, 1, 1, 2)), "B": np.ones((2, 1)), "h": 1.0, "s": 1.0}, "A", "3-D"),
        ({"A": np.array(["x"]), "B": np.ones((2, 1)), "h": 1.0, "s": 1.0}, "A", "real numbers"),
        ({"A": np.eye(2), "B": np.ones((2, 1)), "h": np.ones(2), "s": 1.0}, "h", "a number"),
    ],
)
def test_bad_variables_name_the_field(variables: dict, field: str, text: str) -> None:
    with pytest.raises(InputError) as e:
        mat_problem_dict(variables, source="f.mat")
    assert e.value.source == "f.mat" and e.value.field == field
    assert text in str(e.value)


def test_bad_files_exit_2(tmp_path: Path) -> None:
    bad = tmp_path / "bad.mat"
    bad.write_bytes(b"not a mat file at all" * 10)
    with pytest.raises(InputError, match=r"not a readable \.mat file"):
        read_mat(bad)
    with pytest.raises(InputError, match="file not found"):
        read_mat(tmp_path / "missing.mat")
    # a shape error is build_problem's, naming the .mat file
    mat = tmp_path / "shape.mat"
    scipy.io.savemat(mat, {"A": np.eye(2), "B": np.ones((3, 1)), "h": 1.0, "s": 1.0})
    res = runner.invoke(app, ["import", "--mat", str(mat), "--out", str(tmp_path / "o.yaml")])
    assert res.exit_code == 2
    assert "shape.mat" in res.output and "system.vertices[0].B" in res.output
    assert not (tmp_path / "o.yaml").exists()
