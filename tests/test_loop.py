"""The loop (issue 28): output, dynamic controllers and anti-windup (lmisafe/model/loop.py,
``dynamic-analysis``, ``anti-windup`` and their discrete-time forms).

Oracles, none of them an LMI: the closed loop assembled by hand; the physical limit of the
PI example (at a = 1 no input |u| <= 1 brings back |x0| >= 1, so no certified h reaches 1);
the closed loop's eigenvalues at sampled alpha; saturated simulations from I x {0} that stay
in S; the same problem in other units of x and of the controller's state (the same h);
python-control's realization of the PI (the same h as the file's).
"""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest
import yaml
from simplex import sample_alphas
from typer.testing import CliRunner

import lmisafe
from lmisafe.cli.app import app
from lmisafe.errors import InputError
from lmisafe.studies.trajectories import closed_loop_from_certificate, integrate

runner = CliRunner()
PI = "problems/pi-windup.yaml"
AW = "anti_windup={Ec: design}"


def _raw() -> dict:
    with open(PI) as fh:
        return yaml.safe_load(fh)


def _design(overrides: tuple[str, ...] = (), raw: dict | None = None) -> dict:
    prob = (
        lmisafe.problem_from_dict(raw, source="pi") if raw else lmisafe.load_problem(PI, overrides)
    )
    res = lmisafe.design(prob)
    assert res.feasible and res.certificate is not None, res.message
    assert lmisafe.verify_certificate(res.certificate, exact=True).valid
    return res.certificate


@pytest.fixture(scope="module")
def plain() -> dict:
    return _design()


@pytest.fixture(scope="module")
def windup() -> dict:
    return _design((AW,))


def test_the_loop_is_assembled_as_derived() -> None:
    prob = lmisafe.load_problem(PI)
    assert prob.structure == "dynamic" and prob.method == "dynamic-analysis"
    assert prob.n_x == 2 and prob.n_set == 1 and prob.formulation == "exact"
    for a, A, B in zip((0.5, 1.0), prob.A, prob.B, strict=True):
        np.testing.assert_array_equal(A, [[a, 0.0], [1.0, 0.0]])  # [[A, 0], [Bc C, Ac]]
        np.testing.assert_array_equal(B, [[1.0], [0.0]])  # [B; 0]
    np.testing.assert_array_equal(prob.K, [[-4.75, -5.0]])  # [Dc C, Cc]
    # with a given anti-windup gain: A~ - [0; Ec] K~, B~ + [0; Ec]
    given = lmisafe.load_problem(PI, ["anti_windup={Ec: [[0.5]]}"])
    np.testing.assert_allclose(given.A[1], [[1.0, 0.0], [1.0 + 0.5 * 4.75, 0.5 * 5.0]])
    np.testing.assert_allclose(given.B[1], [[1.0], [0.5]])
    # the file round-trips (the certificate embeds the plant and controller, not zeta)
    again = lmisafe.problem_from_dict(given.to_dict())
    for A1, A2 in zip(given.A, again.A, strict=True):
        np.testing.assert_array_equal(A1, A2)
    assert again.to_dict()["anti_windup"] == {"Ec": [[0.5]]}
    assert [s.name for s in prob.states] == ["x", "xc1"]


@pytest.mark.parametrize(
    ("override", "field", "expected"),
    [
        ("output={C: [[1, 0]]}", "output.C", "shape (n, 1)"),
        ("controller.dynamic.Bc=[[1, 2]]", "controller.dynamic.Bc", "shape (1, 1)"),
        ("controller.dynamic.Ac=[[1, 2]]", "controller.dynamic.Ac", "square"),
        ("initial.controller=[1]", "initial.controller", "xc(0) = 0"),
        ("anti_windup={Ec: [[1, 2]]}", "anti_windup.Ec", "shape (1, 1)"),
        ("design.formulation=paper", "design.formulation", "exact with a dynamic controller"),
        ("design.method=theorem4-analysis", "design.method", "dynamic-analysis"),
    ],
)
def test_bad_loops_are_refused_naming_the_field(override: str, field: str, expected: str) -> None:
    with pytest.raises(InputError) as err:
        lmisafe.load_problem(PI, [override])
    msg = str(err.value)
    assert field in msg and expected in msg, msg
    r = runner.invoke(app, ["design", PI, "--set", override])
    assert r.exit_code == 2, r.output


