"""The two containment formulations (methods/containment.py): the exact one dominates the
paper's; the objectives, the sigma1 and h searches (studies/search.py), ``lmisafe compare``.

The claim under test (derived in ``lmisafe.methods.theorem4``): every point of the paper's
LMIs maps to a point of the exact formulation with the same barrier set, so the exact
formulation is feasible whenever the paper's is and certifies a barrier at least as large.
Barriers are compared as sets (trace / log det of (P/p)^-1, largest h).  Tolerance: the
exact optimum may fall short of the paper's by at most 1e-5 relative (solver accuracy and
the margin 1e-6, which scales with p in the map); the largest h by the bisection tolerance.
"""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
from typer.testing import CliRunner

import lmisafe
from lmisafe.checking.certificate import Certificate
from lmisafe.cli.app import app
from lmisafe.methods.loading import problem_from_dict
from lmisafe.studies.search import H_REL_TOL

runner = CliRunner()
REL = 1e-5


def _design(problem, **design):
    pr = problem.with_changes(design=replace(problem.design, **design))
    return lmisafe.design(pr)


def _verifies(cert) -> bool:
    return (
        lmisafe.verify_certificate(cert).valid
        and lmisafe.verify_certificate(cert, exact=True).valid
    )


def _random_problem(seed: int):
    """A small random saturated problem: n = 2, N = 2 vertices, one input, unstable A."""
    rng = np.random.default_rng(seed)
    A0 = rng.normal(size=(2, 2))
    verts = []
    for _ in range(2):
        A = A0 + 0.2 * rng.normal(size=(2, 2))
        B = np.array([[0.0], [1.0]]) + 0.3 * rng.normal(size=(2, 1))
        verts.append({"A": A.round(3).tolist(), "B": B.round(3).tolist()})
    M = rng.normal(size=(2, 2))
    S = (M @ M.T + np.eye(2)).round(3)
    return problem_from_dict(
        {
            "name": f"random{seed}",
            "system": {"vertices": verts},
            "saturation": {"u_max": [float(rng.uniform(0.5, 2.0))]},
            "initial": {"H": (S * 4).tolist(), "h": 0.1},
            "safe": {"S": S.tolist(), "s": float(rng.choice([0.5, 1.0, 3.0]))},
            "solver": {"fallback": False},  # SCS at 1e-9 on infeasible ones costs seconds
        },
        source=f"random{seed}",
    )


def _bundled(problems_dir):
    out = [lmisafe.load_problem(problems_dir / f) for f in ("example1.yaml", "example2.yaml")]
    out.append(lmisafe.load_problem(problems_dir / "example1.yaml", ["safe.s=4"]))
    out.append(lmisafe.load_problem(problems_dir / "nominal.yaml"))
    return out


def _assert_dominates(problem, objective, key):
    paper = _design(problem, objective=objective, formulation="paper")
    exact = _design(problem, objective=objective, formulation="exact")
    if paper.feasible:
        assert exact.feasible, (problem.name, exact.message)
        pm = Certificate.of(paper.certificate).barrier_measures()
        em = Certificate.of(exact.certificate).barrier_measures()
        assert em[key] >= pm[key] - REL * abs(pm[key]), (problem.name, objective, pm, em)
        assert _verifies(exact.certificate)
    return paper, exact


# --------------------------------------------------------------------------- dominance


@pytest.mark.parametrize("objective,key", [("max-trace", "trace_B"), ("max-logdet", "logdet_B")])
def test_exact_dominates_paper_on_bundled(problems_dir, objective, key):
    for pr in _bundled(problems_dir):
        paper, _ = _assert_dominates(pr, objective, key)
        assert paper.feasible, pr.name  # all bundled problems are paper-feasible


def test_exact_dominates_paper_on_random_problems():
    """max-trace on 6 seeded problems; the largest h on those the paper certifies."""
    feasible = 0
    for seed in range(1, 7):
        pr = _random_problem(seed)
        paper, _ = _assert_dominates(pr, "max-trace", "trace_B")
        feasible += paper.feasible
        if paper.feasible:
            paper_h = _design(pr, objective="max-h", formulation="paper")
            hp = paper_h.certificate["problem"]["initial"]["h"]
            he = _design(pr, objective="max-h", formulation="exact")
            assert he.feasible and _verifies(he.certificate)
            assert he.certificate["problem"]["initial"]["h"] >= hp * (1 - H_REL_TOL)
    assert feasible >= 3  # the sample is not vacuous


def test_exact_dominates_paper_for_given_K(example1_cert, problems_dir):
    K = example1_cert["controller"]["K"]
    pr = lmisafe.load_problem(
        problems_dir / "example1.yaml",
        ["design.method=theorem4-analysis", f"controller.K={json.dumps(K)}"],
    )
    paper, exact = _assert_dominates(pr, "max-trace", "trace_B")
    assert paper.feasible and exact.certificate["method"] == "theorem4-analysis"
    assert np.allclose(exact.certificate["controller"]["K"], K)


