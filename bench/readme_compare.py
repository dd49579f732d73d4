"""Regenerate the comparison table in docs/methods/index.md (``make compare-table``).

Runs :func:`lmisafe.studies.compare.compare` on the bundled examples (and Example 1 with s = 4, the
case where the paper's sigma1 = 1 loses most) and replaces the text between the markers
``<!-- compare:begin -->`` and ``<!-- compare:end -->`` in docs/methods/index.md.  Times are
wall-clock
on the machine that ran it.
"""

from __future__ import annotations

import sys
from pathlib import Path

import lmisafe
from lmisafe.checking.certificate import atomic_write_text
from lmisafe.studies.compare import compare, to_markdown

ROOT = Path(__file__).resolve().parent.parent
BEGIN, END = "<!-- compare:begin -->", "<!-- compare:end -->"
CASES = [
    ("problems/example1.yaml", []),
    ("problems/example1.yaml", ["safe.s=4"]),
    ("problems/example2.yaml", []),
    ("problems/nominal.yaml", []),
]


def main() -> int:
    parts = []
    for path, overrides in CASES:
        problem = lmisafe.load_problem(ROOT / path, overrides)
        title = f"{path}" + (f" --set {' '.join(overrides)}" if overrides else "")
        parts.append(to_markdown(compare(problem), f"lmisafe compare {title}"))
    readme = ROOT / "docs" / "methods" / "index.md"
    text = readme.read_text(encoding="utf-8")
    if BEGIN not in text or END not in text:
        print(f"docs/methods/index.md has no {BEGIN} ... {END} markers", file=sys.stderr)
        return 2
    head, rest = text.split(BEGIN, 1)
    _old, tail = rest.split(END, 1)
    atomic_write_text(readme, head + BEGIN + "\n" + "\n".join(parts) + END + tail)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
