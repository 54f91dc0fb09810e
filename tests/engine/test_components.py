"""Learning sets, the sklearn adapter, the registry, strategies and scoring."""

from __future__ import annotations

import pickle

import numpy as np
import pandas as pd
import pytest
from sklearn.base import clone
from sklearn.naive_bayes import GaussianNB
from sklearn.tree import DecisionTreeClassifier

from ermtrace.engine.scoring import accuracy, score_test_set
from ermtrace.engine.strategies import (
    ERM,
    Grouping,
    MergeAll,
    NoMerging,
    Oracle,
    by_name,
    fit_group_models,
)
from ermtrace.learners import LearnerError, available, make, parse_params, parse_value
from ermtrace.learners.sklearn_adapter import SklearnAdapter, encode, encoding_spec
from ermtrace.learningsets import ACTIONS, LearningSets, coerce_like
from tests.synthetic import robot_like_table, robot_like_test_set

from .helpers import make_set


def obs_table():
    # two objects; box2 is missing at step 2, so its example at step 1 and 2 are lost
    rows = []
    dists = {"box1": [1.0, 0.9, 0.9, 1.2, 1.1], "box2": [2.0, 2.1, None, 1.5, 1.4]}
    actions = ["left", "straight", "right", "left", "straight"]
    for t in range(5):
        for obj, ds in dists.items():
            if ds[t] is None:
                continue
            rows.append(
                {
                    "step": t,
                    "object": obj,
                    "dist": ds[t],
                    "ang": 5.0 * t,
                    "action": actions[t],
                    "behaviour": "static",
                    "interrupted": t == 3,
                }
            )
    return pd.DataFrame(rows)


def test_from_observations_labels_and_gaps():
    sets = LearningSets.from_observations(obs_table())
    b1, b2 = sets["box1"], sets["box2"]
    assert b1.y.tolist() == ["-", "+", "+", "-"]  # 0.9<1.0, equal counts as +, up, down
    assert b1.steps.tolist() == [0, 1, 2, 3]
    assert b2.steps.tolist() == [0, 3]  # no row at step 2: examples at 1 and 2 are gone
    assert b2.y.tolist() == ["+", "-"]
    assert list(b1.X.columns) == ["dist", "ang", "action"]
    assert list(b1.X["action"].cat.categories) == list(ACTIONS)
    assert b1.X["action"].tolist() == ["left", "straight", "right", "left"]
    assert sets.classes == ("+", "-") and sets.behaviours() == {"box1": "static", "box2": "static"}
    excl = LearningSets.from_observations(obs_table(), exclude_interrupted=True)
    assert excl["box1"].steps.tolist() == [0, 1, 2]
    assert sets.n_actions() == 4
    up = sets.upto(2)
    assert up.sizes() == {"box1": 2, "box2": 1} and up.classes == sets.classes
    assert sets.between(1, 3).sizes() == {"box1": 2, "box2": 0}
    m = sets.concat(["box1", "box2"])
    assert m.object_id == "M(box1,box2)" and len(m) == 6 and m.behaviour == "static"
    again = pickle.loads(pickle.dumps(sets))
    assert again.ids == sets.ids and again.classes == sets.classes


def test_from_observations_rejects_bad_tables():
    with pytest.raises(ValueError, match="lacks column"):
        LearningSets.from_observations(pd.DataFrame({"step": [0]}))
    bad = obs_table()
    bad.loc[0, "action"] = "jump"
    assert LearningSets.from_observations(bad).actions == (*ACTIONS, "jump")  # the log's own
    with pytest.raises(ValueError, match="unknown action"):
        LearningSets.from_observations(bad, actions=ACTIONS)
    bad.loc[0, "action"] = None
    with pytest.raises(ValueError, match="no action label"):
        LearningSets.from_observations(bad)


def test_from_table_makes_nominal_columns_categorical():
    t = pd.DataFrame(
        {
            "object": ["a", "a", "b"],
            "x": [1, 2, 3],
            "colour": ["red", "blue", "red"],
            "label": [0, 1, 0],
        }
    )
    sets = LearningSets.from_table(t)
    assert sets["a"].X["x"].dtype == np.float64
    assert list(sets["b"].X["colour"].cat.categories) == ["blue", "red"]  # from the whole table
    assert sets.classes == (0, 1)
    with pytest.raises(ValueError, match="no column"):
        LearningSets.from_table(t, label_column="nope")


