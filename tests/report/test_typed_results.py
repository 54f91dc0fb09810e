"""Typed results: each record's one JSON form reads back to an equal record, and an
Analysis built from typed results has the tables and report.json of a report written
before results were typed (tests/fixtures/reports/compare-4b4r-nbc: ``ermtrace compare
sample_logs/4b4r-cdr.mcap -l nbc --slices 15,30``, written by the code before this
change; only report.json and runs.csv are kept, and curves.csv to compare)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pandas as pd
import pytest

from ermtrace.engine.erm import Merge, MergeRecord, merge
from ermtrace.engine.pairs import PairEstimate
from ermtrace.engine.split import SplitRecord, SplitStep, SplitTest, split
from ermtrace.learners import make
from ermtrace.pipeline import EVALUATION_COLUMNS, MERGE_COLUMNS, Analysis, compare
from ermtrace.relation import DIST
from ermtrace.report.build import SliceReport, read_document, report_data
from ermtrace.report.merge_summary import MergeSummary
from ermtrace.report.writer import dumps_json

from ..engine.test_split import behaviour_sets, spec_of

ROOT = Path(__file__).resolve().parents[2]
BEFORE = ROOT / "tests" / "fixtures" / "reports" / "compare-4b4r-nbc"
SAMPLE = "sample_logs/4b4r-cdr.mcap"
UNSTABLE = ("created_utc", "tool", "versions")
"""What differs between two runs of the same analysis."""


def json_copy(data: dict[str, Any]) -> dict[str, Any]:
    """The data as report.json stores it (tuples as lists, through the text)."""
    return json.loads(json.dumps(data))


@pytest.fixture(scope="module")
def records() -> tuple[MergeRecord, SplitRecord]:
    sets = behaviour_sets(spec_of({"rule": 2, "flip": 2}), 25, seed=5)
    erm = merge(sets, make("nbc"), n=5, fit_models=False, vectors=False).record
    return erm, split(sets, make("nbc"), n=5)


def test_pair_estimate_and_merge_round_trip(records) -> None:
    erm, _ = records
    assert erm.merges and any(e.failed for e in erm.evaluations)
    for e in erm.evaluations:
        back = PairEstimate.from_dict(json_copy(e.to_dict()), (e.members_i, e.members_j))
        assert back == e
    for m in erm.merges:
        assert Merge.from_dict(json_copy(m.to_dict()), m.estimate) == m
    assert [m.order for m in erm.merges] == list(range(1, len(erm.merges) + 1))


def test_merge_record_round_trip_restores_members_estimates_and_group_ids(records) -> None:
    erm, _ = records
    back = MergeRecord.from_dict(json_copy(erm.to_dict()), objects=erm.objects)
    assert back == erm
    assert back.group_ids == erm.group_ids and back.objects == erm.objects
    for got, want in zip(back.evaluations, erm.evaluations, strict=True):
        assert (got.members_i, got.members_j) == (want.members_i, want.members_j)
    assert all(m.estimate in back.evaluations for m in back.merges)


def test_split_records_round_trip(records) -> None:
    _, rec = records
    assert rec.splits
    for t in rec.tests:
        assert SplitTest.from_dict(json_copy(t.to_dict())) == t
    for sp in rec.splits:
        assert SplitStep.from_dict(json_copy(sp.to_dict()), sp.test) == sp
    assert SplitRecord.from_dict(json_copy(rec.to_dict()), objects=rec.objects) == rec


def test_slice_report_round_trip(records) -> None:
    erm, rec = records
    for record, strategy in ((erm, "ERM"), (rec, "Split"), (None, "MergeAll")):
        groups = record.groups if record is not None else [list(erm.objects)]
        s = SliceReport(strategy, 25, groups, 0.5, {"rule0": 0.75, "flip0": None}, 0.75, record)
        data = json_copy(s.to_dict())
        assert ("split_record" in data) == (strategy == "Split")
        assert SliceReport.from_dict(data, erm.objects) == s


@pytest.fixture(scope="module")
def before() -> dict[str, Any]:
    return json.loads((BEFORE / "report.json").read_text("utf-8"))


@pytest.fixture(scope="module")
def now() -> Analysis:
    return compare(ROOT / SAMPLE, "nbc", slices=[15, 30])


def without(report: dict[str, Any], keys: tuple[str, ...]) -> dict[str, Any]:
    return {k: v for k, v in report.items() if k not in keys}


CHANGED = ("schema_version", "pairs", "slices")
"""What schema version 2 changed: the version, the pairs table, ERM's merge records."""


