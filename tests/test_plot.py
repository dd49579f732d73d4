"""lmisafe.cli.plot and `lmisafe plot`: real files of the right kind, not blank, projections for
n_x > 2, Theorem 3 keys, bad input."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest
from conftest import PROBLEMS
from test_simulate import theorem3_dict
from typer.testing import CliRunner

from lmisafe.checking.certificate import atomic_write_text, certificate_to_json
from lmisafe.cli.app import app
from lmisafe.cli.plot import parse_dims, plot_certificates
from lmisafe.errors import InputError
from lmisafe.model.sets import projection
from lmisafe.studies.simulate import sample_trajectories
from lmisafe.studies.trajectories import closed_loop_from_certificate

runner = CliRunner()


def write(tmp_path, cert, name):
    f = tmp_path / name
    atomic_write_text(f, certificate_to_json(cert))
    return f


def assert_png_not_blank(path):
    import matplotlib.image as mpimg

    raw = path.read_bytes()
    assert raw[:8] == b"\x89PNG\r\n\x1a\n"
    assert len(raw) > 20_000
    img = mpimg.imread(path)
    h, w = img.shape[:2]
    assert h > 400 and w > 400
    rgb = img[..., :3]
    assert rgb.var() > 1e-3
    non_white = (rgb.min(axis=2) < 0.9).mean()
    assert 0.02 < non_white < 0.6  # lines on a white background


@pytest.fixture(scope="module")
def feasibility_cert():
    import lmisafe

    res = lmisafe.design(
        lmisafe.load_problem(PROBLEMS / "example1.yaml", ["design.objective=feasibility"])
    )
    assert res.status == "feasible"
    return res.certificate


@pytest.fixture(scope="module")
def three_state_cert():
    import lmisafe

    eye = np.eye(3).tolist()
    prob = lmisafe.problem_from_dict(
        {
            "name": "three-state",
            "system": {
                "vertices": [
                    {"A": [[0, 1, 0], [0, 0, 1], [-1, -2, -2]], "B": [[0], [0], [1]]},
                    {"A": [[0, 1, 0], [0, 0, 1], [-0.5, -1, -1]], "B": [[0], [0], [1.5]]},
                ]
            },
            "saturation": {"u_max": [1.0]},
            "initial": {"H": eye, "h": 0.1},
            "safe": {"S": eye, "s": 1.0},
        }
    )
    res = lmisafe.design(prob)
    assert res.status == "feasible"
    return res.certificate


def test_figure1_overlay_png(tmp_path, example1_cert, feasibility_cert):
    a = write(tmp_path, feasibility_cert, "feas.json")
    b = write(tmp_path, example1_cert, "opt.json")
    out = tmp_path / "fig1.png"
    r = runner.invoke(app, ["plot", str(a), str(b), "-o", str(out), "-q"])
    assert r.exit_code == 0, r.output
    assert_png_not_blank(out)
    assert not list(tmp_path.glob(".*.tmp"))


def test_figure_labels_and_trajectories(tmp_path, example1_cert, feasibility_cert):
    loops = [closed_loop_from_certificate(c) for c in (feasibility_cert, example1_cert)]
    s = plot_certificates(loops, tmp_path / "f.png")
    labels = " | ".join(s["labels"])
    assert r"\mathcal{B}_{Opt}" in labels and "feasibility" in labels and "OP2" in labels
    assert r"\mathcal{I}" in labels and r"\mathcal{S}" in labels and "D_u" in labels
    assert "example1" in s["title"] and "Theorem 4" in s["title"]
    s = plot_certificates(loops[1:], tmp_path / "f2.png", trajectories=3, t_final=4.0)
    assert s["trajectories"] == 3 and any("trajectories" in x for x in s["labels"])
    assert_png_not_blank(tmp_path / "f2.png")


def test_example2_with_trajectories_png(tmp_path, example2_cert):
    f = write(tmp_path, example2_cert, "ex2.json")
    out = tmp_path / "fig5.png"
    r = runner.invoke(
        app,
        [
            "plot",
            str(f),
            "-o",
            str(out),
            "--trajectories",
            "4",
            "--t-final",
            "5",
            "--title",
            "Figure 5",
        ],
    )
    assert r.exit_code == 0, r.output
    assert_png_not_blank(out)


def test_svg_and_pdf(tmp_path, example2_cert):
    f = write(tmp_path, example2_cert, "ex2.json")
    svg, pdf = tmp_path / "f.svg", tmp_path / "f.pdf"
    for out in (svg, pdf):
        r = runner.invoke(app, ["plot", str(f), "-o", str(out), "-q"])
        assert r.exit_code == 0, r.output
    text = svg.read_text()
    assert text.startswith("<?xml") and "<svg" in text[:2000] and len(text) > 10_000
    raw = pdf.read_bytes()
    assert raw[:5] == b"%PDF-" and b"%%EOF" in raw[-64:] and len(raw) > 5_000


def test_projection_of_three_state_certificate(tmp_path, three_state_cert):
    f = write(tmp_path, three_state_cert, "c3.json")
    out = tmp_path / "p.png"
    r = runner.invoke(
        app,
        ["plot", str(f), "-o", str(out), "--dims", "1,3", "--trajectories", "3", "--t-final", "3"],
    )
    assert r.exit_code == 0, r.output
    assert_png_not_blank(out)
    loop = closed_loop_from_certificate(three_state_cert)
    s = plot_certificates([loop], tmp_path / "p2.png", dims=(0, 2))
    assert "projection onto (x1, x3)" in s["title"]
    assert all(lab.startswith("proj.") for lab in s["labels"] if "E(" in lab)
    # Projected trajectories stay in the projected barrier (projection of E(P, p) onto x1, x3).
    Q, q = projection(loop.P, loop.p, (0, 2))
    for _a, tr in sample_trajectories(loop, 3, 3.0, seed=0):
        xy = tr.x[:, [0, 2]]
        assert np.einsum("ij,jk,ik->i", xy, Q, xy).max() <= q * (1 + 1e-6)
    # the plot limits contain the projected safe set (the unit disc)
    assert s["xlim"][0] < -1 and s["xlim"][1] > 1 and s["ylim"][0] < -1 and s["ylim"][1] > 1


def test_theorem3_certificate_by_keys(tmp_path, example2_cert):
    loop = closed_loop_from_certificate(theorem3_dict(example2_cert))
    s = plot_certificates([loop], tmp_path / "t3.png", trajectories=2, t_final=3.0)
    labels = " | ".join(s["labels"])
    assert "E(P_i, p), i = 1..8" in labels and "E(V, p): OP1 (21)" in labels
    assert "Theorem 3" in s["title"]
    assert "linear region" in labels  # no multipliers.G: the lines |K_(j) x| = mu_0(j)
    assert_png_not_blank(tmp_path / "t3.png")


def test_bad_input(tmp_path, example1_cert):
    f = write(tmp_path, example1_cert, "c.json")
    r = runner.invoke(app, ["plot", str(f), "-o", str(tmp_path / "f.jpg")])
    assert r.exit_code == 2 and ".png" in r.output and not (tmp_path / "f.jpg").exists()
    r = runner.invoke(app, ["plot", str(f), "-o", str(tmp_path / "nodir" / "f.png")])
    assert r.exit_code == 2 and "directory" in r.output
    r = runner.invoke(app, ["plot", str(f), "-o", str(tmp_path / "f.png"), "--dims", "1,3"])
    assert r.exit_code == 2 and "--dims" in r.output
    r = runner.invoke(app, ["plot", str(tmp_path / "none.json"), "-o", str(tmp_path / "f.png")])
    assert r.exit_code == 2
    assert not (tmp_path / "f.png").exists()


@pytest.mark.parametrize("text", ["1", "1,1", "0,2", "a,b", "1,2,3"])
def test_parse_dims_rejects(text):
    with pytest.raises(InputError):
        parse_dims(text, 3)


def test_parse_dims():
    assert parse_dims("1,2", 2) == (0, 1) and parse_dims(" 3, 1", 3) == (2, 0)


def test_plot_cert_is_not_mutated(tmp_path, example1_cert):
    before = copy.deepcopy(example1_cert)
    plot_certificates([closed_loop_from_certificate(example1_cert)], tmp_path / "x.png")
    assert example1_cert == before


def test_matplotlib_only_imported_by_plot():
    import subprocess
    import sys

    code = (
        "import sys; import lmisafe.studies.simulate, lmisafe.cli.app; "
        "from typer.testing import CliRunner; "
        "CliRunner().invoke(lmisafe.cli.app.app, ['simulate', '--help']); "
        "print('matplotlib' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_figure_file_permissions(tmp_path, example1_cert):
    import os
    import stat

    out = tmp_path / "perm.png"
    plot_certificates([closed_loop_from_certificate(example1_cert)], out)
    mask = os.umask(0)
    os.umask(mask)
    assert stat.S_IMODE(out.stat().st_mode) == 0o666 & ~mask


def test_axes_named_zoom_aspect_and_linear_region(tmp_path) -> None:
    import json

    from typer.testing import CliRunner

    from lmisafe.checking.certificate import Certificate
    from lmisafe.cli.app import app
    from lmisafe.cli.plot import plot_certificates
    from lmisafe.methods.loading import load_problem
    from lmisafe.studies.design import design
    from lmisafe.studies.trajectories import closed_loop_from_certificate

    root = Path(__file__).resolve().parent.parent
    cert = design(load_problem(root / "problems" / "example1.yaml")).certificate
    assert cert is not None
    cert["problem"]["safe"]["s"] = 100.0  # plot draws any certificate: S far larger than B
    cert["problem"]["states"] = [{"name": "pos", "unit": "m"}, {"name": "vel", "unit": "m/s"}]
    loop = closed_loop_from_certificate(Certificate.of(cert))
    summary = plot_certificates([loop], tmp_path / "a.png")
    assert summary["xlabel"] == "pos [m]" and summary["ylabel"] == "vel [m/s]"
    # S (s = 100: radius 10) would make B a dot: auto zooms to the barriers and says so
    assert summary["zoomed"] and summary["xlim"][1] < 5
    assert any("zoomed" in lab for lab in summary["labels"])
    assert any(lab.startswith("linear region") for lab in summary["labels"])
    full = plot_certificates([loop], tmp_path / "b.png", zoom="S", aspect="free")
    assert not full["zoomed"] and full["xlim"][1] > 10 and not full["equal_aspect"]
    assert summary["equal_aspect"]  # auto: Example 1's ranges are alike
    f = tmp_path / "c.json"
    f.write_text(json.dumps(cert))
    r = CliRunner().invoke(app, ["plot", str(f), "-o", str(tmp_path / "c.png"), "--zoom", "X"])
    assert r.exit_code == 2 and "--zoom" in r.stderr


def test_sweep_plot(tmp_path) -> None:
    from typer.testing import CliRunner

    from lmisafe.cli.app import app

    root = Path(__file__).resolve().parent.parent
    fig = tmp_path / "sweep.png"
    args = ["sweep", str(root / "problems" / "example1.yaml"), "--param", "initial.h"]
    r = CliRunner().invoke(app, [*args, "--values", "0.5,0.6,0.7,0.8", "--plot", str(fig), "-q"])
    assert r.exit_code == 0, r.stderr
    assert fig.stat().st_size > 1000 and fig.read_bytes()[:4] == b"\x89PNG"
    bad = CliRunner().invoke(app, [*args, "--values", "0.5", "--plot", str(tmp_path / "x.gif")])
    assert bad.exit_code == 2 and "--plot" in bad.stderr
