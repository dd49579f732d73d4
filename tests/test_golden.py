"""Every bundled problem and example certificate gives the verdicts and numbers recorded in
``tests/data/golden.json`` before the architecture change (regenerate with
``python tests/golden.py`` only on purpose).  Matrices agree to 1e-6 relative to their
largest entry (the same solver on the same data; the tolerance absorbs BLAS rounding)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from golden import GOLDEN, record

EXPECTED = json.loads(GOLDEN.read_text())


@pytest.fixture(scope="module")
def now() -> dict:
    return record()


def test_same_keys(now: dict) -> None:
    """No recorded case disappears (a bundled problem added later is recorded by running
    ``python tests/golden.py`` once it is reviewed)."""
    assert set(EXPECTED["designs"]) <= set(now["designs"])
    assert set(EXPECTED["certificates"]) <= set(now["certificates"])


@pytest.mark.parametrize("key", sorted(EXPECTED["designs"]))
def test_design_unchanged(now: dict, key: str) -> None:
    want, got = EXPECTED["designs"][key], now["designs"][key]
    assert got["status"] == want["status"], got.get("message")
    for name in ("P", "p", "K", "h"):
        if name in want:
            a, b = np.asarray(want[name], float), np.asarray(got[name], float)
            scale = max(1.0, float(np.abs(a).max()))
            np.testing.assert_allclose(b, a, rtol=0, atol=1e-6 * scale, err_msg=f"{key} {name}")
    assert got.get("method") == want.get("method")
    assert got.get("check") == want.get("check")


@pytest.mark.parametrize("name", sorted(EXPECTED["certificates"]))
def test_certificate_verdict_unchanged(now: dict, name: str) -> None:
    assert now["certificates"][name] == EXPECTED["certificates"][name]
