"""Interval parameters -> polytope vertices (lmisafe.model.uncertainty): the paper's Example 2 in
parametric form, the multi-affinity check, the safe expression evaluator, the limits."""

from __future__ import annotations

import copy
import itertools
import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

import lmisafe
from lmisafe.checking.certificate import certificate_to_json
from lmisafe.cli.app import app
from lmisafe.errors import InputError
from lmisafe.model.expressions import EXPR_LIMITS, compile_expression

runner = CliRunner()
PAPER_P = np.array([[1.5953, 0.4833], [0.4833, 1.3924]])


def parametric(parameters, A, B=None, **extra):
    """A parametric problem mapping with the Example 2 sets (2 states, 1 input)."""
    d = {
        "name": "t",
        "system": {"parameters": parameters, "A": A, "B": B if B is not None else [[0], [1]]},
        "saturation": {"u_max": [0.5]},
        "initial": {"H": [[1, 0], [0, 1]], "h": 0.16},
        "safe": {"S": [[1, 0], [0, 1]], "s": 1.0},
    }
    d.update(extra)
    return d


def write(tmp_path: Path, data, name="p.yaml") -> Path:
    f = tmp_path / name
    f.write_text(data if isinstance(data, str) else yaml.safe_dump(data, sort_keys=False))
    return f


@pytest.fixture(scope="module")
def param_cert():
    problems = Path(__file__).resolve().parent.parent / "problems"
    res = lmisafe.design(lmisafe.load_problem(problems / "example2-parametric.yaml"))
    assert res.status == "feasible", res.message
    return res.certificate


# --------------------------------------------------------------------------- Example 2


def test_example2_parametric_eight_vertices_in_documented_order(problems_dir):
    p = lmisafe.load_problem(problems_dir / "example2-parametric.yaml")
    explicit = lmisafe.load_problem(problems_dir / "example2.yaml")
    assert p.N == 8
    # Documented order: declaration order, first parameter slowest, lower bound first.
    want = [
        {"m": m, "Ke": ke, "Kv": kv}
        for m, ke, kv in itertools.product((0.5, 1.5), (0.5, 1.5), (0.5, 1.5))
    ]
    assert list(p.vertex_params) == want
    for i, v in enumerate(want):
        A = np.array([[0, 1], [-v["Ke"] / v["m"], -v["Kv"] / v["m"]]])
        np.testing.assert_array_equal(p.A[i], A)
        np.testing.assert_array_equal(p.B[i], [[0], [1 / v["m"]]])
        # ... which is the explicit-vertex file, vertex by vertex.
        np.testing.assert_allclose(p.A[i], explicit.A[i], rtol=0, atol=1e-15)
        np.testing.assert_allclose(p.B[i], explicit.B[i], rtol=0, atol=1e-15)
    # Not affine in m, but provably fine: only through 1/m (no warning, a note saying why).
    assert p.warnings == ()
    assert len(p.notes) == 1 and "1/m" in p.notes[0] and "8 vertices" in p.notes[0]


def test_example2_vertices_cover_every_parameter_value(problems_dir):
    """Independent check of the note: for random (m, Ke, Kv) in the box, (A, B)(theta) is the
    convex combination of the vertices with the multi-affine weights in (q = 1/m, Ke, Kv)."""
    p = lmisafe.load_problem(problems_dir / "example2-parametric.yaml")
    rng = np.random.default_rng(1)
    for m, ke, kv in rng.uniform(0.5, 1.5, size=(50, 3)):
        t = [(1 / m - 1 / 0.5) / (1 / 1.5 - 1 / 0.5), ke - 0.5, kv - 0.5]  # in [0, 1]
        w = [
            math.prod(ti if b else 1 - ti for ti, b in zip(t, bits, strict=True))
            for bits in itertools.product((0, 1), repeat=3)
        ]
        assert min(w) >= 0 and abs(sum(w) - 1) < 1e-12
        A = sum(wi * Ai for wi, Ai in zip(w, p.A, strict=True))
        B = sum(wi * Bi for wi, Bi in zip(w, p.B, strict=True))
        np.testing.assert_allclose(A, [[0, 1], [-ke / m, -kv / m]], atol=1e-12)
        np.testing.assert_allclose(B, [[0], [1 / m]], atol=1e-12)


