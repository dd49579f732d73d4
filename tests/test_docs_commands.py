"""Every shell command shown in README.md and docs/ runs (issue 31).

Convention (docs/index.md, *Commands on these pages*): a fenced block tagged ``sh`` or ``bash``
is run, in order, page by page, in one scratch directory per page that holds links to the
repository's ``problems/``, ``examples/`` and ``bench/`` and a ``.venv/bin/activate`` that
puts this interpreter's scripts first on PATH; ``bash -e -o pipefail`` runs each block, so
every command must succeed.  A block whose first line is ``# not run: REASON`` is shown
only; one whose first line is ``# slow`` runs in the ``slow`` suite (with the page's other
blocks).  A command that is meant to fail says so at the end of its line, ``# exit N``, and
must exit with exactly N.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
FENCE = re.compile(r"^```(\w+)[^\n]*\n(.*?)^```", re.M | re.S)
RUN_TAGS = {"sh", "bash"}
SHELL_TAGS = RUN_TAGS | {"console", "shell", "zsh"}
EXIT = re.compile(r"^(?P<cmd>\S.*?)\s+#\s*exit (?P<code>\d+)\s*$")


@dataclass(frozen=True)
class Block:
    page: str
    line: int
    text: str

    @property
    def first(self) -> str:
        return self.text.split("\n", 1)[0].strip()

    @property
    def skipped(self) -> bool:
        return self.first.startswith("# not run")

    @property
    def slow(self) -> bool:
        return self.first == "# slow"


def blocks() -> list[Block]:
    out = []
    for page in PAGES:
        text = page.read_text(encoding="utf-8")
        for m in FENCE.finditer(text):
            if m.group(1) in SHELL_TAGS:
                line = text.count("\n", 0, m.start()) + 1
                out.append(Block(page.relative_to(ROOT).as_posix(), line, m.group(2)))
    return out


ALL = blocks()
RUN_PAGES = sorted({b.page for b in ALL if not b.skipped})


def script(block: Block) -> str:
    """The block as a bash script: ``CMD  # exit N`` lines become a check of that code."""
    lines = []
    for raw in block.text.splitlines():
        m = EXIT.match(raw)
        if m:
            cmd, code = m.group("cmd"), m.group("code")
            lines.append(
                f"if {cmd}; then echo 'expected exit {code}, got 0' >&2; exit 97; "
                f'else rc=$?; [ $rc -eq {code} ] || {{ echo "expected exit {code}, got $rc" >&2;'
                " exit 97; }; fi"
            )
        else:
            lines.append(raw)
    return "\n".join(lines) + "\n"


def _scratch(tmp: Path) -> dict[str, str]:
    for name in ("problems", "examples", "bench"):
        (tmp / name).symlink_to(ROOT / name)
    bindir = Path(sys.executable).parent
    act = tmp / ".venv" / "bin" / "activate"
    act.parent.mkdir(parents=True)
    act.write_text(f'export PATH="{bindir}:$PATH"\n')
    env = dict(os.environ)
    env["PATH"] = f"{bindir}{os.pathsep}{env.get('PATH', '')}"
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(ROOT), env.get("PYTHONPATH")) if p)
    env["MPLBACKEND"] = "Agg"
    env["COLUMNS"] = "100"
    return env


def _run_page(page: str, tmp: Path, with_slow: bool) -> None:
    env = _scratch(tmp)
    for block in (b for b in ALL if b.page == page and not b.skipped):
        if block.slow and not with_slow:
            continue
        res = subprocess.run(
            ["bash", "-e", "-o", "pipefail", "-c", script(block)],
            cwd=tmp,
            env=env,
            capture_output=True,
            text=True,
            stdin=subprocess.DEVNULL,
        )
        assert res.returncode == 0, (
            f"{page}:{block.line}: exit {res.returncode}\n{block.text}\n"
            f"--- stdout (tail)\n{res.stdout[-3000:]}\n--- stderr (tail)\n{res.stderr[-3000:]}"
        )


@pytest.mark.parametrize(
    "page", [p for p in RUN_PAGES if any(not b.slow for b in ALL if b.page == p and not b.skipped)]
)
def test_page_commands_run(page: str, tmp_path: Path) -> None:
    _run_page(page, tmp_path, with_slow=False)


@pytest.mark.slow
@pytest.mark.parametrize("page", [p for p in RUN_PAGES if any(b.slow for b in ALL if b.page == p)])
def test_page_commands_run_with_slow(page: str, tmp_path: Path) -> None:
    _run_page(page, tmp_path, with_slow=True)


def test_the_convention_holds() -> None:
    """Shell blocks are tagged sh or bash, every skipped one says why, and there are blocks to
    run on the README and on the reference pages."""
    assert ALL, "no shell blocks found"
    for b in ALL:
        where = f"{b.page}:{b.line}"
        assert b.text.strip(), where
        if b.first.startswith("# not run"):
            assert re.match(r"# not run: \S", b.first), f"{where}: give the reason"
    tags = {m.group(1) for p in PAGES for m in FENCE.finditer(p.read_text(encoding="utf-8"))}
    assert not (tags & (SHELL_TAGS - RUN_TAGS)), f"use sh or bash, not {tags & SHELL_TAGS}"
    assert "README.md" in RUN_PAGES and "docs/usage.md" in RUN_PAGES


def test_every_method_is_in_the_methods_overview() -> None:
    from lmisafe.methods import all_methods

    text = (ROOT / "docs" / "methods" / "index.md").read_text(encoding="utf-8")
    table = text.split("| method | time |", 1)[1].split("\n\n", 1)[0]
    missing = [m.name for m in all_methods() if f"| `{m.name}` |" not in table]
    assert not missing, f"docs/methods/index.md's overview lacks {missing}"


def test_exit_annotation() -> None:
    """``CMD  # exit N`` passes exactly when CMD exits N; other lines must succeed."""

    def rc(text: str) -> int:
        block = Block("x.md", 1, text)
        return subprocess.run(["bash", "-e", "-o", "pipefail", "-c", script(block)]).returncode

    assert rc("sh -c 'exit 3'   # exit 3\necho ok\n") == 0
    assert rc("sh -c 'exit 1'   # exit 3\n") == 97
    assert rc("true   # exit 1\n") == 97
    assert rc("false\necho never\n") == 1
