"""Hand-made cases from the paper and the spec's defined behaviours."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from sklearn.linear_model import LogisticRegression
from sklearn.tree import DecisionTreeClassifier

from ermtrace.engine import erm
from ermtrace.engine.gloo import ConstantModel, Runtime, gloo
from ermtrace.engine.pairs import (
    FAILED_MIN_EXAMPLES,
    PairEstimator,
    estimate_pair,
    one_sided_paired_p,
)
from ermtrace.learners.sklearn_adapter import SklearnAdapter
from ermtrace.learningsets import LearningSets

from .helpers import make_set, threshold_sets


def tree():
    return SklearnAdapter(DecisionTreeClassifier(random_state=0))


def rule(n, seed, theta=0.5):
    x = np.random.default_rng(seed).uniform(0, 1, n)
    return x, np.where(x > theta, "+", "-")


def noise(n, seed):
    r = np.random.default_rng(seed)
    return r.uniform(0, 1, n), r.choice(["+", "-"], n)


def test_fig9_two_halves_of_a_threshold_are_merged_though_er_is_zero():
    """Paper Fig. 9: o_i holds the examples left of theta, o_j those right of it.
    Each set alone is predicted perfectly (one class), so ER = 0: ER alone barely
    favours the merge; the complement inequalities and the t-tests make it."""
    sets = threshold_sets(
        [
            ("oi", [0.05, 0.15, 0.25, 0.35, 0.45], ["-"] * 5),
            ("oj", [0.55, 0.65, 0.75, 0.85, 0.95], ["+"] * 5),
        ]
    )
    result = erm.merge(sets, tree())
    ev = result.record.evaluations[0]
    assert ev.er == pytest.approx(0.0, abs=1e-12)
    assert ev.errors["M", "M"] == 0.0
    assert ev.errors["i", "M"] == ev.errors["j", "M"] == 0.5  # each model fails on the other half
    assert ev.p_i < 0.01 and ev.p_j < 0.01
    assert ev.passed
    assert result.groups == [["oi", "oj"]]
    assert result.record.merge_tree() == [("oi", "oj", "M(oi,oj)")]
    # the merged model knows the threshold
    model = result.models["M(oi,oj)"]
    X = pd.DataFrame(
        {
            "dist": [0.1, 0.9],
            "ang": [0.0, 0.0],
            "action": pd.Categorical(["straight"] * 2, dtype=sets["oi"].X["action"].dtype),
        }
    )
    assert list(model.predict(X)) == ["-", "+"]


def test_two_objects_with_one_rule_and_a_random_one():
    sets = threshold_sets([("A", *rule(40, 1)), ("B", *rule(40, 2)), ("C", *noise(40, 3))])
    rec = erm.merge(sets, tree()).record
    assert rec.groups == [["A", "B"], ["C"]]
    failed = {e.pair: e.failed for e in rec.evaluations}
    assert failed[("A", "C")] == "er" and failed[("B", "C")] == "er"
    assert failed[("C", "M(A,B)")] == "er"


@pytest.mark.long  # make test-long and CI (.ci/run); make test leaves it out
@pytest.mark.slow
def test_three_groups_two_share_a_rule_one_is_random():
    """Groups a*, b* follow the same rule, c* are random labels: with 60 examples
    each, ERM pools a* and b* and keeps the random objects apart."""
    specs = [
        ("a1", *rule(60, 1)),
        ("a2", *rule(60, 2)),
        ("b1", *rule(60, 3)),
        ("b2", *rule(60, 4)),
        ("c1", *noise(60, 5)),
        ("c2", *noise(60, 6)),
    ]
    rec = erm.merge(threshold_sets(specs), tree()).record
    assert ["a1", "a2", "b1", "b2"] in rec.groups
    assert all(len(g) == 1 for g in rec.groups if g[0].startswith("c"))


def test_n_threshold():
    x1, y1 = rule(4, 1)
    x2, y2 = rule(12, 2)
    # make sure both classes are present in the small set
    y1 = np.array(["-", "+", "-", "+"])
    x1 = np.array([0.1, 0.9, 0.2, 0.8])
    sets = threshold_sets([("small", x1, y1), ("big", x2, y2)])
    rec5 = erm.merge(sets, tree(), n=5).record
    assert rec5.groups == [["small"], ["big"]]
    assert rec5.evaluations == [] and rec5.below_n == {"small": 4}  # in no pair
    rec4 = erm.merge(sets, tree(), n=4).record
    assert rec4.evaluations[0].failed is None
    assert rec4.groups == [["small", "big"]]


def test_single_object():
    sets = threshold_sets([("only", *rule(10, 1))])
    result = erm.merge(sets, tree())
    assert result.record.evaluations == [] and result.record.merges == []
    assert result.groups == [["only"]] and list(result.models) == ["only"]
    json_ready = result.record.to_dict()
    assert json_ready["groups"] == [["only"]] and json_ready["merges"] == []


def test_no_objects():
    result = erm.merge(LearningSets([], classes=["+", "-"]), tree())
    assert result.groups == [] and result.models == {}


# --- defined behaviour ---------------------------------------------------------


def test_single_class_sets_with_a_learner_that_refuses_them():
    """LogisticRegression refuses one class; the engine's rule applies instead."""
    learner = SklearnAdapter(LogisticRegression())
    s = make_set("one", [1.0, 2.0, 3.0], [0.0, 1.0, 2.0], ["left"] * 3, ["+"] * 3)
    r = Runtime(learner, ["+", "-"])
    assert np.array_equal(r.loo_errors(s.X, s.y, r.class_index(s.y)), np.zeros(3))
    model = r.fit(r.prepare(s.X), s.y)
    assert isinstance(model, ConstantModel)
    other = make_set("two", [1.0], [0.0], ["left"], ["-"])
    assert gloo(learner, [s], [other], classes=["+", "-"]).errors.tolist() == [1.0]
    # a two-class set where one example is alone in its class: its reduced set is single-class
    t = make_set("t", [1.0, 2.0, 3.0], [0.0, 1.0, 2.0], ["left"] * 3, ["+", "+", "-"])
    e = r.loo_errors(r.prepare(t.X), t.y, r.class_index(t.y))
    assert e[2] == 1.0
    # one example: leaving it out leaves nothing -> uniform
    u = make_set("u", [1.0], [0.0], ["left"], ["+"])
    assert r.loo_errors(u.X, u.y, r.class_index(u.y)).tolist() == [0.5]
    # and ERM runs with such sets
    sets = LearningSets([s, t], classes=["+", "-"])
    rec = erm.merge(sets, learner, n=3).record
    assert len(rec.evaluations) == 1


