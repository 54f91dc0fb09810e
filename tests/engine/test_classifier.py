"""ERMClassifier: grouped use and scikit-learn's estimator checks."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from sklearn.base import clone
from sklearn.impute import SimpleImputer
from sklearn.naive_bayes import GaussianNB
from sklearn.pipeline import make_pipeline
from sklearn.utils.estimator_checks import parametrize_with_checks

from ermtrace import ERMClassifier
from tests.synthetic import robot_like_table


@parametrize_with_checks(
    [
        ERMClassifier(),
        ERMClassifier(GaussianNB(), min_examples=3),
        ERMClassifier(GaussianNB(), strategy="split"),
        # takes NaN (allow_nan tag from the imputer): the checks feed it NaN
        ERMClassifier(make_pipeline(SimpleImputer(), GaussianNB()), min_examples=3),
        # refuses NaN: check_estimators_nan_inf runs
        ERMClassifier(GaussianNB(), min_examples=2),
    ]
)
def test_sklearn_estimator_checks(estimator, check):
    # groups=None means one group, so every check applies; none is expected to fail
    check(estimator)


def threshold_data(n=40):
    rng = np.random.default_rng(0)
    xs, ys, gs = [], [], []
    for g in ("a", "b", "c"):
        x = rng.uniform(0, 1, n)
        y = np.where(x > 0.5, 1, 0) if g != "c" else rng.integers(0, 2, n)
        xs.append(x)
        ys.append(y)
        gs += [g] * n
    return np.concatenate(xs)[:, None], np.concatenate(ys), np.array(gs)


def test_fit_with_groups_merges_alike_groups():
    X, y, g = threshold_data()
    clf = ERMClassifier().fit(X, y, groups=g)
    assert clf.groups_ == [["a", "b"], ["c"]]
    assert clf.group_ids_ == ["M(a,b)", "c"]
    assert list(clf.classes_) == [0, 1]
    assert clf.merge_record_.to_dict()["groups"] == [["a", "b"], ["c"]]
    P = clf.predict_proba(X, groups=g)
    assert P.shape == (len(y), 2) and np.allclose(P.sum(axis=1), 1)
    # rows of a and b use the same (merged) model: equal inputs, equal outputs
    probe = np.array([[0.3], [0.7]])
    assert np.array_equal(
        clf.predict_proba(probe, groups=["a", "a"]), clf.predict_proba(probe, groups=["b", "b"])
    )
    assert clf.predict(probe, groups=["a", "b"]).tolist() == [0, 1]
    # unseen group / no groups -> the fallback model of all data
    assert np.array_equal(clf.predict_proba(probe, groups=["zzz", "zzz"]), clf.predict_proba(probe))


def test_dataframe_with_nominal_column_and_string_labels():
    t = robot_like_table(2, 1, 30, seed=3)
    X = t[["dist", "ang", "action"]]
    clf = ERMClassifier(GaussianNB()).fit(X, t["label"], groups=t["object"])
    assert list(clf.classes_) == ["+", "-"]
    assert clf.predict(X.iloc[:5], groups=t["object"].iloc[:5]).dtype == object
    assert clf.feature_names_in_.tolist() == ["dist", "ang", "action"]
    assert clf.n_features_in_ == 3
    clone(clf)


def test_groups_length_must_match():
    X, y, g = threshold_data(10)
    with pytest.raises(ValueError, match="groups has"):
        ERMClassifier().fit(X, y, groups=g[:-1])


def test_int_and_str_group_values_that_print_alike_are_rejected():
    X = np.arange(4.0)[:, None]
    with pytest.raises(ValueError, match="same text"):
        ERMClassifier().fit(X, [0, 1, 0, 1], groups=np.array([1, "1", 2, 2], dtype=object))


def test_kfold_option():
    X, y, g = threshold_data(20)
    clf = ERMClassifier(gloo_folds=4, random_state=1).fit(pd.DataFrame({"x": X[:, 0]}), y, groups=g)
    assert clf.merge_record_.gloo == "4-fold (seed 1)"
