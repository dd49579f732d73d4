"""``lmisafe study`` on this machine: the default LocalCluster against a serial in-process loop
over the same tasks, and Dask's per-task overhead (issue 20's benchmark, not a test).

Usage::

    nice .venv/bin/python bench/bench_study.py                 # 203 problems x 3 variants
    nice .venv/bin/python bench/bench_study.py --count 2       # a quick one

The study: generated problems (``lmisafe.studies.generate``) with n_x 2..8, n_u 1, N 2,
``--count`` seeds per size, objective max-trace, three variants (Theorem 4 paper and exact
formulations, pd-sector exact).  It is run twice into fresh directories: serially in this
process (``workers=0``, the same compiled-program cache) and on the default LocalCluster
(one worker process per core).  Printed: the wall times, the throughput ratio, and the
per-task overhead: on each worker, the gap between the end of one task and the start of the
next (scheduling, transfer of the task and of the result), median and quartiles, next to the
median in-process task time; and the aggregate (workers x wall - sum of task times) / tasks,
which also counts the workers' start-up and the idle tail.
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import statistics
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

VARIANTS = [
    {"label": "theorem4-paper", "method": "theorem4", "formulation": "paper"},
    {"label": "theorem4-exact", "method": "theorem4", "formulation": "exact"},
    {"label": "pd-sector-exact", "method": "pd-sector", "formulation": "exact"},
]


def main(argv: list[str] | None = None) -> int:
    from lmisafe.studies.distributed import run_study
    from lmisafe.studies.study import study_from_dict

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--count", type=int, default=29, help="seeds per n_x (7 sizes)")
    ap.add_argument("--workers", type=int, default=None, help="default: one per core")
    ap.add_argument("--out", default=None, help="write the numbers as JSON here")
    a = ap.parse_args(argv)
    body = {
        "name": "bench",
        "problems": [{"generate": {"n_x": "2:8:1", "n_u": 1, "N": 2, "count": a.count}}],
        "objective": "max-trace",
        "methods": VARIANTS,
    }
    study = study_from_dict(body, source="bench_study")
    n = len(study.tasks)
    print(f"{len(study.problems)} problems x {len(VARIANTS)} variants = {n} tasks", flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        serial = run_study(study, Path(tmp) / "serial", workers=0)
        t_serial = time.perf_counter() - t0
        t0 = time.perf_counter()
        dask = run_study(study, Path(tmp) / "dask", workers=a.workers)
        t_dask = time.perf_counter() - t0
    same = {r["key"]: r["status"] for r in serial.rows} == {
        r["key"]: r["status"] for r in dask.rows
    }
    by_worker: dict[int, list[tuple[float, float]]] = defaultdict(list)
    for r in dask.rows:
        by_worker[r["worker"]].append((r["started"], r["started"] + r["wall_ms"] / 1e3))
    gaps = []
    for spans in by_worker.values():
        spans.sort()
        gaps += [(s1 - e0) * 1e3 for (_, e0), (s1, _) in itertools.pairwise(spans)]
    gaps = [g for g in gaps if g >= 0]
    q = statistics.quantiles(gaps, n=4) if len(gaps) > 1 else [float("nan")] * 3
    work = sum(r["wall_ms"] for r in dask.rows) / 1e3
    res = {
        "tasks": n,
        "workers": dask.workers,
        "serial_s": t_serial,
        "dask_s": t_dask,
        "speedup": t_serial / t_dask,
        "same_verdicts": same,
        "counts_serial": dict(serial.counts),
        "counts_dask": dict(dask.counts),
        "gap_ms_median": q[1],
        "gap_ms_q1_q3": [q[0], q[2]],
        "task_ms_median_serial": statistics.median(r["wall_ms"] for r in serial.rows),
        "task_ms_median_dask": statistics.median(r["wall_ms"] for r in dask.rows),
        "aggregate_overhead_ms": (dask.workers * dask.wall_s - work) / n * 1e3,
    }
    print(json.dumps(res, indent=2))
    if a.out:
        Path(a.out).write_text(json.dumps(res, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
