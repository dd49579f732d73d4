"""Human-readable output with rich: summaries of designs, verification reports and sweeps.

Presentation only: takes results and certificates, computes nothing but display numbers
(semi-axes via ``sets``), prints to the consoles it is given.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from typing import TYPE_CHECKING, Any

import numpy as np

from lmisafe.checking.certificate import Certificate
from lmisafe.methods import get_method
from lmisafe.model.sets import semi_axes
from lmisafe.status import Status

if TYPE_CHECKING:
    from rich.console import Console
    from rich.table import Table

    from lmisafe.checking.verify import Report

__all__ = [
    "format_matrix",
    "print_design",
    "print_report",
    "print_simulation",
    "print_sweep",
    "sweep_progress",
    "sweep_summary",
]


def style(status: str) -> str:
    """The rich colour of a verdict: success green, "no" red, undecided or failed yellow."""
    s = Status(status)
    if s is Status.INCONCLUSIVE or s.exit_code == 3:
        return "yellow"
    return "green" if s.ok else "red"


def format_matrix(M: Any, digits: int = 4) -> str:
    a = np.atleast_2d(np.asarray(M, dtype=float))
    return "\n".join("[" + ", ".join(f"{x: .{digits}f}" for x in row) + "]" for row in a)


def margins_table(report: Report, title: str) -> Table:
    """One row per condition: name, equation, smallest eigenvalue (and, in exact mode, the
    smallest LDL^T pivot), verdict."""
    from rich.table import Table

    exact = report.mode == "exact"
    t = Table(title=title, title_justify="left")
    t.add_column("condition", no_wrap=True)
    t.add_column("eq.", justify="right", no_wrap=True)
    t.add_column("min eig", justify="right", no_wrap=True)
    t.add_column("min pivot" if exact else "± bound", justify="right", no_wrap=True)
    t.add_column("verdict", no_wrap=True)
    for r in report.results:
        colour = style(r.status)
        extra = r.pivot if exact else r.bound
        t.add_row(
            r.name,
            r.equation,
            f"{r.min_eig:.4g}",
            "" if extra is None else f"{extra:.2g}",
            f"[{colour}]{r.status}[/]",
        )
    return t


def slacks_table(report: Report) -> Table:
    """The semantic slacks (float estimates, information only)."""
    from rich.table import Table

    t = Table(title="slacks (float, information only)", title_justify="left")
    t.add_column("check", no_wrap=True)
    t.add_column("quantity")
    t.add_column("value", justify="right", no_wrap=True)
    t.add_column("limit", justify="right", no_wrap=True)
    for sl in report.slacks:
        v = sl["value"]
        colour = {True: "green", False: "red"}.get(sl["holds"], "yellow")
        t.add_row(
            sl["check"],
            sl["quantity"],
            f"[{colour}]{'n/a' if v is None else format(v, '.4g')}[/]",
            f"{sl['relation']} {sl['limit']:g}",
        )
    return t


def print_report(console: Console, report: Report, source: str) -> None:
    """The verification report of ``lmisafe verify``: conditions, slacks, verdict."""
    console.print(margins_table(report, f"{source}: {report.method} ({report.mode})"))
    if report.slacks:
        console.print(slacks_table(report))
    colour = style(report.status)
    console.print(f"[{colour}]{report.message}[/]")
    if report.valid:
        console.print(f"certified: {report.certified}")
    for w in report.warnings:
        console.print(f"[yellow]warning:[/] {w}")


def print_design(
    console: Console, cert: Mapping[str, Any] | Certificate, report: Report, title: str
) -> None:
    """The design report: K, the barrier, the multipliers, the solver, the check's margins."""
    c = cert if isinstance(cert, Certificate) else Certificate.of(cert)
    prob = c.section("problem")
    console.print(
        f"[bold]{prob['name']}[/]: {title}  (objective {c.objective}, "
        f"formulation {c.formulation}, margin {c.number('margin'):g})"
    )
    search = c.section("search")
    if c.objective == "max-h" or search:
        s1 = search.get("sigma1")
        console.print(
            f"initial level h = {c.number('problem.initial.h'):.6g}"
            + (" (the largest certified)" if c.objective == "max-h" else "")
            + (f", sigma1 = {s1:.4g} (searched)" if s1 is not None else "")
        )
    console.print("K =\n" + format_matrix(c.lookup("controller.K")))
    bar = c.section("barrier")
    p = c.number("barrier.p")
    if "P" in bar:
        P = np.asarray(bar["P"], dtype=float)
        console.print("P = W^-1 =\n" + format_matrix(P))
        console.print(f"p = {p:.6g}")
        axes, _ = semi_axes(P, p)
        console.print("semi-axes of B = E(P, p): " + ", ".join(f"{a:.4f}" for a in axes))
    if "V" in bar:  # Theorem 3: P(alpha) = sum alpha_i P_i and OP1's V (21)
        for i, Pi in enumerate(bar["P_vertices"]):
            console.print(f"P_{i + 1} =\n" + format_matrix(Pi))
        console.print(f"p = {p:.6g}")
        console.print("V (OP1, V >= P_i) =\n" + format_matrix(bar["V"]))
        axes, _ = semi_axes(np.asarray(bar["V"], dtype=float), p)
        console.print("semi-axes of E(V, p): " + ", ".join(f"{a:.4f}" for a in axes))
    mult = c.section("multipliers")
    if "G" in mult:
        console.print("G =\n" + format_matrix(mult["G"]))
    if "T" in mult:
        T = np.asarray(mult["T"], dtype=float)
        console.print("T = Y^-1 = diag(" + ", ".join(f"{T[j, j]:.4g}" for j in range(len(T))) + ")")
    notes = get_method(c.method).report_notes
    for line in notes(c.document) if notes is not None else []:
        console.print(line)
    s = c.section("solver")
    st = s.get("solve_time")
    console.print(
        f"solver: {s['name']}{' (chosen by solver.name auto)' if s.get('auto') else ''}"
        f"{' (bounded Y)' if s.get('bounded') else ''}, "
        f"status {s['status']}, solve {st * 1e3 if st else float('nan'):.1f} ms"
    )
    console.print(margins_table(report, "independent check (P-coordinates)"))
    console.print(f"[green]{report.message}[/]")
    console.print(f"certified: {report.certified}")


