"""LOESS estimate of P(class | continuous attribute), as Orange 2's naive Bayes used it.

``fit_loess(x, y, n_classes)`` returns a :class:`LoessCurve`: evaluation points (the
distinct training values, or ``n_points`` of them evenly spaced by rank) and, at each,
a class distribution from a tricube-weighted local linear regression of each class's
0/1 indicator on x over the ``window_size(N, proportion)`` nearest examples, squashed
into (0, 1) and normalised. The curve interpolates linearly between points and holds
the end values outside. Orange 2's toolkit is the reference; docs/learners.md
lists where this departs from Orange 2's code.

The window kernel (:func:`loess_at`) takes the index of one sorted example to leave
out, the arithmetic a refit performs. Leave-one-out (:func:`loo_curve_values`, used
by ``ermtrace/learners/nbc/core.py``) needs the curve of every reduced data set at one or
two points only; the points are distinct values, few whatever n is, so it computes
each point's window sums once and removes one example's term per row (falling back
to :func:`loess_at` where that subtraction would lose precision).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

#: Evaluation points per curve when an attribute has more distinct values (learners.md).
DEFAULT_N_POINTS = 50
#: Weighted variance of x below which a window's fit is its weighted class frequencies.
VARIANCE_FLOOR = 1e-10
_LN9 = math.log(9.0)


def window_size(n: int, proportion: float) -> int:
    """Examples in a LOESS window: ceil(n * proportion), at least 3, at most n.

    The product is rounded to 9 decimals first so that e.g. 30 * 0.1 (which is
    3.0000000000000004 in binary floating point) gives 3, as the arithmetic intends.
    """
    if n <= 0:
        raise ValueError("window_size needs at least one example")
    k = max(3, math.ceil(round(n * proportion, 9)))
    return min(k, n)


@numba.njit(cache=True)
def selected_rank(j: int, m: int, n_points: int) -> int:
    """Rank (among ``m`` sorted distinct values) of evaluation point ``j``.

    All ranks when ``m <= n_points``; otherwise ``round(j (m-1) / (n_points-1))``
    with halves rounded up, in integer arithmetic, so ranks 0 and m-1 are always
    included and the points are strictly increasing.
    """
    if m <= n_points:
        return j
    return (2 * j * (m - 1) + (n_points - 1)) // (2 * (n_points - 1))


@numba.njit(cache=True)
def squash(v: float) -> float:
    """Orange's logistic squashing of a fitted value into (0, 1) beyond [0.1, 0.9]."""
    if v > 0.9:
        return 1.0 / (1.0 + math.exp(-10.0 * (v - 0.9) * _LN9 - _LN9))
    if v < 0.1:
        return 1.0 / (1.0 + math.exp(10.0 * (0.1 - v) * _LN9 + _LN9))
    return v


@numba.njit(cache=True)
def _side_distance(xs: np.ndarray, point: float, r: int, skip: int, side: int, i: int) -> float:
    """Distance to ``point`` of the i-th example (from 0, nearest first) on one side of
    ``r = searchsorted(xs, point)``: left (side 0: positions r-1, r-2, ...) or right
    (side 1: r, r+1, ...), position ``skip`` left out. Nondecreasing in i on each side
    (abs of a rounded difference is monotone in xs)."""
    if side == 0:
        p = r - 1 - i
        if skip >= 0 and p <= skip < r:
            p -= 1
    else:
        p = r + i
        if skip >= r and p >= skip:
            p += 1
    return abs(xs[p] - point)


@numba.njit(cache=True)
def _nth_distance(
    xs: np.ndarray, point: float, r: int, skip: int, n_left: int, n_right: int, t: int
) -> float:
    """The t-th smallest distance (t >= 1) over both sides, i.e. the distance of the
    t-th example the outward walk takes (the walk merges the two sorted sides, so its
    t-th distance is their t-th order statistic whichever side it breaks ties to).
    Binary search on how many of the t come from the left."""
    lo = max(0, t - n_right)
    hi = min(t, n_left)
    while lo < hi:
        a = (lo + hi) // 2
        if _side_distance(xs, point, r, skip, 0, a) < _side_distance(
            xs, point, r, skip, 1, t - a - 1
        ):
            lo = a + 1
        else:
            hi = a
    d = 0.0
    if lo > 0:
        d = _side_distance(xs, point, r, skip, 0, lo - 1)
    if t - lo > 0:
        d = max(d, _side_distance(xs, point, r, skip, 1, t - lo - 1))
    return d


