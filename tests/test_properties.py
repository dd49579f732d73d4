"""Property-based and fuzz tests of the loader, the certificate reader and the verifier.

Properties (hypothesis, modest example counts so the default run stays fast):

* the loader: every generated valid problem loads (and round-trips through ``to_dict`` and
  YAML); every mutation of it into an invalid one raises :class:`InputError` (exit 2), never
  another exception;
* the certificate reader/verifier: a mutated certificate gives an InputError or a Report,
  never another exception, in float and in exact mode;
* the verifier: float and exact verdicts never contradict each other, and a perturbation that
  an independent check (closed-loop eigenvalues, sampled set containment) shows to break a
  condition is rejected.
"""

from __future__ import annotations

import copy
import json
import math
import os
from typing import Any

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import lmisafe
from lmisafe.checking.certificate import certificate_to_json, parse_certificate
from lmisafe.checking.verify import Report, verify_certificate
from lmisafe.errors import InputError
from lmisafe.methods.loading import problem_from_dict
from lmisafe.model.problem import LIMITS

#: Examples per property; raise it for a longer fuzzing run: LMISAFE_FUZZ=2000 pytest ...
EXAMPLES = int(os.environ.get("LMISAFE_FUZZ", "40"))
FAST = settings(
    max_examples=EXAMPLES,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)

GOOD: dict[str, Any] = {
    "name": "t",
    "system": {"vertices": [{"A": [[0.8, 0.7], [-0.4, -0.6]], "B": [[1, 1], [1, 1]]}]},
    "saturation": {"u_max": [0.3, 0.3]},
    "initial": {"H": [[1, 0], [0, 1]], "h": 0.16},
    "safe": {"S": [[1, 0], [0, 1]], "s": 1.0},
}


# --------------------------------------------------------------------------- regressions
# Bugs found by the fuzzing below, each fixed minimally; kept as plain tests.


def test_vertex_params_not_a_mapping_is_input_error():
    d = copy.deepcopy(GOOD)
    d["system"]["vertices"][0]["params"] = 5  # was: TypeError from list(5)
    with pytest.raises(InputError, match=r"vertices\[0\]\.params"):
        problem_from_dict(d, "x.yaml")


def test_certificate_huge_integer_is_input_error(example1_cert):
    cert = copy.deepcopy(example1_cert)
    cert["barrier"]["p"] = 10**400  # JSON allows it; was: OverflowError in math.isfinite
    with pytest.raises(InputError, match=r"barrier\.p"):
        verify_certificate(cert)


def test_float_overflow_is_inconclusive_not_a_crash(example1_cert):
    cert = copy.deepcopy(example1_cert)
    cert["barrier"]["P"] = [[1e308, 0.0], [0.0, 1e308]]  # was: LinAlgError from eigvalsh
    with np.errstate(all="ignore"):
        rep = verify_certificate(cert, float_only=True)
        decided = verify_certificate(cert)  # the open conditions decided exactly
    assert not rep.valid
    assert any(r.status == "inconclusive" for r in rep.results)
    json.dumps(rep.to_dict(), allow_nan=False)  # still valid JSON output
    assert decided.status == "rejected" and not any(
        r.status == "inconclusive" for r in decided.results
    )
    json.dumps(decided.to_dict(), allow_nan=False)


def test_exact_pivot_beyond_float_range(example1_cert):
    cert = copy.deepcopy(example1_cert)
    cert["controller"]["K"] = [[1e200, 1e200], [1e200, 1e200]]  # was: OverflowError
    with np.errstate(all="ignore"):
        rep = verify_certificate(cert, exact=True)
    assert not rep.valid
    assert all(
        math.isfinite(r.min_eig) and (r.pivot is None or math.isfinite(r.pivot))
        for r in rep.results
    )


# --------------------------------------------------------------------------- strategies

coef = st.floats(-3.0, 3.0, allow_nan=False, allow_infinity=False, width=64)


@st.composite
def matrices(draw, rows: int, cols: int) -> list[list[float]]:
    return [[draw(coef) for _ in range(cols)] for _ in range(rows)]


