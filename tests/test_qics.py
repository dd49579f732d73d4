"""solver.name: qics (the QICS adapter on cvxpy's compiled data), ipm's fallback, and the
BLAS-thread rule of ipm (issue 21)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import lmisafe
from lmisafe.solving import policy, qics_backend
from lmisafe.solving.direct import blas_threads, ipm_threads

ROOT = Path(__file__).resolve().parent.parent
EX1 = ROOT / "problems" / "example1.yaml"
EX2 = ROOT / "problems" / "example2.yaml"


def test_svec_to_full_maps_clarabel_triangles_to_row_major_matrices() -> None:
    rng = np.random.default_rng(0)
    n = 5
    X = rng.standard_normal((n, n))
    X = X + X.T
    svec = np.array(
        [X[i, j] * (1.0 if i == j else np.sqrt(2.0)) for j in range(n) for i in range(j + 1)]
    )
    np.testing.assert_allclose(qics_backend.svec_to_full(n) @ svec, X.ravel(), atol=1e-14)


def test_qics_design_is_verified_and_matches_clarabel() -> None:
    got = lmisafe.design(lmisafe.load_problem(EX2, ["solver.name=qics"]))
    ref = lmisafe.design(lmisafe.load_problem(EX2, ["solver.name=clarabel"]))
    assert got.feasible and ref.feasible
    assert got.certificate["solver"]["name"] == "qics"
    assert lmisafe.verify_certificate(got.certificate, exact=True).valid
    # the same optimum (OP2: trace W) to the solvers' tolerance
    t_got = np.trace(np.linalg.inv(got.certificate["barrier"]["P"]))
    t_ref = np.trace(np.linalg.inv(ref.certificate["barrier"]["P"]))
    assert t_got == pytest.approx(t_ref, rel=1e-4)


def test_qics_infeasible_is_proved_not_trusted() -> None:
    res = lmisafe.design(lmisafe.load_problem(EX1, ["solver.name=qics", "initial.h=0.8"]))
    assert res.status == "infeasible" and res.evidence is not None and res.evidence.proved
    # QICS ends this asymptotically infeasible program without a verdict (solver_error, as
    # on the 64 x 16 instance); the fallback's "infeasible" is what the Farkas
    # check proved
    assert res.attempts[0].solver == "qics"
    assert res.attempts[-1].solver == "clarabel"
    assert res.attempts[-1].status.startswith("infeasible")


def test_fallback_after_ipm_is_qics_when_installed(monkeypatch) -> None:
    assert policy.fallback_for("ipm") == "qics"
    assert policy.fallback_for("clarabel") == "scs"
    assert policy.fallback_for("qics") == "clarabel"
    monkeypatch.setattr(qics_backend, "available", lambda: False)
    assert policy.fallback_for("ipm") == "clarabel"
    # asked for explicitly without the package: a solver_error naming the extra, and the
    # fallback (Clarabel) still certifies
    res = lmisafe.design(lmisafe.load_problem(EX1, ["solver.name=qics"]))
    assert res.feasible
    assert "lmisafe[large]" in res.attempts[0].message
    assert res.certificate["solver"]["name"] == "clarabel"


def test_ipm_thread_rule(monkeypatch) -> None:
    from threadpoolctl import threadpool_info

    monkeypatch.delenv("LMISAFE_IPM_THREADS", raising=False)
    monkeypatch.setattr("os.cpu_count", lambda: 2)
    assert ipm_threads() == 1
    monkeypatch.setattr("os.cpu_count", lambda: 16)
    assert ipm_threads() is None
    monkeypatch.setenv("LMISAFE_IPM_THREADS", "3")
    assert ipm_threads() == 3
    with blas_threads(1):
        blas = [i for i in threadpool_info() if i["user_api"] == "blas"]
        assert blas and all(i["num_threads"] == 1 for i in blas)
    res = lmisafe.design(lmisafe.load_problem(EX2, ["solver.name=ipm"]))
    assert res.feasible and res.certificate["solver"]["name"] == "ipm"


def test_time_budget_bounds_the_plan() -> None:
    """solver.time_limit: every solver gets what is left of it, and a spent budget stops the
    plan (no verdict is invented: failed or undecided, saying so)."""
    from lmisafe.solving.policy import with_time_limit
    from lmisafe.solving.settings import DEFAULT_SETTINGS

    s = with_time_limit(DEFAULT_SETTINGS, "clarabel", 2.5)
    assert s.options("clarabel")["time_limit"] == 2.5
    assert with_time_limit(s, "clarabel", 9.0).options("clarabel")["time_limit"] == 2.5
    assert with_time_limit(DEFAULT_SETTINGS, "scs", 1.0).options("scs")["time_limit_secs"] == 1.0
    assert with_time_limit(DEFAULT_SETTINGS, "ipm", 1.0).options("ipm")["max_time"] == 1.0
    # a generous budget changes nothing
    prob = lmisafe.load_problem(EX2, ["solver.time_limit=600"])
    assert prob.solver.time_limit == 600
    assert lmisafe.design(prob).feasible
    # a budget too small for anything: ipm stops at once, the plan ends without a verdict
    tiny = lmisafe.load_problem(EX2, ["solver.name=ipm", "solver.time_limit=1e-9"])
    res = lmisafe.design(tiny)
    assert res.status in ("failed", "undecided") and not res.feasible
    assert "solver.time_limit" in res.message
    assert len(res.attempts) <= 1
    with pytest.raises(lmisafe.InputError) as e:
        lmisafe.load_problem(EX2, ["solver.time_limit=-1"])
    assert e.value.field == "solver.time_limit"


def test_ipm_max_time_stops_without_a_verdict() -> None:
    from lmisafe.solving import ipm

    # min -t s.t. [[1, t], [t, 1]] >= 0 as A x + s = b (svec rows: (0,0), (0,1)*sqrt2, (1,1))
    r2 = np.sqrt(2.0)
    A = np.array([[0.0], [-r2], [0.0]])
    b = np.array([1.0, 0.0, 1.0])
    full = ipm.solve(np.array([-1.0]), A, b, 0, 0, [2])
    assert full.status == "optimal" and full.x is not None and full.x[0] == pytest.approx(1.0)
    cut = ipm.solve(np.array([-1.0]), A, b, 0, 0, [2], {"max_time": 0.0})
    assert cut.status == "solver_error" and cut.iterations == 1
    assert cut.info["time_limit"] == 0.0


def test_structured_qics_takes_the_same_steps() -> None:
    """QICS with the structured PSD cones (their NT Schur blocks from congruence terms,
    rescaled as QICS rescales its model) takes the same iterations to the same optimum as
    QICS's own cones, on a random 8-state, 4-vertex Theorem 4 program; a cone whose terms
    are wrong keeps QICS's own block."""
    import cvxpy as cp
    import cvxpy.settings as s
    from cvxpy.reductions.solvers.conic_solvers.conic_solver import ConicSolver

    from lmisafe.solving.structure import lmi_terms
    from lmisafe.studies.generate import rand_problem
    from lmisafe.studies.pipeline import build_formulation

    prob = lmisafe.problem_from_dict(rand_problem(8, 4, 2, 3))
    form = build_formulation(prob)
    P = form.cvx_problem()
    data, chain, inv = P.get_problem_data(cp.CLARABEL)
    dims = data[ConicSolver.DIMS]
    args = (data[s.C], data[s.A], data[s.B], dims.zero, dims.nonneg, list(dims.psd), {})
    terms = lmi_terms(P, chain, inv, inv[-1][chain.solver.VAR_ID], data[s.C].size, len(dims.psd))
    assert all(t is not None for t in terms)
    plain = qics_backend.solve(*args)
    fast = qics_backend.solve(*args, structure=terms)
    assert plain.status == fast.status == "optimal"
    assert fast.iterations == plain.iterations
    assert fast.obj_val == pytest.approx(plain.obj_val, rel=1e-9)
    spoiled = [list(t) for t in terms]
    L, e, M = spoiled[2][0]
    spoiled[2][0] = (L * 1.01, e, M)
    mixed = qics_backend.solve(*args, structure=spoiled)
    assert mixed.iterations == plain.iterations
    assert mixed.obj_val == pytest.approx(plain.obj_val, rel=1e-9)
