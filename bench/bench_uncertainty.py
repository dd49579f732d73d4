"""How fast hostile expressions are refused, and how long 12 parameters (4096 vertices) take.

Run: .venv/bin/python bench/bench_uncertainty.py   (not a test: timings vary by machine)
"""

from __future__ import annotations

import time

from lmisafe import problem_from_dict
from lmisafe.errors import InputError
from lmisafe.model.expressions import EXPR_LIMITS

L = EXPR_LIMITS["length"]
HOSTILE = [
    "9**9**9**9",
    "'a'*10**10",
    "__import__('os').system('true')",
    "().__class__.__bases__[0].__subclasses__()",
    "(" * (L // 2 - 1) + "m" + ")" * (L // 2 - 1),
    "[" * (L // 2 - 1) + "m" + "]" * (L // 2 - 1),
    "-" * (L - 1) + "m",
    "m" + "**m" * (L // 3 - 1),
    "9" * L,
    "1" + "*9" * (L // 2 - 1),
    "(m*1e300)**64",
]


def problem(params: dict, entry: str) -> dict:
    return {
        "system": {"parameters": params, "A": [[0, 1], [entry, -1]], "B": [[0], [1]]},
        "saturation": {"u_max": 0.5},
        "initial": {"H": [[1, 0], [0, 1]], "h": 0.16},
        "safe": {"S": [[1, 0], [0, 1]], "s": 1.0},
    }


def main() -> None:
    for entry in HOSTILE:
        t0 = time.perf_counter()
        try:
            problem_from_dict(problem({"m": [0.5, 1.5]}, entry))
            verdict = "ACCEPTED"
        except InputError as e:
            verdict = "refused: " + str(e).split(": ", 2)[-1][:70]
        ms = (time.perf_counter() - t0) * 1e3
        print(f"{ms:8.2f} ms  {entry[:40]!r:44} {verdict}")
    params = {f"p{i}": [0, 1] for i in range(12)}
    entry = " + ".join(f"p{i}" for i in range(12))
    t0 = time.perf_counter()
    p = problem_from_dict(problem(params, entry))
    print(f"{(time.perf_counter() - t0) * 1e3:8.2f} ms  12 parameters -> {p.N} vertices")
    entry = "*".join(f"p{i}" for i in range(12)) + " + (p0 - 0.5)**2"
    t0 = time.perf_counter()
    p = problem_from_dict(problem(params, entry))
    print(
        f"{(time.perf_counter() - t0) * 1e3:8.2f} ms  12 parameters, non-affine entry -> "
        f"{p.N} vertices, {len(p.warnings)} warning"
    )


if __name__ == "__main__":
    main()
