"""pairs.parquet: every pair ERM evaluated, one row each, beside report.json.

An analysis streams each ERM slice's pairs into a :class:`PairSpool` as ERM evaluates
them (:meth:`PairSpool.slice`, a :class:`SpooledSlice` given to ``erm.merge(sink=...)``):
the spool appends them as Arrow record batches of :data:`ROW_GROUP` rows to a
temporary Arrow IPC file, so memory holds one batch of pairs, not a slice's (nor
pairs x slices). A pair that passed is written ``outranked``; the merged ones, known
when the slice's search is done, are marked then and decided ``merged`` as the
batches are read back. A full record can be added too (:meth:`PairSpool.add`: a
version-1 report read back). Writing the report folder copies the batches into
pairs.parquet in the report's slice order (row groups of at most :data:`ROW_GROUP`
rows), one batch at a time from the spool, in the stored form of
``ermtrace/report/pair_file.py`` (derived columns as corrections, or the compact
form). :class:`PairFile` is a pairs.parquet already written (a report folder read
back). Both give the table as a pandas DataFrame (``Analysis.pairs``), the same frame
bit for bit in the full form.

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

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from ermtrace.engine.erm import MergeRecord
from ermtrace.engine.pairs import FAILED_NAMES, KEYS, PairBatch, PairEstimate
from ermtrace.report import pair_file
from ermtrace.report.merge_summary import MERGED, OUTRANKED, MergeSummary, SummarySink
from ermtrace.report.schema import TOP_REJECTED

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


CHUNK = 4096
"""Pairs a :class:`SpooledSlice` holds before converting them to Arrow (then a few
hundred bytes each until :data:`ROW_GROUP` rows are written)."""


def _rows(strategy: str, actions: int, first: int, batch: PairBatch) -> pa.RecordBatch:
    """Rows of :data:`SCHEMA` for consecutive evaluations (the first is evaluation
    ``first``), each pair that passed as ``outranked``: the merged ones are marked when
    the slice is done (:meth:`SpooledSlice.finish`). Built from the batch's arrays,
    without a Python object per pair and number."""
    rows = len(batch)
    nums = batch.numbers
    failed = _FAILED[nums.failed]

    def number(values: np.ndarray, name: str) -> pa.Array:
        return pa.array(values, SCHEMA.field(name).type, mask=~np.isfinite(values))

    columns: dict[str, object] = {
        "strategy": [strategy] * rows,
        "actions": np.full(rows, int(actions), dtype=np.int64),
        "evaluation": np.arange(first, first + rows, dtype=np.int64),
        "object_i": batch.i,
        "object_j": batch.j,
        "size_i": batch.n_i,
        "size_j": batch.n_j,
        "er": number(nums.er, "er"),
        "p_i": number(nums.p[:, 0], "p_i"),
        "p_j": number(nums.p[:, 1], "p_j"),
    }
    for k, name in enumerate(ERROR_COLUMNS):
        columns[name] = number(nums.errors[:, k], name)
    columns["passed"] = batch.passed
    columns["failed"] = pa.array(failed, pa.string())
    columns["decision"] = pa.array(_DECIDED[nums.failed], pa.string())
    columns["merge"] = pa.nulls(rows, pa.int64())
    return pa.RecordBatch.from_pydict(columns, schema=SCHEMA)


_FAILED = np.array([FAILED_NAMES[code] for code in range(len(FAILED_NAMES))], dtype=object)
"""``failed`` code -> the ``failed`` column's value (None: passed)."""
_DECIDED = np.array([OUTRANKED, *_FAILED[1:]], dtype=object)
"""``failed`` code -> the ``decision`` column's value before the merges are marked."""


