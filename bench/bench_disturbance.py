"""What a disturbance costs (issue 29): a 16 x 8 x 2 design, process level, medians over
interleaved rounds, ratios to plain Theorem 4 (exact, max-trace) in the same run.

Cells (each one fresh ``lmisafe design FILE --json -q`` process on the random problem of
bench/_problems.py, seed 0, with E = input):

* ``theorem4``: no disturbance (the baseline);
* ``energy, rho given``: one program with (26-E) (``disturbance.rho: 0.5``), max-trace;
* ``energy max-disturbance``: the rho search (grid + golden section, each probe verified);
* ``amplitude max-disturbance``: the lambda search.

Usage::

    .venv/bin/python bench/bench_disturbance.py [--rounds 3] [--size 16x8x2]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import _problems
import _timing


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--size", default="16x8x2")
    args = ap.parse_args()
    n, N, nu = (int(x) for x in args.size.split("x"))
    base = _problems.rand_problem(n, N, nu, 0)
    base["design"] = {"method": "theorem4", "formulation": "exact", "objective": "max-trace"}
    cells = {
        "theorem4": {},
        "energy, rho given": {"disturbance": {"E": "input", "energy": 1e-4, "rho": 0.5}},
        "energy max-disturbance": {
            "disturbance": {"E": "input", "energy": 1e-4},
            "design": {**base["design"], "objective": "max-disturbance"},
        },
        "amplitude max-disturbance": {
            "disturbance": {"E": "input", "amplitude": 1e-3},
            "design": {**base["design"], "objective": "max-disturbance"},
        },
    }
    with tempfile.TemporaryDirectory() as tmp:
        cmds = {}
        for name, extra in cells.items():
            f = Path(tmp) / f"{name.replace(' ', '_').replace(',', '')}.json"
            f.write_text(json.dumps({**base, **extra}))
            cmds[name] = [sys.executable, "-m", "lmisafe", "design", str(f), "--json", "-q"]
        outcome = {}
        times: dict[str, list[float]] = {k: [] for k in cmds}
        for r in range(args.rounds):  # interleaved rounds; the first also reads the verdicts
            for name, cmd in cmds.items():
                t0 = time.perf_counter()
                out = subprocess.run(cmd, capture_output=True, text=True)
                times[name].append(time.perf_counter() - t0)
                if r == 0:
                    doc = json.loads(out.stdout) if out.stdout.strip() else {}
                    dist = doc.get("problem", {}).get("disturbance", {})
                    level = dist.get("energy", dist.get("amplitude"))
                    probes = len(doc.get("search", {}).get("probes", []))
                    outcome[name] = (doc.get("status", f"exit {out.returncode}"), level, probes)
                print(f"round {r + 1} {name}: {times[name][-1]:.2f} s", file=sys.stderr, flush=True)
    ref = _timing.median(times["theorem4"])
    print(f"{args.size} (n_x x N x n_u), {args.rounds} rounds, {_timing.load_average()}")
    print("| cell | verdict | level | probes | median s | ratio to theorem4 |")
    print("| --- | --- | --- | --- | --- | --- |")
    for name, ts in times.items():
        st, level, probes = outcome[name]
        med = _timing.median(ts)
        lv = "" if level is None else f"{level:.6g}"
        print(f"| {name} | {st} | {lv} | {probes or ''} | {med:.2f} | {med / ref:.2f} |")


if __name__ == "__main__":
    main()