@st.composite
def spd(draw, n: int) -> list[list[float]]:
    """G G' + c I, exactly symmetric as a list of lists."""
    G = np.array(draw(matrices(n, n)))
    c = draw(st.floats(0.1, 5.0))
    M = G @ G.T + c * np.eye(n)
    M = (M + M.T) / 2
    return M.tolist()


@st.composite
def valid_problems(draw) -> dict[str, Any]:
    """A valid problem mapping: n_x 1-5, n_u 1-3, N 1-4, nominal or polytopic, with or
    without saturation, numbers sometimes as ints or numeric strings."""
    n = draw(st.integers(1, 5))
    nu = draw(st.integers(1, 3))
    N = draw(st.integers(1, 4))
    verts = [{"A": draw(matrices(n, n)), "B": draw(matrices(n, nu))} for _ in range(N)]
    nominal = N == 1 and draw(st.booleans())
    d: dict[str, Any] = {
        "name": draw(st.text("abcxyz-_0123", min_size=1, max_size=8)),
        "system": dict(verts[0]) if nominal else {"vertices": verts},
        "initial": {"H": draw(spd(n)), "h": draw(st.floats(0.01, 1.0))},
        "safe": {"S": draw(spd(n)), "s": draw(st.sampled_from([1, 1.0, "2.5", 0.5]))},
    }
    saturated = draw(st.booleans())
    if saturated:
        if draw(st.booleans()):
            d["saturation"] = {"u_max": [draw(st.floats(0.05, 5.0)) for _ in range(nu)]}
        else:
            d["saturation"] = {"u_max": draw(st.sampled_from([1, 0.3, "0.5"]))}
    if draw(st.booleans()):
        d["design"] = {
            "objective": draw(st.sampled_from(["max-trace", "feasibility"])),
            "margin": draw(st.sampled_from([1e-6, "1e-7", 1e-5])),
            "sigma1": draw(st.sampled_from([1, 1.0, 2.0])),
        }
        if draw(st.booleans()):
            d["design"]["method"] = "theorem4" if saturated else "corollary5"
    if draw(st.booleans()):
        d["solver"] = {
            "name": draw(st.sampled_from(["clarabel", "ipm", "scs", "auto"])),
            "fallback": True,
        }
    return d


def _numeric_leaves(d: Any, path: tuple = ()) -> list[tuple]:
    """Paths (tuples of keys/indices) of every number in a raw problem mapping."""
    out: list[tuple] = []
    if isinstance(d, dict):
        for k, v in d.items():
            out += _numeric_leaves(v, (*path, k))
    elif isinstance(d, list):
        for i, v in enumerate(d):
            out += _numeric_leaves(v, (*path, i))
    elif isinstance(d, int | float) and not isinstance(d, bool):
        out.append(path)
    return out


def _get(d: Any, path: tuple) -> Any:
    for k in path:
        d = d[k]
    return d


def _set(d: Any, path: tuple, value: Any) -> None:
    _get(d, path[:-1])[path[-1]] = value


def _matrix_paths(d: dict[str, Any]) -> list[tuple]:
    sysd = d["system"]
    vs = (
        [("system", "vertices", i) for i in range(len(sysd["vertices"]))]
        if "vertices" in sysd
        else [("system",)]
    )
    out = [(*v, k) for v in vs for k in ("A", "B")]
    return [*out, ("initial", "H"), ("safe", "S")]


MUTATIONS = (
    "shape",
    "nonfinite",
    "asymmetric",
    "indefinite",
    "type",
    "unknown_key",
    "deep",
    "missing",
    "nonpositive",
)


