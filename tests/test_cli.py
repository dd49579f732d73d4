"""The CLI through Typer's CliRunner: exit codes, --json, --out, --quiet; bad outputs are
exit 2 *before* any work, ambiguous JSON is refused, simulation/plot options are bounded."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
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


def test_infeasible_exit_1_writes_the_proof(tmp_path, problems_dir):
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
    # what --out holds after "infeasible" is the proof, not a barrier certificate
    doc = json.loads(out.read_text())
    assert doc["kind"] == "infeasibility" and "controller" not in doc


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


# --------------------------------------------------------------------------- contracts


@pytest.fixture
def cert_file(tmp_path, example1_cert):
    f = tmp_path / "c.json"
    f.write_text(json.dumps(example1_cert))
    return f


def test_out_directory_is_bad_input_for_every_verb(tmp_path, problems_dir, cert_file):
    ex1 = str(problems_dir / "example1.yaml")
    d = tmp_path / "adir"
    d.mkdir()
    cases = [
        ["design", ex1, "--out", str(d)],
        ["sweep", ex1, "--param", "initial.h", "--values", "0.1,0.2", "--out", str(d) + ".csv"],
        ["simulate", str(cert_file), "--out", str(d)],
        ["plot", str(cert_file), "-o", str(tmp_path / "missing" / "x.png")],
    ]
    (tmp_path / "adir.csv").mkdir()
    for args in cases:
        r = runner.invoke(app, args)
        assert r.exit_code == 2, (args, r.output)
        assert "--out" in r.output and "Traceback" not in r.output


def test_sweep_certs_dir_parent_must_exist(tmp_path, problems_dir):
    target = str(tmp_path / "nope" / "certs")  # the sweep may create certs/, not nope/
    args = ["sweep", str(problems_dir / "example1.yaml"), "--param", "initial.h"]
    r = runner.invoke(app, [*args, "--values", "0.1", "--certs", target])
    assert r.exit_code == 2, r.output


def test_duplicate_json_keys_refused(tmp_path, example1_cert):
    text = json.dumps(example1_cert)
    f = tmp_path / "dup.json"
    f.write_text(text[:-1] + ', "method": "corollary5"}')
    r = runner.invoke(app, ["verify", str(f)])
    assert r.exit_code == 2 and "duplicate key" in r.output


@pytest.mark.parametrize(
    "args",
    [
        ["simulate", "{c}", "--seed", "-1"],
        ["simulate", "{c}", "--samples", "100000000"],
        ["simulate", "{c}", "--t-final", "1e300"],
        ["plot", "{c}", "-o", "{d}/x.png", "--trajectories", "2", "--t-final", "-1"],
    ],
)
def test_simulation_options_bounded(tmp_path, cert_file, args):
    args = [a.format(c=cert_file, d=tmp_path) for a in args]
    r = runner.invoke(app, args)
    assert r.exit_code == 2, r.output
    assert not (tmp_path / "x.png").exists()


def test_unsaturated_method_on_saturated_problem_warns_even_quiet(problems_dir):
    r = runner.invoke(
        app, ["design", str(problems_dir / "example1.yaml"), "--method", "corollary5", "--quiet"]
    )
    assert r.exit_code == 0
    assert "saturation limits are not used" in r.stderr


def test_strict_not_fooled_by_zeros_at_rational_test_points(tmp_path):
    """An entry equal to its corner values at t = 1/4, 1/2, 3/4 but not elsewhere: the
    irrational test fractions catch it."""
    f = tmp_path / "h.yaml"
    f.write_text(
        "name: h\nsystem:\n  parameters: {m: [0, 1]}\n"
        '  A: [[0, 1], ["-1 + 1000*sqrt((m*(m-0.25)*(m-0.5)*(m-0.75)*(m-1))**2)", -1]]\n'
        "  B: [[0], [1]]\ninitial: {H: [[1, 0], [0, 1]], h: 0.1}\n"
        "safe: {S: [[1, 0], [0, 1]], s: 1}\n"
    )
    r = runner.invoke(app, ["design", str(f), "--strict", "--quiet"])
    assert r.exit_code == 2 and "not affine in m" in r.output


@pytest.mark.parametrize(
    "args",
    [
        ["design", "{ex1}", "--set", "initial.h=abc", "--json"],
        ["sweep", "{ex1}", "--param", "initial.hh", "--values", "0.1", "--json"],
        ["compare", "{ex1}", "--set", "safe.s=-1", "--json"],
        ["simulate", "{missing}", "--json"],
    ],
)
def test_json_mode_bad_input_still_prints_one_json_object(tmp_path, problems_dir, args):
    args = [
        a.format(ex1=problems_dir / "example1.yaml", missing=tmp_path / "no.json") for a in args
    ]
    r = runner.invoke(app, args)
    assert r.exit_code == 2, r.output
    d = json.loads(r.stdout)
    assert d["status"] == "bad-input" and d["exit_code"] == 2 and d["message"]


# --------------------------------------------------------------------------- hostile paths


@pytest.mark.parametrize(
    "setting",
    ["saturation.u_max[²]=0.3", "²=1", "initial.h=" + "9" * 5000],
    ids=["superscript-index", "superscript-key", "5000-digit-int"],
)
def test_odd_set_values_are_bad_input_with_one_json_object(problems_dir, setting):
    r = runner.invoke(
        app, ["design", str(problems_dir / "example1.yaml"), "--set", setting, "--json"]
    )
    assert r.exit_code == 2, r.output
    doc = json.loads(r.stdout)
    assert doc["status"] == "bad-input" and doc["source"] == "--set"


def test_special_files_are_refused_for_reading_and_writing(problems_dir, tmp_path):
    import os

    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    r = runner.invoke(app, ["verify", str(fifo)])  # would block forever on a read
    assert r.exit_code == 2 and "FIFO" in r.output
    r = runner.invoke(app, ["verify", "/dev/zero"])  # would read until MemoryError
    assert r.exit_code == 2 and "character device" in r.output
    link = tmp_path / "link.json"
    link.symlink_to(tmp_path / "elsewhere.json")
    for target in (fifo, link):
        r = runner.invoke(
            app, ["design", str(problems_dir / "example2.yaml"), "-q", "--out", str(target)]
        )
        assert r.exit_code == 2, r.output
        assert "regular file" in r.output
    assert link.is_symlink() and not (tmp_path / "elsewhere.json").exists()
    long_name = tmp_path / ("a" * 300 + ".json")
    r = runner.invoke(
        app, ["design", str(problems_dir / "example2.yaml"), "--json", "--out", str(long_name)]
    )
    assert r.exit_code == 2 and json.loads(r.stdout)["field"] == "--out"


def test_full_disk_keeps_the_old_file(problems_dir, tmp_path, monkeypatch):
    import errno
    import os

    out = tmp_path / "c.json"
    out.write_text("old")

    def full(fd):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(os, "fsync", full)
    r = runner.invoke(
        app, ["design", str(problems_dir / "example2.yaml"), "--json", "--out", str(out)]
    )
    assert r.exit_code == 2, r.output
    doc = json.loads(r.stdout)
    assert doc["field"] == "--out" and "space" in doc["expected"]
    assert out.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["c.json"]  # no temporary file left


def _fast(args, capsys):
    from lmisafe.cli.entry import main

    with pytest.raises(SystemExit) as ei:
        main(args)
    out = capsys.readouterr()
    return int(ei.value.code or 0), out.out, out.err


@pytest.mark.parametrize(
    "extra,code",
    [
        (["--json"], 0),
        (["--json", "--set", "initial.h=0.9"], 1),  # proved infeasible
        (["--json", "--set", "initial.h=abc"], 2),
        (["--json", "--objective", "max-h", "--method", "theorem4"], 0),
        (["--json", "-q", "--set", "design.formulation=exact", "--set", "initial.h=0.2"], 0),
    ],
)
def test_design_fast_path_gives_what_the_typer_command_gives(problems_dir, capsys, extra, code):
    """Issue 26: ``design FILE`` with its usual options runs without Typer (start-up of a
    shell loop over h); the same exit code and the same JSON as the Typer command."""
    from lmisafe.cli.entry import _parse_design

    args = ["design", str(problems_dir / "example2.yaml"), *extra]
    assert _parse_design(args) is not None  # the fast path takes these
    f_code, f_out, _ = _fast(args, capsys)
    r = runner.invoke(app, args)
    assert f_code == r.exit_code == code, (f_out, r.output)
    a, b = json.loads(f_out), json.loads(r.stdout)
    for d in (a, b):  # times differ run to run
        d.pop("solver", None)
        for att in d.get("attempts", []):
            for key in ("wall_time", "solve_time", "compile_time"):
                att.pop(key, None)
    assert a == b


def test_design_fast_path_leaves_everything_else_to_typer():
    from lmisafe.cli.entry import _parse_design

    for args in (
        ["design", "--help"],
        ["design", "p.yaml", "--out=x.json"],
        ["design", "p.yaml", "--out"],
        ["design", "p.yaml", "--unknown"],
        ["design", "a.yaml", "b.yaml"],
        ["design", "p.yaml", "--out", "a", "--out", "b"],
        ["verify", "c.json"],
    ):
        assert _parse_design(args) is None, args
    path, opts = _parse_design(
        ["design", "p.yaml", "-o", "c.json", "--set", "a=1", "--set", "b=2", "-q"]
    )
    assert str(path) == "p.yaml" and opts["sets"] == ["a=1", "b=2"] and opts["quiet"]
