"""Verdict campaign: many random problems through ``lmisafe.design``, every verdict cross-checked.

For each random problem (seeded; n_x 1-5, n_u 1-3, N 1-4 vertices, saturated or not, OP2 or
feasibility):

* ``feasible``: the certificate is written to JSON text, read back with
  :func:`lmisafe.checking.certificate.parse_certificate` and must pass the exact rational check
  (what ``lmisafe verify --exact`` does).  A failure is a *contradiction*.
* ``infeasible``: the same formulation (the variant that was proved infeasible: plain, or
  with the Y bound of Theorem 4) is solved by the *other* solver (SCS when Clarabel proved it,
  Clarabel when SCS or lmisafe's ipm did).
  If the other solver returns a point that passes the independent check, the verdict was wrong:
  a *contradiction*.  If it also reports infeasibility the verdict is *confirmed*; anything
  else is *unconfirmed* (counted, not a contradiction).  The infeasibility certificate of the
  solver that proved it (its dual values, a Farkas certificate) is checked too: with the duals
  projected onto their cones, L(x) = sum_k <Lambda_k, g_k(x)> is affine and must be >= 0 at any
  feasible x; its constant part c0 < 0 and gradient a prove that no feasible point exists with
  ||x|| < -c0 / ||a|| (the *dual radius*, reported).
* ``failed``: counted and classified by the attempts' statuses.

Usage::

    nice .venv/bin/python bench/campaign.py -n 200 --seed 1 --out campaign.json
    nice .venv/bin/python bench/campaign.py --only 17 --seed 1 -v   # re-run one problem
    nice .venv/bin/python bench/campaign.py -n 300 --seed 4 --solver ipm   # ipm first

Prints the counts (feasible, infeasible, failed, contradictions), the cross-check and dual
check counts, and the timing.  Exit status 1 if there is any contradiction.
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

# cvxpy's "solution may be inaccurate" warnings: the statuses are recorded per attempt instead
warnings.filterwarnings("ignore", category=UserWarning, module="cvxpy")

# ----------------------------------------------------------------------------- problems


def _spd(rng: np.random.Generator, n: int, cond: float = 10.0) -> np.ndarray:
    """A random SPD matrix with eigenvalues in [1, cond], exactly symmetric."""
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    lam = np.exp(rng.uniform(0.0, math.log(cond), n))
    M = Q @ np.diag(lam) @ Q.T
    return (M + M.T) / 2


def random_problem(seed: int, k: int) -> dict[str, Any]:
    """Problem number ``k`` of the campaign with ``seed`` (a raw mapping, as from YAML)."""
    rng = np.random.default_rng([seed, k])
    n = int(rng.integers(1, 6))
    nu = int(rng.integers(1, 4))
    N = int(rng.integers(1, 5))
    A0 = rng.standard_normal((n, n)) * rng.uniform(0.3, 1.5)
    # shift so the largest real part of eig(A0) is in [-0.5, 1]: stable to clearly unstable
    A0 += (rng.uniform(-0.5, 1.0) - np.linalg.eigvals(A0).real.max()) * np.eye(n)
    B0 = rng.standard_normal((n, nu))
    spread = rng.uniform(0.0, 0.5)
    verts = []
    for _ in range(N):
        A = A0 + spread * rng.standard_normal((n, n))
        B = B0 + 0.5 * spread * rng.standard_normal((n, nu))
        verts.append({"A": A.round(4).tolist(), "B": B.round(4).tolist()})
    S = _spd(rng, n, cond=rng.uniform(1.0, 10.0))
    H = _spd(rng, n, cond=rng.uniform(1.0, 10.0))
    s = 1.0
    # I ⊆ S iff H/h >= S/s iff h <= s * lambda_min(S^-1 H); t > 1 cannot be feasible.
    L = np.linalg.cholesky(S)
    Li = np.linalg.inv(L)
    hmax = s * float(np.linalg.eigvalsh(Li @ H @ Li.T).min())
    t = float(rng.choice([rng.uniform(0.02, 0.3), rng.uniform(0.3, 1.0), rng.uniform(0.9, 1.2)]))
    d: dict[str, Any] = {
        "name": f"campaign-{seed}-{k}",
        "system": {"vertices": verts} if N > 1 or rng.random() < 0.5 else dict(verts[0]),
        "initial": {"H": H.tolist(), "h": t * hmax},
        "safe": {"S": S.tolist(), "s": s},
        "design": {"objective": "max-trace" if rng.random() < 0.8 else "feasibility"},
    }
    if rng.random() < 0.6:
        d["saturation"] = {"u_max": rng.uniform(0.3, 3.0, nu).round(3).tolist()}
    return d


# ----------------------------------------------------------------------------- checks


def _affine_certificate_radius(prob: Any) -> tuple[float, float, float] | None:
    """Check a Farkas certificate of infeasibility from the duals of a solved cvxpy problem.

    Returns (c0, ||a||, radius) or None when the solver left no duals.  Every constraint is
    g_k(x) in a cone (PSD: expr >= 0; inequality: -expr >= 0); the duals are projected onto the
    (self-dual) cones, so L(x) = sum <Lambda_k, g_k(x)> >= 0 for every feasible x.  L is affine:
    L(x) = c0 + a.x, evaluated at 0 and at the unit coordinate vectors of the free entries.
    """
    import cvxpy as cp

    terms = []
    for c in prob.constraints:
        dv = c.dual_value
        if dv is None:
            return None
        if isinstance(c, cp.constraints.PSD):
            D = np.atleast_2d(np.asarray(dv, dtype=float))
            D = (D + D.T) / 2
            lam, V = np.linalg.eigh(D)
            D = (V * np.maximum(lam, 0)) @ V.T
            terms.append(("psd", c, D))
        elif isinstance(c, cp.constraints.Inequality):
            terms.append(("ineq", c, np.maximum(np.asarray(dv, dtype=float), 0)))
        else:
            return None
    variables = prob.variables()

    def L() -> float:
        total = 0.0
        for kind, c, D in terms:
            e = np.asarray(c.expr.value, dtype=float)
            if kind == "psd":
                total += float(np.sum(D * np.atleast_2d(e)))
            else:
                total += float(np.sum(D * -e))
        return total

    def zero_all() -> None:
        for v in variables:
            v.value = np.zeros(v.shape)

    zero_all()
    c0 = L()
    grad = []
    for v in variables:
        if v.attributes.get("symmetric"):
            idx = [(i, j) for i in range(v.shape[0]) for j in range(i, v.shape[1])]
        else:
            idx = list(np.ndindex(v.shape)) if v.shape else [()]
        for ij in idx:
            zero_all()
            val = np.zeros(v.shape)
            if v.attributes.get("symmetric"):
                i, j = ij
                val[i, j] = val[j, i] = 1.0
            else:
                val[ij] = 1.0
            v.value = val
            grad.append(L() - c0)
    for v in variables:
        v.value = None
    na = float(np.linalg.norm(grad))
    radius = -c0 / na if c0 < 0 and na > 0 else (math.inf if c0 < 0 else 0.0)
    return c0, na, radius


#: SCS as the cross-checking solver: the policy's settings (SolverSettings().scs) with a
#: time limit, so that one slow problem does not dominate the campaign.
CROSS_SCS: dict[str, Any] = {"time_limit_secs": 10.0}


def _cross_settings() -> Any:
    """The policy's default settings, SCS with :data:`CROSS_SCS` on top."""
    from dataclasses import replace

    from lmisafe.solving.settings import DEFAULT_SETTINGS

    return replace(DEFAULT_SETTINGS, scs={**DEFAULT_SETTINGS.scs, **CROSS_SCS})


