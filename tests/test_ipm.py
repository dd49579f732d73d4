"""lmisafe's own interior-point method (:mod:`lmisafe.solving.ipm`, ``solver.name: ipm``).

* The solver alone, on programs whose answers are known independently: an eigenvalue
  (lambda_min as the largest lambda with A - lambda I >= 0), an LP with an equality, a
  Lyapunov-type SDP checked against ``scipy.linalg.solve_continuous_lyapunov``, an infeasible
  pair of LMIs, and random LMI programs against Clarabel's optimum.
* Through the pipeline: the paper's P of Example 2, Example 1's h limit, the same certificates
  (up to the solvers' accuracy) as Clarabel on random problems, a program ipm cannot take
  (max-logdet: exponential cones) handed to the fallback, and ``solver.name: auto``.
Every feasible answer here is a certificate that passed the independent check.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import lmisafe
from lmisafe.model.overrides import apply_overrides
from lmisafe.solving import ipm
from lmisafe.studies.pipeline import DesignResult

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"
SQ2 = np.sqrt(2.0)


def rand_problem(n: int, N: int, nu: int, seed: int = 0) -> dict:
    """bench/_problems.py's seeded random stabilizable problem (the scaling grid's)."""
    import importlib.util

    path = PROBLEMS.parent / "bench" / "_problems.py"
    spec = importlib.util.spec_from_file_location("_lmisafe_bench_problems", path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.rand_problem(n, N, nu, seed=seed)


def svec(X: np.ndarray) -> np.ndarray:
    """Clarabel's PSDTriangleConeT order: upper triangle by columns, off-diagonal x sqrt(2)."""
    n = X.shape[0]
    return np.array([X[i, j] * (1.0 if i == j else SQ2) for j in range(n) for i in range(j + 1)])


def test_lambda_min() -> None:
    """max lambda s.t. A - lambda I >= 0 is lambda_min(A) (numpy's eigvalsh)."""
    rng = np.random.default_rng(1)
    X = rng.standard_normal((6, 6))
    A = X + X.T
    # A x + s = b with x = lambda: s = svec(A) - lambda svec(I)
    r = ipm.solve(np.array([-1.0]), svec(np.eye(6))[:, None], svec(A), 0, 0, [6])
    assert r.status == "optimal"
    assert r.x is not None
    assert abs(r.x[0] - np.linalg.eigvalsh(A)[0]) < 1e-7
    assert abs(r.obj_val + np.linalg.eigvalsh(A)[0]) < 1e-7


def test_lp_with_equality() -> None:
    """min x1 + 2 x2 s.t. x1 + x2 = 1, x >= 0: x = (1, 0) (the zero cone is eliminated)."""
    A = np.array([[1.0, 1.0], [-1.0, 0.0], [0.0, -1.0]])
    b = np.array([1.0, 0.0, 0.0])
    r = ipm.solve(np.array([1.0, 2.0]), A, b, 1, 2, [])
    assert r.status == "optimal"
    assert r.x is not None
    np.testing.assert_allclose(r.x, [1.0, 0.0], atol=1e-7)
    assert abs(r.obj_val - 1.0) < 1e-7


def test_equalities_it_cannot_meet_give_no_verdict() -> None:
    """Numerically reduced equalities without a solution are not a proof of infeasibility:
    solver_error (the policy's fallback decides).  A feasible but nearly rank-deficient pair
    (x = (1, 1e10)) must not come out "infeasible" either."""
    A = np.array([[1.0], [1.0], [-1.0]])
    r = ipm.solve(np.array([0.0]), A, np.array([1.0, 2.0, 0.0]), 2, 1, [])
    assert r.status == "solver_error" and r.x is None
    A = np.array([[1.0, 0], [0, 1e-13], [-1, 0], [0, -1]])
    r = ipm.solve(np.zeros(2), A, np.array([1.0, 1e-3, 0, 0]), 2, 2, [])
    assert r.status != "infeasible"


