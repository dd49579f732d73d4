"""lmisafe.studies.bounds and `lmisafe bound` / `simulate --witness`: the smallest h at
which a gain is falsified, with a witness replayed at two tolerances (issue 30)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

import lmisafe
import lmisafe.errors
from lmisafe.checking.certificate import Certificate, atomic_write_text, certificate_to_json
from lmisafe.cli.app import app
from lmisafe.methods.loading import load_problem, problem_from_dict
from lmisafe.studies.bounds import (
    TOLERANCES,
    gain_bound,
    gain_from_certificate,
    replays,
    witness_from_dict,
)
from lmisafe.studies.simulate import SAFE_TOL

runner = CliRunner()


@pytest.fixture(scope="module")
def ex1_cert(tmp_path_factory):
    """Theorem 4's largest certified h on Example 1 (the default exact formulation)."""
    prob = load_problem("problems/example1.yaml", ["design.objective=max-h"])
    res = lmisafe.design(prob)
    assert res.feasible
    path = tmp_path_factory.mktemp("bound") / "ex1.json"
    atomic_write_text(path, certificate_to_json(res.certificate))
    return path


def small_problem(A, B, K, u_max=None, method=None):
    d = {
        "name": "bound-test",
        "system": {"vertices": [{"A": a, "B": b} for a, b in zip(A, B, strict=True)]},
        "initial": {"H": [[1, 0], [0, 1]], "h": 0.1},
        "safe": {"S": [[1, 0], [0, 1]], "s": 1.0},
        "controller": {"K": K},
    }
    if u_max is not None:
        d["saturation"] = {"u_max": u_max}
    return problem_from_dict(d)


def test_example1_theorem4_gain_falsified_above_its_certificate(ex1_cert):
    src = gain_from_certificate(Certificate.read(ex1_cert))
    # the exact formulation certifies 0.6926 (the paper formulation 0.6924)
    assert src.h_certified == pytest.approx(0.6926, abs=1e-3)
    assert src.varying_alpha  # a common barrier: time-varying alpha claimed (N = 1 here)
    b = gain_bound(src.problem, src.K, h_certified=src.h_certified, directions=90, rel_tol=1e-3)
    assert b.h_upper is not None and b.witness is not None
    # above the certified h, and not below the any-controller limit 0.7835 (HJ grids
    # 0.78318 / 0.78343 / 0.78350; issue 30) beyond the grid's error
    assert b.h_upper > src.h_certified
    assert b.h_upper > 0.78
    assert b.safe_below is not None and b.safe_below < b.h_upper <= b.safe_below * (1 + 1e-3)
    w = b.witness
    x0 = np.array(w.x0)
    assert x0 @ x0 == pytest.approx(w.h, rel=1e-12)  # on the boundary of I(h) (H = I)
    assert w.alpha == [1.0] and w.switching is None
    assert len(w.peaks) == len(TOLERANCES)
    assert all(p["max_safe_level"] > 1 + SAFE_TOL for p in w.peaks)
    assert 0 < w.t_exit < w.t_final
    # the witness document round-trips and replays independently of the search
    prob, w2 = witness_from_dict(json.loads(certificate_to_json(w.to_dict())))
    reps = replays(prob, w2.K, w2)
    assert [r.rtol for r in reps] == [t[0] for t in TOLERANCES]
    assert all(r.leaves for r in reps)
    # below the bracket, the certified h: no trajectory of the search left S (else the
    # certificate would be wrong)
    assert b.safe_below >= src.h_certified


