"""Farkas certificates (checking/infeasibility.py, solving/farkas.py, methods/operator.py).

Oracles: the verified feasibility boundary of Example 1 (paper formulation, 0.6926: a
feasible point at 0.69 must never be "proved infeasible", and 0.70 is proved); a two-line
hand-made program whose Farkas certificate is known in closed form; tampered duals, which
must be rejected in both modes; and the affine operator read off cvxpy, compared with the
cvxpy expressions at random points.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest

import lmisafe
from lmisafe.checking.infeasibility import MIN_RADIUS, check_farkas, prove
from lmisafe.errors import InputError
from lmisafe.methods.operator import AffineBlock, AffineProgram, formulation_program
from lmisafe.solving.farkas import dual_ray
from lmisafe.status import Status
from lmisafe.studies.pipeline import build_formulation


def _form(name: str, *overrides: str):
    return build_formulation(lmisafe.load_problem(f"problems/{name}", list(overrides)))


@pytest.fixture(scope="module")
def ex2_infeasible():
    form = _form("example2.yaml", "initial.h=0.51")
    duals = dual_ray(form, bounded=False)
    assert duals is not None
    return form, formulation_program(form, False), duals


def test_example2_past_its_boundary_is_proved_in_both_modes(ex2_infeasible):
    form, program, duals = ex2_infeasible
    ev = prove(program, duals, False, "")
    assert ev.proved and ev.radius >= MIN_RADIUS
    exact = check_farkas(program, duals, ev.radius, exact=True)
    assert exact.status is Status.VALID, exact.message
    assert "no point satisfies the LMIs with margin 1e-06" in ev.claim(form.margin)


def test_example1_boundary_oracle():
    """0.69 is feasible and verified (the bisection boundary is 0.6926): no ray; 0.70 is
    proved with the Y bound (Theorem 4 past its boundary is only asymptotically infeasible)."""
    inside = _form("example1.yaml", "initial.h=0.69")
    assert dual_ray(inside, False) is None and dual_ray(inside, True) is None
    outside = _form("example1.yaml", "initial.h=0.70")
    duals = dual_ray(outside, True)
    assert duals is not None
    ev = prove(formulation_program(outside, True), duals, True, outside.bounded_note)
    assert ev.proved
    assert any(name.startswith("bound") for name in duals)


@pytest.mark.parametrize("exact", [False, True])
def test_tampered_duals_are_rejected(ex2_infeasible, exact):
    _, program, duals = ex2_infeasible
    ev = prove(program, duals, False, "")
    name = next(n for n in duals if np.ndim(duals[n]) == 2)
    negated = copy.deepcopy(duals)
    negated[name] = (-np.asarray(negated[name])).tolist()
    assert not check_farkas(program, negated, ev.radius, exact=exact).valid
    zeroed = {n: (np.zeros_like(np.asarray(v)) + 0.0).tolist() for n, v in duals.items()}
    assert not check_farkas(program, zeroed, ev.radius, exact=exact).valid
    # a radius far beyond what the residual allows
    assert not check_farkas(program, duals, 1e30, exact=exact).valid


def test_malformed_duals_are_input_errors(ex2_infeasible):
    _, program, duals = ex2_infeasible
    missing = dict(duals)
    missing.pop(next(iter(missing)))
    with pytest.raises(InputError, match=r"farkas\.duals"):
        check_farkas(program, missing, 1.0)
    with pytest.raises(InputError, match="unknown"):
        check_farkas(program, {**duals, "bogus": [1.0]}, 1.0)
    name = next(iter(duals))
    with pytest.raises(InputError, match="shape"):
        check_farkas(program, {**duals, name: [[1.0]]}, 1.0)


def test_hand_made_certificate():
    """x >= 1 and -x >= 0 (one coordinate): 1*(x - 1) + 1*(-x) = -1 < 0 for every x, an exact
    certificate (residual 0): proved for any radius, in both modes; the wrong weights fail."""
    program = AffineProgram(
        ("x",),
        (
            AffineBlock("x >= 1", "nonneg", np.array([-1.0]), np.array([[1.0]])),
            AffineBlock("-x >= 0", "nonneg", np.array([0.0]), np.array([[-1.0]])),
        ),
    )
    good = {"x >= 1": [1.0], "-x >= 0": [1.0]}
    for exact in (False, True):
        chk = check_farkas(program, good, 1e12, exact=exact)
        assert chk.valid
        # exact: residual 0, any radius; float: only the a priori rounding bound limits it
        assert chk.largest_radius == float("inf") if exact else chk.largest_radius > 1e14
        bad = check_farkas(program, {"x >= 1": [1.0], "-x >= 0": [0.5]}, 10.0, exact=exact)
        assert not bad.valid  # residual 0.5: -1 + 10 * 0.5 >= 0
        assert check_farkas(program, {"x >= 1": [1.0], "-x >= 0": [0.5]}, 1.0, exact=exact).valid


def test_operator_matches_the_cvxpy_expressions():
    """S_0 + sum_j x_j S_j equals the cvxpy constraint expressions at random points."""
    form = _form("example2.yaml", "design.formulation=exact")
    program = formulation_program(form, True)
    cons = form.constraints + form.bounded_constraints
    rng = np.random.default_rng(0)
    variables = {v.id: v for c in cons for v in c.variables()}
    order = sorted(variables.values(), key=lambda v: (v.name(), v.id))
    for _ in range(3):
        x = []
        for v in order:
            val = rng.normal(size=v.shape)
            if len(v.shape) == 2 and v.is_symmetric():
                val = (val + val.T) / 2
                x += [val[a, b] for a in range(v.shape[0]) for b in range(a, v.shape[0])]
            else:
                x += list(np.asarray(val).reshape(-1))
            v.value = val
        from cvxpy.constraints.psd import PSD

        for c, blk in zip(cons, program.blocks, strict=True):
            got = blk.constant + np.tensordot(np.array(x), blk.coefficients, axes=1)
            if isinstance(c, PSD):
                want = np.asarray(c.args[0].value)
            else:
                small, big = c.args
                want = np.atleast_1d(np.asarray((big - small).value)).reshape(-1)
            np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)


# --------------------------------------------------------------------------- certificates


def _cli():
    from typer.testing import CliRunner

    from lmisafe.cli.app import app

    return CliRunner(), app


@pytest.fixture(scope="module")
def infeasibility_file(tmp_path_factory):
    runner, app = _cli()
    out = tmp_path_factory.mktemp("inf") / "inf.json"
    r = runner.invoke(
        app, ["design", "problems/example1.yaml", "--set", "initial.h=0.75", "--out", str(out)]
    )
    assert r.exit_code == 1, r.output
    assert "infeasibility certificate written" in r.output
    return out


@pytest.mark.parametrize("mode", [[], ["--exact"]])
def test_infeasibility_certificate_verifies_and_matches_the_schema(infeasibility_file, mode):
    import json

    import jsonschema

    from lmisafe.checking.schema import certificate_schema

    runner, app = _cli()
    r = runner.invoke(app, ["verify", str(infeasibility_file), "--json", *mode])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    assert doc["status"] == "valid" and "have no solution" in doc["certified"]
    assert "Y <= 1000 I" in doc["certified"]  # the bound the proof needed is named
    jsonschema.validate(json.loads(infeasibility_file.read_text()), certificate_schema())


@pytest.mark.parametrize("mode", [[], ["--exact"]])
def test_tampered_infeasibility_certificates_are_rejected(infeasibility_file, tmp_path, mode):
    import json

    runner, app = _cli()
    doc = json.loads(infeasibility_file.read_text())

    def verdict(d):
        f = tmp_path / "t.json"
        f.write_text(json.dumps(d))
        return runner.invoke(app, ["verify", str(f), "-q", *mode]).exit_code

    feasible_h = copy.deepcopy(doc)  # the same duals for a problem that has a solution
    feasible_h["problem"]["initial"]["h"] = 0.5
    assert verdict(feasible_h) == 1
    big = copy.deepcopy(doc)
    big["farkas"]["radius"] = 1e30
    assert verdict(big) == 1
    flipped = copy.deepcopy(doc)
    name = next(n for n, v in flipped["farkas"]["duals"].items() if np.ndim(v) == 2)
    flipped["farkas"]["duals"][name] = (-np.asarray(flipped["farkas"]["duals"][name])).tolist()
    assert verdict(flipped) == 1
    missing = copy.deepcopy(doc)
    missing["farkas"]["duals"].pop(name)
    assert verdict(missing) == 2  # malformed, not "rejected"
    unbounded = copy.deepcopy(doc)
    unbounded["farkas"]["bounded"] = False  # the duals are for the bounded program
    assert verdict(unbounded) == 2  # the bound's dual is then an unknown constraint


def test_infeasible_in_other_units_is_proved_there():
    """Example 1 in units 10^6 smaller (x' = 1e6 x, u' = 1e6 u) past its boundary: proved in
    the balanced coordinates and re-checked from the file, exactly."""
    prob = lmisafe.load_problem(
        "problems/example1.yaml",
        [
            "design.formulation=exact",
            "initial.h=8e11",
            "safe.s=1e12",
            "saturation.u_max=[3e5,3e5]",
        ],
    )
    res = lmisafe.design(prob)
    assert res.status == "infeasible" and res.infeasibility is not None, res.message
    assert "balanced" in lmisafe.verify_certificate(res.infeasibility, exact=True).certified
    assert lmisafe.verify_certificate(res.infeasibility, exact=True).valid


# ------------------------------------------------------------- forged coordinates (issue 26)


def _forged(T: np.ndarray, T_inv: np.ndarray, *, remove_section: bool = False) -> dict:
    """An infeasibility certificate for Example 2 (exact, h = 0.16: feasible, which design
    proves) whose Farkas duals are genuine for the program built in the forged coordinates
    x = T x~: there the margin 1e-6 means ~1e-6 T T' in the user's units, which no point
    meets, so the duals check out against that program."""
    import types

    from lmisafe.checking.infeasibility import prove
    from lmisafe.methods.scaling import Scaling
    from lmisafe.studies.pipeline import _infeasibility_certificate

    prob = lmisafe.load_problem("problems/example2.yaml", ["design.formulation=exact"])
    assert lmisafe.design(prob).status == "feasible"
    scaling = Scaling(T, T_inv, np.ones(prob.n_u), "forged")
    form = build_formulation(prob, scaling)
    duals, bounded = None, False
    for bounded in (False, True):
        duals = dual_ray(form, bounded=bounded)
        if duals is not None:
            break
    assert duals is not None
    ev = prove(formulation_program(form, bounded), duals, bounded, form.bounded_note)
    assert ev.proved  # a genuine proof ... about a program that is not the problem's
    outcome = types.SimpleNamespace(evidence=ev, attempts=[])
    doc = _infeasibility_certificate(prob, form, outcome).document
    if remove_section:
        doc.pop("scaling")
    return doc


@pytest.fixture(scope="module")
def forged_large():
    return _forged(1e4 * np.eye(2), 1e-4 * np.eye(2))


@pytest.mark.parametrize("exact", [False, True])
def test_forged_scaling_never_proves_a_feasible_problem_infeasible(forged_large, exact):
    """Before issue 26 verify rebuilt the program from the recorded ``scaling`` and said
    "no point satisfies the LMIs" of a problem that design proves feasible."""
    rep = lmisafe.verify_certificate(forged_large, exact=exact)
    assert rep.status is Status.REJECTED, rep.message
    assert "scaling" in rep.message and "balancing" in rep.message
    # the same duals with the section removed (no scaling: the identity, which is also
    # Example 2's own balancing) are checked against the problem's own program: not a proof
    bare = copy.deepcopy(forged_large)
    bare.pop("scaling")
    assert not lmisafe.verify_certificate(bare, exact=exact).valid


def test_every_kind_of_forged_scaling_section_is_refused(forged_large):
    base = forged_large

    def with_scaling(**changes) -> dict:
        d = copy.deepcopy(base)
        d["scaling"].update(changes)
        return d

    eye = np.eye(2).tolist()
    cases = {
        "T_inv not T^-1": with_scaling(T=eye, T_inv=(-np.eye(2)).tolist()),
        "consistent but not the balancing": with_scaling(
            T=(2 * np.eye(2)).tolist(), T_inv=(0.5 * np.eye(2)).tolist()
        ),
        "D forged": with_scaling(T=eye, T_inv=eye, D=(3 * np.eye(1)).tolist()),
        "rotated T": with_scaling(T=[[0.0, 1.0], [-1.0, 0.0]], T_inv=[[0.0, -1.0], [1.0, 0.0]]),
    }
    for label, doc in cases.items():
        rep = lmisafe.verify_certificate(doc)
        assert rep.status is Status.REJECTED, (label, rep.message)
        assert "scaling" in rep.message, (label, rep.message)
    # the problem's own (identity) balancing recorded: the scaling is accepted and the duals
    # are then checked against Example 2's real program, where they prove nothing
    own = with_scaling(T=eye, T_inv=eye, D=np.eye(1).tolist())
    rep = lmisafe.verify_certificate(own)
    assert not rep.valid and "scaling" not in rep.message, rep.message


@pytest.mark.parametrize("exact", [False, True])
def test_a_proof_about_numbers_the_writer_chose_is_refused(infeasibility_file, exact):
    """Issue 26 review: a genuine Farkas certificate relabelled so that its verdict means
    nothing -- a problem design answers by a search (sigma1: auto, the paper formulation's
    max-h), a box radius below design's MIN_RADIUS, a bounded program whose y_max the writer
    lowered -- is rejected, each naming why."""
    import json

    doc = json.loads(infeasibility_file.read_text())
    assert doc["farkas"]["bounded"] is True
    assert lmisafe.verify_certificate(doc, exact=exact).valid
    cases = {}
    auto = copy.deepcopy(doc)
    auto["problem"]["design"]["sigma1"] = "auto"
    cases["search"] = auto
    maxh = copy.deepcopy(doc)
    maxh["problem"]["design"]["objective"] = "max-h"
    maxh["objective"] = "max-h"
    cases["search "] = maxh
    small = copy.deepcopy(doc)
    small["farkas"]["radius"] = 1e-7
    cases["radius"] = small
    ymax = copy.deepcopy(doc)
    ymax["problem"]["design"]["y_max"] = 1e-9
    cases["y_max"] = ymax
    for why, d in cases.items():
        rep = lmisafe.verify_certificate(d, exact=exact)
        assert rep.status is Status.REJECTED, (why, rep.message)
        assert why.strip() in rep.message, (why, rep.message)


def test_design_does_not_call_infeasible_what_verify_would_refuse():
    """y_max below the default: the bounded retry's bound is the writer's; design says
    undecided (exit 3) rather than writing a proof that verify rejects."""
    prob = lmisafe.load_problem("problems/example1.yaml", ["initial.h=0.75", "design.y_max=1e-3"])
    res = lmisafe.design(prob)
    assert res.status == "undecided" and res.infeasibility is None, res.message
    assert "y_max" in res.message and res.return_code == 3
