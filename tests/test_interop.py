"""Interop: problems from python-control, certificates to MATLAB (scipy.io) and LaTeX, and
the notebook display."""

from __future__ import annotations

import json
from pathlib import Path

import control
import numpy as np
import pytest
import scipy.io
from typer.testing import CliRunner

import lmisafe
from lmisafe.checking.export import latex_matrix, to_latex
from lmisafe.cli.app import app
from lmisafe.errors import InputError

ROOT = Path(__file__).resolve().parent.parent
runner = CliRunner()


def _example2_vertices() -> list[control.StateSpace]:
    cert = json.loads((ROOT / "examples" / "example2-minimal.cert.json").read_text())
    C = np.eye(2)
    return [
        control.ss(v["A"], v["B"], C, np.zeros((2, 1)), states=["x", "v"], inputs=["F"])
        for v in cert["problem"]["system"]["vertices"]
    ]


def test_from_statespace_matches_the_problem_file() -> None:
    file_prob = lmisafe.load_problem(ROOT / "problems" / "example2.yaml")
    sys_prob = lmisafe.from_statespace(
        _example2_vertices(),
        u_max=file_prob.u_max,
        H=file_prob.H,
        h=file_prob.h,
        S=file_prob.S,
        s=file_prob.s,
        design={"method": "theorem4", "objective": "max-trace", "formulation": "paper"},
        solver={"name": "clarabel"},
    )
    assert [s.name for s in sys_prob.states] == ["x", "v"]
    assert [s.name for s in sys_prob.inputs] == ["F"]
    for a, b in zip(file_prob.A, sys_prob.A, strict=True):
        np.testing.assert_array_equal(a, b)
    ref = lmisafe.design(file_prob).certificate
    got = lmisafe.design(sys_prob).certificate
    assert ref is not None and got is not None
    np.testing.assert_allclose(got["controller"]["K"], ref["controller"]["K"], rtol=1e-6)


def test_from_statespace_discrete_systems_and_bad_input() -> None:
    d = control.ss([[0.5]], [[1.0]], [[1.0]], [[0.0]], dt=0.1)
    prob = lmisafe.from_statespace(d, h=0.1, s=1.0, u_max=1.0)
    assert prob.discrete and prob.time.step == 0.1
    assert prob.method.startswith("dt-")  # a discrete default method
    assert lmisafe.design(prob).feasible
    c = control.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]])
    with pytest.raises(InputError) as e:  # vertices of different kinds
        lmisafe.from_statespace([c, d], h=0.1, s=1.0)
    assert e.value.field == "systems[*].dt"
    with pytest.raises(InputError) as e:
        lmisafe.from_statespace([d.A], h=0.1, s=1.0)
    assert e.value.field == "systems[0]"
    for kwargs, fld in (({"u_max": "abc"}, "u_max"), ({"H": [[1, 2], [3]]}, "H")):
        with pytest.raises(InputError) as e:
            lmisafe.from_statespace(c, h=0.1, s=1.0, **kwargs)
        assert e.value.field == fld
    # default python-control labels (x[0], u[0]) are not taken as names
    plain = lmisafe.from_statespace(control.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]]), h=0.1, s=1.0)
    assert plain.states[0].name == "x1"


def test_export_mat_round_trips_and_latex(tmp_path: Path) -> None:
    src = ROOT / "examples" / "example2-minimal.cert.json"
    cert = json.loads(src.read_text())
    mat, tex = tmp_path / "c.mat", tmp_path / "c.tex"
    r = runner.invoke(app, ["export", str(src), "--mat", str(mat), "--latex", str(tex)])
    assert r.exit_code == 0, r.stderr
    d = scipy.io.loadmat(mat)
    np.testing.assert_array_equal(d["K"], np.atleast_2d(cert["controller"]["K"]))
    np.testing.assert_array_equal(d["P"], cert["barrier"]["P"])
    A = np.asarray([v["A"] for v in cert["problem"]["system"]["vertices"]])
    assert d["A"].shape == (2, 2, len(A))  # MATLAB's A(:, :, i)
    np.testing.assert_array_equal(d["A"][:, :, 1], A[1])
    assert str(d["method"][0]) == cert["method"]
    text = tex.read_text()
    assert text.count("\\begin{bmatrix}") == 4 and "K = " in text and "T = " in text
    # a level is not rounded across its threshold
    assert latex_matrix(0.999999) == "0.999999"
    assert "\\times 10^{-7}" in latex_matrix([[1.5e-7]])
    to_stdout = runner.invoke(app, ["export", str(src), "--latex", "-"])
    assert to_stdout.exit_code == 0 and to_stdout.stdout == to_latex(cert) == text


def test_export_refuses_a_rejected_certificate(tmp_path: Path) -> None:
    cert = json.loads((ROOT / "examples" / "example2-minimal.cert.json").read_text())
    cert["controller"]["K"] = [[0.0, 0.0]]
    f = tmp_path / "bad.json"
    f.write_text(json.dumps(cert))
    mat = tmp_path / "out.mat"
    r = runner.invoke(app, ["export", str(f), "--mat", str(mat)])
    assert r.exit_code == 1 and not mat.exists()
    assert "nothing exported" in r.stderr
    r = runner.invoke(app, ["export", str(f)])
    assert r.exit_code == 2


def test_notebook_display() -> None:
    res = lmisafe.design(lmisafe.load_problem(ROOT / "problems" / "example1.yaml"))
    html = res._repr_html_()
    assert "feasible" in html and "<table" in html and "certified:" in html
    rep = lmisafe.verify_certificate(res.certificate)
    assert "valid" in rep._repr_html_() and "(26) vertex 1" in rep._repr_html_()
