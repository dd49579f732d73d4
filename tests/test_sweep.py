"""`lmisafe sweep` and lmisafe.studies.sweep: Example 1's boundary in h (grid and bisection), the
Parameter/rebuild decision, monotone implication, outputs and exit codes."""

from __future__ import annotations

import csv
import io
import json

import numpy as np
import pytest
from typer.testing import CliRunner

from lmisafe.checking.verify import verify_certificate
from lmisafe.cli.app import app
from lmisafe.errors import InputError
from lmisafe.model.loading import read_problem_dict
from lmisafe.studies.sweep import (
    Sweeper,
    SweepRow,
    bisect,
    monotonicity,
    parse_bisect,
    parse_values,
    same_program,
    sweep_grid,
)

runner = CliRunner()

# Facts about Example 1 (Theorem 4, OP2, sigma1 = 1): feasible at h = 0.69, infeasible at 0.70
# (the paper reports "feasible up to h = 0.68").
LAST_FEASIBLE, FIRST_INFEASIBLE = 0.69, 0.70


@pytest.fixture(scope="module")
def ex1(request):
    from pathlib import Path

    return read_problem_dict(Path(__file__).resolve().parent.parent / "problems/example1.yaml")


@pytest.fixture(scope="module")
def full_grid(ex1):
    """The 91-point grid 0.05:0.95:0.01, every point solved (no implication)."""
    return sweep_grid(ex1, "initial.h", parse_values("0.05:0.95:0.01"), implied=False)


def test_parse_values():
    v = parse_values("0.05:0.95:0.01")
    assert len(v) == 91 and v[0] == 0.05 and v[-1] == 0.95 and 0.69 in v and 0.7 in v
    assert parse_values("0.9:0.5:-0.2") == [0.9, 0.7, 0.5]
    assert parse_values("0.3, 0.1,1e-3") == [0.3, 0.1, 0.001]
    assert parse_values("0.5:0.5:0.1") == [0.5]
    for bad in ("0.5:0.1:0.1", "0.1:0.5:0", "a:b:c", "0.1:0.5", "", "0.1,,0.2", "nan", "0:1:1e-9"):
        with pytest.raises(InputError):
            parse_values(bad)
    assert parse_bisect("0.05:0.95") == (0.05, 0.95, 1e-4)
    for bad in ("0.9:0.1", "0.1", "x:1"):
        with pytest.raises(InputError):
            parse_bisect(bad)
    with pytest.raises(InputError):
        parse_bisect("0.1:0.2", tol=0)


def test_grid_feasible_exactly_up_to_the_boundary(full_grid):
    rows = full_grid.rows
    assert full_grid.path == "parameter" and full_grid.monotone == "decreasing"
    assert [r.value for r in rows] == parse_values("0.05:0.95:0.01")
    assert not any(r.implied for r in rows) and full_grid.return_code == 0
    for r in rows:
        assert r.status == ("feasible" if r.value <= LAST_FEASIBLE else "infeasible"), r
    # no feasible point after an infeasible one, every point actually solved
    statuses = [r.status for r in rows]
    first_inf = statuses.index("infeasible")
    assert "feasible" not in statuses[first_inf:]
    assert full_grid.boundary == (LAST_FEASIBLE, FIRST_INFEASIBLE)
    feas = [r for r in rows if r.status == "feasible"]
    assert all(r.min_margin is not None and r.min_margin > 0 for r in feas)
    assert all(r.solve_ms is not None and r.solve_ms > 0 for r in rows)
    # each feasible row's certificate is for its own h and passes the check on its own
    for r in (feas[0], feas[-1]):
        assert r.certificate is not None and r.certificate["problem"]["initial"]["h"] == r.value
        assert verify_certificate(r.certificate, exact=True).valid


