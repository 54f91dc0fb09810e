"""The LOESS curve of P(class | x): window, tricube weights, local linear fit, squashing,
degenerate windows, evaluation points, interpolation and ends, hand-computed."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ermtrace.learners.nbc.loess import (
    LoessCurve,
    evaluation_points,
    fit_loess,
    loo_curve_values,
    selected_rank,
    squash,
    window_size,
)


def tricube(d: np.ndarray, h: float) -> np.ndarray:
    return np.where(d < h, (1 - (d / h) ** 3) ** 3, 0.0)


def local_linear(x: np.ndarray, ind: np.ndarray, w: np.ndarray, point: float) -> float:
    """Weighted least squares line through (x, ind), evaluated at point (independent code)."""
    keep = w > 0
    sw = np.sqrt(w[keep])
    design = np.column_stack([np.ones(keep.sum()), x[keep] - point]) * sw[:, None]
    coef, *_ = np.linalg.lstsq(design, ind[keep] * sw, rcond=None)
    return float(coef[0])


def squash_ref(v: float) -> float:
    if v > 0.9:
        return 1 / (1 + math.exp(-10 * (v - 0.9) * math.log(9) - math.log(9)))
    if v < 0.1:
        return 1 / (1 + math.exp(10 * (0.1 - v) * math.log(9) + math.log(9)))
    return v


@pytest.mark.parametrize(
    ("n", "proportion", "expected"),
    [
        (30, 0.1, 3),
        (31, 0.1, 4),
        (10, 0.1, 3),
        (2, 0.1, 2),
        (200, 0.1, 20),
        (1200, 0.5, 600),
        (7, 1.0, 7),
        (7, 5.0, 7),
        (3, 0.1, 3),
    ],
)
def test_window_size(n: int, proportion: float, expected: int) -> None:
    assert window_size(n, proportion) == expected


def test_squash_values_and_continuity() -> None:
    assert squash(0.5) == 0.5
    assert squash(0.9) == 0.9
    assert squash(0.1) == 0.1
    assert squash(1.0) == pytest.approx(81 / 82, abs=1e-15)
    assert squash(0.0) == pytest.approx(1 / 82, abs=1e-15)
    assert squash(0.9 + 1e-12) == pytest.approx(0.9, abs=1e-10)
    assert squash(0.1 - 1e-12) == pytest.approx(0.1, abs=1e-10)
    assert 0 < squash(-3.0) < squash(-1.0) < 1 / 82
    assert 81 / 82 < squash(1.2) < squash(1.5) < 1


def test_evaluation_points_all_distinct_up_to_limit() -> None:
    distinct = np.arange(50.0)
    assert np.array_equal(evaluation_points(distinct, 50), distinct)


def test_evaluation_points_spaced_by_rank_with_ends() -> None:
    distinct = np.arange(51.0) ** 2
    points = evaluation_points(distinct, 50)
    ranks = [(2 * j * 50 + 49) // 98 for j in range(50)]
    assert np.array_equal(points, distinct[ranks])
    assert points[0] == distinct[0] and points[-1] == distinct[-1]
    assert np.all(np.diff(points) > 0)
    big = np.linspace(0, 1, 1000)
    pts = evaluation_points(big, 50)
    assert len(pts) == 50 and pts[0] == 0 and pts[-1] == 1
    assert selected_rank(49, 1000, 50) == 999


def test_symmetric_window_is_weighted_mean() -> None:
    # x = 0..4, classes 0,0,1,1,1; whole data in the window (proportion 1), point 2:
    # h = 2, weights 0, (7/8)^3, 1, (7/8)^3, 0; symmetric, so the slope term vanishes.
    x = np.arange(5.0)
    y = np.array([0, 0, 1, 1, 1])
    curve = fit_loess(x, y, 2, window_proportion=1.0)
    assert np.array_equal(curve.points, x)
    w = (7 / 8) ** 3
    expected0 = w / (1 + 2 * w)
    assert curve.values[2] == pytest.approx([expected0, 1 - expected0], abs=1e-14)
    assert curve.values[2, 0] == pytest.approx(343 / 1198, abs=1e-14)


@pytest.mark.parametrize("point_index", [0, 1, 3])
def test_local_linear_fit_with_slope_and_squashing(point_index: int) -> None:
    x = np.array([0.0, 1.0, 2.0, 3.0])
    y = np.array([0, 0, 1, 1])
    curve = fit_loess(x, y, 2, window_proportion=1.0)
    point = x[point_index]
    h = np.abs(x - point).max()
    w = tricube(np.abs(x - point), h)
    raw = [local_linear(x, (y == c).astype(float), w, point) for c in (0, 1)]
    squashed = np.array([squash_ref(v) for v in raw])
    assert curve.values[point_index] == pytest.approx(squashed / squashed.sum(), abs=1e-12)
    if point_index == 3:
        assert raw[1] > 0.9  # the squashing branch is exercised


def test_window_of_nearest_examples_only() -> None:
    # 10 examples, proportion 0.3 -> window 3: at x=0 the window is {0, 1, 2}, h = 2.
    x = np.arange(10.0)
    y = np.array([1, 0, 1, 1, 1, 1, 1, 1, 1, 1])
    curve = fit_loess(x, y, 2, window_proportion=0.3)
    w = tricube(np.abs(x[:3]), 2.0)
    raw = [local_linear(x[:3], (y[:3] == c).astype(float), w, 0.0) for c in (0, 1)]
    squashed = np.array([squash_ref(v) for v in raw])
    assert curve.values[0] == pytest.approx(squashed / squashed.sum(), abs=1e-12)


def test_single_distinct_value_gives_class_frequencies() -> None:
    curve = fit_loess(np.ones(4), np.array([0, 0, 0, 1]), 2)
    assert np.array_equal(curve.points, [1.0])
    assert curve.values[0] == pytest.approx([0.75, 0.25], abs=1e-15)
    assert curve(np.array([-5.0, 1.0, 9.0])) == pytest.approx(np.tile([0.75, 0.25], (3, 1)))


def test_point_with_more_ties_than_window_uses_its_frequencies() -> None:
    # window 3 at x=0: the four zeros are all at distance 0 (h = 0).
    x = np.array([0.0, 0.0, 0.0, 0.0, 5.0])
    y = np.array([0, 0, 0, 1, 1])
    curve = fit_loess(x, y, 2, window_proportion=0.1)
    assert curve.values[0] == pytest.approx([0.75, 0.25], abs=1e-15)
    # at 5: window {5, 0, 0}, h = 5, the zeros weigh 0 -> weighted frequency [0, 1], squashed
    assert curve.values[1] == pytest.approx([1 / 82, 81 / 82], abs=1e-15)


def test_tiny_weighted_variance_gives_weighted_frequencies() -> None:
    x = np.array([0.0, 0.0, 1e-6, 5.0])
    y = np.array([0, 1, 1, 0])
    curve = fit_loess(x, y, 2, window_proportion=1.0)
    assert curve.values[0] == pytest.approx([1 / 3, 2 / 3], abs=1e-9)


def test_interpolation_and_ends() -> None:
    curve = LoessCurve(np.array([0.0, 1.0, 3.0]), np.array([[0.2, 0.8], [0.6, 0.4], [0.5, 0.5]]))
    got = curve(np.array([-1.0, 0.0, 0.25, 1.0, 2.0, 3.0, 7.0]))
    expected = [
        [0.2, 0.8],
        [0.2, 0.8],
        [0.3, 0.7],
        [0.6, 0.4],
        [0.55, 0.45],
        [0.5, 0.5],
        [0.5, 0.5],
    ]
    assert got == pytest.approx(np.array(expected), abs=1e-15)


def test_rows_sum_to_one_and_order_of_ties_is_irrelevant() -> None:
    rng = np.random.default_rng(3)
    x = rng.integers(0, 8, 60).astype(float)
    y = rng.integers(0, 3, 60)
    curve = fit_loess(x, y, 3, window_proportion=0.2)
    assert np.allclose(curve.values.sum(axis=1), 1.0)
    perm = rng.permutation(60)
    other = fit_loess(x[perm], y[perm], 3, window_proportion=0.2)
    assert np.allclose(curve.values, other.values, atol=1e-12)


def test_more_distinct_values_than_points() -> None:
    x = np.linspace(0, 1, 120)
    y = (x > 0.5).astype(int)
    curve = fit_loess(x, y, 2, window_proportion=0.1, n_points=10)
    assert len(curve.points) == 10 and curve.points[0] == 0 and curve.points[-1] == 1
    assert curve.values[0, 0] > 0.9 and curve.values[-1, 1] > 0.9


def test_rejects_bad_input() -> None:
    with pytest.raises(ValueError):
        fit_loess(np.array([]), np.array([], dtype=int), 2)
    with pytest.raises(ValueError):
        fit_loess(np.array([0.0, np.nan]), np.array([0, 1]), 2)
    with pytest.raises(ValueError):
        fit_loess(np.array([0.0, 1.0]), np.array([0, 1]), 2, n_points=1)


@settings(max_examples=60)
@given(
    st.lists(st.tuples(st.integers(0, 30), st.integers(0, 2)), min_size=2, max_size=70),
    st.sampled_from([0.1, 0.25, 0.5, 1.0]),
    st.sampled_from([2, 5, 50]),
)
def test_leave_one_out_equals_refit(
    rows: list[tuple[int, int]], proportion: float, n_points: int
) -> None:
    x = np.array([r[0] / 10 for r in rows])
    y = np.array([r[1] for r in rows])
    got = loo_curve_values(x, y, 3, proportion, n_points)
    for i in range(len(x)):
        ref = fit_loess(np.delete(x, i), np.delete(y, i), 3, proportion, n_points)(x[i : i + 1])
        assert np.allclose(got[i], ref[0], rtol=0, atol=1e-12), i


@pytest.mark.parametrize("proportion", [0.1, 0.5])
def test_leave_one_out_equals_refit_on_large_sets(proportion: float) -> None:
    """Hundreds of rows, ties and a block of equal values: the shared window sums
    minus each row's term (and the direct fallback) give what a refit gives."""
    rng = np.random.default_rng(3)
    x = np.concatenate([np.round(rng.normal(2.0, 1.0, 340), 2), np.full(60, 1.5)])
    y = rng.integers(0, 3, len(x))
    y[x > 3.0] = 2  # a region of one class: squashed values near 0 and 1
    got = loo_curve_values(x, y, 3, proportion, 50)
    for i in [*rng.choice(len(x), 50, replace=False), int(np.argmin(x)), int(np.argmax(x))]:
        ref = fit_loess(np.delete(x, i), np.delete(y, i), 3, proportion, 50)(x[i : i + 1])
        assert np.allclose(got[i], ref[0], rtol=0, atol=1e-12), i


