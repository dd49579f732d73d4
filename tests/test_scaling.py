"""Balanced coordinates (:mod:`lmisafe.methods.scaling`): verdicts and optima do not depend on
the units of the states and inputs.

* every declared rule (``Field.units``) and the problem's data round-trip: scaled, then
  mapped back, is the identity;
* Example 1 in units 10^6 smaller and 10^4 larger (x' = c x, u' = c u) gets a verified
  certificate (theorem4 with both formulations, corollary5), the one the bundled units get;
* hypothesis: random small problems under random diagonal and general changes of state units
  (10^-8 ... 10^8) and of input units keep their verdict (a verified certificate or none),
  and their optimum measured in the original coordinates agrees to 1e-3;
* the bundled (already balanced) problems are solved with the identity scaling; a sweep keeps
  its formulation's scaling and still re-solves one compiled program.

A change of units x' = C x, u' = diag(d) u maps the data as A' = C A C^-1, B' = C B diag(d)^-1,
H' = C^-T H C^-1, S' = C^-T S C^-1 (h, s unchanged), mu_0' = d mu_0, K' = diag(d) K C^-1,
and a certificate back as P = C' P' C.
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
import pytest
from conftest import PROBLEMS
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import lmisafe
from lmisafe.checking.verify import verify_certificate
from lmisafe.methods import all_methods
from lmisafe.methods.loading import problem_from_dict
from lmisafe.methods.scaling import Scaling, balance, scaling_from_dict, unit_rules
from lmisafe.studies.pipeline import build_formulation

PROPS = settings(
    max_examples=12,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)


def _random_scaling(rng: np.random.Generator, n: int, nu: int) -> Scaling:
    T = rng.standard_normal((n, n)) + 3 * np.eye(n)
    d = 10.0 ** rng.uniform(-6, 6, nu)
    return Scaling(T, np.linalg.inv(T), d, "random")


def _shape(shape: tuple[Any, ...], dims: dict[str, int]) -> tuple[int, ...]:
    return tuple(dims[s] if isinstance(s, str) else s for s in shape)


def in_units(data: dict[str, Any], C: np.ndarray, d: np.ndarray) -> dict[str, Any]:
    """The same plant in state units x' = C x and input units u' = diag(d) u."""
    out = copy.deepcopy(data)
    Ci = np.linalg.inv(C)
    verts = out["system"]["vertices"]
    out["system"] = {
        "vertices": [
            {"A": (C @ np.array(v["A"]) @ Ci).tolist(), "B": (C @ np.array(v["B"]) / d).tolist()}
            for v in verts
        ]
    }
    for sec, key in (("initial", "H"), ("safe", "S")):
        M = Ci.T @ np.array(out[sec][key]) @ Ci
        out[sec][key] = ((M + M.T) / 2).tolist()
    if "saturation" in out:
        out["saturation"]["u_max"] = (d * np.array(out["saturation"]["u_max"])).tolist()
    if "controller" in out:
        out["controller"]["K"] = (np.diag(d) @ np.array(out["controller"]["K"]) @ Ci).tolist()
    if np.all(d == d[0]):
        design = out.setdefault("design", {})
        design["input_bound"] = float(d[0]) * float(design.get("input_bound", 10.0))
    return out


def barrier_in(cert: dict[str, Any], C: np.ndarray) -> tuple[np.ndarray, float]:
    """(P, p) of a certificate in units x' = C x, mapped to the original units."""
    b = cert["barrier"]
    P = np.array(b["V"] if "V" in b else b["P"], dtype=float)
    return C.T @ P @ C, float(b["p"])


def trace_b(P: np.ndarray, p: float) -> float:
    """trace (P/p)^-1: the size of B = E(P, p)."""
    return float(p * np.trace(np.linalg.inv(P)))


def _data(name: str, *overrides: str) -> dict[str, Any]:
    d = lmisafe.load_problem(PROBLEMS / name, list(overrides)).to_dict()
    d["system"] = {"vertices": d["system"]["vertices"]}  # explicit vertices only
    return d


# --------------------------------------------------------------------------- the rules


