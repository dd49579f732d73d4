"""``lmisafe study``: the study file's validation, tasks and keys, the compiled-program cache,
the results directory, resume, faults (a task that raises, a worker killed with kill -9) on a
2-worker LocalCluster shared by the module, and the summary.

Every feasible row's certificate is re-verified here with the independent check (float, and
one exactly) -- the study's own gate is not trusted by the tests either.
"""

from __future__ import annotations

import functools
import json
import os
import signal
import sys
from pathlib import Path
from typing import Any

import pytest
import yaml
from typer.testing import CliRunner

from lmisafe.checking.certificate import Certificate
from lmisafe.checking.verify import verify_certificate
from lmisafe.cli.app import app
from lmisafe.errors import InputError
from lmisafe.studies.distributed import run_study
from lmisafe.studies.generate import rand_problem
from lmisafe.studies.results import JOURNAL, read_rows
from lmisafe.studies.study import (
    Programs,
    Task,
    TaskOutput,
    read_study,
    run_task,
    study_from_dict,
    task_key,
)
from lmisafe.studies.summary import performance_ratios, summarize

ROOT = Path(__file__).resolve().parent.parent
EX1 = str(ROOT / "problems" / "example1.yaml")


def _study(tmp_path: Path, body: dict[str, Any], name: str = "s.yaml") -> Path:
    p = tmp_path / name
    p.write_text(yaml.safe_dump(body, sort_keys=False))
    return p


#: Example 1, h in {0.3, 0.69, 0.75} (feasible, feasible, infeasible for the paper's LMIs),
#: paper and exact formulations: 6 tasks.
SMALL = {
    "name": "small",
    "problems": [EX1],
    "grid": {"initial.h": [0.3, 0.69, 0.75]},
    "methods": [
        {"label": "paper", "formulation": "paper"},
        {"label": "exact", "formulation": "exact"},
    ],
}


@pytest.fixture(scope="module")
def cluster():
    # the test module's task wrappers travel to the workers by value (they are not installed)
    import cloudpickle
    from distributed import LocalCluster

    import lmisafe.studies.study as study_module

    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    assert study_module.run_task is run_task
    c = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None)
    yield c.scheduler_address
    c.close()
    cloudpickle.unregister_pickle_by_value(sys.modules[__name__])


def _check_rows(run_dir: Path, study_tasks: list[Task]) -> list[dict[str, Any]]:
    """Every task exactly one row (table and journal), every feasible row's certificate
    verifies independently."""
    import pyarrow.parquet as pq

    table = pq.read_table(run_dir / "results.parquet").to_pylist()
    keys = [r["key"] for r in table]
    assert sorted(keys) == sorted(t.key for t in study_tasks)
    lines = (run_dir / JOURNAL).read_text().splitlines()
    assert sorted(json.loads(x)["key"] for x in lines) == sorted(keys)  # no duplicate
    csv_lines = (run_dir / "results.csv").read_text().splitlines()
    assert len(csv_lines) == len(study_tasks) + 1
    for r in table:
        if r["status"] == "feasible":
            rep = verify_certificate(Certificate.read(run_dir / r["certificate"]))
            assert rep.valid, rep.message
    return table


# ----------------------------------------------------------------------------- the file


def test_tasks_keys_and_columns(tmp_path):
    s = read_study(_study(tmp_path, SMALL))
    assert len(s.tasks) == 6 and len({t.key for t in s.tasks}) == 6
    assert s.fields == ["initial.h"]
    t = s.tasks[0]
    # the key is a content hash: same data, point and variant -> same key; not the label
    assert t.key == task_key(t.data, t.point, t.variant, t.largest_h)
    assert t.key != task_key(t.data, t.point, t.variant, t.largest_h, version="0.0.0")
    moved = study_from_dict(
        {**SMALL, "problems": ["example1.yaml"]}, source="x.yaml", base=ROOT / "problems"
    )
    assert [u.key for u in moved.tasks] == [u.key for u in s.tasks]