def test_adapter_one_hot_has_fixed_categories():
    s = make_set("a", [1.0, 2.0], [10.0, 20.0], ["left", "left"], ["+", "-"])
    spec = encoding_spec(s.X)
    Z = encode(s.X, spec)
    assert Z.tolist() == [[1.0, 10.0, 1.0, 0.0, 0.0], [2.0, 20.0, 1.0, 0.0, 0.0]]
    ad = SklearnAdapter(GaussianNB()).fit(s.X, s.y)
    assert ad.feature_names_out_ == [
        "dist",
        "ang",
        "action=left",
        "action=straight",
        "action=right",
    ]
    other = make_set("b", [1.0], [10.0], ["right"], ["+"])
    assert ad.predict_proba(other.X).shape == (1, 2)
    c = clone(SklearnAdapter(DecisionTreeClassifier(max_depth=2)))
    assert c.get_params()["estimator__max_depth"] == 2
    # encoding rows then taking a subset == encoding the subset (what GLOO relies on)
    big = make_set(
        "c", np.arange(6.0), np.arange(6.0), ["left", "right", "straight"] * 2, ["+"] * 6
    )
    Zb = encode(big.X, encoding_spec(big.X))
    sub = big.take(np.array([1, 4]))
    assert np.array_equal(encode(sub.X, encoding_spec(sub.X)), Zb[[1, 4]])


def test_registry():
    assert parse_value("3") == 3 and parse_value("0.5") == 0.5 and parse_value("True") is True
    assert parse_value("false") is False and parse_value("None") is None
    assert parse_value("entropy") == "entropy" and parse_value("(1, 2)") == (1, 2)
    assert parse_params(["max_depth=3", "criterion=entropy"]) == {
        "max_depth": 3,
        "criterion": "entropy",
    }
    with pytest.raises(LearnerError, match="KEY=VALUE"):
        parse_params(["oops"])
    est = make("sklearn:sklearn.tree.DecisionTreeClassifier", max_depth=3)
    assert isinstance(est, SklearnAdapter) and est.estimator.max_depth == 3
    with pytest.raises(LearnerError, match="no parameter"):
        make("sklearn:sklearn.naive_bayes.GaussianNB", foo=1)
    with pytest.raises(LearnerError, match="unknown learner"):
        make("nonesuch")
    with pytest.raises(LearnerError, match="cannot import"):
        make("sklearn:nonesuch_module.Thing")
    with pytest.raises(LearnerError, match="has no class"):
        make("sklearn:sklearn.tree.NoSuchTree")
    with pytest.raises(LearnerError, match="not a classifier"):
        make("sklearn:sklearn.preprocessing.StandardScaler")
    names = [n for n, _ in available()]
    assert names[:3] == ["c45", "nbc", "svm"] and names[3].startswith("sklearn:")
    assert isinstance(LearnerError("x"), ValueError)


def test_strategies_group_and_by_name():
    sets = LearningSets.from_table(robot_like_table(2, 2, 20, seed=1))
    learner = make("sklearn:sklearn.naive_bayes.GaussianNB")
    assert NoMerging().group(sets, learner, 5).groups == [["box1"], ["box2"], ["rnd1"], ["rnd2"]]
    g = MergeAll().group(sets, learner, 5)
    assert g.groups == [["box1", "box2", "rnd1", "rnd2"]] and g.group_ids == ["ALL"]
    o = Oracle().group(sets, learner, 5)
    assert o.groups == [["box1", "box2"], ["rnd1", "rnd2"]] and o.group_ids == [
        "behaviour:static",
        "behaviour:random",
    ]
    e = ERM().group(sets, learner, 5)
    assert e.record is not None and set(e.models) == set(e.group_ids)
    assert isinstance(by_name("erm"), ERM) and isinstance(by_name("NoMerging"), NoMerging)
    assert (
        isinstance(by_name("merge-all"), MergeAll) and by_name("ERM", gloo_folds=3).gloo_folds == 3
    )
    with pytest.raises(ValueError, match="unknown strategy"):
        by_name("sometimes")
    unlabelled = LearningSets([make_set("a", [1.0], [0.0], ["left"], ["+"])])
    with pytest.raises(ValueError, match="behaviour labels"):
        Oracle().group(unlabelled, learner, 5)
    models = fit_group_models(sets, g, learner)
    assert list(models) == ["ALL"]


