"""Independent verification (issue 3): valid certificates pass both modes, every tampering is
caught, float and exact never contradict, slacks agree with independent sampling, the
published schema matches what is produced, and verify stays solver-free."""

from __future__ import annotations

import copy
import json
import subprocess
import sys
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest

import lmisafe
from lmisafe.checking.schema import CERTIFICATE_SCHEMA, certificate_schema
from lmisafe.checking.verify import verify_certificate
from lmisafe.errors import InputError
from lmisafe.linalg import (
    Bounded,
    exact_pd,
    exact_psd,
    float_min_eig,
    to_bounded,
    to_fractions,
)
from lmisafe.methods import REGISTRY, _load_all
from lmisafe.methods.conditions import lyapunov_block, sym

ROOT = Path(__file__).resolve().parent.parent
MINIMAL = ROOT / "examples" / "example2-minimal.cert.json"


def minimal() -> dict:
    return json.loads(MINIMAL.read_text())


def both(cert: dict) -> tuple[lmisafe.checking.verify.Report, lmisafe.checking.verify.Report]:
    return verify_certificate(cert, float_only=True), verify_certificate(cert, exact=True)


def json_round_trip(cert: dict) -> dict:
    return json.loads(json.dumps(cert))


# --------------------------------------------------------------------------- valid ones


@pytest.mark.parametrize("name", ["example1_cert", "example2_cert"])
def test_valid_certificates_pass_both_modes(name, request):
    cert = json_round_trip(request.getfixturevalue(name))
    fl, ex = both(cert)
    assert fl.valid and fl.status == "valid" and fl.return_code == 0, fl.message
    assert ex.valid and ex.status == "valid" and ex.return_code == 0, ex.message
    assert all(r.status == "pass" for r in fl.results)
    assert all(r.status == "proved" for r in ex.results)
    # The float verdicts are conclusive: every margin is far above its rounding bound.
    # (not the gain radius's rows: r is the largest the float check proves, so they sit
    # near their bounds by construction; lmisafe.checking.gain_radius)
    assert all(r.min_eig > 100 * r.bound for r in fl.results if r.equation != "radius")
    names = {r.name for r in fl.results}
    assert {"I ⊆ B", "B ⊆ S", "B ⊆ D_u input 1", "(22) p - sigma2 h > 0", "(27) input 1"} <= names


def test_hand_written_minimal_certificate_verifies_both_modes():
    cert = minimal()
    assert set(cert) == {
        "format",
        "version",
        "method",
        "problem",
        "controller",
        "barrier",
        "multipliers",
    }
    fl, ex = both(cert)
    assert fl.valid, fl.message
    assert ex.valid, ex.message
    # Hand-rounded from Example 2 (margin 0.01 design): close to the paper's P.
    P = np.array(cert["barrier"]["P"])
    assert np.allclose(P, [[1.5953, 0.4833], [0.4833, 1.3924]], atol=0.2)


# --------------------------------------------------------------------------- tampering


def _set(cert: dict, path: str, value) -> dict:
    c = copy.deepcopy(cert)
    node = c
    *head, last = path.split(".")
    for k in head:
        node = node[int(k)] if isinstance(node, list) else node[k]
    node[int(last) if isinstance(node, list) else last] = value
    return c


def k_zeroed(c: dict) -> dict:
    return _set(c, "controller.K", [[0.0, 0.0], [0.0, 0.0]])


def p_halved(c: dict) -> dict:
    P = (np.array(c["barrier"]["P"]) / 2).tolist()
    return _set(c, "barrier.P", P)


def h_raised(c: dict) -> dict:
    return _set(c, "problem.initial.h", 0.5)


def u_max_shrunk(c: dict) -> dict:
    u = [x / 2 for x in c["problem"]["saturation"]["u_max"]]
    return _set(c, "problem.saturation.u_max", u)


def vertex_a_changed(c: dict) -> dict:
    # Less damping at the vertex whose decrease condition is tightest.
    v = copy.deepcopy(c)
    verts = v["problem"]["system"]["vertices"]
    verts[2 if len(verts) > 2 else 0]["A"][1][1] += 0.5
    return v


