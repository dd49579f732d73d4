"""Process-level timing shared by the benchmark scripts in ``bench/`` (not a test module).

The machines these run on are noisy shared boxes, so every figure is a *median* over rounds
and is read against a reference command run *interleaved in the same rounds* (load changes
then hit all commands alike): report ratios, not single absolute times, and the load
average next to each table (:func:`load_average`).
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

__all__ = [
    "BIN",
    "ROOT",
    "Run",
    "interleaved",
    "load_average",
    "median",
    "run_limited",
    "wall",
]

ROOT = Path(__file__).resolve().parent.parent
BIN = Path(sys.executable).parent


def wall(cmd: Sequence[str], *, check: bool = True, ok_codes: Sequence[int] = (0,)) -> float:
    """Wall time (s) of one process run, output discarded; raises when ``check`` and the exit
    code is not in ``ok_codes``."""
    t0 = time.perf_counter()
    r = subprocess.run(list(cmd), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    dt = time.perf_counter() - t0
    if check and r.returncode not in ok_codes:
        raise SystemExit(f"{' '.join(cmd)} exited {r.returncode}: {r.stderr.decode()[:400]}")
    return dt


def interleaved(
    cmds: Mapping[str, Sequence[str]], rounds: int, *, warm: bool = True
) -> dict[str, list[float]]:
    """Run every command once per round, in turn (after one untimed warm-up run each, which
    fills the file cache and writes the ``.pyc`` files); the wall times per command."""
    if warm:
        for cmd in cmds.values():
            wall(cmd)
    times: dict[str, list[float]] = {k: [] for k in cmds}
    for _ in range(rounds):
        for name, cmd in cmds.items():
            times[name].append(wall(cmd))
    return times


def median(xs: Sequence[float]) -> float:
    return statistics.median(xs) if xs else float("nan")


def load_average() -> str:
    """``load average 2.71 3.00 3.19 (2 cores)`` (1, 5, 15 minutes), for the tables."""
    try:
        a, b, c = os.getloadavg()
    except OSError:  # pragma: no cover - not on every platform
        return "load average unknown"
    return f"load average {a:.2f} {b:.2f} {c:.2f} ({os.cpu_count()} cores)"


@dataclass
class Run:
    """One process run under a time limit."""

    returncode: int | None
    stdout: str
    stderr: str
    wall: float
    timed_out: bool


def run_limited(cmd: Sequence[str], timeout: float) -> Run:
    """Run ``cmd`` with a wall-time limit; the child (and its process group) is killed when the
    limit passes, and ``timed_out`` is set."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(
        list(cmd), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True
    )
    try:
        out, err = proc.communicate(timeout=timeout)
        return Run(proc.returncode, out, err, time.perf_counter() - t0, False)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, 9)
        out, err = proc.communicate()
        return Run(None, out, err, time.perf_counter() - t0, True)