@pytest.mark.parametrize("s,paper_h,exact_h", [(4.0, (0.68, 0.70), (1.2, 1.25)), (1.0, None, None)])
def test_largest_h_example1(problems_dir, s, paper_h, exact_h):
    """The issue's measurement: s = 4: paper (sigma1 = 1) ~0.693, exact ~1.23; s = 1 equal."""
    pr = lmisafe.load_problem(problems_dir / "example1.yaml", [f"safe.s={s}"])
    paper = _design(pr, objective="max-h")
    exact = _design(pr, objective="max-h", formulation="exact")
    assert paper.feasible and exact.feasible
    hp = paper.certificate["problem"]["initial"]["h"]
    he = exact.certificate["problem"]["initial"]["h"]
    assert he >= hp * (1 - H_REL_TOL)
    if paper_h is not None:
        assert paper_h[0] <= hp < paper_h[1] and exact_h[0] <= he < exact_h[1]
    else:
        assert he == pytest.approx(hp, rel=5 * H_REL_TOL)
    for res in (paper, exact):
        assert _verifies(res.certificate)
        assert res.problem.h == res.certificate["problem"]["initial"]["h"]


def test_sigma1_auto_exact_never_worse(problems_dir):
    """sigma1 auto improves on sigma1 = 1 where s != 1, and exact is never worse than it."""
    pr = lmisafe.load_problem(problems_dir / "example1.yaml", ["safe.s=4"])
    fixed = _design(pr, objective="max-h")
    auto = _design(pr, objective="max-h", sigma1_auto=True)
    exact = _design(pr, objective="max-h", formulation="exact")
    h = {
        k: r.certificate["problem"]["initial"]["h"]
        for k, r in (("fixed", fixed), ("auto", auto), ("exact", exact))
    }
    assert h["auto"] > 1.5 * h["fixed"]
    assert h["exact"] >= h["auto"] * (1 - H_REL_TOL)
    s1 = auto.certificate["search"]["sigma1"]
    assert auto.certificate["problem"]["design"]["sigma1"] == s1  # certificate for that sigma1
    assert _verifies(auto.certificate)
    for objective, key in (("max-trace", "trace_B"), ("max-logdet", "logdet_B")):
        a = _design(pr, objective=objective, sigma1_auto=True)
        e = _design(pr, objective=objective, formulation="exact")
        me, ma = (Certificate.of(r.certificate).barrier_measures() for r in (e, a))
        assert me[key] >= ma[key]
        assert _verifies(a.certificate)


# --------------------------------------------------------------------------- certificates


@pytest.mark.parametrize(
    "overrides",
    [
        ["design.formulation=exact"],
        ["design.formulation=exact", "design.objective=max-logdet"],
        ["design.formulation=exact", "design.objective=feasibility"],
        ["design.formulation=exact", "design.method=corollary5", "design.objective=max-h"],
        ["design.objective=max-logdet"],
        ["design.method=corollary5", "design.objective=max-h"],
        ["design.sigma1=auto", "design.objective=feasibility"],
    ],
)
def test_new_certificates_verify_float_and_exact_via_cli(problems_dir, tmp_path, overrides):
    out = tmp_path / "c.json"
    args = ["design", str(problems_dir / "example2.yaml"), "--out", str(out), "--quiet"]
    for o in overrides:
        args += ["--set", o]
    r = runner.invoke(app, args)
    assert r.exit_code == 0, r.output
    cert = json.loads(out.read_text())
    for extra in ([], ["--exact"]):
        v = runner.invoke(app, ["verify", str(out), "--quiet", *extra])
        assert v.exit_code == 0, v.output
    want = "exact" if "design.formulation=exact" in overrides else "paper"
    assert cert["formulation"] == want == cert["problem"]["design"]["formulation"]
    if want == "exact":
        assert cert["barrier"]["p"] == 1.0
        assert not {"sigma1", "sigma2"} & set(cert["multipliers"])


def test_exact_certificate_tampering(problems_dir):
    res = _design(lmisafe.load_problem(problems_dir / "example1.yaml"), formulation="exact")
    cert = res.certificate
    # Claiming the paper formulation: verify finds sigma1, sigma2 itself (issue 16) and says
    # so, and the paper's conditions then reject it (p = 1 is not below 1).
    bad = json.loads(json.dumps(cert))
    bad["formulation"] = bad["problem"]["design"]["formulation"] = "paper"
    for exact in (False, True):  # float: p < 1 fails by 5e-7, within rounding or not
        rep = lmisafe.verify_certificate(bad, exact=exact)
        assert not rep.valid
        assert any("found by verify" in w for w in rep.warnings)
    assert lmisafe.verify_certificate(bad, exact=True).status == "rejected"
    # A formulation key that disagrees with the embedded problem -> malformed.
    bad = json.loads(json.dumps(cert))
    bad["formulation"] = "paper"
    with pytest.raises(lmisafe.InputError):
        lmisafe.verify_certificate(bad)
    # A larger initial set than certified -> I ⊆ B fails, exactly.
    bad = json.loads(json.dumps(cert))
    bad["problem"]["initial"]["h"] = 0.9
    rep = lmisafe.verify_certificate(bad, exact=True)
    assert not rep.valid and any(r.equation == "I ⊆ B" for r in rep.failures)


