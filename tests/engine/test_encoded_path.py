"""The engine's encoded path (arrays, no DataFrame per fit) equals its DataFrame path
and the literal implementation; learning sets carry their arrays through slicing."""

from __future__ import annotations

import pickle

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ermtrace.engine import erm
from ermtrace.engine.gloo import KFoldCV, gloo
from ermtrace.engine.loop import replay
from ermtrace.engine.pairs import PairEstimator
from ermtrace.learners._tabular import infer_schema
from ermtrace.learners.encoded import EncodedData
from ermtrace.learningsets import ROBOT_SCHEMA, LearningSets
from tests.synthetic import robot_like_table, robot_like_test_set

from . import literal
from .helpers import ArrayGaussianNB, FrameOnly, grouped_sets, threshold_sets
from .test_against_literal import MERGEABLE, assert_records_equal


def records_equal(a, b) -> None:
    assert a.groups == b.groups and a.group_ids == b.group_ids
    assert [(m.pair, m.merged) for m in a.merges] == [(m.pair, m.merged) for m in b.merges]
    for x, y in zip(a.evaluations, b.evaluations, strict=True):
        assert x.pair == y.pair and x.failed == y.failed
        assert set(x.vectors) == set(y.vectors)
        for k in x.vectors:
            np.testing.assert_array_equal(x.vectors[k], y.vectors[k])
        assert (x.p_i, x.p_j, x.er) == (y.p_i, y.p_j, y.er)


@pytest.mark.long  # make test-long and CI (.ci/run); make test leaves it out
@settings(max_examples=8, deadline=None)
@given(sets=st.one_of(grouped_sets(), MERGEABLE), n=st.sampled_from([1, 2, 5]))
def test_encoded_merge_equals_frame_path_and_literal(sets, n):
    before = ArrayGaussianNB.encoded_calls
    fast = erm.merge(sets, ArrayGaussianNB(), n=n)
    frame = erm.merge(sets, FrameOnly(ArrayGaussianNB()), n=n)
    records_equal(fast.record, frame.record)
    assert_records_equal(fast.record, *literal.merge(ArrayGaussianNB(), sets, n))
    mixed = any(
        e.vectors and len({v for o in e.members_i + e.members_j for v in sets[o].y}) > 1
        for e in fast.record.evaluations
    )
    if mixed:  # a merged set with two classes was fitted on its arrays
        assert ArrayGaussianNB.encoded_calls > before


@settings(max_examples=15, deadline=None)
@given(
    sets=grouped_sets(max_objects=3, max_size=8), data=st.data(), k=st.sampled_from([None, 2, 3])
)
def test_encoded_gloo_equals_frame_path(sets, data, k):
    ids = sets.ids
    learn = [
        sets[o] for o in data.draw(st.lists(st.sampled_from(ids), unique=True, max_size=len(ids)))
    ]
    test = [
        sets[o]
        for o in data.draw(
            st.lists(st.sampled_from(ids), unique=True, min_size=1, max_size=len(ids))
        )
    ]
    cv = KFoldCV(k, 1) if k else None
    got = gloo(ArrayGaussianNB(), learn, test, classes=sets.classes, cv=cv).errors
    want = gloo(FrameOnly(ArrayGaussianNB()), learn, test, classes=sets.classes, cv=cv).errors
    np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize("test", ["table", "prequential"])
def test_encoded_replay_equals_frame_replay_without_dataframes(test):
    sets = LearningSets.from_table(robot_like_table(2, 1, 15, seed=3))
    table = robot_like_test_set(100) if test == "table" else "prequential"
    kw = dict(
        u=5, test=table, keep_models=False, strategies=["NoMerging", "MergeAll", "Oracle", "ERM"]
    )
    frame = replay(sets, FrameOnly(ArrayGaussianNB()), **kw)
    sets.encode()
    before = ArrayGaussianNB.frame_calls
    fast = replay(sets, ArrayGaussianNB(), **kw)
    assert ArrayGaussianNB.frame_calls == before  # no DataFrame fit or prediction on the hot path
    a, b = fast.to_dict(), frame.to_dict()
    assert a.pop("learner") != b.pop("learner")
    assert a == b
    # and the K-fold option
    kfold = dict(kw, gloo_folds=3, seed=2)
    assert (
        replay(sets, ArrayGaussianNB(), **kfold).to_dict()["slices"]
        == replay(sets, FrameOnly(ArrayGaussianNB()), **kfold).to_dict()["slices"]
    )


