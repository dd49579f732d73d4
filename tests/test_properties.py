"""Property-based and fuzz tests of the loader, the certificate reader and the verifier.

Properties (hypothesis, modest example counts so the default run stays fast):

* the loader: every generated valid problem loads (and round-trips through ``to_dict`` and
  YAML); every mutation of it into an invalid one raises :class:`InputError` (exit 2), never
  another exception;
* the certificate reader/verifier: a mutated certificate gives an InputError or a Report,
  never another exception, in float and in exact mode;
* the verifier: float and exact verdicts never contradict each other, and a perturbation that
  an independent check (closed-loop eigenvalues, sampled set containment) shows to break a
  condition is rejected.
"""

from __future__ import annotations

import copy
import json
import math
from typing import Any

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import lmisafe
from lmisafe.certificate import certificate_to_json, parse_certificate
from lmisafe.errors import InputError
from lmisafe.problem import LIMITS, load_problem, problem_from_dict
from lmisafe.verify import Report, verify_certificate

FAST = settings(
    max_examples=60,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)

GOOD: dict[str, Any] = {
    "name": "t",
    "system": {"vertices": [{"A": [[0.8, 0.7], [-0.4, -0.6]], "B": [[1, 1], [1, 1]]}]},
    "saturation": {"u_max": [0.3, 0.3]},
    "initial": {"H": [[1, 0], [0, 1]], "h": 0.16},
    "safe": {"S": [[1, 0], [0, 1]], "s": 1.0},
}


# --------------------------------------------------------------------------- regressions
# Bugs found by the fuzzing below, each fixed minimally; kept as plain tests.


def test_vertex_params_not_a_mapping_is_input_error():
    d = copy.deepcopy(GOOD)
    d["system"]["vertices"][0]["params"] = 5  # was: TypeError from list(5)
    with pytest.raises(InputError, match=r"vertices\[0\]\.params"):
        problem_from_dict(d, "x.yaml")


def test_certificate_huge_integer_is_input_error(example1_cert):
    cert = copy.deepcopy(example1_cert)
    cert["barrier"]["p"] = 10**400  # JSON allows it; was: OverflowError in math.isfinite
    with pytest.raises(InputError, match=r"barrier\.p"):
        verify_certificate(cert)


def test_float_overflow_is_inconclusive_not_a_crash(example1_cert):
    cert = copy.deepcopy(example1_cert)
    cert["barrier"]["P"] = [[1e308, 0.0], [0.0, 1e308]]  # was: LinAlgError from eigvalsh
    with np.errstate(all="ignore"):
        rep = verify_certificate(cert)
    assert not rep.valid
    assert any(r.status == "inconclusive" for r in rep.results)
    json.dumps(rep.to_dict(), allow_nan=False)  # still valid JSON output


def test_exact_pivot_beyond_float_range(example1_cert):
    cert = copy.deepcopy(example1_cert)
    cert["controller"]["K"] = [[1e200, 1e200], [1e200, 1e200]]  # was: OverflowError
    with np.errstate(all="ignore"):
        rep = verify_certificate(cert, exact=True)
    assert not rep.valid
    assert all(math.isfinite(r.value) for r in rep.results)
