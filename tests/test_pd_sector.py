"""``pd-sector`` (lmisafe/methods/pd_sector.py): Theorem 4 with a vertex-dependent sector
matrix G(alpha) = sum_i alpha_i G_i and one common W (issue 17, part 1).

Beyond the verifier (float and exact), every claim of the certificate is re-checked here by
means that share nothing with the conditions: eigenvalues of the sector matrix at sampled
alpha (vertices, edges, random points of the simplex), the sector inequality (9) and the
decrease of x'Px at sampled states of the boundary of B, lmisafe's saturated simulation from
the boundaries of I and of B, and a switching-alpha attack integrated by a plain RK4.
"""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest
from simplex import sample_alphas
from typer.testing import CliRunner

import lmisafe
from lmisafe.cli.app import app
from lmisafe.methods import get_method
from lmisafe.methods.loading import problem_from_dict
from lmisafe.studies.simulate import SAFE_TOL, simulate
from lmisafe.studies.trajectories import closed_loop_from_certificate

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"
METHOD = "pd-sector"
#: Two max-h answers that the LMIs say are ordered may differ by solver noise and by the
#: 6-digit rounding down of the certified level (relative).
NOISE = 1e-5
#: The sector matrix must be negative definite with at least this margin (its vertex values
#: are imposed with the design margin 1e-6 in W-coordinates; numpy's eigvalsh error on these
#: 3x3 matrices of norm ~10 is ~1e-14).
EIG_TOL = 1e-9


def _load(name: str, method: str, objective: str = "max-h") -> lmisafe.Problem:
    sets = [f"design.method={method}", "design.formulation=exact", f"design.objective={objective}"]
    return lmisafe.load_problem(PROBLEMS / name, sets)


def _max_h(problem: lmisafe.Problem) -> tuple[float | None, dict | None]:
    res = lmisafe.design(problem)
    if not res.feasible:
        return None, None
    cert = res.certificate
    assert cert is not None and lmisafe.verify_certificate(cert).valid
    return float(cert["problem"]["initial"]["h"]), cert


@pytest.fixture(scope="module")
def ex2() -> dict:
    _, cert = _max_h(_load("example2.yaml", METHOD))
    assert cert is not None
    return cert


def _arrays(cert: dict) -> dict:
    pr = cert["problem"]
    verts = pr["system"]["vertices"]
    return {
        "A": [np.array(v["A"], dtype=float) for v in verts],
        "B": [np.array(v["B"], dtype=float) for v in verts],
        "K": np.array(cert["controller"]["K"], dtype=float),
        "P": np.array(cert["barrier"]["P"], dtype=float),
        "p": float(cert["barrier"]["p"]),
        "G": [np.array(g, dtype=float) for g in cert["multipliers"]["G_vertices"]],
        "T": np.array(cert["multipliers"]["T"], dtype=float),
        "u": np.array(pr["saturation"]["u_max"], dtype=float),
        "S": np.array(pr["safe"]["S"], dtype=float),
        "s": float(pr["safe"]["s"]),
    }


# --------------------------------------------------------------------------- the targets


def test_example2_max_h_and_the_exact_verifier(ex2):
    h = ex2["problem"]["initial"]["h"]
    assert h >= 0.775  # Theorem 4 (exact) certifies 0.503 here
    assert ex2["method"] == METHOD and ex2["formulation"] == "exact"
    assert len(ex2["multipliers"]["G_vertices"]) == 8
    assert lmisafe.verify_certificate(ex2).valid
    assert lmisafe.verify_certificate(ex2, exact=True).valid
    h4, _ = _max_h(_load("example2.yaml", "theorem4"))
    assert h4 is not None and h4 < 0.51 < h


def test_example1_reaches_the_ellipsoid_limit():
    h, cert = _max_h(_load("example1.yaml", METHOD))
    assert h is not None and h >= 0.692
    assert cert is not None and lmisafe.verify_certificate(cert, exact=True).valid


def test_paper_formulation_certifies_and_contains_theorem4():
    """The paper's (22)-(25) with sigma1 = 1 fixed and p < 1: verified exactly (with its
    sigma1, sigma2), never worse than Theorem 4 in the same formulation (max-trace)."""
    out = {}
    for method in ("theorem4", METHOD):
        sets = [f"design.method={method}", "design.formulation=paper"]
        res = lmisafe.design(lmisafe.load_problem(PROBLEMS / "example2.yaml", sets))
        assert res.feasible and res.certificate is not None, res.message
        cert = res.certificate
        assert lmisafe.verify_certificate(cert, exact=True).valid
        out[method] = float(np.trace(np.linalg.inv(np.array(cert["barrier"]["P"]))))
        if method == METHOD:
            assert cert["formulation"] == "paper" and 0 < cert["barrier"]["p"] < 1
            assert {"sigma1", "sigma2", "G_vertices", "T"} <= set(cert["multipliers"])
    assert out[METHOD] >= out["theorem4"] * (1 - NOISE)