@st.composite
def invalid_problems(draw) -> tuple[str, dict[str, Any]]:
    """A valid problem with one mutation that makes it invalid (and the mutation's name)."""
    d = copy.deepcopy(draw(valid_problems()))
    kind = draw(st.sampled_from(MUTATIONS))
    if kind == "shape":
        path = draw(st.sampled_from(_matrix_paths(d)))
        M = _get(d, path)
        ways = ["add_col", "add_row", "drop_row", "ragged", "empty"]
        if path[-1] == "B" and len(_matrix_paths(d)) == 4:
            ways.remove("add_col")  # the only B with one more column is just one more input
        how = draw(st.sampled_from(ways))
        if how == "add_col":
            M = [[*r, 1.0] for r in M]
        elif how == "add_row":
            M = [*M, list(M[0])]
        elif how == "drop_row":
            M = M[1:] if len(M) > 1 else []
        elif how == "ragged":
            M = [list(r) for r in M] + [[1.0] * (len(M[0]) + 1)]
        else:
            M = []
        _set(d, path, M)
    elif kind == "nonfinite":
        path = draw(st.sampled_from(_numeric_leaves(d)))
        _set(d, path, draw(st.sampled_from([math.nan, math.inf, -math.inf, "nan", "inf", 1e400])))
    elif kind == "asymmetric":
        path = draw(st.sampled_from([("initial", "H"), ("safe", "S")]))
        M = _get(d, path)
        if len(M) == 1:
            M[0][0] = -abs(M[0][0])  # n = 1: no off-diagonal; make it indefinite instead
        else:
            M[0][1] = M[0][1] + draw(st.sampled_from([1e-3, 0.5, -2.0]))
    elif kind == "indefinite":
        path = draw(st.sampled_from([("initial", "H"), ("safe", "S")]))
        M = np.array(_get(d, path))
        how = draw(st.sampled_from(["neg", "zero", "shift"]))
        if how == "neg":
            M = -M
        elif how == "zero":
            M = np.zeros_like(M)
        else:
            M = M - (np.linalg.eigvalsh(M).min() + draw(st.floats(0.01, 1.0))) * np.eye(len(M))
            M = (M + M.T) / 2
        _set(d, path, M.tolist())
    elif kind == "type":
        bad = draw(st.sampled_from(["abc", True, None, {"a": 1}, [1, 2], [[1], [2, 3]]]))
        target = draw(st.sampled_from(["leaf", "section", "matrix"]))
        if target == "leaf":
            path = draw(st.sampled_from(_numeric_leaves(d)))
            if path[0] == "safe" and path[1] == "s" and bad == [1, 2]:
                bad = "abc"
        elif target == "section":
            path = (draw(st.sampled_from(["system", "initial", "safe"])),)
            bad = draw(st.sampled_from(["abc", 5, [1, 2], True]))
        else:
            path = draw(st.sampled_from(_matrix_paths(d)))
            bad = draw(st.sampled_from(["abc", 5, {"a": 1}, [1.0, 2.0], True]))
        _set(d, path, bad)
    elif kind == "unknown_key":
        where = draw(st.sampled_from(["top", "initial", "safe", "system", "design", "solver"]))
        key = draw(st.sampled_from(["zzz", "initail", "Hh", "A ", "1"]))
        if where == "top":
            d[key] = 1
        else:
            d.setdefault(where, {})[key] = 1
    elif kind == "deep":
        depth = draw(st.integers(LIMITS["nesting"] + 1, LIMITS["nesting"] + 60))
        v: Any = 1.0
        for _ in range(depth):
            v = [v]
        where = draw(st.sampled_from([("initial", "h"), ("name",), ("description",)]))
        _set(d, where, v) if where[0] != "description" else d.__setitem__("description", v)
    elif kind == "missing":
        path = draw(
            st.sampled_from(
                [
                    ("system",),
                    ("initial",),
                    ("safe",),
                    ("initial", "h"),
                    ("initial", "H"),
                    ("safe", "S"),
                ]  # safe.s is optional (default 1, issue 27)
            )
        )
        del _get(d, path[:-1])[path[-1]]
    else:  # nonpositive
        what = draw(st.sampled_from(["h", "s", "u", "margin"]))
        val = draw(st.sampled_from([0, -1.0, "-0.5", 0.0]))
        if what == "h":
            d["initial"]["h"] = val
        elif what == "s":
            d["safe"]["s"] = val
        elif what == "u":
            d["saturation"] = {"u_max": val}
        else:
            d.setdefault("design", {})["margin"] = val
    return kind, d


