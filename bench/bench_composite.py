"""What ``hull-composite`` costs (issue 30): process-level medians over interleaved rounds,
ratios to Theorem 4 (exact) in the same run.

Cells (each one fresh ``lmisafe design FILE --json -q`` process, ``--objective``: max-trace
by default, one program per design; max-h runs every method's scalar search, and for
hull-composite the multiplier alternation):

* ``theorem4``: the baseline, exact formulation;
* ``hull, J = 2``: one linear gain (its (xi, lambda) grid and refinement);
* ``hull-composite, J = 2`` and ``J = 4``: the scalar grid, then the alternation.

on the random problem of bench/_problems.py (seed 0, ``--size``, default 16x8x2) and on
Example 1 (``problems/example1-composite.yaml``, J = 4), whose h is printed beside.

Usage::

    .venv/bin/python bench/bench_composite.py [--rounds 3] [--size 16x8x2] [--objective max-h]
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

ROOT = Path(__file__).resolve().parent.parent


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--size", default="16x8x2")
    ap.add_argument("--objective", default="max-trace")
    args = ap.parse_args()
    n, N, nu = (int(x) for x in args.size.split("x"))
    base = _problems.rand_problem(n, N, nu, 0)
    design = {"formulation": "exact", "objective": args.objective}
    cells = {
        "theorem4": {"method": "theorem4"},
        "hull, J = 2": {"method": "hull", "pieces": 2},
        "hull-composite, J = 2": {"method": "hull-composite", "pieces": 2},
        "hull-composite, J = 4": {"method": "hull-composite", "pieces": 4},
    }
    ex1 = str(ROOT / "problems" / "example1-composite.yaml")
    with tempfile.TemporaryDirectory() as tmp:
        cmds = {}
        for name, extra in cells.items():
            f = Path(tmp) / f"{name.replace(' ', '_').replace(',', '').replace('=', '')}.json"
            f.write_text(json.dumps({**base, "design": {**design, **extra}}))
            cmds[f"{args.size} {name}"] = [sys.executable, "-m", "lmisafe", "design", str(f)]
        cmds["Example 1 hull-composite, J = 4, max-h"] = [
            *(sys.executable, "-m", "lmisafe", "design", ex1)
        ]
        cmds["Example 1 theorem4, max-h"] = [
            sys.executable,
            *("-m", "lmisafe", "design", str(ROOT / "problems" / "example1.yaml")),
            *("--set", "design.objective=max-h", "--set", "design.formulation=exact"),
        ]
        outcome = {}
        times: dict[str, list[float]] = {k: [] for k in cmds}
        for r in range(args.rounds):  # interleaved rounds; the first also reads the verdicts
            for name, cmd in cmds.items():
                t0 = time.perf_counter()
                out = subprocess.run([*cmd, "--json", "-q"], capture_output=True, text=True)
                times[name].append(time.perf_counter() - t0)
                if r == 0:
                    doc = json.loads(out.stdout) if out.stdout.strip() else {}
                    h = doc.get("problem", {}).get("initial", {}).get("h")
                    outcome[name] = (doc.get("status", f"exit {out.returncode}"), h)
                print(f"round {r + 1} {name}: {times[name][-1]:.2f} s", file=sys.stderr, flush=True)
    ref = _timing.median(times[f"{args.size} theorem4"])
    print(f"{args.rounds} rounds, objective {args.objective}, {_timing.load_average()}")
    print("| cell | verdict | h | median s | ratio to theorem4 (random) |")
    print("| --- | --- | --- | --- | --- |")
    for name, ts in times.items():
        st, h = outcome[name]
        med = _timing.median(ts)
        hv = "" if h is None else f"{h:.6g}"
        print(f"| {name} | {st} | {hv} | {med:.2f} | {med / ref:.2f}x |")


if __name__ == "__main__":
    main()