def test_generator_is_shared_and_seeded(tmp_path):
    sys.path.insert(0, str(ROOT / "bench"))
    try:
        import _problems  # the benchmarks' module re-exports the package's generator
    finally:
        sys.path.remove(str(ROOT / "bench"))
    assert _problems.rand_problem is rand_problem
    assert rand_problem(3, 2, 1, seed=5) == rand_problem(3, 2, 1, seed=5)
    assert rand_problem(3, 2, 1, seed=5) != rand_problem(3, 2, 1, seed=6)
    body = {"problems": [{"generate": {"n_x": "2:3:1", "n_u": 1, "N": 2, "count": 2, "seed": 4}}]}
    s = read_study(_study(tmp_path, body))
    assert [t.problem for t in s.tasks] == [
        "rand-2-2-1-s4",
        "rand-2-2-1-s5",
        "rand-3-2-1-s4",
        "rand-3-2-1-s5",
    ]


@pytest.mark.parametrize(
    ("body", "field", "found"),
    [
        ({**SMALL, "problem": []}, "problem", "unknown key"),
        ({**SMALL, "grid": {"initial.h": "0.1:0.5"}}, "grid.initial.h", "'0.1:0.5'"),
        ({**SMALL, "grid": {"initial.h": ["a"]}}, "grid.initial.h[0]", "'a'"),
        ({**SMALL, "methods": [{"method": "no-such"}]}, "methods[0].method", "no-such"),
        ({**SMALL, "methods": [{"formulation": "best"}]}, "methods[0].formulation", "best"),
        ({**SMALL, "problems": ["missing.yaml"]}, "problems[0]", "file not found"),
        ({**SMALL, "problems": ["nothing*.yaml"]}, "problems[0]", "no match"),
        ({**SMALL, "problems": [{"generate": {"n_x": 0, "n_u": 1, "N": 1}}]}, "n_x", "0"),
        ({**SMALL, "problems": [{"generate": {"n_u": 1, "N": 1}}]}, "n_x", "nothing"),
        ({**SMALL, "problems": [EX1, EX1]}, "problems", "repeats"),
        ({**SMALL, "record": {"largest_h": "yes"}}, "record.largest_h", "yes"),
        ({**SMALL, "grid": {"initial.h": [-1]}}, "problem example1 (initial.h=-1.0", "> 0"),
        (
            {**SMALL, "methods": [{"label": "a"}, {"label": "a", "formulation": "exact"}]},
            "methods[1].label",
            "'a'",
        ),
    ],
)
def test_study_file_errors_name_file_and_field(tmp_path, body, field, found):
    path = _study(tmp_path, body)
    with pytest.raises(InputError) as e:
        read_study(path)
    assert e.value.source == str(path)
    assert field in (e.value.field or "")
    assert found in str(e.value)


def test_bad_grid_field_and_duplicate_key_are_input_errors(tmp_path):
    path = _study(tmp_path, {**SMALL, "grid": {"initial.hh": [0.1]}})
    with pytest.raises(InputError, match=r"initial\.hh"):
        read_study(path)
    dup = tmp_path / "dup.yaml"
    dup.write_text(f"problems: [{EX1}]\nproblems: [{EX1}]\n")
    with pytest.raises(InputError, match="duplicate key"):
        read_study(dup)
    r = CliRunner().invoke(app, ["study", str(dup), "--out", str(tmp_path / "o")])
    assert r.exit_code == 2 and "Traceback" not in r.output
    assert not (tmp_path / "o").exists()


# ----------------------------------------------------------------------------- one task