def test_anti_windup_needs_a_dynamic_controller() -> None:
    raw = _raw()
    del raw["controller"]
    raw["anti_windup"] = {"Ec": "design"}
    with pytest.raises(InputError, match=r"anti_windup.*dynamic controller"):
        lmisafe.problem_from_dict(raw)


def test_dynamic_analysis_certifies_and_the_loop_stays_safe(plain: dict) -> None:
    h = plain["problem"]["initial"]["h"]
    assert 0.45 < h < 1.0  # below the physical limit (the module docstring)
    loop = closed_loop_from_certificate(plain)
    # the unsaturated closed loop is Hurwitz at sampled alpha (necessary for (26))
    for alpha in sample_alphas(2, np.random.default_rng(3), 20):
        A, B = loop.system(alpha)
        assert np.linalg.eigvals(A + B @ loop.K).real.max() < 0
    # saturated simulation from the ends of I x {0}, at both vertices: stays in S, in B
    S = np.diag([1.0 / 4.0, 0.0])  # x'Sx/s on the plant's state only
    P = np.asarray(plain["barrier"]["P"])
    for i in range(2):
        A, B = loop.system(loop.vertex_alpha(i))
        for x0 in (np.sqrt(h), -np.sqrt(h)):
            tr = integrate(A, B, loop.K, loop.problem.u_max, np.array([x0, 0.0]), 30.0, S)
            assert np.max(tr.x[:, 0] ** 2 / 4.0) <= 1.0
            assert np.max(np.einsum("ij,jk,ik->i", tr.x, P, tr.x)) <= 1.0 + 1e-7
            assert np.linalg.norm(tr.x[-1]) < 1e-2


def test_anti_windup_enlarges_the_region_up_to_the_physical_limit(
    plain: dict, windup: dict
) -> None:
    h0, h1 = plain["problem"]["initial"]["h"], windup["problem"]["initial"]["h"]
    assert h1 > 2 * h0 and h1 < 1.0  # 0.4598 -> 0.99998 (|x0| < 1 is all there is)
    E = np.asarray(windup["controller"]["E_aw"])
    assert E[0, 0] == 0.0 and E[1, 0] != 0.0  # [0; Ec]
    loop = closed_loop_from_certificate(windup)  # Ec inserted
    A, B = loop.system(loop.vertex_alpha(1))  # a = 1, the hardest
    S = np.diag([1.0 / 4.0, 0.0])
    x0 = np.array([0.99 * np.sqrt(h1), 0.0])
    tr = integrate(A, B, loop.K, loop.problem.u_max, x0, 60.0, S)
    assert np.max(np.abs(tr.x[:, 0])) < 2.0 and np.linalg.norm(tr.x[-1]) < 1e-2
    # the same start without anti-windup winds up and leaves S (the windup it removes)
    bare = closed_loop_from_certificate(plain)
    A0, B0 = bare.system(bare.vertex_alpha(1))
    tr0 = integrate(A0, B0, bare.K, bare.problem.u_max, x0, 60.0, S)
    assert np.max(np.abs(tr0.x[:, 0])) > 2.0


def test_a_forged_anti_windup_gain_on_the_plant_is_rejected(windup: dict) -> None:
    forged = copy.deepcopy(windup)
    forged["controller"]["E_aw"][0][0] = 1e-9
    rep = lmisafe.verify_certificate(forged, exact=True)
    assert not rep.valid
    assert any("xc only" in c.name and not c.ok for c in rep.results)


def test_the_same_loop_in_other_units_certifies_the_same_h(plain: dict) -> None:
    """x in mm (x = 1000 x_mm... the plant's matrices unchanged, the sets and the
    controller's input gains rescaled), and the controller's state in other units (Bc x c,
    Cc / c): the same loop, so the same largest h up to the solver's tolerance."""
    h = plain["problem"]["initial"]["h"]
    raw = _raw()
    c = 1000.0
    raw["controller"]["dynamic"]["Bc"] = [[c]]
    raw["controller"]["dynamic"]["Cc"] = [[-5.0 / c]]
    assert _design(raw=raw)["problem"]["initial"]["h"] == pytest.approx(h, rel=1e-4)
    mm = _raw()
    mm["saturation"]["u_max"] = [1.0]
    mm["system"]["vertices"] = [{"A": [[a]], "B": [[1000.0]]} for a in (0.5, 1.0)]  # x in mm
    mm["controller"]["dynamic"]["Bc"] = [[1.0 / 1000.0]]  # the integral of x in m
    mm["controller"]["dynamic"]["Dc"] = [[-4.75 / 1000.0]]
    mm["initial"] = {"H": [[1e-6]], "h": 0.1}
    mm["safe"] = {"S": [[1e-6]], "s": 4.0}
    assert _design(raw=mm)["problem"]["initial"]["h"] == pytest.approx(h, rel=1e-4)


