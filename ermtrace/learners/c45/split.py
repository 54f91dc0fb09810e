"""C4.5 split evaluation as J48's C45Split / C45ModelSelection compute it.

Numeric attributes: every boundary between distinct sorted values (distinct means more
than 1e-5 apart) is a candidate; both sides must hold ``minSplit`` rows, with
``minSplit = 0.1 * n / numClasses`` clamped to ``[minNoObj, 25]``; the best
information gain (first maximum, 1e-6 tolerance) is penalised by
``log2(#candidates) / n`` (Release 8's MDL correction) and the cut is the midpoint
of the two values. Nominal attributes split multiway on their declared values and
need at least two branches with ``minNoObj`` rows. The chosen attribute has the
highest gain ratio among those whose gain is at least the average gain minus 1e-3.

The kernels take an optional ``skip`` position so the same arithmetic evaluates
"this node without one row", which is what the fast leave-one-out needs;
``tree.select`` combines them into C45ModelSelection's choice at a node.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numba import njit

from ermtrace.learners.c45.stats import sm

_LOG2 = math.log(2.0)


@njit(cache=True)
def _lnf(x: float) -> float:
    if x < 1e-6:
        return 0.0
    return x * math.log(x)


@njit(cache=True)
def _lnf_table(n: int) -> np.ndarray:
    out = np.zeros(n + 1)
    for k in range(n + 1):
        out[k] = _lnf(float(k))
    return out


_TABLE = [np.zeros(1)]


def lnf_table(n: int) -> np.ndarray:
    """``x * ln(x)`` for the integer counts 0..n (counts are whole numbers here)."""
    if len(_TABLE[0]) <= n:
        _TABLE[0] = _lnf_table(max(2 * n, 1024))
    return _TABLE[0]


@njit(cache=True)
def j48_min_split(total: float, n_classes: int, min_obj: int) -> float:
    """J48's ``minSplit``, the rows each side of a numeric cut needs: ``0.1 * total /
    numClasses`` clamped to ``[minNoObj, 25]`` (Weka's 1e-6 comparisons)."""
    min_split = 0.1 * total / n_classes
    if min_split - min_obj < 1e-6:
        return float(min_obj)
    if min_split - 25.0 > 1e-6:
        return 25.0
    return min_split


R_SLACK = 1e-9
"""Relative margin of ``_r_limit`` (rounding in the cut's sum is about 1e-15 relative)."""


@njit(cache=True)
def _cut_sum(left: np.ndarray, right: np.ndarray, bag0: int, bag1: int, lnf: np.ndarray) -> float:
    """J48's sum of ``x ln x`` terms at a cut, in its order of operations (the split's
    entropy times ``-n ln 2``)."""
    r = 0.0
    for k in range(left.shape[0]):
        r += lnf[left[k]]
    r -= lnf[bag0]
    for k in range(right.shape[0]):
        r += lnf[right[k]]
    r -= lnf[bag1]
    return r


@njit(cache=True)
def _cut_gain(r: float, default_ent: float, total: float) -> float:
    """J48's information gain of a cut from its sum ``r`` (``_cut_sum``)."""
    num = default_ent - (-(r / _LOG2))
    if num < 1e-6 and -num < 1e-6:
        return 0.0
    return num / total


@njit(cache=True)
def _r_limit(best: float, total: float, default_ent: float) -> float:
    """A cut whose sum ``r`` is at most this cannot pass J48's ``gain - best > 1e-6``.

    The gain grows with ``r`` (``_cut_gain``, a zero gain never passes since ``best >= 0``),
    so this is the ``r`` of the gain ``best + 1e-6`` solved in exact arithmetic, less a
    margin far above the rounding of either side: the scans compute the gain, two
    divisions, only for the cuts above it, and pick the same cut.
    """
    lim = ((best + 1e-6) * total - default_ent) * _LOG2
    return lim - R_SLACK * (1.0 + abs(lim))


@njit(cache=True)
def numeric_split(
    vals: np.ndarray, cls: np.ndarray, skip: int, n_classes: int, min_obj: int, lnf: np.ndarray
) -> tuple[bool, float, float, int, float]:
    """Best cut on one numeric attribute: (ok, info gain, gain ratio, rows left, midpoint).

    ``vals``/``cls`` are the node's rows sorted by value; ``skip`` is a position to
    leave out (-1 for none); ``lnf`` is ``lnf_table(len(vals))``.
    """
    n_all = vals.shape[0]
    n = n_all - 1 if skip >= 0 else n_all
    v = vals
    c = cls
    if skip >= 0:
        v = np.empty(n)
        c = np.empty(n, np.int64)
        j = 0
        for t in range(n_all):
            if t != skip:
                v[j] = vals[t]
                c[j] = cls[t]
                j += 1
    per_class = np.zeros(n_classes, np.int64)
    for t in range(n):
        per_class[c[t]] += 1
    return numeric_split_rows(v, c, c[:n], True, per_class, min_obj, lnf)


@njit(cache=True)
def numeric_split_rows(
    vsrc: np.ndarray,
    csrc: np.ndarray,
    rows: np.ndarray,
    direct: bool,
    per_class: np.ndarray,
    min_obj: int,
    lnf: np.ndarray,
) -> tuple[bool, float, float, int, float]:
    """``numeric_split`` of the node whose rows by value are ``rows`` (values
    ``vsrc[rows[t]]``, classes ``csrc[rows[t]]``; with ``direct`` row t is position t,
    ``vsrc``/``csrc`` are the sorted rows and only ``len(rows)`` is read), with
    ``per_class`` its class counts.

    J48's scan evaluates a cut's gain (two divisions) only when its sum of ``x ln x``
    terms is above ``_r_limit`` of the best so far, which no lower sum can pass; with
    two classes the counts stay in registers. The cut, gain and ratio are J48's.
    """
    n = rows.shape[0]
    n_classes = per_class.shape[0]
    total = float(n)
    min_split = j48_min_split(total, n_classes, min_obj)
    if 2 * min_split - n > 1e-6:
        return False, 0.0, 0.0, 0, 0.0
    rv = 0.0
    for k in range(n_classes):
        rv += lnf[per_class[k]]
    default_ent = (lnf[n] - rv) / _LOG2
    best = 0.0
    r_lim = _r_limit(best, total, default_ent)
    split_index = -1
    index = 0
    bag0 = 0
    r0 = 0 if direct else rows[0]
    if n_classes == 2:  # the counts in registers (two or three classes), no branch on the class
        l1 = 0
        p0, p1 = per_class[0], per_class[1]
        for nxt in range(1, n):
            r1 = nxt if direct else rows[nxt]
            l1 += csrc[r0]
            bag0 += 1
            if vsrc[r0] + 1e-5 < vsrc[r1]:
                bag1 = n - bag0
                if min_split - bag0 < 1e-6 and min_split - bag1 < 1e-6:
                    l0 = bag0 - l1
                    r = lnf[l0] + lnf[l1] - lnf[bag0] + lnf[p0 - l0] + lnf[p1 - l1] - lnf[bag1]
                    if r > r_lim:
                        gain = _cut_gain(r, default_ent, total)
                        if gain - best > 1e-6:
                            best = gain
                            split_index = nxt - 1
                            r_lim = _r_limit(best, total, default_ent)
                    index += 1
            r0 = r1
    elif n_classes == 3:
        l1 = 0
        l2 = 0
        p0, p1, p2 = per_class[0], per_class[1], per_class[2]
        for nxt in range(1, n):
            r1 = nxt if direct else rows[nxt]
            k0 = csrc[r0]
            l1 += int(k0 == 1)
            l2 += int(k0 == 2)
            bag0 += 1
            if vsrc[r0] + 1e-5 < vsrc[r1]:
                bag1 = n - bag0
                if min_split - bag0 < 1e-6 and min_split - bag1 < 1e-6:
                    l0 = bag0 - l1 - l2
                    r = lnf[l0] + lnf[l1] + lnf[l2] - lnf[bag0]
                    r = r + lnf[p0 - l0] + lnf[p1 - l1] + lnf[p2 - l2] - lnf[bag1]
                    if r > r_lim:
                        gain = _cut_gain(r, default_ent, total)
                        if gain - best > 1e-6:
                            best = gain
                            split_index = nxt - 1
                            r_lim = _r_limit(best, total, default_ent)
                    index += 1
            r0 = r1
    else:
        left = np.zeros(n_classes, np.int64)
        right = per_class.copy()
        for nxt in range(1, n):
            r1 = nxt if direct else rows[nxt]
            k0 = csrc[r0]
            left[k0] += 1
            right[k0] -= 1
            bag0 += 1
            if vsrc[r0] + 1e-5 < vsrc[r1]:
                bag1 = n - bag0
                if min_split - bag0 < 1e-6 and min_split - bag1 < 1e-6:
                    r = _cut_sum(left, right, bag0, bag1, lnf)
                    if r > r_lim:
                        gain = _cut_gain(r, default_ent, total)
                        if gain - best > 1e-6:
                            best = gain
                            split_index = nxt - 1
                            r_lim = _r_limit(best, total, default_ent)
                    index += 1
            r0 = r1
    if index == 0:
        return False, 0.0, 0.0, 0, 0.0
    best = best - (math.log(index) / _LOG2) / total
    if best < 1e-6:
        return False, 0.0, 0.0, 0, 0.0
    lo = split_index if direct else rows[split_index]
    hi = split_index + 1 if direct else rows[split_index + 1]
    mid = (vsrc[hi] + vsrc[lo]) / 2
    if mid == vsrc[hi]:
        mid = vsrc[lo]
    n_left = split_index + 1
    return True, best, _binary_gain_ratio(lnf, n, n_left, total, best), n_left, mid


@njit(cache=True)
def numeric_split_counts(
    table: np.ndarray, vals: np.ndarray, n: int, n_classes: int, min_obj: int, lnf: np.ndarray
) -> tuple[bool, float, float, int, float]:
    """``numeric_split`` of a node from its class counts per distinct value.

    ``table`` (values x classes, int64) counts the node's rows per value of ``vals``
    (the attribute's distinct values, increasing; values no row of the node holds
    have zero rows and are skipped); ``n`` is the node's row count. The row scan
    evaluates a cut where two consecutive rows are more than 1e-5 apart, with every
    row before it on the left: here that is where two consecutive values the node
    holds are, with every value before it counted on the left, so the same integer
    counts enter the same arithmetic and the result is the same double.
    """
    u = vals.shape[0]
    per_class = np.zeros(n_classes, np.int64)
    held = np.zeros(u, np.int64)
    for j in range(u):
        for k in range(n_classes):
            per_class[k] += table[j, k]
            held[j] += table[j, k]
    codes = np.flatnonzero(held > 0)
    return numeric_split_held(
        table, codes, vals, n, per_class, min_obj, lnf, np.empty(n_classes, np.int64)
    )


@njit(cache=True)
def numeric_split_held(
    table: np.ndarray,
    codes: np.ndarray,
    vals: np.ndarray,
    n: int,
    per_class: np.ndarray,
    min_obj: int,
    lnf: np.ndarray,
    left: np.ndarray,
) -> tuple[bool, float, float, int, float]:
    """``numeric_split_counts`` reading only ``codes``, the values the node holds in
    increasing order (so a node of a few rows costs a few values, whatever the
    attribute's number of values), with ``per_class`` the node's class counts and
    ``left`` scratch of one entry per class. With two or three classes the counts
    stay in registers (``numeric_split_rows``' sums, in the same order)."""
    n_classes = per_class.shape[0]
    total = float(n)
    min_split = j48_min_split(total, n_classes, min_obj)
    if 2 * min_split - n > 1e-6:
        return False, 0.0, 0.0, 0, 0.0
    rv = 0.0
    for k in range(n_classes):
        rv += lnf[per_class[k]]
    default_ent = (lnf[n] - rv) / _LOG2
    left[:] = 0
    bag0 = 0
    best = 0.0
    r_lim = _r_limit(best, total, default_ent)
    best_lo = -1
    best_hi = -1
    best_left = 0
    index = 0
    prev = -1
    if n_classes == 2:
        l0 = 0
        l1 = 0
        p0, p1 = per_class[0], per_class[1]
        for i in range(codes.shape[0]):
            j = codes[i]
            if prev >= 0 and vals[prev] + 1e-5 < vals[j]:
                bag1 = n - bag0
                if min_split - bag0 < 1e-6 and min_split - bag1 < 1e-6:
                    r = lnf[l0] + lnf[l1] - lnf[bag0] + lnf[p0 - l0] + lnf[p1 - l1] - lnf[bag1]
                    if r > r_lim:
                        gain = _cut_gain(r, default_ent, total)
                        if gain - best > 1e-6:
                            best = gain
                            best_lo = prev
                            best_hi = j
                            best_left = bag0
                            r_lim = _r_limit(best, total, default_ent)
                    index += 1
            t0 = table[j, 0]
            t1 = table[j, 1]
            l0 += t0
            l1 += t1
            bag0 += t0 + t1
            prev = j
        return _held_result(vals, lnf, n, total, best, index, best_lo, best_hi, best_left)
    if n_classes == 3:
        l0 = 0
        l1 = 0
        l2 = 0
        p0, p1, p2 = per_class[0], per_class[1], per_class[2]
        for i in range(codes.shape[0]):
            j = codes[i]
            if prev >= 0 and vals[prev] + 1e-5 < vals[j]:
                bag1 = n - bag0
                if min_split - bag0 < 1e-6 and min_split - bag1 < 1e-6:
                    r = lnf[l0] + lnf[l1] + lnf[l2] - lnf[bag0]
                    r = r + lnf[p0 - l0] + lnf[p1 - l1] + lnf[p2 - l2] - lnf[bag1]
                    if r > r_lim:
                        gain = _cut_gain(r, default_ent, total)
                        if gain - best > 1e-6:
                            best = gain
                            best_lo = prev
                            best_hi = j
                            best_left = bag0
                            r_lim = _r_limit(best, total, default_ent)
                    index += 1
            t0 = table[j, 0]
            t1 = table[j, 1]
            t2 = table[j, 2]
            l0 += t0
            l1 += t1
            l2 += t2
            bag0 += t0 + t1 + t2
            prev = j
        return _held_result(vals, lnf, n, total, best, index, best_lo, best_hi, best_left)
    for i in range(codes.shape[0]):
        j = codes[i]
        if prev >= 0 and vals[prev] + 1e-5 < vals[j]:
            bag1 = n - bag0
            if min_split - bag0 < 1e-6 and min_split - bag1 < 1e-6:
                r = 0.0
                for k in range(n_classes):
                    r += lnf[left[k]]
                r -= lnf[bag0]
                for k in range(n_classes):
                    r += lnf[per_class[k] - left[k]]
                r -= lnf[bag1]
                if r > r_lim:
                    gain = _cut_gain(r, default_ent, total)
                    if gain - best > 1e-6:
                        best = gain
                        best_lo = prev
                        best_hi = j
                        best_left = bag0
                        r_lim = _r_limit(best, total, default_ent)
                index += 1
        for k in range(n_classes):
            left[k] += table[j, k]
            bag0 += table[j, k]
        prev = j
    return _held_result(vals, lnf, n, total, best, index, best_lo, best_hi, best_left)


@njit(cache=True)
def _held_result(
    vals: np.ndarray,
    lnf: np.ndarray,
    n: int,
    total: float,
    best: float,
    index: int,
    best_lo: int,
    best_hi: int,
    best_left: int,
) -> tuple[bool, float, float, int, float]:
    """``numeric_split_held``'s answer from its scan: the MDL correction, the midpoint."""
    if index == 0:
        return False, 0.0, 0.0, 0, 0.0
    best = best - (math.log(index) / _LOG2) / total
    if best < 1e-6:
        return False, 0.0, 0.0, 0, 0.0
    mid = (vals[best_hi] + vals[best_lo]) / 2
    if mid == vals[best_hi]:
        mid = vals[best_lo]
    return True, best, _binary_gain_ratio(lnf, n, best_left, total, best), best_left, mid


@njit(cache=True)
def _binary_gain_ratio(lnf: np.ndarray, n: int, n_left: int, total: float, gain: float) -> float:
    """J48's gain ratio of a two-way split with ``n_left`` of ``n`` rows on the left.

    The operations keep Weka's order (including its empty missing-values term), so the
    result is the same double as J48's.
    """
    se = 0.0
    if total > 1e-6:
        se -= lnf[n_left]
        se -= lnf[n - n_left]
        se -= 0.0
        se += lnf[n]
    se = se / _LOG2
    if se < 1e-6 and -se < 1e-6:
        return 0.0
    return gain / (se / total)


@njit(cache=True)
def _gap_gain(
    cum: np.ndarray,
    cum_n: np.ndarray,
    per_class: np.ndarray,
    j: int,
    c0: int,
    after: int,
    n: int,
    min_split: float,
    default_ent: float,
    lnf: np.ndarray,
) -> tuple[bool, float]:
    """(valid, gain) of the cut after group ``j`` once a row of class ``c0`` is gone;
    ``after`` is 1 when that row was left of the cut."""
    n_classes = per_class.shape[0]
    bag0 = cum_n[j] - after
    bag1 = n - bag0
    if not (min_split - bag0 < 1e-6 and min_split - bag1 < 1e-6):
        return False, 0.0
    r = 0.0
    for k in range(n_classes):
        r += lnf[cum[j, k] - (after if k == c0 else 0)]
    r -= lnf[bag0]
    for k in range(n_classes):
        left = cum[j, k] - (after if k == c0 else 0)
        r += lnf[per_class[k] - (1 if k == c0 else 0) - left]
    r -= lnf[bag1]
    num = default_ent - (-(r / _LOG2))
    gain = 0.0
    if not (num < 1e-6 and -num < 1e-6):
        gain = num / float(n)
    return True, gain


@njit(cache=True)
def numeric_split_removals(
    bounds: np.ndarray,
    gcounts: np.ndarray,
    rem_group: np.ndarray,
    rem_class: np.ndarray,
    rem_edge: np.ndarray,
    min_obj: int,
    lnf: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``numeric_split`` on a node minus one row, for many removed rows at once.

    The node is given as its groups: runs of sorted values with no cut inside (J48
    cuts between neighbours ``v`` < ``w`` only where ``v + 1e-5 < w``), each with its
    class counts (``gcounts``, groups x classes) and ``bounds`` (groups x 4: smallest
    value, largest value, second smallest and second largest distinct value).
    Removal t takes one row of class ``rem_class[t]`` out of group ``rem_group[t]``;
    ``rem_edge[t]`` is 1 when that row alone holds its group's largest value, 2 when
    it alone holds the smallest (the cut beside it then gets another midpoint), else
    0. A removal must leave the cuts as they were (``numeric_removals`` rescans the
    rows whose removal joins or splits groups otherwise). A cut's gain only depends
    on the removed row's class and side, so per class both variants are computed
    once; each removal then replays J48's first-maximum scan (with its 1e-6
    tolerance) over the cuts left of the row (a prefix, precomputed) and right of it.
    The arithmetic is that of scanning the reduced rows.
    """
    n_groups, n_classes = gcounts.shape
    m = rem_group.shape[0]
    ok = np.zeros(m, np.bool_)
    ig = np.zeros(m)
    ratio = np.zeros(m)
    n_left_out = np.zeros(m, np.int64)
    mid_out = np.zeros(m)
    if n_groups < 2:
        return ok, ig, ratio, n_left_out, mid_out
    cum = np.zeros((n_groups, n_classes), np.int64)
    cum_n = np.zeros(n_groups, np.int64)
    per_class = np.zeros(n_classes, np.int64)
    size = np.zeros(n_groups, np.int64)
    for g in range(n_groups):
        for k in range(n_classes):
            per_class[k] += gcounts[g, k]
            cum[g, k] = per_class[k]
            size[g] += gcounts[g, k]
        cum_n[g] = cum_n[g - 1] + size[g] if g > 0 else size[g]
    n = cum_n[n_groups - 1] - 1
    total = float(n)
    min_split = j48_min_split(total, n_classes, min_obj)
    if 2 * min_split - n > 1e-6:
        return ok, ig, ratio, n_left_out, mid_out
    n_gaps = n_groups - 1
    for c0 in range(n_classes):
        has = False
        for t in range(m):
            if rem_class[t] == c0:
                has = True
                break
        if not has:
            continue
        rv = 0.0
        for k in range(n_classes):
            rv += lnf[per_class[k] - (1 if k == c0 else 0)]
        default_ent = (lnf[n] - rv) / _LOG2
        valid_a = np.zeros(n_gaps, np.bool_)
        gain_a = np.zeros(n_gaps)
        valid_b = np.zeros(n_gaps, np.bool_)
        gain_b = np.zeros(n_gaps)
        for j in range(n_gaps):
            valid_a[j], gain_a[j] = _gap_gain(
                cum, cum_n, per_class, j, c0, 0, n, min_split, default_ent, lnf
            )
            valid_b[j], gain_b[j] = _gap_gain(
                cum, cum_n, per_class, j, c0, 1, n, min_split, default_ent, lnf
            )
        # Scan state after the cuts 0..g-1 taken with the row on their right.
        pre_best = np.zeros(n_gaps + 1)
        pre_j = np.full(n_gaps + 1, -1, np.int64)
        pre_count = np.zeros(n_gaps + 1, np.int64)
        best = 0.0
        best_j = -1
        count = 0
        for j in range(n_gaps):
            pre_best[j] = best
            pre_j[j] = best_j
            pre_count[j] = count
            if valid_a[j]:
                if gain_a[j] - best > 1e-6:
                    best = gain_a[j]
                    best_j = j
                count += 1
        pre_best[n_gaps] = best
        pre_j[n_gaps] = best_j
        pre_count[n_gaps] = count
        # Removal t scans the cuts right of its row (``valid_b``/``gain_b`` from
        # ``s_scan`` on) starting from the prefix's state. J48's first-maximum scan
        # takes a cut when ``gain - best > 1e-6``, and from the first cut it takes the
        # rest of the scan no longer depends on where it started: ``final[j]`` is the
        # cut a scan ends on when it takes j. The first cut taken from ``s_scan`` with
        # ``best = B`` is the nearest cut beyond ``s_scan`` with ``gain - B > 1e-6``;
        # such a cut is a strict running maximum of the gains from ``s_scan`` on (the
        # test is monotone in the gain), so it is found by bisecting the stack of
        # those maxima (``stack``: positions, nearest on top, gains increasing
        # downwards), built right to left. Same comparisons, O((gaps + rows) log gaps)
        # instead of O(gaps x rows).
        suf_count = np.zeros(n_gaps + 2, np.int64)
        for j in range(n_gaps - 1, -1, -1):
            suf_count[j] = suf_count[j + 1] + (1 if valid_b[j] else 0)
        scan_at = np.empty(m, np.int64)
        n_at = np.zeros(n_gaps + 2, np.int64)
        for t in range(m):
            if rem_class[t] != c0:
                continue
            g0 = rem_group[t]
            s_scan = g0 + 1 if (size[g0] == 1 and g0 < n_groups - 1) else g0
            scan_at[t] = s_scan
            n_at[s_scan] += 1
        # removals bucketed by scan start
        first_at = np.zeros(n_gaps + 3, np.int64)
        for p in range(n_gaps + 2):
            first_at[p + 1] = first_at[p] + n_at[p]
        fill = first_at.copy()
        bucket = np.empty(max(first_at[n_gaps + 2], 1), np.int64)
        for t in range(m):
            if rem_class[t] == c0:
                bucket[fill[scan_at[t]]] = t
                fill[scan_at[t]] += 1
        final = np.empty(n_gaps + 1, np.int64)
        stack = np.empty(n_gaps + 1, np.int64)
        top = 0  # stack[0:top]; stack[top - 1] is the nearest
        for p in range(n_gaps + 1, -1, -1):
            if p <= n_gaps:
                # the stack holds the running maxima of the cuts p .. n_gaps - 1
                for q in range(first_at[p], first_at[p + 1]):
                    t = bucket[q]
                    g0 = rem_group[t]
                    start = g0
                    if size[g0] == 1 and g0 == n_groups - 1:
                        start = g0 - 1  # the last cut disappears with the last group
                    best = pre_best[start]
                    best_j = pre_j[start]
                    index = pre_count[start] + suf_count[p]
                    taken = _first_above(stack, top, gain_b, best)
                    if taken >= 0:
                        best_j = final[taken]
                        best = gain_b[best_j]
                    if index == 0:
                        continue
                    best = best - (math.log(index) / _LOG2) / total
                    if best < 1e-6:
                        continue
                    lo = bounds[best_j, 1]
                    hi = bounds[best_j + 1, 0]
                    if size[g0] == 1 and best_j == g0 - 1:
                        hi = bounds[g0 + 1, 0]  # group g0 vanishes with its row
                    elif rem_edge[t] == 1 and best_j == g0:
                        lo = bounds[g0, 3]
                    elif rem_edge[t] == 2 and best_j == g0 - 1:
                        hi = bounds[g0, 2]
                    mid = (hi + lo) / 2
                    if mid == hi:
                        mid = lo
                    n_left = cum_n[best_j] - (1 if best_j >= g0 else 0)
                    ok[t] = True
                    ig[t] = best
                    ratio[t] = _binary_gain_ratio(lnf, n, n_left, total, best)
                    n_left_out[t] = n_left
                    mid_out[t] = mid
            j = p - 1
            if 0 <= j < n_gaps and valid_b[j]:
                nxt = _first_above(stack, top, gain_b, gain_b[j])
                final[j] = j if nxt < 0 else final[nxt]
                while top > 0 and gain_b[stack[top - 1]] <= gain_b[j]:
                    top -= 1
                stack[top] = j
                top += 1
    return ok, ig, ratio, n_left_out, mid_out


@njit(cache=True)
def numeric_removals(
    sv: np.ndarray, cs: np.ndarray, n_classes: int, min_obj: int, lnf: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``numeric_split(sv, cs, t, ...)`` for every position t of a node's sorted rows
    (``sv`` values, ``cs`` classes), as arrays per position.

    Rows are grouped into runs without a cut inside (``numeric_split_removals``).
    Removing a row leaves those cuts as they are unless the row alone holds a value
    strictly inside its run and its two neighbours are more than 1e-5 apart (the run
    splits in two): only such rows are rescanned one by one. Values closer than
    1e-5 are common in raw sensor data, so this keeps the cost near linear there.
    """
    m = sv.shape[0]
    ok = np.zeros(m, np.bool_)
    gain = np.zeros(m)
    ratio = np.zeros(m)
    n_left = np.zeros(m, np.int64)
    mid = np.zeros(m)
    if m == 0:
        return ok, gain, ratio, n_left, mid
    n_groups = 1
    for t in range(1, m):
        if sv[t - 1] + 1e-5 < sv[t]:
            n_groups += 1
    bounds = np.empty((n_groups, 4))
    gcounts = np.zeros((n_groups, n_classes), np.int64)
    group_of = np.empty(m, np.int64)
    g = -1
    for t in range(m):
        if t == 0 or sv[t - 1] + 1e-5 < sv[t]:
            g += 1
            bounds[g, 0] = sv[t]
            bounds[g, 2] = sv[t]
            bounds[g, 3] = sv[t]
        elif sv[t] != sv[t - 1]:
            if bounds[g, 2] == bounds[g, 0]:
                bounds[g, 2] = sv[t]  # the second smallest distinct value
            bounds[g, 3] = sv[t - 1]  # the distinct value before the largest so far
        bounds[g, 1] = sv[t]
        group_of[t] = g
        gcounts[g, cs[t]] += 1
    edge = np.zeros(m, np.int64)
    rescan = np.zeros(m, np.bool_)
    for t in range(m):
        g = group_of[t]
        alone = (t == 0 or sv[t - 1] != sv[t]) and (t == m - 1 or sv[t + 1] != sv[t])
        if not alone or bounds[g, 0] == bounds[g, 1]:
            continue
        if sv[t] == bounds[g, 1]:
            edge[t] = 1
        elif sv[t] == bounds[g, 0]:
            edge[t] = 2
        elif sv[t - 1] + 1e-5 < sv[t + 1]:
            rescan[t] = True
    kind_at = np.full(n_groups * n_classes * 3, -1, np.int64)
    n_kinds = 0
    for t in range(m):
        if rescan[t]:
            continue
        k = (group_of[t] * n_classes + cs[t]) * 3 + edge[t]
        if kind_at[k] < 0:
            kind_at[k] = n_kinds
            n_kinds += 1
    rem_group = np.empty(n_kinds, np.int64)
    rem_class = np.empty(n_kinds, np.int64)
    rem_edge = np.empty(n_kinds, np.int64)
    for k in range(n_groups * n_classes * 3):
        if kind_at[k] >= 0:
            rem_group[kind_at[k]] = k // (3 * n_classes)
            rem_class[kind_at[k]] = (k // 3) % n_classes
            rem_edge[kind_at[k]] = k % 3
    r_ok, r_gain, r_ratio, r_left, r_mid = numeric_split_removals(
        bounds, gcounts, rem_group, rem_class, rem_edge, min_obj, lnf
    )
    for t in range(m):
        if rescan[t]:
            ok[t], gain[t], ratio[t], n_left[t], mid[t] = numeric_split(
                sv, cs, t, n_classes, min_obj, lnf
            )
            continue
        k = kind_at[(group_of[t] * n_classes + cs[t]) * 3 + edge[t]]
        ok[t] = r_ok[k]
        gain[t] = r_gain[k]
        ratio[t] = r_ratio[k]
        n_left[t] = r_left[k]
        mid[t] = r_mid[k]
    return ok, gain, ratio, n_left, mid


@njit(cache=True)
def _first_above(stack: np.ndarray, top: int, gain: np.ndarray, best: float) -> int:
    """The nearest cut on the stack of running maxima with ``gain - best > 1e-6``
    (-1: none). Gains grow from the top (``stack[top - 1]``) down, and the test is
    monotone in the gain, so the cuts passing it are a bottom part of the stack."""
    if top == 0 or not gain[stack[0]] - best > 1e-6:
        return -1
    lo = 0  # passes
    hi = top - 1
    while lo < hi:
        mid = (lo + hi + 1) // 2
        if gain[stack[mid]] - best > 1e-6:
            lo = mid
        else:
            hi = mid - 1
    return stack[lo]


@njit(cache=True)
def nominal_split(counts: np.ndarray, min_obj: int) -> tuple[bool, float, float]:
    """Multiway split on a nominal attribute from its (values x classes) counts."""
    n_bags, n_classes = counts.shape
    per_bag = np.zeros(n_bags)
    per_class = np.zeros(n_classes)
    total = 0.0
    for b in range(n_bags):
        for k in range(n_classes):
            per_bag[b] += counts[b, k]
            per_class[k] += counts[b, k]
        total += per_bag[b]
    big = 0
    for b in range(n_bags):
        if min_obj - per_bag[b] < 1e-6:
            big += 1
    if big <= 1:
        return False, 0.0, 0.0
    rv = 0.0
    for k in range(n_classes):
        rv += _lnf(per_class[k])
    old_ent = (_lnf(total) - rv) / _LOG2
    r = 0.0
    for b in range(n_bags):
        for k in range(n_classes):
            r += _lnf(counts[b, k])
        r -= _lnf(per_bag[b])
    num = old_ent - (-(r / _LOG2))
    gain = 0.0
    if not (num < 1e-6 and -num < 1e-6):
        gain = num / total
    se = 0.0
    if total > 1e-6:
        for b in range(n_bags):
            se -= _lnf(per_bag[b])
        se -= _lnf(0.0)
        se += _lnf(total)
    se = se / _LOG2
    ratio = 0.0
    if not (se < 1e-6 and -se < 1e-6):
        ratio = gain / (se / total)
    return True, gain, ratio


@njit(cache=True)
def nominal_split_counts(
    table: np.ndarray, width: int, min_obj: int, lnf: np.ndarray
) -> tuple[bool, float, float]:
    """``nominal_split`` of the whole-number counts ``table[:width]`` (int64), its
    ``x ln x`` terms read from ``lnf`` instead of computed: the same doubles, since
    the table holds ``_lnf`` of each count and float sums of counts are exact."""
    n_classes = table.shape[1]
    total = 0
    big = 0
    for b in range(width):
        bag = 0
        for k in range(n_classes):
            bag += table[b, k]
        total += bag
        if min_obj - float(bag) < 1e-6:
            big += 1
    if big <= 1:
        return False, 0.0, 0.0
    rv = 0.0
    for k in range(n_classes):
        col = 0
        for b in range(width):
            col += table[b, k]
        rv += lnf[col]
    old_ent = (lnf[total] - rv) / _LOG2
    r = 0.0
    se = 0.0
    for b in range(width):
        bag = 0
        for k in range(n_classes):
            r += lnf[table[b, k]]
            bag += table[b, k]
        r -= lnf[bag]
    num = old_ent - (-(r / _LOG2))
    ftotal = float(total)
    gain = 0.0
    if not (num < 1e-6 and -num < 1e-6):
        gain = num / ftotal
    if ftotal > 1e-6:
        for b in range(width):
            bag = 0
            for k in range(n_classes):
                bag += table[b, k]
            se -= lnf[bag]
        se -= 0.0
        se += lnf[total]
    se = se / _LOG2
    ratio = 0.0
    if not (se < 1e-6 and -se < 1e-6):
        ratio = gain / (se / ftotal)
    return True, gain, ratio


@njit(cache=True)
def _choose_one(
    ok: np.ndarray, gain: np.ndarray, ratio: np.ndarray, in_average: np.ndarray, t: int
) -> int:
    n_attr = ok.shape[0]
    total = 0.0
    valid = 0
    for a in range(n_attr):
        if ok[a, t] and in_average[a]:
            total = total + gain[a, t]
            valid += 1
    if valid == 0:
        return -1
    average = total / valid
    best = -1
    best_ratio = 0.0
    for a in range(n_attr):
        if ok[a, t] and gain[a, t] >= average - 1e-3 and ratio[a, t] - best_ratio > 1e-6:
            best = a
            best_ratio = ratio[a, t]
    if best_ratio < 1e-6 and -best_ratio < 1e-6:
        return -1
    return best


@njit(cache=True)
def removal_choices(
    mat: np.ndarray,
    nominal: np.ndarray,
    n_values: np.ndarray,
    y: np.ndarray,
    idx: np.ndarray,
    n_classes: int,
    min_obj: int,
    in_average: np.ndarray,
    lnf: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``select_rows`` on rows ``idx`` without ``idx[t]``, for every t at once.

    Returns per t the chosen attribute (-1: none) and, per attribute, the rows left
    and the midpoint of its best cut (numeric attributes; (attributes, rows) arrays).
    """
    n_attr = mat.shape[0]
    m = idx.shape[0]
    ok = np.zeros((n_attr, m), np.bool_)
    gain = np.zeros((n_attr, m))
    ratio = np.zeros((n_attr, m))
    n_left = np.zeros((n_attr, m), np.int64)
    mid = np.zeros((n_attr, m))
    yy = np.empty(m, np.int64)
    for t in range(m):
        yy[t] = y[idx[t]]
    vals = np.empty(m)
    for a in range(n_attr):
        for t in range(m):
            vals[t] = mat[a, idx[t]]
        if nominal[a]:
            nv = n_values[a]
            table = np.zeros((nv, n_classes))
            for t in range(m):
                table[int(vals[t]), yy[t]] += 1.0
            done = np.zeros((nv, n_classes), np.bool_)
            res_ok = np.zeros((nv, n_classes), np.bool_)
            res_gain = np.zeros((nv, n_classes))
            res_ratio = np.zeros((nv, n_classes))
            for t in range(m):
                v = int(vals[t])
                c = yy[t]
                if not done[v, c]:
                    table[v, c] -= 1.0
                    res_ok[v, c], res_gain[v, c], res_ratio[v, c] = nominal_split(table, min_obj)
                    table[v, c] += 1.0
                    done[v, c] = True
                ok[a, t] = res_ok[v, c]
                gain[a, t] = res_gain[v, c]
                ratio[a, t] = res_ratio[v, c]
            continue
        order = np.argsort(vals, kind="mergesort")
        r_ok, r_gain, r_ratio, r_left, r_mid = numeric_removals(
            vals[order], yy[order], n_classes, min_obj, lnf
        )
        for t in range(m):
            u = order[t]
            ok[a, u] = r_ok[t]
            gain[a, u] = r_gain[t]
            ratio[a, u] = r_ratio[t]
            n_left[a, u] = r_left[t]
            mid[a, u] = r_mid[t]
    best = np.empty(m, np.int64)
    for t in range(m):
        best[t] = _choose_one(ok, gain, ratio, in_average, t)
    return best, n_left, mid


def counts_in_rule(nominal: Sequence[bool], n_values: Sequence[int], n_all: int) -> list[bool]:
    """Which attributes take part in the average gain (C45ModelSelection's 0.3 rule).

    A nominal attribute with at least 0.3 * (training-set size) declared values is
    left out of the average, unless every attribute is such a nominal one.
    """
    limit = 0.3 * n_all
    multi_val = True
    for nom, nv in zip(nominal, n_values, strict=True):
        if not nom or sm(nv, limit):
            multi_val = False
            break
    return [
        (not nom) or multi_val or sm(nv, limit) for nom, nv in zip(nominal, n_values, strict=True)
    ]


@njit(cache=True)
def in_average_of(nominal: np.ndarray, n_values: np.ndarray, n_all: int) -> np.ndarray:
    """``counts_in_rule`` in a kernel (a K-fold fit reads the rule on its own size)."""
    limit = 0.3 * n_all
    multi_val = True
    for a in range(nominal.shape[0]):
        if not nominal[a] or limit - n_values[a] > 1e-6:
            multi_val = False
            break
    out = np.empty(nominal.shape[0], np.bool_)
    for a in range(nominal.shape[0]):
        out[a] = (not nominal[a]) or multi_val or limit - n_values[a] > 1e-6
    return out
