"""lmisafe.studies.viability and `lmisafe bound --any-controller`: the largest h any
controller can keep safe, from a viability kernel by hj-reachability (issue 30)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from lmisafe.cli.app import app
from lmisafe.errors import InputError
from lmisafe.methods.loading import load_problem, problem_from_dict

pytest.importorskip("hj_reachability")

from lmisafe.studies.viability import any_controller_bound, check_supported

runner = CliRunner()

#: The issue's reference: converged HJ grids 0.78318 / 0.78343 / 0.78350 at 101^2 / 201^2 /
#: 401^2, a trajectory-optimization inner bound 0.78354.
EXAMPLE1_LIMIT = 0.7835


def test_example1_coarse_grids_approach_the_limit_from_below():
    # coarse grids (fast): the kernel of a coarse grid is smaller (numerical dissipation),
    # and the two values bracket nothing yet: within 2e-2 of the limit, increasing
    res = any_controller_bound(load_problem("problems/example1.yaml"), (31, 51))
    h31, h51 = (g.h for g in res.grids)
    assert h31 < h51 < EXAMPLE1_LIMIT + 2e-3
    assert h51 == pytest.approx(EXAMPLE1_LIMIT, abs=2e-2)
    assert all(g.settled for g in res.grids)
    assert res.resolution == pytest.approx([2.1 / 50, 2.1 / 50])
    assert res.difference == pytest.approx(h51 - h31)
    assert "game's value" in res.hamiltonian  # one vertex: exact Hamiltonian
    # the kernel's outline (plot --kernel): inside S, around I(h_any), on every ray
    pts = np.asarray(res.outline)
    assert pts.shape == (360, 2)
    r = np.linalg.norm(pts, axis=1)
    assert r.max() <= 1.0 + 1e-6 and r.min() >= np.sqrt(h51) * (1 - 2e-2)


@pytest.mark.slow
def test_example1_within_2e3_of_the_limit():
    res = any_controller_bound(load_problem("problems/example1.yaml"), (101, 201))
    assert res.h == pytest.approx(EXAMPLE1_LIMIT, abs=2e-3)
    assert res.grids[0].h == pytest.approx(0.78318, abs=1e-3)
    assert res.difference < 1e-3


def test_too_large_or_unsupported_problems_are_refused():
    base = {
        "name": "big",
        "system": {"vertices": [{"A": [[0.0] * 4 for _ in range(4)], "B": [[1.0]] * 4}]},
        "initial": {"H": [[1.0 if i == j else 0.0 for j in range(4)] for i in range(4)], "h": 0.1},
        "safe": {"S": [[1.0 if i == j else 0.0 for j in range(4)] for i in range(4)], "s": 1.0},
        "saturation": {"u_max": [1.0]},
    }
    with pytest.raises(InputError, match="at most 3 states"):
        check_supported(problem_from_dict(base))
    r = runner.invoke(app, ["bound", "problems/example2.yaml", "--any-controller", "--grids", "5"])
    assert r.exit_code == 2
    assert "--grids" in r.output


def test_bound_cli_any_controller_json():
    r = runner.invoke(
        app, ["bound", "problems/example1.yaml", "--any-controller", "--grids", "21,25", "--json"]
    )
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    a = doc["any_controller"]
    assert [g["points"] for g in a["grids"]] == [21, 25]
    assert a["h"] == a["grids"][-1]["h"]
    assert len(a["resolution"]) == 2
    assert doc["gain"] is None and "controller.K" in doc["reasons"]["gain"]


def test_output_and_dynamic_loops_are_refused_before_any_work():
    with pytest.raises(InputError, match="state-feedback"):
        check_supported(load_problem("problems/pi-windup.yaml"))
    r = runner.invoke(app, ["bound", "problems/pi-windup.yaml", "--any-controller"])
    assert r.exit_code == 2
    assert "controller" in r.output
