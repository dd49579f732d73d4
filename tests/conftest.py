from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PROBLEMS = ROOT / "problems"


@pytest.fixture
def problems_dir() -> Path:
    return PROBLEMS


@pytest.fixture(scope="session")
def example1_cert() -> dict:
    import lmisafe

    res = lmisafe.design(lmisafe.load_problem(PROBLEMS / "example1.yaml"))
    assert res.status == "feasible"
    return res.certificate


@pytest.fixture(scope="session")
def example2_cert() -> dict:
    import lmisafe

    res = lmisafe.design(lmisafe.load_problem(PROBLEMS / "example2.yaml"))
    assert res.status == "feasible"
    return res.certificate