def test_a_new_strategy_is_one_small_class():
    from ermtrace.engine.loop import replay

    class EveryOther:
        name = "EveryOther"

        def group(self, sets, learner, n):
            ids = sets.ids
            return Grouping.from_groups([ids[0::2], ids[1::2]])

    sets = LearningSets.from_table(robot_like_table(2, 2, 10, seed=1))
    res = replay(
        sets,
        make("sklearn:sklearn.naive_bayes.GaussianNB"),
        [EveryOther()],
        u=5,
        test=robot_like_test_set(50),
    )
    assert [s.groups for s in res.slices] == [[["box1", "rnd1"], ["box2", "rnd2"]]] * 2
    assert all(s.box_average is not None for s in res.slices)


def test_box_average_weighs_static_objects_equally():
    sets = LearningSets.from_table(robot_like_table(2, 1, 30, seed=2))
    learner = make("sklearn:sklearn.tree.DecisionTreeClassifier", random_state=0)
    test = robot_like_test_set(200)
    g = NoMerging().group(sets, learner, 5)
    models = fit_group_models(sets, g, learner)
    sc = score_test_set(sets, g.groups, g.group_ids, models, test)
    X = coerce_like(test, sets["box1"].X)
    own = {o: accuracy(models[o], X, test["label"], sets.classes) for o in sets.ids}
    assert sc.ca == own
    assert sc.averaged_over == "static" and sc.scored == ["box1", "box2"]
    assert sc.box_average == pytest.approx((own["box1"] + own["box2"]) / 2)
    # merged with the random object: a box is scored with the merged model
    g2 = Grouping.from_groups([["box1", "rnd1"], ["box2"]])
    m2 = fit_group_models(sets, g2, learner)
    sc2 = score_test_set(sets, g2.groups, g2.group_ids, m2, test)
    assert sc2.ca["box1"] == sc2.ca["rnd1"]
    # no behaviour labels: averaged over all objects, and said so
    plain = LearningSets.from_table(robot_like_table(2, 1, 30, seed=2).drop(columns=["behaviour"]))
    sc3 = score_test_set(plain, g.groups, g.group_ids, fit_group_models(plain, g, learner), test)
    assert sc3.averaged_over == "all" and "no behaviour labels" in sc3.note
    assert sc3.box_average == pytest.approx(np.mean(list(sc3.ca.values())))


def test_pair_means_and_sds_are_numpys_to_the_bit() -> None:
    """The pair bookkeeping's mean/sd skip ndarray.mean/std's wrappers, not their bits."""
    from ermtrace.engine.pairs import _mean, _sd

    rng = np.random.default_rng(11)
    for t in range(3000):
        n = int(rng.integers(1, 1500))
        v = [rng.random(n), rng.random(n) - rng.random(n), np.round(rng.random(n), 2)][t % 3]
        v = v[int(rng.integers(0, n)) :] if t % 4 == 0 else v  # views, as LOO(M)'s parts
        m = _mean(v)
        assert m == float(v.mean())
        if len(v) > 1:
            assert _sd(v, m) == float(v.std(ddof=1))


def test_engine_fits_copy_the_learner_like_clone() -> None:
    """Runtime's fresh learner per fit is what clone gives (class and parameters)."""
    from ermtrace.engine.gloo import _fresh_copier

    for name in ("nbc", "c45", "svm"):
        est = make(name)
        fresh = _fresh_copier(est)
        assert fresh is not None
        copy = fresh()
        assert type(copy) is type(est) and copy is not est
        assert copy.get_params() == clone(est).get_params()
    assert _fresh_copier(SklearnAdapter(GaussianNB())) is None  # an estimator parameter


