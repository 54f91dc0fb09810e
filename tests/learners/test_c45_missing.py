"""C45Classifier with missing values beyond the J48 fixtures (tests/fixtures/c45/missing_*):
exact leave-one-out against refits, the engine's encoded path against the frame API,
and a complete-data tree applied to rows with missing values."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from ermtrace.learners.c45 import C45Classifier
from ermtrace.learners.encoded import EncodedData

from .robot_strategies import literal_loo


def _table(seed: int, n: int, rate: float) -> tuple[pd.DataFrame, np.ndarray]:
    rng = np.random.default_rng(seed)
    ang = np.round(rng.uniform(-180, 180, n), 1)
    dist = np.round(rng.uniform(0, 3, n), 2)
    action = pd.Categorical(
        rng.choice(["left", "straight", "right"], n), ["left", "straight", "right"]
    )
    y = np.where((np.abs(ang) > 90) ^ (rng.random(n) < 0.1), "+", "-").astype(object)
    X = pd.DataFrame({"dist": dist, "ang": ang, "action": action})
    for name in X.columns:
        X.loc[rng.random(n) < rate, name] = np.nan
    return X, y


@pytest.mark.parametrize(("seed", "rate"), [(0, 0.1), (1, 0.3)])
def test_loo_with_missing_values_equals_refits(seed: int, rate: float) -> None:
    X, y = _table(seed, 30, rate)
    est = C45Classifier()
    np.testing.assert_allclose(est.loo_proba(X, y), literal_loo(est, X, y), rtol=0, atol=1e-12)


def test_encoded_path_equals_the_frame_api() -> None:
    X, y = _table(2, 40, 0.2)
    test, _ = _table(3, 50, 0.2)
    classes = np.unique(y)
    codes = np.searchsorted(classes, y)
    data = EncodedData.from_frame(X)
    core = C45Classifier().fit_encoded(data, codes, 2)
    frame = C45Classifier().fit(X, y)
    np.testing.assert_array_equal(
        core.predict_proba_encoded(EncodedData.from_frame(test, data.schema)),
        frame.predict_proba(test),
    )
    np.testing.assert_allclose(
        C45Classifier().loo_proba_encoded(data, codes, 2),
        C45Classifier().loo_proba(X, y),
        rtol=0,
        atol=1e-12,
    )


def test_a_complete_data_tree_mixes_the_branches_of_a_missing_value() -> None:
    rng = np.random.default_rng(4)
    ang = np.round(rng.uniform(-180, 180, 60), 1)
    X = pd.DataFrame({"ang": ang, "dist": np.round(rng.uniform(0, 3, 60), 2)})
    y = np.where(ang > 0, "+", "-").astype(object)
    model = C45Classifier().fit(X, y)
    assert model.n_leaves_ == 2 and model.tree_.attr(0) == 0  # ang <= t: -, ang > t: +
    n_minus, n_plus = (ang <= 0).sum(), (ang > 0).sum()
    got = model.predict_proba(pd.DataFrame({"ang": [np.nan], "dist": [1.0]}))
    # J48: each branch's distribution times its share of the node's training rows
    np.testing.assert_allclose(got, [[n_plus / 60, n_minus / 60]], rtol=0, atol=1e-15)
    assert model.predict_proba(pd.DataFrame({"ang": [5.0], "dist": [np.nan]})).tolist() == [
        [1.0, 0.0]
    ]