def test_a_fast_controller_beside_a_slow_plant() -> None:
    """Controller poles at -600 beside a plant pole at +0.1 (issue 28's scaling case): a
    lead-lag filter in front of a proportional gain.  The certified h is the same whether
    the filter's state is written in units 10^4 apart (balancing covers the controller's
    state), and a simulation from I x {0} stays in S."""
    raw = _raw()
    raw["system"]["vertices"] = [{"A": [[0.1]], "B": [[1.0]]}]
    raw["controller"]["dynamic"] = {
        "Ac": [[-600.0]],
        "Bc": [[600.0]],
        "Cc": [[-2.0]],
        "Dc": [[0.0]],
    }
    a = _design(raw=raw)
    raw["controller"]["dynamic"]["Bc"] = [[6.0e6]]
    raw["controller"]["dynamic"]["Cc"] = [[-2.0e-4]]
    b = _design(raw=raw)
    ha, hb = a["problem"]["initial"]["h"], b["problem"]["initial"]["h"]
    assert ha == pytest.approx(hb, rel=1e-3)
    # the physical bound of this plant: x' = 0.1 x + u, |u| <= 1 gives |x| < 10 (h < 25)
    assert 1.0 < ha < 4.0 + 1e-9  # S: x^2 <= 4 binds
    loop = closed_loop_from_certificate(a)
    A, B = loop.system(loop.vertex_alpha(0))
    S = np.diag([1.0 / 4.0, 0.0])
    tr = integrate(A, B, loop.K, loop.problem.u_max, np.array([np.sqrt(ha), 0.0]), 50.0, S)
    assert np.max(tr.x[:, 0] ** 2) <= 4.0


def test_python_control_controller_gives_the_files_answer(plain: dict) -> None:
    control = pytest.importorskip("control")
    plants = [control.ss([[a]], [[1.0]], [[1.0]], [[0.0]]) for a in (0.5, 1.0)]
    pi = control.ss(control.tf([4.75, 5.0], [1.0, 0.0]))
    prob = lmisafe.from_statespace(
        plants, controller=pi, u_max=1.0, h=0.1, s=4.0, design={"objective": "max-h"}
    )
    assert prob.method == "dynamic-analysis"
    res = lmisafe.design(prob)
    assert res.feasible
    assert res.certificate["problem"]["initial"]["h"] == pytest.approx(
        plain["problem"]["initial"]["h"], rel=1e-4
    )
    with pytest.raises(InputError, match="feedback"):
        lmisafe.from_statespace(plants, controller=pi, feedback="sideways", h=0.1, s=1.0)


def test_discrete_time_counterparts_converge_to_the_continuous(windup: dict) -> None:
    """ZOH of the plant and a forward-Euler integrator at T = 0.01: dt-dynamic-analysis and
    dt-anti-windup certify, verify exactly, and approach the continuous h."""
    import scipy.linalg

    raw = _raw()
    T = 0.01
    verts = []
    for a in (0.5, 1.0):
        M = scipy.linalg.expm(np.array([[a, 1.0], [0.0, 0.0]]) * T)
        verts.append({"A": [[float(M[0, 0])]], "B": [[float(M[0, 1])]]})
    raw["system"]["vertices"] = verts
    raw["time"] = {"kind": "discrete", "step": T}
    raw["controller"]["dynamic"].update(Ac=[[1.0]], Bc=[[T]])
    plain_dt = _design(raw=raw)
    assert plain_dt["method"] == "dt-dynamic-analysis"
    raw["anti_windup"] = {"Ec": "design"}
    aw_dt = _design(raw=raw)
    assert aw_dt["method"] == "dt-anti-windup"
    h_dt = aw_dt["problem"]["initial"]["h"]
    assert h_dt == pytest.approx(windup["problem"]["initial"]["h"], rel=2e-2)
    assert plain_dt["problem"]["initial"]["h"] < h_dt


