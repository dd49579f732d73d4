"""Large programs (issue 21): per size, the time to a verified certificate or to a verdict
with ipm, QICS and Clarabel as the only solver (or ``default``: the default policy,
``solver.name: auto`` with its fallback), beside ``python -c "import cvxpy"``.

Each cell is one fresh process, ``lmisafe design FILE --json`` on a random Theorem 4 problem
(bench/_problems.py; n_x states, N vertices, n_u inputs) with ``solver.name`` set, no
fallback, and ``solver.time_limit`` (the budget of issue 21: a spent one ends the design
without a verdict).  ``--infeasible`` makes every problem infeasible (I nearly as large as
S, tiny actuator limits), to time the verdict: ``infeasible`` needs a checked Farkas
certificate, else ``undecided``.  Reported: the verdict, wall seconds, and the ratio to
the median ``import cvxpy`` of the same run (three of them, before, between and after).

Usage::

    .venv/bin/python bench/bench_large.py --sizes 16x16,32x16,48x16,64x16 --nu 2 \\
        --solvers default,ipm,qics,clarabel --limit 300 [--infeasible] [--out bench/large.md]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import _problems


def _import_cvxpy() -> float:
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", "import cvxpy"], check=True)
    return time.perf_counter() - t0


def _cell(data: dict, solver: str, limit: float, tmp: Path) -> tuple[str, float]:
    if solver == "default":  # the default policy: auto, its fallback and bounded variant
        data = dict(data, solver={"time_limit": limit})
    else:
        data = dict(data, solver={"name": solver, "fallback": False, "time_limit": limit})
    f = tmp / f"{data['name']}-{solver}.json"
    f.write_text(json.dumps(data))
    cmd = [sys.executable, "-m", "lmisafe", "design", str(f), "--json", "-q"]
    t0 = time.perf_counter()
    try:
        out = subprocess.run(cmd, capture_output=True, text=True, timeout=limit * 3 + 120)
    except subprocess.TimeoutExpired:
        return "timeout", time.perf_counter() - t0
    wall = time.perf_counter() - t0
    try:
        status = json.loads(out.stdout).get("status", "?")
    except json.JSONDecodeError:
        status = f"exit {out.returncode}"
    return str(status), wall


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", default="16x16,32x16")
    ap.add_argument("--nu", type=int, default=2)
    ap.add_argument("--solvers", default="ipm,qics,clarabel")
    ap.add_argument("--limit", type=float, default=300.0)
    ap.add_argument("--infeasible", action="store_true")
    ap.add_argument("--out", type=Path)
    ap.add_argument(
        "--clarabel-max-nx",
        type=int,
        default=32,
        help="skip Clarabel above this n_x (at 64 x 16 it held 24 GiB; 32 x 16 took 305 s)",
    )
    a = ap.parse_args()
    sizes = [tuple(int(v) for v in s.split("x")) for s in a.sizes.split(",")]
    solvers = a.solvers.split(",")
    base = [_import_cvxpy()]
    rows: list[tuple[str, str, str, float]] = []
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        for k, (n, N) in enumerate(sizes):
            data = _problems.rand_problem(n, N, a.nu, 1)
            if a.infeasible:
                data["initial"]["h"] = 0.99
                data["saturation"] = {"u_max": [1e-3] * a.nu}
            for solver in solvers:
                if solver == "clarabel" and n > a.clarabel_max_nx:
                    rows.append((f"{n} x {N} x {a.nu}", solver, "skipped (--clarabel-max-nx)", 0.0))
                    continue
                status, wall = _cell(data, solver, a.limit, tmp)
                rows.append((f"{n} x {N} x {a.nu}", solver, status, wall))
                print(f"{n} x {N} x {a.nu}  {solver:9s} {status:12s} {wall:8.1f} s", flush=True)
            if k == len(sizes) // 2:
                base.append(_import_cvxpy())
    base.append(_import_cvxpy())
    ref = statistics.median(base)
    kind = "infeasible" if a.infeasible else "feasible"
    lines = [
        f"### Large programs ({kind}; limit {a.limit:g} s; import cvxpy {ref:.2f} s)",
        "",
        "| n_x / N / n_u | solver | verdict | wall s | x import cvxpy |",
        "| --- | --- | --- | --- | --- |",
    ]
    lines += [
        f"| {sz} | {sv} | {st} | {w:.1f} | {w / ref:.1f} |"
        if w > 0
        else f"| {sz} | {sv} | {st} | - | - |"
        for sz, sv, st, w in rows
    ]
    text = "\n".join(lines) + "\n"
    print(text)
    if a.out is not None:
        a.out.write_text(text)


if __name__ == "__main__":
    main()