def test_parameter_path_equals_a_fresh_design(ex1, full_grid):
    """Re-solving the program built once gives the same answer as building it at h."""
    import lmisafe
    from lmisafe.methods.loading import problem_from_dict
    from lmisafe.model.overrides import apply_overrides

    row = next(r for r in full_grid.rows if r.value == 0.5)
    res = lmisafe.design(problem_from_dict(apply_overrides(ex1, ["initial.h=0.5"])))
    P_fresh = np.array(res.certificate["barrier"]["P"])
    P_sweep = np.array(row.certificate["barrier"]["P"])
    assert np.abs(P_fresh - P_sweep).max() < 1e-5
    trace_w = np.trace(np.array(res.certificate["variables"]["W"]))
    assert row.objective == pytest.approx(trace_w, rel=1e-6)


def test_implied_rows_match_solved_ones(ex1, full_grid, tmp_path):
    """With implication (the default) only the first infeasible value is solved; the others
    are labelled implied and agree with the full solve."""
    out = tmp_path / "r.csv"
    r = runner.invoke(
        app,
        [
            "sweep",
            str(_file(ex1, tmp_path)),
            "--param",
            "initial.h",
            "--values",
            "0.05:0.95:0.01",
            "--out",
            str(out),
        ],
    )
    assert r.exit_code == 0, r.output
    rows = list(csv.DictReader(io.StringIO(out.read_text())))
    assert len(rows) == 91 and list(rows[0])[:5] == [
        "value",
        "status",
        "solver_objective",
        "min_margin",
        "solve_ms",
    ]
    for got, full in zip(rows, full_grid.rows, strict=True):
        assert float(got["value"]) == full.value and got["status"] == full.status
        assert (got["implied"] == "True") == (full.value > FIRST_INFEASIBLE)
    first_inf = next(x for x in rows if x["status"] == "infeasible")
    assert float(first_inf["value"]) == FIRST_INFEASIBLE and first_inf["implied"] == "False"
    assert all(x["implied_by"] == "0.7" for x in rows if x["implied"] == "True")
    # with --out, piped stdout does not repeat the CSV (issue: reports that script well)
    assert r.stdout == ""


def _file(data, tmp_path):
    import yaml

    f = tmp_path / "p.yaml"
    f.write_text(yaml.safe_dump(data))
    return f


def test_bisection_brackets_the_boundary(ex1, tmp_path):
    tol = 0.01  # probes stay off the last 3e-3 before the boundary, where SCS needs seconds
    b = bisect(ex1, "initial.h", 0.05, 0.95, tol)
    assert b.return_code == 0 and b.contradiction is None and b.feasible_side == "below"
    assert 0.68 <= b.lower < b.upper <= 0.70 and b.upper - b.lower <= tol
    by_value = {p.value: p for p in b.probes}
    assert by_value[b.lower].status == "feasible" and by_value[b.lower].certificate
    assert by_value[b.upper].status == "infeasible"
    # lower is the largest feasible probe, upper the smallest infeasible one
    assert b.lower == max(p.value for p in b.probes if p.status == "feasible")
    assert b.upper == min(p.value for p in b.probes if p.status == "infeasible")
    r = runner.invoke(
        app,
        [
            "sweep",
            str(_file(ex1, tmp_path)),
            "-p",
            "initial.h",
            "--bisect",
            "0.05:0.95",
            "--tol",
            str(tol),
            "--json",
        ],
    )
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    assert {"param", "lower", "upper", "probes"} <= set(d)
    assert d["param"] == "initial.h" and (d["lower"], d["upper"]) == (b.lower, b.upper)


