"""Scale guards of ERM's pair search: objects below n never reach an estimation, a
search over more than ``max_objects`` objects is refused before it starts, the
memory-bounded search (no error vectors kept) decides as the literal one, and a long
search reports its progress."""

from __future__ import annotations

from pathlib import Path

import pytest

from bench._scale import observations, write_csv
from ermtrace import analysis, pipeline
from ermtrace.engine import erm
from ermtrace.engine.pairs import FAILED_MIN_EXAMPLES, PairEstimator
from ermtrace.errors import InputError
from ermtrace.learners import make
from ermtrace.learningsets import LearningSets

from ..cli import run


def _sets(objects: int, actions: int) -> LearningSets:
    return LearningSets.from_observations(observations(objects, actions, seed=2))


def test_objects_below_n_never_reach_an_estimation(monkeypatch: pytest.MonkeyPatch) -> None:
    sets = _sets(8, 30)
    few = sets.ids[:3]
    cut = sets.upto(30)
    small = cut.subset(few).upto(4)  # 4 examples each, below n = 5
    mixed = LearningSets([*small.sets, *cut.subset(sets.ids[3:]).sets])
    estimated: list[tuple[str, ...]] = []
    vectors = PairEstimator.vectors

    def spy(self, a, b):  # type: ignore[no-untyped-def]
        estimated.append(a.members + b.members)
        return vectors(self, a, b)

    batch = PairEstimator._estimate_batch

    def spy_batch(self, pairs):  # type: ignore[no-untyped-def]
        estimated.extend(a.members + b.members for a, b in pairs)
        return batch(self, pairs)

    monkeypatch.setattr(PairEstimator, "vectors", spy)
    monkeypatch.setattr(PairEstimator, "_estimate_batch", spy_batch)  # the batched path
    record = erm.merge(mixed, make("nbc"), n=5, fit_models=False).record
    assert estimated and not any(set(m) & set(few) for m in estimated)
    with_few = [e for e in record.evaluations if {e.i, e.j} & set(few)]
    assert with_few and all(e.failed == FAILED_MIN_EXAMPLES and not e.errors for e in with_few)
    assert all([o] in record.groups for o in few)


def test_memory_bounded_search_gives_the_literal_record() -> None:
    cut = _sets(30, 10).upto(10)
    nbc = make("nbc")
    literal = erm.merge(cut, nbc, cache=False, fit_models=False).record
    full = erm.merge(cut, nbc, fit_models=False).record
    bounded = erm.merge(cut, nbc, fit_models=False, vectors=False).record
    assert len(bounded.merges) > 3 and len(bounded.evaluations) > 435
    assert bounded.to_dict() == literal.to_dict() == full.to_dict()
    assert all(e.vectors == {} for e in bounded.evaluations)
    assert all(e.errors for e in bounded.evaluations if e.failed != FAILED_MIN_EXAMPLES)


def test_search_progress_fires(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    cut = _sets(30, 10).upto(10)
    calls: list[tuple[int, int]] = []
    monkeypatch.setattr(erm, "PROGRESS_EVERY", 100)
    record = erm.merge(
        cut, make("nbc"), fit_models=False, vectors=False, progress=lambda *a: calls.append(a)
    ).record
    every = [c for c in calls if c[0] % 100 == 0]
    assert [c[0] for c in every[:4]] == [100, 200, 300, 400]  # before the first merge
    merges = sorted({m for _, m in calls if m})
    assert merges == list(range(1, len(record.merges) + 1))
    assert calls[-1] == (len(record.evaluations), len(record.merges))
    # through the pipeline (what the CLI's progress bar shows), one slice at a time
    log = write_csv(tmp_path / "many.csv", objects=30, actions=10)
    seen: list[tuple[int, int]] = []
    pipeline.analyze(
        log, "nbc", strategies=["ERM"], slices=[10], search_progress=lambda *a: seen.append(a)
    )
    assert seen and seen[-1][1] > 0


def test_pair_search_over_too_many_objects_is_refused() -> None:
    sets = _sets(12, 10)
    with pytest.raises(InputError, match=r"12 objects have at least n = 5 examples by action 10"):
        analysis.check_pair_search(sets, 5, [5, 10], 11)
    analysis.check_pair_search(sets, 5, [5, 10], 12)
    analysis.check_pair_search(sets, 5, [5, 10], None)
    # objects below n do not count: by action 4 every set has 4 examples
    analysis.check_pair_search(sets, 5, [4], 1)


def test_pipeline_default_is_the_documented_limit() -> None:
    from ermtrace.config import MAX_OBJECTS, AnalysisConfig

    assert AnalysisConfig().max_objects == MAX_OBJECTS == 200
    with pytest.raises(InputError, match="max_objects"):
        AnalysisConfig(max_objects=1)


def test_cli_refuses_and_names_the_log(tmp_path: Path) -> None:
    log = write_csv(tmp_path / "many.csv", objects=12, actions=10)
    done = run(
        "analyze", str(log), "--learner", "nbc", "--max-objects", "5", "-o", str(tmp_path / "r")
    )
    assert done.returncode == 2
    assert done.stderr.startswith(f"error: {log}: 12 objects have at least n = 5 examples")
    assert "--max-objects 12" in done.stderr and not (tmp_path / "r").exists()
    done = run(
        "analyze",
        str(log),
        "--learner",
        "nbc",
        "--max-objects",
        "12",
        "-q",
        "-o",
        str(tmp_path / "r"),
    )
    assert done.returncode == 0, done.stderr


def test_pair_record_over_too_many_objects_in_all_is_refused() -> None:
    """Objects below n are not searched but every pair of them is recorded: 1,008 objects
    of one sample each (issue 21's MCAP with 1,000 extra channels) never finished."""
    many = _sets(analysis.RECORDED_OBJECTS + 1, 1)
    with pytest.raises(InputError, match=r"ERM records each of their [\d,]+ pairs per slice"):
        analysis.check_pair_search(many, 5, [1], 200)
    analysis.check_pair_search(many, 5, [1], analysis.RECORDED_OBJECTS)  # twice it: allowed
    analysis.check_pair_search(many, 5, [1], None)
