"""ERMClassifier with missing values: NaN reaches an estimator that takes it (an imputing
Pipeline, nbc), numpy and DataFrame input alike; one that does not gets an error naming
the group, the row and the column."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from sklearn.impute import SimpleImputer
from sklearn.linear_model import LogisticRegression
from sklearn.pipeline import make_pipeline
from sklearn.tree import DecisionTreeClassifier
from sklearn.utils import get_tags

from ermtrace import ERMClassifier
from ermtrace.learners import LoessNaiveBayes, PaperSVM


def grouped(rate: float, seed: int = 0) -> tuple[pd.DataFrame, np.ndarray, np.ndarray]:
    """Groups a, b (class by x0 > 0.5) and c (class by x0 < 0.5), 40 rows each, a nominal
    column, every column missing at ``rate``."""
    rng = np.random.default_rng(seed)
    frames, ys, gs = [], [], []
    for g in ("a", "b", "c"):
        x0 = rng.uniform(0, 1, 40)
        frames.append(
            pd.DataFrame(
                {
                    "x0": x0,
                    "x1": rng.normal(0, 1, 40),
                    "k": pd.Categorical(rng.choice(["u", "v"], 40), categories=["u", "v"]),
                }
            )
        )
        ys.append((x0 > 0.5) if g != "c" else (x0 < 0.5))
        gs += [g] * 40
    X = pd.concat(frames, ignore_index=True)
    for name in X.columns:
        X.loc[rng.random(len(X)) < rate, name] = np.nan
    return X, np.concatenate(ys).astype(int), np.array(gs)


def imputing() -> object:
    tree = DecisionTreeClassifier(max_depth=2, random_state=0)
    return make_pipeline(SimpleImputer(strategy="most_frequent"), tree)


def test_an_imputing_pipeline_takes_numpy_and_frames_with_nan() -> None:
    X, y, g = grouped(0.15)
    num = X[["x0", "x1"]].to_numpy()
    assert np.isnan(num).any()
    on_numpy = ERMClassifier(imputing()).fit(num, y, groups=g)
    on_frame = ERMClassifier(imputing()).fit(X[["x0", "x1"]], y, groups=g)
    assert on_numpy.groups_ == on_frame.groups_ == [["a", "b"], ["c"]]
    np.testing.assert_array_equal(
        on_numpy.predict_proba(num, groups=g), on_frame.predict_proba(X[["x0", "x1"]], groups=g)
    )
    # a missing nominal value reaches the imputer too (as NaN in its 0/1 columns)
    with_nominal = ERMClassifier(imputing()).fit(X, y, groups=g)
    assert with_nominal.predict_proba(X, groups=g).shape == (len(y), 2)
    assert get_tags(ERMClassifier(imputing())).input_tags.allow_nan


def test_nbc_fits_erm_with_missing_values() -> None:
    X, y, g = grouped(0.2, seed=1)
    clf = ERMClassifier(LoessNaiveBayes(), min_examples=5).fit(X, y, groups=g)
    assert sorted(map(sorted, clf.groups_)) == [["a", "b"], ["c"]]
    P = clf.predict_proba(X, groups=g)
    assert np.isfinite(P).all() and np.allclose(P.sum(axis=1), 1)
    assert get_tags(ERMClassifier(LoessNaiveBayes())).input_tags.allow_nan


@pytest.mark.parametrize("estimator", [LogisticRegression(), PaperSVM()])
def test_an_estimator_without_nan_support_names_group_row_and_column(estimator: object) -> None:
    X, y, g = grouped(0.0)
    X.loc[57, "x1"] = np.nan  # group b's 18th row
    with pytest.raises(ValueError, match=r"group 'b', row 57, column 'x1': missing value \(NaN\)"):
        ERMClassifier(estimator).fit(X, y, groups=g)
    fitted = ERMClassifier(estimator, strategy="nomerging").fit(X.fillna(0.0), y, groups=g)
    with pytest.raises(ValueError, match=r"group 'b', row 57, column 'x1'"):
        fitted.predict_proba(X, groups=g)
    assert not get_tags(ERMClassifier(estimator)).input_tags.allow_nan


def test_a_missing_nominal_value_is_named_too() -> None:
    X, y, g = grouped(0.0)
    X.loc[90, "k"] = None
    with pytest.raises(ValueError, match=r"group 'c', row 90, column 'k'"):
        ERMClassifier(LogisticRegression()).fit(X, y, groups=g)


def test_infinity_is_refused_whatever_the_estimator() -> None:
    X, y, g = grouped(0.1)
    X.loc[5, "x0"] = np.inf
    with pytest.raises(ValueError, match=r"group 'a', row 5, column 'x0': infinite"):
        ERMClassifier(LoessNaiveBayes()).fit(X, y, groups=g)
    with pytest.raises(ValueError, match="infinity"):
        ERMClassifier(imputing()).fit(X[["x0", "x1"]].to_numpy(), y, groups=g)