def _other_solver(form: Any, problem: Any, solver: str, bounded: bool) -> dict[str, Any]:
    """Solve the formulation (variant ``bounded``) with ``solver``; check any point returned."""
    from lmisafe.checking.verify import verify_certificate
    from lmisafe.solving import policy as solve
    from lmisafe.studies.pipeline import _certificate

    settings = _cross_settings()
    att = solve._call(form, solver, bounded, False, settings)
    out: dict[str, Any] = {"solver": solver, "bounded": bounded, "status": att.status}
    if att.status in ("optimal", "optimal_inaccurate"):
        try:
            parts = form.extract(lambda prob, name: solve.solve_auxiliary(prob, name, settings))
            cert = _certificate(problem, parts, att, form)
            rep = verify_certificate(cert, source="cross-check")
            out["point_valid"] = rep.valid
            if rep.valid:
                out["point_valid_exact"] = verify_certificate(cert, exact=True).valid
        except (ValueError, ArithmeticError, TypeError) as e:
            out["point_valid"] = False
            out["point_error"] = f"{type(e).__name__}: {e}"[:120]
    return out


def run_one(seed: int, k: int, solver: str | None = None) -> dict[str, Any]:
    """Design problem ``k`` and cross-check its verdict."""
    from lmisafe.checking.certificate import certificate_to_json, parse_certificate
    from lmisafe.checking.verify import verify_certificate
    from lmisafe.methods.loading import problem_from_dict
    from lmisafe.studies.design import design
    from lmisafe.studies.pipeline import build_formulation

    raw = random_problem(seed, k)
    if solver is not None:  # --solver: the first solver for every problem
        raw["solver"] = {**raw.get("solver", {}), "name": solver}
    problem = problem_from_dict(raw, source=raw["name"])
    rec: dict[str, Any] = {
        "k": k,
        "n_x": problem.n_x,
        "n_u": problem.n_u,
        "N": problem.N,
        "method": problem.method,
        "objective": problem.design.objective,
    }
    t0 = time.perf_counter()
    form = build_formulation(problem)
    res = design(problem, formulation=form)
    rec["design_time"] = time.perf_counter() - t0
    rec["status"] = res.status
    rec["attempts"] = [
        f"{a.solver}{'+bound' if a.bounded else ''}:{a.status}" for a in res.attempts
    ]
    rec["contradiction"] = None
    t1 = time.perf_counter()
    if res.status == "feasible":
        assert res.certificate is not None
        cert = parse_certificate(certificate_to_json(res.certificate), "campaign")
        rep = verify_certificate(cert, exact=True, source="campaign")
        rec["exact"] = rep.valid
        rec["min_margin_exact"] = rep.min_margin
        if not rep.valid:
            rec["contradiction"] = "feasible verdict but verify --exact rejects: " + rep.message
    elif res.status == "infeasible":
        proof = next(a for a in res.attempts if a.status in ("infeasible", "infeasible_inaccurate"))
        cvx = form.cvx_problem(proof.bounded)
        dual = _affine_certificate_radius(cvx)
        if dual is not None:
            rec["dual_c0"], rec["dual_grad"], rec["dual_radius"] = dual
        other = "scs" if proof.solver == "clarabel" else "clarabel"
        xc = _other_solver(form, problem, other, proof.bounded)
        rec["cross"] = xc
        if xc.get("point_valid"):
            rec["contradiction"] = (
                f"infeasible verdict ({proof.solver}) but {other} found a point that verifies"
            )
        if xc.get("point_valid"):
            rec["cross_result"] = "contradiction"
        elif xc["status"] == "infeasible":
            rec["cross_result"] = "confirmed"
        elif xc["status"] == "infeasible_inaccurate":
            rec["cross_result"] = "confirmed (inaccurate)"
        else:
            rec["cross_result"] = "unconfirmed"
    else:
        rec["message"] = res.message
    rec["check_time"] = time.perf_counter() - t1
    return rec


