"""``--slices``: the strategies run only at chosen action counts, and the report says so."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from ermtrace import pipeline
from ermtrace.errors import InputError
from ermtrace.report import schema

from .test_cli import run_here

LOG = Path(__file__).resolve().parents[2] / "sample_logs" / "4b4r-cdr.mcap"  # 30 actions


def test_slices_equal_those_slices_of_the_every_u_analysis():
    every = pipeline.analyze(LOG, learner="nbc", u=10, strategies=["NoMerging", "ERM"])
    chosen = pipeline.analyze(
        LOG, learner="nbc", u=10, strategies=["NoMerging", "ERM"], slices=[20, 30, 20]
    )
    assert chosen.report["parameters"]["slices"] == [20, 30]
    assert every.report["parameters"]["slices"] is None
    kept = [s for s in every.report["slices"] if s["actions"] in (20, 30)]
    assert chosen.report["slices"] == kept  # the same numbers: slices are independent
    assert {c["actions"] for c in chosen.report["curves"]} == {20, 30}
    schema.validate(json.loads(json.dumps(chosen.report)))
    assert "only after 20, 30 actions (chosen with --slices)" in chosen.html()
    assert "every 10 actions" in every.html()


def test_slices_option_on_the_command_line(tmp_path, capsys):
    out = tmp_path / "rep"
    code, _, err = run_here(
        capsys,
        "analyze",
        str(LOG),
        "-l",
        "nbc",
        "-s",
        "ERM",
        "--slices",
        "25, 5",
        "-o",
        str(out),
        "-q",
    )
    assert code == 0, err
    report = json.loads((out / "report.json").read_text())
    assert report["parameters"]["slices"] == [5, 25]
    assert sorted({s["actions"] for s in report["slices"]}) == [5, 25]
    schema.validate(report)


@pytest.mark.parametrize(
    "text, message",
    [
        ("10,abc", "action counts separated by commas"),
        ("0,10", "at least 1"),
        ("10,31", "31 actions is beyond the log's 30 action steps"),
    ],
)
def test_bad_slices_are_one_line_errors_and_write_nothing(tmp_path, capsys, text, message):
    out = tmp_path / "rep"
    code, _, err = run_here(
        capsys, "analyze", str(LOG), "-l", "nbc", "--slices", text, "-o", str(out)
    )
    assert code == 2 and message in err and err.count("\n") == 1
    assert not out.exists()


def test_sweep_slices_enter_the_cache_key_only_when_set():
    from ermtrace.config import AnalysisConfig
    from ermtrace.repetitions import SweepSpec, task_key, tasks

    nbc = AnalysisConfig(learner="nbc")
    plain = SweepSpec(nbc, scenario="1B", repetitions=1, actions=20)
    chosen = SweepSpec(nbc.with_options(slices=(10, 20)), scenario="1B", repetitions=1, actions=20)
    assert "slices" not in plain.config.task_parameters()
    assert task_key(tasks(plain)[0]) != task_key(tasks(chosen)[0])
    with pytest.raises(InputError, match="beyond"):
        pipeline.sweep("1B", repetitions=1, actions=20, learner="nbc", slices=[30], cache=False)
