"""ERM's pair search many pairs per call and over workers: the same numbers, bit for bit.

- the batched path (``PairEstimator.estimate_many``, nbc's ``loo_own_many`` and model
  table, ``engine/pairstats.py``) against the per-pair path on random sets (hypothesis);
- numpy's pairwise sum reproduced by ``pairstats.pairwise_sum``;
- ``erm.merge(workers=...)`` on local processes and on a Dask cluster against one
  worker, and the sets shipped once per worker (counted);
- ``ERMClassifier(n_jobs=2)`` against ``n_jobs=1`` for ERM and Split.
"""

from __future__ import annotations

import itertools
import json

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ermtrace.engine import erm, pairs
from ermtrace.engine.pairstats import pairwise_sum
from ermtrace.engine.search import PairWorkers, runs
from ermtrace.learners import make_for_engine
from ermtrace.learningsets import LearningSets


def _sets(
    seed: int, objects: int, rows: int, classes: int = 2, missing: float = 0.0
) -> LearningSets:
    """Random robot-like sets; ``missing``: the share of dist, ang and action values
    left out (NaN), as a table with missing values has them."""
    rng = np.random.default_rng(seed)
    frames = []
    for k in range(objects):
        n = int(rng.integers(1, rows + 1))
        labels = np.array(["a", "b", "c"][:classes], dtype=object)
        frames.append(
            pd.DataFrame(
                {
                    "object": f"o{k}",
                    "step": np.arange(n),
                    # coarse values: ties, repeated values, single-class objects
                    "dist": np.round(rng.uniform(0.0, 2.0, n), int(rng.integers(0, 3))),
                    "ang": np.round(rng.uniform(-180.0, 180.0, n), 0),
                    "action": rng.choice(np.array(["left", "straight", "right"]), n),
                    "label": rng.choice(labels[: int(rng.integers(1, classes + 1))], n),
                }
            )
        )
    table = pd.concat(frames, ignore_index=True)
    table["action"] = pd.Categorical(table["action"], categories=["left", "right", "straight"])
    if missing:
        for col in ("dist", "ang", "action"):
            table.loc[rng.random(len(table)) < missing, col] = np.nan
    sets = LearningSets.from_table(table)
    sets.encode()
    return sets


def _record(result: erm.ERMResult) -> str:
    return json.dumps(result.record.to_dict(), sort_keys=True)


@settings(max_examples=25, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    objects=st.integers(2, 9),
    rows=st.integers(2, 40),
    classes=st.integers(2, 3),
    n=st.integers(1, 6),
    missing=st.sampled_from([0.0, 0.25]),
)
def test_batched_pairs_equal_per_pair_evaluation(
    seed: int, objects: int, rows: int, classes: int, n: int, missing: float
) -> None:
    sets = _sets(seed, objects, rows, classes, missing)
    nbc = make_for_engine("nbc")
    batched = pairs.PairEstimator(sets, nbc, n=n)
    single = pairs.PairEstimator(sets, nbc, n=n)
    single.batched = False
    assert batched.batched
    blocks = [batched.originals[o] for o in sets.ids]
    twins = [single.originals[o] for o in sets.ids]
    # merged objects too: the first two and the last two joined
    if len(blocks) >= 4:
        blocks.append(batched.merged(blocks[0], blocks[1]))
        blocks.append(batched.merged(blocks[-2], blocks[2]))
        twins.append(single.merged(twins[0], twins[1]))
        twins.append(single.merged(twins[-2], twins[2]))
    ab = [(blocks[x], blocks[z]) for x in range(len(blocks)) for z in range(x + 1, len(blocks))]
    tw = [(twins[x], twins[z]) for x in range(len(twins)) for z in range(x + 1, len(twins))]
    got = batched.estimate_many(ab)
    want = [single.estimate(a, b) for a, b in tw]
    assert [e.to_dict() for e in got] == [e.to_dict() for e in want]
    for g, w in zip(got, want, strict=True):
        assert g.vectors.keys() == w.vectors.keys()
        for key in w.vectors:
            assert np.array_equal(g.vectors[key], w.vectors[key])
        assert (g.er, g.p_i, g.p_j) == (w.er, w.p_i, w.p_j) or g.failed == w.failed


