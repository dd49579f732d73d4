"""The ``study`` command's rendering: progress bar, summary table, ``summary.md``, figures.

The work is :func:`lmisafe.studies.distributed.run_study`; this module only shows and writes
what it returns.  matplotlib is imported only when a figure is drawn.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from rich.console import Console

from lmisafe.status import Status
from lmisafe.studies.distributed import COUNTED
from lmisafe.studies.summary import HEADER, VariantSummary, cells, performance_ratios

__all__ = ["feasibility_map", "performance_profile", "print_summary", "study_progress"]


@contextmanager
def study_progress(
    console: Console, enabled: bool, total: int
) -> Iterator[Callable[[dict[str, Any], Counter[str]], None]]:
    """A rich progress bar with the counts feasible / infeasible / undecided / failed."""
    if not enabled:
        yield lambda row, counts: None
        return
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

    cols = [TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn()]
    with Progress(*cols, console=console, transient=True) as prog:
        task = prog.add_task("study", total=total)

        def tick(row: dict[str, Any], counts: Counter[str]) -> None:
            text = ", ".join(f"{counts[s]} {s}" for s in COUNTED)
            prog.update(task, advance=1, description=text)

        yield tick


def print_summary(console: Console, title: str, summaries: Sequence[VariantSummary]) -> None:
    """The summary as a rich table (compact: the counts in one column, no n; ``summary.md``
    has every column)."""
    from rich.table import Table

    table = Table(title=title)
    heads = ("variant", "tasks", "certified", "feas/inf/und/fail", *HEADER[7:])
    for h in heads:
        table.add_column(h.replace(" med [q1, q3]", "\nmed [q1, q3]"), overflow="fold")
    for s in summaries:
        c = cells(s)
        counts = "/".join(c[3:7])
        table.add_row(*c[:3], counts, *(x.split(" (n=")[0] for x in c[7:]))
    console.print(table)


def _figure() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def performance_profile(
    rows: Sequence[dict[str, Any]], fields: Sequence[str], out: Path, title: str
) -> Path:
    """Dolan-Moré performance profile of the certified objective (higher curve: better)."""
    plt = _figure()
    ratios = performance_ratios(rows, fields)
    finite = [x for rs in ratios.values() for x in rs if math.isfinite(x)]
    top = max([*finite, 1.0]) * 1.05 + 1e-9
    fig, ax = plt.subplots(figsize=(6, 4))
    for name, rs in ratios.items():
        xs = sorted(x for x in rs if math.isfinite(x))
        n = len(rs)
        taus = [1.0, *xs, top]
        rho = [sum(1 for x in xs if x <= t) / n for t in taus]
        ax.step(taus, rho, where="post", label=f"{name} ({len(xs)}/{n})")
    ax.set_xlabel("tau: objective of the best variant / this variant's")
    ax.set_ylabel("share of instances within tau of the best")
    ax.set_ylim(0, 1.02)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out


def feasibility_map(
    rows: Sequence[dict[str, Any]], fields: Sequence[str], out: Path, title: str
) -> Path:
    """For a 2-D grid: per variant, the share of problems certified at each point."""
    plt = _figure()
    fx, fy = fields[0], fields[1]
    variants = list(dict.fromkeys(str(r["variant"]) for r in rows))
    fig, axes = plt.subplots(
        1, len(variants), figsize=(4 * len(variants) + 1, 3.8), squeeze=False, sharey=True
    )
    for ax, name in zip(axes[0], variants, strict=True):
        cert: dict[tuple[float, float], list[int]] = {}
        for r in rows:
            if r["variant"] == name:
                c = cert.setdefault((r[fx], r[fy]), [0, 0])
                c[0] += r["status"] == Status.FEASIBLE
                c[1] += 1
        pts = sorted(cert)
        share = [cert[p][0] / cert[p][1] for p in pts]
        sc = ax.scatter(
            [p[0] for p in pts],
            [p[1] for p in pts],
            c=share,
            cmap="RdYlGn",
            vmin=0,
            vmax=1,
            marker="s",
            s=60,
        )
        ax.set_title(name, fontsize=9)
        ax.set_xlabel(fx)
    axes[0][0].set_ylabel(fy)
    fig.colorbar(sc, ax=axes[0].tolist(), label="share certified")
    fig.suptitle(title)
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out


def run_study_command(
    file: Path,
    scheduler: str | None,
    workers: int | None,
    out: Path | None,
    resume: bool,
    figures: bool,
    json_out: bool,
    quiet: bool,
    err: Console,
    stdout: Console,
) -> int:
    """``lmisafe study``: validate, run, write the tables, the summary and the figures;
    returns the exit code (0 ran, 3 some task failed after retries; bad input raises)."""
    from lmisafe.checking.certificate import atomic_write_text
    from lmisafe.cli.output import emit_json
    from lmisafe.errors import InputError
    from lmisafe.studies.distributed import run_study
    from lmisafe.studies.study import read_study
    from lmisafe.studies.summary import markdown, summarize

    if workers is not None and workers < 0:
        raise InputError("", field="--workers", expected="an integer >= 0", found=str(workers))
    if scheduler is not None and workers is not None:
        raise InputError(
            "", field="--workers", expected="no --workers with --scheduler", found="both"
        )
    study = read_study(file)
    directory = out if out is not None else Path(f"{study.name}-study")
    show = not (json_out or quiet)
    seen = [0]

    try:
        with study_progress(err, show and err.is_terminal, len(study.tasks)) as tick:

            def row(r: Any, counts: Any) -> None:
                seen[0] += 1
                tick(r, counts)

            run = run_study(
                study, directory, scheduler=scheduler, workers=workers, resume=resume, on_row=row
            )
    except KeyboardInterrupt:
        from lmisafe.status import INTERRUPTED

        err.print(
            f"interrupted: {seen[0]} of {len(study.tasks)} tasks done and kept in "
            f"{directory}/ (rows.jsonl, results tables); run the same command with --resume "
            "to compute only the rest",
            soft_wrap=True,  # one line, however long the directory's path
        )
        return INTERRUPTED
    summaries = summarize(run.rows, study.fields)
    notes = [
        f"{len(study.tasks)} tasks ({run.computed} computed, {run.reused} from earlier runs) "
        f"in {run.wall_s:.1f} s on {run.workers or 1} worker(s); results in "
        f"{directory}/results.parquet and results.csv, certificates in {directory}/certs/."
    ]
    made = []
    if figures and run.rows:
        if len(study.fields) == 2:
            made.append(
                feasibility_map(
                    run.rows, study.fields, directory / "feasibility-map.png", study.name
                )
            )
        if len(study.variants) >= 2:
            made.append(
                performance_profile(
                    run.rows, study.fields, directory / "performance-profile.png", study.name
                )
            )
    notes += [f"![{p.stem}]({p.name})" for p in made]
    atomic_write_text(directory / "summary.md", markdown(study.name, summaries, notes))
    if json_out:
        emit_json(
            {
                "study": study.name,
                "directory": str(directory),
                "tasks": len(study.tasks),
                "computed": run.computed,
                "reused": run.reused,
                "counts": {s: run.counts[s] for s in COUNTED},
                "summary": [dict(zip(HEADER, cells(s), strict=True)) for s in summaries],
                "figures": [str(p) for p in made],
                "exit_code": run.return_code,
            }
        )
    elif show:
        print_summary(stdout, f"study {study.name}", summaries)
    if not quiet or run.return_code:
        counts = ", ".join(f"{run.counts[s]} {s}" for s in COUNTED)
        err.print(f"study {study.name}: {counts}; {notes[0]}")
    return run.return_code