TAMPER = [
    ("example1_cert", k_zeroed, "(26) vertex 1"),
    ("example2_cert", p_halved, "(25) P - sigma1 S > 0"),
    ("example2_cert", h_raised, "(22) p - sigma2 h > 0"),
    ("example2_cert", u_max_shrunk, "(27) input 1"),
    ("example2_cert", vertex_a_changed, "(26) vertex 3"),
    ("example1_cert", vertex_a_changed, "(26) vertex 1"),
]


@pytest.mark.parametrize(
    ("fixture", "tamper", "culprit"), TAMPER, ids=[f"{f}-{t.__name__}" for f, t, _ in TAMPER]
)
def test_tampering_is_rejected_in_both_modes(fixture, tamper, culprit, request):
    cert = tamper(json_round_trip(request.getfixturevalue(fixture)))
    fl, ex = both(cert)
    assert fl.status == "rejected" and fl.return_code == 1
    assert ex.status == "rejected" and ex.return_code == 1
    failed_fl = {r.name for r in fl.results if r.status == "fail"}
    failed_ex = {r.name for r in ex.results if r.status == "violated"}
    assert culprit in failed_fl and culprit in failed_ex
    # The message names the failing condition and its margin.
    assert culprit in fl.message and "min eig -" in fl.message
    assert culprit in ex.message and "min pivot" in ex.message
    assert fl.to_dict()["certified"] == ""


def test_semantic_checks_catch_what_they_say():
    """Each semantic check on its own: h raised breaks I ⊆ B, u_max shrunk breaks B ⊆ D_u,
    a larger safe-set matrix breaks B ⊆ S."""
    c = minimal()
    bad = {r.name for r in verify_certificate(h_raised(c)).results if r.status == "fail"}
    assert "I ⊆ B" in bad
    bad = {r.name for r in verify_certificate(u_max_shrunk(c)).results if r.status == "fail"}
    assert "B ⊆ D_u input 1" in bad
    bad = {
        r.name
        for r in verify_certificate(_set(c, "problem.safe.s", 0.5)).results
        if r.status == "fail"
    }
    assert "B ⊆ S" in bad


def _malformed(cert: dict, *, exact: bool = False) -> InputError:
    with pytest.raises(InputError) as ei:
        verify_certificate(cert, exact=exact)
    assert ei.value.exit_code == 2
    return ei.value


@pytest.mark.parametrize(
    ("change", "field"),
    [
        (lambda c: _set(c, "barrier.p", float("nan")), "barrier.p"),
        (lambda c: _set(c, "multipliers.G", [[float("inf"), 0.0]]), "multipliers.G[0][0]"),
        (lambda c: {k: v for k, v in c.items() if k != "multipliers"}, "multipliers.G"),
        (lambda c: _set(c, "controller.K", [[1.0, 2.0, 3.0]]), "controller.K"),
        (lambda c: _set(c, "barrier.P", [[1.7, 0.558], [0.5581, 1.478]]), "barrier.P"),
        (lambda c: _set(c, "barrier.p", "0.69"), "barrier.p"),
        (lambda c: _set(c, "barrier.p", True), "barrier.p"),
        (lambda c: _set(c, "method", "theorem9"), "method"),
        (lambda c: _set(c, "version", 2), "version"),
        (lambda c: _set(c, "version", True), "version"),
        (lambda c: _set(c, "format", "something-else"), "format"),
        (lambda c: _set(c, "problem.design", {"method": "corollary5"}), "problem.design.method"),
        (lambda c: {k: v for k, v in c.items() if k != "problem"}, "problem"),
        (lambda c: _set(c, "problem.initial.h", -1), "initial.h"),
    ],
    ids=[
        "nan",
        "inf",
        "missing-key",
        "wrong-shape",
        "asymmetric-P",
        "string-number",
        "bool",
        "unknown-method",
        "unknown-version",
        "bool-version",
        "format",
        "method-mismatch",
        "no-problem",
        "bad-problem",
    ],
)
def test_malformed_certificates_are_input_errors(change, field):
    for exact in (False, True):
        e = _malformed(change(minimal()), exact=exact)
        assert field in str(e), str(e)