def test_whole_runs_equal_the_per_pair_path(monkeypatch: pytest.MonkeyPatch) -> None:
    sets = _sets(3, 14, 30)
    nbc = make_for_engine("nbc")
    batched = erm.merge(sets, nbc, vectors=False, fit_models=False)
    monkeypatch.setattr(pairs, "supports_many", lambda learner: False)
    single = erm.merge(sets, nbc, vectors=False, fit_models=False)
    assert batched.record.merges, "the case should merge something"
    assert _record(batched) == _record(single)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(0.0, 1.0), max_size=3000), st.integers(0, 20))
def test_pairwise_sum_is_numpys(values: list[float], lo: int) -> None:
    a = np.array(values, dtype=np.float64)
    lo = min(lo, len(a))
    assert pairwise_sum(a, lo, len(a) - lo) == np.add.reduce(a[lo:])


def test_pairwise_sum_on_long_vectors() -> None:
    rng = np.random.default_rng(0)
    for n in (129, 1000, 8191, 8192, 8193, 50_000, 200_003):
        a = rng.random(n) ** 3
        assert pairwise_sum(a, 0, n) == np.add.reduce(a)


def test_runs_cover_the_pairs_in_order() -> None:
    costs = [1000 * k for k in range(1, 200)]
    spans = runs(costs, 8)
    assert spans[0][0] == 0 and spans[-1][1] == len(costs)
    assert all(a[1] == b[0] for a, b in itertools.pairwise(spans))
    assert len(spans) == 8
    assert runs([5] * 3, 8) == [(0, 3)]  # too little work to cut


@pytest.mark.slow
def test_local_workers_give_the_same_record_and_get_the_sets_once() -> None:
    sets = _sets(5, 16, 30)
    nbc = make_for_engine("nbc")
    one = erm.merge(sets.upto(20), nbc, vectors=False, fit_models=False)
    whole = erm.merge(sets, nbc, vectors=False, fit_models=False)
    with PairWorkers.local(sets, nbc, 2) as workers:
        spread = erm.merge(sets.upto(20), nbc, vectors=False, fit_models=False, workers=workers)
        spread_whole = erm.merge(sets, nbc, vectors=False, fit_models=False, workers=workers)
        tasks = workers.tasks
        transfers = workers.transfers()
    assert _record(spread) == _record(one)
    assert _record(spread_whole) == _record(whole)
    assert tasks > 2  # several runs of pairs, on the workers
    # each worker unpickled the sets once, whatever the number of tasks and slices
    assert transfers and set(transfers.values()) == {1}


@pytest.mark.slow
def test_dask_workers_give_the_same_record_and_get_the_sets_once() -> None:
    import distributed  # the "cluster" extra, part of the dev install: fail, never skip

    sets = _sets(7, 12, 25)
    nbc = make_for_engine("nbc")
    one = erm.merge(sets, nbc, vectors=False, fit_models=False)
    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster,
        PairWorkers.dask(cluster.scheduler_address, sets, nbc) as workers,
    ):
        spread = erm.merge(sets, nbc, vectors=False, fit_models=False, workers=workers)
        again = erm.merge(sets, nbc, vectors=False, fit_models=False, workers=workers)
        tasks = workers.tasks
        transfers = workers.transfers()
    assert _record(spread) == _record(one) == _record(again)
    # every worker has the sets, sent once with the cluster's broadcast, not per task;
    # Dask may deserialize its copy once more when it moves data under load
    assert len(transfers) == 2 and set(transfers.values()) <= {1, 2}
    assert tasks > 2 * sum(transfers.values())