def test_max_h_certificate_is_for_the_largest_level(problems_dir):
    """The certificate's h is certified (re-design at h succeeds) and is the largest: the
    exact formulation is infeasible 1% above it.  Independent check of the saturated closed
    loop on the barrier boundary: x'P(Ax + B sat(Kx)) < 0 at sampled boundary points."""
    pr = lmisafe.load_problem(problems_dir / "example1.yaml", ["safe.s=4"])
    res = _design(pr, objective="max-h", formulation="exact")
    cert = res.certificate
    h = cert["problem"]["initial"]["h"]
    assert cert["objective"] == "max-h" and h >= 1.2
    again = _design(pr.with_changes(h=h), objective="feasibility", formulation="exact")
    assert again.feasible
    above = _design(pr.with_changes(h=1.01 * h), objective="feasibility", formulation="exact")
    assert above.status == "infeasible"
    P = np.array(cert["barrier"]["P"])
    K = np.array(cert["controller"]["K"])
    A = np.array(cert["problem"]["system"]["vertices"][0]["A"])
    B = np.array(cert["problem"]["system"]["vertices"][0]["B"])
    x = lmisafe.model.sets.boundary_points(P, 1.0, 2000, np.random.default_rng(1))
    u = np.clip(x @ K.T, -0.3, 0.3)
    vdot = np.einsum("ij,jk,ik->i", x, P, x @ A.T + u @ B.T)
    assert vdot.max() < 0
    assert lmisafe.model.sets.containment_ratio(P, 1.0, np.eye(2), 4.0) <= 1.0
    assert lmisafe.model.sets.containment_ratio(np.eye(2), h, P, 1.0) <= 1.0


# --------------------------------------------------------------------------- usage errors


@pytest.mark.parametrize(
    "overrides",
    [
        ["design.formulation=lossless"],
        ["design.objective=max-volume"],
        ["design.formulation=exact", "design.sigma1=auto"],
        ["design.sigma1=automatic"],
    ],
)
def test_bad_combinations_exit_2(problems_dir, overrides):
    args = ["design", str(problems_dir / "example1.yaml")]
    for o in overrides:
        args += ["--set", o]
    r = runner.invoke(app, args)
    assert r.exit_code == 2, r.output
    assert "design." in r.output


def test_objective_the_method_cannot_do_exits_2(problems_dir, monkeypatch):
    """A method that declares only the paper's objectives (e.g. theorem3) rejects max-h and
    the exact formulation at load time."""
    from lmisafe.methods import GIVEN, REGISTRY, Method, _load_all

    _load_all()
    base = REGISTRY["corollary5"]
    monkeypatch.setitem(
        REGISTRY,
        "theorem3",
        Method(
            "theorem3",
            "stub",
            base.fields,
            base.conditions,
            base.formulate,
            "",
            gain=GIVEN,
            default_rank=0,
        ),
    )
    for o in ("design.objective=max-h", "design.formulation=exact"):
        r = runner.invoke(
            app,
            [
                "design",
                str(problems_dir / "nominal.yaml"),
                "--set",
                "controller.K=[[-1, -1]]",
                "--set",
                o,
            ],
        )
        assert r.exit_code == 2, r.output
        assert "theorem3" in r.output


def test_compare_cli(problems_dir):
    args = ["compare", str(problems_dir / "nominal.yaml"), "--json", "--objective", "max-h"]
    r = runner.invoke(app, args)
    assert r.exit_code == 0, r.output
    rows = json.loads(r.stdout)["rows"]
    assert [x["formulation"] for x in rows] == ["paper", "paper", "exact"]
    assert all(x["status"] == "feasible" and x["objective"] == "max-h" for x in rows)
    exact = rows[2]
    assert exact["sigma1"] is None and rows[1]["sigma1"] > 0
    for x in rows[:2]:
        assert exact["largest_h"] >= x["largest_h"] * (1 - H_REL_TOL)
        assert 0 < x["volume_ratio"] <= 1 + 1e-9
    bad = runner.invoke(app, ["compare", str(problems_dir / "nominal.yaml"), "--objective", "x"])
    assert bad.exit_code == 2
