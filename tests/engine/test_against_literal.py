"""Property tests: the engine equals a literal, slow implementation of the spec."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from sklearn.naive_bayes import GaussianNB
from sklearn.tree import DecisionTreeClassifier

from ermtrace.engine import erm
from ermtrace.engine.gloo import KFoldCV, Runtime, gloo
from ermtrace.engine.pairs import KEYS, PairEstimator
from ermtrace.learners.sklearn_adapter import SklearnAdapter

from . import literal
from .helpers import CountingNominal, grouped_sets

LEARNERS = {
    "tree": lambda: SklearnAdapter(DecisionTreeClassifier(random_state=0)),
    "gnb": lambda: SklearnAdapter(GaussianNB()),
    "counting": lambda: CountingNominal(),
}


def assert_records_equal(record, lit_evals, lit_merges, lit_groups):
    """The engine's record is the literal one, except that the literal records each pair
    of an object below n as failed ``min_examples`` and the engine lists that object
    once in ``below_n`` instead (and evaluates the other pairs in the same order)."""
    below = {o: s for o, s in record.sizes.items() if s < max(record.n, 1)}
    assert record.below_n == below
    dropped = [lv for lv in lit_evals if lv["failed"] == "min_examples"]
    assert all(set(lv["pair"]) & set(below) for lv in dropped)
    lit_evals = [lv for lv in lit_evals if lv["failed"] != "min_examples"]
    assert record.groups == lit_groups
    assert [(m.pair, m.merged) for m in record.merges] == lit_merges
    assert len(record.evaluations) == len(lit_evals)
    for ev, lv in zip(record.evaluations, lit_evals, strict=True):
        assert ev.pair == lv["pair"]
        assert ev.failed == lv["failed"]
        if lv["vectors"] is None:
            assert ev.vectors == {}
            continue
        for k in KEYS:
            np.testing.assert_allclose(ev.vectors[k], lv["vectors"][k], rtol=0, atol=1e-12)
            assert ev.errors[k] == pytest.approx(lv["errors"][k], abs=1e-12)
        assert ev.er == pytest.approx(lv["er"], abs=1e-12)
        assert ev.p_i == pytest.approx(lv["p_i"], abs=1e-9)
        assert ev.p_j == pytest.approx(lv["p_j"], abs=1e-9)


MERGEABLE = grouped_sets(min_objects=3, min_size=4, rules=("rule", "rule", "rule", "random"))


@pytest.mark.slow
@pytest.mark.parametrize(
    "name",
    # the counting learner in make test; the real learners in make test-long and CI
    [n if n == "counting" else pytest.param(n, marks=pytest.mark.long) for n in sorted(LEARNERS)],
)
@settings(max_examples=15)
@given(sets=st.one_of(grouped_sets(), MERGEABLE), n=st.sampled_from([1, 2, 3, 5]))
def test_merge_record_equals_literal(name, sets, n):
    learner = LEARNERS[name]()
    before = CountingNominal.loo_calls
    result = erm.merge(sets, learner, n=n)
    lit = literal.merge(learner, sets, n)
    assert_records_equal(result.record, *lit)
    if name == "counting":
        mixed = any(
            e.vectors and len({v for o in e.members_i + e.members_j for v in sets[o].y}) > 1
            for e in result.record.evaluations
        )
        if mixed:  # a merged set with two classes: its LOO went through loo_proba
            assert CountingNominal.loo_calls > before


@pytest.mark.parametrize("name", sorted(LEARNERS))
@settings(max_examples=15)
@given(sets=grouped_sets(max_objects=3, min_size=0, max_size=8))
def test_uncached_path_equals_cached(name, sets):
    learner = LEARNERS[name]()
    a = erm.merge(sets, learner, n=2, cache=True).record
    b = erm.merge(sets, learner, n=2, cache=False).record
    assert a.groups == b.groups
    assert [m.pair for m in a.merges] == [m.pair for m in b.merges]
    for x, y in zip(a.evaluations, b.evaluations, strict=True):
        assert x.pair == y.pair and x.failed == y.failed
        for k in x.vectors:
            np.testing.assert_allclose(x.vectors[k], y.vectors[k], rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", sorted(LEARNERS))
@settings(max_examples=20)
@given(sets=grouped_sets(max_objects=3, max_size=8), data=st.data())
def test_gloo_function_equals_definition(name, sets, data):
    """gloo(A, learn, test) on arbitrary combinations of sets, shared or disjoint."""
    learner = LEARNERS[name]()
    ids = sets.ids
    learn_ids = data.draw(st.lists(st.sampled_from(ids), unique=True, max_size=len(ids)))
    test_ids = data.draw(st.lists(st.sampled_from(ids), unique=True, min_size=1, max_size=len(ids)))
    learn = [sets[o] for o in learn_ids]
    test = [sets[o] for o in test_ids]
    got = gloo(learner, learn, test, classes=sets.classes).errors
    L = [e for s in learn for e in literal.examples_of(s)]
    T = [e for s in test for e in literal.examples_of(s)]
    want = literal.gloo(learner, L, T, list(sets.classes))
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)


@settings(max_examples=15)
@given(
    sets=grouped_sets(max_objects=2, min_size=1, max_size=9),
    k=st.integers(2, 4),
    seed=st.integers(0, 3),
)
def test_kfold_equals_its_definition(sets, k, seed):
    """K-fold option: for x in learn, the model is A(learn minus x's fold)."""
    learner = SklearnAdapter(DecisionTreeClassifier(random_state=0))
    cv = KFoldCV(k, seed)
    learn = list(sets.sets)
    got = gloo(learner, learn, learn, classes=sets.classes, cv=cv).errors
    folds = {}
    for s in learn:
        for p, f in enumerate(cv.folds(s.object_id, len(s))):
            folds[(s.object_id, p)] = f
    L = [e for s in learn for e in literal.examples_of(s)]
    want = []
    for x in L:
        model = literal.build(
            learner, [e for e in L if folds[e.key] != folds[x.key]], list(sets.classes)
        )
        want.append(literal.error(model, x))
    np.testing.assert_allclose(got, np.array(want), rtol=0, atol=1e-12)
    # and a merged pair's K-fold LOO keeps each example's fold
    pe = PairEstimator(sets, learner, n=1, cv=cv)
    if len(sets) == 2:
        a, b = (pe.originals[o] for o in sets.ids)
        m = pe.merged(a, b)
        np.testing.assert_allclose(pe.loo(m), got, rtol=0, atol=1e-12)


@settings(max_examples=20)
@given(sets=grouped_sets(max_objects=1, min_size=0, max_size=10))
def test_fast_loo_equals_refit(sets):
    s = sets.sets[0]
    rt = Runtime(CountingNominal(), sets.classes)
    yi = rt.class_index(s.y)
    fast = rt.loo_errors(s.X, s.y, yi)
    L = literal.examples_of(s)
    want = literal.gloo(CountingNominal(), L, L, list(sets.classes))
    np.testing.assert_allclose(fast, want, rtol=0, atol=1e-12)
