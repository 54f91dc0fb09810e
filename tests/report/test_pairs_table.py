"""pairs.parquet: every evaluated pair beside a report.json that keeps only a summary
(schema version 2), read back by Analysis as a DataFrame; version-1 reports still read."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path
from typing import Any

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
from ermtrace.report.pair_table import PAIR_COLUMNS, PairSpool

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
    plain = pd.read_parquet(folder / "pairs.parquet")  # any Parquet reader: merge is float
    pd.testing.assert_frame_equal(plain.astype({"merge": "Int64"}), result.pairs)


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
