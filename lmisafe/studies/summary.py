"""A study's summary: per variant, % certified and how it compares with the best variant.

For every *instance* (one problem at one grid point) the variants are compared on the rows
certified there (``feasible``: a certificate that passed the independent check):

* ``objective_value`` relative to the best variant with the same objective on the instance
  (the size of the certified barrier set, :func:`lmisafe.studies.study.objective_value`;
  larger is better, so the best is 1 and the others in (0, 1]);
* ``largest_h`` relative to the best on the instance, likewise;
* the performance ratio of Dolan & Moré (2002), best / value >= 1 (infinite when the variant
  certifies nothing on the instance), whose distribution over instances is the performance
  profile rho(tau) = share of instances with ratio <= tau.

Medians and quartiles are over the instances where the variant certified (its n is given).
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from lmisafe.status import Status

__all__ = ["VariantSummary", "instance_key", "markdown", "performance_ratios", "summarize"]


def instance_key(row: Mapping[str, Any], fields: Sequence[str]) -> tuple[Any, ...]:
    """The instance of a row: its problem and its grid point."""
    return (row.get("problem"), *[row.get(f) for f in fields])


def _quartiles(xs: list[float]) -> tuple[float, float, float] | None:
    if not xs:
        return None
    q1, q2, q3 = np.percentile(np.asarray(xs, dtype=float), [25, 50, 75])
    return float(q1), float(q2), float(q3)


@dataclass
class VariantSummary:
    """One variant's line of the summary."""

    variant: str
    tasks: int = 0
    counts: dict[str, int] = field(default_factory=dict)
    objective_rel: tuple[float, float, float] | None = None
    objective_n: int = 0
    largest_h_rel: tuple[float, float, float] | None = None
    largest_h_n: int = 0
    wall_ms: tuple[float, float, float] | None = None
    best_share: float = 0.0

    @property
    def certified(self) -> float:
        """Share of the variant's tasks certified (0..1)."""
        return self.counts.get(Status.FEASIBLE, 0) / self.tasks if self.tasks else 0.0


def _relative(
    rows: Sequence[Mapping[str, Any]], fields: Sequence[str], column: str
) -> dict[int, float]:
    """Row position -> value / best on its instance (same objective), certified values only
    (``objective_value`` of a feasible row; ``largest_h`` is only set when certified)."""

    def usable(r: Mapping[str, Any]) -> bool:
        v = r.get(column)
        certified = column == "largest_h" or r.get("status") == Status.FEASIBLE
        return certified and v is not None and math.isfinite(v)

    def key(r: Mapping[str, Any]) -> tuple[Any, ...]:
        return (*instance_key(r, fields), r.get("objective"))

    best: dict[tuple[Any, ...], float] = {}
    for r in rows:
        if usable(r):
            best[key(r)] = max(best.get(key(r), -math.inf), r[column])
    return {
        i: r[column] / best[key(r)] for i, r in enumerate(rows) if usable(r) and best[key(r)] > 0
    }


def performance_ratios(
    rows: Sequence[Mapping[str, Any]], fields: Sequence[str]
) -> dict[str, list[float]]:
    """Variant -> its performance ratio best / value on every instance (inf: not certified)."""
    rel = _relative(rows, fields, "objective_value")
    out: dict[str, list[float]] = defaultdict(list)
    for i, r in enumerate(rows):
        x = rel.get(i)
        out[str(r.get("variant"))].append(1.0 / x if x else math.inf)
    return dict(out)


def summarize(rows: Sequence[Mapping[str, Any]], fields: Sequence[str]) -> list[VariantSummary]:
    """The per-variant summary, in order of first appearance."""
    obj = _relative(rows, fields, "objective_value")
    hh = _relative(rows, fields, "largest_h")
    by: dict[str, VariantSummary] = {}
    rel_o: dict[str, list[float]] = defaultdict(list)
    rel_h: dict[str, list[float]] = defaultdict(list)
    walls: dict[str, list[float]] = defaultdict(list)
    for i, r in enumerate(rows):
        name = str(r.get("variant"))
        s = by.setdefault(name, VariantSummary(name))
        s.tasks += 1
        st = str(r.get("status"))
        s.counts[st] = s.counts.get(st, 0) + 1
        if i in obj:
            rel_o[name].append(obj[i])
        if i in hh:
            rel_h[name].append(hh[i])
        if r.get("wall_ms") is not None:
            walls[name].append(float(r["wall_ms"]))
    for name, s in by.items():
        s.objective_rel, s.objective_n = _quartiles(rel_o[name]), len(rel_o[name])
        s.largest_h_rel, s.largest_h_n = _quartiles(rel_h[name]), len(rel_h[name])
        s.wall_ms = _quartiles(walls[name])
        s.best_share = sum(1 for x in rel_o[name] if x >= 1 - 1e-6) / s.tasks if s.tasks else 0.0
    return list(by.values())


def _q(t: tuple[float, float, float] | None, n: int, fmt: str = ".4g") -> str:
    if t is None:
        return "-"
    return f"{t[1]:{fmt}} [{t[0]:{fmt}}, {t[2]:{fmt}}] (n={n})"


#: The summary table's header (the rich table and the Markdown file use it).
HEADER = (
    "variant",
    "tasks",
    "certified",
    "feas.",
    "infeas.",
    "undec.",
    "failed",
    "objective/best med [q1, q3]",
    "largest h/best med [q1, q3]",
    "ms med [q1, q3]",
)


def cells(s: VariantSummary) -> list[str]:
    """One variant's cells, as in :data:`HEADER`."""
    c = s.counts
    return [
        s.variant,
        str(s.tasks),
        f"{100 * s.certified:.1f}%",
        str(c.get(Status.FEASIBLE, 0)),
        str(c.get(Status.INFEASIBLE, 0)),
        str(c.get(Status.UNDECIDED, 0)),
        str(c.get(Status.FAILED, 0)),
        _q(s.objective_rel, s.objective_n, ".3f"),
        _q(s.largest_h_rel, s.largest_h_n, ".3f"),
        _q(s.wall_ms, s.tasks, ".0f"),
    ]


def markdown(name: str, summaries: Sequence[VariantSummary], notes: Sequence[str] = ()) -> str:
    """The summary as a Markdown document (``DIR/summary.md``)."""
    lines = [f"# Study {name}", ""]
    lines += [f"{n}" for n in notes]
    if notes:
        lines.append("")
    lines.append("| " + " | ".join(HEADER) + " |")
    lines.append("|" + " --- |" * len(HEADER))
    for s in summaries:
        lines.append("| " + " | ".join(cells(s)) + " |")
    lines += [
        "",
        "certified: share of the variant's tasks with a certificate that passed the independent "
        "check. objective: the size of the certified barrier set (trace (P/p)^-1; vol(B)/vol(S) "
        "for max-logdet; h for max-h) divided by the best variant's on the same problem and "
        "point, over the instances the variant certified (n).",
        "",
    ]
    return "\n".join(lines) + "\n"
