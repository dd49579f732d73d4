"""Issue 28: what a design with a dynamic controller costs at 16 states x 8 vertices x 2 inputs.

The loop: a random 8-state plant (8 vertices, 2 inputs, 2 outputs) under an observer-based
controller (8 states: LQR gain and LQR-dual observer for the mean plant), so zeta has 16
states; ``dynamic-analysis`` (given controller) and ``anti-windup`` (Ec designed), each
``max-trace``.  Baseline in the same rounds: ``theorem4`` on the 16 x 8 x 2 random problem
of the performance suite (``lmisafe.studies.generate.rand_problem``).  Process-level wall
times (``lmisafe design FILE -q``), medians over interleaved rounds, and their ratios.

    .venv/bin/python bench/bench_loop.py --rounds 5
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np
import scipy.linalg
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import BIN, interleaved, load_average, median

from lmisafe.studies.generate import rand_problem


def loop_problem(n: int = 8, N: int = 8, nu: int = 2, ny: int = 2, seed: int = 0) -> dict:
    """The plant of :func:`rand_problem` with an observer-based controller (module doc)."""
    d = rand_problem(n, N, nu, seed, h=1e-3, u_max=10.0)
    rng = np.random.default_rng(seed + 1)
    C = rng.standard_normal((ny, n))
    A = np.mean([np.array(v["A"]) for v in d["system"]["vertices"]], axis=0)
    B = np.mean([np.array(v["B"]) for v in d["system"]["vertices"]], axis=0)
    X = scipy.linalg.solve_continuous_are(A, B, np.eye(n), np.eye(nu))
    K = -B.T @ X
    Y = scipy.linalg.solve_continuous_are(A.T, C.T, np.eye(n), np.eye(ny))
    L = Y @ C.T
    d["name"] = f"loop-{n}+{n}-{N}-{nu}"
    d["output"] = {"C": C.tolist()}
    d["controller"] = {
        "dynamic": {
            "Ac": (A + B @ K - L @ C).tolist(),
            "Bc": L.tolist(),
            "Cc": K.tolist(),
            "Dc": np.zeros((nu, ny)).tolist(),
        }
    }
    d["design"] = {"objective": "max-trace"}
    return d


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--rounds", type=int, default=5)
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp())
    files = {}
    base = rand_problem(16, 8, 2, 0)
    base["design"] = {"method": "theorem4", "objective": "max-trace", "formulation": "exact"}
    files["theorem4 16x8x2"] = base
    files["dynamic-analysis (8+8)x8x2"] = loop_problem()
    aw = loop_problem()
    aw["anti_windup"] = {"Ec": "design"}
    files["anti-windup (8+8)x8x2"] = aw
    cmds = {}
    for name, data in files.items():
        path = tmp / (name.split()[0] + ".yaml")
        path.write_text(yaml.safe_dump(data))
        cmds[name] = [str(BIN / "lmisafe"), "design", str(path), "-q"]
    times = interleaved(cmds, args.rounds)
    ref = median(times["theorem4 16x8x2"])
    print(f"{load_average()}; {args.rounds} rounds, medians")
    print("| design | median (s) | ratio to theorem4 |")
    print("| --- | --- | --- |")
    for name, ts in times.items():
        print(f"| {name} | {median(ts):.2f} | {median(ts) / ref:.2f} |")


if __name__ == "__main__":
    main()
