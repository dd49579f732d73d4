"""Benchmark: process-level wall time of ``lmisafe verify`` on Example 2's certificate.

Each round runs, interleaved (so machine load hits all alike), ``python -c "import numpy"``
(the reference) and ``lmisafe verify CERT`` in float and ``--exact`` modes, with the rich
table (default) and with ``--quiet``.  Reports the median over the rounds and the ratio to
the numpy import measured in the same run.  Targets (issue 3): float <= 2x, exact <= 3x.

Usage::

    .venv/bin/python bench/bench_verify.py [--rounds 15] [--cert FILE] [--check]

Without ``--cert`` the certificate is produced once by ``lmisafe design
problems/example2.yaml`` (not timed).  ``--check`` exits 1 when a target is missed.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _timing import BIN, ROOT, interleaved, load_average, median

TARGETS = {"float": 2.0, "exact": 3.0}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=15)
    ap.add_argument("--cert", type=Path)
    ap.add_argument("--check", action="store_true", help="exit 1 if a target is missed")
    args = ap.parse_args()
    lmisafe = str(BIN / "lmisafe")
    with tempfile.TemporaryDirectory() as tmp:
        cert = args.cert
        if cert is None:
            cert = Path(tmp) / "example2.cert.json"
            subprocess.run(
                [
                    lmisafe,
                    "design",
                    str(ROOT / "problems" / "example2.yaml"),
                    "-q",
                    "-o",
                    str(cert),
                ],
                check=True,
            )
        cmds = {
            "numpy import": [sys.executable, "-c", "import numpy"],
            "verify (float)": [lmisafe, "verify", str(cert)],
            "verify --quiet (float)": [lmisafe, "verify", str(cert), "--quiet"],
            "verify --exact": [lmisafe, "verify", str(cert), "--exact"],
            "verify --exact --quiet": [lmisafe, "verify", str(cert), "--exact", "--quiet"],
        }
        times = interleaved(cmds, args.rounds)
    med = {k: median(v) for k, v in times.items()}
    ref = med["numpy import"]
    print(f"median of {args.rounds} rounds, {sys.executable}, {load_average()}")
    missed = []
    for name, t in med.items():
        ratio = t / ref
        mode = "exact" if "exact" in name else "float" if "verify" in name else None
        target = f"(target <= {TARGETS[mode]:.0f}x)" if mode else ""
        if mode and ratio > TARGETS[mode]:
            missed.append(name)
            target += " MISSED"
        print(f"  {name:24s} {t * 1e3:7.1f} ms  {ratio:5.2f}x numpy import {target}")
    return 1 if args.check and missed else 0


if __name__ == "__main__":
    sys.exit(main())