def test_programs_are_reused_only_when_the_field_is_a_parameter(tmp_path):
    import lmisafe

    body = {"problems": [EX1], "grid": {"initial.h": [0.3, 0.5], "design.margin": [1e-6, 1e-5]}}
    s = read_study(_study(tmp_path, body))
    progs = Programs()
    rows = [run_task(t, progs).row for t in s.tasks]
    # points: (0.3, 1e-6) built, (0.3, 1e-5) margin is a constant -> rebuild from then on
    assert [r["path"] for r in rows] == ["built", "rebuild", "rebuild", "rebuild"]
    body["grid"] = {"initial.h": [0.3, 0.5, 0.6]}
    s = read_study(_study(tmp_path, body))
    rows = [run_task(t, progs).row for t in s.tasks]
    assert [r["path"] for r in rows] == ["built", "parameter", "parameter"]
    for t, r in zip(s.tasks, rows, strict=True):  # the re-solved program = a fresh design
        fresh = lmisafe.design(t.load())
        assert r["status"] == fresh.status == "feasible"
        again = Certificate.of(fresh.certificate).barrier_measures()["trace_B"]
        assert r["objective_value"] == pytest.approx(again, rel=1e-5)


def test_a_task_that_raises_is_a_failed_row(tmp_path):
    s = read_study(_study(tmp_path, SMALL))

    class Broken(Programs):
        def formulation(self, task, problem):
            raise ArithmeticError("singular something")

    out = run_task(s.tasks[0], Broken())
    assert out.row["status"] == "failed" and out.row["key"] == s.tasks[0].key
    assert "ArithmeticError: singular something" in out.row["message"]
    assert out.documents == {}


# ----------------------------------------------------------------------------- on Dask


def _raise_for(victim: str, task: Task) -> TaskOutput:
    if task.key == victim:
        raise RuntimeError("lost pickle")  # outside run_task: Dask's retries, then a row
    return run_task(task)


def _die_once(marker: str, victim: str, task: Task) -> TaskOutput:
    """Kill this worker process (kill -9) the first time the victim task runs."""
    if task.key == victim and not os.path.exists(marker):
        Path(marker).write_text(str(os.getpid()))
        os.kill(os.getpid(), signal.SIGKILL)
    return run_task(task)


def test_study_on_cluster_with_a_killed_worker(tmp_path, cluster):
    s = read_study(_study(tmp_path, SMALL))
    marker = tmp_path / "killed"
    victim = s.tasks[2].key
    fn = functools.partial(_die_once, str(marker), victim)
    run = run_study(s, tmp_path / "out", scheduler=cluster, task_fn=fn)
    assert marker.exists()  # a worker was killed mid-study...
    rows = _check_rows(tmp_path / "out", s.tasks)  # ...and no task was lost or duplicated
    by = {r["key"]: r for r in rows}
    assert by[victim]["status"] == "feasible"
    assert by[victim]["worker"] != int(marker.read_text())  # re-run by a live worker
    assert run.return_code == 0 and run.counts["failed"] == 0
    # h = 0.75 > 0.6926 (the paper's boundary): infeasible, proved, in both formulations
    statuses = [by[t.key]["status"] for t in s.tasks]
    assert statuses == ["feasible"] * 4 + ["infeasible"] * 2
    f = next(r for r in rows if r["status"] == "feasible")
    assert verify_certificate(
        Certificate.read(tmp_path / "out" / f["certificate"]), exact=True
    ).valid
    inf = next(r for r in rows if r["status"] == "infeasible")
    assert verify_certificate(Certificate.read(tmp_path / "out" / inf["infeasibility"])).valid


def test_failed_after_retries_is_a_row_and_exit_3(tmp_path, cluster):
    s = read_study(_study(tmp_path, {**SMALL, "grid": {"initial.h": [0.3]}}))
    fn = functools.partial(_raise_for, s.tasks[0].key)
    run = run_study(s, tmp_path / "out", scheduler=cluster, task_fn=fn)
    rows = _check_rows(tmp_path / "out", s.tasks)
    assert [r["status"] for r in rows] == ["failed", "feasible"]
    assert "lost pickle" in rows[0]["message"]
    assert run.return_code == 3


# ----------------------------------------------------------------------------- resume