class SpooledSlice(SummarySink):
    """One ERM slice's pairs going to a :class:`PairSpool` as ERM evaluates them
    (``erm.merge(sink=...)``) while its summary is gathered (:class:`SummarySink`):
    converted to Arrow a batch at a time (:meth:`add_batch`; pairs given one by one,
    :meth:`add`, :data:`CHUNK` at a time) and written in batches of :data:`ROW_GROUP`
    rows, so memory holds a batch, not the slice's pairs.
    :meth:`finish` writes the rest and marks the merged pairs in the spool."""

    def __init__(
        self, spool: PairSpool, strategy: str, actions: int, top_rejected: int = TOP_REJECTED
    ) -> None:
        super().__init__(top_rejected)
        self.spool, self.strategy, self.actions = spool, strategy, int(actions)
        self._batch_rows = ROW_GROUP
        self._waiting: list[PairEstimate] = []
        self._converted: list[pa.RecordBatch] = []
        self._converted_rows = 0
        self._batches = 0
        self._done = False

    def add(self, estimate: PairEstimate) -> None:
        if self._done:
            raise ValueError(f"slice {(self.strategy, self.actions)} is already spooled")
        super().add(estimate)
        self._waiting.append(estimate)
        if len(self._waiting) >= min(CHUNK, self._batch_rows):
            self._convert()

    def add_batch(self, batch: PairBatch) -> None:
        if self._done:
            raise ValueError(f"slice {(self.strategy, self.actions)} is already spooled")
        if self._waiting:
            self._convert()
        first = self.evaluated + 1
        super().add_batch(batch)
        self._append_rows(_rows(self.strategy, self.actions, first, batch))

    def _convert(self) -> None:
        first = self.evaluated - len(self._waiting) + 1
        batch = _rows(self.strategy, self.actions, first, PairBatch.of(self._waiting))
        self._waiting = []
        self._append_rows(batch)

    def _append_rows(self, batch: pa.RecordBatch) -> None:
        self._converted.append(batch)
        self._converted_rows += batch.num_rows
        while self._converted_rows >= self._batch_rows:
            self._write(self._batch_rows)

    def _write(self, rows: int) -> None:
        """The first ``rows`` converted rows as one batch of the spool."""
        table = pa.Table.from_batches(self._converted, schema=SCHEMA)
        head = table.slice(0, rows).combine_chunks()
        self._converted = table.slice(rows).to_batches()
        self._converted_rows -= rows
        self.spool._append((self.strategy, self.actions), _one_batch(head))
        self._batches += 1

    def finish(self, record: MergeRecord) -> MergeSummary:
        if not self._done:
            if self._waiting:
                self._convert()
            if self._converted_rows or not self._batches:  # a slice without pairs: one empty batch
                self._write(self._converted_rows)
            self._done = True
            summary = super().finish(record)
            marks: dict[int, dict[int, int]] = {}
            for m, k in zip(summary.merges, summary.merged_at, strict=True):
                batch, row = divmod(k - 1, self._batch_rows)
                marks.setdefault(batch, {})[row] = m.order
            self.spool._mark((self.strategy, self.actions), marks)
            return summary
        return super().finish(record)


def _one_batch(table: pa.Table) -> pa.RecordBatch:
    batches = table.to_batches()
    if not batches:
        return pa.RecordBatch.from_pylist([], schema=SCHEMA)
    if len(batches) > 1:
        raise AssertionError("a combined table is one batch")
    return batches[0]