# --------------------------------------------------------------------------- float vs exact


def test_float_never_contradicts_exact_on_a_tight_scalar():
    """h = 0.3, sigma2 = 3, p = 0.9: in float, p - fl(3 * 0.3) = 1.1e-16 > 0, but exactly
    0.9 - 3 * 3/10 = 0, so the strict (22) is violated.  A bound that ignores the data's
    rounding would say pass; ours must say inconclusive."""
    c = minimal()
    c = _set(_set(_set(c, "problem.initial.h", 0.3), "multipliers.sigma2", 3), "barrier.p", 0.9)
    fl, ex = both(c)
    r_fl = next(r for r in fl.results if r.name.startswith("(22)"))
    r_ex = next(r for r in ex.results if r.name.startswith("(22)"))
    assert 0 < r_fl.min_eig <= r_fl.bound
    assert r_fl.status == "inconclusive"
    assert r_ex.status == "violated" and r_ex.pivot == 0.0
    # p a hair above: exactly positive (1e-16), float still cannot tell.
    c2 = _set(c, "barrier.p", 0.9000000000000001)
    r = next(r for r in verify_certificate(c2, exact=True).results if r.name.startswith("(22)"))
    assert r.status == "proved"


def test_inconclusive_overall_status_and_message():
    """Float only: inconclusive is undecided (exit 3), not a rejection; the default decides
    the open condition exactly (issue 26) and agrees with --exact."""
    c = _set(minimal(), "barrier.p", 0.5168)  # = 3.23 * 0.16 exactly: (22) on the boundary
    fl = verify_certificate(c, float_only=True)
    assert fl.status == "inconclusive" and fl.return_code == 3
    assert "--exact" in fl.message and "(22)" in fl.message and "float only" in fl.message
    ex = verify_certificate(c, exact=True)
    assert ex.status == "rejected"
    decided = verify_certificate(c)
    assert decided.status == "rejected" and decided.return_code == 1
    assert decided.mode == "float+exact"
    r22 = next(r for r in decided.results if r.name.startswith("(22)"))
    assert r22.status == "violated" and r22.pivot == 0.0
    # the conditions float decided keep their float verdicts
    assert any(r.status == "pass" for r in decided.results)


def test_default_verify_proves_what_float_leaves_open():
    """p a hair above the boundary of (22): float cannot tell, the default proves it."""
    c = _set(minimal(), "barrier.p", 0.5168000000000001)
    assert verify_certificate(c, float_only=True).status == "inconclusive"
    rep = verify_certificate(c)
    assert rep.valid and rep.return_code == 0 and rep.mode == "float+exact", rep.message
    assert verify_certificate(c, exact=True).valid


def _random_decimal_matrix(rng: np.random.Generator, shape, digits: int) -> np.ndarray:
    return np.round(rng.standard_normal(shape) * 3, digits)