def test_user_models_of_the_encoded_path_take_dataframes():
    sets = LearningSets.from_table(robot_like_table(1, 1, 30, seed=5))
    result = erm.merge(sets, ArrayGaussianNB(), n=5)
    test = robot_like_test_set(50)
    from ermtrace.learningsets import coerce_like

    X = coerce_like(test, sets.sets[0].X)
    for gid, members in zip(result.group_ids, result.groups, strict=True):
        model = result.models[gid]
        ref = FrameOnly(ArrayGaussianNB()).fit(sets.concat(members).X, sets.concat(members).y)
        np.testing.assert_array_equal(model.predict_proba(X), ref.predict_proba(X))
        assert list(model.classes_) == list(sets.classes)
        assert list(model.predict(X)) == list(
            ref.estimator_.classes_[np.argmax(ref.predict_proba(X), axis=1)]
        )


def observations(n_steps: int = 12) -> pd.DataFrame:
    rng = np.random.default_rng(0)
    rows = []
    for t in range(n_steps):
        act = ["left", "straight", "right"][t % 3]
        for obj in ("b1", "m1"):
            if obj == "m1" and t == 5:
                continue  # a gap: m1's examples at steps 4 and 5 are lost
            rows.append(
                {
                    "step": t,
                    "object": obj,
                    "dist": float(rng.uniform(0.5, 2)),
                    "ang": float(rng.uniform(-180, 180)),
                    "action": act,
                    "behaviour": "static" if obj == "b1" else "moving",
                }
            )
    return pd.DataFrame(rows)


def test_from_observations_carries_arrays_equal_to_encoding_its_frames():
    sets = LearningSets.from_observations(observations())
    assert sets.schema == ROBOT_SCHEMA and sets.encodable()
    for s in sets.sets:
        assert infer_schema(s.X) == ROBOT_SCHEMA
        ref = EncodedData.from_frame(s.X, ROBOT_SCHEMA)
        np.testing.assert_array_equal(s.data.continuous, ref.continuous)
        np.testing.assert_array_equal(s.data.nominal, ref.nominal)
        assert s.codes(sets.classes).tolist() == [sets.classes.index(v) for v in s.y]
    cut = sets.upto(7)
    m = cut.concat(["b1", "m1"])
    assert m.data is not None and len(m.data) == len(m) == 7 + 5
    pd.testing.assert_frame_equal(m.X, pd.concat([cut["b1"].X, cut["m1"].X], ignore_index=True))
    again = pickle.loads(pickle.dumps(cut))
    pd.testing.assert_frame_equal(again["m1"].X, cut["m1"].X)
    np.testing.assert_array_equal(again["m1"].data.continuous, cut["m1"].data.continuous)


def test_from_observations_rejects_non_finite_attributes():
    obs = observations()
    obs.loc[3, "dist"] = np.nan
    with pytest.raises(ValueError, match="non-finite dist/ang"):
        LearningSets.from_observations(obs)


def test_string_columns_or_unsorted_classes_keep_the_frame_path():
    sets = threshold_sets([("a", [0.1, 0.2, 0.3], ["-", "+", "+"]), ("b", [0.4, 0.5], ["+", "-"])])
    plain = LearningSets(sets.sets, classes=["-", "+"])  # not the sorted class list
    assert not plain.encodable()
    assert not PairEstimator(plain, ArrayGaussianNB()).encoded
    t = pd.DataFrame(
        {
            "object": ["a", "a", "b", "b"],
            "x": [1.0, 2, 3, 4],
            "c": ["u", "v", "u", "v"],
            "label": [0, 1, 0, 1],
        }
    )
    from ermtrace.learningsets import LearningSet

    raw = LearningSets(
        [
            LearningSet(
                o, g[["x", "c"]].reset_index(drop=True), g["label"].to_numpy(), np.arange(2)
            )
            for o, g in t.groupby("object")
        ]
    )
    assert not raw.encodable()  # "c" is a plain string column: its values depend on the rows
    assert not raw.encode() and raw["a"].data is None
