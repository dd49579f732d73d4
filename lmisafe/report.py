"""Human-readable output with rich: summaries of designs and verification reports.

Presentation only: takes results and certificates, computes nothing but display numbers
(semi-axes via ``sets``), prints to the consoles it is given.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from rich.console import Console
from rich.table import Table

from .sets import semi_axes
from .verify import Report

__all__ = ["format_matrix", "print_design", "print_report", "print_simulation"]


def format_matrix(M: Any, digits: int = 4) -> str:
    a = np.atleast_2d(np.asarray(M, dtype=float))
    return "\n".join("[" + ", ".join(f"{x: .{digits}f}" for x in row) + "]" for row in a)


def margins_table(report: Report, title: str) -> Table:
    t = Table(title=title, title_justify="left")
    t.add_column("condition")
    t.add_column("eq.", justify="right")
    t.add_column("min eig" if report.mode == "float" else "min pivot", justify="right")
    t.add_column("verdict")
    for r in report.results:
        style = "green" if r.ok else ("yellow" if r.status == "inconclusive" else "red")
        t.add_row(r.name, r.equation, f"{r.value:.4g}", f"[{style}]{r.status}[/]")
    return t


def print_report(console: Console, report: Report, source: str) -> None:
    console.print(margins_table(report, f"{source}: {report.method} ({report.mode})"))
    style = "green" if report.valid else "red"
    console.print(f"[{style}]{report.message}[/]")
    if report.valid:
        console.print(f"certified: {report.certified}")


def print_design(console: Console, cert: dict[str, Any], report: Report, title: str) -> None:
    prob = cert["problem"]
    console.print(
        f"[bold]{prob['name']}[/]: {title}  (objective {cert['objective']}, "
        f"margin {cert['margin']:g})"
    )
    K = cert["controller"]["K"]
    console.print("K =\n" + format_matrix(K))
    bar = cert["barrier"]
    if "P" in bar:
        P = np.asarray(bar["P"], dtype=float)
        console.print("P = W^-1 =\n" + format_matrix(P))
        console.print(f"p = {bar['p']:.6g}")
        axes, _ = semi_axes(P, float(bar["p"]))
        console.print("semi-axes of B = E(P, p): " + ", ".join(f"{a:.4f}" for a in axes))
    mult = cert.get("multipliers", {})
    if "G" in mult:
        console.print("G =\n" + format_matrix(mult["G"]))
    if "T" in mult:
        console.print(
            "T = Y^-1 = diag("
            + ", ".join(f"{np.asarray(mult['T'])[j, j]:.4g}" for j in range(len(mult["T"])))
            + ")"
        )
    if cert["method"] == "corollary5":
        console.print(
            f"gain bounded by |K_(j) x| <= {prob['design']['input_bound']:g} on "
            "E(P, 1) (design.input_bound)"
        )
    s = cert["solver"]
    st = s.get("solve_time")
    console.print(
        f"solver: {s['name']}{' (bounded Y)' if s.get('bounded') else ''}, "
        f"status {s['status']}, solve {st * 1e3 if st else float('nan'):.1f} ms"
    )
    console.print(margins_table(report, "independent check (P-coordinates)"))
    console.print(f"[green]{report.message}[/]")
    console.print(f"certified: {report.certified}")


def print_simulation(console: Console, rep: Any, source: str) -> None:
    """A :class:`~lmisafe.simulate.SimulationReport`: one row per α, then the totals."""
    t = Table(
        title=f"{source}: {rep.problem}, {rep.method}; simulation to t = {rep.t_final:g} "
        f"({rep.samples} points on each of ∂B, ∂I per α, seed {rep.seed})",
        title_justify="left",
    )
    for col in ("α", "runs", "max x'Sx/s", "max x'Px/p", "max final |x|", "saturated", "left S"):
        t.add_column(col, justify="left" if col == "α" else "right")
    groups: dict[str, list[Any]] = {}
    for r in rep.runs:
        groups.setdefault(r.label, []).append(r)
    for label, runs in groups.items():
        bad = sum(r.violates for r in runs)
        tt = sum(r.t_end for r in runs)
        sat = sum(r.saturation_fraction * r.t_end for r in runs) / tt if tt > 0 else 0.0
        t.add_row(
            label,
            str(len(runs)),
            f"{max(r.max_safe_level for r in runs):.6f}",
            f"{max(r.max_barrier_level for r in runs):.6f}",
            f"{max(r.final_distance for r in runs):.3g}",
            f"{100 * sat:.1f}%",
            f"[{'red' if bad else 'green'}]{bad}[/]",
        )
    console.print(t)
    tot = rep.totals()
    console.print(
        f"total: {tot['runs']} runs, max x'Sx/s = {tot['max_safe_level']:.6f}, "
        f"max x'Px/p = {tot['max_barrier_level']:.6f}, max final |x| = "
        f"{tot['max_final_distance']:.3g}, saturated {100 * tot['saturation_fraction']:.1f}% "
        "of the time"
    )
    w = rep.worst
    console.print(
        f"worst initial point: x0 = [{', '.join(f'{v:.6g}' for v in w.x0)}] ({w.label}, "
        f"∂{w.start}), max x'Sx/s = {w.max_safe_level:.6f}"
    )
    style = "green" if rep.safe else "red"
    console.print(f"[{style}]{rep.message}[/]")
