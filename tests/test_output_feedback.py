"""Output feedback co-design (issue 28): ``static-output``, ``dt-static-output``,
``static-output-dilated``, ``dynamic-output``.

Every feasible answer is verified exactly and re-checked by means that share nothing with
the conditions (eigenvalues of the closed loops, lmisafe's saturated simulation from the
boundaries of I and B); every infeasible one must come with a checked Farkas certificate.
"""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import lmisafe
from lmisafe.cli.app import app
from lmisafe.errors import InputError
from lmisafe.methods.loading import problem_from_dict
from lmisafe.methods.structures import output_basis
from lmisafe.status import Status
from lmisafe.studies.simulate import simulate
from lmisafe.studies.trajectories import closed_loop_from_certificate

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"
runner = CliRunner()

#: A two-vertex plant measured through y = x1, open-loop unstable at both vertices, where a
#: structured common barrier exists (the diagonal W that C W = M C forces for C = [1 0]
#: needs A_cl,11 < 0 and a stable A_22: both hold here; Example 2's mass-spring has
#: A_cl,11 = 0 at every K, hence no such W).
PLANT = {
    "name": "output-2vertex",
    "system": {
        "vertices": [
            {"A": [[0.5, 1.0], [0.0, -1.0]], "B": [[1.0], [0.5]]},
            {"A": [[1.0, 1.0], [0.0, -1.5]], "B": [[1.0], [0.5]]},
        ]
    },
    "output": {"C": [[1, 0]]},
    "saturation": {"u_max": [0.5]},
    "initial": {"H": [[1, 0], [0, 1]], "h": 0.1},
    "safe": {"S": [[1, 0], [0, 1]], "s": 1.0},
    "design": {"method": "static-output", "objective": "max-h"},
}


def _ex2_output(method: str, objective: str = "max-h") -> lmisafe.Problem:
    sets = [
        "output.C=[[1, 0]]",
        f"design.method={method}",
        "design.formulation=exact",
        f"design.objective={objective}",
    ]
    return lmisafe.load_problem(PROBLEMS / "example2.yaml", sets)


def _design(data: dict) -> dict:
    res = lmisafe.design(problem_from_dict(data))
    assert res.feasible, res.message
    cert = res.certificate
    assert cert is not None
    assert lmisafe.verify_certificate(cert, exact=True).valid
    return cert


def _simulate_ok(cert: dict) -> None:
    rep = simulate(closed_loop_from_certificate(cert), samples=6, t_final=10.0, steps=200)
    assert rep.return_code == 0, rep


# -- the structure C W = M C ------------------------------------------------------------------


def test_parametrization_is_the_structure_both_ways() -> None:
    """W = Q^-1 blkdiag(W1, W2) Q^-T satisfies C W = M C with M = W1 (C C')^-1, and every
    W > 0 with C W = M C is of that form (W1 = C W C', W2 = N'W N)."""
    rng = np.random.default_rng(3)
    C = rng.standard_normal((2, 4))
    Qi, CC = output_basis(C)
    A1, A2 = rng.standard_normal((2, 2)), rng.standard_normal((2, 2))
    W1, W2 = A1 @ A1.T + np.eye(2), A2 @ A2.T + np.eye(2)
    X = np.block([[W1, np.zeros((2, 2))], [np.zeros((2, 2)), W2]])
    W = Qi @ X @ Qi.T
    M = W1 @ np.linalg.inv(CC)
    assert np.allclose(C @ W, M @ C, atol=1e-12)
    assert np.linalg.eigvalsh((W + W.T) / 2).min() > 0
    # converse: Q W Q' is block diagonal, its blocks are C W C' and N'W N
    Q = np.linalg.inv(Qi)
    back = Q @ W @ Q.T
    assert np.allclose(back[:2, 2:], 0, atol=1e-10)
    assert np.allclose(back[:2, :2], C @ W @ C.T, atol=1e-10)


