"""Static output feedback (issue 28): the cost of ``static-output`` against ``theorem4`` at
one size, process-level.

Each cell is one fresh process, ``lmisafe design FILE --json -q`` on the random Theorem 4
problem of bench/_problems.py (n_x states, N vertices, n_u inputs; max-trace, exact
formulation, Clarabel), for ``theorem4`` (full state) and for ``static-output`` with
y = C x, C = [I_ny 0] (the first n_y states measured) and, as a check of the
parametrization's cost alone, C = I (no restriction).  The commands run interleaved in the
same rounds (bench/_timing.py); reported: each verdict, the median wall seconds and the
ratio to ``theorem4``'s median of the same run, with the load average.

Usage::

    .venv/bin/python bench/bench_output.py --size 16x8 --nu 2 --ny 12 --rounds 3
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import _problems
import _timing
import numpy as np


def _files(n: int, N: int, nu: int, ny: int, tmp: Path) -> dict[str, Path]:
    base = _problems.rand_problem(n, N, nu, seed=0)
    base["design"] = {"objective": "max-trace", "formulation": "exact"}
    base["solver"] = {"name": "clarabel"}
    variants = {
        "theorem4": dict(base, design={**base["design"], "method": "theorem4"}),
        f"static-output C=[I_{ny} 0]": dict(
            base,
            output={"C": np.eye(ny, n).tolist()},
            design={**base["design"], "method": "static-output"},
        ),
        "static-output C=I": dict(
            base,
            output={"C": np.eye(n).tolist()},
            design={**base["design"], "method": "static-output"},
        ),
    }
    out = {}
    for i, (name, data) in enumerate(variants.items()):
        f = tmp / f"v{i}.json"
        f.write_text(json.dumps(data))
        out[name] = f
    return out


def _verdict(f: Path) -> str:
    cmd = [sys.executable, "-m", "lmisafe", "design", str(f), "--json", "-q"]
    r = subprocess.run(cmd, capture_output=True, text=True)
    try:
        return str(json.loads(r.stdout).get("status", "?"))
    except json.JSONDecodeError:
        return f"exit {r.returncode}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--size", default="16x8")
    ap.add_argument("--nu", type=int, default=2)
    ap.add_argument("--ny", type=int, default=12)
    ap.add_argument("--rounds", type=int, default=3)
    a = ap.parse_args()
    n, N = (int(v) for v in a.size.split("x"))
    with tempfile.TemporaryDirectory() as d:
        files = _files(n, N, a.nu, a.ny, Path(d))
        verdicts = {k: _verdict(f) for k, f in files.items()}
        cmds = {
            k: [sys.executable, "-m", "lmisafe", "design", str(f), "--json", "-q"]
            for k, f in files.items()
        }
        times = _timing.interleaved(cmds, a.rounds, warm=False)
    ref = _timing.median(times["theorem4"])
    print(f"{n} states x {N} vertices x {a.nu} inputs, {a.rounds} rounds; {_timing.load_average()}")
    print("| method | verdict | median wall (s) | ratio to theorem4 |")
    print("| --- | --- | ---: | ---: |")
    for k, ts in times.items():
        m = _timing.median(ts)
        print(f"| {k} | {verdicts[k]} | {m:.2f} | {m / ref:.2f} |")


if __name__ == "__main__":
    main()
