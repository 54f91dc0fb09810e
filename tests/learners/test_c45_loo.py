"""C45Classifier.loo_proba against the literal refit without each row (to 1e-12).

Robot-domain data from hypothesis (ties and duplicate rows are common), every
option combination, and the cases where a fold differs from the full fit in more
than its rows: a class held by one row, J48's 0.3 rule read on n - 1 rows, values
closer than J48's 1e-5 cut tolerance, a threshold held only by the removed row.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from hypothesis import given, settings
from hypothesis import strategies as st

from ermtrace.learners.c45 import C45Classifier

from .robot_strategies import ACTIONS, literal_loo, robot_sets

_options = st.fixed_dictionaries(
    {
        "confidence": st.sampled_from([0.25, 0.1, 0.45]),
        "min_objects": st.sampled_from([2, 1, 3]),
        "subtree_raising": st.booleans(),
        "collapse": st.booleans(),
    }
)


def _check(est: C45Classifier, X: pd.DataFrame, y: np.ndarray) -> None:
    got = est.loo_proba(X, y)
    assert got.shape == (len(y), len(np.unique(y)))
    np.testing.assert_allclose(got, literal_loo(est, X, y), rtol=0, atol=1e-12)


@settings(max_examples=60)
@given(robot_sets(max_size=60))
def test_loo_equals_refit_with_defaults(data: tuple[pd.DataFrame, np.ndarray]) -> None:
    X, y = data
    _check(C45Classifier(), X, y)


@settings(max_examples=40)
@given(robot_sets(max_size=50), _options)
def test_loo_equals_refit_for_every_option(
    data: tuple[pd.DataFrame, np.ndarray], options: dict
) -> None:
    X, y = data
    _check(C45Classifier(**options), X, y)


@settings(max_examples=8)
@given(robot_sets(min_size=120, max_size=160))
def test_loo_equals_refit_on_larger_sets(data: tuple[pd.DataFrame, np.ndarray]) -> None:
    X, y = data
    _check(C45Classifier(), X, y)


@st.composite
def mixed_sets(draw: st.DrawFn) -> tuple[pd.DataFrame, np.ndarray]:
    """1-3 numeric attributes (often from small value pools), 0-2 nominal ones with 2-5
    declared values (sometimes one unused), 2-3 classes."""
    n = draw(st.integers(3, 70))
    cols: dict[str, object] = {}
    for a in range(draw(st.integers(1, 3))):
        pool = draw(st.sampled_from([0, 3, 8]))
        if pool:
            values = draw(st.lists(st.integers(-50, 50), min_size=pool, max_size=pool))
            cols[f"x{a}"] = [values[draw(st.integers(0, pool - 1))] / 10 for _ in range(n)]
        else:
            cols[f"x{a}"] = draw(st.lists(st.integers(-500, 500), min_size=n, max_size=n))
            cols[f"x{a}"] = [v / 100 for v in cols[f"x{a}"]]
    for a in range(draw(st.integers(0, 2))):
        declared = [f"v{j}" for j in range(draw(st.integers(2, 5)))]
        used = declared[: draw(st.integers(1, len(declared)))]
        picks = draw(st.lists(st.sampled_from(used), min_size=n, max_size=n))
        cols[f"n{a}"] = pd.Categorical(picks, categories=declared)
    X = pd.DataFrame(cols)
    classes = ["a", "b", "c"][: draw(st.integers(2, 3))]
    noise = draw(st.lists(st.sampled_from(classes), min_size=n, max_size=n))
    # Mostly a learnable rule (so trees have structure), with some rows drawn at random.
    x0 = X["x0"].to_numpy()
    rule = (x0 > np.median(x0)).astype(int)
    if "n0" in X:
        rule = rule + X["n0"].cat.codes.to_numpy()
    keep = draw(st.lists(st.booleans(), min_size=n, max_size=n))
    y = np.array(
        [classes[r % len(classes)] if k else z for r, k, z in zip(rule, keep, noise, strict=True)],
        dtype=object,
    )
    return X, y


@settings(max_examples=40)
@given(mixed_sets(), _options)
def test_loo_equals_refit_on_mixed_attributes(
    data: tuple[pd.DataFrame, np.ndarray], options: dict
) -> None:
    X, y = data
    _check(C45Classifier(**options), X, y)


def _robot(n: int, seed: int, noise: float) -> tuple[pd.DataFrame, np.ndarray]:
    rng = np.random.default_rng(seed)
    ang = np.round(rng.uniform(-179.99, 180.0, n), 2)
    X = pd.DataFrame(
        {
            "dist": np.round(rng.uniform(0.0, 2.8, n), 3),
            "ang": ang,
            "action": pd.Categorical(rng.choice(ACTIONS, n), categories=ACTIONS),
        }
    )
    y = np.where(np.abs(ang) > 90, "+", "-")
    flip = rng.random(n) < noise
    y = np.where(flip, np.where(y == "+", "-", "+"), y).astype(object)
    return X, y


def test_loo_equals_refit_on_noisy_robot_data() -> None:
    for seed, noise in [(1, 0.05), (2, 0.2), (3, 0.5)]:
        X, y = _robot(150, seed, noise)
        _check(C45Classifier(), X, y)


def test_categorical_labels_keep_every_class_in_every_fold() -> None:
    X, y = _robot(40, 4, 0.1)
    y[7] = "?"  # the only row of its class
    cat = pd.Categorical(y, categories=["+", "-", "?"])
    est = C45Classifier()
    got = est.loo_proba(X, cat)
    want = np.array(
        [
            C45Classifier()
            .fit(X.drop(index=i), cat[np.arange(40) != i])
            .predict_proba(X.iloc[[i]])[0]
            for i in range(40)
        ]
    )
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    # With plain labels the fold without row 7 has two classes, so "?" gets 0 there.
    _check(est, X, y)
    assert est.loo_proba(X, y)[7, 2] == 0.0


def test_nominal_attribute_at_the_03_rule_boundary() -> None:
    # 3 declared values: counted in the average gain iff 3 < 0.3 * n; n = 11 counts it,
    # every fold (10 rows) does not.
    rng = np.random.default_rng(5)
    n = 11
    X = pd.DataFrame(
        {
            "a": pd.Categorical(rng.choice(["p", "q", "r"], n), categories=["p", "q", "r"]),
            "x": np.round(rng.uniform(0, 1, n), 3),
        }
    )
    y = np.where((X["a"] == "p") | (X["x"] > 0.7), "+", "-").astype(object)
    _check(C45Classifier(), X, y)
    _check(C45Classifier(min_objects=1), X, y)


def test_values_closer_than_the_cut_tolerance() -> None:
    rng = np.random.default_rng(6)
    base = np.repeat([1.0, 2.0, 3.0], 10) + rng.integers(0, 3, 30) * 4e-6
    X = pd.DataFrame({"v": base, "w": np.round(rng.uniform(0, 1, 30), 2)})
    y = np.where(base + rng.normal(0, 0.5, 30) > 2.0, "+", "-").astype(object)
    _check(C45Classifier(), X, y)


def test_threshold_held_only_by_the_removed_row() -> None:
    # Row 0 alone holds 0.45, the value just below the cut: without it the printed
    # threshold moves down and row 0 itself falls on the other side.
    X = pd.DataFrame({"v": [0.45, 0.1, 0.2, 0.3, 0.4, 0.6, 0.7, 0.8, 0.9, 1.0]})
    y = np.array(["-"] * 5 + ["+"] * 5, dtype=object)
    est = C45Classifier(min_objects=1)
    _check(est, X, y)
    assert str(est.fit(X, y)).count("v <= 0.45") == 1


@st.composite
def fragile_sets(draw: st.DrawFn) -> tuple[pd.DataFrame, np.ndarray]:
    """Small sets whose split choices a single row can change at any depth: 1-3 numeric
    attributes on tiny value pools (many ties), 0-2 nominal ones, 2-3 classes, labels
    from a two-level rule with a lot of noise, so folds change choices below other
    changed choices (the records of ``loo.py`` inside records)."""
    n = draw(st.integers(6, 45))
    cols: dict[str, object] = {}
    for a in range(draw(st.integers(1, 3))):
        pool = draw(st.integers(2, 7))
        values = draw(st.lists(st.integers(-20, 20), min_size=pool, max_size=pool))
        cols[f"x{a}"] = [values[draw(st.integers(0, pool - 1))] / 4 for _ in range(n)]
    for a in range(draw(st.integers(0, 2))):
        declared = [f"v{j}" for j in range(draw(st.integers(2, 4)))]
        cols[f"n{a}"] = pd.Categorical(
            draw(st.lists(st.sampled_from(declared), min_size=n, max_size=n)), categories=declared
        )
    X = pd.DataFrame(cols)
    classes = ["a", "b", "c"][: draw(st.integers(2, 3))]
    x0 = X["x0"].to_numpy()
    last = X.iloc[:, -1]
    second = last.cat.codes.to_numpy() if "n" in str(last.name) else last.to_numpy() > 0
    rule = (x0 > np.median(x0)).astype(int) * 2 + second.astype(int)
    noise = draw(st.lists(st.sampled_from(classes), min_size=n, max_size=n))
    keep = draw(st.lists(st.booleans(), min_size=n, max_size=n))
    y = np.array(
        [classes[r % len(classes)] if k else z for r, k, z in zip(rule, keep, noise, strict=True)],
        dtype=object,
    )
    return X, y


@settings(max_examples=150, deadline=None)
@given(fragile_sets(), _options)
def test_loo_is_bit_identical_to_refits_when_choices_change_at_any_depth(
    data: tuple[pd.DataFrame, np.ndarray], options: dict
) -> None:
    X, y = data
    est = C45Classifier(**options)
    np.testing.assert_array_equal(est.loo_proba(X, y), literal_loo(est, X, y))
