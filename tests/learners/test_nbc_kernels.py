"""nbc's compiled kernels against the array formulation they replaced, bit for bit.

The reference below is the previous implementation written with numpy over the
public LOESS functions (``fit_loess`` curves, ``loo_curve_values``): the prior times
P(c | a) / P(c) per attribute, unseen nominal values skipped, the uniform and the
single-class rules. The kernels must give exactly the same numbers.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from hypothesis import given, settings
from hypothesis import strategies as st

from ermtrace.learners.encoded import EncodedData
from ermtrace.learners.nbc import LoessNaiveBayes, warm_up
from ermtrace.learners.nbc.loess import fit_loess, loo_curve_values

from .test_nbc_encoded import encoded_problems


def combine(prior: np.ndarray, factors: list[np.ndarray], present: np.ndarray) -> np.ndarray:
    denom = np.where(prior > 0, prior, 1.0)
    product = prior.copy()
    for p in factors:
        skip = np.isnan(p[:, 0])
        product = np.where(skip[:, None], product, product * (p / denom))
    total = product.sum(axis=1)
    n_present = present.sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = product / total[:, None]
    zero = total == 0
    out[zero] = present[zero] / n_present[zero, None]
    single = n_present == 1
    out[single] = present[single].astype(np.float64)
    return out


def reference_proba(
    D: EncodedData, y: np.ndarray, k: int, T: EncodedData, p: float, points: int
) -> np.ndarray:
    counts = np.bincount(y, minlength=k).astype(np.float64)
    prior = np.broadcast_to(counts / len(D), (len(T), k))
    factors = [
        fit_loess(D.continuous[:, j], y, k, p, points)(T.continuous[:, j])
        for j in range(D.continuous.shape[1])
    ]
    for j, i in enumerate(D.schema.nominal):
        table = np.zeros((len(D.schema.columns[i].values), k))
        np.add.at(table, (D.nominal[:, j], y), 1.0)
        rows = table[np.maximum(T.nominal[:, j], 0)]
        seen = (T.nominal[:, j] >= 0) & (rows.sum(axis=1) > 0)
        with np.errstate(invalid="ignore"):
            f = rows / rows.sum(axis=1, keepdims=True)
        f[~seen] = np.nan
        factors.append(f)
    return combine(prior, factors, np.broadcast_to(counts > 0, prior.shape))


def reference_loo(D: EncodedData, y: np.ndarray, k: int, p: float, points: int) -> np.ndarray:
    n = len(D)
    own = np.zeros((n, k))
    own[np.arange(n), y] = 1.0
    counts = np.bincount(y, minlength=k).astype(np.float64)[None, :] - own
    factors = [
        loo_curve_values(D.continuous[:, j], y, k, p, points) for j in range(D.continuous.shape[1])
    ]
    for j, i in enumerate(D.schema.nominal):
        table = np.zeros((len(D.schema.columns[i].values), k))
        np.add.at(table, (D.nominal[:, j], y), 1.0)
        rows = table[D.nominal[:, j]] - own
        size = rows.sum(axis=1)
        with np.errstate(invalid="ignore"):
            f = rows / size[:, None]
        f[size == 0] = np.nan
        factors.append(f)
    return combine(counts / (n - 1), factors, counts > 0)


@settings(max_examples=80, deadline=None)
@given(encoded_problems(max_size=60), st.sampled_from([0.1, 0.3, 1.0]), st.sampled_from([2, 5, 50]))
def test_kernels_equal_the_array_formulation(
    problem: tuple[EncodedData, np.ndarray, int, EncodedData], p: float, points: int
) -> None:
    D, y, k, T = problem
    est = LoessNaiveBayes(window_proportion=p, n_points=points)
    # over all k classes (an absent one included), as a Categorical y's fit is
    model = est.fit_encoded(D, y, k)
    present = np.unique(y)
    local = np.searchsorted(present, y)
    got = model.predict_proba_encoded(T)[:, present]
    assert np.array_equal(got, reference_proba(D, local, len(present), T, p, points))
    assert np.array_equal(
        est.loo_proba_encoded(D, y, k)[:, present],
        reference_loo(D, local, len(present), p, points),
    )


@settings(max_examples=15, deadline=None)
@given(encoded_problems(max_size=40), st.sampled_from([0.1, 1.0]), st.integers(0, 2**32 - 1))
def test_a_large_test_set_is_predicted_on_its_distinct_values(
    problem: tuple[EncodedData, np.ndarray, int, EncodedData], p: float, seed: int
) -> None:
    """From 1000 rows the curves are evaluated once per distinct value: same numbers."""
    D, y, k, T = problem
    rows = np.random.default_rng(seed).integers(0, len(T), 1500)
    big = T.take(rows)  # many repeats of each value, as in a test grid
    model = LoessNaiveBayes(window_proportion=p).fit_encoded(D, y, k)
    present = np.unique(y)
    local = np.searchsorted(present, y)
    got = model.predict_proba_encoded(big)[:, present]
    assert np.array_equal(got, reference_proba(D, local, len(present), big, p, 50))
    assert np.array_equal(got, model.predict_proba_encoded(T)[:, present][rows])


def test_nominal_only_and_continuous_only_rows() -> None:
    rng = np.random.default_rng(4)
    X = pd.DataFrame(
        {"d": np.round(rng.uniform(0, 2, 30), 1), "a": pd.Categorical(rng.choice(["l", "r"], 30))}
    )
    y = rng.integers(0, 2, 30)
    for cols in (["d"], ["a"]):
        D = EncodedData.from_frame(X[cols])
        got = LoessNaiveBayes().fit_encoded(D, y, 2).predict_proba_encoded(D)
        assert np.array_equal(got, reference_proba(D, y, 2, D, 0.1, 50))
        assert np.array_equal(
            LoessNaiveBayes().loo_proba_encoded(D, y, 2), reference_loo(D, y, 2, 0.1, 50)
        )


def test_warm_up_runs() -> None:
    warm_up()  # compiles or loads every kernel; a second call is only calls
    warm_up()


@settings(max_examples=60, deadline=None)
@given(
    encoded_problems(max_size=60),
    st.sampled_from([0.1, 0.3, 1.0]),
    st.integers(0, 2**32 - 1),
)
def test_the_own_class_path_equals_the_array_formulation(
    problem: tuple[EncodedData, np.ndarray, int, EncodedData], p: float, seed: int
) -> None:
    """``loo_own_many`` (each row's own class only: ``core._nbc_loo_own_kernel``, each
    column's values written straight into the rows they belong to) gives the
    reference's leave-one-out probability of each row's own class, bit for bit, on a
    set given as rows of a packed table in another order (as the pair search gives a
    merged set); with missing values, the full path's own column."""
    D, y, k, _ = problem
    rng = np.random.default_rng(seed)
    est = LoessNaiveBayes(window_proportion=p)
    n = len(D)
    index = np.r_[np.arange(n // 2, n), np.arange(n // 2)]
    offsets = np.array([0, n])
    S, ys = D.take(index), y[index]
    present = np.unique(y)
    local = np.searchsorted(present, ys)
    want = reference_loo(S, local, len(present), p, 50)[np.arange(n), local]
    assert np.array_equal(est.loo_own_many(D, y, k, index, offsets), want)
    holes = D.continuous.copy()
    holes[rng.random(holes.shape) < 0.3] = np.nan
    M = EncodedData(D.schema, holes, D.nominal)
    full = est.loo_proba_encoded(M.take(index), ys, k)[np.arange(n), ys]
    assert np.array_equal(est.loo_own_many(M, y, k, index, offsets), full, equal_nan=True)
