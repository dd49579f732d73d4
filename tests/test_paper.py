"""The paper's own numbers (Lacerda & Silva, Section IV), checked against independent methods.

Tolerances: P to 1e-3 absolute (the paper prints 4 decimals; Clarabel reproduces it to
~1e-5); margins must be positive in the independent check, never merely "small".
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

import lmisafe

PAPER_P_EX2 = np.array([[1.5953, 0.4833], [0.4833, 1.3924]])


def test_example2_op2_reproduces_paper_P(example2_cert):
    P = np.array(example2_cert["barrier"]["P"])
    assert np.allclose(P, PAPER_P_EX2, atol=1e-3), P
    # K and G are not unique: they must verify, in float and exactly.
    assert lmisafe.verify_certificate(example2_cert).valid
    assert lmisafe.verify_certificate(example2_cert, exact=True).valid


def test_example2_independent_lyapunov_check(example2_cert):
    """Independent of the LMI machinery: every vertex closed loop A_i + B_i K is Hurwitz,
    and the Lyapunov equation A_cl' X + X A_cl = -I has a positive definite solution."""
    K = np.array(example2_cert["controller"]["K"])
    for v in example2_cert["problem"]["system"]["vertices"]:
        Acl = np.array(v["A"]) + np.array(v["B"]) @ K
        assert np.linalg.eigvals(Acl).real.max() < 0
        X = scipy.linalg.solve_continuous_lyapunov(Acl.T, -np.eye(2))
        assert np.linalg.eigvalsh((X + X.T) / 2).min() > 0


def test_example2_barrier_inside_saturation_slab(example2_cert):
    """B ⊆ D_u by a direct maximisation over boundary points (no LMI)."""
    P = np.array(example2_cert["barrier"]["P"])
    p = example2_cert["barrier"]["p"]
    c = np.array(example2_cert["controller"]["K"]) - np.array(example2_cert["multipliers"]["G"])
    pts = lmisafe.model.sets.boundary_points(P, p, 4000, np.random.default_rng(0))
    assert np.abs(pts @ c.T).max() <= 0.5 + 1e-9


@pytest.mark.parametrize("h", [0.16, 0.68])
def test_example1_feasible(h, problems_dir):
    res = lmisafe.design(lmisafe.load_problem(problems_dir / "example1.yaml", [f"initial.h={h}"]))
    assert res.status == "feasible", res.message
    assert res.report.valid
    assert res.certificate["problem"]["initial"]["h"] == h
    assert lmisafe.verify_certificate(res.certificate, exact=True).valid


def test_example1_infeasible_at_070(problems_dir):
    res = lmisafe.design(lmisafe.load_problem(problems_dir / "example1.yaml", ["initial.h=0.70"]))
    assert res.status == "infeasible", res.message
    assert res.return_code == 1
    assert res.certificate is None


def test_example1_open_loop_unstable_closed_loop_stable(example1_cert):
    A = np.array(example1_cert["problem"]["system"]["vertices"][0]["A"])
    assert np.linalg.eigvals(A).real.max() > 0
    K = np.array(example1_cert["controller"]["K"])
    B = np.array(example1_cert["problem"]["system"]["vertices"][0]["B"])
    assert np.linalg.eigvals(A + B @ K).real.max() < 0


def test_corollary5_gain_is_bounded(problems_dir):
    prob = lmisafe.load_problem(problems_dir / "example2.yaml", ["design.method=corollary5"])
    res = lmisafe.design(prob)
    assert res.status == "feasible", res.message
    P = np.array(res.certificate["barrier"]["P"])
    K = np.array(res.certificate["controller"]["K"])
    # |K x| <= input_bound on E(P, 1): K P^-1 K' <= input_bound^2.
    assert (K @ np.linalg.solve(P, K.T)).item() <= prob.design.input_bound**2 * (1 + 1e-6)
    assert lmisafe.verify_certificate(res.certificate, exact=True).valid


def test_nominal_problem_remark4(problems_dir):
    res = lmisafe.design(lmisafe.load_problem(problems_dir / "nominal.yaml"))
    assert res.status == "feasible"
    assert res.certificate["method"] == "corollary5"
    assert len(res.certificate["problem"]["system"]["vertices"]) == 1


def test_scs_first_also_verifies(problems_dir):
    res = lmisafe.design(lmisafe.load_problem(problems_dir / "example2.yaml", ["solver.name=scs"]))
    assert res.status == "feasible", res.message
    # SCS is less accurate: the paper's P to 1e-2 when SCS's point is the one accepted.
    P = np.array(res.certificate["barrier"]["P"])
    assert np.allclose(P, PAPER_P_EX2, atol=1e-2)
