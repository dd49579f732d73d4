"""The CLI through Typer's CliRunner: exit codes, --json, --out, --quiet."""

from __future__ import annotations

import json
import subprocess
import sys

from typer.testing import CliRunner

from lmisafe.cli.app import app

runner = CliRunner()


def test_design_summary_and_out(tmp_path, problems_dir):
    out = tmp_path / "c.json"
    r = runner.invoke(app, ["design", str(problems_dir / "example2.yaml"), "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert "P = W^-1" in r.output and "1.5953" in r.output
    cert = json.loads(out.read_text())
    assert cert["format"] == "lmisafe-certificate" and cert["version"] == 1
    for key in (
        "method",
        "objective",
        "problem",
        "controller",
        "barrier",
        "multipliers",
        "variables",
        "margins",
        "solver",
        "lmisafe_version",
    ):
        assert key in cert
    assert {"G", "T", "sigma1", "sigma2"} <= set(cert["multipliers"])
    assert {"W", "Y", "Z", "R"} <= set(cert["variables"])
    assert all(m["status"] == "pass" for m in cert["margins"])
    assert not list(tmp_path.glob(".*.tmp"))


def test_design_json_only_on_stdout(problems_dir):
    r = runner.invoke(app, ["design", str(problems_dir / "example1.yaml"), "--json"])
    assert r.exit_code == 0
    cert = json.loads(r.stdout)
    assert cert["method"] == "theorem4"


def test_infeasible_exit_1_no_file(tmp_path, problems_dir):
    out = tmp_path / "c.json"
    r = runner.invoke(
        app,
        [
            "design",
            str(problems_dir / "example1.yaml"),
            "--set",
            "initial.h=0.70",
            "--out",
            str(out),
            "--quiet",
        ],
    )
    assert r.exit_code == 1
    assert not out.exists()


def test_certificate_round_trip(tmp_path, problems_dir, example1_cert):
    f = tmp_path / "c.json"
    from lmisafe.checking.certificate import (
        atomic_write_text,
        certificate_to_json,
        read_certificate,
    )

    atomic_write_text(f, certificate_to_json(example1_cert))
    back = read_certificate(f)
    assert back == json.loads(json.dumps(example1_cert))
    r = runner.invoke(app, ["verify", str(f)])
    assert r.exit_code == 0, r.output
    r = runner.invoke(app, ["verify", str(f), "--exact", "--json"])
    assert r.exit_code == 0 and json.loads(r.stdout)["valid"] is True


def test_method_and_solver_options(problems_dir):
    r = runner.invoke(
        app,
        [
            "design",
            str(problems_dir / "example2.yaml"),
            "--method",
            "corollary5",
            "--objective",
            "feasibility",
            "--json",
        ],
    )
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["method"] == "corollary5"
    r = runner.invoke(app, ["design", str(problems_dir / "example2.yaml"), "--method", "x"])
    assert r.exit_code == 2


def test_help_does_not_import_cvxpy():
    code = (
        "import sys; from lmisafe.cli.app import app; "
        "from typer.testing import CliRunner; CliRunner().invoke(app, ['--help']); "
        "import lmisafe.checking.verify; print('cvxpy' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_python_dash_m(problems_dir):
    out = subprocess.run(
        [sys.executable, "-m", "lmisafe", "--help"], capture_output=True, text=True
    )
    assert out.returncode == 0 and "design" in out.stdout


def test_compare_prints_a_table(problems_dir):
    # the rich (non-JSON) rendering of compare: every variant appears with a verdict
    r = runner.invoke(app, ["compare", str(problems_dir / "nominal.yaml")])
    assert r.exit_code == 0, r.output
    assert "corollary5" in r.output and "exact" in r.output and "feasible" in r.output
