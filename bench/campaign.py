"""Verdict campaign: a study (``bench/campaign.yaml``) run through ``lmisafe study``'s engine,
then every verdict cross-checked.

The problems, the grid and the variants are the study file's (random systems from the one
generator, :mod:`lmisafe.studies.generate`); the tasks run on the default LocalCluster
(``--workers N``, ``--workers 0`` for one process), their rows and certificates go to a
study results directory (``--dir``, default a temporary one).  Then, for each row:

* ``feasible``: the certificate file is read back with
  :func:`lmisafe.checking.certificate.parse_certificate` and must pass the exact rational check
  (what ``lmisafe verify --exact`` does).  A failure is a *contradiction*.
* ``infeasible``: the infeasibility certificate file (the checked Farkas certificate the
  pipeline requires before it says "infeasible") must pass ``verify`` again; and the same
  formulation (the variant that was proved infeasible: plain, or with the Y bound of
  Theorem 4) is solved by the *other* solver (SCS when Clarabel proved it, Clarabel when SCS
  or lmisafe's ipm did).  If the other solver returns a point that passes the independent
  check, the verdict was wrong: a *contradiction*.  If it also reports infeasibility the
  verdict is *confirmed*; anything else is *unconfirmed* (counted, not a contradiction).
  An infeasible verdict of the closed-loop pre-check (a vertex with no stabilizing gain,
  no program solved) is counted as ``precheck``.
* ``failed`` / ``undecided``: counted and classified by their messages.

Usage::

    nice .venv/bin/python bench/campaign.py --out campaign.json          # all 1,080 tasks
    nice .venv/bin/python bench/campaign.py -n 100 --seed 4 --solver ipm  # ipm first
    nice .venv/bin/python bench/campaign.py --only 17 -v                  # re-run one task

``--seed`` shifts every generator's seed; ``-n`` takes the first tasks.  Prints the counts
(feasible, infeasible, failed, contradictions), the cross-check counts and the timing.  Exit
status 1 if there is any contradiction.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
import warnings
from collections import Counter
from pathlib import Path
from typing import Any

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

# cvxpy's "solution may be inaccurate" warnings: the statuses are recorded per attempt instead
warnings.filterwarnings("ignore", category=UserWarning, module="cvxpy")

STUDY = Path(__file__).resolve().parent / "campaign.yaml"

#: SCS as the cross-checking solver: the policy's settings (SolverSettings().scs) with a
#: time limit, so that one slow problem does not dominate the campaign.
CROSS_SCS: dict[str, Any] = {"time_limit_secs": 10.0}


def campaign_study(seed: int = 0, solver: str | None = None, n: int | None = None) -> Any:
    """The campaign's study: the file, every generator's seed shifted by ``seed``, the first
    solver set to ``solver``, the first ``n`` tasks."""
    from lmisafe.model.loading import read_problem_dict
    from lmisafe.studies.study import study_from_dict

    body = read_problem_dict(STUDY)
    for item in body["problems"]:
        item["generate"]["seed"] = item["generate"].get("seed", 0) + seed
    if solver is not None:  # --solver: the first solver for every problem
        body["set"] = [*body.get("set", []), f"solver.name={solver}"]
    study = study_from_dict(body, source=str(STUDY), base=STUDY.parent)
    if n is not None:
        study.tasks = study.tasks[:n]
    return study


def _cross_settings() -> Any:
    """The policy's default settings, SCS with :data:`CROSS_SCS` on top."""
    from dataclasses import replace

    from lmisafe.solving.settings import DEFAULT_SETTINGS

    return replace(DEFAULT_SETTINGS, scs={**DEFAULT_SETTINGS.scs, **CROSS_SCS})


def _other_solver(form: Any, problem: Any, solver: str, bounded: bool) -> dict[str, Any]:
    """Solve the formulation (variant ``bounded``) with ``solver``; check any point returned."""
    from lmisafe.checking.verify import verify_certificate
    from lmisafe.solving import policy as solve
    from lmisafe.studies.pipeline import _certificate

    settings = _cross_settings()
    att = solve._call(form, solver, bounded, False, settings)
    out: dict[str, Any] = {"solver": solver, "bounded": bounded, "status": att.status}
    if att.status in ("optimal", "optimal_inaccurate"):
        try:
            parts = form.extract(lambda prob, name: solve.solve_auxiliary(prob, name, settings))
            cert = _certificate(problem, parts, att, form)
            rep = verify_certificate(cert, source="cross-check")
            out["point_valid"] = rep.valid
            if rep.valid:
                out["point_valid_exact"] = verify_certificate(cert, exact=True).valid
        except (ValueError, ArithmeticError, TypeError) as e:
            out["point_valid"] = False
            out["point_error"] = f"{type(e).__name__}: {e}"[:120]
    return out