def _marked(batch: pa.RecordBatch, merges: dict[int, int]) -> pa.RecordBatch:
    """``batch`` with these rows (row -> merge order) decided ``merged``."""
    decision = batch.column("decision").to_pylist()
    order = batch.column("merge").to_pylist()
    for row, merge in merges.items():
        decision[row], order[row] = MERGED, merge
    batch = batch.set_column(
        SCHEMA.get_field_index("decision"),
        SCHEMA.field("decision"),
        pa.array(decision, pa.string()),
    )
    return batch.set_column(
        SCHEMA.get_field_index("merge"), SCHEMA.field("merge"), pa.array(order, pa.int64())
    )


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

    :meth:`add` one slice's full record at a time (any order), or stream a slice's
    pairs into :meth:`slice` while ERM runs; :meth:`close` when the analysis is done;
    then :meth:`frame` and :meth:`write` read them in the report's slice order. The
    temporary file goes when the spool does."""

    def __init__(self, form: str = pair_file.FULL) -> None:
        self.form = pair_file.check_form(form)
        """How :meth:`write` stores the pairs (``ermtrace/report/pair_file.py``): exact or
        compact; the spool itself and :meth:`frame` are exact either way."""
        fd, name = tempfile.mkstemp(prefix="ermtrace-pairs-", suffix=".arrow")
        os.close(fd)
        self.path = Path(name)
        self._finalizer = weakref.finalize(self, _unlink, self.path)
        self._writer: pa.ipc.RecordBatchFileWriter | None = pa.ipc.new_file(str(self.path), SCHEMA)
        self._batches: dict[tuple[str, int], list[int]] = {}
        self._marks: dict[int, dict[int, int]] = {}  # batch -> {row: merge order}
        self._written = 0
        self._rows = 0

    @property
    def rows(self) -> int:
        return self._rows

    def add(self, strategy: str, actions: int, record: MergeRecord) -> None:
        """Append one slice's pairs from its full record (each slice once), in batches
        of at most :data:`ROW_GROUP` rows."""
        if record.sink is not None:
            raise ValueError("the record's pairs went to its sink, not into the record")
        spooled = self.slice(strategy, actions)
        for e in record.evaluations:
            spooled.add(e)
        spooled.finish(record)

    def slice(self, strategy: str, actions: int, top_rejected: int = TOP_REJECTED) -> SpooledSlice:
        """The sink of one slice's pairs (each slice once), for ``erm.merge(sink=...)``;
        its ``finish(record)`` gives the slice's summary (``top_rejected`` rejected pairs)."""
        if self._writer is None:
            raise ValueError("the pair spool is closed")
        key = (strategy, int(actions))
        if key in self._batches:
            raise ValueError(f"slice {key} is already in the pair spool")
        self._batches[key] = []
        return SpooledSlice(self, strategy, int(actions), top_rejected)

    def _append(self, key: tuple[str, int], batch: pa.RecordBatch) -> None:
        if self._writer is None:
            raise ValueError("the pair spool is closed")
        self._batches[key].append(self._written)
        self._writer.write_batch(batch)
        self._written += 1
        self._rows += batch.num_rows

    def _mark(self, key: tuple[str, int], marks: dict[int, dict[int, int]]) -> None:
        """Decide these rows ``merged`` (the slice's batch -> {row: merge order})."""
        for k, rows in marks.items():
            self._marks[self._batches[key][k]] = rows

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
                for k in self._batches.get((key[0], int(key[1])), []):
                    batch = reader.get_batch(k)
                    yield _marked(batch, self._marks[k]) if k in self._marks else batch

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
        with pair_file.writer(path, SCHEMA, self.form) as writer:
            pending: list[pa.RecordBatch] = []
            size = 0
            for batch in self._ordered(order):
                pending.append(batch)
                size += batch.num_rows
                if size >= ROW_GROUP:
                    _write_rows(writer, pending, self.form)
                    pending, size = [], 0
            if pending:
                _write_rows(writer, pending, self.form)


def _write_rows(writer: pq.ParquetWriter, batches: list[pa.RecordBatch], form: str) -> None:
    """Rows of :data:`SCHEMA` into pairs.parquet, as its ``form`` stores them
    (``ermtrace/report/pair_file.py``)."""
    table = pa.Table.from_batches(batches, schema=SCHEMA)
    writer.write_table(pair_file.stored(table, form), row_group_size=ROW_GROUP)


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
        return _frame(pair_file.restored(pq.read_table(str(self.path)), SCHEMA))

    def write(self, path: Path, order: Sequence[tuple[str, int]]) -> None:
        """A copy of the file (its slices are already in report order)."""
        shutil.copyfile(self.path, path)


__all__ = [
    "CHUNK",
    "ERROR_COLUMNS",
    "PAIRS_FILE",
    "PAIR_COLUMNS",
    "ROW_GROUP",
    "SCHEMA",
    "PairFile",
    "PairSpool",
    "Pairs",
    "SpooledSlice",
    "empty_frame",
]
