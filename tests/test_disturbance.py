"""Disturbances (issue 29): energy- and amplitude-bounded w, max-disturbance, simulate.

Oracles: the issue's reference levels (computed independently with common W), each answer
verified exactly; the LMIs rebuilt here from the certificate's numbers alone (numpy
eigenvalues, not lmisafe's conditions); the level identities delta = (1 - rho) / kappa and
wbar = sqrt(lambda / nu); adversarial simulation from the boundary of I.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

import lmisafe
from lmisafe.cli.app import app
from lmisafe.errors import InputError

runner = CliRunner()

EX1 = "problems/example1.yaml"
EXACT = ["design.formulation=exact"]
E_I = "disturbance.E=[[1, 0], [0, 1]]"


def _design(*overrides: str) -> lmisafe.DesignResult:
    pr = lmisafe.load_problem(EX1, [*EXACT, *overrides])
    res = lmisafe.design(pr)
    assert res.feasible and res.certificate is not None, res.message
    assert lmisafe.verify_certificate(res.certificate, exact=True).valid
    return res


# --------------------------------------------------------------------------- the model


@pytest.mark.parametrize(
    "overrides,field",
    [
        (["disturbance={E: input, energy: 0.1, amplitude: 0.1}"], "disturbance"),
        (["disturbance={E: input}"], "disturbance"),
        (["disturbance={E: input, energy: -1}"], "disturbance.energy"),
        (["disturbance={E: [[1], [1], [1]], energy: 0.1}"], "disturbance.E"),
        (["disturbance={E: inputs, energy: 0.1}"], "disturbance.E"),
        (["disturbance={E: input, energy: 0.1, rho: 1.5}"], "disturbance.rho"),
        (["disturbance={E: input, energy: 0.1, lambda: 0.2}"], "disturbance.lambda"),
        (["disturbance={E: input, energy: 0.1, gain: 2}"], "disturbance.gain"),
        (["disturbance={E: [[a], [1]], energy: 0.1}"], "disturbance.E"),
    ],
)
def test_bad_disturbance_is_exit_2_naming_the_field(overrides, field):
    with pytest.raises(InputError) as e:
        lmisafe.load_problem(EX1, [*EXACT, *overrides])
    assert e.value.field == field, str(e.value)
    r = runner.invoke(app, ["design", EX1, *[a for o in overrides for a in ("--set", o)]])
    assert r.exit_code == 2, r.output


def test_method_and_formulation_requirements():
    with pytest.raises(InputError) as e:  # the paper formulation of example1.yaml
        lmisafe.load_problem(EX1, ["disturbance.E=input", "disturbance.energy=0.05"])
    assert e.value.field == "design.formulation"
    with pytest.raises(InputError) as e:
        lmisafe.load_problem(EX1, [*EXACT, "design.objective=max-disturbance"])
    assert e.value.field == "disturbance"
    with pytest.raises(InputError) as e:  # a method that does not take one
        lmisafe.load_problem(
            EX1, [*EXACT, "design.method=pd-dilated", "disturbance.E=input", "disturbance.energy=1"]
        )
    assert e.value.field == "disturbance" and "theorem4" in str(e.value)


def test_set_and_round_trip_through_the_certificate_problem():
    pr = lmisafe.load_problem(EX1, [*EXACT, E_I, "disturbance.energy=0.05", "disturbance.rho=0.4"])
    d = pr.disturbance
    assert d is not None and d.kind == "energy" and d.level == 0.05 and d.scalar == 0.4
    assert np.array_equal(d.E[0], np.eye(2))
    back = lmisafe.problem_from_dict(pr.to_dict())
    assert back.disturbance is not None and back.disturbance.to_dict() == d.to_dict()
    inp = lmisafe.load_problem(EX1, [*EXACT, "disturbance.E=input", "disturbance.amplitude=0.1"])
    assert inp.disturbance is not None and np.array_equal(inp.disturbance.E[0], inp.B[0])
    assert inp.disturbance.to_dict() == {"E": "input", "amplitude": 0.1}


def test_E_may_use_the_system_parameters():
    import yaml

    data = {
        "system": {
            "parameters": {"m": [1.0, 2.0]},
            "A": [[0, 1], [-1, -1]],
            "B": [[0], ["1/m"]],
        },
        "saturation": {"u_max": [1.0]},
        "initial": {"H": [[1, 0], [0, 1]], "h": 0.01},
        "safe": {"S": [[1, 0], [0, 1]], "s": 1.0},
        "disturbance": {"E": [[0], ["1/m"]], "amplitude": 0.01},
        "design": {"formulation": "exact"},
    }
    pr = lmisafe.problem_from_dict(yaml.safe_load(yaml.safe_dump(data)))
    assert pr.disturbance is not None
    assert [float(E[1, 0]) for E in pr.disturbance.E] == [float(B[1, 0]) for B in pr.B]


# --------------------------------------------------------------------------- reference levels

#: (overrides, reference level, the scalar near its optimum) of the issue's table.
REFERENCES = [
    (["disturbance.E=input", "disturbance.energy=0.01"], 0.08110, 0.3961),
    ([E_I, "disturbance.energy=0.01"], 0.22647, 0.4457),
    (["disturbance.E=input", "disturbance.amplitude=0.01", "initial.h=0.5"], 0.10952, 0.2180),
    ([E_I, "disturbance.amplitude=0.01", "initial.h=0.5"], 0.16106, 0.2076),
    (["disturbance.E=input", "disturbance.energy=0.01", "initial.h=1e-9"], 0.15155, 2e-4),
]
IDS = ["energy E=B", "energy E=I", "amplitude E=B", "amplitude E=I", "energy from x(0)=0"]


@pytest.mark.parametrize("overrides,ref,scalar", REFERENCES, ids=IDS)
def test_reference_levels_at_the_scalar(overrides, ref, scalar):
    """max-disturbance at the scalar (rho, lambda) of the optimum: the issue's level to
    1e-3, verified exactly, and the level is what the stored multipliers give."""
    key = "rho" if "energy" in overrides[1] else "lambda"
    res = _design(*overrides, "design.objective=max-disturbance", f"disturbance.{key}={scalar}")
    d = res.problem.disturbance
    assert d is not None and d.level == pytest.approx(ref, rel=1e-3)
    sec = res.certificate["disturbance"]
    if d.kind == "energy":
        assert d.level <= (1 - sec["rho"]) / sec["kappa"]
    else:
        assert d.level <= np.sqrt(sec["lambda"] / sec["nu"])
    assert res.certificate["problem"]["disturbance"][d.kind] == d.level


@pytest.mark.parametrize("index", [0, 2], ids=["energy E=B", "amplitude E=B"])
def test_reference_levels_searched(index):
    """Without a scalar the search finds the level (each probe a verified design)."""
    overrides, ref, _ = REFERENCES[index]
    res = _design(*overrides, "design.objective=max-disturbance")
    d = res.problem.disturbance
    assert d is not None and d.level == pytest.approx(ref, rel=1e-3)
    search = res.certificate["search"]
    assert search["scalar"] == d.scalar_name and len(search["probes"]) > 10
    assert d.scalar == search["best"]


def _theorem4_numbers(c: dict) -> tuple[np.ndarray, ...]:
    """P, K, G and T of a Theorem 4 certificate, as arrays."""
    keys = [("barrier", "P"), ("controller", "K"), ("multipliers", "G"), ("multipliers", "T")]
    return tuple(np.array(c[s][k]) for s, k in keys)


def test_the_lmis_rebuilt_from_the_certificate():
    """(26-E) and I ⊆ E(P, 1 - kappa delta) from the stored numbers with numpy alone."""
    res = _design(REFERENCES[0][0][0], "disturbance.energy=0.06", "disturbance.rho=0.4")
    c = res.certificate
    P, K, G, T = _theorem4_numbers(c)
    kappa = c["disturbance"]["kappa"]
    pr = res.problem
    A, B = pr.A[0], pr.B[0]
    E = B
    Acl = A + B @ K
    M = np.block(
        [
            [Acl.T @ P + P @ Acl, P @ B - G.T @ T, P @ E],
            [B.T @ P - T @ G, -2 * T, np.zeros((2, 2))],
            [E.T @ P, np.zeros((2, 2)), -kappa * np.eye(2)],
        ]
    )
    assert np.linalg.eigvalsh((M + M.T) / 2).max() < 0
    level = 1 - kappa * 0.06
    assert level >= 0.4 - 1e-9
    assert np.linalg.eigvalsh(level * pr.H - pr.h * P).min() >= -1e-12  # I ⊆ E(P, level)
    assert np.linalg.eigvalsh(P - pr.S / pr.s).min() >= -1e-12  # B ⊆ S


def test_amplitude_lmi_rebuilt_from_the_certificate():
    res = _design(*REFERENCES[2][0], "disturbance.lambda=0.2")
    c = res.certificate
    P, K, G, T = _theorem4_numbers(c)
    lam, nu = c["disturbance"]["lambda"], c["disturbance"]["nu"]
    assert lam - nu * 0.01**2 >= 0
    A, B = res.problem.A[0], res.problem.B[0]
    Acl = A + B @ K
    M = np.block(
        [
            [Acl.T @ P + P @ Acl + lam * P, P @ B - G.T @ T, P @ B],
            [B.T @ P - T @ G, -2 * T, np.zeros((2, 2))],
            [B.T @ P, np.zeros((2, 2)), -nu * np.eye(2)],
        ]
    )
    assert np.linalg.eigvalsh((M + M.T) / 2).max() < 0


def test_verify_rejects_a_level_the_numbers_do_not_certify():
    res = _design(REFERENCES[0][0][0], "disturbance.energy=0.05", "disturbance.rho=0.4")
    cert = json.loads(json.dumps(res.certificate))
    cert["problem"]["disturbance"]["energy"] = 0.5  # kappa delta > 1
    rep = lmisafe.verify_certificate(cert, exact=True)
    assert not rep.valid
    assert any("kappa delta" in r.name and not r.ok for r in rep.results)
    cert = json.loads(json.dumps(res.certificate))
    cert["disturbance"]["kappa"] = 1e-3  # (26-E) fails
    rep = lmisafe.verify_certificate(cert, exact=True)
    assert not rep.valid and any(r.name.startswith("(26-E)") and not r.ok for r in rep.results)


def test_the_claim_names_the_class_and_level():
    res = _design(REFERENCES[0][0][0], "disturbance.energy=0.05", "disturbance.rho=0.4")
    claim = lmisafe.verify_certificate(res.certificate).certified
    assert "energy ∫w'w ≤ δ = 0.05" in claim and "E_i = B_i" in claim
    res = _design(*REFERENCES[3][0], "disturbance.lambda=0.2")
    claim = lmisafe.verify_certificate(res.certificate).certified
    assert "w̄ = 0.01" in claim and "through E" in claim


# --------------------------------------------------------------------------- other objectives


def test_max_h_under_a_given_disturbance():
    """max-h at a given delta: below the undisturbed max-h, and at the reference delta the
    reference h = 0.16 (to the search's resolution) is certified."""
    plain = _design("design.objective=max-h").problem.h
    res = _design(REFERENCES[0][0][0], "disturbance.energy=0.08", "design.objective=max-h")
    assert 0.16 * (1 - 1e-2) <= res.problem.h < plain
    assert res.problem.disturbance is not None and res.problem.disturbance.level == 0.08


def test_max_trace_at_a_level_and_beyond_it():
    ok = _design(REFERENCES[0][0][0], "disturbance.energy=0.05")
    assert ok.certificate["objective"] == "max-trace"
    assert ok.certificate["search"]["scored_by"] == "max-disturbance"
    pr = lmisafe.load_problem(EX1, [*EXACT, REFERENCES[0][0][0], "disturbance.energy=0.1"])
    res = lmisafe.design(pr)  # above the largest level: no probe verifies, and no proof
    assert res.status == "undecided" and res.infeasibility is None, res.message


def test_given_gain_analysis():
    """theorem4-analysis with the gain of a disturbance design keeps its level."""
    res = _design(
        REFERENCES[0][0][0],
        "disturbance.energy=0.05",
        "disturbance.rho=0.3961",
        "design.objective=max-disturbance",
    )
    K = res.certificate["controller"]["K"]
    ana = _design(
        REFERENCES[0][0][0],
        "disturbance.energy=0.05",
        "disturbance.rho=0.3961",
        "design.objective=max-disturbance",
        "design.method=theorem4-analysis",
        f"controller.K={json.dumps(K)}",
    )
    assert ana.problem.disturbance.level == pytest.approx(res.problem.disturbance.level, rel=1e-3)


def test_cli_design_verify_and_sweep(tmp_path):
    out = tmp_path / "c.json"
    args = ["design", EX1, "--set", "design.formulation=exact", "--set", "disturbance.E=input"]
    args += ["--set", "disturbance.energy=0.05", "--set", "disturbance.rho=0.4"]
    args += ["--set", "design.objective=max-disturbance", "--out", str(out)]
    r = runner.invoke(app, args)
    assert r.exit_code == 0, r.output
    cert = json.loads(out.read_text())
    assert cert["problem"]["disturbance"]["energy"] == pytest.approx(0.0811, rel=1e-3)
    r = runner.invoke(app, ["verify", str(out), "--exact", "-q"])
    assert r.exit_code == 0, r.output


# --------------------------------------------------------------------------- simulate


@pytest.mark.parametrize("index", [0, 2], ids=["energy", "amplitude"])
def test_adversarial_simulation_stays_in_S_and_B(index):
    from lmisafe.studies.simulate import simulate
    from lmisafe.studies.trajectories import closed_loop_from_certificate

    overrides, _, scalar = REFERENCES[index]
    key = "rho" if index == 0 else "lambda"
    res = _design(*overrides, "design.objective=max-disturbance", f"disturbance.{key}={scalar}")
    loop = closed_loop_from_certificate(res.certificate)
    rep = simulate(loop, samples=2, t_final=10.0)
    attacked = [r for r in rep.runs if "along E'Px" in r.label]
    assert attacked and any("constant" in r.label for r in rep.runs)
    assert rep.safe and max(r.max_barrier_level for r in rep.runs) <= 1 + 1e-6
    if index == 2:  # the gradient attack at the bound pushes V close to the barrier
        assert max(r.max_barrier_level for r in attacked) > 0.5


@pytest.mark.parametrize(
    "overrides",
    [
        ["disturbance.E=input", "disturbance.energy=0.05", "disturbance.rho=0.4774"],
        ["disturbance.E=input", "disturbance.amplitude=0.1", "disturbance.lambda=0.2242"],
    ],
    ids=["energy", "amplitude"],
)
def test_pd_sector_at_least_as_good_on_example2(overrides):
    """pd-sector's feasible set contains Theorem 4's at the same scalar (Z_i = Z): its level
    is at least Theorem 4's on the eight-vertex Example 2 (both verified exactly)."""
    levels = {}
    for m in ("theorem4", "pd-sector"):
        pr = lmisafe.load_problem(
            "problems/example2.yaml",
            [*EXACT, *overrides, "design.objective=max-disturbance", f"design.method={m}"],
        )
        res = lmisafe.design(pr)
        assert res.feasible and lmisafe.verify_certificate(res.certificate, exact=True).valid
        levels[m] = res.problem.disturbance.level
    assert levels["pd-sector"] >= levels["theorem4"] * (1 - 1e-6)
    assert levels["theorem4"] > 0


# --------------------------------------------------------------------------- discrete time


def _zoh_level(step: float, overrides: list[str], key: str, scalar: float) -> float:
    from lmisafe.model.discretize import discretize

    pr = lmisafe.load_problem(EX1, [*EXACT, *overrides, "design.objective=max-disturbance"])
    data, _ = discretize(pr, step)
    data["disturbance"][key] = scalar
    res = lmisafe.design(lmisafe.problem_from_dict(data))
    assert res.feasible and res.certificate is not None, res.message
    assert res.certificate["method"] == "dt-theorem4"
    rep = lmisafe.verify_certificate(res.certificate, exact=True)
    assert rep.valid and ("Σ_k w_k'w_k" in rep.certified) == (key == "rho")
    assert "x+ = A x + B sat(Kx) + E w" in rep.certified
    assert res.problem.disturbance is not None
    return res.problem.disturbance.level


def test_discrete_energy_converges_to_the_continuous_level():
    """Example 1 by ZOH (E = input, w held): sum_k w_k'w_k <= delta_d with delta_d T -> the
    continuous delta = 0.08110 as T -> 0 (O(T): 0.0790 at T = 0.05, 0.0807 at 0.01)."""
    ov = ["disturbance.E=input", "disturbance.energy=0.01"]
    d05 = _zoh_level(0.05, ov, "rho", 0.3961) * 0.05
    d01 = _zoh_level(0.01, ov, "rho", 0.3961) * 0.01
    assert d05 < d01 <= 0.0811162 * (1 + 1e-4)
    assert d05 == pytest.approx(0.0811, rel=0.03) and d01 == pytest.approx(0.0811, rel=0.006)


def test_discrete_amplitude_converges_to_the_continuous_level():
    """The amplitude needs no scaling (lambda_d ~ lambda T per step): wbar_d -> 0.10952."""
    ov = ["disturbance.E=input", "disturbance.amplitude=0.01", "initial.h=0.5"]
    assert _zoh_level(0.05, ov, "lambda", 0.218 * 0.05) == pytest.approx(0.10952, rel=1e-3)


def test_discretize_refuses_a_matrix_E_over_several_vertices():
    from lmisafe.model.discretize import discretize

    pr = lmisafe.load_problem(
        "problems/example2.yaml", [*EXACT, "disturbance.E=[[0], [1]]", "disturbance.energy=1"]
    )
    with pytest.raises(InputError) as e:
        discretize(pr, 0.05)
    assert e.value.field == "disturbance.E"


# --------------------------------------------------------------------------- L2 gain

PERF = "performance={Cz: [[1, 0]], Dz: [[0, 0]]}"


def test_min_l2_gain_requirements():
    with pytest.raises(InputError) as e:
        lmisafe.load_problem(
            EX1,
            [
                *EXACT,
                "disturbance.E=input",
                "disturbance.energy=0.01",
                "design.objective=min-l2-gain",
            ],
        )
    assert e.value.field == "performance"
    with pytest.raises(InputError) as e:
        lmisafe.load_problem(
            EX1, [*EXACT, "disturbance.E=input", "disturbance.amplitude=0.1", PERF]
        )
    assert e.value.field == "disturbance"
    with pytest.raises(InputError) as e:
        lmisafe.load_problem(
            EX1,
            [
                *EXACT,
                "disturbance.E=input",
                "disturbance.energy=1",
                "performance={Cz: [[1, 0, 0]]}",
            ],
        )
    assert e.value.field == "performance.Cz"


def test_min_l2_gain_from_the_origin_bounds_the_linear_gain_and_a_simulation():
    """x(0) = 0 (h = 1e-9), delta = 0.05, z = x1: the certified gamma is at least the H-inf
    norm of the unsaturated loop with the certified K (small w never saturates), and an
    adversarial w of energy delta gives int z'z <= gamma^2 delta."""
    from lmisafe.studies.trajectories import integrate_disturbed

    res = _design(
        "disturbance.E=input",
        "disturbance.energy=0.05",
        "initial.h=1e-9",
        "disturbance.rho=0.5",
        PERF,
        "design.objective=min-l2-gain",
    )
    c = res.certificate
    kappa = c["disturbance"]["kappa"]
    gamma = np.sqrt(kappa)
    assert c["disturbance"]["gamma"] == pytest.approx(gamma)
    claim = lmisafe.verify_certificate(c).certified
    assert "L2 gain" in claim and "gamma = sqrt(kappa)" in claim
    pr = res.problem
    A, B = pr.A[0], pr.B[0]
    K, P = np.array(c["controller"]["K"]), np.array(c["barrier"]["P"])
    Acl = A + B @ K
    Cz = np.array([[1.0, 0.0]])
    peak = max(
        np.linalg.svd(Cz @ np.linalg.solve(1j * wf * np.eye(2) - Acl, B), compute_uv=False)[0]
        for wf in np.concatenate([[0.0], np.geomspace(1e-3, 1e3, 400)])
    )
    assert 0 < peak <= gamma * (1 + 1e-6)
    for tau in (0.5, 2.0):
        size = np.sqrt(0.05 / tau)

        def law(t, x, tau=tau, size=size):
            if t >= tau:
                return np.zeros(2)
            g = B.T @ P @ x
            n = np.linalg.norm(g)
            return g * size / n if n > 0 else np.full(2, size / np.sqrt(2))

        tr = integrate_disturbed(A, B, B, K, pr.u_max, np.zeros(2), 30.0, law, breaks=(tau,))
        z2 = tr.x[:, 0] ** 2
        assert np.trapezoid(z2, tr.t) <= kappa * 0.05
        assert (tr.x @ P * tr.x).sum(axis=1).max() <= 1 + 1e-6


def test_min_l2_gain_searched_at_a_given_energy():
    res = _design(
        "disturbance.E=input", "disturbance.energy=0.02", PERF, "design.objective=min-l2-gain"
    )
    gamma = res.certificate["disturbance"]["gamma"]
    assert 2.5 < gamma < 3.2  # 2.90 (rho searched; the gamma from x(0) = 0 is 2.90 too)
    assert res.certificate["search"]["scored_by"] == "min-l2-gain"


def test_certificates_validate_against_the_shipped_schema():
    import jsonschema

    from lmisafe.checking.schema import certificate_schema

    res = _design(
        "disturbance.E=input",
        "disturbance.energy=0.02",
        "disturbance.rho=0.8",
        PERF,
        "design.objective=min-l2-gain",
    )
    jsonschema.validate(json.loads(json.dumps(res.certificate)), certificate_schema())


@pytest.mark.parametrize("kind", ["energy", "amplitude"])
def test_discrete_adversarial_simulation(kind):
    from lmisafe.model.discretize import discretize
    from lmisafe.studies.simulate import simulate
    from lmisafe.studies.trajectories import closed_loop_from_certificate

    ov = ["disturbance.E=input", f"disturbance.{kind}=0.01"]
    ov += ["initial.h=0.5"] if kind == "amplitude" else []
    pr = lmisafe.load_problem(EX1, [*EXACT, *ov, "design.objective=max-disturbance"])
    data, _ = discretize(pr, 0.05)
    data["disturbance"]["rho" if kind == "energy" else "lambda"] = (
        0.3961 if kind == "energy" else 0.218 * 0.05
    )
    res = lmisafe.design(lmisafe.problem_from_dict(data))
    assert res.feasible, res.message
    rep = simulate(closed_loop_from_certificate(res.certificate), samples=2, steps=300)
    attacked = [r for r in rep.runs if "along E'Px" in r.label]
    assert attacked and rep.safe
    assert max(r.max_barrier_level for r in rep.runs) <= 1 + 1e-9


def test_compare_keeps_the_methods_that_take_the_disturbance():
    args = ["compare", EX1, "--set", "design.formulation=exact", "--set", "disturbance.E=input"]
    args += ["--set", "disturbance.energy=0.05", "--set", "disturbance.rho=0.4"]
    r = runner.invoke(app, args)
    assert r.exit_code == 0, r.output
    assert "pd-sector" in r.output and "feasible" in r.output
    assert (
        "pd-dilated" not in r.output and "corollary5" not in r.output and "failed" not in r.output
    )