# --------------------------------------------------------------------------- the loader


@FAST
@given(valid_problems())
def test_valid_problems_load_and_round_trip(d):
    p = problem_from_dict(copy.deepcopy(d), "gen.yaml")
    verts = d["system"].get("vertices", [d["system"]])
    assert len(verts) == p.N
    assert p.n_x == len(verts[0]["A"]) and p.n_u == len(verts[0]["B"][0])
    assert p.saturated == ("saturation" in d)
    assert p.method == ("theorem4" if p.saturated else "corollary5")
    # round trip: to_dict -> problem_from_dict, and through YAML text
    for again in (
        problem_from_dict(p.to_dict(), "again"),
        problem_from_dict(yaml.safe_load(yaml.safe_dump(p.to_dict())), "yaml"),
    ):
        assert again.N == p.N and again.method == p.method
        for a, b in zip(p.A + p.B, again.A + again.B, strict=True):
            np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(p.H, again.H)
        np.testing.assert_array_equal(p.S, again.S)
        assert (p.h, p.s) == (again.h, again.s)


@FAST
@given(invalid_problems())
def test_invalid_problems_raise_only_input_error(case):
    kind, d = case
    with pytest.raises(InputError) as ei:
        problem_from_dict(d, "bad.yaml")
    assert "bad.yaml" in str(ei.value), kind


@settings(max_examples=25, deadline=None)
@given(invalid_problems())
def test_invalid_problem_files_exit_2(tmp_path_factory, case):
    """The same mutations written as YAML files through the CLI: exit 2, no traceback, no
    certificate written."""
    from typer.testing import CliRunner

    from lmisafe.cli.app import app

    kind, d = case
    tmp = tmp_path_factory.mktemp("inv")
    f = tmp / "p.yaml"
    try:
        f.write_text(yaml.safe_dump(d))
    except yaml.representer.RepresenterError:
        return
    out = tmp / "c.json"
    r = CliRunner().invoke(app, ["design", str(f), "--out", str(out)])
    assert r.exit_code == 2, (kind, r.output)
    assert "Traceback" not in r.output and "internal error" not in r.output
    assert not out.exists()


yaml_scalars = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**30), 10**30),
    st.floats(),
    st.text(max_size=6),
)
yaml_values = st.recursive(
    yaml_scalars,
    lambda kids: (
        st.lists(kids, max_size=4) | st.dictionaries(st.text(max_size=5), kids, max_size=4)
    ),
    max_leaves=20,
)


@FAST
@given(
    st.dictionaries(
        st.sampled_from([*list(GOOD), "design", "solver", "controller", "x"]),
        yaml_values,
        max_size=6,
    )
)
def test_arbitrary_mappings_raise_only_input_error(d):
    """Random junk in the problem's shape: the loader either accepts it or says why."""
    try:
        p = problem_from_dict(d, "junk.yaml")
    except InputError as e:
        assert "junk.yaml" in str(e)
    else:
        assert p.n_x >= 1 and p.N >= 1


@FAST
@given(
    valid_problems(),
    st.sampled_from(["system", "initial", "safe", "design", "saturation"]),
    yaml_values,
)
def test_replaced_section_raises_only_input_error(d, section, junk):
    d = copy.deepcopy(d)
    d[section] = junk
    try:
        p = problem_from_dict(d, "junk.yaml")
    except InputError as e:
        assert "junk.yaml" in str(e)
    else:
        assert p.n_x >= 1 and p.N >= 1


# --------------------------------------------------------------------------- certificates


@pytest.fixture(scope="module")
def certs(example1_cert, example2_cert) -> list[dict[str, Any]]:
    nominal = lmisafe.design(lmisafe.load_problem(lmisafe_root() / "problems" / "nominal.yaml"))
    assert nominal.status == "feasible"
    return [example1_cert, example2_cert, nominal.certificate]


