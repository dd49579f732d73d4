"""`design --explain`: what binds, each answer a verified design (issue: Example 1 at h = 0.8
must shrink I to about 0.6926 / 0.8 of its level)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from lmisafe.checking.certificate import Certificate
from lmisafe.checking.verify import verify_certificate
from lmisafe.cli.app import app
from lmisafe.methods.loading import load_problem
from lmisafe.studies.design import design
from lmisafe.studies.explain import REL_TOL, explain

ROOT = Path(__file__).resolve().parent.parent
EX1 = ROOT / "problems" / "example1.yaml"
runner = CliRunner()


def test_example1_at_h_08_says_how_far_each_ingredient_must_move() -> None:
    prob = load_problem(EX1, ["initial.h=0.8"])
    assert not design(prob).feasible
    why = explain(prob, feasible=False)
    moves = {m.field: m for m in why.moves}
    h = moves["initial.h"]
    assert h.factor is not None
    assert h.factor == pytest.approx(0.6926 / 0.8, rel=2e-3)
    # every reported factor carries a certificate that the independent check accepts,
    # for the problem with that ingredient moved
    for m in why.moves:
        if m.factor is None:
            continue
        assert m.certificate is not None
        assert verify_certificate(Certificate.of(m.certificate)).valid
    assert moves["initial.h"].certificate["problem"]["initial"]["h"] == pytest.approx(
        0.8 * h.factor
    )
    u = moves["saturation.u_max"]
    assert u.factor is not None and u.factor > 1
    np.testing.assert_allclose(u.certificate["problem"]["saturation"]["u_max"], 0.3 * u.factor)
    lo, hi = u.bracket
    assert lo is not None and hi is not None and hi < lo <= hi * (1 + 2 * REL_TOL)
    # the uncertified end is not certified either when designed directly
    assert not design(load_problem(EX1, ["initial.h=0.8", f"saturation.u_max={0.3 * hi}"])).feasible
    # on Example 1 the limit is the saturated instability, not S: no scaling of S helps
    assert moves["safe.s"].factor is None


def test_feasible_problem_reports_room_left_and_cli_json() -> None:
    r = runner.invoke(
        app, ["design", str(ROOT / "problems" / "example2.yaml"), "--explain", "--json"]
    )
    assert r.exit_code == 0, r.stderr
    out = json.loads(r.stdout)
    moves = {m["field"]: m for m in out["explain"]["moves"]}
    assert out["explain"]["feasible"] is True
    assert moves["initial.h"]["factor"] > 1  # h = 0.16 and the largest is about 0.503
    assert moves["safe.s"]["factor"] < 1
    assert moves["saturation.u_max"]["factor"] < 1


def test_infeasible_cli_prints_the_table() -> None:
    r = runner.invoke(app, ["design", str(EX1), "--set", "initial.h=0.8", "--explain"])
    assert r.exit_code == 1
    assert "what binds" in r.stdout
    assert "I must shrink to 0.86" in r.stdout
    plain = runner.invoke(app, ["design", str(EX1), "--set", "initial.h=0.8"])
    assert plain.exit_code == 1 and "--explain" in plain.stderr