def test_decision_compares_programs(ex1):
    """Parameter-backed fields reuse the program; constants (margin, y_max, vertex entries)
    force a rebuild; a field the method does not read reuses it."""
    from lmisafe.studies.pipeline import build_formulation

    def decide(param, a, b):
        sw = Sweeper(ex1, param)
        sw.prepare(sw.problem(a), sw.problem(b))
        return sw.path

    assert decide("initial.h", 0.2, 0.6) == "parameter"
    assert decide("safe.s", 1.0, 0.5) == "parameter"
    assert decide("saturation.u_max[1]", 0.3, 0.2) == "parameter"
    assert decide("design.sigma1", 1.0, 0.5) == "parameter"
    assert decide("design.input_bound", 10, 5) == "parameter"  # unused by Theorem 4
    assert decide("design.margin", 1e-6, 1e-5) == "rebuild"
    assert decide("design.y_max", 1e3, 1e2) == "rebuild"  # only in the bounded variant
    assert decide("system.vertices[0].A[0][1]", 0.7, 0.6) == "rebuild"
    sw = Sweeper(ex1, "initial.h")
    fa, fb = build_formulation(sw.problem(0.2)), build_formulation(sw.problem(0.2))
    assert same_program(fa, fb) is None


def test_rebuild_path_sweeps(ex1):
    values = [0.8, 0.6]
    r = sweep_grid(ex1, "system.vertices[0].A[0][0]", values)
    assert r.path == "rebuild" and "constant" in r.path_reason and r.monotone is None
    assert [x.status for x in r.rows] == ["feasible", "feasible"]
    for x in r.rows:
        assert x.path == "rebuild"
        assert x.certificate["problem"]["system"]["vertices"][0]["A"][0][0] == x.value
        assert verify_certificate(x.certificate).valid
    # a rebuild-path field that is monotone still uses the implication
    r = sweep_grid(ex1, "design.margin", [1e-6, 0.5, 0.9])
    assert r.path == "rebuild" and r.monotone == "decreasing"
    assert [x.status for x in r.rows] == ["feasible", "infeasible", "infeasible"]
    assert r.rows[2].implied and r.rows[2].implied_by == 0.5


def test_non_dpp_program_is_rebuilt(ex1, monkeypatch):
    import cvxpy as cp

    monkeypatch.setattr(cp.Problem, "is_dpp", lambda self, *a, **kw: False)
    r = sweep_grid(ex1, "initial.h", [0.3, 0.5])
    assert r.path == "rebuild" and r.path_reason == "the program is not DPP"
    assert [x.status for x in r.rows] == ["feasible", "feasible"]


def test_monotone_fields_and_order(ex1):
    assert monotonicity("initial.h", _prob(ex1))[0] == "decreasing"
    assert monotonicity("safe.s", _prob(ex1))[0] == "increasing"
    assert monotonicity("saturation.u_max[0]", _prob(ex1))[0] == "increasing"
    assert monotonicity("saturation.u_max", _prob(ex1))[0] == "increasing"
    assert monotonicity("design.sigma1", _prob(ex1))[0] is None
    assert monotonicity("initial.H", _prob(ex1))[0] is None
    # safe.s: feasible for s >= 0.3 at h = 0.16, infeasible at 0.2; solved from large s down
    r = sweep_grid(ex1, "safe.s", [0.1, 0.2, 0.3, 1.0])
    assert [x.status for x in r.rows] == ["infeasible", "infeasible", "feasible", "feasible"]
    assert r.rows[0].implied and r.rows[0].implied_by == 0.2 and not r.rows[1].implied
    # a non-monotone field is never implied
    r = sweep_grid(ex1, "design.sigma1", [1.0, 0.5])
    assert not any(x.implied for x in r.rows)


def _prob(data):
    from lmisafe.methods.loading import problem_from_dict

    return problem_from_dict(data)