def test_float_and_exact_agree_near_the_boundary():
    """Random Lyapunov blocks -(A_cl'P + P A_cl) shifted so that their smallest eigenvalue is
    within 1e-17..1e-11 (relative) of zero: pass => proved and fail => violated, always; and
    the float test is conclusive away from the boundary."""
    rng = np.random.default_rng(3)
    seen = {"pass": 0, "fail": 0, "inconclusive": 0}
    for trial in range(90):
        n = 2 + trial % 3
        A = _random_decimal_matrix(rng, (n, n), 17)
        B = _random_decimal_matrix(rng, (n, 1), 3)
        K = _random_decimal_matrix(rng, (1, n), 17)
        L = _random_decimal_matrix(rng, (n, n), 3)
        P = L @ L.T + np.eye(n)
        M = -sym(lyapunov_block(A, B, K, P))
        lam = float(np.linalg.eigvalsh(M).min())
        scale = float(np.abs(M).max())
        offset = rng.choice([-1, 1]) * 10 ** rng.uniform(-17, -11) * scale
        shift = float(lam + offset)
        if trial % 10 == 0:
            shift = float(lam - 1e-6 * scale)  # clearly inside
        vals = {"A": A, "B": B, "K": K, "P": P, "c": shift}

        def build(v, n=n):
            Mx = -sym(lyapunov_block(v["A"], v["B"], v["K"], v["P"]))
            return Mx - v["c"] * np.diag([1] * n).astype(object)

        lam_b, bound = float_min_eig(build({k: to_bounded(x) for k, x in vals.items()}))
        status = "pass" if lam_b > bound else "fail" if lam_b < -bound else "inconclusive"
        proved, _ = exact_pd(build({k: to_fractions(x) for k, x in vals.items()}))
        seen[status] += 1
        if status == "pass":
            assert proved, (trial, lam_b, bound)
        if status == "fail":
            assert not proved, (trial, lam_b, bound)
    assert seen["pass"] >= 10 and seen["fail"] >= 10 and seen["inconclusive"] >= 10, seen


def test_bounded_arithmetic_encloses_the_exact_value():
    rng = np.random.default_rng(7)
    for _ in range(200):
        xs = [float(x) for x in rng.standard_normal(4) * 10.0 ** rng.integers(-5, 6, 4)]
        b = [Bounded.of(x) for x in xs]
        q = [Fraction(repr(x)) for x in xs]
        for got, exact in [
            (b[0] * b[1] - b[2] / b[3] + 3 * b[0], q[0] * q[1] - q[2] / q[3] + 3 * q[0]),
            ((b[0] + b[1]) * (b[2] - b[3]) * Fraction(1, 2), (q[0] + q[1]) * (q[2] - q[3]) / 2),
            (1 - b[0] / b[1], 1 - q[0] / q[1]),
        ]:
            assert abs(Fraction(got.v) - exact) <= Fraction(got.e), (got, float(exact))
    with pytest.raises(TypeError):
        Bounded.of(0.1) + 0.5  # a float constant would make the two modes build different M


def test_exact_ldl_tests():
    F = Fraction
    assert exact_pd([[F(2), F(1)], [F(1), F(2)]]) == (True, F(3, 2))
    assert exact_pd([[F(1), F(1)], [F(1), F(1)]])[0] is False  # singular: not PD ...
    assert exact_psd([[F(1), F(1)], [F(1), F(1)]])[0] is True  # ... but PSD
    assert exact_psd([[F(0), F(1)], [F(1), F(0)]])[0] is False
    assert exact_psd([[F(0), F(0)], [F(0), F(0)]]) == (True, F(0))
    with pytest.raises(TypeError):
        exact_pd([[0.5]])  # a float in the exact path is a builder bug, not a proof
    with pytest.raises(ValueError):
        exact_pd([[F(1), F(1)], [F(0), F(1)]])


# --------------------------------------------------------------------------- slacks


def test_slacks_agree_with_sampling(example2_cert):
    cert = json_round_trip(example2_cert)
    rep = verify_certificate(cert)
    sl = {s["check"]: s for s in rep.slacks}
    assert all(s["holds"] is True for s in rep.slacks), rep.slacks
    P = np.array(cert["barrier"]["P"])
    p = cert["barrier"]["p"]
    rng = np.random.default_rng(0)
    # B ⊆ D_u: max over the boundary of B of |(K - G) x|, sampled, is at most the slack.
    c = np.array(cert["controller"]["K"]) - np.array(cert["multipliers"]["G"])
    pts = lmisafe.model.sets.boundary_points(P, p, 20000, rng)
    sampled = float(np.abs(pts @ c.T).max())
    assert sampled <= sl["B ⊆ D_u input 1"]["value"] + 1e-12
    assert sampled >= sl["B ⊆ D_u input 1"]["value"] - 1e-3
    assert sl["B ⊆ D_u input 1"]["limit"] == 0.5
    # B ⊆ S: max over B of x'Sx / s.
    sampled = float(np.max(np.sum(pts**2, axis=1)))  # S = I, s = 1
    assert abs(sampled - sl["B ⊆ S"]["value"]) < 1e-3
    # I ⊆ B: max over the boundary of I (circle of radius 0.4) of x'Px / p.
    t = np.linspace(0, 2 * np.pi, 20001)
    circle = 0.4 * np.vstack([np.cos(t), np.sin(t)])
    sampled = float(np.max(np.einsum("ik,ij,jk->k", circle, P, circle)) / p)
    assert abs(sampled - sl["I ⊆ B"]["value"]) < 1e-6
    # Decrease: negative, and equal to the largest P-weighted Lyapunov derivative.
    assert sl["closed-loop decrease"]["value"] < 0


