"""`lmisafe examples`: the problems shipped inside the package (lmisafe/examples, the one
copy; problems/ links to it), listed and copied so that a user with only the wheel can start."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

import lmisafe
from lmisafe.cli.app import app
from lmisafe.errors import InputError
from lmisafe.model.bundled import bundled_examples, copy_examples, examples_dir

ROOT = Path(__file__).resolve().parent.parent
runner = CliRunner()


def test_problems_is_the_package_folder() -> None:
    """One copy: the repository's documented path problems/ is the package's examples."""
    assert (ROOT / "problems").resolve() == examples_dir().resolve()
    names = {e.name for e in bundled_examples()}
    on_disk = {
        p.relative_to(ROOT / "problems").with_suffix("").as_posix()
        for p in (ROOT / "problems").rglob("*.yaml")
    }
    assert names == on_disk and {"example1", "example2", "studies/conservatism"} <= names


def test_every_bundled_problem_loads() -> None:
    for e in bundled_examples():
        assert e.summary, e.name
        if e.kind == "problem":
            lmisafe.load_problem(e.path)


def test_list_and_copy(tmp_path: Path) -> None:
    res = runner.invoke(app, ["examples", "--json"])
    assert res.exit_code == 0
    listed = json.loads(res.stdout)["examples"]
    assert {"name": "example2", "kind": "problem"}.items() <= listed[
        [e["name"] for e in listed].index("example2")
    ].items()
    # a study brings the problem files it names relative to itself
    res = runner.invoke(app, ["examples", "--copy", str(tmp_path), "studies/example1-h-umax", "-q"])
    assert res.exit_code == 0, res.output
    assert (tmp_path / "studies" / "example1-h-umax.yaml").is_file()
    assert (tmp_path / "example1.yaml").read_bytes() == (
        ROOT / "problems" / "example1.yaml"
    ).read_bytes()
    # existing files are kept unless --force
    res = runner.invoke(app, ["examples", "--copy", str(tmp_path), "example1"])
    assert res.exit_code == 2 and "--force" in res.output
    assert (
        runner.invoke(
            app, ["examples", "--copy", str(tmp_path), "example1", "--force", "-q"]
        ).exit_code
        == 0
    )
    files = copy_examples(tmp_path / "all")
    assert len(files) == len(bundled_examples())


def test_bad_names_exit_2(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="example2"):
        copy_examples(tmp_path, ["exampel2"])
    assert runner.invoke(app, ["examples", "example2"]).exit_code == 2  # names need --copy
    (tmp_path / "f").write_text("")
    assert runner.invoke(app, ["examples", "--copy", str(tmp_path / "f")]).exit_code == 2
