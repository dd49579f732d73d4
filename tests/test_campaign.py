"""A small version of the verdict campaign (bench/campaign.py); slow, not in `make test`.

Run with ``pytest -m slow tests/test_campaign.py``.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.slow
def test_small_campaign_has_no_contradiction():
    spec = importlib.util.spec_from_file_location("campaign", ROOT / "bench" / "campaign.py")
    assert spec is not None and spec.loader is not None
    campaign = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(campaign)
    out = campaign.run(n=20, seed=7)
    s = out["summary"]
    assert s["problems"] == 20
    assert s["contradictions"] == 0
    assert s["feasible"] == s["feasible_exact_proved"]  # every feasible verdict proved exactly
    assert s["feasible"] + s["infeasible"] + s["failed"] == 20
    assert s["failed"] <= 1
