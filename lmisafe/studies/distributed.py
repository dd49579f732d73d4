"""The driver of ``lmisafe study``: a study's tasks on Dask distributed, or in this process.

* ``workers=None`` and no ``scheduler``: a :class:`distributed.LocalCluster` with one worker
  *process* per core (one thread each), started and stopped here;
* ``scheduler="tcp://HOST:PORT"``: an existing cluster (its workers need lmisafe installed;
  they need no shared file system: a task returns its row and its certificates, and the
  driver writes them);
* ``workers=0``: no Dask, a serial loop in this process (the baseline of the benchmarks).

One Dask task per study task (:func:`lmisafe.studies.study.run_task`).  Each worker keeps its
compiled programs between tasks (:data:`lmisafe.studies.study.PROGRAMS`).  A task that raises
is a ``failed`` row (``run_task`` catches it); a worker that dies (kill -9) has its task
rescheduled by the scheduler on another worker (the nanny restarts the dead one), up to
Dask's ``distributed.scheduler.allowed-failures`` (3) deaths, after which the task is a
``failed`` row naming the error.  For every finished task, its certificates are written
atomically under ``DIR/certs/`` first, then its row is appended to the journal
(:mod:`lmisafe.studies.results`): a row in the journal always has its files.
"""

from __future__ import annotations

import logging
import os
import time
import warnings
from collections import Counter
from collections.abc import Callable, Iterator
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lmisafe.errors import InputError
from lmisafe.status import Status
from lmisafe.studies.results import (
    Journal,
    check_directory,
    read_rows,
    write_documents,
    write_tables,
)
from lmisafe.studies.study import COLUMNS, Study, Task, TaskOutput, failed_row, run_task

__all__ = ["COUNTED", "StudyRun", "run_study"]

#: How long to try to reach ``--scheduler`` before calling it bad input.
CONNECT_TIMEOUT = "10s"

#: The statuses the progress counts.
COUNTED = (Status.FEASIBLE, Status.INFEASIBLE, Status.UNDECIDED, Status.FAILED)


@dataclass
class StudyRun:
    """The outcome of :func:`run_study`."""

    study: Study
    directory: Path
    rows: list[dict[str, Any]]
    computed: int
    reused: int
    wall_s: float
    workers: int
    tables: tuple[Path, Path] | None = None
    counts: Counter[str] = field(default_factory=Counter)

    @property
    def return_code(self) -> int:
        """3 if some task failed (after retries), else 0 (whatever the verdicts)."""
        return Status.FAILED.exit_code if self.counts[Status.FAILED] else 0


def _serial(tasks: list[Task], fn: Callable[[Task], TaskOutput]) -> Iterator[TaskOutput]:
    for t in tasks:
        yield fn(t)


@contextmanager
def _children_ignore_sigint() -> Iterator[None]:
    """SIGINT ignored while the local workers are started, so that they inherit it ignored
    (a Python started with SIGINT ignored keeps it so): Ctrl-C at the terminal, which
    reaches the whole process group, interrupts the driver alone, which closes the cluster,
    instead of printing every worker's KeyboardInterrupt traceback (issue 31)."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)


@contextmanager
def _client(scheduler: str | None, workers: int | None) -> Iterator[Any]:
    """A Dask client: of a new LocalCluster (``workers`` processes, default one per core) or
    of the cluster at ``scheduler`` (InputError if it cannot be reached); closed on exit."""
    from distributed import Client, LocalCluster

    cluster = None
    if scheduler is None:
        n = workers or os.cpu_count() or 1
        with warnings.catch_warnings(), _children_ignore_sigint():
            # another cluster's HTTP port: Dask takes a free one
            warnings.filterwarnings("ignore", message=".*already in use")
            cluster = LocalCluster(
                n_workers=n,
                threads_per_worker=1,
                processes=True,
                dashboard_address=None,
                silence_logs=logging.ERROR,
            )
        client = Client(cluster)
    else:
        try:
            client = Client(scheduler, timeout=CONNECT_TIMEOUT)
        except (OSError, ValueError) as e:  # unreachable, or not an address
            raise InputError(
                "",
                source=scheduler,
                field="--scheduler",
                expected="the address of a running Dask scheduler (tcp://HOST:PORT)",
                found=str(e),
            ) from None
    try:
        yield client
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _dask(client: Any, tasks: list[Task], fn: Callable[[Task], TaskOutput]) -> Iterator[TaskOutput]:
    """Submit every task, yield outputs as they finish (a lost task becomes a failed row)."""
    from distributed import as_completed

    by_key = {f"study-{t.key}": t for t in tasks}
    futures = [client.submit(fn, t, key=k, pure=False, retries=1) for k, t in by_key.items()]
    for fut in as_completed(futures):
        try:
            out = fut.result()
        except Exception as e:  # KilledWorker after too many deaths, a lost pickle...
            out = TaskOutput(failed_row(by_key[fut.key], f"{type(e).__name__}: {e}"))
        fut.release()
        yield out


def run_study(
    study: Study,
    directory: str | os.PathLike[str],
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    resume: bool = False,
    on_row: Callable[[dict[str, Any], Counter[str]], None] | None = None,
    task_fn: Callable[[Task], TaskOutput] = run_task,
) -> StudyRun:
    """Run the study's tasks not already in ``directory`` (``resume``) and write the results.

    ``on_row(row, counts)`` is called for every row, reused ones first.  ``task_fn`` is the
    function a worker runs per task (default :func:`run_task`; tests wrap it).  The tables
    are written at the end, also when interrupted (then with the rows finished so far).
    """
    d = Path(directory)
    prior = read_rows(d)
    if not resume and prior:  # refused before a cluster is started for nothing
        check_directory(d, resume)
    pending = any(prior.get(t.key, {}).get("status") in (None, Status.FAILED) for t in study.tasks)
    serial = (workers == 0 and scheduler is None) or not pending  # nothing to do: no cluster
    with ExitStack() as stack:  # the cluster first: an unreachable one leaves no DIR behind
        client = None if serial else stack.enter_context(_client(scheduler, workers))
        n_workers = 0 if client is None else len(client.scheduler_info().get("workers", {}))
        kept = check_directory(d, resume)
        wanted = {t.key for t in study.tasks}
        done = {k: r for k, r in kept.items() if k in wanted}
        todo = [t for t in study.tasks if t.key not in done]
        counts: Counter[str] = Counter()
        for t in study.tasks:
            if t.key in done:
                counts[done[t.key]["status"]] += 1
                if on_row is not None:
                    on_row(done[t.key], counts)
        t0 = time.perf_counter()
        journal = Journal(d, kept).open()
        rows = dict(done)
        computed = 0
        try:
            outputs = _serial(todo, task_fn) if client is None else _dask(client, todo, task_fn)
            for out in outputs:
                write_documents(d, out.documents)
                journal.append(out.row)
                rows[out.row["key"]] = out.row
                computed += 1
                counts[out.row["status"]] += 1
                if on_row is not None:
                    on_row(out.row, counts)
        finally:
            journal.close()
            ordered = [rows[t.key] for t in study.tasks if t.key in rows]
            first = [*COLUMNS[:4], *study.fields, *COLUMNS[4:]]
            tables = write_tables(d, ordered, first) if ordered else None
    return StudyRun(
        study,
        d,
        ordered,
        computed,
        len(done),
        time.perf_counter() - t0,
        n_workers,
        tables,
        counts,
    )
