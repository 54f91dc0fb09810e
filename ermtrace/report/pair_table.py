"""pairs.parquet: every pair ERM evaluated, one row each, beside report.json.

An analysis hands each ERM slice's record to a :class:`PairSpool` as soon as the slice
is done; the spool appends the slice's pairs as one Arrow record batch to a temporary
Arrow IPC file and the record itself can go, so memory holds one slice's pairs at a
time, not pairs x slices. Writing the report folder copies the batches into
pairs.parquet in the report's slice order (row groups of at most :data:`ROW_GROUP`
rows), one batch at a time from the spool. :class:`PairFile` is a
pairs.parquet already written (a report folder read back). Both give the table as a
pandas DataFrame (``Analysis.pairs``).

Columns (:data:`PAIR_COLUMNS`, docs/report-schema.md): the slice (``strategy``,
``actions``), ``evaluation`` (1, 2, ... in the order ERM evaluated the slice's pairs),
the two current ids and their examples, ER, both p-values, the nine mean errors
``e_X_Y`` (model built on X, tested on Y), ``passed``, ``failed`` (the criterion),
``decision`` (``ermtrace/report/merge_summary.py``) and ``merge`` (the merge's order
for a merged pair). Non-finite numbers are null, as in report.json.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
import weakref
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Protocol

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from ermtrace.engine.erm import MergeRecord
from ermtrace.engine.pairs import KEYS, finite
from ermtrace.report.merge_summary import decisions

PAIRS_FILE = "pairs.parquet"
ROW_GROUP = 1 << 16
"""Most rows per row group of pairs.parquet (slices are gathered up to it)."""

ERROR_COLUMNS = tuple(f"e_{a}_{b}" for a, b in KEYS)
"""``e_i_i``, ``e_i_j``, ..., ``e_M_M``: the nine mean errors, in ``KEYS`` order."""

SCHEMA = pa.schema(
    [
        ("strategy", pa.string()),
        ("actions", pa.int64()),
        ("evaluation", pa.int64()),
        ("object_i", pa.string()),
        ("object_j", pa.string()),
        ("size_i", pa.int64()),
        ("size_j", pa.int64()),
        ("er", pa.float64()),
        ("p_i", pa.float64()),
        ("p_j", pa.float64()),
        *((name, pa.float64()) for name in ERROR_COLUMNS),
        ("passed", pa.bool_()),
        ("failed", pa.string()),
        ("decision", pa.string()),
        ("merge", pa.int64()),
    ]
)
PAIR_COLUMNS = tuple(SCHEMA.names)
"""Columns of pairs.parquet and of ``Analysis.pairs``, in order."""


def record_batch(strategy: str, actions: int, record: MergeRecord) -> pa.RecordBatch:
    """One slice's evaluated pairs as rows of :data:`SCHEMA`, in evaluation order."""
    evaluations = record.evaluations
    decided, orders = decisions(record)
    rows = len(evaluations)
    columns: dict[str, list[object]] = {
        "strategy": [strategy] * rows,
        "actions": [int(actions)] * rows,
        "evaluation": list(range(1, rows + 1)),
        "object_i": [e.i for e in evaluations],
        "object_j": [e.j for e in evaluations],
        "size_i": [int(e.n_i) for e in evaluations],
        "size_j": [int(e.n_j) for e in evaluations],
        "er": [finite(e.er) for e in evaluations],
        "p_i": [finite(e.p_i) for e in evaluations],
        "p_j": [finite(e.p_j) for e in evaluations],
    }
    for key, name in zip(KEYS, ERROR_COLUMNS, strict=True):
        columns[name] = [finite(e.errors[key]) if key in e.errors else None for e in evaluations]
    columns["passed"] = [bool(e.passed) for e in evaluations]
    columns["failed"] = [e.failed for e in evaluations]
    columns["decision"] = list(decided)
    columns["merge"] = list(orders)
    return pa.RecordBatch.from_pydict(columns, schema=SCHEMA)


def empty_frame() -> pd.DataFrame:
    """The pairs table with no rows (its columns and types)."""
    return _frame(SCHEMA.empty_table())


def _frame(table: pa.Table) -> pd.DataFrame:
    """A pairs table as pandas data: nullable integers for ``merge``, the rest as stored."""
    frame = table.to_pandas()
    return frame.astype({"merge": "Int64"})


