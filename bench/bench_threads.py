"""ipm's BLAS threads: one against two, process-level, alternating (issue 21).

Each round runs ``lmisafe design`` on the same random Theorem 4 problem (n_x states, N
vertices, 1 input; bench/_problems.py) with ``solver.name: ipm`` in a fresh process, once
with ``LMISAFE_IPM_THREADS=1`` and once with ``=2``, alternating, and reports the median
wall time of each and their ratio, beside ``python -c "import cvxpy"`` in the same run.  Run
it quiet and under load (e.g. ``--load 1``: one busy-loop process per core beside it) to see
the rule of :func:`lmisafe.solving.direct.ipm_threads`.

Usage::

    .venv/bin/python bench/bench_threads.py --nx 16 --N 16 --rounds 5 [--load 2]
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import _problems


def _spin(stop: float) -> None:  # a busy core
    while time.time() < stop:
        pass


def _run(cmd: list[str], env: dict[str, str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, env=env, check=False, capture_output=True)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--nx", type=int, default=16)
    ap.add_argument("--N", type=int, default=16)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--load", type=int, default=0, help="busy-loop processes beside it")
    a = ap.parse_args()
    data = _problems.rand_problem(a.nx, a.N, 1)
    data["solver"] = {"name": "ipm", "fallback": False}
    data.setdefault("design", {})["objective"] = "max-trace"
    with tempfile.TemporaryDirectory() as tmp:
        f = Path(tmp) / "p.json"  # JSON is YAML
        f.write_text(json.dumps(data))
        design = [sys.executable, "-m", "lmisafe", "design", str(f), "-q"]
        base = [sys.executable, "-c", "import cvxpy"]
        load = [
            mp.Process(target=_spin, args=(time.time() + 3600,), daemon=True) for _ in range(a.load)
        ]
        for p in load:
            p.start()
        times: dict[str, list[float]] = {"import cvxpy": [], "1 thread": [], "2 threads": []}
        try:
            for _ in range(a.rounds):
                times["import cvxpy"].append(_run(base, dict(os.environ)))
                for k, n in (("1 thread", "1"), ("2 threads", "2")):
                    times[k].append(_run(design, dict(os.environ, LMISAFE_IPM_THREADS=n)))
        finally:
            for p in load:
                p.terminate()
    med = {k: statistics.median(v) for k, v in times.items()}
    print(f"n_x = {a.nx}, N = {a.N}, load {a.load}, {a.rounds} rounds, cores {os.cpu_count()}")
    for k, v in med.items():
        print(f"  {k:12s} {v:7.2f} s  ({v / med['import cvxpy']:.1f}x import cvxpy)")
    print(f"  2 threads / 1 thread: {med['2 threads'] / med['1 thread']:.2f}")


if __name__ == "__main__":
    main()
