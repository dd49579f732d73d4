"""ipm against Clarabel where `auto` uses ipm (n_x = 12 and 16, N = 4): verdicts side by side.

For seeds 0-5, n_x in {12, 16} and h in {1e-3, 0.2, 0.5, 0.8} (bench/_problems.py, first
solver only, no fallback), prints both verdicts, times and whether a feasible certificate
passes ``verify --exact``; DIFFER marks a disagreement.

    .venv/bin/python bench/compare_ipm_clarabel.py
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _problems import rand_problem

import lmisafe
from lmisafe.checking.verify import verify_certificate


def main() -> None:
    for seed in range(6):
        for n in (12, 16):
            for h in (1e-3, 0.2, 0.5, 0.8):
                out = {}
                for s in ("ipm", "clarabel"):
                    d = rand_problem(n, 4, 1, seed=seed, h=h)
                    d["solver"] = {"name": s, "fallback": False}
                    t = time.perf_counter()
                    r = lmisafe.design(lmisafe.problem_from_dict(d))
                    dt = time.perf_counter() - t
                    ok = None
                    if r.status == "feasible":
                        assert r.certificate is not None
                        ok = verify_certificate(r.certificate, exact=True).valid
                    out[s] = (r.status, round(dt, 2), ok)
                differ = "" if out["ipm"][0] == out["clarabel"][0] else "DIFFER"
                print(seed, n, h, out, differ, flush=True)


if __name__ == "__main__":
    main()
