"""The example problems shipped inside the package (``lmisafe/examples/``, the one copy: the
repository's ``problems/`` is a link to it), listed and copied by ``lmisafe examples`` so that a
user with only the wheel can start.

An example is named by its path under ``examples/`` without ``.yaml``: ``example2``,
``studies/conservatism``.  Study files name their problems relative to themselves
(``../example1.yaml``), so copying keeps the folder layout.
"""

from __future__ import annotations

import os
import shutil
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from lmisafe.errors import InputError

__all__ = ["Example", "bundled_examples", "copy_examples", "examples_dir"]


@dataclass(frozen=True)
class Example:
    """One bundled file: its name, kind (``problem`` or ``study``), the first sentence of its
    header comment, and its path inside the installed package."""

    name: str
    kind: str
    summary: str
    path: Path

    def to_dict(self) -> dict[str, str]:
        return {"name": self.name, "kind": self.kind, "summary": self.summary, "file": self.file}

    @property
    def file(self) -> str:
        """The path relative to the examples folder (what a copy creates)."""
        return self.name + ".yaml"


def examples_dir() -> Path:
    """The installed package's examples folder."""
    return Path(str(resources.files("lmisafe") / "examples"))


def _summary(path: Path, limit: int = 72) -> str:
    """The header comment's first sentence (at most ``limit`` characters)."""
    words: list[str] = []
    for line in path.read_text(encoding="utf-8").splitlines():
        if not line.startswith("#"):
            break
        words.append(line.lstrip("#").strip())
    text = " ".join(w for w in words if w)
    end = text.find(". ")
    text = text if end < 0 else text[: end + 1]
    return text if len(text) <= limit else text[: limit - 1].rstrip() + "…"


def bundled_examples() -> list[Example]:
    """Every bundled problem and study file, problems first, each group by name."""
    root = examples_dir()
    out = []
    for path in sorted(root.rglob("*.yaml")):
        name = path.relative_to(root).with_suffix("").as_posix()
        kind = "study" if name.startswith("studies/") else "problem"
        out.append(Example(name, kind, _summary(path), path))
    return sorted(out, key=lambda e: (e.kind != "problem", e.name))


def copy_examples(
    dest: str | os.PathLike[str], names: list[str] | None = None, *, force: bool = False
) -> list[Path]:
    """Copy the named examples (default: all) into ``dest`` (created), keeping their layout
    under ``examples/``; a study brings the problems it names.  Returns the files written.

    Raises
    ------
    InputError
        An unknown name, or a file that exists in ``dest`` without ``force`` (exit 2).
    """
    known = {e.name: e for e in bundled_examples()}
    chosen = list(known.values()) if not names else []
    for raw in names or []:
        name = raw.removesuffix(".yaml")
        if name not in known:
            raise InputError(
                "",
                source="examples",
                field="NAME",
                expected="one of " + ", ".join(known),
                found=repr(raw),
            )
        chosen.append(known[name])
    # a study's problems come along (its `problems:` entries are paths relative to it)
    for ex in list(chosen):
        if ex.kind == "study":
            for dep in _study_problems(ex.path):
                if dep in known and known[dep] not in chosen:
                    chosen.append(known[dep])
    target = Path(dest)
    if target.exists() and not target.is_dir():
        raise InputError(
            "", source="examples", field="--copy", expected="a directory", found=f"the file {dest}"
        )
    files = [target / ex.file for ex in chosen]
    existing = [str(f) for f in files if f.exists()]
    if existing and not force:
        raise InputError(
            "",
            source="examples",
            field="--copy",
            expected="files that do not exist yet (--force overwrites)",
            found=", ".join(existing),
        )
    for ex, f in zip(chosen, files, strict=True):
        f.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(ex.path, f)
    return files


def _study_problems(path: Path) -> list[str]:
    """The bundled names of the problem files a study lists by relative path."""
    from lmisafe.model.loading import read_problem_dict

    raw = read_problem_dict(path).get("problems") or []
    root = examples_dir().resolve()
    out = []
    for item in raw if isinstance(raw, list) else []:
        if isinstance(item, str) and item.endswith(".yaml"):
            p = (path.parent / item).resolve()
            if p.is_relative_to(root):
                out.append(p.relative_to(root).with_suffix("").as_posix())
    return out