def walked_bounds(
    xs: np.ndarray, point: float, k: int, steps: int, skip: int
) -> tuple[float, float, int, int]:
    """The LOESS window by its definition: take the nearest remaining example one at a
    time outward from ``point`` (the left one on equal distances), position ``skip``
    absent; then widen to every example at distance <= the last one taken."""
    n = len(xs)
    r = int(np.searchsorted(xs, point))
    left = r - 1
    h = h_k = 0.0
    for taken in range(steps):
        if skip >= 0 and left == skip:
            left -= 1
        if skip >= 0 and r == skip:
            r += 1
        dl = abs(xs[left] - point) if left >= 0 else math.inf
        dr = abs(xs[r] - point) if r < n else math.inf
        if dl <= dr:
            h = dl
            left -= 1
        else:
            h = dr
            r += 1
        if taken == k - 1:
            h_k = h
    while left >= 0 and (left == skip or abs(xs[left] - point) <= h):
        left -= 1
    while r < n and (r == skip or abs(xs[r] - point) <= h):
        r += 1
    return h_k, h, left + 1, r


@settings(max_examples=300, deadline=None)
@given(
    st.lists(st.integers(0, 12), min_size=2, max_size=40),
    st.integers(0, 60),
    st.floats(0.0, 1.0),
    st.integers(-1, 39),
    st.booleans(),
)
def test_window_bounds_are_the_walks(
    values: list[int], pick: int, k_share: float, skip: int, at_value: bool
) -> None:
    """The binary-searched window (``loess.window_bounds``) is the outward walk's, exactly
    (D_k, D_steps and both bounds), with ties, a skipped position and points on and
    between values; every number the LOESS kernels compute follows from it."""
    from ermtrace.learners.nbc.loess import window_bounds

    xs = np.sort(np.asarray(values, dtype=np.float64) * 0.1)
    n = len(xs)
    skip = skip if skip < n else -1
    point = float(xs[pick % n]) if at_value else 0.05 + 0.1 * (pick % 14) - 0.1
    available = n - (1 if skip >= 0 else 0)
    for steps in {1, max(1, round(k_share * available)), available}:
        for k in {steps, max(1, steps - 1)}:
            got = window_bounds(xs, point, k, steps, skip)
            assert got == walked_bounds(xs, point, k, steps, skip)


