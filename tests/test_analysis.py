"""Problem P1 (a given gain K): Theorem 3 with OP1 (21), and Theorem 4's LMIs with K fixed.

Independent checks of a Theorem 3 certificate (not the LMIs it was built from):
eigenvalues of A_cl(alpha)'P(alpha) + P(alpha)A_cl(alpha) at random alpha in the simplex,
the containments I ⊆ E(P(alpha), p) ⊆ S by generalized eigenvalues, and simulation of
x(t) = expm(A_cl(alpha) t) x0.  Tolerances are stated where used.
"""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg
from typer.testing import CliRunner

import lmisafe
from lmisafe.cli.app import app
from lmisafe.methods.theorem3 import op1
from lmisafe.solving.policy import solve_auxiliary

runner = CliRunner()
PAPER_K = [[-0.1231, -1.0461]]
PAPER_P_EX2 = np.array([[1.5953, 0.4833], [0.4833, 1.3924]])


@pytest.fixture(scope="module")
def t3_certs():
    """Theorem 3 certificates for Example 2 with the paper's K, for each objective."""
    problems = Path(__file__).resolve().parent.parent / "problems"
    out = {}
    for obj in ("feasibility", "max-trace"):
        prob = lmisafe.load_problem(
            problems / "example2-theorem3.yaml", [f"design.objective={obj}"]
        )
        res = lmisafe.design(prob)
        assert res.status == "feasible", res.message
        out[obj] = res.certificate
    return out


@pytest.fixture(params=["feasibility", "max-trace"])
def t3(request, t3_certs):
    return t3_certs[request.param]


def arrays(cert):
    bar = cert["barrier"]
    Ps = np.array(bar["P_vertices"])
    verts = cert["problem"]["system"]["vertices"]
    K = np.array(cert["controller"]["K"])
    Acls = np.array([np.array(v["A"]) + np.array(v["B"]) @ K for v in verts])
    return Ps, float(bar["p"]), np.array(bar["V"]), Acls


# --------------------------------------------------------------------------- Theorem 3


def test_theorem3_example2_paper_K_feasible_and_verifies(t3):
    assert t3["method"] == "theorem3"
    assert t3["controller"]["K"] == PAPER_K
    assert len(t3["barrier"]["P_vertices"]) == 8
    assert t3["barrier"]["p"] == 1.0  # the normalization of the homogeneous LMIs
    assert {"X1", "X2"} <= set(t3["variables"])
    assert {"sigma1", "sigma2"} <= set(t3["multipliers"])
    assert lmisafe.verify_certificate(t3).valid
    rep = lmisafe.verify_certificate(t3, exact=True)
    assert rep.valid, rep.message
    names = {r.name for r in rep.results}
    assert {f"(18) vertex {i}" for i in range(1, 9)} <= names
    assert {f"OP1 V - P_i >= 0 vertex {i}" for i in range(1, 9)} <= names


def test_max_trace_enlarges_the_barrier(t3_certs):
    """The enlarging objective (p = 1, min sum tr P_i) gives a smaller sum of traces, hence
    larger E(P_i, 1), than the paper's feasibility problem."""
    tr = {
        obj: sum(np.trace(P) for P in np.array(c["barrier"]["P_vertices"]))
        for obj, c in t3_certs.items()
    }
    assert tr["max-trace"] < tr["feasibility"]
    # bounded below by (16)-(17): P_i > sigma1 S with sigma1 s > p = 1, so tr P_i > tr S / s
    assert tr["max-trace"] > 8 * 2.0


def test_op1_V_dominates_each_P_i_and_is_least_trace(t3):
    Ps, _p, V, _ = arrays(t3)
    gaps = [np.linalg.eigvalsh(V - P).min() for P in Ps]
    assert min(gaps) > 0  # V > P_i for every i (lifted OP1 solution)
    # Least trace: at OP1's optimum some V - P_i is singular (else V - delta I is better);
    # only the recorded lift (1e-9 ||V||) separates it from zero.
    assert min(gaps) <= 1e-6
    assert t3["op1"]["status"] == "optimal"
    assert t3["op1"]["lift"] < 1e-6
    # The same SDP by the other solver gives the same trace (SCS at 1e-9 tolerance: 1e-5).
    V_scs, info = op1(list(Ps), solve_auxiliary, "scs")
    assert info["status"] in ("optimal", "optimal_inaccurate")
    assert abs(np.trace(V_scs) - np.trace(V)) <= 1e-5 * np.trace(V)
    # and it beats the trivial dominating matrix max_i lambda_max(P_i) I
    assert np.trace(V) <= 2 * max(np.linalg.eigvalsh(P).max() for P in Ps) + 1e-12


