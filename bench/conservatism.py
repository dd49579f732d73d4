"""Conservatism study (issue 17): the largest certified h of each less conservative method
relative to Theorem 4 on random saturated polytopic systems.

    python bench/conservatism.py [-n 200] [--seed 0] [--pieces 2] [--u-max 0.5] [--spread 5]
        [--json out.json]

Systems: :func:`bench._problems.rand_problem` (mildly unstable A_0, Gaussian B_0, so
stabilizable) with n_x in 2..4, n_u in 1..2, N in 2..4 drawn per problem, its vertices'
deviation from their mean scaled by ``--spread`` (the generator's uncertainty is tuned for
feasibility at large sizes, not for conservatism) and saturation limits ``--u-max`` (the
generator's 10 never binds on the unit safe disc).  Every method runs ``max-h`` in its exact
formulation through :func:`lmisafe.design` (every answer verified; a method that does not
certify counts as h = 0).  ``hull`` runs with ``--pieces`` J.

Reported per method: the median and the range of h / h_Theorem4 over the problems where
Theorem 4 certifies, the fraction strictly better (h > h_T4 (1 + 1e-4): beyond solver noise
and the 6-digit rounding of h), how often it did not certify, and the median time.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _problems import rand_problem

import lmisafe
from lmisafe.methods import all_methods, get_method

#: Relative improvement over Theorem 4 that counts as strictly better.
BETTER = 1e-4


def methods(reference: str) -> list[str]:
    """The registered co-design methods under saturation, of the same time kind, other than
    ``reference``."""
    ref = get_method(reference)
    # one-ellipsoid methods with a paper formulation first, methods with pieces last
    order = sorted(all_methods(), key=lambda m: (m.pieces, "paper" not in m.formulations, m.name))
    return [
        m.name
        for m in order
        if m.name != reference
        and m.gain == ref.gain
        and m.saturation == ref.saturation
        and m.time == ref.time  # the random plants are continuous-time
    ]


def problem_data(k: int, seed: int, u_max: float, spread: float) -> dict[str, Any]:
    """The k-th random problem (sizes drawn from its own seed)."""
    rng = np.random.default_rng([seed, k])
    n, nu, N = int(rng.integers(2, 5)), int(rng.integers(1, 3)), int(rng.integers(2, 5))
    d = rand_problem(n, N, nu, seed=seed * 100_003 + k)
    A = np.array([v["A"] for v in d["system"]["vertices"]])
    B = np.array([v["B"] for v in d["system"]["vertices"]])
    A = A.mean(axis=0) + spread * (A - A.mean(axis=0))
    B = B.mean(axis=0) + spread * (B - B.mean(axis=0))
    verts = zip(A, B, strict=True)
    d["system"]["vertices"] = [{"A": a.tolist(), "B": b.tolist()} for a, b in verts]
    d["saturation"] = {"u_max": [u_max] * nu}
    return d


def largest_h(data: dict[str, Any], method: str, pieces: int) -> tuple[float, float, str]:
    """(h, seconds, status) of one verified max-h design (h = 0 when none certifies)."""
    design = {"method": method, "formulation": "exact", "objective": "max-h"}
    if get_method(method).pieces:
        design["pieces"] = pieces
    problem = lmisafe.problem_from_dict({**data, "design": design})
    t0 = time.perf_counter()
    res = lmisafe.design(problem)
    dt = time.perf_counter() - t0
    if res.feasible and res.certificate is not None:
        return float(res.certificate["problem"]["initial"]["h"]), dt, res.status
    return 0.0, dt, res.status


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-n", type=int, default=200, help="number of random problems")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--pieces", type=int, default=2, help="J for hull")
    ap.add_argument("--u-max", type=float, default=0.5)
    ap.add_argument("--spread", type=float, default=5.0)
    ap.add_argument("--reference", default="theorem4")
    ap.add_argument("--json", type=Path, default=None, help="write every result here")
    args = ap.parse_args(argv)
    names = methods(args.reference)
    records = []
    t_start = time.perf_counter()
    for k in range(args.n):
        data = problem_data(k, args.seed, args.u_max, args.spread)
        rec: dict[str, Any] = {
            "k": k,
            "n_x": len(data["initial"]["H"]),
            "n_u": len(data["saturation"]["u_max"]),
            "N": len(data["system"]["vertices"]),
        }
        for name in [args.reference, *names]:
            h, dt, status = largest_h(data, name, args.pieces)
            rec[name] = {"h": h, "time": dt, "status": status}
        records.append(rec)
        ref = rec[args.reference]["h"]
        ratios = " ".join(f"{nm}={rec[nm]['h'] / ref:.4f}" if ref else f"{nm}=-" for nm in names)
        print(
            f"[{k + 1}/{args.n}] n_x={rec['n_x']} n_u={rec['n_u']} N={rec['N']} "
            f"h_T4={ref:.4g} {ratios}",
            file=sys.stderr,
            flush=True,
        )
    total = time.perf_counter() - t_start
    base = [r for r in records if r[args.reference]["h"] > 0]
    print(
        f"{args.n} problems (seed {args.seed}, u_max {args.u_max:g}, spread {args.spread:g}, "
        f"hull J = {args.pieces}); {len(base)} where {args.reference} certifies; "
        f"{total:.0f} s in all\n"
    )
    print(
        "| method | median h / h_T4 | min | max | strictly better | no certificate "
        "| median time (s) |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for name in [args.reference, *names]:
        ratios = [r[name]["h"] / r[args.reference]["h"] for r in base]
        better = sum(x > 1 + BETTER for x in ratios)
        none = sum(r[name]["h"] == 0 for r in records)
        t_med = statistics.median(r[name]["time"] for r in records)
        label = name + (f" (J = {args.pieces})" if get_method(name).pieces else "")
        pct = 100 * better / max(len(base), 1)
        print(
            f"| {label} | {statistics.median(ratios):.4f} | {min(ratios):.4f} | "
            f"{max(ratios):.4f} | {better}/{len(base)} ({pct:.0f} %) "
            f"| {none} | {t_med:.2f} |"
        )
    if args.json is not None:
        args.json.write_text(json.dumps(records, indent=1) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