# -- static-output --------------------------------------------------------------------------


def test_example2_position_feedback_is_proved_infeasible(tmp_path: Path) -> None:
    """Issue 28: Example 2 with y = x1 has no common quadratic barrier for any K, so one W
    must end proved infeasible, with a Farkas certificate that verify accepts."""
    res = lmisafe.design(_ex2_output("static-output", "max-trace"))
    assert res.status is Status.INFEASIBLE
    assert res.infeasibility is not None
    assert lmisafe.verify_certificate(res.infeasibility, exact=True).valid
    out = tmp_path / "infeasible.json"
    r = runner.invoke(
        app,
        [
            "design",
            str(PROBLEMS / "example2.yaml"),
            "--set",
            "output.C=[[1, 0]]",
            "--set",
            "design.method=static-output",
            "--set",
            "design.formulation=exact",
            "--out",
            str(out),
        ],
    )
    assert r.exit_code == 1, r.output
    doc = json.loads(out.read_text())
    assert doc["kind"] == "infeasibility"
    r = runner.invoke(app, ["verify", str(out), "--exact"])
    assert r.exit_code == 0, r.output


def test_invertible_C_recovers_theorem4() -> None:
    """With C square and invertible the structure is no restriction (W = C^-1 W1 C^-T is any
    W): the max-trace barrier is Theorem 4's, and K_output C is a state gain that verifies."""
    sets = ["design.formulation=exact", "design.objective=max-trace"]
    t4 = lmisafe.design(lmisafe.load_problem(PROBLEMS / "example1.yaml", sets))
    so = lmisafe.design(
        lmisafe.load_problem(
            PROBLEMS / "example1.yaml",
            [*sets, "design.method=static-output", "output.C=[[1, 1], [0, 1]]"],
        )
    )
    assert t4.feasible and so.feasible
    assert so.certificate is not None and t4.certificate is not None
    assert lmisafe.verify_certificate(so.certificate, exact=True).valid
    P4 = np.array(t4.certificate["barrier"]["P"])
    Ps = np.array(so.certificate["barrier"]["P"])
    assert np.allclose(P4, Ps, atol=1e-4)
    ctl = so.certificate["controller"]
    C = np.array([[1.0, 1.0], [0.0, 1.0]])
    assert np.array_equal(np.array(ctl["K"]), np.array(ctl["K_output"]) @ C) or np.allclose(
        np.array(ctl["K"]), np.array(ctl["K_output"]) @ C, rtol=1e-15, atol=1e-15
    )


@pytest.fixture(scope="module")
def plant_cert() -> dict:
    return _design(PLANT)


def test_static_output_feasible_plant(plant_cert: dict) -> None:
    """A plant where a structured common barrier exists: verified exactly, K = K_output C
    exactly (C = [1 0]), the closed loops Hurwitz at both vertices, P solves a Lyapunov
    inequality there, and no simulated trajectory leaves S."""
    ctl = plant_cert["controller"]
    K_out = np.array(ctl["K_output"])
    K = np.array(ctl["K"])
    assert K_out.shape == (1, 1) and K.shape == (1, 2)
    assert K[0, 1] == 0.0 and K[0, 0] == K_out[0, 0]  # y = x1: the state gain is [k, 0]
    h = plant_cert["problem"]["initial"]["h"]
    assert 0.2 < h < 1.0
    P = np.array(plant_cert["barrier"]["P"])
    for v in PLANT["system"]["vertices"]:
        Acl = np.array(v["A"]) + np.array(v["B"]) @ K
        assert np.linalg.eigvals(Acl).real.max() < 0
        assert np.linalg.eigvalsh(Acl.T @ P + P @ Acl).max() < 0  # inside the linear region
    _simulate_ok(plant_cert)