def test_unbounded_is_not_infeasible() -> None:
    """min -x s.t. x >= 3 is feasible (and unbounded): never "infeasible" (the dual
    iterate's b'z / |A'z| is computed on the normalized z, without cancellation)."""
    r = ipm.solve(np.array([-1.0]), np.array([[-1.0]]), np.array([-3.0]), 0, 1, [])
    assert r.status == "solver_error"
    r = ipm.solve(
        np.array([-1.0, 0.0]), np.array([[-1.0, 0.0], [0.0, -1.0]]), np.array([-3.0, 0.0]), 0, 2, []
    )
    assert r.status == "solver_error"


def test_no_inequalities_is_an_error() -> None:
    with pytest.raises(ValueError, match="no inequality"):
        ipm.solve(np.array([1.0]), np.zeros((0, 1)), np.zeros(0), 0, 0, [])


def test_lyapunov_sdp_against_scipy() -> None:
    """min trace(P) s.t. A'P + PA + Q <= 0 for Hurwitz A: the optimum is the Lyapunov
    solution A'P + PA + Q = 0 (scipy.linalg.solve_continuous_lyapunov)."""
    from scipy.linalg import solve_continuous_lyapunov

    rng = np.random.default_rng(3)
    n = 4
    A = rng.standard_normal((n, n))
    A -= (np.linalg.eigvals(A).real.max() + 0.5) * np.eye(n)
    Q = np.eye(n)
    basis = []  # P = sum_k x_k E_k over the symmetric basis
    for j in range(n):
        for i in range(j + 1):
            E = np.zeros((n, n))
            E[i, j] = E[j, i] = 1.0
            basis.append(E)
    c = np.array([np.trace(E) for E in basis])
    # s = -(A'P + PA) - Q >= 0:  A x + s = b with A_col = svec(A'E + EA), b = svec(-Q)
    Acol = np.column_stack([svec(A.T @ E + E @ A) for E in basis])
    r = ipm.solve(c, Acol, svec(-Q), 0, 0, [n])
    assert r.status == "optimal" and r.x is not None
    P = sum(x * E for x, E in zip(r.x, basis, strict=True))
    P_ref = solve_continuous_lyapunov(A.T, -Q)
    np.testing.assert_allclose(P, P_ref, rtol=1e-6, atol=1e-7)


