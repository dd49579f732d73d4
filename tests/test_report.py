"""Reports that script well: sweep output, rounded values, "none", the solver line, help
text, and the verify table's columns (issue: results an engineer can read and use)."""

from __future__ import annotations

import json
import re
from pathlib import Path

from typer.testing import CliRunner

from lmisafe.checking.verify import ConditionResult
from lmisafe.cli.app import app, unwrap_help
from lmisafe.cli.report import _checked, _source, solver_line, sweep_summary
from lmisafe.status import Status
from lmisafe.studies.sweep import decimals

ROOT = Path(__file__).resolve().parent.parent
EX1 = str(ROOT / "problems" / "example1.yaml")
runner = CliRunner()


def test_bisection_values_are_rounded_to_the_resolution() -> None:
    r = runner.invoke(
        app,
        ["sweep", EX1, "--param", "initial.h", "--bisect", "0.5:0.9", "--tol", "1e-3", "--json"],
    )
    assert r.exit_code == 0, r.stderr
    out = json.loads(r.stdout)
    d = decimals(1e-3)
    assert d == 4
    for probe in out["probes"]:
        v = probe["value"]
        assert v == round(v, d), v  # the value solved is the value shown
        assert len(repr(v).split(".")[-1]) <= d
    assert out["lower"] is not None and 0.69 < out["lower"] < 0.6927


def test_piped_sweep_prints_csv_unless_out_is_given(tmp_path: Path) -> None:
    args = ["sweep", EX1, "--param", "initial.h", "--values", "0.6,0.7"]
    piped = runner.invoke(app, args)
    assert piped.exit_code == 0
    assert piped.stdout.splitlines()[0].startswith("value,status,solver_objective")
    f = tmp_path / "h.csv"
    to_file = runner.invoke(app, [*args, "--out", str(f)])
    assert to_file.exit_code == 0 and to_file.stdout == ""
    assert f.read_text().splitlines()[0].startswith("value,status")


def test_summaries_say_none() -> None:
    class Grid:
        rows = ()
        boundary = (0.65, None)
        path, path_reason, contradictions = "parameter", "why", []

        def to_dict(self) -> dict:
            return {"counts": {"feasible": 1, "infeasible": 0, "implied": 0, "failed": 0}}

    text = sweep_summary(Grid())
    assert "first infeasible none" in text and "None" not in text


def test_solver_line_names_the_producer_and_the_first_choice() -> None:
    fallback = {
        "name": "scs",
        "status": "optimal",
        "auto": True,
        "solve_time": 0.01,
        "attempts": [{"solver": "clarabel"}, {"solver": "scs"}],
    }
    line = solver_line(fallback)
    assert line.startswith("solver: scs") and "fallback after clarabel" in line
    assert "solver.name auto" in line
    first = solver_line(fallback | {"name": "clarabel", "attempts": [{"solver": "clarabel"}]})
    assert "the first choice (solver.name auto)" in first


def test_help_text_paragraphs_are_unwrapped() -> None:
    text = unwrap_help("First line\n    continues here.\n\n    Second\n    paragraph.")
    assert text == "First line continues here.\n\nSecond paragraph."
    for info in app.registered_commands:
        assert info.help is not None
        assert all("\n" not in p for p in info.help.split("\n\n")), info.name
    r = runner.invoke(app, ["verify", "--help"], terminal_width=100)
    flat = re.sub(r"\s+", " ", r.stdout)
    assert "the failing condition and its margin are named" in flat
    # no line of the description holds a lone word broken off mid-phrase
    lines = [ln.strip() for ln in r.stdout.splitlines() if ln.strip() and "│" not in ln]
    assert not [ln for ln in lines if re.fullmatch(r"[a-z]+", ln)]


def _result(name: str, eq: str, kind: str, status: Status, lam: float) -> ConditionResult:
    return ConditionResult(name, eq, kind, True, status, lam, 0.0, 1e-30)


def test_verify_table_says_what_is_checked() -> None:
    assert _source(_result("P > 0", "12", "lmi", Status.PASS, 1.0)) == "def. B"
    assert _source(_result("(26) vertex 1", "26", "lmi", Status.PASS, 1.0)) == "(26)"
    assert _source(_result("I ⊆ B", "I ⊆ B", "semantic", Status.PASS, 1.0)) == "implied"
    diag = _result("T diagonal", "9", "structure", Status.PASS, 1.0)
    assert _checked(diag, exact=False) == "off-diag 0"
    off = _result("T diagonal", "9", "structure", Status.FAIL, -0.25)
    assert _checked(off, exact=False) == "off-diag 0.25"
    # exact mode: a float estimate of the wrong sign is not printed beside the verdict
    tiny = _result("(26) vertex 1", "26", "lmi", Status.PROVED, -1e-20)
    assert _checked(tiny, exact=True) == "λmin > 0 (below float)"
    assert _checked(tiny, exact=False) == "λmin -1e-20"
    r = runner.invoke(app, ["verify", str(ROOT / "examples" / "example2-minimal.cert.json")])
    assert r.exit_code == 0
    assert "def. B" in r.stdout and "off-diag 0" in r.stdout


def test_condition_rows_name_the_inputs() -> None:
    from lmisafe.cli.report import _named

    assert _named("(27) input 1", ["F"]) == "(27) input 1 (F)"
    assert _named("B ⊆ D_u input 2", ["F", "tau"]) == "B ⊆ D_u input 2 (tau)"
    assert _named("(27) input 1", ["u1"]) == "(27) input 1"  # unnamed problem
    assert _named("(26) vertex 1", ["F"]) == "(26) vertex 1"
