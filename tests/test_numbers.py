"""Issue 31, section 3: numbers that read right."""

from __future__ import annotations

import random

import numpy as np
import pytest

from lmisafe.cli.report import format_matrix
from lmisafe.methods.containment import round_down


def test_round_down_gives_short_numbers_without_float_noise() -> None:
    assert repr(round_down(5.4944200000001)) == "5.49442"
    assert repr(round_down(6.24954000001)) == "6.24954"
    assert round_down(5.49442) == 5.49442  # already short: kept
    rng = random.Random(1)
    for _ in range(20000):
        x = 10 ** rng.uniform(-8, 8)
        y = round_down(x)
        digits = repr(y).split("e")[0].replace("-", "").replace(".", "").strip("0")
        assert y <= x and y >= x * (1 - 1e-5) and len(digits) <= 6


def test_matrices_print_significant_digits() -> None:
    text = format_matrix([[-0.000977123, -337.69468]])
    assert "-0.00097712" in text and "-337.69" in text and "0.0010" not in text


def test_decay_rate_of_a_saturated_certificate_is_the_sector_bound(example1_cert) -> None:
    """Theorem 4's (26) certifies V' <= -beta V for the saturated loop; a simulation from
    the boundary of B never decays slower than exp(-beta t)."""
    from lmisafe.checking.readout import readout
    from lmisafe.studies.simulate import run_one
    from lmisafe.studies.trajectories import closed_loop_from_certificate

    ro = readout(example1_cert)
    assert ro.decay_rate is not None and ro.decay_rate > 0 and ro.decay_unit == "1/s"
    assert "certified lower bound" in ro.decay_note
    loop = closed_loop_from_certificate(example1_cert)
    a = loop.vertex_alpha(0)
    P = loop.barrier_matrix(a)
    for _, x0 in loop.worst_starts(a)[:4]:
        _, tr = run_one(loop, "", a, "B", x0, 3.0)
        V = np.einsum("ij,jk,ik->i", tr.x, P, tr.x)
        assert np.all(V[0] * np.exp(-ro.decay_rate * tr.t) * (1 + 1e-6) + 1e-12 >= V)


def test_explain_prints_enough_digits_to_tell_the_ends_apart() -> None:
    from lmisafe.studies.explain import distinct

    assert distinct(1.47912, 1.47934) == ("1.4791", "1.4793")
    assert distinct(1.479, 2.5) == ("1.479", "2.5")
    a, b = distinct(1.0, 1.0 + 1e-12)
    assert a != b


def test_i_not_inside_s_is_said_directly(problems_dir) -> None:
    import lmisafe
    from lmisafe.studies.design import initial_outside_safe

    pr = lmisafe.load_problem(problems_dir / "example2.yaml", overrides=["initial.h=1.5"])
    why = initial_outside_safe(pr)
    assert why is not None and why.startswith("I is not inside S") and "initial.h = 1" in why
    ok = lmisafe.load_problem(problems_dir / "example2.yaml")
    assert initial_outside_safe(ok) is None


def test_infeasibility_certificates_say_what_they_are(problems_dir, tmp_path) -> None:
    """The README's loop at h = 0.70: the file is an infeasibility certificate; verify
    names the kind, simulate and plot say what the file is (exit 2)."""
    import json

    from typer.testing import CliRunner

    from lmisafe.cli.app import app

    runner = CliRunner()
    out = tmp_path / "cert_0.70.json"
    r = runner.invoke(
        app,
        [
            "design",
            str(problems_dir / "example1.yaml"),
            "--set",
            "initial.h=0.70",
            "--out",
            str(out),
        ],
    )
    assert r.exit_code == 1 and "infeasibility certificate written" in r.stderr
    v = runner.invoke(app, ["verify", str(out), "--json"])
    assert v.exit_code == 0
    rep = json.loads(v.stdout)
    assert rep["kind"] == "infeasibility" and rep["message"].startswith(
        "infeasibility certificate valid"
    )
    for verb in (["simulate", str(out)], ["plot", str(out), "--out", str(tmp_path / "f.png")]):
        s = runner.invoke(app, verb)
        assert s.exit_code == 2 and "an infeasibility certificate" in s.stderr, verb


def test_flags_show_no_value_in_help() -> None:
    from typer.testing import CliRunner

    from lmisafe.cli.app import app

    r = CliRunner().invoke(app, ["design", "--help"], env={"COLUMNS": "120"})
    lines = [x for x in r.stdout.splitlines() if "--json" in x or "--quiet" in x]
    assert r.exit_code == 0 and len(lines) == 2 and not any("<bool>" in x for x in lines)


def test_ctrl_c_on_study_is_one_line_with_resume_advice(monkeypatch, tmp_path) -> None:
    from io import StringIO

    from rich.console import Console

    import lmisafe.studies.distributed as distributed
    from lmisafe.cli.study_cmd import run_study_command
    from lmisafe.status import INTERRUPTED

    def interrupted(*_a, **_k):
        raise KeyboardInterrupt

    monkeypatch.setattr(distributed, "run_study", interrupted)
    buf = StringIO()
    err = Console(file=buf, width=200)
    code = run_study_command(
        __import__("pathlib").Path("problems/studies/example1-h-umax.yaml"),
        None,
        0,
        tmp_path / "s",
        False,
        False,
        False,
        False,
        err,
        Console(file=StringIO()),
    )
    text = buf.getvalue().strip()
    assert code == INTERRUPTED and len(text.splitlines()) == 1 and "--resume" in text


def test_sweep_plot_of_a_constant_objective_is_not_magnified(tmp_path) -> None:
    """+-3e-10 of solver noise on a constant objective: the axis spans +-5 % of the value,
    not the noise, and says so."""
    from lmisafe.cli.plot import plot_sweep
    from lmisafe.studies.sweep import SweepResult, SweepRow

    rows = [
        SweepRow(
            value=v,
            status="feasible",
            objective=2.9598 + (3e-10 if k % 2 else -3e-10),
            min_margin=1e-6,
        )
        for k, v in enumerate(np.linspace(0.1, 0.9, 9))
    ]
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    captured = {}
    real_close = plt.close

    def keep(fig):
        captured["fig"] = fig
        real_close(fig)

    plt.close = keep
    try:
        plot_sweep(SweepResult("initial.h", "parameter", "", None, "", rows), tmp_path / "s.png")
    finally:
        plt.close = real_close
    top = captured["fig"].axes[0]
    lo, hi = top.get_ylim()
    assert hi - lo == pytest.approx(0.1 * 2.9598, rel=1e-6)
    assert any("constant" in t.get_text() for t in top.texts)
