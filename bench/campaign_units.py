"""Verdicts in other units (issue 15): random plants, each designed as written and in random units.

For each seeded random problem (n_x 2-16, mostly small; n_u 1-2; N 1-4; saturated or not;
co-design or a given LQR gain; the paper or the exact formulation) the same plant is written
in random units -- states x' = T x with T diagonal (10^-8 .. 10^8 per state) or general (a
random rotation times such a diagonal), inputs u' = d u -- and both are designed through the
public API only (``lmisafe.problem_from_dict``, ``lmisafe.design``), so this script runs on
any commit.  Recorded per problem: both statuses; whether an ``infeasible`` verdict came with
checked evidence (``DesignResult.evidence``, a Farkas certificate; absent before issue 15);
and *contradictions*: one unit system feasible and verified (``verify --exact``) while the
other is called infeasible (the same plant: a certificate maps to the other units).

Usage::

    nice .venv/bin/python bench/campaign_units.py -n 200 --seed 1 --out units.json

Prints the counts (feasible / infeasible with evidence / infeasible without / undecided /
failed, per unit system) and the contradictions.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
import warnings
from collections import Counter
from typing import Any

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import numpy as np  # noqa: E402

warnings.filterwarnings("ignore")

SIZES = (2, 2, 2, 3, 3, 4, 4, 6, 8, 12, 16)


def _spd(rng: np.random.Generator, n: int, cond: float) -> np.ndarray:
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    M = Q @ np.diag(np.exp(rng.uniform(0.0, math.log(cond), n))) @ Q.T
    return (M + M.T) / 2


def base_problem(seed: int, k: int) -> dict[str, Any]:
    """Problem ``k``: a random plant in unit-sized coordinates (a raw mapping, as from YAML)."""
    from scipy.linalg import solve_continuous_are

    rng = np.random.default_rng([seed, k, 15])
    n = int(rng.choice(SIZES))
    nu = int(rng.integers(1, 3))
    N = int(rng.integers(1, 5)) if n <= 8 else int(rng.integers(1, 3))
    A0 = rng.standard_normal((n, n)) / math.sqrt(n)
    A0 += (rng.uniform(-0.3, 0.8) - np.linalg.eigvals(A0).real.max()) * np.eye(n)
    B0 = rng.standard_normal((n, nu))
    spread = rng.uniform(0.0, 0.3)
    verts = []
    for _ in range(N):
        A = A0 + spread * rng.standard_normal((n, n)) / math.sqrt(n)
        B = B0 + 0.3 * spread * rng.standard_normal((n, nu))
        verts.append({"A": A.tolist(), "B": B.tolist()})
    S = _spd(rng, n, rng.uniform(1.0, 10.0))
    H = _spd(rng, n, rng.uniform(1.0, 10.0))
    L = np.linalg.cholesky(S)
    Li = np.linalg.inv(L)
    hmax = float(np.linalg.eigvalsh(Li @ H @ Li.T).min())
    t = float(rng.choice([rng.uniform(0.02, 0.3), rng.uniform(0.3, 1.0)]))
    d: dict[str, Any] = {
        "name": f"units-{seed}-{k}",
        "system": {"vertices": verts},
        "initial": {"H": H.tolist(), "h": t * hmax},
        "safe": {"S": S.tolist(), "s": 1.0},
        "design": {
            "objective": "feasibility" if rng.random() < 0.5 else "max-trace",
            "formulation": "exact" if rng.random() < 0.5 else "paper",
        },
    }
    if rng.random() < 0.6:
        d["saturation"] = {"u_max": rng.uniform(0.5, 3.0, nu).tolist()}
    if rng.random() < 0.3:  # a given gain: LQR on the first vertex (analysis methods)
        try:
            X = solve_continuous_are(np.array(verts[0]["A"]), B0, np.eye(n), np.eye(nu))
            d["controller"] = {"K": (-B0.T @ X / (1.0 + rng.uniform(0, 3))).tolist()}
        except (np.linalg.LinAlgError, ValueError):
            pass
    return d


def in_units(raw: dict[str, Any], seed: int, k: int) -> dict[str, Any]:
    """The same plant with x' = T x, u' = d u (random T, d): A' = T A T^-1, B' = T B / d,
    H' = T^-T H T^-1, S' likewise, u_max' = d u_max, K' = d K T^-1 (without saturation one d
    for all inputs, and Corollary 5's input_bound times d)."""
    rng = np.random.default_rng([seed, k, 16])
    n = len(raw["initial"]["H"])
    nu = len(raw["system"]["vertices"][0]["B"][0])
    # one overall unit 10^-8 .. 10^8 times per-state units within 10^-3 .. 10^3 of it (states
    # farther apart make H and S numerically singular in float64: refused as input)
    diag = 10.0 ** (rng.uniform(-8, 8) + rng.uniform(-3, 3, n))
    T = np.diag(diag)
    if rng.random() < 0.4:
        Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
        T = Q @ T
    Ti = np.linalg.inv(T)
    dv = 10.0 ** rng.uniform(-6, 6, nu)
    out = json.loads(json.dumps(raw))
    if "saturation" not in raw:  # Corollary 5's scalar gain bound |K_(j) x| <= input_bound
        dv = np.full(nu, dv[0])  # is the same statement in the new units only for d = c I
        out["design"]["input_bound"] = 10.0 * float(dv[0])
    out["name"] += "-units"
    out["system"]["vertices"] = [
        {"A": (T @ np.array(v["A"]) @ Ti).tolist(), "B": (T @ np.array(v["B"]) / dv).tolist()}
        for v in raw["system"]["vertices"]
    ]
    for sec, key in (("initial", "H"), ("safe", "S")):
        M = Ti.T @ np.array(raw[sec][key]) @ Ti
        out[sec][key] = ((M + M.T) / 2).tolist()
    if "saturation" in raw:
        out["saturation"]["u_max"] = (np.array(raw["saturation"]["u_max"]) * dv).tolist()
    if "controller" in raw:
        out["controller"]["K"] = (dv[:, None] * np.array(raw["controller"]["K"]) @ Ti).tolist()
    out["units"] = {"T_cond": float(np.linalg.cond(T)), "d": dv.tolist()}
    return out


def _design(raw: dict[str, Any]) -> dict[str, Any]:
    import lmisafe

    data = {k: v for k, v in raw.items() if k != "units"}
    t0 = time.perf_counter()
    try:
        prob = lmisafe.problem_from_dict(data, source=data["name"])
    except lmisafe.InputError as e:
        return {"status": "bad-input", "message": str(e)[:200]}
    try:
        res = lmisafe.design(prob)
    except Exception as e:  # a crash inside lmisafe: counted (never expected)
        return {"status": "crash", "message": f"{type(e).__name__}: {e}"[:200]}
    rec: dict[str, Any] = {
        "status": str(res.status),
        "method": prob.method,
        "time": time.perf_counter() - t0,
        "message": res.message[:300],
    }
    ev = getattr(res, "evidence", None)
    rec["evidence"] = bool(ev is not None and getattr(ev, "proved", False))
    if res.certificate is not None:
        rec["exact"] = bool(lmisafe.verify_certificate(res.certificate, exact=True).valid)
    return rec


def run_one(seed: int, k: int) -> dict[str, Any]:
    raw = base_problem(seed, k)
    moved = in_units(raw, seed, k)
    a, b = _design(raw), _design(moved)
    rec = {
        "k": k,
        "n_x": len(raw["initial"]["H"]),
        "base": a,
        "units": b,
        "units_info": moved["units"],
    }
    contra = None
    for x, y, name in ((a, b, "units"), (b, a, "base")):
        if x["status"] == "feasible" and x.get("exact") and y["status"] == "infeasible":
            contra = f"feasible and exact-verified in one unit system, infeasible in {name}"
    rec["contradiction"] = contra
    return rec


def summarize(records: list[dict[str, Any]], wall: float) -> dict[str, Any]:
    out: dict[str, Any] = {"problems": len(records), "wall_time_s": wall}
    for side in ("base", "units"):
        c = Counter()
        for r in records:
            s = r[side]["status"]
            if s == "infeasible":
                s = "infeasible (proved)" if r[side].get("evidence") else "infeasible (unproved)"
            c[s] += 1
        out[side] = dict(c)
    out["same_verdict"] = sum(r["base"]["status"] == r["units"]["status"] for r in records)
    out["contradictions"] = sum(1 for r in records if r["contradiction"])
    out["feasible_not_exact"] = sum(
        1
        for r in records
        for s in ("base", "units")
        if r[s]["status"] == "feasible" and not r[s].get("exact")
    )
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("-n", type=int, default=200)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", default=None)
    ap.add_argument("-v", "--verbose", action="store_true")
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    records = []
    for k in range(a.n):
        rec = run_one(a.seed, k)
        records.append(rec)
        if a.verbose or rec["contradiction"]:
            print(json.dumps(rec, default=str), file=sys.stderr, flush=True)
        elif (k + 1) % 20 == 0:
            print(f"... {k + 1}/{a.n}", file=sys.stderr, flush=True)
    summary = summarize(records, time.perf_counter() - t0)
    if a.out:
        with open(a.out, "w") as fh:
            json.dump({"summary": summary, "records": records}, fh, indent=1, default=str)
    print(json.dumps(summary, indent=2))
    return 1 if summary["contradictions"] else 0


if __name__ == "__main__":
    raise SystemExit(main())
