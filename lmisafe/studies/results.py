"""A study's results directory: the journal of finished rows, the tables, the certificates.

``DIR/rows.jsonl`` is the journal: one JSON row per finished task, appended (flushed and
fsynced) by the driver as each task finishes, *after* the task's certificates were written
atomically under ``DIR/certs/``.  It is what ``--resume`` reads: a task whose key has a row
there (other than ``failed``) is not recomputed.  A line torn by a kill is dropped when the
journal is read (its task is simply run again), and :meth:`Journal.open` rewrites the journal
without it (atomically) before appending, so nothing is lost or duplicated.

``DIR/results.parquet`` (pyarrow) and ``DIR/results.csv`` are written at the end of a run
(also an interrupted one), one row per task of the study, in task order.
"""

from __future__ import annotations

import csv
import io
import json
import os
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import IO, Any

from lmisafe.checking.certificate import atomic_write, atomic_write_text, certificate_to_json
from lmisafe.errors import InputError
from lmisafe.status import Status

__all__ = ["JOURNAL", "Journal", "read_rows", "write_documents", "write_tables"]

JOURNAL = "rows.jsonl"


def read_rows(directory: str | os.PathLike[str]) -> dict[str, dict[str, Any]]:
    """The journal's rows by key (the last row of a key wins; a torn or unreadable line is
    dropped: its task runs again)."""
    path = Path(directory) / JOURNAL
    rows: dict[str, dict[str, Any]] = {}
    if not path.exists():
        return rows
    with path.open("r", encoding="utf-8", errors="replace") as fh:
        for line in fh:
            try:
                row = json.loads(line)
            except ValueError:
                continue
            if isinstance(row, dict) and isinstance(row.get("key"), str):
                rows[row["key"]] = row
    return rows


class Journal:
    """Append-only writer of ``DIR/rows.jsonl`` (module docstring)."""

    def __init__(self, directory: str | os.PathLike[str], rows: Mapping[str, Any]) -> None:
        self.path = Path(directory) / JOURNAL
        self._fh: IO[str] | None = None
        self._keep = list(rows.values())

    def open(self) -> Journal:
        """Rewrite the journal with the kept rows (dropping torn lines), then append."""
        atomic_write_text(self.path, "".join(_line(r) for r in self._keep))
        self._fh = self.path.open("a", encoding="utf-8")
        return self

    def append(self, row: Mapping[str, Any]) -> None:
        assert self._fh is not None, "Journal.open() first"
        self._fh.write(_line(row))
        self._fh.flush()
        os.fsync(self._fh.fileno())

    def close(self) -> None:
        if self._fh is not None:
            self._fh.close()
            self._fh = None


def _line(row: Mapping[str, Any]) -> str:
    return json.dumps(row, default=str, allow_nan=True) + "\n"


def write_documents(directory: str | os.PathLike[str], documents: Mapping[str, Any]) -> None:
    """Write each certificate (relative name -> document) atomically under ``directory``."""
    for name, doc in documents.items():
        target = Path(directory) / name
        target.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(target, certificate_to_json(doc))


def _columns(rows: Iterable[Mapping[str, Any]], first: Sequence[str]) -> list[str]:
    cols = list(first)
    for r in rows:
        cols += [k for k in r if k not in cols]
    return cols


def write_tables(
    directory: str | os.PathLike[str], rows: Sequence[Mapping[str, Any]], first: Sequence[str]
) -> tuple[Path, Path]:
    """``results.parquet`` and ``results.csv`` (atomically), columns ``first`` then any
    others (the grid's fields) in order of appearance."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    cols = _columns(rows, first)
    table = pa.table({c: _column([r.get(c) for r in rows]) for c in cols})
    pq_path = Path(directory) / "results.parquet"
    csv_path = Path(directory) / "results.csv"
    atomic_write(pq_path, lambda fh: pq.write_table(table, fh))
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for r in rows:
        w.writerow(["" if r.get(c) is None else r.get(c) for c in cols])
    atomic_write_text(csv_path, buf.getvalue())
    return pq_path, csv_path


def _column(values: list[Any]) -> Any:
    """A pyarrow array: numbers stay numbers, mixed columns become strings."""
    import pyarrow as pa

    try:
        return pa.array(values)
    except (pa.ArrowInvalid, pa.ArrowTypeError):
        return pa.array([None if v is None else str(v) for v in values], type=pa.string())


def check_directory(directory: str | os.PathLike[str], resume: bool) -> dict[str, Any]:
    """Create ``DIR`` (and ``DIR/certs``) and return the rows to keep: with ``resume`` the
    journal's rows except ``failed`` ones; without it a ``DIR`` holding results is refused
    (exit 2), never silently mixed."""
    d = Path(directory)
    try:
        (d / "certs").mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise InputError(
            "", source=str(d), field="--out", expected="a directory", found=str(e.strerror)
        ) from None
    rows = read_rows(d)
    if rows and not resume:
        raise InputError(
            "",
            source=str(d),
            field="--out",
            expected="a new or empty results directory (or --resume)",
            found=f"{len(rows)} results of an earlier run",
        )
    return {k: r for k, r in rows.items() if r.get("status") != Status.FAILED}