# --------------------------------------------------------------------------- schema


def test_schema_is_shipped_and_lists_every_registered_method():
    from lmisafe.checking.schema import build_certificate_schema, schema_text

    assert CERTIFICATE_SCHEMA.is_file()
    schema = certificate_schema()
    _load_all()
    # The shipped file is exactly what the registry generates (python -m lmisafe.checking.schema).
    assert CERTIFICATE_SCHEMA.read_text(encoding="utf-8") == schema_text(build_certificate_schema())
    assert sorted(schema["properties"]["method"]["enum"]) == sorted(REGISTRY)
    # For each method and formulation, the schema requires exactly the fields it reads.
    for name, method in REGISTRY.items():
        for form in method.formulations:
            required: set[str] = set()
            for rule in schema["allOf"]:
                cond = rule["if"]["properties"]
                if "method" not in cond:  # the infeasibility-certificate rule
                    assert cond["kind"] == {"const": "infeasibility"}
                    continue
                if cond["method"]["const"] == name and cond["formulation"]["const"] == form:
                    for sec, sub in rule["then"]["properties"].items():
                        if sec != "problem":
                            required |= {f"{sec}.{k}" for k in sub["required"]}
            assert required == {f.path for f in method.fields_for(form).values()}, name


def test_produced_and_hand_written_certificates_match_the_schema(example1_cert, example2_cert):
    jsonschema = pytest.importorskip("jsonschema")
    schema = certificate_schema()
    jsonschema.Draft202012Validator.check_schema(schema)
    validator = jsonschema.Draft202012Validator(schema)
    for cert in (example1_cert, example2_cert, minimal()):
        errors = list(validator.iter_errors(json_round_trip(cert)))
        assert not errors, [e.message for e in errors]
    # ... and it refuses what verify refuses structurally.
    for bad in (
        {k: v for k, v in minimal().items() if k != "barrier"},
        _set(minimal(), "version", 2),
        _set(minimal(), "problem.bogus", 1),
        _set(minimal(), "multipliers.T", "3.58"),
    ):
        assert list(validator.iter_errors(bad))


# --------------------------------------------------------------------------- no solver


def test_verify_imports_no_solver_and_runs_without_one():
    """In a fresh interpreter where cvxpy, scipy and the solvers cannot be imported, the CLI
    verify path runs (float and exact) and loads neither them nor Typer nor PyYAML."""
    code = f"""
import sys
for m in ("cvxpy", "scipy", "clarabel", "scs", "matplotlib"):
    sys.modules[m] = None  # any import of these now raises ImportError
from lmisafe.cli.entry import main
codes = []
for extra in ([], ["--exact"], ["--json"]):
    try:
        main(["verify", {str(MINIMAL)!r}, "-q", *extra])
    except SystemExit as e:
        codes.append(e.code)
heavy = ("cvxpy", "scipy", "clarabel", "scs", "matplotlib", "typer", "yaml", "pydantic")
print(codes, [m for m in heavy if sys.modules.get(m) is not None])
"""
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=60
    )
    assert out.stdout.strip().splitlines()[-1] == "[0, 0, 0] []", out.stdout + out.stderr