def print_compare(console: Console, rows: list[Any], title: str) -> None:
    """The ``lmisafe compare`` table (rows from :func:`lmisafe.studies.compare.compare`)."""
    from rich.console import Console
    from rich.table import Table

    from lmisafe.studies.compare import table_rows

    header, cells = table_rows(rows)
    t = Table(title=f"{title}: objective {rows[0].objective if rows else ''}", title_justify="left")
    for i, h in enumerate(header):
        width = max(len(h), *(len(c[i]) for c in cells)) if cells else len(h)
        t.add_column(h, justify="left" if i < 4 else "right", no_wrap=True, min_width=width)
    for c in cells:
        t.add_row(*c[:3], f"[{style(c[3])}]{c[3]}[/]", *c[4:])
    wide = Console(file=console.file, width=max(console.width, 140), highlight=False)
    wide.print(t)
    console.print(
        "Barrier measured as a set B = E(P, p): trace / log det of (P/p)^-1 = p W. "
        "largest h: a max-h run of the same variant."
    )


def print_simulation(console: Console, rep: Any, source: str) -> None:
    """A :class:`~lmisafe.studies.simulate.SimulationReport`: one row per α, then the totals."""
    from rich.table import Table

    t = Table(
        title=f"{source}: {rep.problem}, {rep.method}; simulation to "
        + (f"step k = {rep.steps}" if rep.steps is not None else f"t = {rep.t_final:g}")
        + " "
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
    console.print(f"[{style(rep.status)}]{rep.message}[/]")


@contextmanager
def sweep_progress(
    console: Console, enabled: bool, total: int | None
) -> Iterator[Callable[[Any], None]]:
    """A rich progress bar on ``console`` when ``enabled`` (the CLI: stderr is a terminal);
    yields the per-point callback."""
    if not enabled:
        yield lambda row: None
        return
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

    cols = [TextColumn("{task.description}"), BarColumn()]
    if total is not None:
        cols.append(MofNCompleteColumn())
    with Progress(*cols, console=console, transient=True) as prog:
        task = prog.add_task("sweep" if total else "bisect", total=total)

        def tick(row: Any) -> None:
            prog.update(task, advance=1, description=f"{row.value:.6g} {row.status}")

        yield tick


def sweep_summary(result: Any) -> str:
    """The one-line summary of a sweep or bisection result, for stderr."""
    if hasattr(result, "rows"):
        d = result.to_dict()["counts"]
        last, first = result.boundary
        text = (
            f"{d['feasible']} feasible, {d['infeasible']} infeasible ({d['implied']} implied), "
            f"{d['failed']} failed; path {result.path} ({result.path_reason})"
        )
        if last is not None or first is not None:
            text += f"; last feasible {last}, first infeasible {first}"
        for c in result.contradictions:
            text += f"; CONTRADICTION: {c}"
        return text
    return f"{result.message}; lower {result.lower}, upper {result.upper}; path {result.path}"


def print_sweep(console: Console, result: Any) -> None:
    """The ``lmisafe sweep`` table: one row per value solved (or implied), or per probe."""
    from rich.table import Table

    rows = result.rows if hasattr(result, "rows") else result.probes
    t = Table(title=f"{result.param} ({result.path})", title_justify="left")
    for col in ("value", "status", "objective", "margin", "solve ms", "wall ms", "solver"):
        t.add_column(col, justify="left" if col in ("status", "solver") else "right")

    def num(x: float | None, fmt: str) -> str:
        return "" if x is None else format(x, fmt)

    for r in rows:
        t.add_row(
            f"{r.value:.6g}",
            f"[{style(r.status)}]{r.status}{'*' if r.implied else ''}[/]",
            num(r.objective, ".5g"),
            num(r.min_margin, ".2g"),
            num(r.solve_ms, ".2f"),
            num(r.wall_ms, ".1f"),
            r.solver.replace("+ybound", "+Y"),
        )
    if any(r.implied for r in rows):
        t.caption = "* implied by monotonicity from a value proved infeasible (not solved)"
        t.caption_justify = "left"
    console.print(t)