@pytest.mark.slow
@pytest.mark.parametrize("strategy", ["erm", "split"])
def test_classifier_n_jobs_gives_the_same_groups_and_predictions(strategy: str) -> None:
    from sklearn.naive_bayes import GaussianNB

    from ermtrace import ERMClassifier

    rng = np.random.default_rng(1)
    groups = np.repeat(np.arange(10), 30)
    X = rng.normal(size=(len(groups), 3))
    flip = np.isin(groups, [0, 1, 2, 3])
    y = np.where((X[:, 0] > 0) ^ flip, 1, 0)
    seen = []
    one = ERMClassifier(GaussianNB(), strategy=strategy).fit(X, y, groups=groups)
    two = ERMClassifier(
        GaussianNB(), strategy=strategy, n_jobs=2, progress=lambda *a: seen.append(a)
    ).fit(X, y, groups=groups)
    assert two.groups_ == one.groups_
    assert json.dumps(two.record_.to_dict(), sort_keys=True) == json.dumps(
        one.record_.to_dict(), sort_keys=True
    )
    X_new = rng.normal(size=(40, 3))
    g_new = rng.integers(0, 10, 40)
    assert np.array_equal(two.predict_proba(X_new, g_new), one.predict_proba(X_new, g_new))
    assert np.array_equal(two.predict(X_new, g_new), one.predict(X_new, g_new))
    assert seen, "progress was called"


@pytest.mark.slow
def test_analysis_with_jobs_spreads_the_pair_search_and_reports_alike(tmp_path) -> None:
    import ermtrace
    from bench._scale import write_csv

    log = write_csv(tmp_path / "s12.csv", 12, 20)
    one = ermtrace.analyze(log, "nbc")
    calls: list[tuple[int, int]] = []
    slices: list[tuple[int, int]] = []
    two = ermtrace.analyze(
        log,
        "nbc",
        jobs=2,
        search_progress=lambda *a: calls.append(a),
        progress=lambda *a: slices.append(a),
    )
    assert [s.to_dict() for s in two.results] == [s.to_dict() for s in one.results]
    assert two.curves.equals(one.curves)
    # the slices ran one by one, each pair search on the workers, followed as with one job
    assert slices == [(k, 4) for k in range(1, 5)]
    assert calls and calls[-1][1] > 0


@pytest.mark.slow
def test_compare_with_jobs_gives_the_same_erm_and_split_records(tmp_path) -> None:
    import ermtrace
    from bench._scale import write_csv

    log = write_csv(tmp_path / "s10.csv", 10, 15)
    one = ermtrace.compare(log, "nbc")
    two = ermtrace.compare(log, "nbc", jobs=2)
    assert {s.strategy for s in two.results} >= {"ERM", "Split"}
    assert [s.to_dict() for s in two.results] == [s.to_dict() for s in one.results]


def test_a_pair_estimate_comes_back_from_a_worker_as_it_went() -> None:
    """``PairEstimate``'s compact pickling (workers send back every pair) keeps every
    field, the errors' order and vectors, for full, partial and empty error sets."""
    import dataclasses
    import pickle

    full = dict(zip(pairs.KEYS, (0.1 * k for k in range(9)), strict=True))
    cases = [
        pairs.PairEstimate(
            "M(a,b)", "c", ("a", "b"), ("c",), 10, 5, full, er=0.01, p_i=0.3, p_j=0.2, passed=True
        ),
        pairs.PairEstimate("a", "b", ("a",), ("b",), 3, 4, failed="min_examples"),
        pairs.PairEstimate(
            "a",
            "b",
            ("a",),
            ("b",),
            3,
            4,
            {("i", "i"): 0.5},
            {("i", "i"): np.zeros(3)},
            er=-0.2,
            failed="er",
        ),
        pairs.PairEstimate("a", "b", ("a",), ("b",), 3, 4, dict(reversed(full.items()))),
    ]
    for sent in cases:
        got = pickle.loads(pickle.dumps(sent, protocol=pickle.HIGHEST_PROTOCOL))
        for f in dataclasses.fields(sent):
            assert repr(getattr(got, f.name)) == repr(getattr(sent, f.name)), f.name
        assert list(got.errors.items()) == list(sent.errors.items())