def test_the_model_memo_key_follows_the_parameters() -> None:
    from ermtrace.engine.memo import learner_key

    base = make("nbc")
    assert learner_key(base) == learner_key(make("nbc"))
    assert learner_key(base) != learner_key(make("nbc", window_proportion=0.5))
    changed = make("nbc")
    changed.set_params(n_points=7)
    assert learner_key(changed) != learner_key(base)
    assert learner_key(SklearnAdapter(GaussianNB())) != learner_key(
        SklearnAdapter(GaussianNB(var_smoothing=1e-3))
    )


def test_a_table_and_a_learner_read_every_column_kind_alike() -> None:
    """One nominal rule: learning sets (``normalize_attributes``, ``frame_schema``) give
    each column the kind and values a learner fitted on the raw frame gives it; a bool
    column is nominal with the values (False, True) on both sides."""
    from ermtrace.learners._tabular import infer_schema
    from ermtrace.learningsets import frame_schema, normalize_attributes

    raw = pd.DataFrame(
        {
            "x": [0.5, 1.5, 2.5],
            "k": [1, 2, 3],
            "flag": [True, False, True],
            "word": ["b", "a", "b"],
            "cat": pd.Categorical(["p", "q", "p"], categories=["p", "q", "r"]),
        }
    )
    table = normalize_attributes(raw)
    want = [(c.name, c.kind, c.values) for c in infer_schema(raw).columns]
    for schema in (frame_schema(table), infer_schema(table)):
        assert [(c.name, c.kind, c.values) for c in schema.columns] == want
    kinds = [c.kind for c in infer_schema(raw).columns]
    assert kinds == ["continuous", "continuous", "nominal", "nominal", "nominal"]
    assert table["flag"].tolist() == [True, False, True]
    # the sklearn adapter one-hots the same nominal columns, on the frame and on arrays
    spec = encoding_spec(raw)
    assert [cats is not None for _, cats in spec] == [k == "nominal" for k in kinds]
    assert dict(spec)["flag"] == [False, True]
    from ermtrace.learners.encoded import EncodedData
    from ermtrace.learners.sklearn_adapter import one_hot

    assert np.array_equal(encode(raw, spec), one_hot(EncodedData.from_frame(raw)))


def test_the_slice_memo_shares_fits_and_keeps_what_its_keys_name() -> None:
    """Inside ``sharing(sets)`` the same learner on the same members is fitted once;
    other sets, another learner object or no open memo fit again. Entries hold the
    learner and the scored model, so their ``id()`` cannot be reused while it lives."""
    import gc
    import weakref

    from ermtrace.engine.memo import SliceMemo, fitted, open_memo, sharing

    one = ([1.0, 2.0], [0.0, 90.0], ["left", "right"], ["+", "-"])
    sets = LearningSets([make_set("a", *one), make_set("b", *one)])
    other = sets.upto(10**6)
    calls: list[int] = []

    def fit() -> object:
        calls.append(1)
        return object()

    learner = make("nbc")
    assert fitted(sets, learner, ["a"], fit) is not fitted(sets, learner, ["a"], fit)
    with sharing(sets) as memo:
        assert open_memo(sets) is memo and open_memo(other) is None
        first = fitted(sets, learner, ["a", "b"], fit)
        assert fitted(sets, learner, ["a", "b"], fit) is first
        assert fitted(sets, learner, ["b", "a"], fit) is not first
        assert fitted(sets, make("nbc"), ["a", "b"], fit) is not first
        assert fitted(other, learner, ["a", "b"], fit) is not first
    assert open_memo(sets) is None
    assert len(calls) == 6

    memo = SliceMemo(sets)
    temporary = make("nbc")
    memo.model(temporary, ["a"], fit)
    model, examples = object(), object()
    memo.score("own", model, examples, lambda: 0.5)
    refs = [weakref.ref(temporary)]
    del temporary
    gc.collect()
    assert all(r() is not None for r in refs)
    assert memo.score("own", model, examples, lambda: 0.0) == 0.5
