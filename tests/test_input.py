"""Every bad-input class: exit 2, a message naming file, field, expected and found; no
traceback, no output file."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

import lmisafe
from lmisafe.cli.app import app
from lmisafe.errors import InputError

runner = CliRunner()
PROBLEMS = Path(__file__).resolve().parent.parent / "problems"

GOOD = {
    "name": "t",
    "system": {"vertices": [{"A": [[0.8, 0.7], [-0.4, -0.6]], "B": [[1, 1], [1, 1]]}]},
    "saturation": {"u_max": [0.3, 0.3]},
    "initial": {"H": [[1, 0], [0, 1]], "h": 0.16},
    "safe": {"S": [[1, 0], [0, 1]], "s": 1.0},
}


def write(tmp_path: Path, data, name="p.yaml") -> Path:
    f = tmp_path / name
    f.write_text(data if isinstance(data, str) else yaml.safe_dump(data))
    return f


def mutate(path: str, value):
    import copy

    d = copy.deepcopy(GOOD)
    node = d
    keys = path.split(".")
    for k in keys[:-1]:
        node = node[int(k)] if k.isdigit() else node[k]
    last = keys[-1]
    if value is DELETE:
        del node[last]
    else:
        node[int(last) if last.isdigit() else last] = value
    return d


DELETE = object()

CASES = [
    ("unknown key", lambda: {**GOOD, "initail": {"H": [[1]], "h": 1}}, "initail"),
    ("missing section", lambda: mutate("safe", DELETE), "safe"),
    ("non-numeric entry", lambda: mutate("initial.h", "abc"), "initial.h"),
    ("non-finite entry", lambda: mutate("initial.h", float("inf")), "initial.h"),
    (
        "nan in matrix",
        lambda: mutate("system.vertices.0.A", [[float("nan"), 0], [0, 1]]),
        "system.vertices[0].A[0][0]",
    ),
    (
        "A not square",
        lambda: mutate("system.vertices.0.A", [[1, 2, 3], [4, 5, 6]]),
        "system.vertices[0].A",
    ),
    ("B rows != n", lambda: mutate("system.vertices.0.B", [[1, 1]]), "system.vertices[0].B"),
    (
        "vertices of different sizes",
        lambda: mutate(
            "system.vertices",
            [
                {"A": [[1, 0], [0, 1]], "B": [[1], [1]]},
                {"A": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "B": [[1], [1], [1]]},
            ],
        ),
        "system.vertices[1].A",
    ),
    ("u_max length", lambda: mutate("saturation.u_max", [0.3]), "saturation.u_max"),
    ("u_max <= 0", lambda: mutate("saturation.u_max", [0.3, 0]), "saturation.u_max[1]"),
    ("H not symmetric", lambda: mutate("initial.H", [[1, 0.5], [0, 1]]), "initial.H"),
    ("H not PD", lambda: mutate("initial.H", [[1, 0], [0, -1]]), "initial.H"),
    ("S not PD", lambda: mutate("safe.S", [[0, 0], [0, 0]]), "safe.S"),
    ("h <= 0", lambda: mutate("initial.h", 0), "initial.h"),
    ("s <= 0", lambda: mutate("safe.s", -1), "safe.s"),
    ("margin <= 0", lambda: {**GOOD, "design": {"margin": 0}}, "design.margin"),
    ("unknown method", lambda: {**GOOD, "design": {"method": "theorem9"}}, "design.method"),
    ("unknown solver", lambda: {**GOOD, "solver": {"name": "gurobi"}}, "solver.name"),
    (
        "theorem4 without saturation",
        lambda: {**mutate("saturation", DELETE), "design": {"method": "theorem4"}},
        "design.method",
    ),
    ("boolean as number", lambda: mutate("initial.h", True), "initial.h"),
    ("K wrong shape", lambda: {**GOOD, "controller": {"K": [[1, 2]]}}, "controller.K"),
]


@pytest.mark.parametrize("label,make,field", CASES, ids=[c[0] for c in CASES])
def test_bad_input_exit_2(tmp_path, label, make, field):
    f = write(tmp_path, make())
    out = tmp_path / "cert.json"
    r = runner.invoke(app, ["design", str(f), "--out", str(out)])
    assert r.exit_code == 2, (label, r.output)
    assert "Traceback" not in r.output
    assert str(f) in r.output and field in r.output, r.output
    assert "expected" in r.output
    assert not out.exists()
    with pytest.raises(InputError) as ei:
        lmisafe.load_problem(f)
    assert ei.value.field is not None and field in str(ei.value)


@pytest.mark.parametrize(
    "content,needle",
    [
        ("", "empty"),
        ("system: [1, 2\n", "not valid YAML"),
        ("- 1\n- 2\n", "mapping"),
        ("!!python/object/apply:os.system ['echo pwned']\n", "not valid YAML"),
        ("name: !!python/object:builtins.dict {}\n", "not valid YAML"),
    ],
    ids=["empty", "broken", "list", "python-tag-apply", "python-tag-object"],
)
def test_bad_files(tmp_path, content, needle):
    f = write(tmp_path, content)
    r = runner.invoke(app, ["design", str(f)])
    assert r.exit_code == 2, r.output
    assert needle in r.output and str(f) in r.output
    assert "Traceback" not in r.output


def test_binary_and_missing_files(tmp_path):
    b = tmp_path / "b.yaml"
    b.write_bytes(b"\x00\x01\x02\xff")
    r = runner.invoke(app, ["design", str(b)])
    assert r.exit_code == 2 and "binary" in r.output
    r = runner.invoke(app, ["design", str(tmp_path / "missing.yaml")])
    assert r.exit_code == 2 and "not found" in r.output


def test_yaml_python_tag_never_executed(tmp_path):
    marker = tmp_path / "pwned"
    f = write(tmp_path, f"!!python/object/apply:os.system ['touch {marker}']\n")
    runner.invoke(app, ["design", str(f)])
    assert not marker.exists()


@pytest.mark.parametrize(
    "opt,field",
    [
        ("initail.h=0.5", "initail"),
        ("initial.hh=0.5", "hh"),
        ("initial.h=abc", "initial.h"),
        ("saturation.u_max[5]=1", "saturation.u_max[5]"),
        ("noequals", "PATH=VALUE"),
    ],
)
def test_bad_set(tmp_path, opt, field):
    f = write(tmp_path, GOOD)
    r = runner.invoke(app, ["design", str(f), "--set", opt])
    assert r.exit_code == 2, r.output
    assert field in r.output


def test_set_numeric_string_and_new_section(tmp_path):
    f = write(tmp_path, GOOD)
    p = lmisafe.load_problem(
        f, ["design.margin=1e-7", "solver.name=scs", "saturation.u_max[1]=0.4"]
    )
    assert p.design.margin == 1e-7  # YAML 1.1 reads 1e-7 as a string: accepted as a number
    assert p.solver.name == "scs"
    assert list(p.u_max) == [0.3, 0.4]


def test_nominal_form_and_scalar_u_max(tmp_path):
    d = {k: v for k, v in GOOD.items() if k != "system"}
    d["system"] = {"A": [[0.8, 0.7], [-0.4, -0.6]], "B": [[1, 1], [1, 1]]}
    d["saturation"] = {"u_max": 0.3}
    p = lmisafe.load_problem(write(tmp_path, d))
    assert p.N == 1 and list(p.u_max) == [0.3, 0.3]
    assert p.method == "theorem4"


def test_default_methods(tmp_path):
    assert lmisafe.load_problem(write(tmp_path, GOOD)).method == "theorem4"
    d = {k: v for k, v in GOOD.items() if k != "saturation"}
    assert lmisafe.load_problem(write(tmp_path, d)).method == "corollary5"


def test_oversized_file_refused(tmp_path):
    f = tmp_path / "big.yaml"
    f.write_text("# " + "x" * (11 * 1024 * 1024))
    r = runner.invoke(app, ["design", str(f)])
    assert r.exit_code == 2 and "limit" in r.output


def test_duplicate_yaml_keys_are_refused_naming_both_lines(tmp_path):
    """YAML's "last one wins" would let an appended second ``initial:`` change the design."""
    f = tmp_path / "dup.yaml"
    f.write_text(
        (PROBLEMS / "example1.yaml").read_text() + "initial:\n  H: [[1, 0], [0, 1]]\n  h: 0.9\n"
    )
    r = runner.invoke(app, ["design", str(f), "--json"])
    assert r.exit_code == 2
    doc = json.loads(r.stdout)
    assert "duplicate key 'initial'" in doc["message"] and "lines" in doc["message"]