def test_example2_parametric_reproduces_paper_and_explicit_P(param_cert, example2_cert):
    P = np.array(param_cert["barrier"]["P"])
    np.testing.assert_allclose(P, PAPER_P, atol=1e-3)
    np.testing.assert_allclose(P, np.array(example2_cert["barrier"]["P"]), atol=1e-6)


def test_explicit_q_equals_one_over_m_gives_the_same_P(param_cert, problems_dir):
    """Independent form of the note's claim: with q = 1/m declared as the parameter (affine
    entries, corners [2/3, 2], vertices in another order) the design gives the same P."""
    d = yaml.safe_load((problems_dir / "example2-parametric.yaml").read_text())
    d["system"] = {
        "parameters": {"q": ["1/1.5", "1/0.5"], "Ke": [0.5, 1.5], "Kv": [0.5, 1.5]},
        "A": [[0, 1], ["-Ke*q", "-Kv*q"]],
        "B": [[0], ["q"]],
    }
    p = lmisafe.problem_from_dict(d)
    assert p.warnings == () and p.notes == () and p.vertex_params[0]["q"] == 1 / 1.5
    res = lmisafe.design(p)
    assert res.status == "feasible", res.message
    P = np.array(res.certificate["barrier"]["P"])
    np.testing.assert_allclose(P, np.array(param_cert["barrier"]["P"]), atol=1e-5)


def test_parametric_certificate_records_parameters_and_verifies(param_cert):
    cert = json.loads(certificate_to_json(param_cert))  # as written to disk
    system = cert["problem"]["system"]
    assert system["parameters"] == {"m": [0.5, 1.5], "Ke": [0.5, 1.5], "Kv": [0.5, 1.5]}
    assert system["A"] == [[0, 1], ["-Ke/m", "-Kv/m"]]
    assert system["B"] == [[0], ["1/m"]]
    assert [v["params"] for v in system["vertices"]][7] == {"m": 1.5, "Ke": 1.5, "Kv": 1.5}
    assert lmisafe.verify_certificate(cert).valid
    assert lmisafe.verify_certificate(cert, exact=True).valid
    # The embedded problem re-loads to the same problem, and writes out the same again.
    again = lmisafe.problem_from_dict(cert["problem"])
    assert again.N == 8 and again.warnings == ()
    assert json.loads(json.dumps(again.to_dict())) == cert["problem"]


def test_embedded_problem_reloads_with_parameters_reordered(param_cert):
    prob = copy.deepcopy(param_cert["problem"])
    prob["system"]["parameters"] = dict(sorted(prob["system"]["parameters"].items()))
    again = lmisafe.problem_from_dict(prob)
    for a, b in zip(again.A, param_cert["problem"]["system"]["vertices"], strict=True):
        np.testing.assert_array_equal(a, b["A"])


@pytest.mark.parametrize(
    "change,field",
    [
        (lambda s: s["vertices"][2]["A"][1].__setitem__(0, -2.0), "system.vertices[2].A"),
        (lambda s: s["vertices"].pop(), "system.vertices"),
        (lambda s: s["parameters"].__setitem__("m", [0.5, 2.0]), "system.vertices[4].params"),
        (lambda s: s["vertices"][1]["params"].__setitem__("Kv", 0.7), "system.vertices[1].params"),
    ],
    ids=["vertex-changed", "vertex-missing", "interval-changed", "params-changed"],
)
def test_embedded_vertices_must_match_parameters(param_cert, change, field):
    cert = copy.deepcopy(param_cert)
    change(cert["problem"]["system"])
    with pytest.raises(InputError) as ei:
        lmisafe.problem_from_dict(cert["problem"], source="c.json")
    assert ei.value.field == field
    with pytest.raises(InputError):
        lmisafe.verify_certificate(cert)


def test_cli_design_parametric_and_verify(tmp_path, problems_dir):
    out = tmp_path / "c.json"
    r = runner.invoke(
        app, ["design", str(problems_dir / "example2-parametric.yaml"), "-o", str(out)]
    )
    assert r.exit_code == 0, r.output
    assert "note:" in r.output and "1/m" in r.output and "warning" not in r.output
    r = runner.invoke(app, ["verify", str(out), "--exact", "--quiet"])
    assert r.exit_code == 0, r.output


def test_set_override_of_an_interval(problems_dir):
    p = lmisafe.load_problem(
        problems_dir / "example2-parametric.yaml", ["system.parameters.m=[0.6, 1.4]"]
    )
    assert {v["m"] for v in p.vertex_params} == {0.6, 1.4}
    np.testing.assert_allclose(p.B[-1], [[0], [1 / 1.4]])


