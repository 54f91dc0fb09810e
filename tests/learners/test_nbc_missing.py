"""LoessNaiveBayes with missing values: left out of the product, as Orange's naive Bayes
does (docs/learners.md), against the formula written out here; exact leave-one-out
against refits; the encoded path against the frame API."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from ermtrace.learners.encoded import EncodedData
from ermtrace.learners.nbc import LoessNaiveBayes

from .robot_strategies import literal_loo
from .test_nbc import literal_loess


def _table(seed: int, n: int, rate: float) -> tuple[pd.DataFrame, np.ndarray]:
    """Two continuous columns (few distinct values) and one nominal, each missing at
    ``rate``; two classes."""
    rng = np.random.default_rng(seed)
    dist = np.round(rng.uniform(0, 2.8, n), 1)
    ang = np.round(rng.uniform(-180, 180, n) / 15) * 15
    act = rng.choice(["left", "straight", "right"], n)
    y = np.where(dist + rng.normal(0, 0.5, n) > 1.4, "+", "-").astype(object)
    dist[rng.random(n) < rate] = np.nan
    ang[rng.random(n) < rate] = np.nan
    action = pd.Categorical(act, categories=["left", "straight", "right"])
    action[rng.random(n) < rate] = np.nan
    return pd.DataFrame({"dist": dist, "ang": ang, "action": action}), y


def _literal(X: pd.DataFrame, y: np.ndarray, test: pd.DataFrame, p: float) -> np.ndarray:
    """The posterior with missing values left out, from the definition: prior over all
    rows; each attribute's P(c | a) from the rows where it is known (LOESS with the
    window a share of those rows; class frequencies of a nominal value); a row's product
    takes only the attributes it has."""
    classes = np.unique(y)
    codes = np.searchsorted(classes, y)
    k = len(classes)
    prior = np.bincount(codes, minlength=k) / len(y)
    out = np.empty((len(test), k))
    for r in range(len(test)):
        product = prior.copy()
        for name in X.columns:
            value = test[name].iloc[r]
            if pd.isna(value):
                continue
            known = X[name].notna().to_numpy()
            if isinstance(X[name].dtype, pd.CategoricalDtype):
                counts = np.bincount(codes[known & (X[name] == value).to_numpy()], minlength=k)
                if counts.sum() == 0:
                    continue
                factor = counts / counts.sum()
            else:
                x = X[name].to_numpy()[known]
                factor = literal_loess(x, codes[known], k, p, np.array([value]))[0]
            product = product * factor / np.where(prior > 0, prior, 1.0)
        out[r] = product / product.sum()
    return out


@pytest.mark.parametrize(("seed", "rate", "p"), [(0, 0.1, 0.25), (1, 0.3, 0.5), (2, 0.5, 0.1)])
def test_missing_attributes_are_left_out_of_the_product(seed: int, rate: float, p: float) -> None:
    X, y = _table(seed, 50, rate)
    test, _ = _table(seed + 100, 30, rate)
    model = LoessNaiveBayes(window_proportion=p).fit(X, y)
    expected = _literal(X, y, test, p)
    assert model.predict_proba(test) == pytest.approx(expected, rel=1e-9, abs=1e-12)
    assert model.prior_ == pytest.approx(np.bincount(np.searchsorted(["+", "-"], y)) / len(y))


def test_a_row_missing_everything_gets_the_prior() -> None:
    X, y = _table(3, 40, 0.2)
    model = LoessNaiveBayes().fit(X, y)
    blank = pd.DataFrame(
        {
            "dist": [np.nan],
            "ang": [np.nan],
            "action": pd.Categorical([None], categories=["left", "straight", "right"]),
        }
    )
    assert model.predict_proba(blank) == pytest.approx(model.prior_[None, :], abs=1e-15)


def test_a_column_missing_in_every_training_row_contributes_nothing() -> None:
    X, y = _table(4, 40, 0.1)
    gone = X.assign(dist=np.nan)
    without = LoessNaiveBayes().fit(X[["ang", "action"]], y)
    model = LoessNaiveBayes().fit(gone, y)
    test, _ = _table(5, 20, 0.1)
    np.testing.assert_array_equal(
        model.predict_proba(test), without.predict_proba(test[["ang", "action"]])
    )
    assert len(model.curves_["dist"].points) == 0


def test_numpy_input_with_nan() -> None:
    X, y = _table(6, 40, 0.2)
    num = X[["dist", "ang"]].to_numpy()
    model = LoessNaiveBayes().fit(num, y)
    frame = LoessNaiveBayes().fit(X[["dist", "ang"]], y)
    np.testing.assert_array_equal(model.predict_proba(num), frame.predict_proba(X[["dist", "ang"]]))
    with pytest.raises(ValueError, match="infinity"):
        model.predict_proba(np.array([[np.inf, 0.0]]))


@pytest.mark.parametrize(("seed", "rate", "p"), [(7, 0.1, 0.1), (8, 0.3, 0.5), (9, 0.6, 0.25)])
def test_loo_with_missing_values_equals_refits(seed: int, rate: float, p: float) -> None:
    X, y = _table(seed, 45, rate)
    est = LoessNaiveBayes(window_proportion=p)
    np.testing.assert_allclose(est.loo_proba(X, y), literal_loo(est, X, y), rtol=0, atol=1e-12)


def test_loo_when_a_column_is_known_in_one_or_two_rows() -> None:
    X, y = _table(10, 30, 0.0)
    X["dist"] = np.nan
    X.loc[[3, 17], "dist"] = [0.5, 2.5]
    X.loc[5:, "ang"] = np.nan
    X.loc[[4], "ang"] = 30.0
    est = LoessNaiveBayes()
    np.testing.assert_allclose(est.loo_proba(X, y), literal_loo(est, X, y), rtol=0, atol=1e-12)


def test_encoded_path_equals_the_frame_api() -> None:
    X, y = _table(11, 60, 0.25)
    test, _ = _table(12, 1200, 0.25)  # a test set large enough for the distinct-value path
    classes = np.unique(y)
    codes = np.searchsorted(classes, y)
    data = EncodedData.from_frame(X)
    frame = LoessNaiveBayes().fit(X, y)
    core = LoessNaiveBayes().fit_encoded(data, codes, 2)
    np.testing.assert_array_equal(
        core.predict_proba_encoded(EncodedData.from_frame(test, data.schema)),
        frame.predict_proba(test),
    )
    np.testing.assert_array_equal(
        LoessNaiveBayes().loo_proba_encoded(data, codes, 2), LoessNaiveBayes().loo_proba(X, y)
    )