class Pairs(Protocol):
    """Where an analysis's evaluated pairs are: a spool or a written pairs.parquet."""

    @property
    def rows(self) -> int: ...

    def frame(self, order: Sequence[tuple[str, int]] | None = None) -> pd.DataFrame: ...

    def write(self, path: Path, order: Sequence[tuple[str, int]]) -> None: ...


class PairSpool:
    """The evaluated pairs of an analysis in progress, on disk (see module doc).

    :meth:`add` one slice at a time (any order), :meth:`close` when the analysis is
    done; then :meth:`frame` and :meth:`write` read them in the report's slice order.
    The temporary file goes when the spool does."""

    def __init__(self) -> None:
        fd, name = tempfile.mkstemp(prefix="ermtrace-pairs-", suffix=".arrow")
        os.close(fd)
        self.path = Path(name)
        self._finalizer = weakref.finalize(self, _unlink, self.path)
        self._writer: pa.ipc.RecordBatchFileWriter | None = pa.ipc.new_file(str(self.path), SCHEMA)
        self._batches: dict[tuple[str, int], int] = {}
        self._rows = 0

    @property
    def rows(self) -> int:
        return self._rows

    def add(self, strategy: str, actions: int, record: MergeRecord) -> None:
        """Append one slice's pairs (each slice once)."""
        if self._writer is None:
            raise ValueError("the pair spool is closed")
        key = (strategy, int(actions))
        if key in self._batches:
            raise ValueError(f"slice {key} is already in the pair spool")
        batch = record_batch(strategy, actions, record)
        self._batches[key] = len(self._batches)
        self._writer.write_batch(batch)
        self._rows += batch.num_rows

    def close(self) -> PairSpool:
        if self._writer is not None:
            self._writer.close()
            self._writer = None
        return self

    def _ordered(self, order: Sequence[tuple[str, int]]) -> Iterator[pa.RecordBatch]:
        self.close()
        # a plain file, not a memory map: each batch read owns its buffers
        with pa.OSFile(str(self.path)) as source:
            reader = pa.ipc.open_file(source)
            for key in order:
                k = self._batches.get((key[0], int(key[1])))
                if k is not None:
                    yield reader.get_batch(k)

    def order(self) -> list[tuple[str, int]]:
        """The slices in the order they were added."""
        return list(self._batches)

    def frame(self, order: Sequence[tuple[str, int]] | None = None) -> pd.DataFrame:
        """Every pair as a DataFrame, slices in ``order`` (default: as added)."""
        batches = list(self._ordered(self.order() if order is None else order))
        table = pa.Table.from_batches(batches, schema=SCHEMA)
        return _frame(table.combine_chunks())

    def write(self, path: Path, order: Sequence[tuple[str, int]]) -> None:
        """pairs.parquet at ``path``, slices in ``order`` (those without pairs skipped)."""
        with pq.ParquetWriter(str(path), SCHEMA, compression="zstd") as writer:
            pending: list[pa.RecordBatch] = []
            size = 0
            for batch in self._ordered(order):
                pending.append(batch)
                size += batch.num_rows
                if size >= ROW_GROUP:
                    writer.write_table(pa.Table.from_batches(pending, schema=SCHEMA))
                    pending, size = [], 0
            if pending:
                writer.write_table(pa.Table.from_batches(pending, schema=SCHEMA))


def _unlink(path: Path) -> None:
    with contextlib.suppress(OSError):
        path.unlink()


class PairFile:
    """A pairs.parquet that is already written (a report folder read back)."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self._rows = int(pq.ParquetFile(str(self.path)).metadata.num_rows)

    @property
    def rows(self) -> int:
        return self._rows

    def frame(self, order: Sequence[tuple[str, int]] | None = None) -> pd.DataFrame:
        """The file's rows (``order`` is the file's own: report order)."""
        return _frame(pq.read_table(str(self.path), schema=SCHEMA))

    def write(self, path: Path, order: Sequence[tuple[str, int]]) -> None:
        """A copy of the file (its slices are already in report order)."""
        shutil.copyfile(self.path, path)


__all__ = [
    "ERROR_COLUMNS",
    "PAIRS_FILE",
    "PAIR_COLUMNS",
    "ROW_GROUP",
    "SCHEMA",
    "PairFile",
    "PairSpool",
    "Pairs",
    "empty_frame",
    "record_batch",
]
