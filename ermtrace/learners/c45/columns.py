"""How the kernels read each attribute at a node: by class counts per distinct value,
or through a row order sorted by value.

Nominal attributes, and numeric ones with few distinct values (``counted_limit``: at
most ``COUNTED_MAX`` or a quarter of the rows), are *counted*: a node tallies its rows'
classes per value code (``codes``: the nominal value, or the numeric value's rank
among the attribute's distinct training values) and J48's scan of the cuts runs over
the distinct values (``split.numeric_split_counts``), so these attributes need no
sorted row order and are never reordered when a node splits. The other numeric
attributes are *sorted*: row ``orow[a]`` of ``order`` lists the rows by value
(ties by row number), and splitting a node partitions it stably. Row 0 of ``order``
lists a node's rows by row number, whatever the attributes.

Both readings give J48's numbers bit for bit (the same integer counts enter the same
arithmetic); which one an attribute gets only changes the cost. A K-fold fit takes
its rows' order and distinct values from the whole set's (``fold_columns``) instead
of sorting again.
"""

from __future__ import annotations

import numpy as np
from numba import njit

COUNTED_MAX = 64
"""A numeric attribute with at most this many distinct values (or a quarter of the
rows) is counted rather than sorted."""


def counted_limit(n_rows: int) -> int:
    """The most distinct values a counted numeric attribute of ``n_rows`` rows has.

    A counted attribute costs a node its rows plus its distinct values (the scan
    skips values the node lacks), a sorted one its rows several times over (the
    scan, and the partition when the node splits). On the wide sets of
    ``bench/bench_c45.py --wide`` (5-fold, 300 and 1,000 rows) a quarter of the rows
    was the cheapest of 0, 64, n/4, n/2 and n, by 5-10 %; the reading never changes
    the numbers.
    """
    return max(COUNTED_MAX, n_rows // 4)


def prepare_columns(
    mat: np.ndarray, nominal: np.ndarray, limit: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(order, orow, codes, uv, uc, uoff)`` of the rows ``mat`` (attributes x rows).

    ``uv[uoff[a]:uoff[a + 1]]`` are numeric attribute a's distinct values in
    increasing order (the first of equal values in row order, as ``np.unique``
    for every value but a signed zero), ``uc`` how many rows hold each; ``codes[a,
    r]`` is row r's value index there (its nominal code for a nominal attribute);
    ``orow[a]`` the row of ``order`` sorting a's rows (-1: counted, which a numeric
    attribute with at most ``limit`` distinct values is), ties by row number.

    Every numeric attribute is sorted by value (equal values in any order), which
    gives each row's value index; a sorted attribute's row order is then counted out
    of those indexes in row order, so ties come by row number: the arrays a stable
    argsort of each attribute gives. From ``NUMPY_SORT_FROM`` values on, numpy sorts
    them all in one call (2.7x cheaper than numba's sort at 300 rows x 152
    attributes); below, the kernel sorts them itself (numpy's calls would cost more
    than the sorting).
    """
    if mat.shape[0] * mat.shape[1] < NUMPY_SORT_FROM:
        return _prepare(mat, nominal, limit, _UNSORTED, _NONE)
    numeric = np.flatnonzero(~nominal)
    srt = np.argsort(mat[numeric], axis=1)
    return _prepare(mat, nominal, limit, np.ascontiguousarray(srt, dtype=np.int64), numeric)


NUMPY_SORT_FROM = 4096
"""Values (rows x attributes) from which ``prepare_columns`` sorts with numpy."""

_UNSORTED = np.zeros((0, 0), np.int64)
_NONE = np.zeros(0, np.int64)


@njit(cache=True)
def _prepare(
    mat: np.ndarray, nominal: np.ndarray, limit: int, srt: np.ndarray, numeric: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``prepare_columns`` from ``srt[i]``, the rows of attribute ``numeric[i]`` by
    value (equal values in any order); with no rows in ``srt``, sorted here."""
    n_attr, n = mat.shape
    if srt.shape[0] == 0:
        numeric = np.flatnonzero(~nominal)
        srt = np.empty((numeric.shape[0], n), np.int64)
        for i in range(numeric.shape[0]):
            srt[i] = np.argsort(mat[numeric[i]])
    codes = np.zeros((n_attr, n), np.int64)
    orow = np.full(n_attr, -1, np.int64)
    uoff = np.zeros(n_attr + 1, np.int64)
    distinct = np.zeros(n_attr, np.int64)
    for a in range(n_attr):
        if nominal[a]:
            for r in range(n):
                codes[a, r] = int(mat[a, r])
    for i in range(numeric.shape[0]):
        a = numeric[i]
        s = srt[i]
        j = 0
        for t in range(n):
            if t > 0 and mat[a, s[t]] != mat[a, s[t - 1]]:
                j += 1
            codes[a, s[t]] = j
        distinct[a] = j + 1 if n > 0 else 0
    n_sorted = 0
    for a in range(n_attr):
        uoff[a + 1] = uoff[a] + distinct[a]
        if not nominal[a] and distinct[a] > limit:
            n_sorted += 1
            orow[a] = n_sorted
    uv = np.empty(uoff[n_attr])
    uc = np.zeros(uoff[n_attr], np.int64)
    order = np.empty((1 + n_sorted, n), np.int64)
    for r in range(n):
        order[0, r] = r
    start = np.empty(max(n, 1), np.int64)
    for i in range(numeric.shape[0]):
        a = numeric[i]
        lo = uoff[a]
        for r in range(n):
            k = lo + codes[a, r]
            if uc[k] == 0:  # the first row holding the value
                uv[k] = mat[a, r]
            uc[k] += 1
        if orow[a] >= 0:
            at = 0
            for k in range(distinct[a]):
                start[k] = at
                at += uc[lo + k]
            row = order[orow[a]]
            for r in range(n):
                k = codes[a, r]
                row[start[k]] = r
                start[k] += 1
    return order, orow, codes, uv, uc, uoff


@njit(cache=True)
def fold_columns(
    order: np.ndarray,
    codes: np.ndarray,
    nominal: np.ndarray,
    uv: np.ndarray,
    uoff: np.ndarray,
    keep: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The row ``order`` and distinct values (``uv, uc, uoff``) of the rows with
    ``keep``, from the whole set's: each row of ``order`` filtered (so ties stay by
    row number, as sorting the kept rows gives), values without a kept row dropped."""
    n_rows, n = order.shape
    m = 0
    for r in range(n):
        if keep[r]:
            m += 1
    out = np.empty((n_rows, m), np.int64)
    for b in range(n_rows):
        j = 0
        for t in range(n):
            r = order[b, t]
            if keep[r]:
                out[b, j] = r
                j += 1
    n_attr = codes.shape[0]
    held = np.zeros(uv.shape[0], np.int64)
    for a in range(n_attr):
        if nominal[a]:
            continue
        lo = uoff[a]
        for r in range(n):
            if keep[r]:
                held[lo + codes[a, r]] += 1
    f_off = np.zeros(n_attr + 1, np.int64)
    for a in range(n_attr):
        count = 0
        for u in range(uoff[a], uoff[a + 1]):
            if held[u] > 0:
                count += 1
        f_off[a + 1] = f_off[a] + count
    f_uv = np.empty(f_off[n_attr])
    f_uc = np.empty(f_off[n_attr], np.int64)
    at = 0
    for u in range(uv.shape[0]):
        if held[u] > 0:
            f_uv[at] = uv[u]
            f_uc[at] = held[u]
            at += 1
    return out, f_uv, f_uc, f_off