def test_every_declared_rule_round_trips() -> None:
    rng = np.random.default_rng(1)
    n, nu, N = 3, 2, 2
    dims = {"nx": n, "nu": nu, "N": N, "ny": 1, "J": 2}
    sc = _random_scaling(rng, n, nu)
    seen = 0
    for method in all_methods():
        for formulation in method.formulations:
            for path, f in unit_rules(method, formulation).items():
                assert f.units is not None, f"{method.name} {path}: no units declared"
                shape = _shape(f.shape, dims)
                v = rng.standard_normal(shape) if shape else float(rng.standard_normal())
                back = sc.to_user(sc.to_balanced(v, f.units), f.units)
                np.testing.assert_allclose(back, v, rtol=1e-9, atol=1e-9, err_msg=path)
                seen += 1
    assert seen > 20


def test_the_rules_are_the_derived_ones() -> None:
    rng = np.random.default_rng(2)
    sc = _random_scaling(rng, 2, 2)
    T, D = sc.T, np.diag(sc.d)
    Ti, Di = np.linalg.inv(T), np.linalg.inv(D)
    M = rng.standard_normal((2, 2))
    np.testing.assert_allclose(sc.to_user(M, ("x*", "x*")), Ti.T @ M @ Ti)  # P
    np.testing.assert_allclose(sc.to_user(M, ("x", "x")), T @ M @ T.T)  # W
    np.testing.assert_allclose(sc.to_user(M, ("u", "x*")), D @ M @ Ti)  # K, G
    np.testing.assert_allclose(sc.to_user(M, ("u", "x")), D @ M @ T.T)  # R, Z
    np.testing.assert_allclose(sc.to_user(M, ("u*", "u*")), Di @ M @ Di)  # T_s
    np.testing.assert_allclose(sc.to_user(M, ("u", "u")), D @ M @ D)  # Y
    assert sc.to_user(0.5, ()) == 0.5


def test_problem_data_round_trip_and_congruence() -> None:
    """Scaled data are the derived ones, and the (26) matrix is mapped by a congruence."""
    rng = np.random.default_rng(3)
    prob = lmisafe.load_problem(PROBLEMS / "example1.yaml")
    sc = _random_scaling(rng, 2, 2)
    q = sc.scale(prob)
    T, D = sc.T, np.diag(sc.d)
    Ti = np.linalg.inv(T)
    np.testing.assert_allclose(q.A[0], Ti @ prob.A[0] @ T)
    np.testing.assert_allclose(q.B[0], Ti @ prob.B[0] @ D)
    np.testing.assert_allclose(q.H, T.T @ prob.H @ T)
    np.testing.assert_allclose(q.S, T.T @ prob.S @ T)
    np.testing.assert_allclose(q.u_max, prob.u_max / sc.d)
    assert (q.h, q.s) == (prob.h, prob.s)
    back = sc.to_user(q.A[0], ("x", "x*"))
    np.testing.assert_allclose(back, prob.A[0], atol=1e-12)
    # (26) in user variables vs balanced: C'MC with C = diag(T^-T, D^-1)
    W, R, Z = rng.standard_normal((3, 2, 2))
    W = W @ W.T + np.eye(2)
    Y = np.diag(rng.uniform(1, 2, 2))
    A, B = prob.A[0], prob.B[0]

    def m26(A: Any, B: Any, W: Any, R: Any, Z: Any, Y: Any) -> np.ndarray:
        return np.block([[W @ A.T + R.T @ B.T + A @ W + B @ R, B @ Y - Z.T], [Y @ B.T - Z, -2 * Y]])

    bal = {k: sc.to_balanced(v, u) for k, v, u in (("W", W, ("x", "x")), ("R", R, ("u", "x")))}
    Zb, Yb = sc.to_balanced(Z, ("u", "x")), sc.to_balanced(Y, ("u", "u"))
    C = np.block([[Ti.T, np.zeros((2, 2))], [np.zeros((2, 2)), np.linalg.inv(D)]])
    np.testing.assert_allclose(
        m26(q.A[0], q.B[0], bal["W"], bal["R"], Zb, Yb), C.T @ m26(A, B, W, R, Z, Y) @ C
    )


