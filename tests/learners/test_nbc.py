"""LoessNaiveBayes: the combination rule (prior, nominal P(c|v), unseen values, zero
prior, all-zero product), continuous attributes through the LOESS curve, single class,
input handling and scikit-learn conventions; hand-computed where it matters."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from sklearn.base import clone

from ermtrace.learners.nbc import LoessNaiveBayes


def nominal_frame(a: list[str], b: list[str] | None = None) -> pd.DataFrame:
    data = {"a": pd.Categorical(a, categories=["p", "q", "r"])}
    if b is not None:
        data["b"] = pd.Categorical(b, categories=["s", "t"])
    return pd.DataFrame(data)


def test_prior_times_nominal_ratios() -> None:
    X = nominal_frame(["p", "p", "q", "q", "q"], ["s", "t", "s", "s", "t"])
    y = np.array(["+", "-", "+", "+", "-"], dtype=object)
    model = LoessNaiveBayes().fit(X, y)
    assert list(model.classes_) == ["+", "-"]
    assert model.prior_ == pytest.approx([0.6, 0.4])
    # (p, s): prior (.6, .4) * P(c|p)/P(c) = (.5/.6, .5/.4) * P(c|s)/P(c) = (1/.6, 0)
    got = model.predict_proba(nominal_frame(["p"], ["s"]))
    assert got == pytest.approx(np.array([[1.0, 0.0]]))
    # (q, t): P(c|q) = (2/3, 1/3), P(c|t) = (0, 1) -> (0, 1)
    assert model.predict_proba(nominal_frame(["q"], ["t"])) == pytest.approx(np.array([[0.0, 1.0]]))
    # a alone: (q) -> P(c | q)
    only_a = LoessNaiveBayes().fit(X[["a"]], y)
    assert only_a.predict_proba(nominal_frame(["q"])) == pytest.approx(np.array([[2 / 3, 1 / 3]]))


def test_product_of_two_informative_attributes() -> None:
    X = nominal_frame(["p", "p", "p", "q", "q", "q"], ["s", "s", "t", "t", "t", "s"])
    y = np.array(["+", "+", "-", "-", "-", "+"], dtype=object)
    model = LoessNaiveBayes().fit(X, y)
    prior = np.array([0.5, 0.5])
    pa = np.array([2 / 3, 1 / 3])  # P(c | a=p)
    pb = np.array([1.0, 0.0])  # P(c | b=s)
    raw = prior * pa / prior * pb / prior
    assert model.predict_proba(nominal_frame(["p"], ["s"])) == pytest.approx(
        (raw / raw.sum())[None, :]
    )


def test_unseen_nominal_value_is_skipped() -> None:
    X = nominal_frame(["p", "p", "q"], ["s", "t", "t"])
    y = np.array(["+", "-", "-"], dtype=object)
    model = LoessNaiveBayes().fit(X, y)
    # a = r never seen: only b = s counts -> P(c | s) = (1, 0)
    assert model.predict_proba(nominal_frame(["r"], ["s"])) == pytest.approx(np.array([[1.0, 0.0]]))
    # string column: a value outside the training values is skipped too
    Xs = pd.DataFrame({"a": ["p", "p", "q"]})
    ms = LoessNaiveBayes().fit(Xs, y)
    assert ms.predict_proba(pd.DataFrame({"a": ["zzz"]})) == pytest.approx(
        np.array([[1 / 3, 2 / 3]])
    )


def test_zero_prior_class_gets_zero_and_divides_by_one() -> None:
    X = nominal_frame(["p", "q", "q"])
    y = pd.Categorical(["+", "-", "-"], categories=["+", "-", "x"])
    model = LoessNaiveBayes().fit(X, y)
    assert list(model.classes_) == ["+", "-", "x"]
    got = model.predict_proba(nominal_frame(["q"]))
    assert got == pytest.approx(np.array([[0.0, 1.0, 0.0]]))
    assert got[0, 2] == 0.0


def test_all_zero_product_is_uniform() -> None:
    X = nominal_frame(["p", "q"], ["s", "t"])
    y = np.array(["+", "-"], dtype=object)
    model = LoessNaiveBayes().fit(X, y)
    # a=p says only '+', b=t says only '-': the product is 0 for both classes
    assert model.predict_proba(nominal_frame(["p"], ["t"])) == pytest.approx(np.array([[0.5, 0.5]]))


def literal_loess(x: np.ndarray, y: np.ndarray, k: int, p: float, at: np.ndarray) -> np.ndarray:
    """P(c | x) at ``at`` straight from the definition in docs/learners.md, written
    independently of ermtrace.learners.nbc.loess: every distinct value is an evaluation
    point (the data below has fewer than 50), window ceil(n p) >= 3 nearest, tricube
    weights with the k-th distance as bandwidth, weighted least squares per class
    indicator (weighted frequencies when x barely varies), Orange's squashing,
    normalisation, then numpy's linear interpolation holding the end values."""
    n = len(x)
    size = min(n, max(3, math.ceil(round(n * p, 9))))
    points = np.unique(x)
    values = np.empty((len(points), k))
    for r, t in enumerate(points):
        d = np.abs(x - t)
        h = np.sort(d)[size - 1]
        w = (d == 0).astype(float) if h == 0 else np.where(d < h, (1 - (d / h) ** 3) ** 3, 0.0)
        mx = np.sum(w * x) / np.sum(w)
        sxx = np.sum(w * (x - mx) ** 2)
        for c in range(k):
            ind = (y == c).astype(float)
            mean = np.sum(w * ind) / np.sum(w)
            if h == 0 or sxx / np.sum(w) < 1e-10:
                v = mean
            else:
                v = mean + np.sum(w * (x - mx) * ind) / sxx * (t - mx)
            if v > 0.9:
                v = 1 / (1 + math.exp(-10 * (v - 0.9) * math.log(9) - math.log(9)))
            elif v < 0.1:
                v = 1 / (1 + math.exp(10 * (0.1 - v) * math.log(9) + math.log(9)))
            values[r, c] = v
        values[r] /= values[r].sum()
    return np.column_stack([np.interp(at, points, values[:, c]) for c in range(k)])


