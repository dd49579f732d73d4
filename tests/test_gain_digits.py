"""Issue 31, section 1: gains that survive implementation (design.gain_digits) and the
gain radius every certificate states (lmisafe.checking.gain_radius), checked by verify."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

import lmisafe
from lmisafe.checking.verify import verify_certificate
from lmisafe.errors import InputError
from lmisafe.status import Status
from lmisafe.studies.design import round_significant


@pytest.fixture(scope="module")
def pitch() -> tuple[dict, dict]:
    """The pitch axis designed unrounded and with gain_digits: 4."""
    prob = lmisafe.load_problem("problems/aircraft-pitch.yaml")
    plain = lmisafe.design(prob)
    rounded = lmisafe.design(
        lmisafe.load_problem("problems/aircraft-pitch.yaml", overrides=["design.gain_digits=4"])
    )
    assert plain.feasible and rounded.feasible
    assert plain.certificate is not None and rounded.certificate is not None
    return plain.certificate, rounded.certificate


def test_round_significant() -> None:
    K = np.array([[-0.000977123, -337.69468, 12345678.0, 0.0]])
    assert round_significant(K, 4).tolist() == [[-0.0009771, -337.7, 12350000.0, 0.0]]


def test_gain_digits_certifies_the_rounded_gain(pitch: tuple[dict, dict]) -> None:
    plain, rounded = pitch
    K = np.asarray(plain["controller"]["K"])
    assert rounded["method"] == "theorem4-analysis"
    assert rounded["controller"]["K"] == round_significant(K, 4).tolist()
    assert rounded["problem"]["controller"]["K"] == rounded["controller"]["K"]
    rnd = rounded["rounding"]
    assert rnd["digits"] == rnd["requested_digits"] == 4 and rnd["method"] == "theorem4"
    h0, h4 = plain["problem"]["initial"]["h"], rounded["problem"]["initial"]["h"]
    assert rnd["unrounded"] == h0 and rnd["rounded"] == h4
    assert h4 >= 0.98 * h0  # the issue's target: within 2 % of the unrounded h
    for exact in (False, True):
        assert verify_certificate(rounded, exact=exact).valid


def test_unrounded_gain_rounded_by_hand_is_what_the_issue_saw(pitch: tuple[dict, dict]) -> None:
    """The unrounded certificate with K rounded to 4 digits is not what it certifies (the
    issue's observation), which is why gain_digits re-certifies."""
    plain, _ = pitch
    doc = {**plain, "controller": {"K": round_significant(plain["controller"]["K"], 4).tolist()}}
    doc.pop("gain_radius")
    assert not verify_certificate(doc).valid


def test_gain_radius_holds_at_every_corner(pitch: tuple[dict, dict]) -> None:
    """Independent of the proof: every corner K + r sign pattern verifies (exactly) with the
    same barrier, and the radius conditions are proved exactly."""
    for cert in pitch:
        r = cert["gain_radius"]["r"]
        assert r > 0
        rep = verify_certificate(cert, exact=True)
        assert rep.valid
        assert any(x.equation == "radius" for x in rep.results)
        K = np.asarray(cert["controller"]["K"])
        for signs in itertools.product((-1.0, 1.0), repeat=K.size):
            dK = r * np.asarray(signs).reshape(K.shape)
            doc = {k: v for k, v in cert.items() if k != "gain_radius"}
            doc["controller"] = {"K": (K + dK).tolist()}
            if "controller" in doc["problem"]:  # K given: the perturbed gain is the problem's
                doc["problem"] = {**doc["problem"], "controller": doc["controller"]}
            assert verify_certificate(doc).valid


def test_an_overstated_radius_is_rejected(pitch: tuple[dict, dict]) -> None:
    plain, _ = pitch
    doc = {**plain, "gain_radius": {"r": 1e3 * plain["gain_radius"]["r"], "claim": ""}}
    rep = verify_certificate(doc)
    assert rep.status is Status.REJECTED
    assert all(x.equation == "radius" for x in rep.failures)
    assert verify_certificate(doc, exact=True).status is Status.REJECTED


def test_gain_digits_needs_a_method_with_a_given_gain_counterpart() -> None:
    with pytest.raises(InputError, match=r"design\.gain_digits"):
        lmisafe.design(
            lmisafe.load_problem(
                "problems/aircraft-pitch.yaml",
                overrides=["design.method=pd-sector", "design.gain_digits=4"],
            )
        )


def test_gain_digits_is_an_integer() -> None:
    with pytest.raises(InputError, match=r"design\.gain_digits"):
        lmisafe.load_problem("problems/aircraft-pitch.yaml", overrides=["design.gain_digits=2.5"])


def test_export_latex_prints_numbers_that_verify(pitch: tuple[dict, dict], tmp_path) -> None:
    """export rounds, re-verifies, and uses more digits (saying so) when 4 do not verify."""
    import json

    from typer.testing import CliRunner

    from lmisafe.checking.export import rounded_certificate, verified_digits
    from lmisafe.cli.app import app

    plain, _ = pitch
    assert not verify_certificate(rounded_certificate(plain, 4)).valid
    used, doc, rep = verified_digits(plain, 4, verify_certificate)
    assert used > 4 and doc is not None and rep.valid
    f = tmp_path / "c.json"
    f.write_text(json.dumps(plain))
    r = CliRunner().invoke(app, ["export", str(f), "--latex", "-", "--digits", "4"])
    assert r.exit_code == 0
    assert f"LaTeX uses {used} digits" in r.stderr
    assert f"numbers to {used} digits" in r.stdout
    k = doc["controller"]["K"][0]
    assert " & ".join(f"{x:.{used}g}" for x in k) in r.stdout
