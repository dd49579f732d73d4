"""Issue 30: what `lmisafe bound` costs, against the design it bounds.

Example 1 (problems/example1.yaml): the Theorem 4 max-h certificate is designed once; then,
interleaved in the same rounds, its design (the reference), the gain bound (witness search +
bisection + two replays) and, with ``--any-controller``, the viability kernel on 101^2 and
201^2 grids (hj-reachability, JAX on the CPU; JIT compilation included, one process per run).
Process-level wall times, medians over the rounds, and their ratios to the design.

    .venv/bin/python bench/bench_bound.py --rounds 3 [--any-controller]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import BIN, ROOT, interleaved, load_average, median, wall


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--any-controller", action="store_true")
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp())
    cert = tmp / "ex1.json"
    problem = str(ROOT / "problems" / "example1.yaml")
    lm = str(BIN / "lmisafe")
    design = [lm, "design", problem, "--objective", "max-h", "-q"]
    wall([*design, "-o", str(cert)])
    cmds = {
        "design max-h (reference)": design,
        "bound CERT (gain)": [lm, "bound", str(cert), "-q"],
    }
    if args.any_controller:
        cmds["bound CERT --any-controller"] = [lm, "bound", str(cert), "--any-controller", "-q"]
    times = interleaved(cmds, args.rounds)
    ref = median(times["design max-h (reference)"])
    print(f"{load_average()}; {args.rounds} rounds, medians")
    print("| command | median (s) | ratio to the design |")
    print("| --- | --- | --- |")
    for name, ts in times.items():
        print(f"| {name} | {median(ts):.2f} | {median(ts) / ref:.2f} |")


if __name__ == "__main__":
    main()
