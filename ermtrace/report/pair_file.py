"""pairs.parquet's form on disk: which columns are stored, how, and how the rest return.

Most of the file is doubles, and most doubles are incompressible: an error mean or a
p-value has a random 52-bit mantissa. So the file spends its bytes only on the numbers
that carry information. In the **full** form (the default) what is read back is the
table written, bit for bit (``Analysis.pairs`` is the same as before the analysis was
written):

- **Derived columns** (:data:`DERIVED`): ``e_i_M``, ``e_j_M`` and ``e_M_M`` are, up to
  rounding, weighted means of two other errors (``e(i,M)`` is ``LOO(i) ++ e(i,j)``, so
  its mean is that of ``e_i_i`` and ``e_i_j`` weighted by the sizes), and ``er`` is ER's
  formula of ``e_i_i``, ``e_j_j`` and ``e_M_M`` (``ermtrace/engine/pairs.py``
  ``estimate_from_vectors``). Instead of these four doubles the file stores each one's
  difference from its formula (:func:`formula`) in units in the last place
  (``<name>_ulp``, int64: the difference of the two IEEE 754 bit patterns read as
  unsigned 64-bit integers, wrapping, so any value, however far from its formula,
  comes back exactly). The engine's means are numpy's pairwise sums, which round
  differently from the formula by a few ulps (0 for about two thirds of the pairs,
  within +-6 measured), and ER is the formula itself (0 always): a handful of distinct
  integers per column, a few bits a row.
- **Encodings**: the doubles that remain are written byte stream split (their
  exponent bytes compress, their mantissa bytes cannot), ``e_i_i``/``e_j_j`` (one
  value per object and slice), the strings, sizes and flags as dictionaries,
  ``evaluation`` (1, 2, ... per slice) delta-encoded; zstd throughout.

The **compact** form (``--pair-table compact``) stores the eight other doubles as
float32 (about 7 significant digits; a p-value below float32's 1.4e-45 becomes 0) and
leaves the derived columns out: they are recomputed from the rounded numbers by their
formulas, so they agree with the engine's to float32's precision. The decisions, the
merges and every other column are exact. About half the full form's bytes.

:func:`stored` turns the table of ``PAIR_COLUMNS`` into the file's (:func:`file_schema`),
:func:`restored` turns a file's back (a file written before these forms, with every
column, is returned as it is), :func:`writer` opens a file with these encodings. The
file's key-value metadata ``ermtrace.derived`` says the formulas in words, for a reader
without ermtrace (docs/report-schema.md "pairs.parquet").
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from ermtrace.report.schema import PAIR_TABLE_FORMS

FORMS = PAIR_TABLE_FORMS
"""The forms pairs.parquet is written in (``AnalysisConfig.pair_table``)."""
FULL, COMPACT = FORMS

DERIVED = ("e_i_M", "e_j_M", "e_M_M", "er")
"""The columns pairs.parquet does not store: each is :func:`formula` (plus its
``<name>_ulp`` correction in the full form), recomputed in this order (``er`` uses
``e_M_M``)."""

ULP_SUFFIX = "_ulp"
SPLIT = ("p_i", "p_j", "e_i_j", "e_j_i", "e_M_i", "e_M_j")
"""The stored doubles with (nearly) one value per row: byte stream split."""
ROUNDED = ("p_i", "p_j", "e_i_i", "e_i_j", "e_j_i", "e_j_j", "e_M_i", "e_M_j")
"""The doubles the compact form stores, as float32."""
DELTA = ("evaluation",)
"""Stored delta-encoded (consecutive integers within a slice)."""

DERIVATION = {
    "e_i_M": "(size_i * e_i_i + size_j * e_i_j) / (size_i + size_j)",
    "e_j_M": "(size_i * e_j_i + size_j * e_j_j) / (size_i + size_j)",
    "e_M_M": "(size_i * e_M_i + size_j * e_M_j) / (size_i + size_j)",
    "er": "(size_i * e_i_i + size_j * e_j_j) / (size_i + size_j) - e_M_M",
}
"""Each derived column's formula, in float64 with the sizes as doubles."""

METADATA_KEY = b"ermtrace.derived"
_FORMULAS = "; ".join(f"{name} = {expr}" for name, expr in DERIVATION.items())
METADATA = {
    FULL: (
        f"Columns not stored, recomputed in float64 in this order: {_FORMULAS}; then each "
        f"is corrected by its column <name>{ULP_SUFFIX} (int64): the value's IEEE 754 bits "
        "are the formula's bits plus it, as unsigned 64-bit integers modulo 2^64; null "
        "where the value is null. See docs/report-schema.md of ermtrace."
    ),
    COMPACT: (
        "Compact form: p_i, p_j and the stored error columns are float32 (rounded). "
        f"Columns not stored, recomputed in float64 in this order: {_FORMULAS}. "
        "See docs/report-schema.md of ermtrace."
    ),
}
"""What the file's ``ermtrace.derived`` metadata says, per form."""


def ulp_name(name: str) -> str:
    return name + ULP_SUFFIX


def check_form(form: str) -> str:
    if form not in FORMS:
        raise ValueError(f"pairs.parquet has no form {form!r}; forms: {', '.join(FORMS)}")
    return form