def test_resume_recomputes_only_what_is_missing(tmp_path):
    s = read_study(_study(tmp_path, SMALL))
    out = tmp_path / "out"
    first = run_study(s, out, workers=0)
    assert first.computed == 6
    # an interrupted run: two rows never written, a torn last line, one failed row
    lines = (out / JOURNAL).read_text().splitlines()
    failed = json.loads(lines[0]) | {"status": "failed"}
    kept = [json.dumps(failed), *lines[1:4], lines[4][: len(lines[4]) // 2]]
    (out / JOURNAL).write_text("\n".join(kept))
    before = read_rows(out)
    assert len(before) == 4  # the torn line is dropped
    ran: list[str] = []

    def record(task: Task) -> TaskOutput:
        ran.append(task.key)
        return run_task(task)

    again = run_study(s, out, workers=0, resume=True, task_fn=record)
    missing = {json.loads(x)["key"] for x in lines[4:]} | {failed["key"]}
    assert sorted(ran) == sorted(missing)  # finished tasks were not recomputed
    assert again.reused == 3 and again.computed == 3
    _check_rows(out, s.tasks)
    # nothing left to do: a second resume computes nothing
    third = run_study(s, out, workers=0, resume=True, task_fn=record)
    assert third.computed == 0 and len(ran) == 3


def test_unreachable_scheduler_is_bad_input_and_leaves_no_directory(tmp_path):
    path = _study(tmp_path, SMALL)
    out = tmp_path / "out"
    r = CliRunner().invoke(app, ["study", str(path), "--scheduler", "nohost", "--out", str(out)])
    assert r.exit_code == 2 and "--scheduler" in r.output and "Traceback" not in r.output
    assert not out.exists()


def test_results_dir_without_resume_is_refused(tmp_path):
    s = read_study(_study(tmp_path, {**SMALL, "grid": {"initial.h": [0.3]}}))
    run_study(s, tmp_path / "out", workers=0)
    with pytest.raises(InputError, match="--resume"):
        run_study(s, tmp_path / "out", workers=0)


# ----------------------------------------------------------------------------- summary, CLI


def test_summary_relative_to_best():
    rows = [
        {"problem": "a", "variant": "x", "status": "feasible", "objective_value": 2.0},
        {"problem": "a", "variant": "y", "status": "feasible", "objective_value": 1.0},
        {"problem": "b", "variant": "x", "status": "infeasible", "objective_value": None},
        {"problem": "b", "variant": "y", "status": "feasible", "objective_value": 3.0},
    ]
    for r in rows:
        r |= {"objective": "max-trace", "wall_ms": 10.0, "largest_h": None}
    x, y = summarize(rows, [])
    assert (x.variant, x.certified, x.objective_rel) == ("x", 0.5, (1.0, 1.0, 1.0))
    assert y.certified == 1.0 and y.objective_rel is not None and y.objective_rel[1] == 0.75
    assert performance_ratios(rows, []) == {"x": [1.0, float("inf")], "y": [2.0, 1.0]}


def test_cli_study_writes_tables_summary_and_figures(tmp_path):
    body = {**SMALL, "grid": {"initial.h": [0.3, 0.75], "saturation.u_max[0]": [0.3]}}
    path = _study(tmp_path, body)
    out = tmp_path / "out"
    r = CliRunner().invoke(app, ["study", str(path), "--workers", "0", "--out", str(out), "--json"])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    assert doc["tasks"] == 4 and doc["counts"]["feasible"] == 2
    header = (out / "results.csv").read_text().splitlines()[0].split(",")
    for col in ("problem", "method", "status", "initial.h", "saturation.u_max[0]"):
        assert col in header
    assert (out / "feasibility-map.png").stat().st_size > 0
    assert (out / "performance-profile.png").stat().st_size > 0
    assert "| paper | 2 | 50.0% |" in (out / "summary.md").read_text()


def test_cli_study_prints_the_summary_table(tmp_path):
    path = _study(tmp_path, {**SMALL, "grid": {"initial.h": [0.3]}})
    r = CliRunner().invoke(
        app, ["study", str(path), "--workers", "0", "--out", str(tmp_path / "o")]
    )
    assert r.exit_code == 0, r.output
    assert "certified" in r.stdout and "100.0%" in r.stdout and "1/0/0/0" in r.stdout
    assert "2 feasible, 0 infeasible, 0 undecided, 0 failed" in r.stderr
