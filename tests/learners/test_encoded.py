"""EncodedData: the engine's once-per-analysis encoding round-trips and slices like the table."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from ermtrace.learners._tabular import MISSING, encode, first_missing, infer_schema, refuse_missing
from ermtrace.learners.encoded import EncodedData, place_on_classes, supports_encoded


def _robot_frame(n: int, seed: int = 0) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    return pd.DataFrame(
        {
            "dist": rng.uniform(0.1, 2.0, n),
            "ang": rng.uniform(-180, 180, n),
            "action": pd.Categorical(
                rng.choice(["left", "straight", "right"], n),
                categories=["left", "straight", "right"],
            ),
        }
    )


def test_round_trip_equals_the_table() -> None:
    X = _robot_frame(30)
    D = EncodedData.from_frame(X)
    assert len(D) == 30 and D.stable
    back = D.to_frame()
    pd.testing.assert_frame_equal(back, X)
    again = encode(back, D.schema)
    np.testing.assert_array_equal(again.continuous, D.continuous)
    np.testing.assert_array_equal(again.nominal, D.nominal)


def test_take_and_concat_equal_encoding_the_rows() -> None:
    X = _robot_frame(20, seed=3)
    D = EncodedData.from_frame(X)
    rows = np.array([5, 0, 19, 7])
    sub = D.take(rows)
    ref = encode(X.iloc[rows], D.schema)
    np.testing.assert_array_equal(sub.continuous, ref.continuous)
    np.testing.assert_array_equal(sub.nominal, ref.nominal)
    both = EncodedData.concat([D.take(np.arange(10)), D.take(np.arange(10, 20))])
    np.testing.assert_array_equal(both.continuous, D.continuous)
    np.testing.assert_array_equal(both.nominal, D.nominal)


def test_concat_refuses_other_schemas() -> None:
    a = EncodedData.from_frame(_robot_frame(4))
    b = EncodedData.from_frame(pd.DataFrame({"x": [1.0, 2.0]}))
    with pytest.raises(ValueError, match="different schemas"):
        EncodedData.concat([a, b])


def test_string_columns_are_not_stable() -> None:
    X = pd.DataFrame({"x": [1.0, 2.0, 3.0], "c": ["a", "b", "a"]})
    assert not EncodedData.from_frame(X).stable


def test_boundary_validates() -> None:
    X = _robot_frame(5)
    X.loc[2, "dist"] = np.inf
    with pytest.raises(ValueError, match=r"'dist' has an infinite value \(row 2\)"):
        EncodedData.from_frame(X)


def test_missing_values_are_nan_and_the_missing_code() -> None:
    X = _robot_frame(5)
    X.loc[2, "dist"] = np.nan
    X.loc[3, "action"] = None
    E = EncodedData.from_frame(X)
    assert np.isnan(E.continuous[2, 0]) and E.nominal[3, 0] == MISSING
    assert first_missing(E) == (2, "dist")
    with pytest.raises(
        ValueError, match=r"svm cannot take missing values: column 'dist' is missing in row 2"
    ):
        refuse_missing("svm", E)
    assert first_missing(EncodedData.from_frame(_robot_frame(5))) is None


def test_empty_keeps_schema() -> None:
    schema = infer_schema(_robot_frame(3))
    E = EncodedData.empty(schema)
    assert len(E) == 0 and E.continuous.shape == (0, 2) and E.nominal.shape == (0, 1)


def test_place_on_classes() -> None:
    P = np.array([[0.25, 0.75]])
    np.testing.assert_array_equal(place_on_classes(P, np.array([0, 2]), 3), [[0.25, 0.0, 0.75]])
    assert place_on_classes(P, np.array([0, 1]), 2) is P


def test_supports_encoded_is_duck_typed() -> None:
    class Full:
        def fit_encoded(self, data, y, n_classes):
            return self

        def predict_proba_encoded(self, data):
            return np.zeros((len(data), 2))

        def loo_proba_encoded(self, data, y, n_classes):
            return np.zeros((len(data), 2))

    assert supports_encoded(Full())
    assert not supports_encoded(object())
