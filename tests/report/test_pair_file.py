"""pairs.parquet's stored form (ermtrace/report/pair_file.py): what is read back is the
table written, bit for bit, whatever its doubles, in the encodings the file promises."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from ermtrace.report import pair_file
from ermtrace.report.pair_table import ERROR_COLUMNS, SCHEMA, PairFile

DOUBLES = ("er", "p_i", "p_j", *ERROR_COLUMNS)


def awkward_table(rows: int = 3000, seed: int = 0) -> pa.Table:
    """Rows of ``SCHEMA`` whose doubles are anything: the engine's kind (means in
    [0, 1], ER by its formula) and also negative, signed zeros, subnormal, huge, far
    from every formula, and whole rows of nulls (criterion 1, older folders)."""
    rng = np.random.default_rng(seed)
    size_i = rng.integers(1, 400, rows)
    size_j = rng.integers(1, 400, rows)
    values = {name: rng.uniform(0.0, 1.0, rows) for name in DOUBLES}
    si, sj = size_i.astype(float), size_j.astype(float)
    values["er"] = (si * values["e_i_i"] + sj * values["e_j_j"]) / (si + sj) - values["e_M_M"]
    specials = np.array([0.0, -0.0, 5e-324, -1e-17, 1e300, -3.5, 1.0, 2.0**-1022, 0.1])
    for name in DOUBLES:
        hit = rng.random(rows) < 0.2
        values[name][hit] = rng.choice(specials, hit.sum())
    null = rng.random(rows) < 0.1
    columns: dict[str, pa.Array] = {
        "strategy": pa.array(["ERM"] * rows),
        "actions": pa.array(np.repeat([5, 10, 15], -(-rows // 3))[:rows]),
        "evaluation": pa.array(np.arange(1, rows + 1)),
        "object_i": pa.array([f"box{k % 17}" for k in range(rows)]),
        "object_j": pa.array([f"M(robot{k % 5},box{k % 3})" for k in range(rows)]),
        "size_i": pa.array(size_i),
        "size_j": pa.array(size_j),
    }
    for name in DOUBLES:
        columns[name] = pa.array(values[name], pa.float64(), mask=null)
    columns["passed"] = pa.array(rng.random(rows) < 0.5)
    columns["failed"] = pa.array(np.where(null, "min_examples", None).tolist(), pa.string())
    columns["decision"] = pa.array(np.where(null, "min_examples", "er").tolist())
    columns["merge"] = pa.array([None] * rows, pa.int64())
    return pa.table(columns, schema=SCHEMA)


def bits(table: pa.Table, name: str) -> np.ndarray:
    column = table.column(name)
    return np.where(column.is_null().to_numpy(), 0, _filled(column).view(np.uint64))


def _filled(column: pa.ChunkedArray) -> np.ndarray:
    return np.asarray(column.fill_null(0.0).to_numpy(), dtype=np.float64)


def test_any_doubles_come_back_bit_for_bit(tmp_path: Path) -> None:
    table = awkward_table()
    with pair_file.writer(tmp_path / "p.parquet", SCHEMA) as writer:
        for lo in range(0, table.num_rows, 1000):  # row group by row group, as the spool writes
            writer.write_table(pair_file.stored(table.slice(lo, 1000)))
    back = pair_file.restored(pq.read_table(tmp_path / "p.parquet"), SCHEMA)
    assert back.schema.equals(SCHEMA)
    for name in SCHEMA.names:
        assert back.column(name).is_null().equals(table.column(name).is_null()), name
        if name in DOUBLES:
            assert np.array_equal(bits(back, name), bits(table, name)), name
        else:
            assert back.column(name).equals(table.column(name)), name
    frame = PairFile(tmp_path / "p.parquet").frame()
    assert list(frame.columns) == SCHEMA.names and len(frame) == table.num_rows


def test_the_file_stores_the_corrections_in_the_promised_encodings(tmp_path: Path) -> None:
    """No derived column is stored (its int64 correction is, in its place), the doubles
    that remain are byte stream split, ``evaluation`` delta-encoded, and the file says
    how to recompute what it leaves out."""
    table = awkward_table()
    with pair_file.writer(tmp_path / "p.parquet", SCHEMA) as writer:
        writer.write_table(pair_file.stored(table))
    handle = pq.ParquetFile(tmp_path / "p.parquet")
    names = handle.schema_arrow.names
    assert names == [pair_file.ulp_name(n) if n in pair_file.DERIVED else n for n in SCHEMA.names]
    assert handle.schema_arrow.field("er_ulp").type == pa.int64()
    group = handle.metadata.row_group(0)
    encodings = {
        group.column(c).path_in_schema: group.column(c).encodings for c in range(len(names))
    }
    for name in pair_file.SPLIT:
        assert "BYTE_STREAM_SPLIT" in encodings[name], name
    assert "DELTA_BINARY_PACKED" in encodings["evaluation"]
    assert "e_M_M = (size_i * e_M_i + size_j * e_M_j) / (size_i + size_j)" in (
        handle.schema_arrow.metadata[pair_file.METADATA_KEY].decode()
    )


def test_an_engine_like_table_costs_the_bytes_of_its_independent_doubles(tmp_path: Path) -> None:
    """Means as the engine computes them (pairwise sums of error vectors) and ER by its
    formula: the four derived columns cost a few bits a row, so the file is about six
    doubles a row, not twelve."""
    rng = np.random.default_rng(1)
    rows = 20_000
    si, sj = rng.integers(5, 60, rows), rng.integers(5, 60, rows)
    means: dict[str, list[float]] = {name: [] for name in ERROR_COLUMNS}
    for a, b in zip(si, sj, strict=True):
        loo_i, loo_j, e_ij, e_ji, loo_m = (rng.random(n) for n in (a, b, b, a, a + b))
        for name, v in (
            ("e_i_i", loo_i),
            ("e_i_j", e_ij),
            ("e_i_M", np.concatenate([loo_i, e_ij])),
            ("e_j_i", e_ji),
            ("e_j_j", loo_j),
            ("e_j_M", np.concatenate([e_ji, loo_j])),
            ("e_M_i", loo_m[:a]),
            ("e_M_j", loo_m[a:]),
            ("e_M_M", loo_m),
        ):
            means[name].append(float(np.add.reduce(v) / len(v)))
    table = awkward_table(rows).drop_columns(list(DOUBLES))
    for name in ERROR_COLUMNS:
        table = table.append_column(name, pa.array(means[name]))
    fi, fj = si.astype(float), sj.astype(float)
    er = (fi * np.array(means["e_i_i"]) + fj * np.array(means["e_j_j"])) / (fi + fj)
    table = table.append_column("er", pa.array(er - np.array(means["e_M_M"])))
    for name in ("p_i", "p_j"):
        table = table.append_column(name, pa.array(rng.random(rows)))
    table = table.set_column(5, "size_i", pa.array(si)).set_column(6, "size_j", pa.array(sj))
    table = table.select(SCHEMA.names).cast(SCHEMA)
    with pair_file.writer(tmp_path / "p.parquet", SCHEMA) as writer:
        writer.write_table(pair_file.stored(table))
    meta = pq.ParquetFile(tmp_path / "p.parquet").metadata.row_group(0)
    spent = {
        meta.column(c).path_in_schema: meta.column(c).total_compressed_size
        for c in range(meta.num_columns)
    }
    for name in pair_file.DERIVED:
        assert spent[pair_file.ulp_name(name)] < rows / 2, name  # under 4 bits a row
    back = PairFile(tmp_path / "p.parquet").frame()
    for name in DOUBLES:
        assert np.array_equal(back[name].to_numpy().view(np.uint64), bits(table, name)), name


SAMPLE = Path(__file__).resolve().parents[2] / "sample_logs" / "4b4r-parquet.parquet"


def test_the_compact_form_rounds_the_numbers_and_keeps_every_decision(tmp_path: Path) -> None:
    """``pair_table="compact"``: float32 numbers, the derived columns recomputed from
    them, everything else exact; report.json says so; about half the bytes of the full
    form on the same pairs."""
    import pandas as pd

    import ermtrace
    from ermtrace.pipeline import Analysis
    from ermtrace.report import schema

    options = {"learner": "nbc", "strategies": ["ERM"], "slices": [15, 30]}
    full = ermtrace.analyze(SAMPLE, **options)
    compact = ermtrace.analyze(SAMPLE, pair_table="compact", **options)
    full_folder = full.write(tmp_path / "full")
    folder = compact.write(tmp_path / "compact")
    report = json.loads((folder / "report.json").read_text())
    assert report["parameters"]["pair_table"] == "compact"
    assert "pair_table" not in json.loads((full_folder / "report.json").read_text())["parameters"]
    schema.validate(report)
    exact, back = full.pairs, Analysis.read(folder).pairs
    pd.testing.assert_frame_equal(compact.pairs, exact, check_exact=True)  # in memory: exact
    assert list(back.columns) == list(exact.columns) and (back.dtypes == exact.dtypes).all()
    numbers = [*DOUBLES]
    others = [c for c in exact.columns if c not in numbers]
    pd.testing.assert_frame_equal(back[others], exact[others], check_exact=True)
    for name in ("p_i", "p_j", *pair_file.ROUNDED):
        want = exact[name].to_numpy().astype(np.float32).astype(np.float64)
        assert np.array_equal(back[name].to_numpy(), want), name
    for name in pair_file.DERIVED:  # from the rounded numbers: float32's precision
        assert np.allclose(back[name], exact[name], rtol=0, atol=1e-6), name
    assert not np.array_equal(back["e_M_M"].to_numpy(), exact["e_M_M"].to_numpy())
    stored = pq.ParquetFile(folder / "pairs.parquet").schema_arrow
    assert stored.field("e_M_i").type == pa.float32()
    assert not set(pair_file.DERIVED) & set(stored.names)
    small, large = (f / "pairs.parquet" for f in (folder, full_folder))
    assert small.stat().st_size < 0.75 * large.stat().st_size


def test_a_form_that_does_not_exist_is_refused() -> None:
    import pytest

    from ermtrace.config import AnalysisConfig
    from ermtrace.errors import InputError

    with pytest.raises(InputError, match="--pair-table"):
        AnalysisConfig(pair_table="float16")