# --------------------------------------------------------------------------- multi-affinity


def test_warning_for_non_affine_entry_and_strict(tmp_path):
    # (k - 1.5)**2 on [1, 2]: 0 at k = 1.5, 0.25 at both corners: the corners miss its range.
    d = parametric({"k": [1, 2]}, [[0, 1], ["-(k - 1.5)**2", -1]])
    p = lmisafe.problem_from_dict(d)
    assert len(p.warnings) == 1
    w = p.warnings[0]
    assert "system.A[1][0]" in w and "not affine in k" in w and "Fix:" in w
    assert "at k = 1.5 it is 0" in w and "-0.25" in w
    # The warning is justified: A(1.5) is not in the hull of the two (equal) vertices.
    assert p.A[0][1, 0] == p.A[1][1, 0] == -0.25
    with pytest.raises(InputError) as ei:
        lmisafe.problem_from_dict(d, strict=True)
    assert ei.value.field == "system.A[1][0]" and "--strict" in str(ei.value)

    f = write(tmp_path, d)
    r = runner.invoke(app, ["design", str(f), "--quiet"])
    assert r.exit_code == 0 and "warning:" in r.output and "system.A[1][0]" in r.output
    out = tmp_path / "c.json"
    r = runner.invoke(app, ["design", str(f), "--strict", "--out", str(out)])
    assert r.exit_code == 2 and "system.A[1][0]" in r.output and "Traceback" not in r.output
    assert not out.exists()


def test_no_warning_for_affine_entries():
    d = parametric(
        {"a": [0.5, 1.5], "b": [-1, 1]},
        [[0, "1 + 0*a"], ["2*a*b - a + 3/4", "-(b + 1)/2"]],
        [["a*b"], ["1"]],
    )
    p = lmisafe.problem_from_dict(d)
    assert p.N == 4 and p.warnings == () and p.notes == ()
    # Exact cancellation of the powers is recognized: (k-1)**2 - k**2 + 2k = 1.
    p = lmisafe.problem_from_dict(
        parametric({"k": [0, 3]}, [[0, 1], ["(k-1)**2 - k**2 + 2*k", -1]])
    )
    assert p.warnings == ()
    np.testing.assert_allclose([a[1, 0] for a in p.A], [1, 1])


@pytest.mark.parametrize(
    "entry,interval,needle",
    [
        ("sqrt(k)", [1, 4], "not affine in k ("),  # numerical check only (not a polynomial)
        ("(k - 1.5)**3", [1, 2], "not affine in k"),  # midpoint alone would miss it
        ("k**2", [-1, 1], "not monotone"),
        ("k + 1/k", [1, 2], "not affine in k"),
        ("1/(k + 1)", [0, 1], "not affine in k"),
    ],
)
def test_other_non_affine_entries_warn(entry, interval, needle):
    p = lmisafe.problem_from_dict(parametric({"k": interval}, [[0, 1], [entry, -1]]))
    assert len(p.warnings) == 1 and needle in p.warnings[0], p.warnings


def test_mixed_powers_warn_with_fix():
    p = lmisafe.problem_from_dict(
        parametric({"m": [0.5, 1.5]}, [[0, 1], ["-m", -1]], [[0], ["1/m"]])
    )
    assert len(p.warnings) == 1
    assert "system.B[1][0]" in p.warnings[0] and "different powers" in p.warnings[0]


def test_monotone_power_is_proven_not_warned():
    p = lmisafe.problem_from_dict(parametric({"k": [-1, 1]}, [[0, 1], ["2*k**3", "-1 - k**3"]]))
    assert p.warnings == () and len(p.notes) == 1 and "k**3" in p.notes[0]


def test_division_by_parameter_whose_interval_contains_zero():
    with pytest.raises(InputError) as ei:
        lmisafe.problem_from_dict(parametric({"m": [-1, 2]}, [[0, 1], ["1/m", -1]]), source="f")
    assert ei.value.field == "system.A[1][0]" and "0 inside" in str(ei.value)


# --------------------------------------------------------------------------- input forms