def test_registry_entry():
    m = get_method(METHOD)
    assert m.default_rank is None and set(m.formulations) == {"paper", "exact"}
    assert m.gain == "designs" and m.saturation == "uses"
    assert "time-varying" in m.certified_for("paper", 2)
    for form in ("paper", "exact"):
        assert m.monotone_in("initial.h", form)[0] == "decreasing"
        assert m.monotone_in("safe.s", form)[0] == "increasing"
        assert m.monotone_in("saturation.u_max[0]", form)[0] == "increasing"
    pr = _load("example2.yaml", METHOD)
    m_vars, cones = m.solver_size(pr)  # type: ignore[misc]
    assert cones.count(3) == 8 + 8  # (26) per vertex (n_x + n_u = 3), (27) per vertex (n_x + 1)
    assert m_vars > 8 * 2


# --------------------------------------------------------------------------- never worse


def _random_data(seed: int) -> dict:
    """A small random saturated polytopic co-design (n 2-3, 1-2 inputs, 2-3 vertices)."""
    rng = np.random.default_rng(2000 + seed)
    n, nu, N = int(rng.integers(2, 4)), int(rng.integers(1, 3)), int(rng.integers(2, 4))
    A0 = rng.normal(size=(n, n)) + 0.3 * np.eye(n)
    B0 = rng.normal(size=(n, nu))
    verts = [
        {
            "A": (A0 + 0.3 * rng.normal(size=(n, n))).tolist(),
            "B": (B0 + 0.3 * rng.normal(size=(n, nu))).tolist(),
        }
        for _ in range(N)
    ]
    M = rng.normal(size=(n, n))
    G = rng.normal(size=(n, n))
    return {
        "name": f"random{seed}",
        "system": {"vertices": verts},
        "saturation": {"u_max": rng.uniform(0.3, 2.0, size=nu).tolist()},
        "initial": {"H": (G @ G.T + np.eye(n)).tolist(), "h": 0.01},
        "safe": {"S": (M @ M.T + 0.5 * np.eye(n)).tolist(), "s": 1.0},
        "design": {"formulation": "exact", "objective": "max-h"},
        "solver": {"fallback": False},
    }


def _pair(data: dict) -> tuple[float | None, float | None]:
    out = []
    for method in ("theorem4", METHOD):
        d = copy.deepcopy(data)
        d["design"]["method"] = method
        out.append(_max_h(problem_from_dict(d, source=d["name"]))[0])
    return out[0], out[1]


@pytest.mark.parametrize(
    "name", ["example1.yaml", "example2.yaml", "example2-parametric.yaml", "random"]
)
def test_never_worse_than_theorem4(name):
    """Theorem 4's exact feasible set is the slice Z_i = Z of this one."""
    if name == "random":
        cases = [_random_data(seed) for seed in range(6)]
    else:
        cases = [lmisafe.load_problem(PROBLEMS / name).to_dict()]
        cases[0]["design"] = {"formulation": "exact", "objective": "max-h"}
    compared = 0
    for data in cases:
        h4, hp = _pair(data)
        if h4 is None:
            continue
        assert hp is not None, data["name"]
        assert hp >= h4 * (1 - NOISE), (data["name"], h4, hp)
        compared += 1
    assert compared >= (3 if name == "random" else 1)


# --------------------------------------------------------------------------- independent


def test_sector_matrix_is_negative_definite_at_sampled_alpha(ex2):
    """M(alpha) = [[A_cl'P + P A_cl, P B - G'T], [*, -2T]] with A(alpha), B(alpha) and
    G(alpha) = sum_i alpha_i G_i, and B ⊆ D_u(G(alpha)): max over B of |(K - G(alpha))_j x|
    = sqrt(p c P^-1 c') < mu_0(j)."""
    v = _arrays(ex2)
    P, K, T, p = v["P"], v["K"], v["T"], v["p"]
    Pinv = np.linalg.inv(P)
    worst, worst_du = -np.inf, -np.inf
    for a in sample_alphas(len(v["A"]), np.random.default_rng(0)):
        A = sum(ai * Ai for ai, Ai in zip(a, v["A"], strict=True))
        B = sum(ai * Bi for ai, Bi in zip(a, v["B"], strict=True))
        G = sum(ai * Gi for ai, Gi in zip(a, v["G"], strict=True))
        Acl = A + B @ K
        off = P @ B - G.T @ T
        M = np.block([[Acl.T @ P + P @ Acl, off], [off.T, -2 * T]])
        worst = max(worst, float(np.linalg.eigvalsh((M + M.T) / 2).max()))
        for j in range(K.shape[0]):
            c = (K - G)[j]
            worst_du = max(worst_du, float(np.sqrt(p * c @ Pinv @ c)) - v["u"][j])
    assert worst < -EIG_TOL
    assert worst_du < 0