def test_continuous_attribute_uses_the_loess_curve() -> None:
    rng = np.random.default_rng(0)
    dist = np.round(rng.uniform(0, 2.8, 40), 1)  # ties: at most 29 distinct values
    ang = np.round(rng.uniform(-180, 180, 40) / 15) * 15  # at most 25 distinct values
    y = np.where(dist + rng.normal(0, 0.5, 40) > 1.4, "+", "-").astype(object)
    X = pd.DataFrame({"dist": dist, "ang": ang})
    model = LoessNaiveBayes(window_proportion=0.25).fit(X, y)
    codes = (y == "-").astype(int)
    test = pd.DataFrame({"dist": [0.3, 1.9, 3.5, 0.25], "ang": [12.0, -170.0, 0.05, 200.0]})
    f_dist = literal_loess(dist, codes, 2, 0.25, test["dist"].to_numpy())
    f_ang = literal_loess(ang, codes, 2, 0.25, test["ang"].to_numpy())
    prior = np.array([np.mean(codes == 0), np.mean(codes == 1)])
    raw = prior * (f_dist / prior) * (f_ang / prior)
    expected = raw / raw.sum(axis=1, keepdims=True)
    assert model.predict_proba(test) == pytest.approx(expected, rel=1e-9, abs=1e-12)
    # one continuous attribute alone: the posterior is its curve
    single = LoessNaiveBayes(window_proportion=0.25).fit(X[["dist"]], y)
    assert single.predict_proba(test[["dist"]]) == pytest.approx(f_dist, rel=1e-9, abs=1e-12)


def test_numpy_input_is_all_continuous() -> None:
    X = np.array([[0.0, 1.0], [1.0, 0.0], [2.0, 2.0], [3.0, 1.0]])
    y = np.array([0, 0, 1, 1])
    model = LoessNaiveBayes(window_proportion=1.0).fit(X, y)
    frame = LoessNaiveBayes(window_proportion=1.0).fit(pd.DataFrame(X), y)
    assert model.predict_proba(X) == pytest.approx(frame.predict_proba(pd.DataFrame(X)))
    assert list(model.predict(X)) == list(frame.predict(pd.DataFrame(X)))


def test_single_class() -> None:
    X = pd.DataFrame({"dist": [0.1, 0.5, 0.9], "action": pd.Categorical(["left"] * 3)})
    model = LoessNaiveBayes().fit(X, np.array(["+"] * 3, dtype=object))
    assert list(model.classes_) == ["+"]
    assert model.predict_proba(X) == pytest.approx(np.ones((3, 1)))
    two = LoessNaiveBayes().fit(X, pd.Categorical(["+"] * 3, categories=["+", "-"]))
    assert two.predict_proba(X) == pytest.approx(np.tile([1.0, 0.0], (3, 1)))
    assert list(two.predict(X)) == ["+"] * 3


@pytest.mark.parametrize(
    "X",
    [
        pd.DataFrame({"dist": [0.1, np.inf]}),
        pd.DataFrame({"dist": pd.Series([], dtype=float)}),
        np.array([[0.0], [np.inf]]),
    ],
)
def test_rejects_inf_empty(X: object) -> None:
    """(NaN is a missing value: tests/learners/test_nbc_missing.py.)"""
    y = np.array(["+", "-"][: len(X)], dtype=object)
    with pytest.raises(ValueError):
        LoessNaiveBayes().fit(X, y)


def test_rejects_bad_labels_params_and_columns() -> None:
    X = pd.DataFrame({"dist": [0.1, 0.2, 0.3]})
    with pytest.raises(ValueError, match="labels"):
        LoessNaiveBayes().fit(X, np.array(["+", "-"], dtype=object))
    with pytest.raises(ValueError, match="missing"):
        LoessNaiveBayes().fit(X, np.array(["+", None, "-"], dtype=object))
    with pytest.raises(ValueError, match="window_proportion"):
        LoessNaiveBayes(window_proportion=0).fit(X, np.array([0, 1, 1]))
    with pytest.raises(ValueError, match="n_points"):
        LoessNaiveBayes(n_points=1).fit(X, np.array([0, 1, 1]))
    model = LoessNaiveBayes().fit(X, np.array([0, 1, 1]))
    with pytest.raises(ValueError, match="lacks"):
        model.predict_proba(pd.DataFrame({"ang": [0.0]}))
    with pytest.raises(ValueError, match="infinite value"):
        model.predict_proba(pd.DataFrame({"dist": [np.inf]}))


def test_sklearn_conventions() -> None:
    est = LoessNaiveBayes(window_proportion=0.5)
    assert est.get_params() == {"window_proportion": 0.5, "n_points": 50}
    twin = clone(est)
    assert twin.get_params() == est.get_params() and twin is not est
    X = pd.DataFrame({"dist": [0.1, 0.2, 0.3, 0.4]})
    y = np.array(["a", "b", "a", "b"])
    model = clone(est).fit(X, y)
    assert list(model.feature_names_in_) == ["dist"] and model.n_features_in_ == 1
    assert model.predict(X).shape == (4,)
    assert set(model.predict(X)) <= {"a", "b"}