def test_bundled_problems_are_already_balanced() -> None:
    """The paper's problems: S/s = I and limits within a decade of 1, the identity, so the
    paper's numbers stay.  The cart-pole, written in engineering units with I far inside S,
    is solved in balanced coordinates, and so is the aircraft pitch model (its initial set is
    narrow in q: far inside S at the file's h), the DC motor and the two-mass benchmark (in
    volts and newtons, I far inside S at the file's h), and the loops with a dynamic controller (its
    states are scaled by the closed loop's Gramian, issue 28)."""
    for f in sorted(PROBLEMS.glob("*.yaml")):
        prob = lmisafe.load_problem(f)
        scaled, sc = balance(prob)
        engineering = ("cartpole", "cartpole-box", "aircraft-pitch", "dc-motor", "two-mass")
        if f.name.removesuffix(".yaml") in engineering or (prob.n_set < prob.n_x):
            assert not sc.is_identity and scaled is not prob
            continue
        assert sc.is_identity, (f.name, sc.rule)
        assert scaled is prob


def test_the_recorded_scaling_rebuilds_the_solved_data() -> None:
    """A certificate's ``scaling`` section gives back the scaling, hence the program's data."""
    from lmisafe.checking.certificate import certificate_to_json, parse_certificate

    raw = in_units(_data("example1.yaml"), np.diag([1e5, 3e-2]), np.array([1e3, 1e-4]))
    prob = problem_from_dict(raw)
    res = lmisafe.design(prob)
    assert res.certificate is not None
    doc = parse_certificate(certificate_to_json(res.certificate))
    sc = scaling_from_dict(doc["scaling"])
    want, _ = balance(prob)
    got = sc.scale(prob)
    pairs = zip((*want.A, *want.B, want.H, want.S), (*got.A, *got.B, got.H, got.S), strict=True)
    assert all(np.array_equal(a, b) for a, b in pairs)


def test_undeclared_units_are_refused() -> None:
    sc = _random_scaling(np.random.default_rng(4), 2, 2)
    with pytest.raises(ValueError, match="no units declared"):
        sc.to_user_sections({"barrier": {"Q": np.eye(2)}}, "theorem4", "paper")


# --------------------------------------------------------------------------- Example 1


def _ex1_design(c: float, method: str, formulation: str) -> tuple[Any, Any]:
    base = _data("example1.yaml", f"design.method={method}", f"design.formulation={formulation}")
    C, d = c * np.eye(2), np.full(2, c)
    prob = problem_from_dict(in_units(base, C, d))
    return lmisafe.design(prob), lmisafe.design(problem_from_dict(base))


@pytest.mark.parametrize("c", [1e6, 1e-4], ids=["1e6-smaller", "1e4-larger"])
@pytest.mark.parametrize(
    ("method", "formulation"),
    [("theorem4", "paper"), ("theorem4", "exact"), ("corollary5", "exact")],
)
def test_example1_in_other_units(c: float, method: str, formulation: str) -> None:
    res, ref = _ex1_design(c, method, formulation)
    assert res.status == "feasible", res.message
    assert res.return_code == 0
    cert = res.certificate
    assert cert is not None and verify_certificate(cert, exact=True).valid
    assert cert["scaling"]["identity"] is False
    np.testing.assert_allclose(np.array(cert["scaling"]["T"]), c * np.eye(2), rtol=1e-12)
    assert ref.certificate is not None
    ours = trace_b(*barrier_in(cert, c * np.eye(2)))
    assert ours == pytest.approx(trace_b(*barrier_in(ref.certificate, np.eye(2))), rel=1e-3)


@pytest.mark.parametrize(
    "overrides",
    [
        ("initial.h=1.6e11", "safe.s=1e12", "saturation.u_max=[3e5,3e5]"),
        ("initial.h=1.6e-9", "safe.s=1e-8", "saturation.u_max=[3e-5,3e-5]"),
    ],
    ids=["1e6-smaller", "1e4-larger"],
)
def test_example1_issue_command(overrides: tuple[str, ...]) -> None:
    """The issue's command (the safe level s carries the units), exact feasibility."""
    prob = lmisafe.load_problem(
        PROBLEMS / "example1.yaml",
        ["design.formulation=exact", "design.objective=feasibility", *overrides],
    )
    res = lmisafe.design(prob)
    assert res.status == "feasible", res.message
    assert verify_certificate(res.certificate, exact=True).valid