def check_row(row: dict[str, Any], task: Any, directory: Path) -> dict[str, Any]:
    """Cross-check one study row's verdict (module docstring); returns the record."""
    from lmisafe.checking.certificate import Certificate, parse_certificate
    from lmisafe.checking.verify import verify_certificate
    from lmisafe.studies.pipeline import build_formulation

    rec = {k: row.get(k) for k in ("index", "problem", "initial.h", "variant", "method")}
    rec |= {k: row.get(k) for k in ("n_x", "n_u", "N", "objective", "status", "solver")}
    rec["design_time"] = (row.get("wall_ms") or 0.0) / 1e3
    rec["contradiction"] = None
    t1 = time.perf_counter()
    if row["status"] == "feasible":
        text = (directory / row["certificate"]).read_text()
        rep = verify_certificate(parse_certificate(text, "campaign"), exact=True)
        rec["exact"] = rep.valid
        rec["min_margin_exact"] = rep.min_margin
        if not rep.valid:
            rec["contradiction"] = "feasible verdict but verify --exact rejects: " + rep.message
    elif row["status"] == "infeasible" and not row.get("infeasibility"):
        rec["cross_result"] = "precheck"
        rec["message"] = row.get("message")
    elif row["status"] == "infeasible":
        proof = verify_certificate(Certificate.read(directory / row["infeasibility"]))
        rec["farkas_valid"] = proof.valid
        if not proof.valid:
            rec["contradiction"] = "infeasible verdict but its certificate fails: " + proof.message
        solver, _, bound = str(row["solver"]).partition("+")
        problem = task.load()
        form = build_formulation(problem)
        other = "scs" if solver == "clarabel" else "clarabel"
        xc = _other_solver(form, problem, other, bool(bound))
        rec["cross"] = xc
        if xc.get("point_valid"):
            rec["contradiction"] = (
                f"infeasible verdict ({solver}) but {other} found a point that verifies"
            )
            rec["cross_result"] = "contradiction"
        elif xc["status"] == "infeasible":
            rec["cross_result"] = "confirmed"
        elif xc["status"] == "infeasible_inaccurate":
            rec["cross_result"] = "confirmed (inaccurate)"
        else:
            rec["cross_result"] = "unconfirmed"
    else:
        rec["message"] = row.get("message")
    rec["check_time"] = time.perf_counter() - t1
    return rec


def summarize(records: list[dict[str, Any]], wall: float) -> dict[str, Any]:
    st = Counter(r["status"] for r in records)
    n = len(records)
    inf = [r for r in records if r["status"] == "infeasible"]
    fails = Counter(str(r.get("message"))[:80] for r in records if r["status"] == "failed")
    return {
        "problems": n,
        "feasible": st["feasible"],
        "infeasible": st["infeasible"],
        "undecided": st["undecided"],
        "failed": st["failed"],
        "failed_pct": 100.0 * st["failed"] / n if n else 0.0,
        "contradictions": sum(1 for r in records if r["contradiction"]),
        "feasible_exact_proved": sum(1 for r in records if r.get("exact")),
        "infeasible_farkas_checked": sum(1 for r in inf if r.get("farkas_valid")),
        "infeasible_cross": dict(Counter(r.get("cross_result") for r in inf)),
        "failure_classes": dict(fails),
        "by_method": {
            m: dict(Counter(r["status"] for r in records if r["method"] == m))
            for m in sorted({str(r["method"]) for r in records})
        },
        "wall_time_s": wall,
        "design_time_mean_s": sum(r["design_time"] for r in records) / n if n else 0.0,
        "design_time_max_s": max((r["design_time"] for r in records), default=0.0),
        "check_time_total_s": sum(r["check_time"] for r in records),
    }


def run(
    n: int | None = None,
    seed: int = 0,
    verbose: bool = False,
    solver: str | None = None,
    workers: int | None = 0,
    directory: str | None = None,
    only: int | None = None,
) -> dict[str, Any]:
    """Run the campaign's study (the first ``n`` tasks, or task ``only``) and cross-check
    every row; returns the summary with the records."""
    from lmisafe.studies.distributed import run_study

    study = campaign_study(seed, solver, n)
    if only is not None:
        study.tasks = [t for t in study.tasks if t.index == only]
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(directory) if directory else Path(tmp) / "campaign"
        result = run_study(study, d, workers=workers, resume=directory is not None)
        by_key = {t.key: t for t in study.tasks}
        records = []
        for row in result.rows:
            rec = check_row(row, by_key[row["key"]], d)
            records.append(rec)
            if verbose or rec["contradiction"] or rec["status"] == "failed":
                print(json.dumps(rec, default=str), file=sys.stderr, flush=True)
    summary = summarize(records, time.perf_counter() - t0)
    summary["seed"] = seed
    return {"summary": summary, "records": records}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("-n", type=int, default=None, help="the first N tasks (default all)")
    ap.add_argument("--seed", type=int, default=0, help="added to every generator's seed")
    ap.add_argument("--only", type=int, default=None, help="run just task K")
    ap.add_argument("--workers", type=int, default=None, help="default one per core; 0: serial")
    ap.add_argument("--dir", default=None, help="study results directory (resumed if present)")
    ap.add_argument("--out", default=None, help="write summary and records as JSON here")
    ap.add_argument("-v", "--verbose", action="store_true")
    ap.add_argument("--solver", default=None, help="first solver for every problem (e.g. ipm)")
    a = ap.parse_args(argv)
    verbose = a.verbose or a.only is not None
    result = run(a.n, a.seed, verbose, a.solver, a.workers, a.dir, a.only)
    if a.out:
        from lmisafe.checking.certificate import atomic_write_text

        atomic_write_text(a.out, json.dumps(result, indent=1, default=str) + "\n")
    print(json.dumps(result["summary"], indent=2))
    return 1 if result["summary"]["contradictions"] else 0


if __name__ == "__main__":
    sys.exit(main())
