"""Benchmark: what the gain radius (issue 31) costs, process-level.

A random 16-state, 8-vertex, 2-input problem (lmisafe.studies.generate.rand_problem, seed 0)
is designed once (not timed); then ``lmisafe verify`` of its certificate with the gain
radius (``gain_radius`` section: the radius conditions are checked too) and of the same
certificate without it are run interleaved, and the in-process cost of deriving the radius
(``checking.verify.with_gain_radius``) is timed.  Reports medians and the ratio.

Usage::

    .venv/bin/python bench/bench_gain_radius.py [--rounds 7]
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _timing import BIN, interleaved, load_average, median


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=7)
    args = ap.parse_args()
    import lmisafe
    from lmisafe.checking.certificate import Certificate
    from lmisafe.checking.verify import with_gain_radius
    from lmisafe.studies.generate import rand_problem

    prob = lmisafe.problem_from_dict(rand_problem(16, 8, 2, seed=0))
    t0 = time.perf_counter()
    res = lmisafe.design(prob)
    t_design = time.perf_counter() - t0
    if not res.feasible or res.certificate is None:
        print(f"design not feasible: {res.message}")
        return 1
    cert = dict(res.certificate)
    bare = {k: v for k, v in cert.items() if k != "gain_radius"}
    derive = []
    for _ in range(3):
        t0 = time.perf_counter()
        with_gain_radius(Certificate.of(bare))
        derive.append(time.perf_counter() - t0)
    with tempfile.TemporaryDirectory() as tmp:
        a, b = Path(tmp) / "radius.json", Path(tmp) / "bare.json"
        a.write_text(json.dumps(cert))
        b.write_text(json.dumps(bare))
        lm = str(BIN / "lmisafe")
        times = interleaved(
            {"with radius": [lm, "verify", str(a), "-q"], "without": [lm, "verify", str(b), "-q"]},
            args.rounds,
        )
    w, wo = median(times["with radius"]), median(times["without"])
    print(f"16 x 8 x 2, r = {cert['gain_radius']['r']:g}; {load_average()}")
    print(f"design (in process, once, radius included): {t_design:.2f} s")
    print(f"deriving the radius (in process, median of 3): {median(derive):.3f} s")
    print(f"verify with radius {w:.3f} s, without {wo:.3f} s, ratio {w / wo:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