def test_bound_cli_writes_a_witness_that_simulate_replays(ex1_cert, tmp_path):
    wf = tmp_path / "w.json"
    r = runner.invoke(app, ["bound", str(ex1_cert), "--witness", str(wf), "--json"])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout[r.stdout.index("{") :])
    g = doc["gain"]
    assert g["h_certified"] == pytest.approx(0.6926, abs=1e-3)
    assert g["h_upper"] > g["h_certified"]
    assert g["witness"]["h"] == g["h_upper"]
    assert doc["any_controller"] is None
    assert "not asked" in doc["reasons"]["any_controller"]
    saved = json.loads(wf.read_text())
    assert (
        saved["kind"] == "witness" and saved["controller"]["K"] == g["witness"]["controller"]["K"]
    )
    assert set(saved) >= {"h", "x0", "alpha", "t_exit", "controller", "problem"}
    r = runner.invoke(app, ["simulate", "--witness", str(wf), "--json"])
    assert r.exit_code == 1, r.output  # it leaves S, as a simulation whose run left S
    rep = json.loads(r.stdout[r.stdout.index("{") :])
    assert rep["leaves_safe_set"] is True
    assert len(rep["replays"]) == 2
    assert all(x["max_safe_level"] > 1 for x in rep["replays"])
    fig = tmp_path / "w.png"
    r = runner.invoke(app, ["plot", str(ex1_cert), "--witness", str(wf), "-o", str(fig)])
    assert r.exit_code == 0, r.output
    assert fig.stat().st_size > 0


def test_simulate_witness_bad_input(tmp_path, ex1_cert):
    wf = tmp_path / "w.json"
    r = runner.invoke(app, ["bound", str(ex1_cert), "--witness", str(wf), "-q"])
    assert r.exit_code == 0, r.output
    doc = json.loads(wf.read_text())
    del doc["x0"]
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(doc))
    r = runner.invoke(app, ["simulate", "--witness", str(bad)])
    assert r.exit_code == 2
    assert "x0" in r.output
    r = runner.invoke(app, ["simulate"])
    assert r.exit_code == 2
    assert "--witness" in r.output


def test_open_loop_unstable_gain_is_falsified_at_once():
    # K = 0 on Example 1: open-loop unstable, every trajectory from near the origin leaves S
    base = load_problem("problems/example1.yaml")
    prob = small_problem(
        [a.tolist() for a in base.A], [b.tolist() for b in base.B], [[0, 0], [0, 0]], [0.3, 0.3]
    )
    b = gain_bound(prob, prob.K, directions=24, rel_tol=1e-2)
    assert b.h_upper is not None and b.h_upper <= 1e-5
    assert b.safe_below is None  # nothing probed was safe
    assert b.witness is not None and all(p["leaves_safe_set"] for p in b.witness.peaks)


def test_contracting_loop_is_not_falsified():
    # x' = -x + sat(0 x): x'x decreases along every trajectory, nothing leaves S
    prob = small_problem([[[-1, 0], [0, -1]]], [[[1, 0], [0, 1]]], [[0, 0], [0, 0]], [1.0, 1.0])
    b = gain_bound(prob, prob.K, directions=24, rel_tol=1e-2, t_final=5.0)
    assert b.h_upper is None and b.witness is None
    assert b.h_geometric == pytest.approx(1.0)
    assert "h_S" in b.reasons["h_upper"]


def test_bound_problem_without_gain_says_why():
    r = runner.invoke(app, ["bound", "problems/example1.yaml", "--json"])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    assert doc["gain"] is None
    assert "controller.K" in doc["reasons"]["gain"]


@pytest.mark.slow
def test_example2_analysis_gain_with_switching():
    prob = load_problem("problems/example2-analysis.yaml")
    b = gain_bound(prob, prob.K, varying_alpha=True)
    assert b.h_upper is not None and b.witness is not None
    assert all(p["leaves_safe_set"] for p in b.witness.peaks)
    assert b.search["switching"] is not None


def test_design_bound_prints_the_bracket(monkeypatch):
    # the any-controller part refused (as for a problem beyond the grid's limits): its
    # reason is printed beside the gain's bracket
    import lmisafe.studies.viability as viability

    def refuse(prob):
        raise lmisafe.errors.InputError("", field="system", expected="small", found="big")

    monkeypatch.setattr(viability, "check_supported", refuse)
    r = runner.invoke(app, ["design", "problems/example1.yaml", "--bound", "--json"])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    b = doc["bound"]
    assert b["gain"]["h_certified"] == pytest.approx(0.16)  # max-trace at the file's h
    assert b["gain"]["h_upper"] > 0.78
    assert b["any_controller"] is None and "small" in b["reasons"]["any_controller"]
    from lmisafe.cli.bound_cmd import format_bracket

    line = format_bracket(b)
    assert line.startswith("certified 0.16 | this K falsified at 0.78")
    assert line.endswith("any controller: -")