def test_empty_training_set_is_uniform_over_problem_classes():
    r = Runtime(tree(), ["a", "b", "c", "d"])
    model = r.fit(np.zeros((0, 3)), np.array([], dtype=object))
    assert isinstance(model, ConstantModel)
    assert model.predict_proba(np.zeros((2, 3))).tolist() == [[0.25] * 4] * 2


def test_sets_smaller_than_n_fail_criterion_1_without_estimation():
    sets = threshold_sets([("a", *rule(3, 1)), ("b", *rule(30, 2)), ("c", *rule(30, 3))])
    rec = erm.merge(sets, tree(), n=5).record
    # every pair of "a" would fail criterion 1: it is listed once and paired with no one
    assert rec.below_n == {"a": 3}
    assert [e.pair for e in rec.evaluations] == [("b", "c")]
    assert ["a"] in rec.groups
    # the pair estimator itself still answers such a pair without estimating it
    est = PairEstimator(sets, tree(), n=5)
    pair = est.estimate(est.originals["a"], est.originals["b"])
    assert pair.failed == FAILED_MIN_EXAMPLES and pair.vectors == {} and pair.p_i is None


def test_zero_variance_t_tests():
    a = np.array([0.0, 0.5, 1.0])
    assert one_sided_paired_p(a, a) == 1.0  # no difference: H0 not rejected
    assert one_sided_paired_p(a - 0.25, a) == 0.0  # merged always better by the same amount
    assert one_sided_paired_p(a + 0.25, a) == 1.0  # merged always worse
    assert one_sided_paired_p(a + 1e-13, a) == 1.0  # below 1e-12: no difference
    # and the ordinary case agrees with scipy's paired test
    from scipy import stats

    b = np.array([0.2, 0.1, 0.9, 0.4])
    c = np.array([0.5, 0.3, 0.8, 0.9])
    assert one_sided_paired_p(b, c) == pytest.approx(
        stats.ttest_rel(b, c, alternative="less").pvalue, abs=1e-12
    )


def test_zero_variance_pair_estimate():
    """Identical objects predicted perfectly: every difference is 0, so p = 1."""
    xs = [0.1, 0.2, 0.8, 0.9, 0.15, 0.85]
    ys = ["-", "-", "+", "+", "-", "+"]
    sets = threshold_sets([("a", xs, ys), ("b", xs, ys)])
    est = estimate_pair(sets, "a", "b", tree(), n=5)
    assert est.p_i == 1.0 and est.p_j == 1.0
    assert est.passed  # ties pass with the tolerance
    assert erm.merge(sets, tree()).groups == [["a", "b"]]