@numba.njit(cache=True)
def window_bounds(
    xs: np.ndarray, point: float, k: int, steps: int, skip: int
) -> tuple[float, float, int, int]:
    """The LOESS window: ``(D_k, D_steps, lo, hi)``.

    Defined by a walk that takes the ``steps`` nearest examples to ``point`` one at a
    time outward from it over the sorted ``xs`` (the left one on equal distances),
    treating position ``skip`` as absent (-1: none); D_k and D_steps are the k-th and
    the last distance taken, and ``xs[lo:hi]`` holds every example at distance <=
    D_steps (and ``skip``, where it lies among them or just beside them).
    :func:`loess_at` walks k steps, :func:`_point_sums` k + 1 (which needs k + 1 <= n).
    Computed without walking: both distances are order statistics of the two sorted
    sides (:func:`_nth_distance`) and the bounds binary searches of them, the walk's
    results exactly in O(log n) (``tests/learners/test_loess.py`` checks them against
    the walk).
    """
    n = xs.shape[0]
    r = int(np.searchsorted(xs, point))
    skip_left = 0 <= skip < r
    n_left = r - (1 if skip_left else 0)
    n_right = n - r - (1 if skip >= r else 0)
    h = _nth_distance(xs, point, r, skip, n_left, n_right, steps)
    h_k = h
    if k != steps:
        h_k = _nth_distance(xs, point, r, skip, n_left, n_right, k) if k > 0 else 0.0
    # lo: the lowest position left of r whose distance (counting skip's) is <= h;
    # positions below r have nondecreasing distances going left
    a, b = 0, r
    while a < b:
        mid = (a + b) // 2
        if abs(xs[mid] - point) <= h:
            b = mid
        else:
            a = mid + 1
    lo = a
    if skip >= 0 and lo - 1 == skip:
        lo -= 1
    a, b = r, n
    while a < b:
        mid = (a + b) // 2
        if abs(xs[mid] - point) <= h:
            a = mid + 1
        else:
            b = mid
    hi = a
    if hi == skip:
        hi += 1
    return h_k, h, lo, hi


@numba.njit(cache=True)
def loess_at(
    xs: np.ndarray, ys: np.ndarray, n_classes: int, point: float, k: int, skip: int, out: np.ndarray
) -> None:
    """Class distribution of the LOESS curve at ``point`` into ``out`` (length n_classes).

    ``xs`` are the attribute's training values sorted ascending (stably), ``ys`` their
    class codes; ``skip`` is a position in ``xs`` to treat as absent (-1: none);
    ``k`` is the window size for the remaining examples (``window_size``).
    The window is the k nearest examples; h is the k-th smallest distance; every
    example at distance <= h is in it (those at h weigh 0, so ties at the edge do not
    matter). h == 0 (one distinct value) gives the window's class frequencies.
    """
    _, h, lo, hi = window_bounds(xs, point, k, k, skip)
    for c in range(n_classes):
        out[c] = 0.0
    if h == 0.0:
        count = 0.0
        for j in range(lo, hi):
            if j != skip:
                out[ys[j]] += 1.0
                count += 1.0
        for c in range(n_classes):
            out[c] = out[c] / count
    else:
        # tricube weights, kept for the second (centred) pass; 0 for skip and the edge
        weights = np.empty(hi - lo)
        sw = 0.0
        swx = 0.0
        for j in range(lo, hi):
            u = abs(xs[j] - point) / h
            if j == skip or u >= 1.0:
                weights[j - lo] = 0.0
                continue
            t = 1.0 - u * u * u
            w = t * t * t
            weights[j - lo] = w
            sw += w
            swx += w * xs[j]
            out[ys[j]] += w
        mx = swx / sw
        sxx = 0.0
        sxy = np.zeros(n_classes)
        for j in range(lo, hi):
            w = weights[j - lo]
            if w == 0.0:
                continue
            dx = xs[j] - mx
            sxx += w * dx * dx
            sxy[ys[j]] += w * dx
        if sxx / sw < VARIANCE_FLOOR:
            for c in range(n_classes):
                out[c] = out[c] / sw
        else:
            for c in range(n_classes):
                out[c] = out[c] / sw + sxy[c] / sxx * (point - mx)
    total = 0.0
    for c in range(n_classes):
        out[c] = squash(out[c])
        total += out[c]
    for c in range(n_classes):
        out[c] = out[c] / total


