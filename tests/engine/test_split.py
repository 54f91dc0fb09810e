"""Split (the divisive strategy): known answers, never splitting alike objects, and
agreement with a literal slow implementation (tests/engine/literal_split.py)."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from sklearn.naive_bayes import GaussianNB
from sklearn.tree import DecisionTreeClassifier

from ermtrace.engine.loop import replay
from ermtrace.engine.split import SplitRecord, bonferroni_threshold, split
from ermtrace.engine.strategies import Split, by_name
from ermtrace.learners import make
from ermtrace.learners.sklearn_adapter import SklearnAdapter
from ermtrace.learningsets import ACTION_DTYPE, ACTIONS, LearningSets

from . import literal_split
from .helpers import CountingNominal, grouped_sets

LEARNERS = {
    "tree": lambda: SklearnAdapter(DecisionTreeClassifier(random_state=0)),
    "gnb": lambda: SklearnAdapter(GaussianNB()),
    "counting": lambda: CountingNominal(),
}

RULES = {
    "rule": lambda ang, act: np.abs(ang) <= 90.0,  # "-" in front (the boxes' rule)
    "flip": lambda ang, act: np.abs(ang) > 90.0,  # the opposite rule
    "left": lambda ang, act: act != "left",  # "-" unless the action is left
}


def behaviour_sets(
    spec: list[tuple[str, str]], n: int, seed: int, noise: float = 0.1
) -> LearningSets:
    """Objects following the named rules, with ``noise`` of their labels flipped."""
    rng = np.random.default_rng(seed)
    frames = []
    for obj, rule in spec:
        ang = rng.uniform(-180.0, 180.0, n)
        act = rng.choice(np.array(ACTIONS, dtype=object), n)
        minus = RULES[rule](ang, act)
        flip = rng.random(n) < noise
        label = np.where(minus ^ flip, "-", "+").astype(object)
        frames.append(
            pd.DataFrame(
                {
                    "object": obj,
                    "step": np.arange(n),
                    "dist": rng.uniform(0.2, 2.5, n),
                    "ang": ang,
                    "action": pd.Categorical(act, dtype=ACTION_DTYPE),
                    "label": label,
                    "behaviour": rule,
                }
            )
        )
    return LearningSets.from_table(pd.concat(frames, ignore_index=True))


def spec_of(counts: dict[str, int]) -> list[tuple[str, str]]:
    return [(f"{rule}{k}", rule) for rule, c in counts.items() for k in range(c)]


# ----------------------------------------------------------------------------- known answers


@pytest.mark.parametrize("learner", ["nbc", "c45"])
def test_recovers_two_behaviour_classes(learner):
    sets = behaviour_sets(spec_of({"rule": 3, "flip": 3}), 30, seed=1)
    rec = split(sets, make(learner), n=5)
    assert rec.groups == [["rule0", "rule1", "rule2"], ["flip0", "flip1", "flip2"]]
    assert rec.group_ids == ["ALL.1", "ALL.2"]
    assert [(s.group, s.parts) for s in rec.splits] == [("ALL", ("ALL.1", "ALL.2"))]
    first = rec.tests[0]
    assert first.passed and first.er > 0.2 and max(first.p_parts) <= first.threshold
    assert all(t.failed is not None for t in rec.tests[1:])  # neither part splits again


def test_recovers_three_behaviour_classes():
    sets = behaviour_sets(spec_of({"rule": 3, "flip": 3, "left": 3}), 40, seed=2)
    rec = split(sets, make("nbc"), n=5)
    assert rec.groups == [
        [f"rule{k}" for k in range(3)],
        [f"flip{k}" for k in range(3)],
        [f"left{k}" for k in range(3)],
    ]
    assert len(rec.splits) == 2  # divisive: the start group, then one of its parts


def test_stays_merged_with_few_examples_and_splits_later():
    """The premise: while data are scarce, one model for all; apart once evidence is in."""
    sets = behaviour_sets(spec_of({"rule": 3, "flip": 3}), 40, seed=4)
    nbc = make("nbc")
    assert split(sets.upto(5), nbc, n=5).groups == [list(sets.ids)]
    assert len(split(sets.upto(40), nbc, n=5).groups) == 2


def test_objects_below_n_examples_stay_with_the_larger_part():
    sets = behaviour_sets(spec_of({"rule": 3, "flip": 2}), 30, seed=3)
    few = behaviour_sets([("late", "flip")], 3, seed=9)["late"]
    empty = few.take(np.arange(0))
    empty = type(empty)("never", empty.X, empty.y, empty.steps, "flip")
    both = LearningSets([*sets.sets, few, empty], classes=sets.classes)
    rec = split(both, make("nbc"), n=5)
    assert rec.groups == [["rule0", "rule1", "rule2", "late", "never"], ["flip0", "flip1"]]
    assert rec.tests[0].eligible == ("rule0", "rule1", "rule2", "flip0", "flip1")


def test_min_examples_failure_and_trivial_inputs():
    sets = behaviour_sets(spec_of({"rule": 2, "flip": 2}), 4, seed=0)
    rec = split(sets, make("nbc"), n=5)
    assert rec.groups == [list(sets.ids)] and rec.group_ids == ["ALL"]
    assert rec.tests[0].failed == "min_examples" and rec.tests[0].errors == {}
    one = split(sets.subset(["rule0"]), make("nbc"), n=1)
    assert one.groups == [["rule0"]] and one.group_ids == ["rule0"]
    three = split(sets.subset(["rule0", "flip0", "flip1"]), make("nbc"), n=1)  # parts need two each
    assert three.groups == [["rule0", "flip0", "flip1"]] and three.tests[0].failed == "min_examples"
    assert split(LearningSets([], classes=["+", "-"]), make("nbc")).groups == []
    with pytest.raises(ValueError, match="alpha"):
        split(sets, make("nbc"), alpha=0.0)


def test_bonferroni_threshold():
    assert bonferroni_threshold(0.05, 2) == 0.05
    assert bonferroni_threshold(0.05, 3) == pytest.approx(0.05 / 3)
    assert bonferroni_threshold(0.05, 12) == pytest.approx(0.05 / 2047)
    assert bonferroni_threshold(0.05, 5000) == 0.0
    assert bonferroni_threshold(0.05, 1) == 0.0


def test_record_is_json_ready_and_names_its_method():
    sets = behaviour_sets(spec_of({"rule": 2, "flip": 2}), 25, seed=5)
    rec = split(sets, make("nbc"), n=5)
    assert len(rec.splits) == 1
    d = json.loads(json.dumps(rec.to_dict()))
    assert d["gloo"] == "leave-one-object-out" and d["alpha"] == 0.05
    assert d["groups"] == rec.groups and len(d["tests"]) == len(rec.tests)
    assert d["splits"][0]["members"] == [["rule0", "rule1"], ["flip0", "flip1"]]
    assert d["splits"][0]["order"] == 1
    assert len(rec.tests[0].vectors["G"]) == 100  # kept by the engine, not serialized
    assert "vectors" not in d["tests"][0]
    assert rec.split_tree() == [("ALL", "ALL.1", "ALL.2")]
    back = SplitRecord.from_dict(d, objects=sets.ids)
    assert back == rec and back.splits[0].test is back.tests[0]


# ----------------------------------------------------------------------------- alike objects


@pytest.mark.slow
@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 10**6),
    k=st.integers(4, 7),
    rule=st.sampled_from(sorted(RULES)),
    noise=st.sampled_from([0.0, 0.1, 0.25]),
    learner=st.sampled_from(["nbc", "c45", "gnb"]),
)
def test_never_splits_objects_of_one_behaviour_as_data_grow(seed, k, rule, noise, learner):
    sets = behaviour_sets([(f"o{j}", rule) for j in range(k)], 80, seed=seed, noise=noise)
    est = LEARNERS["gnb"]() if learner == "gnb" else make(learner)
    for a in (5, 10, 20, 40, 80):
        rec = split(sets.upto(a), est, n=5)
        assert rec.groups == [list(sets.ids)], (a, [t.to_dict() for t in rec.tests])


# ----------------------------------------------------------------------------- fast == literal


def assert_same_as_literal(rec, lit):
    tests, splits, groups, group_ids = lit
    assert rec.groups == groups
    assert rec.group_ids == group_ids
    assert [(s.group, s.parts) for s in rec.splits] == splits
    assert len(rec.tests) == len(tests)
    for t, lt in zip(rec.tests, tests, strict=True):
        assert t.group == lt["group"] and list(t.members) == lt["members"]
        assert t.failed == lt["failed"]
        assert [list(p) for p in t.parts] == lt["parts"]
        assert [list(p) for p in t.seed] == lt["seed"]
        assert t.passes == lt["passes"]
        if lt["er"] is None:
            assert t.er is None and t.vectors == {}
            continue
        for key in ("G", "split"):
            np.testing.assert_allclose(t.vectors[key], lt["vectors"][key], rtol=0, atol=1e-12)
        assert t.er == pytest.approx(lt["er"], abs=1e-12)
        assert t.p == pytest.approx(lt["p"], abs=1e-9)
        assert list(t.p_parts) == pytest.approx(lt["p_parts"], abs=1e-9)
        assert t.threshold == pytest.approx(lt["threshold"], rel=1e-12)


SPLITTABLE = grouped_sets(
    min_objects=3, max_objects=5, min_size=3, max_size=9, rules=("rule", "flip", "rule", "flip")
)


@pytest.mark.parametrize("name", sorted(LEARNERS))
@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    sets=st.one_of(grouped_sets(max_objects=4), SPLITTABLE),
    n=st.sampled_from([1, 2, 3, 5]),
    alpha=st.sampled_from([0.05, 0.5]),
)
def test_split_record_equals_literal(name, sets, n, alpha):
    learner = LEARNERS[name]()
    rec = split(sets, learner, n=n, alpha=alpha)
    assert_same_as_literal(rec, literal_split.split(learner, sets, n, alpha=alpha))


@pytest.mark.parametrize(
    ("name", "seed", "size"), [("tree", 4, 16), ("gnb", 1, 16), ("gnb", 6, 16), ("tree", 2, 12)]
)
def test_literal_agreement_covers_splits(name, seed, size):
    """The agreement test is not vacuous: cases with two splits, refinement passes,
    a significance failure and a part too small to test."""
    sets = behaviour_sets(spec_of({"rule": 2, "flip": 2, "left": 2}), size, seed=seed, noise=0.0)
    learner = LEARNERS[name]()
    rec = split(sets, learner, n=3, alpha=0.5)
    assert len(rec.splits) >= 1
    assert_same_as_literal(rec, literal_split.split(learner, sets, 3, alpha=0.5))


# ----------------------------------------------------------------------------- as a strategy


def test_strategy_by_name_and_in_the_loop_any_worker_count():
    sets = behaviour_sets(spec_of({"rule": 2, "flip": 2}), 30, seed=7)
    assert isinstance(by_name("split"), Split) and by_name("Split").name == "Split"
    assert by_name("split", alpha=0.01).alpha == 0.01
    res1 = replay(sets, make("nbc"), ["MergeAll", "Split"], u=5, n=5, n_jobs=1, actions=[5, 30])
    res2 = replay(sets, make("nbc"), ["MergeAll", "Split"], u=5, n=5, n_jobs=2, actions=[5, 30])
    assert res1.to_dict() == res2.to_dict()
    last = res1.for_strategy("Split")[-1]
    assert last.groups == [["rule0", "rule1"], ["flip0", "flip1"]]
    assert isinstance(last.record, SplitRecord)
    assert set(last.models) == {"ALL.1", "ALL.2"}
    first = res1.for_strategy("Split")[0]  # 5 examples each: still one group
    assert first.groups == [list(sets.ids)] and first.group_ids == ["ALL"]


def test_erm_classifier_with_the_split_strategy():
    from ermtrace import ERMClassifier

    sets = behaviour_sets(spec_of({"rule": 2, "flip": 2}), 40, seed=8)
    X = pd.concat([sets[o].X for o in sets.ids], ignore_index=True)
    y = np.concatenate([sets[o].y for o in sets.ids])
    g = np.repeat(sets.ids, 40)
    clf = ERMClassifier(GaussianNB(), strategy="split").fit(X, y, groups=g)
    assert clf.groups_ == [["rule0", "rule1"], ["flip0", "flip1"]]
    assert clf.group_ids_ == ["ALL.1", "ALL.2"]
    assert clf.split_record_ is clf.record_ and clf.merge_record_ is None
    assert isinstance(clf.split_record_, SplitRecord)
    assert (clf.predict(X, groups=g) == y).mean() > 0.8
    erm = ERMClassifier(GaussianNB()).fit(X, y, groups=g)
    assert erm.split_record_ is None and erm.merge_record_ is erm.record_
    one = ERMClassifier(GaussianNB(), strategy="mergeall").fit(X, y, groups=g)
    assert one.groups_ == [list(sets.ids)]
    with pytest.raises(ValueError, match="strategy must be"):
        ERMClassifier(strategy="oracle").fit(X, y, groups=g)