def test_tie_rule_prefers_smaller_min_p_then_member_ids():
    from ermtrace.engine.erm import select
    from ermtrace.engine.pairs import PairEstimate

    def cand(i, j, p_i, p_j, mi=None, mj=None):
        return PairEstimate(
            i, j, tuple(mi or [i]), tuple(mj or [j]), 5, 5, p_i=p_i, p_j=p_j, passed=True
        )

    a = cand("x", "y", 0.1, 0.05)
    b = cand("u", "v", 0.1, 0.02)
    assert select([a, b]) is b
    c = cand("z", "w", 0.1, 0.02)
    assert select([c, b]) is b  # [[u],[v]] < [[w],[z]]
    d = cand("q", "M(b,a)", 0.1 + 1e-14, 0.02, ["q"], ["b", "a"])
    assert select([b, d]) is d  # tied within 1e-12; [[a,b],[q]] < [[u],[v]]


def test_candidates_choose_and_drop_as_select_does():
    """erm.Candidates (merge's arrays of rank keys) picks select's pair among the live
    candidates, ties and near-ties included, and drops an object's pairs."""
    from ermtrace.engine.erm import Candidates, select
    from ermtrace.engine.pairs import PairEstimate

    def choose(live: list[PairEstimate], cands: Candidates) -> PairEstimate | str:
        try:
            picked = select(live)
        except ValueError:  # select's answer when NaN is the smallest key
            with pytest.raises(ValueError):
                cands.best()
            return "raised"
        assert cands.items[cands.best()] is picked
        return picked

    rng = np.random.default_rng(0)
    names = [f"o{k}" for k in range(12)]
    # near-ties (1e-13) on either key, a gap just over the tolerance (1e-11), NaN
    ps = [0.05, 0.05 + 1e-13, 0.05 + 1e-11, 0.1, 0.1 + 1e-13, 0.2]
    outcomes = []
    for trial in range(200):
        cands = Candidates()
        live: list[PairEstimate] = []
        for _ in range(int(rng.integers(1, 40))):
            i, j = rng.choice(names, 2, replace=False)
            p = rng.choice(ps + ([float("nan")] if trial % 4 == 0 else []), 2)
            e = PairEstimate(i, j, (i,), (j,), 5, 5, p_i=p[0], p_j=p[1], passed=True)
            cands.add(e)
            live.append(e)
        while live:
            assert len(cands) == len(live)
            best = choose(live, cands)
            outcomes.append(best)
            if isinstance(best, str):
                break
            cands.drop(best.i, best.j)
            live = [e for e in live if not {best.i, best.j} & {e.i, e.j}]
    assert "raised" in outcomes and len(outcomes) > 500


def test_objects_that_appear_late_in_a_trace():
    rows = []
    for t in range(21):
        for obj in ("early", "late"):
            if obj == "late" and t < 12:
                continue
            d = 1.0 + 0.1 * ((t * 7 + (obj == "late")) % 5)
            rows.append(
                {
                    "step": t,
                    "object": obj,
                    "dist": d,
                    "ang": 10.0 * t - 100,
                    "action": "left",
                    "behaviour": "static",
                }
            )
    sets = LearningSets.from_observations(pd.DataFrame(rows))
    assert len(sets["early"]) == 20 and len(sets["late"]) == 8
    assert sets["late"].steps.min() == 12
    at10 = sets.upto(10)
    assert len(at10["late"]) == 0 and "late" in at10.ids
    rec = erm.merge(at10, tree()).record
    assert rec.evaluations == [] and rec.below_n == {"late": 0}
    assert rec.groups == [["early"], ["late"]]
    # no data yet: the empty set's model is uniform over the problem's classes
    from ermtrace.engine.loop import replay

    res = replay(sets, tree(), ["NoMerging", "ERM"], u=10, test="prequential")
    first = res.for_strategy("NoMerging")[0]
    assert isinstance(first.models["late"], ConstantModel)
    assert first.models["late"].predict_proba([[0]]).tolist() == [[0.5, 0.5]]
    # ... which predicts the first class ("+", ties go to the first): CA = share of "+"
    nxt = sets.between(10, 20)["late"]
    assert first.prequential.ca["late"] == pytest.approx(np.mean(nxt.y == "+"))
    # from 20 actions on it has its own data and takes part in ERM's pairs
    later = res.for_strategy("ERM")[1]
    assert later.sizes["late"] == 8 and later.record.evaluations[0].failed != FAILED_MIN_EXAMPLES
