"""C45Classifier as an estimator: conventions, input checks, edge cases, rendering."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from sklearn.base import clone

from ermtrace.learners.c45 import C45Classifier

ACTIONS = ["left", "straight", "right"]


def _frame(ang: list[float], action: list[str]) -> pd.DataFrame:
    return pd.DataFrame({"ang": ang, "action": pd.Categorical(action, categories=ACTIONS)})


def test_params_are_stored_as_given_and_clone() -> None:
    est = C45Classifier(confidence=0.1, min_objects=3, subtree_raising=False, collapse=False)
    assert est.get_params() == {
        "confidence": 0.1,
        "min_objects": 3,
        "subtree_raising": False,
        "collapse": False,
    }
    copy = clone(est)
    assert copy.get_params() == est.get_params()
    assert C45Classifier().get_params()["confidence"] == 0.25
    assert C45Classifier().get_params()["min_objects"] == 2


def test_single_class_is_one_leaf_with_probability_one() -> None:
    X = _frame([10.0, -20.0, 30.0], ["left", "right", "left"])
    model = C45Classifier().fit(X, np.array(["+", "+", "+"], dtype=object))
    assert list(model.classes_) == ["+"]
    assert model.n_leaves_ == 1 and model.tree_size_ == 1
    np.testing.assert_array_equal(model.predict_proba(X), [[1.0], [1.0], [1.0]])
    assert model.export_text() == ": + (3.0)"
    assert list(model.predict(X)) == ["+", "+", "+"]


def test_categorical_labels_keep_declared_classes() -> None:
    X = _frame([10.0, -20.0, 30.0], ["left", "right", "left"])
    y = pd.Categorical(["-", "-", "-"], categories=["+", "-"])
    model = C45Classifier().fit(X, y)
    assert list(model.classes_) == ["+", "-"]
    np.testing.assert_array_equal(model.predict_proba(X)[0], [0.0, 1.0])


@pytest.mark.parametrize("bad", [np.inf, -np.inf])
def test_rejects_inf(bad: float) -> None:
    """(NaN is a missing value: the ``missing_*`` J48 fixtures, test_c45_missing.py.)"""
    X = pd.DataFrame({"ang": [1.0, bad, 3.0]})
    with pytest.raises(ValueError, match=r"infinite value \(row 1\)"):
        C45Classifier().fit(X, ["+", "-", "+"])
    good = C45Classifier().fit(pd.DataFrame({"ang": [1.0, 2.0, 3.0]}), ["+", "-", "+"])
    with pytest.raises(ValueError, match="infinite value"):
        good.predict_proba(X)


def test_rejects_empty_input_and_bad_params() -> None:
    with pytest.raises(ValueError, match="empty"):
        C45Classifier().fit(pd.DataFrame({"ang": []}), [])
    with pytest.raises(ValueError, match="labels"):
        C45Classifier().fit(pd.DataFrame({"ang": [1.0, 2.0]}), ["+"])
    with pytest.raises(ValueError, match="confidence"):
        C45Classifier(confidence=0.0).fit(pd.DataFrame({"ang": [1.0, 2.0]}), ["+", "-"])
    with pytest.raises(ValueError, match="min_objects"):
        C45Classifier(min_objects=0).fit(pd.DataFrame({"ang": [1.0, 2.0]}), ["+", "-"])


def _action_tree() -> tuple[C45Classifier, pd.DataFrame]:
    # action alone decides: left -> +, straight -> -, right never seen in training.
    X = _frame([0.0] * 12, ["left"] * 6 + ["straight"] * 6)
    y = np.array(["+"] * 6 + ["-"] * 5 + ["+"], dtype=object)
    return C45Classifier(min_objects=1).fit(X, y), X


def test_empty_branch_predicts_parent_distribution() -> None:
    model, _ = _action_tree()
    assert model.export_text().splitlines() == [
        "action = left: + (6.0)",
        "action = straight: - (6.0/1.0)",
        "action = right: + (0.0)",
    ]
    got = model.predict_proba(_frame([0.0], ["right"]))
    np.testing.assert_allclose(got, [[7 / 12, 5 / 12]])


def test_value_outside_the_fitted_categories_gets_node_distribution() -> None:
    model, _ = _action_tree()
    X = pd.DataFrame(
        {
            "ang": [0.0, 0.0],
            "action": pd.Categorical(["reverse", "left"], categories=["reverse", "left"]),
        }
    )
    np.testing.assert_allclose(model.predict_proba(X), [[7 / 12, 5 / 12], [1.0, 0.0]])


def test_strings_without_categories_are_nominal_in_sorted_order() -> None:
    X = pd.DataFrame({"a": ["q", "p", "q", "p", "r", "r"]})
    model = C45Classifier(min_objects=1).fit(X, ["-", "+", "-", "+", "+", "+"])
    assert [line.split(":")[0] for line in model.export_text().splitlines()] == [
        "a = p",
        "a = q",
        "a = r",
    ]


def test_numpy_input_is_all_numeric() -> None:
    X = np.array([[0.1], [0.2], [0.3], [0.7], [0.8], [0.9]])
    y = np.array(["-", "-", "-", "+", "+", "+"], dtype=object)
    model = C45Classifier().fit(X, y)
    assert model.export_text().splitlines() == ["0 <= 0.3: - (3.0)", "0 > 0.3: + (3.0)"]
    np.testing.assert_array_equal(model.predict(np.array([[0.3], [0.31]])), ["-", "+"])
    assert model.loo_proba(X, y).shape == (6, 2)


def test_threshold_is_a_training_value_and_ties_go_left() -> None:
    X = pd.DataFrame({"d": [1.0, 1.0, 2.0, 2.0, 3.5, 4.0, 4.0, 5.0]})
    y = ["-", "-", "-", "-", "+", "+", "+", "+"]
    model = C45Classifier().fit(X, y)
    assert model.export_text().splitlines()[0] == "d <= 2: - (4.0)"
    np.testing.assert_array_equal(model.predict(pd.DataFrame({"d": [2.0, 2.5]})), ["-", "+"])


def test_str_has_j48_header_and_footer() -> None:
    model, _ = _action_tree()
    text = str(model)
    assert text.startswith("J48 pruned tree\n------------------\n\naction = left")
    assert "Number of Leaves  : \t3" in text and "Size of the tree : \t4" in text


def test_loo_needs_two_rows() -> None:
    with pytest.raises(ValueError, match="two rows"):
        C45Classifier().loo_proba(pd.DataFrame({"d": [1.0]}), ["+"])


def test_no_attributes_gives_the_class_frequencies() -> None:
    model = C45Classifier().fit(pd.DataFrame(index=range(4)), ["a", "b", "a", "a"])
    np.testing.assert_allclose(
        model.predict_proba(pd.DataFrame(index=range(2))), [[0.75, 0.25]] * 2
    )


def test_pickles_and_predicts_the_same() -> None:
    import pickle

    model, X = _action_tree()
    again = pickle.loads(pickle.dumps(model))
    np.testing.assert_array_equal(again.predict_proba(X), model.predict_proba(X))
    assert str(again) == str(model)


def test_loo_does_not_change_the_fitted_model() -> None:
    model, X = _action_tree()
    before = str(model)
    y = np.array(["+"] * 6 + ["-"] * 5 + ["+"], dtype=object)
    model.loo_proba(X.iloc[:6], y[:6])
    assert str(model) == before


def test_add_errs_cases() -> None:
    from ermtrace.learners.c45.stats import add_errs

    assert add_errs(6.0, 0.0, 0.25) == pytest.approx(6 * (1 - 0.25 ** (1 / 6)), abs=1e-15)
    base = 6 * (1 - 0.25 ** (1 / 6))
    assert add_errs(6.0, 0.5, 0.25) == pytest.approx(base + 0.5 * (add_errs(6.0, 1.0, 0.25) - base))
    assert add_errs(2.0, 1.6, 0.25) == pytest.approx(0.4)  # e + 0.5 >= N: N - e
    z = 0.6744897501960817  # Phi^-1(0.75)
    n, e = 20.0, 3.0
    f = (e + 0.5) / n
    r = (f + z * z / (2 * n) + z * np.sqrt(f / n - f * f / n + z * z / (4 * n * n))) / (
        1 + z * z / n
    )
    assert add_errs(n, e, 0.25) == pytest.approx(r * n - e, abs=1e-12)
    assert add_errs(20.0, 3.0, 0.6) == 0.0  # CF above 0.5: no correction, as Weka


def test_warm_up_compiles_every_kernel_real_fits_use() -> None:
    from ermtrace.learners.c45 import loo, tree, warm_up

    warm_up()
    kernels = [tree.fit_kernel, tree.predict_kernel, loo.loo_kernel]
    before = [list(k.signatures) for k in kernels]
    rng = np.random.default_rng(0)
    X = pd.DataFrame(
        {
            "dist": np.round(rng.uniform(0, 2.8, 40), 3),
            "ang": np.round(rng.uniform(-180, 180, 40), 1),
            "action": pd.Categorical(rng.choice(ACTIONS, 40), categories=ACTIONS),
        }
    )
    y = np.where(np.abs(X["ang"]) > 90, "+", "-").astype(object)
    model = C45Classifier().fit(X, y)
    model.predict_proba(X)
    model.loo_proba(X, y)
    Z = X[["dist", "ang"]].to_numpy()
    C45Classifier().fit(Z, y).predict(Z)
    assert [list(k.signatures) for k in kernels] == before
    assert all(before)
