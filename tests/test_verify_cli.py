"""`lmisafe verify` on files: exit codes 0 / 1 / 2, --json / --quiet output, and the fast
(Typer-free) entry point giving the same results as the Typer command."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from lmisafe.cli.app import app
from lmisafe.cli.entry import _parse_verify, main

ROOT = Path(__file__).resolve().parent.parent
MINIMAL = ROOT / "examples" / "example2-minimal.cert.json"
runner = CliRunner()


def fast(args: list[str], capsys) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as ei:
        main(args)
    out = capsys.readouterr()
    return int(ei.value.code or 0), out.out, out.err


def typer_run(args: list[str]) -> tuple[int, str, str]:
    r = runner.invoke(app, args)
    return r.exit_code, r.stdout, r.stderr


def write(tmp_path: Path, name: str, text: str) -> str:
    f = tmp_path / name
    f.write_text(text)
    return str(f)


def cert_text(**changes) -> str:
    c = json.loads(MINIMAL.read_text())
    for path, value in changes.items():
        node = c
        *head, last = path.split("__")
        for k in head:
            node = node[k]
        node[last] = value
    return json.dumps(c)


@pytest.fixture
def files(tmp_path) -> dict[str, str]:
    good = MINIMAL.read_text()
    return {
        "valid": str(MINIMAL),
        "rejected": write(tmp_path, "k0.json", cert_text(controller__K=[[0.0, 0.0]])),
        "not-json": write(tmp_path, "x.json", "this is not json"),
        "truncated": write(tmp_path, "t.json", good[: len(good) // 2]),
        "nan": write(tmp_path, "nan.json", good.replace('"p": 0.69', '"p": NaN')),
        "huge": write(tmp_path, "huge.json", good.replace('"p": 0.69', '"p": 1e400')),
        "missing-key": write(tmp_path, "m.json", cert_text(multipliers={"G": [[0.0, 0.0]]})),
        "wrong-shape": write(tmp_path, "s.json", cert_text(barrier__P=[[1.7, 0.558]])),
        "unknown-method": write(tmp_path, "u.json", cert_text(method="theorem9")),
        "unknown-version": write(tmp_path, "v.json", cert_text(version=7)),
        "no-file": str(tmp_path / "absent.json"),
    }


EXPECTED = {
    "valid": 0,
    "rejected": 1,
    "not-json": 2,
    "truncated": 2,
    "nan": 2,
    "huge": 2,
    "missing-key": 2,
    "wrong-shape": 2,
    "unknown-method": 2,
    "unknown-version": 2,
    "no-file": 2,
}


@pytest.mark.parametrize("case", sorted(EXPECTED))
def test_exit_codes_fast_and_typer_agree(case, files, capsys):
    for extra in ([], ["--exact"]):
        args = ["verify", files[case], "--quiet", *extra]
        code, out, err = fast(args, capsys)
        assert code == EXPECTED[case], (case, extra, err)
        t_code, t_out, t_err = typer_run(args)
        assert t_code == code, (case, t_err)
        assert out == t_out == ""
        if code == 2:
            assert err.startswith("error: ") and files[case] in err
            assert t_err.strip() == err.strip()
        if code == 1:  # the failing condition and its margin are named
            assert "(26) vertex" in err and "min eig" in err


def test_json_report_same_from_both_entry_points(files, capsys):
    for case in ("valid", "rejected"):
        for extra in ([], ["--exact"]):
            args = ["verify", files[case], "--json", *extra]
            code, out, _ = fast(args, capsys)
            t_code, t_out, _ = typer_run(args)
            assert code == t_code == EXPECTED[case]
            rep = json.loads(out)
            assert rep == json.loads(t_out)
            assert rep["valid"] is (case == "valid")
            assert rep["mode"] == ("exact" if extra else "float")
            assert {c["status"] for c in rep["conditions"]} <= {
                "pass",
                "fail",
                "inconclusive",
                "proved",
                "violated",
            }
            assert {s["check"] for s in rep["slacks"]} >= {"I ⊆ B", "B ⊆ S", "B ⊆ D_u input 1"}


def test_json_on_malformed_file_is_still_json(files, capsys):
    code, out, err = fast(["verify", files["missing-key"], "--json"], capsys)
    assert code == 2 and err.startswith("error: ")
    rep = json.loads(out)
    assert rep["status"] == "malformed" and rep["valid"] is False
    assert rep["field"] == "multipliers.T"


def test_table_output(files, capsys):
    code, out, _ = fast(["verify", files["valid"], "--exact"], capsys)
    assert code == 0
    assert "proved" in out and "(26) vertex 8" in out and "certified:" in out
    assert "slacks" in out and "B ⊆ D_u input 1" in out
    code, out, _ = fast(["verify", files["rejected"]], capsys)
    assert code == 1 and "fail" in out and "certificate rejected (float)" in out


def test_parse_verify_only_takes_the_plain_forms():
    assert _parse_verify(["verify", "c.json", "-q", "--exact"]) == (
        Path("c.json"),
        {"quiet": True, "exact": True},
    )
    for other in (
        ["verify"],
        ["verify", "a", "b"],
        ["verify", "--help"],
        ["verify", "c", "-x"],
        ["design", "p.yaml"],
        [],
    ):
        assert _parse_verify(other) is None


def test_help_and_other_verbs_fall_through_to_typer():
    out = subprocess.run(
        [sys.executable, "-m", "lmisafe", "verify", "--help"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert out.returncode == 0 and "--exact" in out.stdout
    out = subprocess.run(
        [sys.executable, "-m", "lmisafe", "verify", str(MINIMAL), "--exact", "-q"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert out.returncode == 0 and out.stdout == ""


def test_float_rounding_is_not_a_rejection(tmp_path, capsys):
    """Issue 26: a certificate that float rounding cannot decide was exit 1 ("rejected") from
    `lmisafe verify` although design had called it verified and --exact proved it.  Now the
    default decides the open condition exactly (exit 0, mode float+exact), and --float-only
    keeps the old check but says undecided (exit 3), on both entry points."""
    # p a hair above 3.23 * 0.16: (22) holds by 1e-16, within float rounding
    f = write(
        tmp_path, "tight.json", cert_text(barrier__p=0.5168000000000001, problem__initial__h=0.16)
    )
    c = json.loads(Path(f).read_text())
    c["multipliers"]["sigma2"] = 3.23
    Path(f).write_text(json.dumps(c))
    for run in (lambda a: fast(a, capsys), typer_run):
        code, out, _ = run(["verify", f, "--json"])
        assert code == 0, out
        rep = json.loads(out)
        assert rep["mode"] == "float+exact" and rep["valid"] is True
        code, out, _ = run(["verify", f, "--json", "--float-only"])
        assert code == 3, out
        assert json.loads(out)["status"] == "inconclusive"
        code, _, _ = run(["verify", f, "-q", "--exact"])
        assert code == 0
    code, _, _ = typer_run(["verify", f, "--exact", "--float-only"])
    assert code == 2
    code, _, err = fast(["verify", f, "--exact", "--float-only"], capsys)
    assert code == 2 and "--float-only" in err
