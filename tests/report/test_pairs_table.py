"""pairs.parquet: every evaluated pair beside a report.json that keeps only a summary
(schema version 2), read back by Analysis as a DataFrame; version-1 reports still read."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest

import ermtrace
from ermtrace.config import AnalysisConfig
from ermtrace.engine.loop import replay
from ermtrace.engine.pairs import KEYS
from ermtrace.errors import InputError
from ermtrace.ingest import load
from ermtrace.pipeline import Analysis
from ermtrace.prepare import learning_sets
from ermtrace.report import pair_file
from ermtrace.report.pair_table import PAIR_COLUMNS, SCHEMA, PairFile, PairSpool, SpooledSlice

ROOT = Path(__file__).resolve().parents[2]
SAMPLE = ROOT / "sample_logs" / "4b4r-parquet.parquet"
BEFORE = ROOT / "tests" / "fixtures" / "reports" / "compare-4b4r-nbc"
SLICES = (15, 30)


@pytest.fixture(scope="module")
def result() -> Analysis:
    return ermtrace.analyze(SAMPLE, learner="nbc", strategies=["ERM"], slices=list(SLICES))


@pytest.fixture(scope="module")
def folder(result: Analysis, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return result.write(tmp_path_factory.mktemp("pairs") / "rep")


def engine_pairs() -> pd.DataFrame:
    """The pairs as the engine's records hold them, built here from each
    PairEstimate's own fields (not through the report's table code)."""
    ingested = load(SAMPLE)
    sets = learning_sets(ingested.observations, ingested.behaviours, False, None)
    learner = AnalysisConfig(learner="nbc").make_learner(engine=sets.encodable())
    loop = replay(sets, learner, ["ERM"], n=5, actions=list(SLICES), keep_models=False)
    rows = []
    for sl in loop.slices:
        merged = {m.pair: m.order for m in sl.record.merges}
        for k, e in enumerate(sl.record.evaluations, start=1):
            order = merged.get(e.pair) if e.passed else None
            decision = "merged" if order else ("outranked" if e.passed else e.failed)
            rows.append(
                {
                    "strategy": "ERM",
                    "actions": sl.actions,
                    "evaluation": k,
                    "object_i": e.i,
                    "object_j": e.j,
                    "size_i": e.n_i,
                    "size_j": e.n_j,
                    "er": e.er,
                    "p_i": e.p_i,
                    "p_j": e.p_j,
                    **{f"e_{a}_{b}": e.errors.get((a, b), math.nan) for a, b in KEYS},
                    "passed": e.passed,
                    "failed": e.failed,
                    "decision": decision,
                    "merge": order,
                }
            )
    frame = pd.DataFrame(rows, columns=list(PAIR_COLUMNS))
    return frame.astype({"er": float, "p_i": float, "p_j": float, "merge": "Int64"})


def test_report_json_lists_no_pair_but_counts_them_all(result: Analysis, folder: Path) -> None:
    report = json.loads((folder / "report.json").read_text("utf-8"))
    assert report["schema_version"] == 2
    erm = [s for s in report["slices"] if s["merge_record"]]
    assert [s["actions"] for s in erm] == list(SLICES)
    pairs = result.pairs
    for s in erm:
        record = s["merge_record"]
        assert "evaluations" not in record
        assert record["evaluated"] == (pairs["actions"] == s["actions"]).sum() > 0
        counts = pairs[pairs["actions"] == s["actions"]]["decision"].value_counts().to_dict()
        assert {k: v for k, v in record["outcomes"].items() if v} == counts
        assert len(record["rejected"]) == min(10, record["evaluated"] - len(record["merges"]))
    assert report["pairs"] == {"file": "pairs.parquet", "rows": len(pairs), "top_rejected": 10}
    assert pq.ParquetFile(folder / "pairs.parquet").metadata.num_rows == len(pairs)


def test_pairs_equal_the_engine_records(result: Analysis, folder: Path) -> None:
    want = engine_pairs()
    assert len(want) > 0 and set(want["decision"]) >= {"merged", "er"}
    pd.testing.assert_frame_equal(result.pairs, want, check_dtype=False)
    pd.testing.assert_frame_equal(Analysis.read(folder).pairs, want, check_dtype=False)
    assert list(result.pairs.columns) == list(PAIR_COLUMNS)


def test_pairs_round_trip_through_the_folder(result: Analysis, folder: Path) -> None:
    back = Analysis.read(folder)
    pd.testing.assert_frame_equal(back.pairs, result.pairs)
    pd.testing.assert_frame_equal(back.evaluations, result.evaluations)
    pd.testing.assert_frame_equal(back.merges, result.merges)
    again = back.write(folder.parent / "again")
    assert (again / "pairs.parquet").read_bytes() == (folder / "pairs.parquet").read_bytes()
    assert_same_bits(back.pairs, result.pairs)


def assert_same_bits(got: pd.DataFrame, want: pd.DataFrame) -> None:
    """The same frame, every double bit for bit (assert_frame_equal's default compares
    floats to a relative 1e-5)."""
    pd.testing.assert_frame_equal(got, want, check_exact=True)
    for name in want.columns:
        if want[name].dtype == np.float64:
            a, b = got[name].to_numpy(), want[name].to_numpy()
            assert np.array_equal(a.view(np.uint64), b.view(np.uint64)), name


def test_a_plain_parquet_reader_gets_every_column_by_the_documented_recipe(
    result: Analysis, folder: Path
) -> None:
    """pandas alone, with docs/report-schema.md's recipe for the columns recomputed on
    read (the formula's bits plus the stored correction), gives Analysis.pairs."""
    t = pd.read_parquet(folder / "pairs.parquet")
    assert not {"er", "e_i_M", "e_j_M", "e_M_M"} & set(t.columns)
    si, sj = t["size_i"].astype(float), t["size_j"].astype(float)

    def exact(formula: pd.Series, name: str) -> np.ndarray:
        fix = t[name + "_ulp"].to_numpy(dtype=np.int64).view(np.uint64)
        return (formula.to_numpy(dtype=float).view(np.uint64) + fix).view(np.float64)

    t["e_i_M"] = exact((si * t.e_i_i + sj * t.e_i_j) / (si + sj), "e_i_M")
    t["e_j_M"] = exact((si * t.e_j_i + sj * t.e_j_j) / (si + sj), "e_j_M")
    t["e_M_M"] = exact((si * t.e_M_i + sj * t.e_M_j) / (si + sj), "e_M_M")
    t["er"] = exact((si * t.e_i_i + sj * t.e_j_j) / (si + sj) - t.e_M_M, "er")
    plain = t[list(PAIR_COLUMNS)].astype({"merge": "Int64"})  # any Parquet reader: merge is float
    assert_same_bits(plain, result.pairs)
    formula_only = (si * t.e_i_i + sj * t.e_i_j) / (si + sj)  # the formula alone: a few ulps off
    assert np.allclose(formula_only, result.pairs["e_i_M"], rtol=1e-14, atol=0)


def test_a_folder_written_before_the_stored_form_reads_the_same_pairs(
    result: Analysis, tmp_path: Path
) -> None:
    """tests/fixtures/reports/pairs-4b4r-nbc-v2-plain/pairs.parquet was written by the code
    before pairs.parquet stored corrections for er, e_i_M, e_j_M and e_M_M (every column
    a plain float64), for this module's analysis: read back, it is Analysis.pairs now,
    and so is the same table rewritten in today's form, bit for bit, in fewer bytes."""
    before = ROOT / "tests" / "fixtures" / "reports" / "pairs-4b4r-nbc-v2-plain" / "pairs.parquet"
    old = PairFile(before)
    assert "er" in pq.ParquetFile(before).schema_arrow.names
    assert_same_bits(old.frame(), result.pairs)
    with pair_file.writer(tmp_path / "pairs.parquet", SCHEMA) as writer:
        writer.write_table(pair_file.stored(pq.read_table(before, schema=SCHEMA)))
    assert_same_bits(PairFile(tmp_path / "pairs.parquet").frame(), old.frame())
    assert (tmp_path / "pairs.parquet").stat().st_size < before.stat().st_size


def rejection_order(rows: pd.DataFrame) -> list[int]:
    """The documented order, written out: max p, min p, larger ER, evaluation; a
    missing number counts as worst."""

    def key(r: Any) -> tuple[float, float, float, int]:
        ps = [math.inf if pd.isna(p) else p for p in (r.p_i, r.p_j)]
        return (max(ps), min(ps), math.inf if pd.isna(r.er) else -r.er, r.evaluation)

    return [r.evaluation for r in sorted(rows.itertuples(), key=key)]


@pytest.mark.parametrize("top", [0, 3, 10_000])
def test_the_listed_rejected_pairs_are_the_closest_to_a_merge(result: Analysis, top: int) -> None:
    config = AnalysisConfig(learner="nbc", strategies=("ERM",), slices=SLICES, top_rejected=top)
    again = ermtrace.analyze(SAMPLE, config=config) if top != 10 else result
    pairs = again.pairs
    assert again.document["pairs"]["top_rejected"] == top
    for s in again.results:
        rows = pairs[(pairs["actions"] == s.actions) & (pairs["decision"] != "merged")]
        listed = [r.evaluation for r in s.merge_record.rejected]
        assert listed == rejection_order(rows)[:top]
        for r in s.merge_record.rejected:
            row = rows[rows["evaluation"] == r.evaluation].iloc[0]
            assert (r.decision, r.estimate.i, r.estimate.j) == (
                row["decision"],
                row["object_i"],
                row["object_j"],
            )


def test_several_workers_write_the_same_pairs(
    result: Analysis, folder: Path, tmp_path: Path
) -> None:
    two = ermtrace.analyze(SAMPLE, learner="nbc", strategies=["ERM"], slices=list(SLICES), jobs=2)
    pd.testing.assert_frame_equal(two.pairs, result.pairs)
    out = two.write(tmp_path / "two")
    assert (out / "pairs.parquet").read_bytes() == (folder / "pairs.parquet").read_bytes()


def test_a_version_1_report_reads_as_version_2() -> None:
    old = Analysis.read(BEFORE)
    data = json.loads((BEFORE / "report.json").read_text("utf-8"))
    assert data["schema_version"] == 1 and old.document["schema_version"] == 2
    want = [
        (s["actions"], k, *e["pair"], e["failed"])
        for s in data["slices"]
        if s["merge_record"]
        for k, e in enumerate(s["merge_record"]["evaluations"], start=1)
    ]
    pairs = old.pairs
    got = [
        (r.actions, r.evaluation, r.object_i, r.object_j, None if pd.isna(r.failed) else r.failed)
        for r in pairs.itertuples()
    ]
    assert got == want and old.document["pairs"]["rows"] == len(want)


def test_a_newer_or_foreign_report_is_refused(tmp_path: Path) -> None:
    folder = tmp_path / "rep"
    shutil.copytree(BEFORE, folder)
    data = json.loads((folder / "report.json").read_text("utf-8"))
    (folder / "report.json").write_text(json.dumps({**data, "schema_version": 3}))
    with pytest.raises(InputError, match=r"schema version 3: this ermtrace reads versions 1, 2"):
        Analysis.read(folder)
    (folder / "report.json").write_text(json.dumps({**data, "schema": "other"}))
    with pytest.raises(InputError, match="not an ermtrace report"):
        Analysis.read(folder)


def test_a_version_2_folder_needs_its_pairs(folder: Path, tmp_path: Path) -> None:
    copy = tmp_path / "rep"
    shutil.copytree(folder, copy)
    (copy / "pairs.parquet").unlink()
    with pytest.raises(InputError, match=r"pairs\.parquet: not a readable pairs table"):
        Analysis.read(copy)


def test_the_analysis_keeps_summaries_and_spools_the_pairs(result: Analysis) -> None:
    assert isinstance(result.pair_source, PairSpool)
    assert result.pair_source.path.stat().st_size > 0
    for s in result.results:
        assert not hasattr(s.record, "evaluations")  # no full record stays in memory
    path = result.pair_source.path
    spool = PairSpool()
    spool_path = spool.path
    del spool
    assert path.exists() and not spool_path.exists()  # a spool's file goes with it


def test_replay_hands_each_result_on_instead_of_keeping_it() -> None:
    ingested = load(SAMPLE)
    sets = learning_sets(ingested.observations, ingested.behaviours, False, None)
    seen: list[tuple[int, str]] = []
    loop = replay(
        sets,
        AnalysisConfig(learner="nbc").make_learner(engine=sets.encodable()),
        ["NoMerging", "ERM"],
        actions=[15],
        keep_models=False,
        on_result=lambda sl: seen.append((sl.actions, sl.strategy)),
    )
    assert loop.slices == [] and seen == [(15, "NoMerging"), (15, "ERM")]


def test_a_large_slice_is_spooled_in_bounded_batches(
    result: Analysis, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A slice of 10^6 pairs is converted and spooled ``ROW_GROUP`` rows at a time (not
    in one batch of Python lists for all of them), and pairs.parquet's row groups hold at
    most that many rows: the same table as one batch per slice."""
    from ermtrace.report import pair_table

    ingested = load(SAMPLE)
    sets = learning_sets(ingested.observations, ingested.behaviours, False, None)
    learner = AnalysisConfig(learner="nbc").make_learner(engine=sets.encodable())
    loop = replay(sets, learner, ["ERM"], n=5, actions=[30], keep_models=False)
    record = loop.slices[0].record
    whole = PairSpool()
    whole.add("ERM", 30, record)
    monkeypatch.setattr(pair_table, "ROW_GROUP", 7)
    small = PairSpool()
    small.add("ERM", 30, record)
    rows = len(record.evaluations)
    assert rows > 20 and len(small._batches[("ERM", 30)]) == -(-rows // 7)
    pd.testing.assert_frame_equal(small.frame(), whole.frame())
    small.write(tmp_path / "p.parquet", [("ERM", 30)])
    meta = pq.ParquetFile(tmp_path / "p.parquet").metadata
    assert meta.num_rows == rows
    assert max(meta.row_group(g).num_rows for g in range(meta.num_row_groups)) <= 7


def test_erm_streams_a_slices_pairs_in_bounded_chunks(monkeypatch: pytest.MonkeyPatch) -> None:
    """``merge(sink=spool.slice(...))``: the record keeps no evaluation, ERM hands the
    sink each round's pairs as one batch of arrays, the sink holds less than a batch of
    rows once it has written them, and the spooled table and the summary are those of
    the full record (every pair kept) fed one pair at a time."""
    from ermtrace.engine.erm import merge
    from ermtrace.report import pair_table
    from ermtrace.report.merge_summary import OUTRANKED, MergeSummary, rejection_key

    ingested = load(SAMPLE)
    sets = learning_sets(ingested.observations, ingested.behaviours, False, None).upto(30)
    learner = AnalysisConfig(learner="nbc").make_learner(engine=sets.encodable())
    full = merge(sets, learner, n=5, fit_models=False, vectors=False).record
    monkeypatch.setattr(pair_table, "CHUNK", 4)
    monkeypatch.setattr(pair_table, "ROW_GROUP", 10)
    held: list[tuple[int, int]] = []
    singles: list[Any] = []

    class Spy(pair_table.SpooledSlice):
        def add(self, estimate: Any) -> None:
            super().add(estimate)
            singles.append(estimate)

        def add_batch(self, batch: Any) -> None:
            super().add_batch(batch)
            held.append((len(batch), len(self._waiting) + self._converted_rows))

    monkeypatch.setattr(pair_table, "SpooledSlice", Spy)
    streamed_spool = PairSpool()
    sink = streamed_spool.slice("ERM", 30, top_rejected=3)
    record = merge(sets, learner, n=5, fit_models=False, vectors=False, sink=sink).record
    summary = MergeSummary.of(record)
    assert record.evaluations == [] and record.sink is sink
    rows = len(full.evaluations)
    assert rows > 30 and sum(n for n, _ in held) == rows and max(h for _, h in held) < 10
    assert len(held) == len(full.merges) + 1  # the first round, then one round per merge
    assert not singles  # ERM hands its pairs on a batch at a time
    assert len(streamed_spool._batches[("ERM", 30)]) == -(-rows // 10)
    whole = PairSpool()
    whole.add("ERM", 30, full)
    pd.testing.assert_frame_equal(streamed_spool.frame(), whole.frame())
    assert (streamed_spool.frame()["decision"] == "merged").sum() == len(full.merges) > 0
    assert summary.to_dict() == MergeSummary.of(full, top_rejected=3).to_dict()
    # the closest rejected pairs, ranked here over every evaluation of the full record
    merged = {m.pair for m in full.merges}
    ranked = sorted(
        (rejection_key(e, k), k, OUTRANKED if e.passed else e.failed)
        for k, e in enumerate(full.evaluations, start=1)
        if not (e.passed and e.pair in merged)
    )
    assert [(r.evaluation, r.decision) for r in summary.rejected] == [
        (k, d) for _, k, d in ranked[:3]
    ]
    assert summary.evaluated == rows and sum(summary.outcomes.values()) == rows


def test_the_analysis_hands_erm_a_sink(monkeypatch: pytest.MonkeyPatch) -> None:
    """An analysis's ERM keeps no slice's evaluated pairs in its record: they go to the
    spool as they are evaluated (the same table: ``engine_pairs`` above)."""
    from ermtrace.engine import erm

    records: list[Any] = []
    real = erm.merge

    def spy(*args: Any, **kwargs: Any) -> Any:
        out = real(*args, **kwargs)
        records.append(out.record)
        return out

    monkeypatch.setattr(erm, "merge", spy)
    done = ermtrace.analyze(SAMPLE, learner="nbc", strategies=["ERM"], slices=[15, 30])
    assert len(records) == 2 and all(r.evaluations == [] for r in records)
    assert all(isinstance(r.sink, SpooledSlice) for r in records)
    assert len(done.pairs) == sum(r.sink.evaluated for r in records) > 0
