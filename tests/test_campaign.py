"""Small versions of the verdict campaign (bench/campaign.py): the slow one is not in
`make test` (run it with ``pytest -m slow tests/test_campaign.py``); a tiny one with
lmisafe's ipm first is.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def _campaign():
    spec = importlib.util.spec_from_file_location("campaign", ROOT / "bench" / "campaign.py")
    assert spec is not None and spec.loader is not None
    campaign = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(campaign)
    return campaign


def _check(s: dict, n: int) -> None:
    assert s["problems"] == n
    assert s["contradictions"] == 0
    assert s["feasible"] == s["feasible_exact_proved"]  # every feasible verdict proved exactly
    assert s["feasible"] + s["infeasible"] + s["undecided"] + s["failed"] == n
    assert s["failed"] + s["undecided"] <= 1  # no verdict (nothing trusted) for at most one


@pytest.mark.slow
def test_small_campaign_has_no_contradiction():
    _check(_campaign().run(n=20, seed=7)["summary"], 20)


def test_tiny_ipm_campaign_has_no_contradiction():
    """lmisafe's ipm first on 12 random problems (a few seconds, in `make test`): every
    feasible verdict proved exactly, every infeasible one cross-checked by Clarabel."""
    _check(_campaign().run(n=12, seed=11, solver="ipm")["summary"], 12)