@pytest.mark.parametrize(
    "setting",
    ["saturation.u_max=[1e300,0.3]", "saturation.u_max=[1e160,0.3]", "initial.h=1e-200"],
)
def test_numbers_whose_squares_overflow_are_bad_input_at_once(setting):
    """(on main this ran for minutes after an overflow warning)"""
    r = runner.invoke(app, ["design", str(PROBLEMS / "example1.yaml"), "--set", setting])
    assert r.exit_code == 2, r.output
    assert "magnitude" in r.output or "between" in r.output


def test_input_bound_overflow_is_bad_input():
    args = ["--set", "design.method=corollary5", "--set", "design.input_bound=1e300"]
    r = runner.invoke(app, ["design", str(PROBLEMS / "example1.yaml"), *args])
    assert r.exit_code == 2, r.output
    assert "design.input_bound" in r.output


def test_special_problem_files_are_refused():
    r = runner.invoke(app, ["design", "/dev/zero"])
    assert r.exit_code == 2 and "special file" in r.output


def test_mixed_unit_spd_matrices_are_accepted(tmp_path):
    """S = diag(1e-12, 1e12) is positive definite (states in very different units)."""
    d = yaml.safe_load((PROBLEMS / "example1.yaml").read_text())
    d["safe"]["S"] = [[1e-12, 0.0], [0.0, 1e12]]
    d["initial"]["H"] = [[1e-10, 0.0], [0.0, 1e14]]
    lmisafe.problem_from_dict(d, source="mixed")


def test_a_named_solver_that_is_not_installed_is_bad_input(tmp_path, monkeypatch):
    """Issue 26: ``solver.name: qics`` without QICS was a silent fall back to Clarabel (a
    32 x 16 program then ran for minutes); now exit 2, naming the extra to install."""
    from lmisafe.model import loading

    monkeypatch.setitem(loading.OPTIONAL_SOLVERS, "qics", ("lmisafe_no_such_module", "large"))
    f = write(tmp_path, {**GOOD, "solver": {"name": "qics"}})
    out = tmp_path / "cert.json"
    r = runner.invoke(app, ["design", str(f), "--out", str(out)])
    assert r.exit_code == 2, r.output
    assert "solver.name" in r.output and "lmisafe[large]" in r.output, r.output
    assert "Traceback" not in r.output and not out.exists()
    plain = write(tmp_path, GOOD, "plain.yaml")
    r = runner.invoke(app, ["design", str(plain), "--set", "solver.name=qics"])
    assert r.exit_code == 2 and "lmisafe[large]" in r.output, r.output
    # installed (the test extra has it): accepted
    monkeypatch.setitem(loading.OPTIONAL_SOLVERS, "qics", ("qics", "large"))
    assert lmisafe.load_problem(f).solver.name == "qics"