@numba.njit(cache=True)
def _curve_values(
    xs: np.ndarray, ys: np.ndarray, n_classes: int, points: np.ndarray, k: int
) -> np.ndarray:
    values = np.empty((points.shape[0], n_classes))
    for p in range(points.shape[0]):
        loess_at(xs, ys, n_classes, points[p], k, -1, values[p])
    return values


def evaluation_points(distinct: np.ndarray, n_points: int = DEFAULT_N_POINTS) -> np.ndarray:
    """The curve's x positions, from the sorted distinct training values."""
    m = len(distinct)
    count = min(m, n_points)
    ranks = np.array([selected_rank(j, m, n_points) for j in range(count)], dtype=np.int64)
    return distinct[ranks]


def interpolate(
    x: np.ndarray, x1: np.ndarray, x2: np.ndarray, v1: np.ndarray, v2: np.ndarray
) -> np.ndarray:
    """Linear interpolation between (x1, v1) and (x2, v2); exactly v1 where x == x1.

    Arrays: x, x1, x2 of shape (n,); v1, v2 of shape (n, n_classes). Rows with
    x == x1 take v1 whatever x2 is (so callers may pass x2 == x1 there).
    """
    same = x == x1
    span = np.where(same, 1.0, x2 - x1)
    frac = np.where(same, 0.0, x - x1)[:, None]
    inner = v1 + frac * (v2 - v1) / span[:, None]
    return np.where(same[:, None], v1, inner)


@dataclass(frozen=True)
class LoessCurve:
    """P(class | x) at evaluation points; call it to evaluate anywhere."""

    points: np.ndarray  # (m,), strictly increasing
    values: np.ndarray  # (m, n_classes), rows sum to 1

    def bracket(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Indices (j1, j2) of the points used for each x (j1 == j2 at or beyond an end)."""
        m = len(self.points)
        j = np.searchsorted(self.points, x, side="right") - 1
        j1 = np.clip(j, 0, m - 1)
        j2 = np.where((j >= 0) & (j < m - 1), j + 1, j1)
        return j1, j2

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """Class distributions at ``x``: interpolated inside, end values outside."""
        x = np.asarray(x, dtype=np.float64)
        j1, j2 = self.bracket(x)
        x1 = self.points[j1]
        # Clamped rows evaluate as "at x1" so they take the end point's value.
        x_eff = np.where(j1 == j2, x1, x)
        return interpolate(x_eff, x1, self.points[j2], self.values[j1], self.values[j2])


def sorted_training(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(order, xs, ys)``: stable sort of the training values and their class codes."""
    order = np.argsort(x, kind="stable")
    return order, np.ascontiguousarray(x[order]), np.ascontiguousarray(y[order])


def fit_loess(
    x: np.ndarray,
    y: np.ndarray,
    n_classes: int,
    window_proportion: float = 0.1,
    n_points: int = DEFAULT_N_POINTS,
) -> LoessCurve:
    """LOESS curve of P(class | x) from values ``x`` and class codes ``y`` in [0, n_classes)."""
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.int64)
    if x.ndim != 1 or x.shape != y.shape:
        raise ValueError("x and y must be one-dimensional and of equal length")
    if len(x) == 0:
        raise ValueError("LOESS needs at least one example")
    if not np.all(np.isfinite(x)):
        raise ValueError("LOESS values must be finite")
    if n_points < 2:
        raise ValueError(f"n_points must be at least 2, got {n_points}")
    _, xs, ys = sorted_training(x, y)
    points = evaluation_points(np.unique(xs), n_points)
    k = window_size(len(xs), window_proportion)
    return LoessCurve(points, _curve_values(xs, ys, n_classes, points, k))


