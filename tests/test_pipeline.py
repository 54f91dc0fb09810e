"""The pipeline as a library: ermtrace.analyze / compare / load and the Analysis tables."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

import ermtrace
from ermtrace.errors import InputError

SAMPLE = Path(__file__).resolve().parents[1] / "sample_logs" / "4b4r-parquet.parquet"


@pytest.fixture(scope="module")
def result() -> ermtrace.Analysis:
    return ermtrace.analyze(SAMPLE, learner="nbc", u=15)


def test_tables_follow_the_report(result: ermtrace.Analysis) -> None:
    report = result.report
    assert result.command == "analyze"
    assert result.strategies == ["NoMerging", "MergeAll", "Oracle", "ERM"]
    assert len(result.curves) == len(report["curves"]) == 8
    assert result.curves["ca_mean"].tolist() == [c["ca_mean"] for c in report["curves"]]
    assert result.slices[["strategy", "actions"]].values.tolist() == [
        [s["strategy"], s["actions"]] for s in report["slices"]
    ]
    merges = [m for s in report["slices"] if s["merge_record"] for m in s["merge_record"]["merges"]]
    assert len(result.merges) == len(merges)
    assert result.merges["merged"].tolist() == [m["merged"] for m in merges]
    evaluations = sum(s["merge_record"]["evaluated"] for s in report["slices"] if s["merge_record"])
    assert len(result.evaluations) == len(result.pairs) == evaluations > 0
    assert report["pairs"] == {"file": "pairs.parquet", "rows": evaluations, "top_rejected": 10}
    # Every object sits in exactly one final group per strategy, with its behaviour.
    groups = result.groups
    for _, part in groups.groupby("strategy"):
        assert sorted(part["object"]) == sorted(report["log"]["objects"])
    assert set(groups.loc[groups["object"].str.startswith("box"), "behaviour"]) == {"static"}
    mergeall = groups[groups["strategy"] == "MergeAll"]
    assert mergeall["group"].nunique() == 1


def test_write_gives_the_cli_folder(result: ermtrace.Analysis, tmp_path: Path) -> None:
    out = result.write(tmp_path / "rep")
    assert sorted(p.name for p in out.iterdir()) == sorted(
        ["report.json", "pairs.parquet", "curves.csv", "curves.parquet", "runs.csv", "report.html"]
    )
    assert json.loads((out / "report.json").read_text("utf-8"))["curves"] == result.report["curves"]
    pd.testing.assert_frame_equal(
        pd.read_parquet(out / "curves.parquet"), result.curves, check_dtype=False
    )
    with pytest.raises(InputError, match="exists"):
        result.write(out)
    result.write(out, force=True)


def test_notebook_view_is_a_fragment(result: ermtrace.Analysis) -> None:
    view = result._repr_html_()
    assert view.startswith("<div class='ermtrace-report'>") and view.endswith("</div>")
    assert "<html" not in view and "<script" not in view
    assert "curves-plot" in view and "groups-table" in view
    assert "Analysis analyze: learner nbc" in repr(result)


def test_test_set_as_a_dataframe(result: ermtrace.Analysis) -> None:
    shipped = ermtrace.load(SAMPLE).test_set
    again = ermtrace.analyze(
        SAMPLE,
        learner="nbc",
        u=15,
        strategies=["ERM"],
        test=shipped[["dist", "ang", "action", "label"]],
    )
    assert again.report["evaluation"]["source"] == "file"
    erm = result.curves[result.curves["strategy"] == "ERM"].reset_index(drop=True)
    pd.testing.assert_frame_equal(again.curves, erm)


def test_compare_runs_every_strategy() -> None:
    done = ermtrace.compare(SAMPLE, learner="nbc", u=30)
    assert done.command == "compare"
    assert done.strategies == ["NoMerging", "MergeAll", "Oracle", "ERM", "Split"]


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"learner": "nope"}, "unknown learner"),
        ({"strategies": ["Best"]}, "unknown strategy"),
        ({"u": 0}, "u must be an integer >= 1"),
        ({"gloo_folds": 1}, "gloo_folds"),
    ],
)
def test_bad_options_are_input_errors_before_reading(kwargs: dict, message: str) -> None:
    with pytest.raises(InputError, match=message):
        ermtrace.analyze("no-such-log.mcap", **kwargs)


def test_missing_log_names_the_file() -> None:
    with pytest.raises(InputError, match=r"no-such-log\.mcap: no such file"):
        ermtrace.analyze("no-such-log.mcap")
    with pytest.raises(InputError, match=r"no-such-log\.mcap: no such file"):
        ermtrace.load("no-such-log.mcap")


def test_sweep_needs_one_source() -> None:
    with pytest.raises(InputError, match="give one of"):
        ermtrace.sweep()
    with pytest.raises(InputError, match="give one of"):
        ermtrace.sweep("2B", logs="sample_logs")
