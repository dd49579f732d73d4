"""The discrete-time table of docs/methods/discrete.md (issue 18; ``make dt-table``).

Example 1 and Example 2 are discretized by ``lmisafe discretize`` (ZOH per vertex,
:func:`lmisafe.model.discretize.discretize`) at T = 0.2, 0.1, 0.05, 0.01, and the largest
certifiable h (``max-h``) is found with the common-W ``dt-theorem4``, the dilated
``dt-dilated`` and its time-varying form ``dt-dilated-tv``; the continuous row is Theorem 4
(exact formulation) and, for the dilated column, the continuous ``pd-dilated``.  Every
number comes from a certificate that passed the float check of the design pipeline and
``verify --exact``.  The table replaces the text
between ``<!-- dt-table:begin -->`` and ``<!-- dt-table:end -->`` in
docs/methods/discrete.md (``--print``:
stdout only).
"""

from __future__ import annotations

import sys
from pathlib import Path

import lmisafe
from lmisafe.checking.certificate import atomic_write_text
from lmisafe.model.discretize import discretize

ROOT = Path(__file__).resolve().parent.parent
BEGIN, END = "<!-- dt-table:begin -->", "<!-- dt-table:end -->"
STEPS = (0.2, 0.1, 0.05, 0.01)
COMMON, DILATED, PAIRWISE = "dt-theorem4", "dt-dilated", "dt-dilated-tv"
CONTINUOUS = {COMMON: "theorem4", DILATED: "pd-dilated"}
DISCRETE = (COMMON, DILATED, PAIRWISE)
FINE_MARGIN = 1e-8


def largest_h(problem: lmisafe.Problem) -> str:
    res = lmisafe.design(problem)
    if not res.feasible or res.certificate is None:
        return str(res.status)
    cert = res.certificate
    if not lmisafe.verify_certificate(cert, exact=True).valid:
        return "not proved"
    return f"{cert['problem']['initial']['h']:.5f}"


def row(name: str) -> list[list[str]]:
    base = lmisafe.load_problem(ROOT / "problems" / name)
    out = []
    cells = ["continuous"]
    for m in (COMMON, DILATED):
        pr = lmisafe.load_problem(
            ROOT / "problems" / name,
            [
                f"design.method={CONTINUOUS[m]}",
                "design.formulation=exact",
                "design.objective=max-h",
            ],
        )
        cells.append(largest_h(pr))
    out.append([*cells, "-", "-"])
    for T in STEPS:
        data, rep = discretize(base, T)
        cells = [f"{T:g}"]
        for m in DISCRETE:
            data["design"] = {**data["design"], "method": m, "objective": "max-h"}
            cells.append(largest_h(lmisafe.problem_from_dict(data, source=f"{name}@T={T:g}")))
        cells.append(f"{rep.max_distance_vertices:.2g}")
        out.append(cells)
    # the margin of the strict LMIs costs O(margin / T) at small T: the last step again
    cells = [f"{STEPS[-1]:g}, margin {FINE_MARGIN:g}"]
    for m in DISCRETE:
        data["design"] = {**data["design"], "method": m, "margin": FINE_MARGIN}
        cells.append(largest_h(lmisafe.problem_from_dict(data, source=f"{name}@fine")))
    out.append([*cells, "-"])
    return out


def table() -> str:
    lines = []
    for name in ("example1.yaml", "example2.yaml"):
        lines += [
            f"`{name}`, ZOH per vertex, largest certified h (`max-h`, each verified `--exact`):",
            "",
            "| T | common W (`dt-theorem4`) | dilated, constant α (`dt-dilated`) "
            "| dilated, time-varying α (`dt-dilated-tv`) | hull gap (sampled) |",
            "|---|---|---|---|---|",
        ]
        lines += ["| " + " | ".join(r) + " |" for r in row(name)]
        lines.append("")
    lines.append(
        "Continuous row: Theorem 4 (exact formulation) and `pd-dilated`.  Hull gap: the "
        "largest sampled distance of the ZOH of A(alpha), B(alpha) from the hull of the "
        "ZOH'd vertices (Frobenius norm of [A_d B_d]; Example 1 has one vertex).  The "
        "decrease of (dt-26) is O(T), so its margin is design.margin times the program's "
        "step scale max_i ||A_i - I|| (issue 26; before, an absolute 1e-6 cost O(margin / T): "
        f"0.69246 at T = 0.01): the last row repeats T = {STEPS[-1]:g} with design.margin "
        f"{FINE_MARGIN:g}, which now moves the answer by at most 3e-5."
    )
    return "\n".join(lines) + "\n"


def main(argv: list[str]) -> int:
    text = table()
    if "--print" in argv:
        print(text, end="")
        return 0
    readme = ROOT / "docs" / "methods" / "discrete.md"
    old = readme.read_text(encoding="utf-8")
    if BEGIN not in old or END not in old:
        print(f"docs/methods/discrete.md has no {BEGIN} ... {END} markers", file=sys.stderr)
        return 2
    head, rest = old.split(BEGIN, 1)
    _old, tail = rest.split(END, 1)
    atomic_write_text(readme, head + BEGIN + "\n" + text + END + tail)
    print(text, end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