def test_cli_compare_shows_the_loop_with_and_without_anti_windup() -> None:
    r = runner.invoke(app, ["compare", PI, "--set", AW, "--json"])
    assert r.exit_code == 0, r.output
    rows = {row["method"]: row for row in json.loads(r.output)["rows"]}
    assert rows["anti-windup"]["largest_h"] > 2 * rows["dynamic-analysis"]["largest_h"]


def test_export_writes_the_controller_as_implemented(windup: dict, tmp_path) -> None:
    import scipy.io

    path = tmp_path / "aw.cert.json"
    path.write_text(json.dumps(windup))
    mat = tmp_path / "aw.mat"
    r = runner.invoke(app, ["export", str(path), "--mat", str(mat)])
    assert r.exit_code == 0, r.output
    d = scipy.io.loadmat(mat)
    assert d["Ac"].tolist() == [[0.0]] and d["Dc"].tolist() == [[-4.75]]
    assert d["Ec"][0, 0] == windup["controller"]["E_aw"][1][0]
    r = runner.invoke(app, ["export", str(path), "--latex", "-"])
    assert r.exit_code == 0 and "E_{c}" in r.output and "A_{c}" in r.output


def test_a_given_static_output_gain_is_analysed_as_k_c() -> None:
    """output: {C} with controller.K of shape (n_u, n_y): u = sat(K y), the state gain K C
    (theorem4-analysis); the certificate's K is K C and verifies exactly."""
    raw = _raw()
    raw["controller"] = {"K": [[-2.0]]}
    prob = lmisafe.problem_from_dict(raw)
    assert prob.structure == "output-given" and prob.method == "theorem4-analysis"
    np.testing.assert_array_equal(prob.K, [[-2.0]])
    cert = _design(raw=raw)
    assert cert["controller"]["K"] == [[-2.0]]
    # x' = a x + sat(-2x): from |x0| < 1 at a = 1 it returns; the certified h stays below 1
    assert 0.2 < cert["problem"]["initial"]["h"] < 1.0
    assert lmisafe.problem_from_dict(prob.to_dict()).to_dict()["controller"] == {"K": [[-2.0]]}


def test_discretize_refuses_a_continuous_controller(tmp_path) -> None:
    r = runner.invoke(app, ["discretize", PI, "--step", "0.05", "-o", str(tmp_path / "d.yaml")])
    assert r.exit_code == 2 and "controller.dynamic" in r.output
    assert not (tmp_path / "d.yaml").exists()


def test_a_stray_anti_windup_gain_is_never_read(plain: dict, tmp_path) -> None:
    """Review fix: controller.E_aw added to a dynamic-analysis certificate is not what
    verify checked (the method declares no E_aw), so simulate and export must not use it."""
    forged = copy.deepcopy(plain)
    forged["controller"]["E_aw"] = [[0.0], [5.0]]
    loop = closed_loop_from_certificate(forged)
    np.testing.assert_array_equal(
        loop.problem.A[1], closed_loop_from_certificate(plain).problem.A[1]
    )
    from lmisafe.checking.export import to_mat_dict

    assert "Ec" not in to_mat_dict(forged)