def lmisafe_root():
    from pathlib import Path

    return Path(__file__).resolve().parent.parent


def _all_paths(d: Any, path: tuple = ()) -> list[tuple]:
    out = [path] if path else []
    if isinstance(d, dict):
        for k, v in d.items():
            out += _all_paths(v, (*path, k))
    elif isinstance(d, list):
        for i, v in enumerate(d):
            out += _all_paths(v, (*path, i))
    return out


json_values = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-(10**400), 10**400)
    | st.floats(allow_nan=False, allow_infinity=False)
    | st.text(max_size=5),
    lambda kids: (
        st.lists(kids, max_size=4) | st.dictionaries(st.text(max_size=4), kids, max_size=3)
    ),
    max_leaves=12,
)


def _verify_both(cert: Any) -> None:
    """Both modes: an InputError or a Report, nothing else."""
    for exact in (False, True):
        try:
            with np.errstate(all="ignore"):
                rep = verify_certificate(cert, exact=exact, source="fuzz.json")
        except InputError:
            continue
        assert isinstance(rep, Report)
        json.dumps(rep.to_dict(), allow_nan=False)


@FAST
@given(st.data())
def test_mutated_certificate_structure(certs, data):
    cert = copy.deepcopy(data.draw(st.sampled_from(certs)))
    for _ in range(data.draw(st.integers(1, 3))):
        paths = _all_paths(cert)
        path = data.draw(st.sampled_from(paths))
        how = data.draw(st.sampled_from(["replace", "delete", "scale", "wrap", "transpose"]))
        parent, key = _get(cert, path[:-1]), path[-1]
        if how == "delete":
            del parent[key]
        elif how == "replace":
            parent[key] = data.draw(json_values)
        elif how == "wrap":
            parent[key] = [parent[key]]
        elif how == "transpose" and isinstance(parent[key], list):
            try:
                parent[key] = [list(r) for r in zip(*parent[key], strict=True)]
            except (TypeError, ValueError):
                parent[key] = []
        else:
            for leaf in (
                _numeric_leaves(parent[key], ()) if isinstance(parent[key], dict | list) else []
            ):
                v = _get(parent[key], leaf)
                _set(
                    parent[key], leaf, v * data.draw(st.sampled_from([-1, 0, 0.5, 1 + 1e-9, 1e300]))
                )
    _verify_both(cert)


@FAST
@given(st.data())
def test_mutated_certificate_text(certs, data):
    """Byte-level damage to the JSON text: truncation, a replaced or inserted character."""
    text = certificate_to_json(data.draw(st.sampled_from(certs)))
    i = data.draw(st.integers(0, len(text) - 1))
    how = data.draw(st.sampled_from(["truncate", "replace", "insert"]))
    ch = data.draw(st.sampled_from([*'0123456789.-e"[]{},:nN', "NaN", "Infinity", "1e999"]))
    if how == "truncate":
        text = text[:i]
    elif how == "replace":
        text = text[:i] + ch + text[i + 1 :]
    else:
        text = text[:i] + ch + text[i:]
    try:
        cert = parse_certificate(text, "fuzz.json")
    except InputError:
        return
    _verify_both(cert)


# --------------------------------------------------------------------------- the verifier


def _contradictions(cert: dict[str, Any]) -> list[tuple]:
    """Conditions on which float and exact disagree (float 'inconclusive' never does)."""
    with np.errstate(all="ignore"):
        f = verify_certificate(cert, float_only=True)
        e = verify_certificate(cert, exact=True)
    assert [r.name for r in f.results] == [r.name for r in e.results]
    return [
        (a.name, a.status, a.min_eig, a.bound, b.status)
        for a, b in zip(f.results, e.results, strict=True)
        if (a.status == "pass" and b.status != "proved")
        or (a.status == "fail" and b.status != "violated")
    ]


def _with_P(cert: dict[str, Any], P: np.ndarray) -> dict[str, Any]:
    c = copy.deepcopy(cert)
    c["barrier"]["P"] = P.tolist()
    return c