def test_sector_inequality_and_decrease_on_the_boundary_of_B(ex2):
    """At states x on the boundary of B and alpha sampled: Psi = sat(Kx) - Kx satisfies (9)
    with G(alpha), and d/dt x'Px = 2 x'P(A(alpha) x + B(alpha) sat(Kx)) < 0."""
    v = _arrays(ex2)
    P, K, T, u = v["P"], v["K"], v["T"], v["u"]
    rng = np.random.default_rng(1)
    L = np.linalg.cholesky(np.linalg.inv(P))  # x = L z, |z| = 1 on the boundary of E(P, 1)
    th = np.linspace(0, 2 * np.pi, 360, endpoint=False)
    X = (L @ np.vstack([np.cos(th), np.sin(th)])).T
    for a in sample_alphas(len(v["A"]), rng):
        A = sum(ai * Ai for ai, Ai in zip(a, v["A"], strict=True))
        B = sum(ai * Bi for ai, Bi in zip(a, v["B"], strict=True))
        G = sum(ai * Gi for ai, Gi in zip(a, v["G"], strict=True))
        U = X @ K.T
        Psi = np.clip(U, -u, u) - U
        sector = np.einsum("ij,jk,ik->i", Psi, T, Psi + X @ G.T)
        assert sector.max() <= 1e-12
        dV = 2 * np.einsum("ij,jk,ik->i", X, P, X @ A.T + np.clip(U, -u, u) @ B.T)
        assert dV.max() < 0


def test_saturated_simulation_from_the_boundaries_stays_in_S(ex2):
    loop = closed_loop_from_certificate(ex2)
    rep = simulate(loop, samples=3, alpha="both", t_final=6.0, seed=3)
    assert rep.safe and rep.return_code == 0 and not rep.violations
    assert rep.max_barrier_level <= 1.0 + SAFE_TOL
    assert {r.start[0] for r in rep.runs} == {"B", "I"}  # and the worst-case starts


def test_switching_alpha_attack_stays_in_B(ex2):
    """Time-varying alpha(t): at every RK4 step each trajectory takes the vertex that makes
    x'Px grow fastest (a greedy switching attack); from the boundary of B it never leaves B
    (common W: the claim holds for time-varying alpha)."""
    v = _arrays(ex2)
    P, K, u = v["P"], v["K"], v["u"]
    As, Bs = np.array(v["A"]), np.array(v["B"])
    L = np.linalg.cholesky(np.linalg.inv(P))
    th = np.linspace(0, 2 * np.pi, 48, endpoint=False)
    X = (L @ np.vstack([np.cos(th), np.sin(th)])).T * (1 - 1e-9)

    def fields(Z: np.ndarray) -> np.ndarray:  # (N, m, n): every vertex's field at every state
        Us = np.clip(Z @ K.T, -u, u)
        return np.einsum("vij,mj->vmi", As, Z) + np.einsum("vij,mj->vmi", Bs, Us)

    dt, idx = 2e-3, np.arange(len(X))
    level = 0.0
    for _ in range(1500):
        F = fields(X)
        grow = np.einsum("mi,ij,vmj->vm", X, P, F)
        k = np.argmax(grow, axis=0)  # the worst vertex for each state, frozen over the step

        def f(Z: np.ndarray, k: np.ndarray = k) -> np.ndarray:
            return fields(Z)[k, idx]

        k1 = F[k, idx]
        k2 = f(X + dt / 2 * k1)
        k3 = f(X + dt / 2 * k2)
        k4 = f(X + dt * k3)
        X = X + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        level = max(level, float(np.einsum("mi,ij,mj->m", X, P, X).max()))
    assert level <= 1.0 + 1e-7
    safe = np.einsum("mi,ij,mj->m", X, v["S"] / v["s"], X)
    assert safe.max() < 1.0


# --------------------------------------------------------------------------- tampering


@pytest.mark.parametrize("exact", [False, True])
def test_tampered_G_i_is_rejected(ex2, exact):
    bad = copy.deepcopy(ex2)
    G = np.array(bad["multipliers"]["G_vertices"][2])
    bad["multipliers"]["G_vertices"][2] = (G + 0.5).tolist()
    rep = lmisafe.verify_certificate(bad, exact=exact)
    assert not rep.valid
    assert any("vertex 3" in r.name for r in rep.failures)
    # a multiplier dropped (a list of N - 1) is malformed, not valid
    short = copy.deepcopy(ex2)
    del short["multipliers"]["G_vertices"][0]
    with pytest.raises(lmisafe.InputError):
        lmisafe.verify_certificate(short, exact=exact)


# --------------------------------------------------------------------------- the CLI


def test_cli_design_and_exact_verify(tmp_path):
    out = tmp_path / "x.json"
    runner = CliRunner()
    args = ["design", str(PROBLEMS / "example2.yaml"), "--set", f"design.method={METHOD}"]
    args += ["--set", "design.formulation=exact", "--set", "design.objective=max-h"]
    r = runner.invoke(app, [*args, "--out", str(out)])
    assert r.exit_code == 0, (r.output[-800:], r.exception)
    cert = json.loads(out.read_text())
    assert cert["method"] == METHOD and cert["problem"]["initial"]["h"] >= 0.775
    r = runner.invoke(app, ["verify", str(out), "--exact"])
    assert r.exit_code == 0, (r.output[-800:], r.exception)
    assert "proved exactly" in r.output