@numba.njit(cache=True)
def _tricube(d: float, h: float) -> float:
    """:func:`loess_at`'s weight of an example at distance ``d`` (0 at and beyond h)."""
    u = d / h
    if u >= 1.0:
        return 0.0
    t = 1.0 - u * u * u
    return t * t * t


#: Columns of the per-point table of :func:`_point_sums`: D_k, D_k+1, total weight
#: (or count), weighted mean m0, first and second moments about m0, and whether the
#: far value (``loess_at`` with nothing skipped) has been computed.
_DK, _H, _SW, _MEAN, _Q1, _Q2, _FAR_DONE = 0, 1, 2, 3, 4, 5, 6


@numba.njit(cache=True)
def _slide(xs: np.ndarray, point: float, size: int, a: int) -> int:
    """The start of a block ``xs[a:a + size]`` of the ``size`` examples nearest to
    ``point`` (no example left out), from a start ``a`` no farther right than one:
    the start of a lower point's block (or 0). Its larger end distance is the
    ``size``-th smallest distance to ``point`` (:func:`_nth_distance`'s, the same
    value: distances are abs of the same differences).

    Moving the block one right drops ``xs[a]`` for ``xs[a + size]``; while the dropped
    distance is at least the one taken, the block's larger end distance does not
    grow, and once it is smaller no block farther right is better (the distances
    fall, then rise, along the sorted xs). A block that was moved past at a lower
    point is no better at a higher one, so starts only move right as the points
    rise: over a curve's increasing points the slide costs O(n) in all.
    """
    n = xs.shape[0]
    while a + size < n and abs(xs[a] - point) >= abs(xs[a + size] - point):
        a += 1
    return a


@numba.njit(cache=True)
def _slid_bounds(
    xs: np.ndarray, point: float, k: int, r: int, a_k: int, a_h: int
) -> tuple[float, float, int, int]:
    """``window_bounds(xs, point, k, k + 1, -1)`` from the slid blocks of k and k + 1
    examples starting at ``a_k`` and ``a_h`` (:func:`_slide`), ``r`` being
    ``searchsorted(xs, point)``: the same four numbers. The bounds grow the k + 1
    block outward over the examples at distance <= D_k+1 (ties at its edges), which
    are the window's own rows."""
    n = xs.shape[0]
    h_k = max(abs(xs[a_k] - point), abs(xs[a_k + k - 1] - point))
    h = max(abs(xs[a_h] - point), abs(xs[a_h + k] - point))
    lo = min(a_h, r)
    while lo > 0 and abs(xs[lo - 1] - point) <= h:
        lo -= 1
    hi = max(a_h + k + 1, r)
    while hi < n and abs(xs[hi] - point) <= h:
        hi += 1
    return h_k, h, lo, hi