def test_bisect_contradiction_and_direction(ex1, monkeypatch):
    """Bisection logic on a scripted oracle (no solver)."""

    def oracle(threshold, below):
        def solve(self, value, problem=None):
            ok = (value <= threshold) == below
            return SweepRow(value, "feasible" if ok else "infeasible", path=self.path)

        return solve

    monkeypatch.setattr(Sweeper, "prepare", lambda self, a, b: _prep(self, a))
    # h is known to be decreasing: feasible above is a contradiction (exit 3)
    monkeypatch.setattr(Sweeper, "solve", oracle(0.5, below=False))
    b = bisect(ex1, "initial.h", 0.1, 0.9, 0.01)
    assert b.contradiction and b.return_code == 3 and len(b.probes) == 2
    # sigma1 has no known direction: read off the ends, bracket found
    b = bisect(ex1, "design.sigma1", 0.1, 0.9, 0.01)
    assert b.contradiction is None and b.feasible_side == "above"
    assert b.infeasible <= 0.5 < b.feasible and b.feasible - b.infeasible <= 0.01
    assert (b.lower, b.upper) == (b.infeasible, b.feasible)
    # both ends feasible: no boundary in the range, said so
    monkeypatch.setattr(Sweeper, "solve", oracle(2.0, below=True))
    b = bisect(ex1, "initial.h", 0.1, 0.9, 0.01)
    assert b.lower == 0.9 and b.upper is None and "not in" in b.message


def test_grid_contradiction_is_reported(ex1, monkeypatch):
    """A solved feasible value harder than a proved infeasible one (only possible with
    implied=False) is a contradiction: exit 3."""

    def solve(self, value, problem=None):
        ok = value != 0.3  # infeasible at 0.3, "feasible" at the harder 0.5
        return SweepRow(value, "feasible" if ok else "infeasible", path=self.path)

    monkeypatch.setattr(Sweeper, "prepare", lambda self, a, b: _prep(self, a))
    monkeypatch.setattr(Sweeper, "solve", solve)
    r = sweep_grid(ex1, "initial.h", [0.1, 0.3, 0.5], implied=False)
    assert r.return_code == 3 and len(r.contradictions) == 1 and "0.5" in r.contradictions[0]
    r = sweep_grid(ex1, "initial.h", [0.1, 0.3, 0.5])
    assert r.return_code == 0 and r.rows[2].implied


def _prep(sw, first):
    sw.monotone, sw.monotone_reason = monotonicity(sw.param, first)
    sw.form = object()


def test_certs_dir(ex1, tmp_path):
    d = tmp_path / "certs"
    r = runner.invoke(
        app,
        [
            "sweep",
            str(_file(ex1, tmp_path)),
            "-p",
            "initial.h",
            "--values",
            "0.3,0.7",
            "--certs",
            str(d),
            "--json",
        ],
    )
    assert r.exit_code == 0, r.output
    out = json.loads(r.stdout)
    assert out["path"] == "parameter" and out["counts"]["feasible"] == 1
    files = sorted(d.iterdir())
    assert len(files) == 1 and "0.3" in files[0].name
    assert out["rows"][0]["certificate"] == str(files[0])
    v = runner.invoke(app, ["verify", str(files[0]), "--quiet"])
    assert v.exit_code == 0
    cert = json.loads(files[0].read_text())
    assert cert["problem"]["initial"]["h"] == 0.3 and "solver_margins" in cert


def test_json_out_file(ex1, tmp_path):
    out = tmp_path / "r.json"
    r = runner.invoke(
        app,
        [
            "sweep",
            str(_file(ex1, tmp_path)),
            "-p",
            "initial.h",
            "--values",
            "0.69,0.7,0.8",
            "--out",
            str(out),
            "--quiet",
        ],
    )
    assert r.exit_code == 0 and r.stdout == ""
    d = json.loads(out.read_text())
    assert [x["status"] for x in d["rows"]] == ["feasible", "infeasible", "infeasible"]
    assert [x["implied"] for x in d["rows"]] == [False, False, True]
    assert d["monotone"] == "decreasing" and d["path"] == "parameter"