@settings(max_examples=300, deadline=None)
@given(
    st.lists(st.integers(0, 12), min_size=2, max_size=40),
    st.floats(0.0, 1.0),
    st.lists(st.booleans(), min_size=13, max_size=13),
)
def test_slid_windows_are_the_searched_ones(
    values: list[int], k_share: float, used: list[bool]
) -> None:
    """Over increasing points (any subset of the distinct values, as the shared points
    of ``_loo_kernel`` are), the blocks slid right from the previous point's
    (``loess._slide``) give ``window_bounds``'s window of k + 1, exactly: D_k, D_k+1
    and both bounds, with ties at the block's edges and long runs of equal values."""
    from ermtrace.learners.nbc.loess import _slid_bounds, _slide, window_bounds

    xs = np.sort(np.asarray(values, dtype=np.float64) * 0.1)
    n = len(xs)
    k = min(n - 1, max(1, round(k_share * (n - 1))))
    a_k = a_h = 0
    for point in np.unique(xs)[np.asarray(used)[: len(np.unique(xs))]]:
        a_k = _slide(xs, float(point), k, a_k)
        a_h = _slide(xs, float(point), k + 1, a_h)
        r = int(np.searchsorted(xs, point))
        got = _slid_bounds(xs, float(point), k, r, a_k, a_h)
        assert got == window_bounds(xs, float(point), k, k + 1, -1)