# ----------------------------------------------------------------------------- campaign


def summarize(records: list[dict[str, Any]], wall: float) -> dict[str, Any]:
    st = Counter(r["status"] for r in records)
    n = len(records)
    contradictions = [r for r in records if r["contradiction"]]
    inf = [r for r in records if r["status"] == "infeasible"]
    radii = [r["dual_radius"] for r in inf if "dual_radius" in r]
    fails = Counter(" -> ".join(r["attempts"]) for r in records if r["status"] == "failed")
    return {
        "problems": n,
        "feasible": st["feasible"],
        "infeasible": st["infeasible"],
        "undecided": st["undecided"],
        "failed": st["failed"],
        "failed_pct": 100.0 * st["failed"] / n if n else 0.0,
        "contradictions": len(contradictions),
        "feasible_exact_proved": sum(1 for r in records if r.get("exact")),
        "infeasible_cross": dict(Counter(r.get("cross_result") for r in inf)),
        "infeasible_dual_checked": sum(1 for x in radii if x > 0),
        "dual_radius_min": min(radii) if radii else None,
        "dual_radius_median": float(np.median(radii)) if radii else None,
        "failure_classes": dict(fails),
        "by_method": {
            m: dict(Counter(r["status"] for r in records if r["method"] == m))
            for m in sorted({r["method"] for r in records})
        },
        "wall_time_s": wall,
        "design_time_mean_s": float(np.mean([r["design_time"] for r in records])) if n else 0,
        "design_time_max_s": max((r["design_time"] for r in records), default=0.0),
        "check_time_total_s": sum(r["check_time"] for r in records),
    }


def run(
    n: int = 1000,
    seed: int = 0,
    start: int = 0,
    verbose: bool = False,
    solver: str | None = None,
) -> dict[str, Any]:
    """Run problems ``start .. start+n-1``; returns the summary with the records."""
    t0 = time.perf_counter()
    records = []
    for k in range(start, start + n):
        rec = run_one(seed, k, solver)
        records.append(rec)
        if verbose or rec["contradiction"] or rec["status"] == "failed":
            print(json.dumps(rec, default=str), file=sys.stderr, flush=True)
        elif (k - start + 1) % 50 == 0:
            print(f"... {k - start + 1}/{n}", file=sys.stderr, flush=True)
    summary = summarize(records, time.perf_counter() - t0)
    summary["seed"], summary["start"] = seed, start
    return {"summary": summary, "records": records}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("-n", type=int, default=1000, help="number of problems (default 1000)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--start", type=int, default=0, help="first problem index")
    ap.add_argument("--only", type=int, default=None, help="run just problem K")
    ap.add_argument("--out", default=None, help="write summary and records as JSON here")
    ap.add_argument("-v", "--verbose", action="store_true")
    ap.add_argument("--solver", default=None, help="first solver for every problem (e.g. ipm)")
    a = ap.parse_args(argv)
    if a.only is not None:
        a.start, a.n, a.verbose = a.only, 1, True
    result = run(a.n, a.seed, a.start, a.verbose, a.solver)
    if a.out:
        from lmisafe.checking.certificate import atomic_write_text

        atomic_write_text(a.out, json.dumps(result, indent=1, default=str) + "\n")
    print(json.dumps(result["summary"], indent=2))
    return 1 if result["summary"]["contradictions"] else 0


if __name__ == "__main__":
    sys.exit(main())