def test_infeasible_lmis_give_a_farkas_certificate() -> None:
    """x I <= 0 and x I >= I (block 2 x 2 each): infeasible."""
    I2 = svec(np.eye(2))
    A = np.concatenate([I2, -I2])[:, None]
    b = np.concatenate([np.zeros(3), -I2])
    r = ipm.solve(np.array([1.0]), A, b, 0, 0, [2, 2])
    assert r.status == "infeasible" and r.x is None


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_random_lmi_programs_match_clarabel(seed: int) -> None:
    import clarabel
    import scipy.sparse as sp

    rng = np.random.default_rng(seed)
    m, sizes = 5, [3, 4, 2]
    blocks, rhs = [], []
    x0 = rng.standard_normal(m)
    for k in sizes:  # A x + s = b feasible at x0 with s = I
        cols = []
        for _ in range(m):
            X = rng.standard_normal((k, k))
            cols.append(svec(X + X.T))
        Ak = np.column_stack(cols)
        blocks.append(Ak)
        rhs.append(Ak @ x0 + svec(np.eye(k)))
    # a bounded objective: c = -A'z for some z > 0 in the cone
    A = np.vstack(blocks)
    b = np.concatenate(rhs)
    z = np.concatenate([svec(np.eye(k) + 0.1 * np.ones((k, k))) for k in sizes])
    c = -A.T @ z
    r = ipm.solve(c, A, b, 0, 0, sizes)
    st = clarabel.DefaultSettings()
    st.verbose = False
    ref = clarabel.DefaultSolver(
        sp.csc_matrix((m, m)),
        c,
        sp.csc_matrix(A),
        b,
        [clarabel.PSDTriangleConeT(k) for k in sizes],
        st,
    ).solve()
    assert r.status == "optimal" and str(ref.status) == "Solved"
    assert abs(r.obj_val - ref.obj_val) <= 1e-7 * max(1.0, abs(ref.obj_val))
    # the point is strictly feasible: every block of b - A x is positive definite
    assert r.x is not None
    s = b - A @ r.x
    off = 0
    for k in sizes:
        v = s[off : off + k * (k + 1) // 2]
        off += k * (k + 1) // 2
        S = np.zeros((k, k))
        idx = [(i, j) for j in range(k) for i in range(j + 1)]
        for (i, j), val in zip(idx, v, strict=True):
            S[i, j] = S[j, i] = val / (1.0 if i == j else SQ2)
        assert np.linalg.eigvalsh(S)[0] > -1e-9


def test_dimension_mismatch_is_an_error() -> None:
    with pytest.raises(ValueError, match="dimensions"):
        ipm.solve(np.zeros(1), np.zeros((2, 1)), np.zeros(3), 0, 0, [2])


# --------------------------------------------------------------------------- pipeline


def _design(path: str | dict, **sets: object) -> DesignResult:
    import yaml

    data = path if isinstance(path, dict) else yaml.safe_load((PROBLEMS / path).read_text())
    data = apply_overrides(data, [f"{k}={v}" for k, v in sets.items()])
    return lmisafe.design(lmisafe.problem_from_dict(data))


def test_example2_paper_P_with_ipm() -> None:
    res = _design("example2.yaml", **{"solver.name": "ipm"})
    assert res.status == "feasible"
    cert = res.certificate
    assert cert is not None and cert["solver"]["name"] == "ipm"
    P = np.array(cert["barrier"]["P"])
    np.testing.assert_allclose(P, [[1.5953, 0.4833], [0.4833, 1.3924]], atol=1e-3)
    assert lmisafe.verify_certificate(cert, exact=True).valid


def test_example1_limit_with_ipm() -> None:
    """Feasible at 0.68, infeasible at 0.70 (the paper's limit is 0.69)."""
    assert _design("example1.yaml", **{"solver.name": "ipm", "initial.h": 0.68}).status == (
        "feasible"
    )
    res = _design("example1.yaml", **{"solver.name": "ipm", "initial.h": 0.70})
    assert res.status == "infeasible"
    assert "Farkas" in res.message and res.evidence is not None and res.evidence.proved


@pytest.mark.parametrize("seed", [0, 1])
def test_same_certificates_as_clarabel(seed: int) -> None:
    out = {}
    for solver in ("clarabel", "ipm"):
        d = rand_problem(6, 4, 2, seed=seed)
        d["solver"] = {"name": solver, "fallback": False}
        res = _design(d)
        assert res.status == "feasible", res.message
        assert res.certificate is not None
        assert lmisafe.verify_certificate(res.certificate, exact=True).valid
        out[solver] = np.array(res.certificate["variables"]["W"])
    # OP2's objective trace(W) agrees to the solvers' accuracy
    tw = {k: float(np.trace(W)) for k, W in out.items()}
    assert abs(tw["ipm"] - tw["clarabel"]) <= 1e-6 * tw["clarabel"]


@pytest.mark.parametrize(
    "path",
    ["example2-theorem3.yaml", "example2-analysis.yaml"],
)
def test_other_methods_with_ipm(path: str) -> None:
    res = _design(path, **{"solver.name": "ipm"})
    assert res.status == "feasible", res.message
    assert res.certificate is not None
    assert lmisafe.verify_certificate(res.certificate).valid


def test_corollary5_and_exact_formulation_with_ipm() -> None:
    for sets in (
        {"design.method": "corollary5"},
        {"design.formulation": "exact"},
        {"design.objective": "max-h", "design.formulation": "exact"},
    ):
        res = _design("example2.yaml", **{"solver.name": "ipm", **sets})
        assert res.status == "feasible", (sets, res.message)
        assert res.certificate is not None
        assert lmisafe.verify_certificate(res.certificate).valid


def test_max_logdet_falls_back_from_ipm() -> None:
    """ipm takes only zero, orthant and PSD cones: for max-logdet (exponential cones) the
    policy starts with Clarabel, with its bounded retry, and records why."""
    res = _design("example2.yaml", **{"solver.name": "ipm", "design.objective": "max-logdet"})
    assert res.status == "feasible"
    assert res.attempts[0].solver == "clarabel"
    assert res.certificate is not None and res.certificate["solver"]["name"] == "clarabel"
    assert "exponential" in res.certificate["solver"]["auto"]["reason"]
    from lmisafe.solving.direct import solve_direct

    with pytest.raises(Exception, match="exponential"):  # ipm itself still refuses them
        prob = lmisafe.load_problem(
            PROBLEMS / "example2.yaml", ["design.objective=max-logdet", "solver.name=ipm"]
        )
        from lmisafe.studies.pipeline import build_formulation

        solve_direct(build_formulation(prob).cvx_problem(), backend="ipm")


def test_auto_picks_by_size_and_objective() -> None:
    from lmisafe.solving.policy import IPM_FROM_NX, choose_solver

    small = lmisafe.problem_from_dict(rand_problem(4, 2, 1))
    large = lmisafe.problem_from_dict(rand_problem(IPM_FROM_NX, 2, 1))
    assert small.solver.name == "auto"  # the default
    assert choose_solver(small)[0] == "clarabel"
    assert choose_solver(large)[0] == "ipm"
    d = rand_problem(IPM_FROM_NX, 2, 1)
    d["design"] = {"objective": "max-logdet"}
    name, reason = choose_solver(lmisafe.problem_from_dict(d))
    assert name == "clarabel" and "exponential" in reason
    res = lmisafe.design(large)
    assert res.status == "feasible"
    assert res.certificate is not None
    assert res.certificate["solver"]["name"] == "ipm"
    assert res.certificate["solver"]["auto"]["chose"] == "ipm"
    assert lmisafe.verify_certificate(res.certificate).valid


def test_sweep_with_ipm_reuses_the_program_and_reports_objectives() -> None:
    import yaml

    data = yaml.safe_load((PROBLEMS / "example1.yaml").read_text())
    data["solver"] = {"name": "ipm"}
    res = lmisafe.sweep_grid(data, "initial.h", [0.3, 0.6, 0.7], implied=False)
    rows = {r.value: r for r in res.rows}
    assert rows[0.3].status == rows[0.6].status == "feasible"
    assert rows[0.7].status == "infeasible"
    assert all(rows[v].objective is not None and rows[v].solver == "ipm" for v in (0.3, 0.6))
    assert res.path == "parameter"


def test_auto_keeps_clarabel_when_ipm_would_not_fit(monkeypatch: pytest.MonkeyPatch) -> None:
    from lmisafe.solving import policy as solve

    prob = lmisafe.problem_from_dict(rand_problem(solve.IPM_FROM_NX, 4, 1))
    assert solve.choose_solver(prob)[0] == "ipm"
    monkeypatch.setattr(solve, "IPM_MAX_BYTES", solve._ipm_bytes_estimate(prob) - 1)
    name, reason = solve.choose_solver(prob)
    assert name == "clarabel" and "GiB" in reason


def test_matmul_of_vectors_is_a_number() -> None:
    from fractions import Fraction

    from lmisafe.linalg import Bounded, matmul, to_bounded, to_fractions

    x = np.linspace(0.1, 1.7, 150)  # >= SCALAR_BELOW products: the vectorized path
    v = matmul(to_bounded(x), to_bounded(x))
    assert isinstance(v, Bounded)
    exact = to_fractions(x) @ to_fractions(x)
    assert abs(Fraction(v.v) - exact) <= Fraction(v.e)


def test_a_stalled_run_stops_early() -> None:
    """Neither the optimality score nor the Farkas radius improving for a window of
    iterations ends the run (no verdict), instead of running to max_iter."""
    from lmisafe.solving.ipm import _stalled

    flat = [(1e-3, 10.0)] * 40
    assert _stalled(flat, 12)
    converging = [(10.0 ** (-k / 4), 0.0) for k in range(40)]
    assert not _stalled(converging, 12)
    diverging_dual = [(1.0, 10.0 ** (k / 4)) for k in range(40)]
    assert not _stalled(diverging_dual, 12)
    assert not _stalled(flat[:20], 12)