# --------------------------------------------------------------------------- other methods


def test_corollary5_certificate_both_modes_and_tampering(problems_dir):
    res = lmisafe.design(lmisafe.load_problem(problems_dir / "nominal.yaml"))
    assert res.status == "feasible" and res.certificate["method"] == "corollary5"
    cert = json_round_trip(res.certificate)
    fl, ex = both(cert)
    assert fl.valid and ex.valid, (fl.message, ex.message)
    assert "B ⊆ D_u input 1" not in {r.name for r in fl.results}  # no saturation
    bad = _set(cert, "controller.K", [[0.0, 0.0]])  # the double integrator is not stable
    fl, ex = both(bad)
    assert fl.status == ex.status == "rejected"
    assert "(29) vertex 1" in {r.name for r in ex.results if r.status == "violated"}


def test_theorem4_analysis_checks_the_given_gain():
    c = _set(minimal(), "method", "theorem4-analysis")
    c["problem"]["controller"] = {"K": [[-0.146, -1.015]]}
    fl, ex = both(c)
    assert fl.valid and ex.valid, fl.message
    c["problem"]["controller"] = {"K": [[-0.146, -1.016]]}
    fl, ex = both(c)
    assert "K is the given K" in {r.name for r in fl.results if r.status == "fail"}
    assert "K is the given K" in {r.name for r in ex.results if r.status == "violated"}
    # theorem4-analysis without a given gain is malformed for that method.
    _malformed(_set(minimal(), "method", "theorem4-analysis"))


@pytest.mark.parametrize("scale", [1.0, 1e-160, 1e150])
def test_vectorized_bounded_product_encloses_the_exact_product(scale):
    """linalg.matmul (one float64 product with a bound) against the exact rational product
    of the same numbers, and against the scalar Bounded arithmetic it replaces: it encloses
    the exact value in every entry (also near underflow and overflow), and its bound is of
    the same order as the scalar one."""
    from lmisafe.linalg import Bounded, matmul, to_bounded, to_fractions

    rng = np.random.default_rng(7)
    X = rng.standard_normal((9, 7)) * scale
    Y = rng.standard_normal((7, 5))
    Xb, Yb = to_bounded(X), to_bounded(Y)
    fast = matmul(Xb, Yb)
    slow = Xb @ Yb  # object arrays: scalar Bounded arithmetic
    exact = to_fractions(X) @ to_fractions(Y)
    for idx, f in np.ndenumerate(exact):
        b = fast[idx]
        assert isinstance(b, Bounded)
        if not np.isfinite(b.e):
            continue
        assert abs(Fraction(b.v) - f) <= Fraction(b.e), idx
        assert b.e <= 64 * max(slow[idx].e, 2.0**-1074)
    # a mixed product with exact integers (vectorized: 6 x 6 x 6 products) and an overflowing one
    ints = (np.arange(36).reshape(6, 6) - 17).astype(object)
    Z = rng.standard_normal((6, 6))
    m = matmul(to_bounded(Z), ints)
    ex = to_fractions(Z) @ ints
    for idx, f in np.ndenumerate(ex):
        assert abs(Fraction(m[idx].v) - f) <= Fraction(m[idx].e)
    big = matmul(to_bounded(np.full((8, 8), 1e308)), to_bounded(np.full((8, 8), 10.0)))
    assert not np.isfinite(big[0, 0].e)
    # Fractions and floats keep plain @
    F = to_fractions(X) @ to_fractions(Y)
    assert all(isinstance(v, Fraction) for v in matmul(to_fractions(X), to_fractions(Y)).flat)
    assert (matmul(to_fractions(X), to_fractions(Y)) == F).all()