@numba.njit(cache=True)
def _point_sums(
    xs: np.ndarray,
    ys: np.ndarray,
    n_classes: int,
    point: float,
    k: int,
    t: int,
    scalars: np.ndarray,
    wc: np.ndarray,
    rc: np.ndarray,
    weights: np.ndarray,
    bounds: tuple[float, float, int, int],
) -> None:
    """What every leave-one-out evaluation of the curve at ``point`` shares, into
    row ``t`` of the tables ``scalars``, ``wc`` and ``rc`` (``weights``: scratch of
    length n).

    With D_k and D_k+1 the k-th and (k+1)-th smallest distances to ``point`` over
    all n examples, the window of the n - 1 examples without s is the k nearest of
    the full data when s is farther than D_k (so the value is the full data's own,
    :func:`loess_at` with nothing skipped, bit for bit; computed when first needed),
    and otherwise the k + 1 nearest without s, with bandwidth D_k+1 whatever s is.
    For the latter this stores the sums over the k + 1 window (total weight,
    weighted mean m0, first and second weighted moments about m0; per class the
    weight and first moment) from which :func:`_without` removes s's term.
    ``bounds`` is ``window_bounds(xs, point, k, k + 1, -1)`` (:func:`_slid_bounds`).
    """
    h_k, h, lo, hi = bounds
    scalars[t, _DK] = h_k
    scalars[t, _H] = h
    scalars[t, _FAR_DONE] = 0.0
    for c in range(n_classes):
        wc[t, c] = 0.0
        rc[t, c] = 0.0
    if h == 0.0:  # one distinct value: class counts
        for j in range(lo, hi):
            wc[t, ys[j]] += 1.0
        scalars[t, _SW] = hi - lo
        return
    sw = 0.0
    swx = 0.0
    for j in range(lo, hi):
        w = _tricube(abs(xs[j] - point), h)
        weights[j] = w
        sw += w
        swx += w * xs[j]
    m0 = swx / sw
    q1 = 0.0
    q2 = 0.0
    for j in range(lo, hi):
        w = weights[j]
        if w == 0.0:
            continue
        d = xs[j] - m0
        q1 += w * d
        q2 += w * d * d
        wc[t, ys[j]] += w
        rc[t, ys[j]] += w * d
    scalars[t, _SW] = sw
    scalars[t, _MEAN] = m0
    scalars[t, _Q1] = q1
    scalars[t, _Q2] = q2


@numba.njit(cache=True)
def _without(
    xs: np.ndarray,
    ys: np.ndarray,
    n_classes: int,
    point: float,
    k: int,
    s: int,
    t: int,
    far: np.ndarray,
    scalars: np.ndarray,
    wc: np.ndarray,
    rc: np.ndarray,
    out: np.ndarray,
    row: int,
) -> None:
    """``loess_at(xs, ys, n_classes, point, k, s, out[row])`` from row ``t`` of the
    tables of :func:`_point_sums`: the same local linear fit, O(n_classes) instead of
    O(k). (Rows are passed as indices: views cost more than this arithmetic.)

    Removing s's term from sums that contain it is exact to rounding as long as the
    term is not most of a sum; when it is (tiny windows), or when the variance lies
    near the low-variance threshold (so the branch taken could depend on rounding),
    the window is summed directly with :func:`loess_at`.
    """
    d_s = abs(xs[s] - point)
    if d_s > scalars[t, _DK]:
        if scalars[t, _FAR_DONE] == 0.0:
            loess_at(xs, ys, n_classes, point, k, -1, far[t])
            scalars[t, _FAR_DONE] = 1.0
        for c in range(n_classes):
            out[row, c] = far[t, c]
        return
    h = scalars[t, _H]
    own = ys[s]
    if h == 0.0:  # class frequencies of the others at distance 0 (exact counts)
        count = scalars[t, _SW] - 1.0
        for c in range(n_classes):
            out[row, c] = (wc[t, c] - (1.0 if c == own else 0.0)) / count
    else:
        w_s = _tricube(d_s, h)
        dd = xs[s] - scalars[t, _MEAN]
        if not (2.0 * w_s < scalars[t, _SW] and 2.0 * w_s * dd * dd <= scalars[t, _Q2]):
            loess_at(xs, ys, n_classes, point, k, s, out[row])
            return
        sw = scalars[t, _SW] - w_s
        q2 = scalars[t, _Q2] - w_s * dd * dd
        q1 = scalars[t, _Q1] - w_s * dd
        delta = q1 / sw  # the reduced window's mean, minus m0
        sxx = q2 - delta * q1
        ratio = sxx / sw
        if abs(ratio - VARIANCE_FLOOR) <= 1e-6 * VARIANCE_FLOOR:
            loess_at(xs, ys, n_classes, point, k, s, out[row])
            return
        slope_at = point - (scalars[t, _MEAN] + delta)
        for c in range(n_classes):
            w_c = wc[t, c] - (w_s if c == own else 0.0)
            value = w_c / sw
            if ratio >= VARIANCE_FLOOR:
                r_c = rc[t, c] - (w_s * dd if c == own else 0.0)
                value += (r_c - delta * w_c) / sxx * slope_at
            out[row, c] = value
    total = 0.0
    for c in range(n_classes):
        out[row, c] = squash(out[row, c])
        total += out[row, c]
    for c in range(n_classes):
        out[row, c] = out[row, c] / total


