"""Human-readable output with rich: summaries of designs, verification reports and sweeps.

Presentation only: takes results and certificates, computes nothing but display numbers
(semi-axes via ``sets``), prints to the consoles it is given.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from typing import TYPE_CHECKING, Any

import numpy as np
from rich.markup import escape

from lmisafe.checking.certificate import Certificate
from lmisafe.methods import get_method
from lmisafe.model.sets import semi_axes
from lmisafe.status import Status

if TYPE_CHECKING:
    from rich.console import Console
    from rich.table import Table

    from lmisafe.checking.readout import Readout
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


def format_matrix(M: Any, digits: int = 5) -> str:
    """Rows of ``M`` with ``digits`` significant digits (not fixed decimals: a gain of
    -0.000977 next to -337.7 keeps its digits), right-aligned in columns."""
    a = np.atleast_2d(np.asarray(M, dtype=float))
    cells = [[f"{x:.{digits}g}" for x in row] for row in a]
    width = max((len(c) for row in cells for c in row), default=1)
    return "\n".join("[" + ", ".join(c.rjust(width) for c in row) + "]" for row in cells)


def gain_lines(c: Certificate) -> list[str]:
    """What the certificate says about the gain as implemented: the radius r of
    :mod:`lmisafe.checking.gain_radius` and, for ``design.gain_digits``, the rounding."""
    out = []
    rnd = c.section("rounding")
    if rnd:
        cost = rnd.get("cost")
        said = (
            f"; cost {100 * cost:.3g} % of {rnd.get('measure')} ({rnd.get('unrounded'):.6g} "
            f"unrounded, {rnd.get('rounded'):.6g} rounded)"
            if cost is not None
            else ""
        )
        more = (
            f" ({rnd.get('requested_digits')} digits were not enough)"
            if rnd.get("digits") != rnd.get("requested_digits")
            else ""
        )
        out.append(
            f"K rounded to {rnd.get('digits')} significant digits{more} and certified as "
            f"given ({c.method}; designed by {rnd.get('method')}){said}"
        )
    gr = c.section("gain_radius")
    r = gr.get("r") if gr else None
    if isinstance(r, int | float) and r > 0:
        out.append(
            f"gain radius r = {r:.2g}: every K + dK with |dK_ij| <= r is certified by the "
            "same barrier (checked by verify)"
        )
    elif gr:
        out.append("gain radius: none stated (the certificate is for K exactly)")
    return out


#: How the checked quantity is labelled, by condition kind.
CHECKED = {"lmi": "λmin ", "semantic": "λmin ", "scalar": "", "structure": "off-diag "}


def _source(r: Any) -> str:
    """Where a condition comes from: ``(26)`` for an equation number; ``def. B`` for (12),
    the definition of B = E(P, p), which needs P > 0 and p > 0; ``implied`` for a semantic
    check (what the theorem's conditions imply, checked directly)."""
    if r.equation == "12":
        return "def. B"
    if r.kind == "semantic":
        return "implied"
    return f"({r.equation})" if r.equation.isdigit() else r.equation


def _checked(r: Any, exact: bool) -> str:
    """The checked quantity: the smallest eigenvalue of a matrix condition, a scalar's
    value, the largest off-diagonal magnitude of a structural one.  In exact mode the float
    estimate is shown only when its sign agrees with the exact verdict."""
    label = CHECKED.get(r.kind, "λmin ")
    if r.kind == "structure":  # minus the largest off-diagonal magnitude, or 1 when none
        return label + ("0" if r.min_eig > 0 else f"{-r.min_eig:.3g}")
    if exact and r.ok and r.min_eig <= 0:
        return label + "> 0 (below float)"
    if exact and not r.ok and r.min_eig > 0:
        return label + ("< 0" if r.strict else "<= 0") + " (below float)"
    return label + f"{r.min_eig:.4g}"


def _named(condition: str, inputs: Sequence[str]) -> str:
    """``(27) input 1`` -> ``(27) input 1 (F)`` when the problem names its inputs."""
    import re

    def name(m: re.Match[str]) -> str:
        j = int(m.group(1)) - 1
        named = 0 <= j < len(inputs) and inputs[j] != f"u{j + 1}"  # not the default name
        return f"{m.group(0)} ({inputs[j]})" if named else m.group(0)

    return re.sub(r"input (\d+)", name, condition) if inputs else condition


def margins_table(report: Report, title: str, inputs: Sequence[str] = ()) -> Table:
    """One row per condition: name, where it comes from, the checked quantity (and, in
    exact mode, the smallest LDL^T pivot, else the float bound on the eigenvalue), verdict."""
    from rich.table import Table

    exact = report.mode == "exact"
    t = Table(title=title, title_justify="left")
    t.add_column("condition", no_wrap=True)
    t.add_column("from", no_wrap=True)
    t.add_column("checked", justify="right", no_wrap=True)
    t.add_column("min pivot" if exact else "± bound", justify="right", no_wrap=True)
    t.add_column("verdict", no_wrap=True)
    scaled = False
    for r in report.results:
        colour = style(r.status)
        extra = r.pivot if exact else r.bound
        shown = "" if extra is None or r.kind == "structure" else f"{extra:.2g}"
        checked = _checked(r, exact or r.pivot is not None)
        eq = getattr(r, "equilibrated", None)
        if eq is not None and not exact:  # the numbers that decided the row (E M E's)
            checked, shown, scaled = f"λmin(EME)* {eq[0]:.4g}", f"{eq[1]:.2g}", True
        elif r.pivot is not None and not exact:  # float+exact: decided by the exact pivots
            shown = f"exact, pivot {r.pivot:.2g}"
        t.add_row(
            escape(_named(r.name, inputs)),
            _source(r),
            checked,
            shown,
            f"[{colour}]{r.status}[/]",
        )
    if scaled:
        t.caption = (
            "* decided on E M E, E = diag(2^-k) equilibrating M's diagonal (a congruence: "
            "the same definiteness), whose bound is the one shown"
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


def _quantity(value: float, unit: str | None) -> str:
    return escape(f"{value:.4g}" + (f" {unit}" if unit else ""))


def readout_table(ro: Readout) -> Table:
    """Per-state and per-input bounds over the barrier, in the problem's names and units."""
    from rich.table import Table

    over = {
        "common": "B",
        "vertex": "every B(α)",
        "hull": "the hull B",
        "hull-vertex": "every hull B(α)",
    }[ro.kind]
    t = Table(title=f"bounds over {over} (float)", title_justify="left")
    for col in ("signal", "max over B", "limit", "note"):
        t.add_column(col, justify="right" if col in ("max over B", "limit") else "left")
    for st in ro.states:
        label = escape(st["name"] + (f" [{st['unit']}]" if st["unit"] else ""))
        t.add_row(label, _quantity(st["max_abs"], st["unit"]), "", "|x_i|")
    for inp in ro.inputs:
        label = escape(inp["name"] + (f" [{inp['unit']}]" if inp["unit"] else ""))
        mu = inp["u_max"]
        sat = inp["saturation_possible"]
        note = (
            "|(Kx)_j|; no limit (unsaturated model)"
            if sat is None
            else "|(Kx)_j|; [yellow]can saturate inside B[/]"
            if sat
            else "|(Kx)_j|; never saturates inside B"
        )
        t.add_row(
            label,
            _quantity(inp["max_abs_Kx"], inp["unit"]),
            "" if mu is None else _quantity(mu, inp["unit"]),
            note,
        )
    return t


def print_readout(console: Console, ro: Readout) -> None:
    """The read-out of :mod:`lmisafe.checking.readout`: bounds, axes, what binds, decay."""
    console.print(readout_table(ro))
    names = [st["name"] for st in ro.states]
    for k, axes in enumerate(ro.axes[:4]):
        head = "semi-axes of B" if ro.kind == "common" else f"semi-axes of ellipsoid {k + 1}"
        parts = []
        for ax in axes:
            d = ", ".join(f"{x:+.3f}" for x in ax["direction"])
            parts.append(f"{ax['length']:.4g} along ({d})")
        console.print(escape(f"{head} (directions in ({', '.join(names)})): " + "; ".join(parts)))
    active = [c["check"] for c in ro.containments if c["active"]]
    ratios = ", ".join(f"{c['check']} {c['ratio']:.4g}" for c in ro.containments)
    console.print(f"containments (max ratio, 1 = touching): {ratios}; active: {_none(active)}")
    if ro.saturation_possible is False:
        console.print(
            "saturation is never active inside B: the loop is linear on B, the saturation "
            "limits constrain K only through B ⊆ D_u"
        )
    rate = ro.decay_rate
    unit = getattr(ro, "decay_unit", "1/s")
    label = "contraction factor" if unit == "per step" else "decay rate"
    if rate is None:
        console.print(f"{label}: {ro.decay_note}")
    elif unit == "per step":  # enough digits to tell 0.99999 from 1
        console.print(
            f"{label}: {rate:.8g} per step, 1 - factor = {1 - rate:.3g} ({ro.decay_note})"
        )
    else:
        console.print(f"{label}: {rate:.4g} 1/s ({ro.decay_note})")


def _none(items: list[str]) -> str:
    return ", ".join(items) if items else "none"


def print_report(console: Console, report: Report, source: str, ro: Readout | None = None) -> None:
    """The verification report of ``lmisafe verify``: conditions, slacks, verdict, and for a
    valid certificate its read-out."""
    names = [i["name"] for i in ro.inputs] if ro is not None else []
    console.print(margins_table(report, f"{source}: {report.method} ({report.mode})", names))
    if report.slacks:
        console.print(slacks_table(report))
    colour = style(report.status)
    console.print(f"[{colour}]{report.message}[/]")
    if report.valid:
        if ro is not None:
            print_readout(console, ro)
        console.print(f"certified: {report.certified}")
    for w in report.warnings:
        console.print(f"[yellow]warning:[/] {w}")


def _max_h_label(c: Certificate) -> str:
    """What a max-h level is: the largest the LMIs certify, or a verified lower bound."""
    if c.section("max_h").get("largest", True):
        return " (the largest certified)"
    return " (a verified lower bound: the optimum was reached under the bounded retry's bound)"


def print_design(
    console: Console, cert: Mapping[str, Any] | Certificate, report: Report, title: str
) -> None:
    """The design report: K, the barrier, the multipliers, the solver, the check's margins."""
    c = cert if isinstance(cert, Certificate) else Certificate.of(cert)
    prob = c.section("problem")
    from lmisafe.methods.objectives import in_words

    console.print(f"[bold]{prob['name']}[/]: {title}")
    console.print(
        f"objective: {in_words(str(c.objective), c.formulation)}; every strict LMI with "
        f"margin {c.number('margin'):g}"
    )
    search = c.section("search")
    if c.objective == "max-h" or search:
        s1 = search.get("sigma1")
        console.print(
            f"initial level h = {c.number('problem.initial.h'):.6g}"
            + (_max_h_label(c) if c.objective == "max-h" else "")
            + (f", sigma1 = {s1:.4g} (searched)" if s1 is not None else "")
        )
    ctl = c.section("controller")
    if "F_pieces" in ctl:  # hull-composite: a nonlinear law, a gain per piece
        console.print(
            "controller: u = sat(F(gamma*(x)) x), F(gamma) = (sum_k gamma_k F_k W_k)"
            "(sum_k gamma_k W_k)^-1, gamma*(x) minimizing x'(sum_k gamma_k W_k)^-1 x"
        )
        for k, F in enumerate(ctl["F_pieces"]):
            console.print(f"F_{k + 1} =\n" + format_matrix(F))
    else:
        console.print("K =\n" + format_matrix(c.lookup("controller.K")))
    for line in gain_lines(c):
        console.print(line)
    bar = c.section("barrier")
    p = c.number("barrier.p")
    if "P" in bar:
        P = np.asarray(bar["P"], dtype=float)
        console.print("P = W^-1 =\n" + format_matrix(P))
        console.print(f"p = {p:.6g}")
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
    console.print(solver_line(s))
    from lmisafe.checking.readout import try_readout

    ro = try_readout(c.document)
    names = [i["name"] for i in ro.inputs] if ro is not None else []
    console.print(margins_table(report, "independent check (P-coordinates)", names))
    console.print(f"[green]{report.message}[/]")
    if ro is not None:
        print_readout(console, ro)
    console.print(f"certified: {report.certified}")


def print_explanation(console: Console, why: Any) -> None:
    """``design --explain``: how far each ingredient must (or could) move, one row each."""
    from rich.table import Table

    head = "what binds" if not why.feasible else "room left"
    t = Table(title=f"{why.problem}: {head} (each factor a verified design)", title_justify="left")
    for col in ("ingredient", "field", "certified x", "not at x", "solves"):
        t.add_column(
            col, justify="left" if col in ("ingredient", "field") else "right", no_wrap=True
        )
    from lmisafe.studies.explain import distinct

    for m in why.moves:
        bad = m.bracket[1]
        good, worse = (
            distinct(m.factor, bad) if m.factor is not None and bad is not None else ("", "")
        )
        t.add_row(
            m.ingredient,
            m.field,
            "none" if m.factor is None else good or f"{m.factor:.4g}",
            "" if bad is None else worse,
            str(m.solves),
        )
    console.print(t)
    for m in why.moves:
        console.print(escape(f"{m.ingredient}: {m.note}"))


def solver_line(s: Mapping[str, Any]) -> str:
    """Which solver produced the point, and which was the first choice (and who chose it)."""
    st = s.get("solve_time")
    attempts = s.get("attempts") or []
    first = attempts[0].get("solver", s["name"]) if attempts else s["name"]
    auto = s.get("auto") or {}
    chooser = (
        f"solver.name {auto['replaced']} replaced: {auto.get('reason', '')}"
        if isinstance(auto, Mapping) and auto.get("replaced")
        else "solver.name auto"
        if auto
        else "solver.name"
    )
    choice = (
        f"the first choice ({chooser})"
        if first == s["name"]
        else f"the fallback after {first} (first choice by {chooser})"
    )
    ms = f"{st * 1e3:.1f} ms" if st else "time unknown"
    return (
        f"solver: {s['name']}{' (bounded Y)' if s.get('bounded') else ''} produced the point, "
        f"{choice}; status {s['status']}, solve {ms}"
    )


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


def print_simulation(console: Console, rep: Any, source: str, states: Sequence[Any] = ()) -> None:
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
    names = [sig.label for sig in states] or [f"x{i + 1}" for i in range(len(w.x0))]
    x0 = ", ".join(f"{n} = {v:.6g}" for n, v in zip(names, w.x0, strict=True))
    console.print(
        f"worst initial point: x0 = ({escape(x0)}) ({w.label}, "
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
            text += f"; last feasible {_swept(last)}, first infeasible {_swept(first)}"
        for c in result.contradictions:
            text += f"; CONTRADICTION: {c}"
        return text
    return (
        f"{result.message}; lower {_swept(result.lower)}, upper {_swept(result.upper)}; "
        f"path {result.path}"
    )


def _swept(x: float | None) -> str:
    """A swept value for a summary: ``none`` when absent, else its shortest repr."""
    return "none" if x is None else repr(float(x))


def print_sweep(console: Console, result: Any) -> None:
    """The ``lmisafe sweep`` table: one row per value solved (or implied), or per probe."""
    from rich.table import Table

    rows = result.rows if hasattr(result, "rows") else result.probes
    t = Table(title=f"{result.param} ({result.path})", title_justify="left")
    for col in ("value", "status", "solver objective", "margin", "solve ms", "wall ms", "solver"):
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