def test_a_certificate_is_about_the_whole_problem_it_embeds(tmp_path):
    """Corollary 5 ignores saturation: design writes the problem it certifies (no saturation
    section, and says so); a saturation section added to such a certificate is rejected,
    exit 1, naming what is ignored (it would otherwise 'verify' a loop that leaves S)."""
    from typer.testing import CliRunner

    from lmisafe.cli.app import app

    runner = CliRunner()
    out = tmp_path / "c5.json"
    r = runner.invoke(
        app,
        [
            "design",
            "problems/example1.yaml",
            "--set",
            "design.method=corollary5",
            "--set",
            "saturation.u_max=[0.01,0.01]",
            "-q",
            "--out",
            str(out),
        ],
    )
    assert r.exit_code == 0, r.output
    assert "certifies u = Kx only" in r.output
    doc = json.loads(out.read_text())
    assert "saturation" not in doc["problem"]
    assert runner.invoke(app, ["verify", str(out), "-q"]).exit_code == 0
    doc["problem"]["saturation"] = {"u_max": [0.01, 0.01]}
    bad = tmp_path / "c5-saturated.json"
    bad.write_text(json.dumps(doc))
    for mode in ([], ["--exact"]):
        r = runner.invoke(app, ["verify", str(bad), *mode])
        assert r.exit_code == 1, r.output
        assert "corollary5 ignores it" in r.output


PROBLEMS = Path(__file__).resolve().parent.parent / "problems"


def test_an_exact_certificate_states_its_formulation_once():
    """A hand-written exact-formulation certificate needs ``formulation: exact`` in one place:
    the top level or ``problem.design``."""
    res = lmisafe.design(
        lmisafe.load_problem(PROBLEMS / "example2.yaml", ["design.formulation=exact"])
    )
    assert res.certificate is not None
    top_only = json.loads(json.dumps(res.certificate))
    top_only["problem"]["design"].pop("formulation")
    design_only = json.loads(json.dumps(res.certificate))
    design_only.pop("formulation")
    for doc in (top_only, design_only):
        assert lmisafe.verify_certificate(doc, exact=True).valid


def test_ipm_with_max_logdet_still_proves_infeasibility():
    """ipm has no exponential cone: the policy starts with Clarabel (and its bounded retry),
    so an infeasible max-logdet problem is proved infeasible, not a numerical failure."""
    prob = lmisafe.load_problem(
        PROBLEMS / "example1.yaml",
        ["solver.name=ipm", "design.objective=max-logdet", "initial.h=0.75"],
    )
    res = lmisafe.design(prob)
    assert res.status == "infeasible", res.message
    assert res.evidence is not None and res.evidence.proved


def test_a_literal_float64_cannot_hold_is_malformed_not_proved(tmp_path):
    """p written with 40 digits so that p - sigma2 h < 0 exactly, yet rounding to a float
    that passes: refused (exit 2), never "proved"."""
    from typer.testing import CliRunner

    from lmisafe.cli.app import app

    text = (ROOT / "examples" / "example2-minimal.cert.json").read_text()
    assert '"p": 0.69' in text
    f = tmp_path / "long.json"
    f.write_text(text.replace('"p": 0.69', '"p": 0.6899999999999999999999999999999999999999'))
    for mode in ([], ["--exact"]):
        r = CliRunner().invoke(app, ["verify", str(f), *mode])
        assert r.exit_code == 2, r.output
        assert "float64" in r.output


def test_a_minimal_theorem4_certificate_needs_no_sigmas():
    """K, P, p, G, T are enough: verify finds sigma1, sigma2 inside the intervals (22)-(25)
    allow, says so, and rejects (exit 1, not malformed) when an interval is empty."""
    doc = json.loads((ROOT / "examples" / "example2-minimal.cert.json").read_text())
    for key in ("sigma1", "sigma2"):
        doc["multipliers"].pop(key)
    for exact in (False, True):
        rep = lmisafe.verify_certificate(doc, exact=exact)
        assert rep.valid, rep.message
        assert any("found by verify" in w for w in rep.warnings)
    empty = json.loads(json.dumps(doc))
    empty["barrier"]["p"] = 0.01  # p < sigma2 h needs sigma2 < 0.0625, (24) needs ~3.2
    rep = lmisafe.verify_certificate(empty, exact=True)
    assert not rep.valid and rep.status == "rejected"