def test_report_json_is_the_one_written_before_but_its_pairs(
    now: Analysis, before: dict[str, Any]
) -> None:
    report = json.loads(dumps_json(now.document))
    report["inputs"][0]["path"] = before["inputs"][0]["path"]  # absolute here, relative there
    assert before["schema_version"] == 1 and report["schema_version"] == 2
    assert report["relation"] == DIST.to_dict()
    # version 2 also records the log's action set (the paper's three here)
    assert report["log"].pop("action_set") == ["left", "straight", "right"]
    assert without(report, UNSTABLE + CHANGED + ("relation",)) == without(
        before, UNSTABLE + CHANGED + ("relation",)
    )
    assert report["pairs"] == {
        "file": "pairs.parquet",
        "rows": sum(len(s["merge_record"]["evaluations"]) for s in erm_slices(before)),
        "top_rejected": 10,
    }
    assert len(report["slices"]) == len(before["slices"])
    for got, want in zip(report["slices"], before["slices"], strict=True):
        assert without(got, ("merge_record",)) == without(want, ("merge_record",))
        if want["merge_record"] is None:
            assert got["merge_record"] is None
            continue
        old, new = want["merge_record"], got["merge_record"]
        assert new["groups"] == old["groups"] and new["evaluated"] == len(old["evaluations"])
        assert [without(m, ("evaluation", "sizes", "errors")) for m in new["merges"]] == old[
            "merges"
        ]
        for m in new["merges"]:  # each merge with its pair's whole evaluation
            pair = old["evaluations"][m["evaluation"] - 1]
            assert [m["pair"], m["sizes"], m["errors"]] == [
                pair["pair"],
                pair["sizes"],
                pair["errors"],
            ]
        for r in new["rejected"]:
            assert without(r, ("evaluation", "decision")) == old["evaluations"][r["evaluation"] - 1]
    assert report_data(now.document) == json.loads(dumps_json(now.document))


def erm_slices(report: dict[str, Any]) -> list[dict[str, Any]]:
    return [s for s in report["slices"] if s["merge_record"] is not None]


def old_tables(report: dict[str, Any]) -> dict[str, pd.DataFrame]:
    """The tables as Analysis built them from report.json's keys before it held typed
    results: the reference the typed tables must equal."""
    slices = pd.DataFrame(
        [
            {
                "strategy": s["strategy"],
                "actions": s["actions"],
                "groups": len(s["groups"]),
                "purity": s["purity"],
                "box_average": s["box_average"],
                "merges": None if s["merge_record"] is None else len(s["merge_record"]["merges"]),
            }
            for s in report["slices"]
        ],
        columns=["strategy", "actions", "groups", "purity", "box_average", "merges"],
    ).astype({"merges": "Int64"})
    merges = pd.DataFrame(
        [
            (
                s["strategy"],
                s["actions"],
                m["order"],
                *m["pair"],
                *m["members"],
                m["merged"],
                m["er"],
                m["p_i"],
                m["p_j"],
            )
            for s in report["slices"]
            if s["merge_record"] is not None
            for m in s["merge_record"]["merges"]
        ],
        columns=list(MERGE_COLUMNS),
    )
    evaluations = pd.DataFrame(
        [
            (
                s["strategy"],
                s["actions"],
                k,
                *e["pair"],
                *e["sizes"],
                e["er"],
                e["p_i"],
                e["p_j"],
                e["passed"],
                e["failed"],
            )
            for s in report["slices"]
            if s["merge_record"] is not None
            for k, e in enumerate(s["merge_record"]["evaluations"], start=1)
        ],
        columns=list(EVALUATION_COLUMNS),
    )
    last: dict[str, dict[str, Any]] = {}
    for s in report["slices"]:
        if s["strategy"] not in last or s["actions"] > last[s["strategy"]]["actions"]:
            last[s["strategy"]] = s
    behaviours = report["log"]["behaviours"] or {}
    groups = pd.DataFrame(
        [
            (0, strategy, index, member, behaviours.get(member))
            for strategy, s in last.items()
            for index, group in enumerate(s["groups"], start=1)
            for member in group
        ],
        columns=["repetition", "strategy", "group", "object", "behaviour"],
    )
    return {"slices": slices, "merges": merges, "evaluations": evaluations, "groups": groups}


@pytest.mark.parametrize("table", ["slices", "merges", "evaluations", "groups"])
def test_tables_from_typed_results_equal_those_of_the_report_before(
    now: Analysis, before: dict[str, Any], table: str
) -> None:
    want = old_tables(before)[table]
    assert len(want) > 0
    pd.testing.assert_frame_equal(getattr(now, table), want)
    pd.testing.assert_frame_equal(getattr(Analysis.read(BEFORE), table), want)


def test_a_report_folder_reads_back_typed(now: Analysis, tmp_path: Path) -> None:
    read = Analysis.read(BEFORE)
    assert [s.strategy for s in read.results] == [s.strategy for s in now.results]
    erm = [s for s in read.results if s.strategy == "ERM"]
    assert erm and all(isinstance(s.record, MergeSummary) for s in erm)
    assert [s.record for s in read.results] == [s.record for s in now.results]
    assert [s.record.group_ids for s in erm] == [
        s.record.group_ids for s in now.results if s.strategy == "ERM"
    ]
    pd.testing.assert_frame_equal(read.runs, now.runs)
    pd.testing.assert_frame_equal(read.curves, now.curves)
    assert read.curves.to_csv(index=False) == (BEFORE / "curves.csv").read_text("utf-8")
    written = now.write(tmp_path / "again")
    again = Analysis.read(written)
    assert without(again.report, UNSTABLE) == without(now.report, UNSTABLE)
    assert read_document(now.report)["slices"] == now.results