def test_tampered_state_gain_is_rejected(plant_cert: dict) -> None:
    """K must be K_output C: a certificate whose K differs (here by one ulp) is rejected, and
    the LMIs are checked on K_output C, not on the stored K."""
    bad = copy.deepcopy(plant_cert)
    k = bad["controller"]["K"][0][0]
    bad["controller"]["K"][0][0] = float(np.nextafter(k, 0.0))
    rep = lmisafe.verify_certificate(bad, exact=True)
    assert not rep.valid
    failed = [r.name for r in rep.results if not r.ok]
    assert failed == ["K = K_output C"]
    worse = copy.deepcopy(plant_cert)
    worse["controller"]["K_output"][0][0] = 0.0  # the open loop is unstable
    assert not lmisafe.verify_certificate(worse).valid


def test_static_output_needs_an_output() -> None:
    """static-output on a problem without ``output`` is a usage error naming the field."""
    data = copy.deepcopy(PLANT)
    del data["output"]
    with pytest.raises(InputError, match=r"design\.method"):
        problem_from_dict(data)


def test_discrete_static_output() -> None:
    """dt-static-output on the ZOH (T = 0.1) of the plant: verified exactly, the sampled
    closed loops Schur, no simulated trajectory leaves S; the level is close to the
    continuous one (the ZOH at a small step approaches the continuous design)."""
    import scipy.linalg

    data = copy.deepcopy(PLANT)
    T = 0.1
    verts = []
    for v in PLANT["system"]["vertices"]:
        A, B = np.array(v["A"]), np.array(v["B"])
        M = scipy.linalg.expm(np.block([[A, B], [np.zeros((1, 3))]]) * T)
        verts.append({"A": M[:2, :2].tolist(), "B": M[:2, 2:].tolist()})
    data["system"] = {"vertices": verts}
    data["time"] = {"kind": "discrete", "step": T}
    data["design"] = {"method": "dt-static-output", "objective": "max-h"}
    cert = _design(data)
    K = np.array(cert["controller"]["K"])
    assert K[0, 1] == 0.0
    for v in verts:
        Acl = np.array(v["A"]) + np.array(v["B"]) @ K
        assert np.abs(np.linalg.eigvals(Acl)).max() < 1
    assert 0.2 < cert["problem"]["initial"]["h"] < 0.3
    _simulate_ok(cert)


# -- static-output-dilated ------------------------------------------------------------------


@pytest.fixture(scope="module")
def ex2_dilated() -> dict:
    res = lmisafe.design(_ex2_output("static-output-dilated"))
    assert res.feasible, res.message
    assert res.certificate is not None
    return res.certificate


def test_example2_position_feedback_dilated(ex2_dilated: dict) -> None:
    """Issue 28's reference: Example 2 with y = x1 certifies h = 0.4157 with vertex barriers
    (constant alpha); below the 0.4729 of a search over K and the 0.794 of full-state
    feedback in the same class.  Verified exactly; K acts on x1 only."""
    cert = ex2_dilated
    assert lmisafe.verify_certificate(cert, exact=True).valid
    h = cert["problem"]["initial"]["h"]
    assert 0.4155 <= h <= 0.4729
    K = np.array(cert["controller"]["K"])
    assert K[0, 1] == 0.0 and K[0, 0] == cert["controller"]["K_output"][0][0]
    # each vertex closed loop is Hurwitz and its barrier W_i^-1 a Lyapunov matrix there
    # (the (1,1) block of the dilated LMI, inside the region where saturation is inactive)
    prob = _ex2_output("static-output-dilated")
    for A, B, W in zip(prob.A, prob.B, cert["barrier"]["W_vertices"], strict=True):
        Acl = A + B @ K
        assert np.linalg.eigvals(Acl).real.max() < 0
        P = np.linalg.inv(np.array(W))
        assert np.linalg.eigvalsh(Acl.T @ P + P @ Acl).max() < 0
    _simulate_ok(cert)