# --------------------------------------------------------------------------- properties


def _random_problem(seed: int, method: str) -> dict[str, Any]:
    rng = np.random.default_rng(seed)
    n, N, nu = int(rng.integers(2, 4)), int(rng.integers(1, 3)), int(rng.integers(1, 3))
    A0 = rng.standard_normal((n, n)) / np.sqrt(n)
    A0 -= (np.linalg.eigvals(A0).real.max() - 0.2) * np.eye(n)
    B0 = rng.standard_normal((n, nu))
    verts = [
        {
            "A": (A0 + 0.05 * rng.standard_normal((n, n)) / n).tolist(),
            "B": (B0 + 0.02 * rng.standard_normal((n, nu))).tolist(),
        }
        for _ in range(N)
    ]
    L = rng.standard_normal((n, n)) + 2 * np.eye(n)
    S = L @ L.T / np.linalg.norm(L, 2) ** 2 + 0.2 * np.eye(n)
    d: dict[str, Any] = {
        "name": f"rand-{seed}",
        "system": {"vertices": verts},
        "initial": {"H": S.tolist(), "h": 0.01},
        "safe": {"S": S.tolist(), "s": 1.0},
        "design": {"method": method, "objective": "max-trace"},
    }
    if method == "theorem4":
        d["saturation"] = {"u_max": (10.0 ** rng.uniform(-2, 2, nu)).tolist()}
    return d


def _units(draw: Any, n: int, nu: int, uniform_inputs: bool) -> tuple[np.ndarray, np.ndarray]:
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    if draw(st.booleans()):  # diagonal: each state its own unit, 10^-8 ... 10^8
        # (at most 10^6 apart: the loader's eigvalsh test that H, S > 0 cannot decide a
        # condition number beyond about 1e14, so farther apart units do not load)
        C = np.diag(10.0 ** (rng.uniform(-5, 5) + rng.uniform(-3, 3, n)))
    else:  # general: a well-conditioned matrix times 10^k
        Q1, _ = np.linalg.qr(rng.standard_normal((n, n)))
        Q2, _ = np.linalg.qr(rng.standard_normal((n, n)))
        C = Q1 @ np.diag(10.0 ** rng.uniform(-0.5, 0.5, n)) @ Q2 * 10.0 ** rng.uniform(-8, 8)
    d = 10.0 ** rng.uniform(-8, 8, 1 if uniform_inputs else nu)
    return C, np.broadcast_to(d, (nu,)).copy()


@pytest.mark.parametrize(
    ("method", "formulation"),
    [("theorem4", "exact"), ("theorem4", "paper"), ("corollary5", "exact")],
)
@PROPS
@given(seed=st.integers(0, 10_000), data=st.data())
def test_verdict_and_optimum_do_not_depend_on_units(
    method: str, formulation: str, seed: int, data: Any
) -> None:
    raw = _random_problem(seed, method)
    raw["design"]["formulation"] = formulation
    prob = problem_from_dict(raw)
    C, d = _units(data.draw, prob.n_x, prob.n_u, uniform_inputs=method == "corollary5")
    ref = lmisafe.design(prob)
    res = lmisafe.design(problem_from_dict(in_units(raw, C, d)))
    # a certificate in one set of units iff in the other.  (Without one, "infeasible" and
    # "undecided" may differ: whether a Farkas proof of a borderline problem is found
    # depends on the solver's path, which the rotation between the balanced problems of
    # two units changes; seen once in 240 examples, never against a feasible verdict.)
    assert res.feasible == ref.feasible, (res.message, ref.message)
    if ref.feasible:
        assert ref.certificate is not None and res.certificate is not None
        want = trace_b(*barrier_in(ref.certificate, np.eye(prob.n_x)))
        assert trace_b(*barrier_in(res.certificate, C)) == pytest.approx(want, rel=1e-3)


