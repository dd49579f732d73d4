"""Regressions from the adversarial review of session 4 (each failed before its fix)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
from typer.testing import CliRunner

from lmisafe.checking.readout import readout
from lmisafe.cli.app import app
from lmisafe.methods.loading import load_problem
from lmisafe.studies.design import design

ROOT = Path(__file__).resolve().parent.parent
P = ROOT / "problems"
runner = CliRunner()


def test_explain_on_a_method_without_max_h_keeps_the_certificate(tmp_path: Path) -> None:
    out = tmp_path / "t3.json"
    r = runner.invoke(
        app, ["design", str(P / "example2-theorem3.yaml"), "--explain", "--json", "--out", str(out)]
    )
    assert r.exit_code == 0, r.stderr
    doc = json.loads(r.stdout)
    h_row = next(m for m in doc["explain"]["moves"] if m["field"] == "initial.h")
    assert h_row["factor"] is None and "no max-h objective" in h_row["note"]
    assert out.exists() and json.loads(out.read_text())["method"] == "theorem3"


def test_readout_reads_the_verified_w_not_the_informational_copies() -> None:
    prob = load_problem(
        P / "example2.yaml",
        ["design.method=hull", "design.formulation=exact", "design.objective=feasibility"],
    )
    cert = design(prob).certificate
    assert cert is not None
    honest = readout(cert)
    tampered = json.loads(json.dumps(cert))
    tampered["barrier"]["P_pieces"] = (np.asarray(cert["barrier"]["P_pieces"]) * 0.01).tolist()
    assert readout(tampered).states == honest.states


def test_discrete_decay_rate_is_a_contraction_factor(tmp_path: Path) -> None:
    prob = load_problem(P / "example1-dt.yaml", ["saturation.u_max=50"])
    cert = design(prob).certificate
    assert cert is not None
    ro = readout(cert)
    assert ro.decay_rate is not None and 0 < ro.decay_rate < 1
    assert "per step" in ro.decay_note
    Pm = np.asarray(cert["barrier"]["P"])
    K = np.asarray(cert["controller"]["K"])
    v = cert["problem"]["system"]["vertices"][0]
    Acl = np.asarray(v["A"]) + np.asarray(v["B"]) @ K
    x = np.random.default_rng(0).standard_normal((200, 2))
    ratio = np.einsum("ij,jk,ik->i", x @ Acl.T, Pm, x @ Acl.T) / np.einsum("ij,jk,ik->i", x, Pm, x)
    assert ratio.max() <= ro.decay_rate * (1 + 1e-9)


def test_plain_string_names_in_a_certificate(tmp_path: Path) -> None:
    cert = design(load_problem(P / "example1.yaml")).certificate
    cert["problem"]["states"] = ["a", "b"]
    f = tmp_path / "c.json"
    f.write_text(json.dumps(cert))
    r = runner.invoke(app, ["verify", str(f), "--json"])
    assert r.exit_code == 0 and json.loads(r.stdout)["readout"]["states"][0]["name"] == "a"
    r = runner.invoke(app, ["export", str(f), "--mat", str(tmp_path / "c.mat")])
    assert r.exit_code == 0, r.stderr


def test_usage_errors_with_json_still_print_one_object() -> None:
    cmd = [sys.executable, "-m", "lmisafe", "design", str(P / "example1.yaml"), "--json", "--bogus"]
    out = subprocess.run(cmd, capture_output=True, text=True)
    assert out.returncode == 2
    doc = json.loads(out.stdout)
    assert doc["status"] == "bad-input" and "--bogus" in doc["message"]


def test_export_and_design_refuse_overwriting_their_input(tmp_path: Path) -> None:
    src = tmp_path / "c.json"
    src.write_text((ROOT / "examples" / "example2-minimal.cert.json").read_text())
    r = runner.invoke(app, ["export", str(src), "--latex", str(src)])
    assert r.exit_code == 2 and json.loads(src.read_text())["format"] == "lmisafe-certificate"
    r = runner.invoke(
        app, ["export", str(src), "--mat", str(tmp_path / "x"), "--latex", str(tmp_path / "x")]
    )
    assert r.exit_code == 2
    prob = tmp_path / "p.yaml"
    prob.write_text((P / "example1.yaml").read_text())
    r = runner.invoke(app, ["design", str(prob), "--out", str(prob)])
    assert r.exit_code == 2 and prob.read_text().startswith("#")


def test_export_refuses_an_infeasibility_certificate(tmp_path: Path) -> None:
    proof = tmp_path / "inf.json"
    r = runner.invoke(
        app, ["design", str(P / "example1.yaml"), "--set", "initial.h=0.8", "--out", str(proof)]
    )
    assert r.exit_code == 1 and proof.exists()
    r = runner.invoke(app, ["export", str(proof), "--mat", str(tmp_path / "inf.mat")])
    assert r.exit_code == 2 and not (tmp_path / "inf.mat").exists()
    assert "infeasibility" in r.stderr


def test_output_path_errors_name_their_option(tmp_path: Path) -> None:
    src = str(ROOT / "examples" / "example2-minimal.cert.json")
    for option in ("--latex", "--mat"):
        r = runner.invoke(app, ["export", src, option, str(tmp_path / "no" / "x")])
        assert r.exit_code == 2 and f"{option}:" in r.stderr


def test_explain_stops_when_every_probe_fails() -> None:
    from lmisafe.studies.explain import FAILED_STOP, explain

    prob = load_problem(P / "example1.yaml", ["solver.time_limit=1e-6"])
    why = explain(prob, feasible=False)
    scaled = [m for m in why.moves if m.field != "initial.h"]
    assert scaled and all(m.factor is None and m.solves == FAILED_STOP for m in scaled)
    assert all("failed numerically" in m.note for m in scaled)