#: A point used by more rows than this gets shared window sums (:func:`_point_sums`,
#: about two windows' work); the others sum each row's window directly.
_SHARED_FROM = 2


@numba.njit(cache=True)
def _loo_kernel(
    xs: np.ndarray,
    ys: np.ndarray,
    n_classes: int,
    distinct: np.ndarray,
    counts: np.ndarray,
    k: int,
    n_points: int,
    x1: np.ndarray,
    x2: np.ndarray,
    v1: np.ndarray,
    v2: np.ndarray,
) -> None:
    """For every sorted example s: the one or two evaluation points of the data
    without s that bracket xs[s] (x1, x2) and the reduced curve's values there (v1,
    v2). Every point is a distinct value, at most about 3 x n_points of them are
    used whatever n is; a point used by several rows has its window sums computed
    once (:func:`_point_sums`) and each row removes its own term (:func:`_without`),
    so the cost is O(points x window + n) instead of O(n x window). Rows equal to the
    one before (value and class; ties are common in logs) copy its values.
    """
    n = xs.shape[0]
    m = distinct.shape[0]
    # The reduced data's points are distinct[R_j], R_j = sel(j) for the m (or, when
    # s's value occurs once, m - 1) distinct values, shifted past s's rank q in the
    # latter case; point j <= xs[s] iff sel(j) <= q (or < q). As s runs through the
    # sorted values, q only grows, so the last such j is found by two pointers.
    count_full = min(m, n_points)
    count_red = min(m - 1, n_points)
    sel_full = np.empty(count_full, dtype=np.int64)
    for j in range(count_full):
        sel_full[j] = selected_rank(j, m, n_points)
    sel_red = np.empty(max(count_red, 0), dtype=np.int64)
    for j in range(count_red):
        sel_red[j] = selected_rank(j, m - 1, n_points)
    rank1 = np.empty(n, dtype=np.int64)
    rank2 = np.empty(n, dtype=np.int64)
    uses = np.zeros(m, dtype=np.int64)
    q = 0
    j_full = 0
    j_red = 0
    for s in range(n):
        x = xs[s]
        while distinct[q] != x:
            q += 1
        removed = counts[q] == 1
        if removed:
            while j_red < count_red and sel_red[j_red] < q:
                j_red += 1
            j = j_red - 1
            count = count_red
        else:
            while j_full < count_full and sel_full[j_full] <= q:
                j_full += 1
            j = j_full - 1
            count = count_full
        # x left of every point: the first point's value; else interpolate unless x is
        # a point or beyond the last
        # (the ranks from the tables above: selected_rank's integer divisions per row
        # cost more than the rest of this loop)
        sel = sel_red if removed else sel_full
        r1 = sel[max(j, 0)]
        if removed and r1 >= q:
            r1 += 1
        r2 = -1
        if j >= 0 and not (r1 == q or j == count - 1):
            r2 = sel[j + 1]
            if removed and r2 >= q:
                r2 += 1
        rank1[s] = r1
        rank2[s] = r2
        uses[r1] += 1
        if r2 >= 0:
            uses[r2] += 1

    slot = np.full(m, -1, dtype=np.int64)
    shared = 0
    for r in range(m):
        if uses[r] > _SHARED_FROM:
            slot[r] = shared
            shared += 1
    far = np.empty((shared, n_classes))
    scalars = np.zeros((shared, 7))
    wc = np.empty((shared, n_classes))
    rc = np.empty((shared, n_classes))
    weights = np.empty(n)
    # every shared point's sums, in increasing order so that the k and k + 1 nearest
    # blocks slide right (every shared point is some non-copied row's)
    first = 0  # position of distinct[r]'s first example: searchsorted(xs, distinct[r])
    a_k = 0
    a_h = 0
    for r in range(m):
        t = slot[r]
        if t >= 0:
            point = distinct[r]
            a_k = _slide(xs, point, k, a_k)
            a_h = _slide(xs, point, k + 1, a_h)
            bounds = _slid_bounds(xs, point, k, first, a_k, a_h)
            _point_sums(xs, ys, n_classes, point, k, t, scalars, wc, rc, weights, bounds)
        first += counts[r]
    for s in range(n):
        if s > 0 and xs[s] == xs[s - 1] and ys[s] == ys[s - 1]:
            # the data without s is the data without s - 1 (an equal example): the same
            # points, and sums over the same values in the same order
            x1[s] = x1[s - 1]
            x2[s] = x2[s - 1]
            for c in range(n_classes):
                v1[s, c] = v1[s - 1, c]
                v2[s, c] = v2[s - 1, c]
            continue
        for which in range(2):
            r = rank1[s] if which == 0 else rank2[s]
            if r < 0:
                x2[s] = x1[s]
                for c in range(n_classes):
                    v2[s, c] = v1[s, c]
                continue
            point = distinct[r]
            v = v1 if which == 0 else v2
            if which == 0:
                x1[s] = point
            else:
                x2[s] = point
            t = slot[r]
            if t < 0:
                loess_at(xs, ys, n_classes, point, k, s, v[s])
                continue
            _without(xs, ys, n_classes, point, k, s, t, far, scalars, wc, rc, v, s)