def test_compare_columns_only_when_bounded():
    from lmisafe.studies.compare import CompareRow, table_rows

    row = CompareRow("exact", "theorem4", "exact", None, "max-h", "feasible", largest_h=0.6926)
    header, _ = table_rows([row])
    assert "K falsified at" not in header
    row.h_upper, row.h_any = 0.7836, 0.7834
    header, cells = table_rows([row])
    assert header[-2:] == ["K falsified at", "any controller"]
    assert cells[0][-2:] == ["0.7836", "0.7834"]


@pytest.mark.slow
def test_design_bound_example1_full_bracket():
    pytest.importorskip("hj_reachability")
    r = runner.invoke(
        app, ["design", "problems/example1.yaml", "--bound", "--json", "--objective", "max-h"]
    )
    assert r.exit_code == 0, r.output
    b = json.loads(r.stdout)["bound"]
    hc, hu, ha = b["gain"]["h_certified"], b["gain"]["h_upper"], b["any_controller"]["h"]
    assert hc == pytest.approx(0.6926, abs=1e-3)
    assert hc < ha == pytest.approx(0.7835, abs=2e-3)
    assert hu > hc and hu >= ha - 2e-3  # no gain beats the any-controller limit


def test_pi_windup_falsified_at_the_physical_limit():
    # x' = a x + sat(u), |u| <= 1, a in [0.5, 1]: from |x0| >= 1 at a = 1 nothing returns
    # (the file's comment), so the PI loop's gain is falsified at h = 1 (x0 = 1, xc = 0)
    prob = load_problem("problems/pi-windup.yaml")
    b = gain_bound(prob, prob.K, varying_alpha=True, rel_tol=1e-3, t_final=10.0)
    assert b.h_upper == pytest.approx(1.0, abs=2e-3)
    assert b.witness is not None
    x0 = b.witness.x0
    assert x0[1] == 0.0 and abs(x0[0]) ** 2 == pytest.approx(b.h_upper)  # controller at rest
    assert all(p["leaves_safe_set"] for p in b.witness.peaks)


def test_discrete_time_gain_bound(tmp_path):
    prob = load_problem("problems/example1-dt.yaml", ["design.objective=max-h"])
    res = lmisafe.design(prob)
    assert res.feasible
    src = gain_from_certificate(Certificate.of(res.certificate))
    b = gain_bound(src.problem, src.K, h_certified=src.h_certified, rel_tol=1e-3)
    assert b.h_upper is not None and b.h_upper > src.h_certified
    assert b.witness is not None
    assert [p["rtol"] for p in b.witness.peaks] == [None]  # the map, iterated exactly
    assert b.witness.peaks[0]["max_safe_level"] > 1 + SAFE_TOL
    assert float(b.witness.t_exit).is_integer()


def test_plot_kernel_draws_the_outline_and_refuses_bad_files(ex1_cert, tmp_path):
    """``plot --kernel BOUND.json``: the kernel's outline (any_controller.outline) drawn
    beside the certificate; a bound document without one, or of a problem that is not
    two-dimensional, is exit 2 naming the field."""
    th = np.linspace(0, 2 * np.pi, 90, endpoint=False)
    doc = {
        "gain": None,
        "any_controller": {
            "h": 0.7834,
            "grids": [{"points": 101}, {"points": 201}],
            "outline": (0.9 * np.stack([np.cos(th), np.sin(th)], axis=1)).tolist(),
        },
        "reasons": {},
    }
    good = tmp_path / "bound.json"
    good.write_text(json.dumps(doc))
    out = tmp_path / "k.png"
    res = CliRunner().invoke(app, ["plot", str(ex1_cert), "--kernel", str(good), "-o", str(out)])
    assert res.exit_code == 0, res.output
    assert out.stat().st_size > 0
    from lmisafe.cli.bound_cmd import read_kernel

    pts, label = read_kernel(good, 2)
    assert pts.shape == (90, 2) and "201² grid" in label and "0.7834" in label
    doc["any_controller"]["outline"] = None
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(doc))
    res = CliRunner().invoke(app, ["plot", str(ex1_cert), "--kernel", str(bad), "-o", str(out)])
    assert res.exit_code == 2 and "any_controller.outline" in res.output