def test_float_never_contradicts_exact_at_containment_boundary(certs):
    """P scaled to the boundary of I ⊆ B and of B ⊆ S, then by a few ulps either way.

    Regression: at the I ⊆ B boundary of the nominal certificate the float mode said 'fail'
    (min eig -1.4e-17, bound 1.1e-19) where the exact mode proved it: the float bound ignored
    the rounding made while forming H/h - P/p (cancellation). Fixed by
    :func:`lmisafe.checking.verify.forming_errors`.
    """
    for cert in certs:
        P = np.array(cert["barrier"]["P"])
        p = cert["barrier"]["p"]
        pr = cert["problem"]
        Li = np.linalg.inv(np.linalg.cholesky(P))
        H_h = np.array(pr["initial"]["H"]) / pr["initial"]["h"]
        S_s = np.array(pr["safe"]["S"]) / pr["safe"]["s"]
        for cstar in (
            p * np.linalg.eigvalsh(Li @ H_h @ Li.T).min(),  # I ⊆ B becomes singular
            p * np.linalg.eigvalsh(Li @ S_s @ Li.T).max(),  # B ⊆ S becomes singular
        ):
            for k in range(-6, 7):
                c = _with_P(cert, cstar * (1 + k * 2.2e-16) * P)
                assert _contradictions(c) == [], k


@FAST
@given(st.data())
def test_float_and_exact_never_contradict(certs, data):
    """Random perturbations of real certificates, from far away to within rounding of the
    original numbers: a float 'pass' is always proved, a float 'fail' always violated."""
    cert = copy.deepcopy(data.draw(st.sampled_from(certs)))
    scale = st.sampled_from([1e-15, 1e-12, 1e-9, 1e-6, 1e-3, 0.1, 1.0])
    for section, key in data.draw(
        st.lists(
            st.sampled_from(
                [
                    ("barrier", "P"),
                    ("barrier", "p"),
                    ("controller", "K"),
                    ("multipliers", "G"),
                    ("multipliers", "T"),
                    ("multipliers", "sigma2"),
                ]
            ),
            min_size=1,
            max_size=3,
        )
    ):
        if key not in cert.get(section, {}):
            continue
        x = np.array(cert[section][key], dtype=float)
        seed = data.draw(st.integers(0, 2**32 - 1))
        delta = np.random.default_rng(seed).standard_normal(x.shape) * data.draw(scale)
        if key in ("P", "T"):
            delta = (delta + delta.T) / 2 if x.ndim == 2 else delta
        y = x * (1 + delta) if data.draw(st.booleans()) else x + delta
        cert[section][key] = y.tolist()
    assert _contradictions(cert) == []


def _vertices(cert: dict[str, Any]) -> list[tuple[np.ndarray, np.ndarray]]:
    return [(np.array(v["A"]), np.array(v["B"])) for v in cert["problem"]["system"]["vertices"]]


def _rejected(cert: dict[str, Any], exact: bool = False) -> bool:
    with np.errstate(all="ignore"):
        return not verify_certificate(cert, exact=exact).valid


def test_open_loop_gain_is_rejected(certs):
    """K = 0: Example 1 and the double integrator are open-loop unstable (independently: an
    eigenvalue of some A_i with real part >= 0), so no barrier can be certified."""
    for cert in certs:
        c = copy.deepcopy(cert)
        K = np.zeros_like(np.array(c["controller"]["K"]))
        if max(np.linalg.eigvals(A).real.max() for A, _ in _vertices(c)) >= 0:
            c["controller"]["K"] = K.tolist()
            assert _rejected(c) and _rejected(c, exact=True)


