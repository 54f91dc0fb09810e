"""Report data built from real engine results (the LEARNING-LOOP on a sample log)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from ermtrace import analysis, evaluation
from ermtrace.config import AnalysisConfig
from ermtrace.engine.erm import MergeRecord
from ermtrace.engine.loop import replay
from ermtrace.errors import InputError
from ermtrace.ingest import IngestResult, load
from ermtrace.learners import make
from ermtrace.learningsets import LearningSets
from ermtrace.prepare import learning_sets
from ermtrace.report import build, schema
from ermtrace.report.curves import runs_table

SAMPLE = Path(__file__).resolve().parents[2] / "sample_logs" / "4b4r-parquet.parquet"


@pytest.fixture(scope="module")
def ingested() -> IngestResult:
    return load(SAMPLE)


@pytest.fixture(scope="module")
def sets(ingested: IngestResult) -> LearningSets:
    return learning_sets(ingested.observations, ingested.behaviours, False, None)


def test_merge_record_form_matches_the_engine_and_reads_back(sets: LearningSets) -> None:
    result = replay(sets, make("nbc"), ["ERM"], u=15, n=5, keep_models=False)
    for sl in result.slices:
        record = sl.record
        entry = record.to_dict()
        assert list(entry) == ["evaluations", "merges", "groups"]
        assert len(entry["evaluations"]) == len(record.evaluations)
        assert entry["groups"] == record.groups
        assert [m["pair"] for m in entry["merges"]] == [list(m.pair) for m in record.merges]
        assert [m["merged"] for m in entry["merges"]] == [m.merged for m in record.merges]
        assert [m["order"] for m in entry["merges"]] == list(range(1, len(record.merges) + 1))
        for got, merge in zip(entry["merges"], record.merges, strict=True):
            assert got["er"] == merge.estimate.er and got["p_i"] == merge.estimate.p_i
            assert got["members"] == [
                list(merge.estimate.members_i),
                list(merge.estimate.members_j),
            ]
        for got, est in zip(entry["evaluations"], record.evaluations, strict=True):
            assert got["passed"] == est.passed and got["failed"] == est.failed
            assert got["sizes"] == [est.n_i, est.n_j]
            assert set(got["errors"]) == {f"{a},{b}" for a, b in est.errors}
        back = MergeRecord.from_dict(json.loads(json.dumps(entry)), objects=sets.ids)
        assert back == record  # members, estimates of each merge, group ids all restored
        assert back.group_ids == record.group_ids
        assert [m.estimate for m in back.merges] == [m.estimate for m in record.merges]


def test_analysis_slices_follow_the_schema(ingested: IngestResult, sets: LearningSets) -> None:
    ev = evaluation.shipped(ingested.test_set, str(SAMPLE))
    result = analysis.run_analysis(sets, AnalysisConfig(learner="nbc", u=15, n=5), ev)
    assert result.strategies == ["NoMerging", "MergeAll", "Oracle", "ERM"]
    assert result.scored == "static" and result.scored_objects == ["box1", "box2", "box3", "box4"]
    report = build.build_report(
        command="analyze",
        inputs=[],
        parameters={
            "learner": "nbc",
            "learner_params": {},
            "u": 15,
            "n": 5,
            "strategies": result.strategies,
            "exclude_interrupted": False,
        },
        seeds={"analysis": 0, "log": 7},
        evaluation=ev.report_entry(result.scored, result.scored_objects),
        ground_truth=True,
        log=None,
        slices=result.slices,
        runs=runs_table(result.runs),
    )
    report = build.report_data(report)
    assert schema.errors(report) == []
    nomerging = [s for s in report["slices"] if s["strategy"] == "NoMerging"]
    assert all(s["purity"] == 1.0 for s in nomerging)
    mergeall = [s for s in report["slices"] if s["strategy"] == "MergeAll"]
    assert all(s["purity"] == 0.5 for s in mergeall)  # 4 boxes + 4 robots in one group
    for s in report["slices"]:
        boxes = [s["ca"][b] for b in result.scored_objects]
        assert s["box_average"] == pytest.approx(sum(boxes) / len(boxes))


def test_test_file_from_a_log_uses_its_static_objects(tmp_path: Path) -> None:
    ev = evaluation.load_test_file(SAMPLE)
    assert ev.source == "file"
    assert ev.test is not None and len(ev.test) == 4 * 30  # 4 boxes, 30 examples each
    assert "static objects" in ev.description
    assert ev.input_entry is not None and ev.input_entry["role"] == "test"


def test_test_table_is_checked(tmp_path: Path) -> None:
    bad = tmp_path / "t.csv"
    bad.write_text("dist,ang,action,label\n1.0,10,left,+\n1.0,10,,-\n")
    with pytest.raises(InputError, match="empty values"):
        evaluation.load_test_file(bad)
    bad.write_text("dist,ang,action,label\n1.0,10,left,yes\n")
    with pytest.raises(InputError, match="labels"):
        evaluation.load_test_file(bad)
    bad.write_text("dist,ang,action,label\nnan,10,left,+\n")
    with pytest.raises(InputError, match="non-finite"):
        evaluation.load_test_file(bad)
    good = tmp_path / "g.csv"
    good.write_text("dist,ang,action,label\n1.0,10,left,+\n0.5,-170,right,-\n")
    ev = evaluation.load_test_file(good)
    assert len(ev.test) == 2 and ev.input_entry["sha256"]
    with pytest.raises(InputError, match="not found"):
        evaluation.load_test_file(tmp_path / "missing.csv")


def test_purity() -> None:
    beh = {"a": "static", "b": "static", "c": "moving"}
    assert build.purity([["a", "b"], ["c"]], beh) == 1.0
    assert build.purity([["a", "b", "c"]], beh) == pytest.approx(2 / 3)
    assert build.purity([["a"], ["b", "c"]], beh) == pytest.approx(2 / 3)
    assert build.purity([["a", "x"]], beh) is None
    assert build.purity([["a"]], None) is None


def test_progress_replays_slice_by_slice_with_the_same_result(
    ingested: IngestResult, sets: LearningSets
) -> None:
    ev = evaluation.shipped(ingested.test_set, str(SAMPLE))
    calls: list[tuple[int, int]] = []
    config = AnalysisConfig(learner="nbc", u=10, n=5, strategies=("NoMerging", "ERM"))
    stepwise = analysis.run_analysis(
        sets, config, ev, progress=lambda k, total: calls.append((k, total))
    )
    at_once = analysis.run_analysis(sets, config, ev)
    assert calls == [(1, 3), (2, 3), (3, 3)]
    assert stepwise.slices == at_once.slices and stepwise.runs == at_once.runs