def test_mixed_file_numbers_strings_expressions(tmp_path):
    d = parametric(
        {"m": [0.5, 1.5], "c": 2.0, "d": ["1/4", "1/4"]},
        [[0, "1"], ["-c*d/m", -0.5]],
        [["1e-3"], ["sqrt(c)/m"]],
    )
    p = lmisafe.load_problem(write(tmp_path, d))
    assert p.N == 2  # c and d are constants
    assert p.vertex_params[0] == {"m": 0.5, "c": 2.0, "d": 0.25}
    np.testing.assert_allclose(p.A[1], [[0, 1], [-1 / 3, -0.5]])
    np.testing.assert_allclose(p.B[0], [[1e-3], [math.sqrt(2) / 0.5]])
    assert p.warnings == ()
    assert p.to_dict()["system"]["parameters"] == {"m": [0.5, 1.5], "c": [2, 2], "d": [0.25, 0.25]}


def test_evaluator_matches_python_arithmetic():
    names = ("m", "Ke", "Kv")
    ex = compile_expression("-(Ke + 2*Kv)/m**2 + sqrt(Ke) - -Kv**-1", names, field="f")
    vals = {"m": np.array([0.5, 1.5]), "Ke": np.array([0.7, 1.2]), "Kv": np.array([1.1, 0.6])}
    got = ex.evaluate(vals, 2)
    for i in range(2):
        m, ke, kv = (float(vals[n][i]) for n in names)
        assert got[i] == pytest.approx(-(ke + 2 * kv) / m**2 + math.sqrt(ke) + kv**-1, rel=1e-15)


@pytest.mark.parametrize(
    "parameters,field,needle",
    [
        ({"m": [1.5, 0.5]}, "system.parameters.m", "lo <= hi"),
        ({"m": [0, 1, 2]}, "system.parameters.m", "interval"),
        ({"m": "abc"}, "system.parameters.m[0]", "unknown name"),
        ({"__class__": [0, 1]}, "system.parameters.__class__", "parameter name"),
        ({"sqrt": [0, 1]}, "system.parameters.sqrt", "parameter name"),
        ({"lambda": [0, 1]}, "system.parameters.lambda", "parameter name"),
        ({}, "system.parameters", "mapping"),
        ({f"p{i}": [0, 1] for i in range(13)}, "system.parameters", "8192 vertices"),
    ],
    ids=[
        "lo>hi",
        "three-bounds",
        "bad-bound",
        "dunder",
        "function-name",
        "keyword",
        "empty",
        "13-parameters",
    ],
)
def test_bad_parameter_declarations(tmp_path, parameters, field, needle):
    f = write(tmp_path, parametric(parameters, [[0, 1], [-1, -1]]))
    r = runner.invoke(app, ["design", str(f)])
    assert r.exit_code == 2 and field in r.output and needle in r.output, r.output
    assert "Traceback" not in r.output


def test_twelve_parameters_and_degenerate_intervals():
    params = {f"p{i}": [0, 1] for i in range(12)} | {"c": [3, 3]}
    entry = " + ".join(f"p{i}" for i in range(12)) + " - c"
    p = lmisafe.problem_from_dict(parametric(params, [[0, 1], [entry, -1]]))
    assert p.N == 4096 and p.warnings == ()
    assert p.A[-1][1, 0] == 12 - 3 and all(v["c"] == 3 for v in p.vertex_params)


def test_missing_matrix_and_bad_shapes():
    for A, B, field in [
        ([[0, 1]], None, "system.A"),
        ([[0, 1], ["m"]], None, "system.A"),
        ([[0, 1], [1, 1]], [[0]], "system.B"),
    ]:
        with pytest.raises(InputError) as ei:
            lmisafe.problem_from_dict(parametric({"m": [0, 1]}, A, B))
        assert ei.value.field == field
    d = parametric({"m": [0, 1]}, [[0, 1], [1, 1]])
    del d["system"]["B"]
    with pytest.raises(InputError) as ei:
        lmisafe.problem_from_dict(d)
    assert ei.value.field == "system.B"


# --------------------------------------------------------------------------- hostile input