@pytest.mark.parametrize(
    ("name", "objective"),
    [("example2-theorem3.yaml", "feasibility"), ("example2-analysis.yaml", "max-trace")],
)
@settings(max_examples=6, deadline=None)
@given(data=st.data())
def test_given_gain_methods_do_not_depend_on_units(name: str, objective: str, data: Any) -> None:
    """Theorem 3 (P_i, V, X1, X2) and Theorem 4 with K given: K is mapped as data.

    Theorem 3 with feasibility: its max-trace optimum sits on (18)'s boundary, where
    Clarabel's "optimal" can miss the margin by 1e-6 (seen once in 40 rotations of
    Example 2, as it can in the user's own units); that is solver accuracy, not units.
    """
    raw = _data(name, f"design.objective={objective}")
    prob = problem_from_dict(raw)
    C, d = _units(data.draw, prob.n_x, prob.n_u, uniform_inputs=False)
    ref = lmisafe.design(prob)
    res = lmisafe.design(problem_from_dict(in_units(raw, C, d)))
    assert ref.feasible and res.status == "feasible", res.message
    assert ref.certificate is not None and res.certificate is not None
    assert res.certificate["controller"]["K"] == res.certificate["problem"]["controller"]["K"]
    if objective != "feasibility":
        want = trace_b(*barrier_in(ref.certificate, np.eye(prob.n_x)))
        assert trace_b(*barrier_in(res.certificate, C)) == pytest.approx(want, rel=1e-3)


# --------------------------------------------------------------------------- sweeps


def test_a_sweep_keeps_its_formulations_scaling() -> None:
    """x' = 10^6 x, swept in s (which the balancing reads): the program built once, at the
    first value solved (s = 2, the easiest), keeps its T = (S/2)^(-1/2) for every point
    (parameter path), and the certificates are verified in the user's units."""
    from lmisafe.studies.sweep import sweep_grid

    base = in_units(_data("example1.yaml"), 1e6 * np.eye(2), np.full(2, 1e6))
    res = sweep_grid(base, "safe.s", [1.0, 2.0])
    assert [r.status for r in res.rows] == ["feasible", "feasible"], res.rows
    assert {r.path for r in res.rows} == {"parameter"}
    for r in res.rows:
        assert r.certificate is not None
        T = np.array(r.certificate["scaling"]["T"])
        np.testing.assert_allclose(T, 1e6 * np.sqrt(2) * np.eye(2), rtol=1e-12)
        assert verify_certificate(r.certificate, exact=True).valid


def test_set_data_hands_the_method_the_scaled_problem() -> None:
    base = problem_from_dict(in_units(_data("example1.yaml"), 1e3 * np.eye(2), np.ones(2)))
    form = build_formulation(base)
    assert form.scaling is not None
    other = base.with_changes(h=base.h / 2)
    form.set_data(other)
    np.testing.assert_allclose(form.problem_data.H, np.eye(2), rtol=1e-12)
    assert form.problem_data.h == other.h


def test_the_balancing_does_not_sit_on_rounding_ties() -> None:
    """Review of issue 26: verify recomputes balance() and refuses a proof whose recorded
    coordinates differ, so balance() must not depend on the last ulp of exp or log2.
    H = S = I with h = 0.01 puts the rule test at g = 100 (the threshold) within rounding,
    and S_11 = 2 puts log2(sqrt(2)) on the rounding tie of the power-of-two equilibration:
    both now decide by exact arithmetic or with a band, so nearby inputs agree."""
    from lmisafe.methods.scaling import _balancing

    base = lmisafe.load_problem(PROBLEMS / "example1.yaml", ["design.formulation=exact"])
    rules = {
        balance(base.with_changes(h=h))[1].rule
        for h in (0.01, 0.01 * (1 + 1e-15), 0.0099999999999999)
    }
    assert len(rules) == 1, rules
    M = np.array([[2.0, 0.3], [0.3, 1.0]])
    T, Tinv = _balancing(M)
    T2, _ = _balancing(M * (1 + 2**-52))
    assert np.allclose(T, T2, rtol=1e-12, atol=0)  # no flip of E between neighbours
    np.testing.assert_allclose(T.T @ M @ T, np.eye(2), atol=1e-12)
    np.testing.assert_allclose(T @ Tinv, np.eye(2), atol=1e-12)