def test_op1_falls_back_when_the_solve_returns_no_point(t3):
    """A solve that reports no usable point (a solver error): V = max_i lambda_max(P_i) I,
    lifted, still dominating every P_i."""
    Ps, _p, _V, _ = arrays(t3)
    V, info = op1(list(Ps), lambda prob, name: (False, "solver_error"))
    assert info["status"] == "fallback" and info["trace"] is None
    lam = max(np.linalg.eigvalsh(P).max() for P in Ps)
    np.testing.assert_allclose(V, (lam + info["lift"]) * np.eye(len(V)), rtol=0, atol=0)
    assert min(np.linalg.eigvalsh(V - P).min() for P in Ps) > 0


def test_theorem3_extraction_takes_the_policys_auxiliary_solver(problems_dir):
    """OP1 is solved by the solve policy's function: the policy hands it to the formulation
    (``aux_solve``); without one the extraction says so instead of solving on its own."""
    from lmisafe.solving.policy import _call
    from lmisafe.studies.pipeline import build_formulation

    prob = lmisafe.load_problem(problems_dir / "example2-theorem3.yaml")
    form = build_formulation(prob)
    assert form.aux_solve is None
    assert _call(form, "clarabel", False, False).status == "optimal"
    with pytest.raises(RuntimeError, match="OP1"):
        form.extract()
    parts = form.extract(solve_auxiliary)
    assert parts["op1"]["status"] == "optimal"
    res = lmisafe.design(prob, formulation=form)
    assert res.status == "feasible" and form.aux_solve is not None
    assert res.certificate["op1"]["status"] == "optimal"


def test_theorem3_independent_check_at_random_alpha(t3):
    """For 2000 alpha ~ Dirichlet(1) plus the vertices: A_cl(alpha)'P(alpha) +
    P(alpha)A_cl(alpha) < 0 (largest eigenvalue < -1e-9), I ⊆ E(P(alpha), p) ⊆ S and
    E(V, p) ⊆ E(P(alpha), p) (generalized eigenvalues, 1e-9 slack)."""
    Ps, p, V, Acls = arrays(t3)
    rng = np.random.default_rng(3)
    al = np.vstack([rng.dirichlet(np.ones(len(Ps)), 2000), np.eye(len(Ps))])
    P = np.einsum("ki,ijl->kjl", al, Ps)
    Acl = np.einsum("ki,ijl->kjl", al, Acls)
    L = np.transpose(Acl, (0, 2, 1)) @ P + P @ Acl
    assert np.linalg.eigvalsh(L).max(axis=1).max() < -1e-9
    prob = t3["problem"]
    H, h = np.array(prob["initial"]["H"]), prob["initial"]["h"]
    S, s = np.array(prob["safe"]["S"]), prob["safe"]["s"]
    for Pa in P[::50]:
        assert lmisafe.model.sets.containment_ratio(H, h, Pa, p) <= 1 + 1e-9  # I ⊆ B(alpha)
        assert lmisafe.model.sets.containment_ratio(Pa, p, S, s) <= 1 + 1e-9  # B(alpha) ⊆ S
        assert lmisafe.model.sets.containment_ratio(V, p, Pa, p) <= 1 + 1e-9  # E(V,p) ⊆ B(alpha)