HOSTILE = [
    ("__import__('os')", "calling __import__ is not allowed"),
    ("__import__('os').system('echo pwned > pwned.txt')", "calling a method"),
    ("().__class__.__bases__[0].__subclasses__()", "not allowed"),
    ("m.__class__", "attribute access"),
    ("open('x').read()", "not allowed"),
    ("open('x')", "calling open"),
    ("9**9**9**9", "exponent"),
    ("10**400", "exponent"),
    ("(m*1e300)**64", "overflows"),
    ("1e999", "not finite"),
    ("'a'*10**10", "text"),
    ("lambda: 1", "lambda"),
    ("[x for x in (1, 2)]", "comprehension"),
    ("{m: 1 for m in (1, 2)}", "comprehension"),
    ("m[0]", "indexing"),
    ("m if m else 1", "if/else"),
    ("(y := 2)", "assignment"),
    ("m < 1", "comparison"),
    ("m^2", "write ** for a power"),
    ("sqrt(m, 2)", "one argument"),
    ("exp(m)", "calling exp"),
    ("x", "unknown name 'x'"),
    ("sqrt", "is a function"),
    ("True", "bool True is not allowed"),
    ("1j", "complex"),
    ("", "empty"),
    ("m +", "not a valid expression"),
    ("import os", "not a valid expression"),
    ("m\x00", "not a valid expression"),
    ("1" + "+1" * 200, "characters long"),
    ("-" * 40 + "m", "nested deeper"),
    ("1/(m - 1)", "divides by zero at m = 1"),
    ("sqrt(-m)", "square root of a negative"),
    ("(-m)**0.5", "not a real number"),
    ("0**(m - 2)", "divides by zero"),
]


@pytest.mark.parametrize("entry,needle", HOSTILE, ids=[h[0][:30] for h in HOSTILE])
def test_hostile_expressions_refused_exit_2(tmp_path, monkeypatch, entry, needle):
    monkeypatch.chdir(tmp_path)
    f = write(tmp_path, parametric({"m": [0.5, 1.5]}, [[0, 1], [entry, -1]]))
    r = runner.invoke(app, ["design", str(f), "--out", "c.json"])
    assert r.exit_code == 2, r.output
    assert "system.A[1][0]" in r.output and needle in r.output, r.output
    assert "Traceback" not in r.output
    assert not (tmp_path / "c.json").exists() and not (tmp_path / "pwned.txt").exists()


@pytest.mark.parametrize(
    "entry,needle",
    [
        (None, "nothing"),
        ([1], "a list"),
        ({"a": 1}, "a mapping"),
        (True, "a boolean"),
        (float("inf"), "finite number"),
        (float("nan"), "finite number"),
        (10**400, "too large"),
    ],
)
def test_non_expression_entries_refused(entry, needle):
    with pytest.raises(InputError) as ei:
        lmisafe.problem_from_dict(parametric({"m": [0.5, 1.5]}, [[0, 1], [entry, -1]]))
    assert ei.value.field == "system.A[1][0]" and needle in str(ei.value)


def test_unused_parameter_is_noted():
    p = lmisafe.problem_from_dict(parametric({"m": [0.5, 1.5], "z": [0, 1]}, [[0, 1], ["-m", -1]]))
    assert p.N == 4 and p.warnings == ()
    assert any("z" in n and "no entry" in n for n in p.notes)


def test_expression_limits_are_documented_values():
    assert EXPR_LIMITS == {"length": 256, "depth": 32, "exponent": 64}
    compile_expression("m**64", ["m"], field="f")  # the limit itself is allowed
    long_ok = "m + 0." + "0" * (EXPR_LIMITS["length"] - 6)
    assert len(long_ok) == EXPR_LIMITS["length"]
    compile_expression(long_ok, ["m"], field="f")
    deep_ok = "-" * (EXPR_LIMITS["depth"] - 1) + "m"  # depth 32
    compile_expression(deep_ok, ["m"], field="f")
    with pytest.raises(InputError, match="nested deeper"):
        compile_expression("-" + deep_ok, ["m"], field="f")


def test_verify_repeats_the_coverage_check_and_says_so(tmp_path):
    """A certificate whose parametric entries are not multi-affine verifies (its vertices'
    conditions hold) but carries design's coverage warning: in the report, its JSON, and on
    stderr even with --quiet."""
    d = parametric({"k": [1, 2]}, [[0, 1], ["-(k - 1.5)**2 - 1", -1]])
    res = lmisafe.design(lmisafe.problem_from_dict(d))
    assert res.certificate is not None, res.message
    rep = lmisafe.verify_certificate(res.certificate)
    assert rep.valid and any("not affine in k" in w for w in rep.warnings)
    f = tmp_path / "c.json"
    f.write_text(json.dumps(res.certificate))
    r = runner.invoke(app, ["verify", str(f), "--json"])
    assert r.exit_code == 0
    assert any("not affine in k" in w for w in json.loads(r.stdout)["warnings"])
    r = runner.invoke(app, ["verify", str(f), "-q"])
    assert r.exit_code == 0 and "not affine in k" in r.output