def test_dilated_output_tampered_gain_rejected(ex2_dilated: dict) -> None:
    """The dilated LMIs are checked with L = K_output C G: a different output gain fails."""
    bad = copy.deepcopy(ex2_dilated)
    bad["controller"]["K_output"][0][0] = 5.0
    bad["controller"]["K"][0][0] = 5.0
    assert not lmisafe.verify_certificate(bad).valid


# -- dynamic-output ---------------------------------------------------------------------------

#: The mass-spring of Example 2 at its nominal parameters, position measured: no structured
#: static output gain exists (A_cl,11 = 0 for every K, see PLANT), a dynamic one does.
SPRING = {
    "name": "spring-y1",
    "system": {"vertices": [{"A": [[0.0, 1.0], [-1.0, -1.0]], "B": [[0.0], [1.0]]}]},
    "output": {"C": [[1, 0]]},
    "saturation": {"u_max": [0.5]},
    "initial": {"H": [[1, 0], [0, 1]], "h": 0.16},
    "safe": {"S": [[1, 0], [0, 1]], "s": 1.0},
    "design": {"method": "dynamic-output", "objective": "max-h"},
}


def _loop_matrices(data: dict, ctl: dict) -> list[np.ndarray]:
    """A_i + B_i K~ of the unsaturated loop in (x, xc), assembled here from the file's plant
    and the certificate's controller (independently of lmisafe.model.loop)."""
    C = np.array(data["output"]["C"], dtype=float)
    Ac, Bc, Cc, Dc = (np.array(ctl[k]) for k in ("Ac", "Bc", "Cc", "Dc"))
    out = []
    for v in data["system"]["vertices"]:
        A, B = np.array(v["A"]), np.array(v["B"])
        out.append(np.block([[A + B @ Dc @ C, B @ Cc], [Bc @ C, Ac]]))
    return out


@pytest.fixture(scope="module")
def spring_dynamic() -> dict:
    return _design(SPRING)


def test_dynamic_output_where_static_fails(spring_dynamic: dict) -> None:
    """Position feedback of the nominal mass-spring: static-output is proved infeasible, the
    full-order controller with anti-windup certifies a large region; the certificate holds
    the controller and verifies exactly; the unsaturated loop is Hurwitz; the barrier's
    blocks make a P > 0 with its section containing I."""
    static = copy.deepcopy(SPRING)
    static["design"]["method"] = "static-output"
    assert lmisafe.design(problem_from_dict(static)).status is Status.INFEASIBLE
    cert = spring_dynamic
    assert cert["method"] == "dynamic-output"
    assert cert["problem"]["initial"]["h"] > 0.9
    for Acl in _loop_matrices(SPRING, cert["controller"]):
        assert np.linalg.eigvals(Acl).real.max() < 0
    b = cert["barrier"]
    P11, P12, P22 = (np.array(b[k]) for k in ("P11", "P12", "P22"))
    P = np.block([[P11, P12], [P12.T, P22]])
    assert np.linalg.eigvalsh(P).min() > 0
    h = cert["problem"]["initial"]["h"]
    assert np.linalg.eigvalsh(np.eye(2) / h - np.array(b["P11"])).min() >= -1e-12


def test_dynamic_output_recertified_by_dynamic_analysis(spring_dynamic: dict) -> None:
    """The recovered controller, written as a given controller (controller.dynamic,
    anti_windup.Ec), is certified again by dynamic-analysis's own pipeline, at about the
    same level, and no simulated trajectory of that loop from I x {0} or from the boundary
    of B leaves S."""
    from lmisafe.methods.dynamic_output import analysis_problem

    data = analysis_problem(spring_dynamic)
    assert data["controller"]["dynamic"]["Ac"] == spring_dynamic["controller"]["Ac"]
    res = lmisafe.design(problem_from_dict(data))
    assert res.feasible and res.certificate is not None
    assert res.certificate["method"] == "dynamic-analysis"
    h = res.certificate["problem"]["initial"]["h"]
    assert h == pytest.approx(spring_dynamic["problem"]["initial"]["h"], rel=1e-2)
    _simulate_ok(res.certificate)