def test_theorem3_simulation_stays_in_barrier(t3):
    """x(t) = expm(A_cl(alpha) t) x0 for 12 random alpha, x0 on the boundary of I and of
    E(V, p): x(t)'P(alpha)x(t) is non-increasing (rel. 1e-9) and <= p, x'Sx <= s."""
    Ps, p, V, Acls = arrays(t3)
    prob = t3["problem"]
    H, h = np.array(prob["initial"]["H"]), prob["initial"]["h"]
    S, s = np.array(prob["safe"]["S"]), prob["safe"]["s"]
    rng = np.random.default_rng(7)
    ts = np.linspace(0.0, 30.0, 301)
    for _ in range(12):
        a = rng.dirichlet(np.ones(len(Ps)))
        Pa = np.tensordot(a, Ps, 1)
        Acl = np.tensordot(a, Acls, 1)
        Phi = scipy.linalg.expm(Acl * (ts[1] - ts[0]))
        X = np.vstack(
            [
                lmisafe.model.sets.boundary_points(H, h, 4, rng),
                lmisafe.model.sets.boundary_points(V, p, 4, rng),
            ]
        ).T  # columns: initial states
        b0 = np.einsum("ik,ij,jk->k", X, Pa, X)
        assert (b0 <= p * (1 + 1e-9)).all()
        b = b0
        for _t in ts[1:]:
            X = Phi @ X
            b_next = np.einsum("ik,ij,jk->k", X, Pa, X)
            assert (b_next <= b * (1 + 1e-9)).all()  # x'P(alpha)x never increases
            assert (np.einsum("ik,ij,jk->k", X, S, X) <= s * (1 + 1e-9)).all()
            b = b_next
        assert (b < 1e-3 * b0).all()  # and it converges


def test_theorem3_tampered_certificates_rejected(t3):
    bad = copy.deepcopy(t3)
    bad["controller"]["K"] = [[-0.1231, -1.0462]]
    rep = lmisafe.verify_certificate(bad, exact=True)
    assert not rep.valid and "K is the given K" in {r.name for r in rep.failures}

    bad = copy.deepcopy(t3)
    bad["variables"]["X2"] = [[0.0, 0.0], [0.0, 0.0]]  # (18)'s (2,2) block becomes 0
    rep = lmisafe.verify_certificate(bad)
    assert not rep.valid and any(r.equation == "18" for r in rep.failures)

    bad = copy.deepcopy(t3)
    Ps = np.array(bad["barrier"]["P_vertices"])
    bad["barrier"]["V"] = (0.5 * Ps[0]).tolist()  # V no longer dominates
    rep = lmisafe.verify_certificate(bad)
    assert not rep.valid and any(r.equation == "21" for r in rep.failures)

    bad = copy.deepcopy(t3)
    bad["barrier"]["P_vertices"][2][0][1] += 1e-3  # (18) uses P_i itself: must be symmetric
    rep = lmisafe.verify_certificate(bad, exact=True)
    assert not rep.valid and "P_i symmetric vertex 3" in {r.name for r in rep.failures}

    bad = copy.deepcopy(t3)
    bad["barrier"]["P_vertices"] = bad["barrier"]["P_vertices"][:7]
    with pytest.raises(lmisafe.InputError, match="8 matrices"):
        lmisafe.verify_certificate(bad)


def test_theorem3_cli_design_and_exact_verify(tmp_path, problems_dir):
    out = tmp_path / "t3.json"
    r = runner.invoke(
        app, ["design", str(problems_dir / "example2-theorem3.yaml"), "--out", str(out)]
    )
    assert r.exit_code == 0, r.output
    assert "V (OP1" in r.output and "P_8 =" in r.output
    assert json.loads(out.read_text())["method"] == "theorem3"
    r = runner.invoke(app, ["verify", str(out), "--exact"])
    assert r.exit_code == 0, r.output


# --------------------------------------------------------------------------- pre-check


@pytest.mark.parametrize(
    "file, K, vertex, re",
    [
        ("example2-theorem3.yaml", "[[1, 1]]", "vertex 1", "1.61803"),
        ("example2-analysis.yaml", "[[1, 1]]", "vertex 1", "1.61803"),
        # marginal: A_1 + B_1 K = [[0, 1], [0, -1]] has eigenvalue 0 (not Hurwitz)
        (
            "example2-theorem3.yaml",
            "[[0.5, 0]]",
            "vertex 1",
            "real part 0); failing vertices: 1, 2, 5, 6",
        ),
    ],
)
def test_destabilizing_K_is_infeasible_naming_the_vertex(
    tmp_path, problems_dir, file, K, vertex, re
):
    out = tmp_path / "c.json"
    r = runner.invoke(
        app, ["design", str(problems_dir / file), "--set", f"controller.K={K}", "--out", str(out)]
    )
    assert r.exit_code == 1, r.output
    assert "not Hurwitz" in r.output and vertex in r.output and re in r.output
    assert not out.exists()


