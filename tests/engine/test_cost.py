"""The pair search's cost model (ermtrace/engine/cost.py) and the refusal that quotes it."""

from __future__ import annotations

from pathlib import Path

import pytest

from bench._scale import observations, write_csv
from ermtrace import analysis
from ermtrace.engine import cost, erm
from ermtrace.errors import InputError
from ermtrace.learners import make
from ermtrace.learningsets import LearningSets

from ..cli import run


def test_estimate_counts_the_pairs_of_each_slice() -> None:
    sizes = [[5] * 10 + [1] * 4, [9] * 10 + [2] * 4]  # two slices, 10 searched, 4 below n
    got = cost.estimate(sizes, "nbc", n=5, searches=2)
    assert got.pairs == 2 * 2 * 9 * 9
    assert got.recorded == 2 * 2 * (14 * 13 // 2 - 10 * 9 // 2)
    c = cost.PAIR_COSTS["nbc"]
    searched = 81 * (2 * c.per_pair + c.per_example * (10 + 18))
    assert got.seconds == pytest.approx(2 * (searched + 2 * 46 * c.per_record))
    assert cost.estimate(sizes, "sklearn:sklearn.naive_bayes.GaussianNB", 5).learner == "nbc"
    assert cost.estimate(sizes, "c45", 5).seconds > got.seconds / 2  # c45's own, slower
    assert cost.estimate([[3, 3]], "nbc", 5).pairs == 0


def test_estimated_pairs_are_near_the_real_ones() -> None:
    cut = LearningSets.from_observations(observations(30, 20, seed=2)).upto(20)
    record = erm.merge(cut, make("nbc"), fit_models=False, vectors=False).record
    est = cost.estimate([list(cut.sizes().values())], "nbc", 5)
    assert len(record.merges) > 5
    assert len(record.evaluations) <= est.pairs <= 1.15 * len(record.evaluations)


@pytest.mark.parametrize(
    ("seconds", "text"),
    [(0.2, "1 s"), (42, "42 s"), (600, "10 min"), (5400, "1.5 h"), (3 * 86400, "3.0 days")],
)
def test_durations_read_at_a_glance(seconds: float, text: str) -> None:
    assert cost.duration(seconds) == text


def test_refusal_says_how_long_the_run_would_take() -> None:
    sets = LearningSets.from_observations(observations(12, 10, seed=2))
    with pytest.raises(InputError) as info:
        analysis.check_pair_search(sets, 5, [5, 10], 11, "nbc", 1, 1)
    text = info.value.one_line()
    assert "the run would take about " in text and " of CPU (" in text
    assert "pairs over 2 slice(s), nbc's speed" in text and "--max-objects 12" in text
    with pytest.raises(InputError, match=r"of CPU, \d+ s with --jobs 2 \("):
        analysis.check_pair_search(sets, 5, [5, 10], 11, "nbc", 1, 2)


def test_cli_refusal_is_one_line_with_the_time_and_exits_2(tmp_path: Path) -> None:
    log = write_csv(tmp_path / "many.csv", objects=12, actions=10)
    out = tmp_path / "r"
    done = run("analyze", log, "-l", "nbc", "--max-objects", "5", "-j", "2", "-o", out)
    assert done.returncode == 2 and not out.exists()
    assert done.stderr.count("\n") == 1 and done.stderr.startswith(f"error: {log}: ")
    assert "the run would take about" in done.stderr and "with --jobs 2" in done.stderr
    assert "--max-objects 12" in done.stderr