@FAST
@given(st.data())
def test_gain_making_a_vertex_unstable_is_rejected(certs, data):
    """K' = c K + t D: whenever some vertex closed loop A_i + B_i K' has an eigenvalue with
    real part >= 0 (numpy, independently of the verifier), the certificate is rejected."""
    cert = copy.deepcopy(data.draw(st.sampled_from(certs)))
    K = np.array(cert["controller"]["K"])
    c = data.draw(st.floats(-2.0, 3.0))
    t = data.draw(st.sampled_from([0.0, 0.1, 1.0, 5.0]))
    D = np.random.default_rng(data.draw(st.integers(0, 2**32 - 1))).standard_normal(K.shape)
    K2 = c * K + t * D
    cert["controller"]["K"] = K2.tolist()
    worst = max(np.linalg.eigvals(A + B @ K2).real.max() for A, B in _vertices(cert))
    if worst >= 0:
        assert _rejected(cert)
    elif not _rejected(cert):
        assert worst < 0  # the contrapositive, stated: a valid certificate is Hurwitz


def _boundary_points(M: np.ndarray, level: float, k: int, seed: int) -> np.ndarray:
    """k points on the boundary of E(M, level) = {x : x'Mx = level} (rows)."""
    z = np.random.default_rng(seed).standard_normal((k, M.shape[0]))
    z /= np.linalg.norm(z, axis=1, keepdims=True)
    L = np.linalg.cholesky(M)
    return np.sqrt(level) * np.linalg.solve(L.T, z.T).T


@FAST
@given(st.data())
def test_resized_barrier_breaking_containment_is_rejected(certs, data):
    """Scale the barrier E(P, p) by changing p: when sampling finds a point of I outside B,
    a point of B outside S, or (saturated) a point of B outside the slab D_u, the verifier
    rejects the certificate."""
    cert = copy.deepcopy(data.draw(st.sampled_from(certs)))
    P = np.array(cert["barrier"]["P"])
    p = cert["barrier"]["p"] * data.draw(st.floats(0.05, 3.0))
    cert["barrier"]["p"] = p
    pr = cert["problem"]
    H, h = np.array(pr["initial"]["H"]), pr["initial"]["h"]
    S, s = np.array(pr["safe"]["S"]), pr["safe"]["s"]
    seed = data.draw(st.integers(0, 2**32 - 1))
    xI = _boundary_points(H, h, 200, seed)
    xB = _boundary_points(P, p, 200, seed + 1)
    broken = bool(
        (np.einsum("ki,ij,kj->k", xI, P, xI) > p * (1 + 1e-9)).any()
        or (np.einsum("ki,ij,kj->k", xB, S, xB) > s * (1 + 1e-9)).any()
    )
    if "G" in cert.get("multipliers", {}):
        KG = np.array(cert["controller"]["K"]) - np.array(cert["multipliers"]["G"])
        u = np.array(pr["saturation"]["u_max"])
        broken |= bool((np.abs(xB @ KG.T) > u * (1 + 1e-9)).any())
    if broken:
        assert _rejected(cert)


def test_zero_barrier_level_rejected_in_both_modes(example1_cert):
    """Regression (found by the structure fuzzer): p = 0 made the exact mode raise
    ZeroDivisionError (P / p in Fraction arithmetic)."""
    cert = copy.deepcopy(example1_cert)
    cert["barrier"]["p"] = 0
    assert _rejected(cert) and _rejected(cert, exact=True)


def test_gain_radius_float_pass_is_proved_exactly_on_a_badly_scaled_condition(certs):
    """Regression (found by the property above): nominal.yaml's corollary5 certificate with
    K moved by 1e-3 (seed 4): the float radius check of (29) passed on the equilibrated
    enclosure while the exact radius condition (Gershgorin on the unscaled matrix) was
    violated.  The exact condition is now stated on the equilibrated matrix, with the
    Frobenius (Weyl) form where it is better: both modes agree."""
    cert = copy.deepcopy(certs[2])
    assert cert["method"] == "corollary5"
    K = np.asarray(cert["controller"]["K"], dtype=float)
    cert["controller"]["K"] = (
        K + np.random.default_rng(4).standard_normal(K.shape) * 1e-3
    ).tolist()
    assert _contradictions(cert) == []
    e = verify_certificate(cert, exact=True)
    radius = [r for r in e.results if "for every |dK_ij| <= r" in r.name]
    assert radius and all(r.status == "proved" for r in radius)