def loo_curve_values(
    x: np.ndarray,
    y: np.ndarray,
    n_classes: int,
    window_proportion: float = 0.1,
    n_points: int = DEFAULT_N_POINTS,
) -> np.ndarray:
    """Row i: the curve fitted without example i, evaluated at x[i]. Shape (n, n_classes).

    Equal (to rounding, about 1e-14) to
    ``fit_loess(delete(x, i), delete(y, i), ...)(x[i:i+1])``: the reduced data's
    evaluation points and window size are derived exactly (removing a value that
    occurs once drops it from the distinct values, which can move every selected
    rank), and only the one or two points bracketing x[i] are evaluated, from window
    sums shared by every example minus example i's term (:func:`_point_sums`,
    :func:`_without`). Cost O(points x window + n), linear in n, instead of O(n^2).
    """
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.int64)
    n = len(x)
    if n < 2:
        raise ValueError("leave-one-out needs at least 2 examples")
    order, xs, ys = sorted_training(x, y)
    distinct, counts = np.unique(xs, return_counts=True)
    k = window_size(n - 1, window_proportion)
    x1 = np.empty(n)
    x2 = np.empty(n)
    v1 = np.empty((n, n_classes))
    v2 = np.empty((n, n_classes))
    _loo_kernel(xs, ys, n_classes, distinct, counts, k, n_points, x1, x2, v1, v2)
    x_eff = np.where(x1 == x2, x1, xs)
    sorted_result = interpolate(x_eff, x1, x2, v1, v2)
    result = np.empty_like(sorted_result)
    result[order] = sorted_result
    return result


# -- kernels on packed arrays (the naive Bayes fit, prediction and leave-one-out) --------