def test_precheck_lists_every_failing_vertex(problems_dir):
    prob = lmisafe.load_problem(problems_dir / "example2-theorem3.yaml", ["controller.K=[[1, 1]]"])
    res = lmisafe.design(prob)
    assert res.status == "infeasible" and res.return_code == 1 and res.attempts == []
    bad = [
        i + 1
        for i, (A, B) in enumerate(zip(prob.A, prob.B, strict=True))
        if np.linalg.eigvals(A + B @ prob.K).real.max() >= 0
    ]
    assert bad == [1, 2, 3, 5, 6, 7]
    assert "failing vertices: 1, 2, 3, 5, 6, 7 of 8" in res.message


@pytest.mark.parametrize("file", ["example2-theorem3.yaml", "example2-analysis.yaml"])
@pytest.mark.parametrize("K", ["[[1, 2, 3]]", "[[1], [2]]"])
def test_K_wrong_shape_exit_2(problems_dir, file, K):
    r = runner.invoke(app, ["design", str(problems_dir / file), "--set", f"controller.K={K}"])
    assert r.exit_code == 2
    assert "controller.K" in r.output and "expected shape (1, 2)" in r.output


def test_default_method_for_a_given_K(problems_dir):
    t3 = lmisafe.load_problem(problems_dir / "example2-theorem3.yaml", ["design.method=auto"])
    an = lmisafe.load_problem(problems_dir / "example2-analysis.yaml", ["design.method=auto"])
    assert (t3.method, an.method) == ("theorem3", "theorem4-analysis")


# --------------------------------------------------------------------------- Theorem 4, K given


def test_theorem4_analysis_paper_K_mu_05(problems_dir):
    """The paper's Example 2 gain analysed under saturation mu_0 = 0.5: feasible, verifies
    exactly, K is the given K, and max-trace(W) recovers the paper's P (1e-3)."""
    res = lmisafe.design(lmisafe.load_problem(problems_dir / "example2-analysis.yaml"))
    assert res.status == "feasible", res.message
    cert = res.certificate
    assert cert["method"] == "theorem4-analysis"
    assert cert["problem"]["saturation"]["u_max"] == [0.5]
    assert cert["controller"]["K"] == PAPER_K
    assert np.allclose(cert["barrier"]["P"], PAPER_P_EX2, atol=1e-3)
    assert lmisafe.verify_certificate(cert, exact=True).valid


def test_analysis_of_codesign_K_is_at_least_as_large(example2_cert, problems_dir):
    """Co-design's (W, Y, Z) is a feasible point of the analysis of its own K (R = K W), so
    analysis max trace(W) >= co-design's, up to solver tolerance: relative 1e-6 (measured
    difference ~1e-9 with Clarabel and SCS)."""
    K = example2_cert["controller"]["K"]
    tr_co = np.trace(example2_cert["variables"]["W"])
    prob = lmisafe.load_problem(
        problems_dir / "example2-analysis.yaml", [f"controller.K={json.dumps(K)}"]
    )
    res = lmisafe.design(prob)
    assert res.status == "feasible", res.message
    assert res.certificate["controller"]["K"] == K
    tr_an = np.trace(res.certificate["variables"]["W"])
    assert tr_an >= tr_co * (1 - 1e-6), (tr_an, tr_co)


def test_theorem3_solver_proved_infeasible(problems_dir):
    """Past the boundary (measured: feasible at h = 0.6887, infeasible at 0.6889 for the
    paper's K), with every vertex Hurwitz, the solver proves infeasibility: exit 1."""
    prob = lmisafe.load_problem(problems_dir / "example2-theorem3.yaml", ["initial.h=0.9"])
    res = lmisafe.design(prob)
    assert res.status == "infeasible" and res.return_code == 1, res.message
    assert res.attempts and res.certificate is None
    assert "proved" in res.message