def test_dynamic_output_tampered_controller_rejected(spring_dynamic: dict) -> None:
    """verify assembles the loop from the certificate's controller: changing Ac or Ec by a
    little breaks the (exact) sector conditions."""
    for key in ("Ac", "Ec"):
        bad = copy.deepcopy(spring_dynamic)
        bad["controller"][key][0][0] *= 1.5
        assert not lmisafe.verify_certificate(bad).valid, key


def test_dynamic_output_polytopic_plant() -> None:
    """A two-vertex mass-spring (damping and input gain +-10 %): one controller certified at
    both vertices (time-varying alpha), its loop Hurwitz at each."""
    data = copy.deepcopy(SPRING)
    data["system"] = {
        "vertices": [
            {"A": [[0.0, 1.0], [-1.0, -0.9]], "B": [[0.0], [0.9]]},
            {"A": [[0.0, 1.0], [-1.0, -1.1]], "B": [[0.0], [1.1]]},
        ]
    }
    cert = _design(data)
    assert cert["problem"]["initial"]["h"] > 0.5
    for Acl in _loop_matrices(data, cert["controller"]):
        assert np.linalg.eigvals(Acl).real.max() < 0


def test_dynamic_output_example2_position() -> None:
    """Example 2 with y = x1 (8 vertices, +-50 % on m, Ke, Kv): one full-order controller with
    anti-windup certified at every vertex (time-varying alpha), verified exactly, its loop
    Hurwitz at each vertex, certified again by dynamic-analysis's pipeline and simulated from
    I x {0} and the boundary of B without leaving S.  (The level is below the 0.102 that
    dynamic-analysis certifies for problems/example2-observer.yaml's observer-based
    controller: the synthesis is a heuristic for a polytope.)"""
    from lmisafe.methods.dynamic_output import analysis_problem

    res = lmisafe.design(_ex2_output("dynamic-output"))
    assert res.feasible, res.message
    cert = res.certificate
    assert cert is not None
    assert lmisafe.verify_certificate(cert, exact=True).valid
    h = cert["problem"]["initial"]["h"]
    assert 0.01 < h < 0.794  # below full-state feedback's (pd-dilated) in any case
    data = {"output": {"C": [[1, 0]]}, "system": cert["problem"]["system"]}
    for Acl in _loop_matrices(data, cert["controller"]):
        assert np.linalg.eigvals(Acl).real.max() < 0
    again = lmisafe.design(problem_from_dict(analysis_problem(cert)))
    assert again.feasible and again.certificate is not None
    assert again.certificate["problem"]["initial"]["h"] >= h * (1 - 1e-3)
    _simulate_ok(again.certificate)


def test_simulate_and_plot_read_a_designed_controller(spring_dynamic: dict, tmp_path) -> None:
    """simulate and plot assemble the loop from the certificate's checked controller
    (controller.Ac..Ec, barrier blocks): runs from I x {0} and from the boundary of B stay
    in S and inside B."""
    from typer.testing import CliRunner

    from lmisafe.cli.app import app
    from lmisafe.studies.simulate import simulate
    from lmisafe.studies.trajectories import closed_loop_from_certificate

    loop = closed_loop_from_certificate(spring_dynamic)
    assert loop.problem.n_x == 4 and loop.problem.n_set == 2
    rep = simulate(loop, samples=8)
    assert rep.safe and rep.max_barrier_level <= 1.0 + 1e-6
    path = tmp_path / "dyn.json"
    path.write_text(json.dumps(spring_dynamic))
    r = CliRunner().invoke(app, ["plot", str(path), "-o", str(tmp_path / "d.png")])
    assert r.exit_code == 0, r.output