@numba.njit(cache=True)
def _stable_sort(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`sorted_training` inside numba (a stable sort's permutation is unique)."""
    order = np.argsort(x, kind="mergesort")
    return order, x[order], y[order]


@numba.njit(cache=True)
def _distinct(xs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distinct values of sorted ``xs`` and how often each occurs (``np.unique``)."""
    n = xs.shape[0]
    distinct = np.empty(n)
    counts = np.zeros(n, dtype=np.int64)
    m = 0
    for i in range(n):
        if m == 0 or xs[i] != distinct[m - 1]:
            distinct[m] = xs[i]
            m += 1
        counts[m - 1] += 1
    return distinct[:m], counts[:m]


@numba.njit(cache=True)
def curve_into(
    x: np.ndarray,
    y: np.ndarray,
    n_classes: int,
    k: int,
    n_points: int,
    points: np.ndarray,
    values: np.ndarray,
) -> int:
    """:func:`fit_loess` into preallocated ``points`` (>= min(m, n_points)) and
    ``values`` rows; returns the number of evaluation points. ``k`` is the window size."""
    _, xs, ys = _stable_sort(x, y)
    distinct, _ = _distinct(xs)
    m = distinct.shape[0]
    count = min(m, n_points)
    for j in range(count):
        points[j] = distinct[selected_rank(j, m, n_points)]
        loess_at(xs, ys, n_classes, points[j], k, -1, values[j])
    return count


@numba.njit(cache=True)
def _interpolate_into(
    x: float, x1: float, x2: float, v1: np.ndarray, v2: np.ndarray, out: np.ndarray
) -> None:
    """:func:`interpolate` for one x (the same operations in the same order)."""
    if x == x1:
        for c in range(out.shape[0]):
            out[c] = v1[c]
        return
    span = x2 - x1
    frac = x - x1
    for c in range(out.shape[0]):
        out[c] = v1[c] + frac * (v2[c] - v1[c]) / span


@numba.njit(cache=True)
def curve_at(points: np.ndarray, values: np.ndarray, m: int, x: float, out: np.ndarray) -> None:
    """:meth:`LoessCurve.__call__` at one x, for a curve of ``m`` points (padded arrays)."""
    # j: the last point <= x (searchsorted side="right" - 1)
    lo, hi = 0, m
    while lo < hi:
        mid = (lo + hi) // 2
        if points[mid] <= x:
            lo = mid + 1
        else:
            hi = mid
    j = lo - 1
    if j < 0 or j >= m - 1:  # at or beyond an end: the end point's value
        j1 = 0 if j < 0 else m - 1
        _interpolate_into(points[j1], points[j1], points[j1], values[j1], values[j1], out)
        return
    _interpolate_into(x, points[j], points[j + 1], values[j], values[j + 1], out)


@numba.njit(cache=True)
def loo_values_into(
    x: np.ndarray, y: np.ndarray, n_classes: int, k: int, n_points: int, out: np.ndarray
) -> None:
    """:func:`loo_curve_values` into ``out`` (n, n_classes), rows in the order of ``x``;
    ``k`` is the window size for n - 1 examples."""
    loo_values_rows(x, y, n_classes, k, n_points, out, np.arange(x.shape[0]))


@numba.njit(cache=True)
def loo_values_rows(
    x: np.ndarray,
    y: np.ndarray,
    n_classes: int,
    k: int,
    n_points: int,
    out: np.ndarray,
    rows: np.ndarray,
) -> None:
    """:func:`loo_values_into` with example i's values into ``out[rows[i]]`` (nbc's
    leave-one-out writes a column's known rows into its table of every row), element
    by element: :func:`_interpolate_into`'s operations, without a view per row."""
    n = x.shape[0]
    order, xs, ys = _stable_sort(x, y)
    distinct, counts = _distinct(xs)
    x1 = np.empty(n)
    x2 = np.empty(n)
    v1 = np.empty((n, n_classes))
    v2 = np.empty((n, n_classes))
    _loo_kernel(xs, ys, n_classes, distinct, counts, k, n_points, x1, x2, v1, v2)
    for s in range(n):
        dst = rows[order[s]]
        if s > 0 and xs[s] == xs[s - 1] and ys[s] == ys[s - 1]:
            prev = rows[order[s - 1]]
            for c in range(n_classes):
                out[dst, c] = out[prev, c]
            continue
        x_eff = x1[s] if x1[s] == x2[s] else xs[s]
        if x_eff == x1[s]:
            for c in range(n_classes):
                out[dst, c] = v1[s, c]
            continue
        span = x2[s] - x1[s]
        frac = x_eff - x1[s]
        for c in range(n_classes):
            out[dst, c] = v1[s, c] + frac * (v2[s, c] - v1[s, c]) / span