def test_python_control_realization_keeps_the_callers_controller_state() -> None:
    """Review fix: in the negative-feedback convention the controller's input is negated
    (e = -y), not its state, so a given Ec acts on the caller's xc: the loop simulated in
    the caller's own realization (xc' = Ak xc + Bk e + Ec (sat(u) - u), u = Ck xc + Dk e)
    from a certified start stays in S."""
    control = pytest.importorskip("control")
    plants = [control.ss([[a]], [[1.0]], [[1.0]], [[0.0]]) for a in (0.5, 1.0)]
    pi = control.ss(control.tf([4.75, 5.0], [1.0, 0.0]))
    designed = lmisafe.design(
        lmisafe.from_statespace(
            plants,
            controller=pi,
            anti_windup="design",
            u_max=1.0,
            h=0.1,
            s=4.0,
            design={"objective": "max-h"},
        )
    )
    assert designed.feasible
    Ec = np.asarray(designed.certificate["controller"]["E_aw"])[1:, :]
    given = lmisafe.design(
        lmisafe.from_statespace(
            plants,
            controller=pi,
            anti_windup=Ec.tolist(),
            u_max=1.0,
            h=0.1,
            s=4.0,
            design={"objective": "max-h"},
        )
    )
    assert given.feasible
    h = given.certificate["problem"]["initial"]["h"]
    Ak, Bk, Ck, Dk = (np.atleast_2d(np.asarray(m, dtype=float)) for m in (pi.A, pi.B, pi.C, pi.D))
    from scipy.integrate import solve_ivp

    def rhs(_t: float, z: np.ndarray) -> np.ndarray:
        x, xc = z[:1], z[1:]
        e = -x
        u = Ck @ xc + Dk @ e
        su = np.clip(u, -1.0, 1.0)
        return np.concatenate([1.0 * x + su, Ak @ xc + Bk @ e + Ec @ (su - u)])

    sol = solve_ivp(
        rhs, (0.0, 40.0), [0.99 * np.sqrt(h), 0.0, 0.0][: 1 + Ak.shape[0]], rtol=1e-9, atol=1e-12
    )
    assert np.max(np.abs(sol.y[0])) < 2.0 and abs(sol.y[0, -1]) < 1e-2
    with pytest.raises(InputError, match="both K and controller"):
        lmisafe.from_statespace(plants, controller=pi, K=[[1.0]], h=0.1, s=1.0)


def test_plot_with_controller_states_on_both_axes(tmp_path) -> None:
    res = lmisafe.design(lmisafe.load_problem("problems/example2-observer.yaml"))
    assert res.feasible
    path = tmp_path / "obs.json"
    path.write_text(json.dumps(res.certificate))
    for dims in ("3,4", "1,3"):
        r = runner.invoke(app, ["plot", str(path), "--dims", dims, "-o", str(tmp_path / "o.png")])
        assert r.exit_code == 0, r.output


def test_objectives_and_measures_do_not_depend_on_the_controllers_coordinates() -> None:
    """max-trace of a loop maximizes the plant's projection of B (trace W_11): the same
    optimum when the controller's state is written in other coordinates xc -> M xc."""
    with open("problems/example2-observer.yaml") as fh:
        raw = yaml.safe_load(fh)
    raw["design"] = {"objective": "max-trace"}
    raw["initial"]["h"] = 0.05
    a = lmisafe.design(lmisafe.problem_from_dict(copy.deepcopy(raw)))
    d = raw["controller"]["dynamic"]
    M = np.array([[1.0, 1.0], [0.0, 1000.0]])
    Mi = np.linalg.inv(M)
    d["Ac"] = (M @ np.array(d["Ac"]) @ Mi).tolist()
    d["Bc"] = (M @ np.array(d["Bc"])).tolist()
    d["Cc"] = (np.array(d["Cc"]) @ Mi).tolist()
    b = lmisafe.design(lmisafe.problem_from_dict(raw))
    assert a.feasible and b.feasible
    from lmisafe.checking.certificate import Certificate

    ma, mb = (
        Certificate.of(a.certificate).barrier_measures(),
        Certificate.of(b.certificate).barrier_measures(),
    )
    assert ma["trace_B"] == pytest.approx(mb["trace_B"], rel=1e-3)
    assert ma["volume_ratio"] == pytest.approx(mb["volume_ratio"], rel=1e-3)


def test_readout_of_a_loop_reads_the_section_and_the_projection(windup: dict) -> None:
    """Review fix: the read-out of a loop certificate (it was silently missing): I inside
    the section of B at xc = 0 (binding at max-h), B's projection on x inside S: |x| <= 1
    on B (the physical limit) against |x| <= 2 on S, a ratio x'Sx/s of 1/4."""
    from lmisafe.checking.readout import readout

    ro = readout(windup)
    ratios = {c["check"]: c["ratio"] for c in ro.containments}
    assert ratios["I ⊆ B"] == pytest.approx(1.0, abs=1e-4)
    assert ratios["B ⊆ S"] == pytest.approx(0.25, rel=1e-3)
    assert [s["name"] for s in ro.states] == ["x", "xc1"]
