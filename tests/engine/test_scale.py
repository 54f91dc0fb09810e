"""Scale guards of ERM's pair search: objects below n never reach an estimation, a
search over more than ``max_objects`` objects is refused before it starts, the
memory-bounded search (no error vectors kept) decides as the literal one, and a long
search reports its progress."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

from bench._scale import observations, write_csv
from ermtrace import analysis, pipeline
from ermtrace.engine import erm
from ermtrace.engine.pairs import FAILED_MIN_EXAMPLES, PairEstimator
from ermtrace.errors import InputError
from ermtrace.learners import make
from ermtrace.learningsets import LearningSets
from ermtrace.report import schema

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

    def spy_batch(self, pairs, out, rows):  # type: ignore[no-untyped-def]
        estimated.extend(a.members + b.members for a, b in pairs)
        return batch(self, pairs, out, rows)

    monkeypatch.setattr(PairEstimator, "vectors", spy)
    monkeypatch.setattr(PairEstimator, "_estimate_batch", spy_batch)  # the batched path
    record = erm.merge(mixed, make("nbc"), n=5, fit_models=False).record
    assert estimated and not any(set(m) & set(few) for m in estimated)
    # listed once each, in no pair (they were one failed min_examples pair per other object)
    assert not [e for e in record.evaluations if {e.i, e.j} & set(few)]
    assert record.below_n == dict.fromkeys(few, 4)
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

    assert AnalysisConfig().max_objects == MAX_OBJECTS == 400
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


def _with_transients(objects: int, actions: int, transients: int) -> pd.DataFrame:
    """``objects`` seen at every step and ``transients`` more seen at steps 0 and 1 only
    (one example each), as a tracker's short-lived tracks or issue 21's MCAP with 1,000
    one-message channels."""
    table = observations(objects + transients, actions, seed=2)
    names = list(dict.fromkeys(table["object"]))  # boxes, then the moving objects
    half = objects // 2
    short = set(names[half : half + transients])
    return table[~table["object"].isin(short) | (table["step"] <= 1)].reset_index(drop=True)


def test_objects_below_n_are_listed_once_not_paired() -> None:
    """1,000 objects below n made 499,500 failed pair records per slice (and more per
    merge); each is now one entry of ``below_n``, and the search over the others is the
    same, pair for pair, as without them."""
    table = _with_transients(12, 20, 1000)
    sets = LearningSets.from_observations(table).upto(20)
    few = [o for o, size in sets.sizes().items() if size < 5]
    assert len(few) == 1000
    mixed = erm.merge(sets, make("nbc"), fit_models=False, vectors=False).record
    alone = erm.merge(
        sets.subset([o for o in sets.ids if o not in few]),
        make("nbc"),
        fit_models=False,
        vectors=False,
    ).record
    assert mixed.below_n == dict.fromkeys(few, 1) and alone.below_n == {}
    assert len(mixed.merges) > 2 and len(mixed.evaluations) < 12 * 12
    assert [e.to_dict() for e in mixed.evaluations] == [e.to_dict() for e in alone.evaluations]
    assert [m.to_dict() for m in mixed.merges] == [m.to_dict() for m in alone.merges]
    assert sorted(mixed.groups) == sorted([*alone.groups, *([o] for o in few)])
    assert erm.MergeRecord.from_dict(mixed.to_dict()) == mixed


def test_objects_below_n_do_not_count_against_any_limit() -> None:
    """The stopgap that refused more than 400 objects in all (their pairs were all
    recorded) is gone: only the objects that enter the search count."""
    many = _sets(1001, 1)  # one example each
    analysis.check_pair_search(many, 5, [1], 200)
    analysis.check_pair_search(many, 1, [1], 1001)
    with pytest.raises(InputError, match=r"1,001 objects have at least n = 1 examples"):
        analysis.check_pair_search(many, 1, [1], 1000)


def test_a_log_of_a_thousand_short_tracks_is_analysed_with_a_small_report(
    tmp_path: Path,
) -> None:
    """End to end: 12 objects and 1,000 one-example tracks (refused before, over 400
    objects in all); report.json lists the short tracks once per ERM slice, pairs.parquet
    holds only the searched pairs, and the page says how many were below n."""
    log = tmp_path / "transients.csv"
    _with_transients(12, 20, 1000).to_csv(log, index=False)
    out = tmp_path / "r"
    result = pipeline.analyze(log, "nbc", strategies=["ERM"], slices=[10, 20])
    result.write(out)
    data = json.loads((out / "report.json").read_text())
    records = [s["merge_record"] for s in data["slices"] if s["strategy"] == "ERM"]
    assert len(records) == 2
    for record in records:
        assert len(record["below_n"]) == 1000 and set(record["below_n"].values()) == {1}
        assert record["outcomes"]["min_examples"] == 0
    pairs = result.pairs
    assert len(pairs) == sum(r["evaluated"] for r in records) <= 2 * 11 * 11
    assert not (pairs["decision"] == FAILED_MIN_EXAMPLES).any()
    assert not set(pairs["object_i"]) & set(records[0]["below_n"])
    html = (out / "report.html").read_text()
    assert "1000 objects below n = 5 examples, in no pair" in html
    assert "and 950 more (report.json" in html  # the page names the first 50 of each slice
    assert (out / "report.json").stat().st_size < 1_000_000
    schema.validate(data)
    again = pipeline.Analysis.read(out)
    assert again.results[-1].merge_record is not None
    assert again.results[-1].merge_record.below_n == records[-1]["below_n"]
    table = again.below_n
    assert len(table) == 2000 and set(table["actions"]) == {10, 20}
    assert (
        table[table["actions"] == 20].set_index("object")["examples"].to_dict()
        == (records[-1]["below_n"])
    )


def test_the_default_limit_refuses_one_object_more(tmp_path: Path) -> None:
    from ermtrace.config import MAX_OBJECTS

    log = write_csv(tmp_path / "many.csv", objects=MAX_OBJECTS + 1, actions=5)
    done = run("analyze", str(log), "--learner", "nbc", "-q", "-o", str(tmp_path / "r"))
    assert done.returncode == 2 and not (tmp_path / "r").exists()
    assert f"{MAX_OBJECTS + 1} objects have at least n = 5 examples by action 5" in done.stderr
    assert f"limit: {MAX_OBJECTS} objects (raise it with --max-objects {MAX_OBJECTS + 1}" in (
        done.stderr
    )
    analysis.check_pair_search(_sets(MAX_OBJECTS, 5), 5, [5], MAX_OBJECTS)  # the limit runs


def test_the_first_round_is_evaluated_in_chunks(monkeypatch: pytest.MonkeyPatch) -> None:
    """The k(k-1)/2 first-round pairs go to the estimator a chunk at a time (so that a
    sink holds no round of estimates at once): the same record as one call."""
    cut = _sets(30, 10).upto(10)
    whole = erm.merge(cut, make("nbc"), fit_models=False, vectors=False).record
    calls: list[int] = []
    many = PairEstimator.estimate_batch

    def spy(self, pairs):  # type: ignore[no-untyped-def]
        calls.append(len(pairs))
        return many(self, pairs)

    monkeypatch.setattr(erm, "FIRST_ROUND_CHUNK", 50)
    monkeypatch.setattr(PairEstimator, "estimate_batch", spy)
    chunked = erm.merge(cut, make("nbc"), fit_models=False, vectors=False).record
    assert calls[:9] == [50] * 8 + [35] and max(calls) <= 50  # 435 pairs of 30 objects
    assert chunked.to_dict() == whole.to_dict()