def file_schema(schema: pa.Schema, form: str = FULL) -> pa.Schema:
    """``schema`` (``PAIR_COLUMNS``) as the file stores it: in the full form each derived
    column replaced, in place, by its int64 correction; in the compact form the derived
    columns left out and :data:`ROUNDED` float32."""
    if check_form(form) == FULL:
        fields = [
            pa.field(ulp_name(f.name), pa.int64()) if f.name in DERIVED else f for f in schema
        ]
    else:
        fields = [
            pa.field(f.name, pa.float32()) if f.name in ROUNDED else f
            for f in schema
            if f.name not in DERIVED
        ]
    return pa.schema(fields, metadata={METADATA_KEY: METADATA[form].encode()})


def _doubles(column: pa.Array | pa.ChunkedArray) -> np.ndarray:
    """A float column as float64 numpy, null as NaN."""
    return np.asarray(pc.fill_null(column, np.nan).to_numpy(), dtype=np.float64)


def _ints(column: pa.Array | pa.ChunkedArray) -> np.ndarray:
    return np.asarray(pc.fill_null(column, 0).to_numpy(), dtype=np.int64)


def _nulls(column: pa.Array | pa.ChunkedArray) -> np.ndarray:
    return np.asarray(pc.is_null(column).to_numpy(zero_copy_only=False), dtype=bool)


def _weighted(size_i: np.ndarray, size_j: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return (size_i * a + size_j * b) / (size_i + size_j)


def formula(name: str, columns: Mapping[str, np.ndarray]) -> np.ndarray:
    """:data:`DERIVATION` of ``name`` from float64 ``columns`` (the sizes as doubles,
    ``e_M_M`` already restored for ``er``)."""
    si, sj = columns["size_i"], columns["size_j"]
    if name == "er":
        return _weighted(si, sj, columns["e_i_i"], columns["e_j_j"]) - columns["e_M_M"]
    a, b = {
        "e_i_M": ("e_i_i", "e_i_j"),
        "e_j_M": ("e_j_i", "e_j_j"),
        "e_M_M": ("e_M_i", "e_M_j"),
    }[name]
    return _weighted(si, sj, columns[a], columns[b])


def _inputs(table: pa.Table) -> dict[str, np.ndarray]:
    """The formulas' inputs as float64 (null as NaN)."""
    columns = {n: _doubles(table.column(n)) for n in ROUNDED if n.startswith("e_")}
    for n in ("size_i", "size_j"):
        columns[n] = np.asarray(table.column(n).to_numpy(), dtype=np.float64)
    return columns


def stored(table: pa.Table, form: str = FULL) -> pa.Table:
    """The rows of ``table`` (``PAIR_COLUMNS``) as pairs.parquet stores them in ``form``."""
    if check_form(form) == COMPACT:
        return table.drop_columns(list(DERIVED)).cast(file_schema(table.schema, COMPACT))
    columns = _inputs(table)
    columns["e_M_M"] = _doubles(table.column("e_M_M"))
    out = table
    for name in DERIVED:
        value = table.column(name)
        bits = _doubles(value).view(np.uint64) - formula(name, columns).view(np.uint64)
        correction = pa.array(bits.view(np.int64), pa.int64(), mask=_nulls(value))
        out = out.set_column(out.schema.get_field_index(name), ulp_name(name), correction)
    return out.replace_schema_metadata(file_schema(table.schema, FULL).metadata)


def restored(table: pa.Table, schema: pa.Schema) -> pa.Table:
    """A pairs.parquet's table as ``schema`` (``PAIR_COLUMNS``). Full form: each derived
    column recomputed from its formula and correction, bit for bit what :func:`stored`
    was given; compact form: from its formula of the rounded numbers, widened to
    float64. A file that stores every column (written before these forms) is only cast."""
    names = table.column_names
    if all(name in names for name in DERIVED):
        return table.select(schema.names).cast(schema)
    compact = not any(ulp_name(name) in names for name in DERIVED)
    if compact:
        table = table.cast(pa.schema([_widened(f) for f in table.schema]))
    columns = _inputs(table)
    out = table
    for name in DERIVED:
        if compact:
            value = formula(name, columns)
            nulls = np.isnan(value)
        else:
            correction = table.column(ulp_name(name))
            bits = formula(name, columns).view(np.uint64) + _ints(correction).view(np.uint64)
            value, nulls = bits.view(np.float64), _nulls(correction)
        columns[name] = np.where(nulls, np.nan, value)
        out = out.append_column(name, pa.array(value, pa.float64(), mask=nulls))
    return out.select(schema.names).cast(schema).replace_schema_metadata(schema.metadata)


def _widened(f: pa.Field) -> pa.Field:
    return pa.field(f.name, pa.float64()) if f.type == pa.float32() else f


def writer(path: Path, schema: pa.Schema, form: str = FULL) -> pq.ParquetWriter:
    """A pairs.parquet writer for :func:`stored` tables of ``schema`` (``PAIR_COLUMNS``)
    in ``form``, with the encodings of the module doc."""
    on_disk = file_schema(schema, form)
    plain = {*SPLIT, *DELTA}
    return pq.ParquetWriter(
        str(path),
        on_disk,
        compression="zstd",
        use_dictionary=[n for n in on_disk.names if n not in plain],
        column_encoding={
            **dict.fromkeys(SPLIT, "BYTE_STREAM_SPLIT"),
            **dict.fromkeys(DELTA, "DELTA_BINARY_PACKED"),
        },
    )


__all__ = [
    "COMPACT",
    "DERIVATION",
    "DERIVED",
    "FORMS",
    "FULL",
    "METADATA_KEY",
    "check_form",
    "file_schema",
    "formula",
    "restored",
    "stored",
    "ulp_name",
    "writer",
]
