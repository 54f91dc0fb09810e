"""AnalysisConfig: one declaration per option, which the CLI, sweep tasks and the report follow."""

from __future__ import annotations

import json
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pytest
import typer
from typer.testing import CliRunner

from ermtrace import pipeline, repetitions
from ermtrace.config import AnalysisConfig, option
from ermtrace.errors import InputError

SAMPLE = Path(__file__).resolve().parents[1] / "sample_logs" / "4b4r-csv.csv"


@dataclass(frozen=True)
class WithDummy(AnalysisConfig):
    """The config with one more option, declared as every option is: one field."""

    dummy: int = option(3, help="A dummy option of the test.", flags=("--dummy",), low=0)


def _app(config: type[AnalysisConfig]) -> typer.Typer:
    from ermtrace.cli import analyze_cmd
    from ermtrace.cli.main import _Commands

    app = typer.Typer(cls=_Commands, add_completion=False, pretty_exceptions_enable=False)
    analyze_cmd.register(app, config)
    return app


def test_an_option_added_to_the_config_alone_reaches_cli_task_and_report(tmp_path: Path) -> None:
    app = _app(WithDummy)
    runner = CliRunner()
    # the CLI: every report-writing command offers it, with its help and bound
    for command in ("analyze", "compare", "sweep"):
        shown = runner.invoke(app, [command, "--help"], env={"COLUMNS": "200"})
        assert shown.exit_code == 0, shown.output
        assert "--dummy" in shown.output and "A dummy option of the test." in shown.output
    assert "--dummy" not in runner.invoke(_app(AnalysisConfig), ["sweep", "--help"]).output
    refused = runner.invoke(app, ["analyze", str(SAMPLE), "--dummy", "-1", "-o", "x"])
    assert refused.exit_code == 2 and not Path("x").exists()

    # a sweep task carries it (and its cache key), as the config it is
    spec = repetitions.SweepSpec(
        WithDummy(learner="nbc", dummy=7), scenario="1B", actions=10, repetitions=1
    )
    (task,) = repetitions.tasks(spec)
    assert isinstance(task.config, WithDummy) and task.config.dummy == 7
    assert task.to_dict()["dummy"] == 7
    # at its default it stays out of the key: caches filled before it existed stay valid
    (default_task,) = repetitions.tasks(replace(spec, config=WithDummy(learner="nbc")))
    (plain_task,) = repetitions.tasks(replace(spec, config=AnalysisConfig(learner="nbc")))
    assert repetitions.task_key(default_task) == repetitions.task_key(plain_task)
    assert repetitions.task_key(task) != repetitions.task_key(plain_task)

    # report.json's parameters, from the command line, for one log and for a sweep
    out = tmp_path / "one"
    args = ["analyze", str(SAMPLE), "-l", "nbc", "--u", "30", "-s", "NoMerging", "-q"]
    done = runner.invoke(app, [*args, "--dummy", "7", "-o", str(out)])
    assert done.exit_code == 0, done.output
    assert json.loads((out / "report.json").read_text("utf-8"))["parameters"]["dummy"] == 7
    out = tmp_path / "many"
    sweep = ["sweep", "--scenario", "1B", "-r", "1", "--actions", "10", "-l", "nbc"]
    done = runner.invoke(
        app, [*sweep, "-s", "MergeAll", "--dummy", "5", "--no-cache", "-q", "-o", str(out)]
    )
    assert done.exit_code == 0, done.output
    assert json.loads((out / "report.json").read_text("utf-8"))["parameters"]["dummy"] == 5


def test_keywords_and_config_are_one_config() -> None:
    base = AnalysisConfig(learner="nbc", u=15, seed=2)
    assert pipeline._config(base, {"jobs": 2}, u=None) == replace(base, jobs=2)
    assert pipeline._config(None, {}, learner="nbc", u=15) == AnalysisConfig(learner="nbc", u=15)
    with pytest.raises(TypeError, match="unknown analysis option 'colour'"):
        pipeline._config(None, {"colour": "red"})
    with pytest.raises(TypeError, match="multiple values"):
        pipeline._config(None, {"u": 3}, u=4)
    # normal forms: the same options are the same config (and the same cache key)
    assert AnalysisConfig(strategies=["ERM"], slices=[20, 10, 20]) == AnalysisConfig(
        strategies=("ERM",), slices=(10, 20)
    )


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"n": 0}, r"n must be an integer >= 1, got 0"),
        ({"u": True}, r"u must be an integer >= 1"),
        ({"gloo_folds": 1}, r"gloo_folds \(--gloo-folds\) must be an integer >= 2"),
        ({"max_objects": 1}, r"max_objects \(--max-objects\) must be an integer >= 2"),
        ({"strategies": ["Best"]}, "unknown strategy 'Best'"),
        ({"learner": "nope"}, "unknown learner"),
        ({"slices": [0, 10]}, "at least 1"),
    ],
)
def test_bad_options_are_one_line_input_errors(options: dict, message: str) -> None:
    with pytest.raises(InputError, match=message) as caught:
        AnalysisConfig(**options)
    assert caught.value.path is None and "\n" not in caught.value.one_line()


def test_merge_and_the_classifier_follow_the_config_rule_for_n(tmp_path: Path) -> None:
    from ermtrace import ERMClassifier
    from ermtrace.merge_table import merge_table

    sets = tmp_path / "sets.csv"
    sets.write_text("object,x,label\na,1,+\na,2,-\nb,1,+\nb,2,-\n")
    with pytest.raises(InputError, match=r"n must be an integer >= 1, got 0"):
        merge_table(sets, "nbc", n=0)
    X = np.arange(8.0).reshape(-1, 1)
    with pytest.raises(ValueError, match=r"n must be an integer >= 1, got 0"):
        ERMClassifier(min_examples=0).fit(X, [0, 1] * 4, groups=[0] * 4 + [1] * 4)
    with pytest.raises(ValueError, match="strategy must be 'nomerging', 'mergeall', 'erm' or"):
        ERMClassifier(strategy="oracle").fit(X, [0, 1] * 4, groups=[0] * 4 + [1] * 4)


def test_strategy_names_come_from_the_one_registry() -> None:
    from ermtrace import analysis
    from ermtrace.engine import loop, strategies

    assert strategies.ALL_STRATEGIES == ("NoMerging", "MergeAll", "Oracle", "ERM", "Split")
    assert loop.DEFAULT_STRATEGIES == strategies.PAPER_STRATEGIES == strategies.ALL_STRATEGIES[:4]
    assert analysis.applicable_strategies(["merge-all", "erm"], ground_truth=True) == [
        "MergeAll",
        "ERM",
    ]
    assert analysis.applicable_strategies(None, ground_truth=False, every=True) == [
        "NoMerging",
        "MergeAll",
        "ERM",
        "Split",
    ]
