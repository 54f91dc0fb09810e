"""PaperSVM: kernel and scaling against a direct libsvm call, nominal expansion, the
Platt pieces (sigmoid fit, coupling), determinism, single class and bad input."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy.optimize import minimize
from sklearn.base import clone
from sklearn.svm import SVC

from ermtrace.learners._tabular import encode
from ermtrace.learners.svm import PaperSVM, multiclass_probability, sigmoid_predict, sigmoid_train

ACTIONS = ["left", "straight", "right"]


def robot(n: int, seed: int) -> tuple[pd.DataFrame, np.ndarray]:
    rng = np.random.default_rng(seed)
    ang = np.round(rng.uniform(-179.9, 180, n), 1)
    act = rng.choice(ACTIONS, n)
    X = pd.DataFrame(
        {
            "dist": np.round(rng.uniform(0, 2.8, n), 3),
            "ang": ang,
            "action": pd.Categorical(act, categories=ACTIONS),
        }
    )
    flip = rng.random(n) < 0.1
    y = np.where((np.abs(ang) > 90) ^ (act == "left") ^ flip, "+", "-").astype(object)
    return X, y


def by_hand(X: pd.DataFrame, train: pd.DataFrame) -> np.ndarray:
    cols = []
    for name in ("dist", "ang"):
        lo, hi = train[name].min(), train[name].max()
        cols.append((X[name].to_numpy() - lo) / (hi - lo))
    for a in ACTIONS:
        cols.append((X["action"] == a).to_numpy().astype(float))
    return np.column_stack(cols)


def test_kernel_and_scaling_match_a_direct_libsvm_call() -> None:
    X, y = robot(60, 1)
    model = PaperSVM().fit(X, y)
    assert model.n_columns_ == 5 and model.gamma_ == pytest.approx(0.2)
    direct = SVC(kernel="poly", degree=3, coef0=1.0, gamma=1 / 5, C=100.0).fit(by_hand(X, X), y)
    assert np.array_equal(model.svc_.support_, direct.support_)
    assert np.allclose(model.svc_.dual_coef_, direct.dual_coef_, rtol=0, atol=1e-12)
    test, _ = robot(40, 2)
    test.loc[0, "dist"] = 4.0  # beyond the training range: not clipped
    test.loc[1, "ang"] = -180.5
    got = model.pairwise_decision_function(test)[:, 0]
    # positive favours classes_[0] ('+'); scikit-learn's binary sign favours classes_[1]
    assert np.allclose(got, -direct.decision_function(by_hand(test, X)), rtol=0, atol=1e-12)
    scaled = model.expansion_.transform(encode(test, model.schema_))
    assert np.allclose(scaled, by_hand(test, X), rtol=0, atol=1e-15)
    assert scaled[0, 0] > 1.0 and scaled[1, 1] < 0.0


def test_zero_span_counts_as_one_and_nominal_expansion() -> None:
    X = pd.DataFrame(
        {
            "const": [2.0, 2.0, 2.0, 2.0],
            "flag": pd.Categorical(["a", "b", "a", "b"], categories=["a", "b"]),
            "one": pd.Categorical(["u"] * 4),
            "who": pd.Series(["x", "y", "z", "x"], dtype="str"),
        }
    )
    y = np.array(["+", "-", "+", "-"], dtype=object)
    model = PaperSVM().fit(X, y)
    # const: 1 column, binary flag: 1, single-valued: 1, three strings: 3
    assert model.n_columns_ == 6 and model.gamma_ == pytest.approx(1 / 6)
    test = pd.DataFrame(
        {
            "const": [2.5],
            "flag": pd.Categorical(["b"], categories=["a", "b"]),
            "one": pd.Categorical(["u"]),
            "who": pd.Series(["z"], dtype="str"),
        }
    )
    row = model.expansion_.transform(encode(test, model.schema_))[0]
    assert np.array_equal(row, [0.5, 1.0, 0.0, 0.0, 0.0, 1.0])
    unseen = test.assign(who=pd.Series(["new"], dtype="str"))
    assert np.array_equal(
        model.expansion_.transform(encode(unseen, model.schema_))[0, 3:], [0, 0, 0]
    )


def test_gamma_override_and_params() -> None:
    est = PaperSVM(gamma=0.5)
    assert clone(est).get_params()["gamma"] == 0.5
    X, y = robot(30, 3)
    assert est.fit(X, y).gamma_ == 0.5
    defaults = PaperSVM().get_params()
    assert (defaults["C"], defaults["degree"], defaults["coef0"]) == (100.0, 3, 1.0)
    assert defaults["loo"] == "exact"


def test_deterministic_for_a_seed() -> None:
    X, y = robot(40, 4)
    a = PaperSVM(random_state=7).fit(X, y)
    b = PaperSVM(random_state=7).fit(X, y)
    c = PaperSVM(random_state=8).fit(X, y)
    assert np.array_equal(a.predict_proba(X), b.predict_proba(X))
    assert np.array_equal(a.prob_a_, b.prob_a_) and np.array_equal(a.prob_b_, b.prob_b_)
    assert not np.allclose(a.prob_b_, c.prob_b_)  # the seed does choose the folds


def test_probabilities_follow_the_decision_and_sum_to_one() -> None:
    X, y = robot(60, 5)
    model = PaperSVM().fit(X, y)
    proba = model.predict_proba(X)
    assert np.allclose(proba.sum(axis=1), 1.0)
    expected = sigmoid_predict(
        model.pairwise_decision_function(X)[:, 0], model.prob_a_[0], model.prob_b_[0]
    )
    assert np.allclose(proba[:, 0], np.clip(expected, 1e-7, 1 - 1e-7))
    assert np.array_equal(model.predict(X), model.classes_[np.argmax(proba, axis=1)])


def test_sigmoid_train_reaches_the_regularised_maximum_likelihood() -> None:
    rng = np.random.default_rng(0)
    dec = rng.normal(0, 2, 80)
    labels = np.where(dec + rng.normal(0, 1.5, 80) > 0, 1, -1)
    a, b = sigmoid_train(dec, labels)
    n_pos, n_neg = (labels > 0).sum(), (labels < 0).sum()
    t = np.where(labels > 0, (n_pos + 1) / (n_pos + 2), 1 / (n_neg + 2))

    def nll(ab: np.ndarray) -> float:
        p = 1 / (1 + np.exp(dec * ab[0] + ab[1]))
        return float(-np.sum(t * np.log(p) + (1 - t) * np.log(1 - p)))

    ref = minimize(nll, np.zeros(2), method="BFGS", options={"gtol": 1e-10})
    assert (a, b) == pytest.approx(tuple(ref.x), abs=1e-4)
    assert a < 0  # larger decision values mean the positive class


def test_multiclass_coupling_recovers_consistent_pairwise_probabilities() -> None:
    p = np.array([0.5, 0.3, 0.2])
    r = p[:, None] / (p[:, None] + p[None, :])
    np.fill_diagonal(r, 0)
    assert multiclass_probability(r) == pytest.approx(p, abs=1e-3)


def test_three_classes() -> None:
    X, y = robot(45, 6)
    y = np.where(X["action"] == "straight", "s", y).astype(object)
    model = PaperSVM().fit(X, y)
    assert model.pairs_ == [(0, 1), (0, 2), (1, 2)]
    proba = model.predict_proba(X)
    assert proba.shape == (45, 3) and np.allclose(proba.sum(axis=1), 1.0)
    straight = (X["action"] == "straight").to_numpy()
    assert np.all((model.predict(X) == "s") == straight)  # separable by the action column


def test_platt_parameters_agree_with_libsvms_own() -> None:
    """libsvm's -b 1 (scikit-learn's deprecated probability=True, here only as an oracle)
    draws other folds, so A and B agree only to the fold-to-fold spread."""
    import warnings

    X, y = robot(45, 6)
    y = np.where(X["action"] == "straight", "s", y).astype(object)
    model = PaperSVM().fit(X, y)
    # The oracle exists in every scikit-learn this project supports; if a release
    # removes it, this test must fail (and get another oracle), not skip.
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FutureWarning)
        oracle = SVC(
            kernel="poly",
            degree=3,
            coef0=1.0,
            gamma=0.2,
            C=100.0,
            probability=True,
            random_state=0,
        ).fit(by_hand(X, X), np.searchsorted(model.classes_, y))
    prob_a, prob_b = oracle.probA_, oracle.probB_
    # pairs (+, s) and (-, s) are well separated, so their sigmoids are stable
    assert model.prob_a_[1:] == pytest.approx(prob_a[1:], abs=0.05)
    assert model.prob_b_[1:] == pytest.approx(prob_b[1:], abs=0.05)


def test_tiny_sets_get_platt_probabilities() -> None:
    X = pd.DataFrame({"dist": [0.1, 2.0]})
    model = PaperSVM().fit(X, np.array(["+", "-"], dtype=object))
    proba = model.predict_proba(X)
    assert np.allclose(proba.sum(axis=1), 1.0) and np.all((proba > 0) & (proba < 1))


def test_single_class() -> None:
    X, _ = robot(5, 7)
    model = PaperSVM().fit(X, np.array(["+"] * 5, dtype=object))
    assert model.predict_proba(X) == pytest.approx(np.ones((5, 1)))
    two = PaperSVM().fit(X, pd.Categorical(["-"] * 5, categories=["+", "-"]))
    assert np.array_equal(two.predict_proba(X), np.tile([0.0, 1.0], (5, 1)))


@pytest.mark.parametrize(
    "X",
    [
        pd.DataFrame({"dist": [0.1, np.nan]}),
        pd.DataFrame({"dist": [0.1, -np.inf]}),
        pd.DataFrame({"dist": pd.Series([], dtype=float)}),
        pd.DataFrame(index=[0, 1]),
    ],
)
def test_rejects_nan_inf_empty(X: pd.DataFrame) -> None:
    with pytest.raises(ValueError):
        PaperSVM().fit(X, np.array(["+", "-"][: len(X)], dtype=object))


def test_refuses_missing_values_naming_row_and_column() -> None:
    X = pd.DataFrame({"dist": [0.1, 0.2, np.nan], "ang": [1.0, 2.0, 3.0]})
    y = np.array(["+", "-", "+"], dtype=object)
    with pytest.raises(ValueError, match=r"column 'dist' is missing in row 2"):
        PaperSVM().fit(X, y)
    fitted = PaperSVM().fit(X.fillna(0.3), y)
    with pytest.raises(ValueError, match=r"column 'dist' is missing in row 2"):
        fitted.predict_proba(X)


def test_rejects_bad_params() -> None:
    X, y = robot(10, 8)
    for bad in (
        {"C": 0},
        {"degree": -1},
        {"gamma": -1.0},
        {"loo": "fast"},
        {"probability_folds": 1},
    ):
        with pytest.raises(ValueError):
            PaperSVM(**bad).fit(X, y)


def test_empty_category_gets_zero_and_numpy_input_works() -> None:
    X, y = robot(30, 9)
    cat = pd.Categorical(y, categories=["+", "-", "?"])
    model = PaperSVM().fit(X, cat)
    assert list(model.classes_) == ["+", "-", "?"] and model.pairs_ == [(0, 1)]
    proba = model.predict_proba(X)
    assert np.all(proba[:, 2] == 0) and np.allclose(proba.sum(axis=1), 1.0)
    plain = PaperSVM().fit(X, y)
    assert np.array_equal(proba[:, :2], plain.predict_proba(X))
    Z = X[["dist", "ang"]].to_numpy()
    from_numpy = PaperSVM().fit(Z, y)
    from_frame = PaperSVM().fit(pd.DataFrame(Z), y)
    assert np.array_equal(from_numpy.predict_proba(Z), from_frame.predict_proba(pd.DataFrame(Z)))
    assert from_numpy.n_columns_ == 2