@pytest.mark.parametrize(
    "args",
    [
        ["--param", "initial.x", "--values", "0.1,0.2"],  # unknown field
        ["--param", "solver.name", "--values", "0.1"],  # not a number field
        ["--param", "initial.H", "--values", "0.1"],  # a matrix
        ["--param", "system.vertices[3].A[0][0]", "--values", "0.1"],  # no such vertex
        ["--param", "initial.h", "--values", "-0.1:0.3:0.1"],  # h must be > 0
        ["--param", "initial.h", "--values", "0.5:0.1:0.1"],  # bad range
        ["--param", "initial.h", "--values", "0.1:0.5:0"],
        ["--param", "initial.h", "--bisect", "0.9:0.1"],
        ["--param", "initial.h", "--bisect", "0.1:0.9", "--tol", "-1"],
        ["--param", "initial.h"],  # neither --values nor --bisect
        ["--param", "initial.h", "--values", "0.1", "--bisect", "0.1:0.2"],
        ["--param", "initial.h", "--values", "0.1", "--out", "r.txt"],
        ["--param", "", "--values", "0.1"],
    ],
)
def test_bad_input_exit_2(ex1, tmp_path, args):
    r = runner.invoke(app, ["sweep", str(_file(ex1, tmp_path)), *args])
    assert r.exit_code == 2, r.output
    assert "Traceback" not in r.output and "error:" in r.output
    assert not (tmp_path / "r.txt").exists()


def test_failed_point_exit_3(ex1, tmp_path, monkeypatch):
    import lmisafe.studies.pipeline as pipeline

    real = pipeline.design_once

    def flaky(problem, formulation=None, **kw):
        if problem.h > 0.4:
            return pipeline.DesignResult("failed", "numerical failure (test)", problem)
        return real(problem, formulation, **kw)

    monkeypatch.setattr(pipeline, "design_once", flaky)
    r = runner.invoke(
        app,
        ["sweep", str(_file(ex1, tmp_path)), "-p", "initial.h", "--values", "0.3,0.5", "--json"],
    )
    assert r.exit_code == 3
    assert [x["status"] for x in json.loads(r.stdout)["rows"]] == ["feasible", "failed"]


def test_an_undecided_probe_inside_a_trusted_bracket_is_a_result(ex1, monkeypatch):
    """Issue 26: a bisection whose probe near the boundary is undecided (a solver said
    infeasible, nothing proved it) exited 3 although its bracket was verified on one side
    and proved on the other.  A trusted bracket is a result: exit 0, its width and the
    undecided probe said; 3 only when no trusted bracket exists."""
    boundary, blind = 0.6926, (0.6905, 0.695)  # the scripted solver cannot decide here

    def solve(self, value, problem=None):
        if blind[0] < value < blind[1]:
            status = "undecided"
        else:
            status = "feasible" if value <= boundary else "infeasible"
        return SweepRow(value, status, path=self.path)

    monkeypatch.setattr(Sweeper, "prepare", lambda self, a, b: _prep(self, a))
    monkeypatch.setattr(Sweeper, "solve", solve)
    b = bisect(ex1, "initial.h", 0.5, 0.9, 1e-5)
    assert b.trusted and b.return_code == 0, b.message
    assert b.lower <= blind[0] and b.upper >= blind[1]
    statuses = [p.status for p in b.probes]
    assert statuses[-1] == "undecided"
    assert "trusted bracket" in b.message and "undecided" in b.message
    assert f"{b.upper - b.lower:.3g}" in b.message
    assert b.to_dict()["trusted"] is True
    # the undecided probe at an end of the range: no trusted bracket, exit 3
    b = bisect(ex1, "initial.h", 0.5, 0.694, 1e-5)
    assert not b.trusted and b.return_code == 3, b.message


def test_sweeping_h_under_max_h_is_refused():
    """A max-h problem maximizes initial.h itself, so a sweep of initial.h would report the
    largest h at every point and call h = 0.8 'feasible' on Example 1 (certified 0.6926):
    exit 2 naming design.objective; with feasibility the verdicts are per point."""
    args = ["sweep", "problems/example1.yaml", "--param", "initial.h", "--values", "0.8"]
    out = CliRunner().invoke(app, [*args, "--set", "design.objective=max-h"])
    assert out.exit_code == 2 and "design.objective" in out.output, out.output
    out = CliRunner().invoke(app, [*args, "--set", "design.objective=feasibility"])
    assert "0.8,infeasible" in out.output, out.output
