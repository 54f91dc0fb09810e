"""The arithmetic of ``ermtrace/engine/pairs.py`` for many pairs in one compiled call.

:func:`pair_stats` takes each pair's five error pieces (LOO of each side, each side's
model on the other side's examples, LOO of the merged set) and gives the nine ē's,
ER, the t statistics of the two one-sided paired t-tests and the criterion that
fails, with the operations of ``pairs.estimate_from_vectors`` in the same order: means
are numpy's pairwise sum (:func:`pairwise_sum`, numpy's own blocking, so the sums are
``np.add.reduce``'s bit for bit) divided by the length; the standard deviation is
``pairs._sd``'s. Student's t CDF is applied afterwards by :func:`p_values` with
scipy's ``stdtr`` on arrays (the same elementwise function ``one_sided_paired_p``
calls). :func:`gloo_rules` turns leave-one-out probabilities of each row's own class
into GLOO errors with the degenerate-set rules of ``gloo.Runtime.loo_errors``.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from scipy.special import stdtr

from ermtrace.engine.gloo import TOLERANCE, ZERO

#: ``failed`` codes of :func:`pair_stats` (0: a candidate; 1, criterion 1, is decided
#: before it: ``pairs.PairNumbers`` uses all four).
NOT_FAILED, FAILED_MIN_EXAMPLES_CODE, FAILED_ER_CODE, FAILED_COMPLEMENT_CODE = 0, 1, 2, 3
#: t-test outcome kinds: p = 0, p = 1 (the zero-variance rule), or Student's t CDF.
P_ZERO, P_ONE, P_STUDENT = 0, 1, 2
_BLOCK = 128  # numpy's PW_BLOCKSIZE


@numba.njit(cache=True)
def _leaf_sum(a: np.ndarray, lo: int, n: int) -> float:
    """numpy's pairwise sum of ``a[lo:lo + n]`` for n <= 128: a plain loop below 8,
    else eight accumulators, combined as numpy combines them, then the remainder."""
    if n < 8:
        res = 0.0
        for i in range(lo, lo + n):
            res += a[i]
        return res
    r0 = a[lo]
    r1 = a[lo + 1]
    r2 = a[lo + 2]
    r3 = a[lo + 3]
    r4 = a[lo + 4]
    r5 = a[lo + 5]
    r6 = a[lo + 6]
    r7 = a[lo + 7]
    i = 8
    end = n - (n % 8)
    while i < end:
        r0 += a[lo + i]
        r1 += a[lo + i + 1]
        r2 += a[lo + i + 2]
        r3 += a[lo + i + 3]
        r4 += a[lo + i + 4]
        r5 += a[lo + i + 5]
        r6 += a[lo + i + 6]
        r7 += a[lo + i + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[lo + i]
        i += 1
    return res


@numba.njit(cache=True)
def _half(n: int) -> int:
    n2 = n // 2
    return n2 - n2 % 8


@numba.njit(cache=True)
def _tree_sum(a: np.ndarray, lo: int, n: int, stack: np.ndarray, partial: np.ndarray) -> float:
    """numpy's pairwise sum above 128: ``sum(first half) + sum(second half)``, halves cut
    as numpy cuts them (a multiple of 8), down to :func:`_leaf_sum`. Walked with an
    explicit stack (``stack``: (depth, 3) ints, ``partial``: each node's left sum), not
    by recursion: numba's on-disk cache of a recursive function can crash the process
    that loads it."""
    if n <= _BLOCK:
        return _leaf_sum(a, lo, n)
    top = 0
    stack[0, 0] = lo
    stack[0, 1] = n
    stack[0, 2] = 0  # 0: not visited, 1: left half pending, 2: right half pending
    v = 0.0
    have = False  # v holds the sum of the node just finished
    while True:
        if have:
            if top < 0:
                return v
            if stack[top, 2] == 1:
                partial[top] = v
                stack[top, 2] = 2
                n2 = _half(stack[top, 1])
                right_lo = stack[top, 0] + n2
                right_n = stack[top, 1] - n2
                top += 1
                stack[top, 0] = right_lo
                stack[top, 1] = right_n
                stack[top, 2] = 0
                have = False
            else:
                v = partial[top] + v
                top -= 1
            continue
        node_lo = stack[top, 0]
        node_n = stack[top, 1]
        if node_n <= _BLOCK:
            v = _leaf_sum(a, node_lo, node_n)
            top -= 1
            have = True
            continue
        stack[top, 2] = 1
        top += 1
        stack[top, 0] = node_lo
        stack[top, 1] = _half(node_n)
        stack[top, 2] = 0


_DEPTH = 64


@numba.njit(cache=True)
def pairwise_sum(a: np.ndarray, lo: int, n: int) -> float:
    """``np.add.reduce(a[lo:lo + n])`` for float64 ``a``: numpy's pairwise summation
    (eight accumulators over blocks of at most 128, halves above), same order."""
    return _tree_sum(a, lo, n, np.empty((_DEPTH, 3), dtype=np.int64), np.empty(_DEPTH))


@numba.njit(cache=True)
def _mean(a: np.ndarray, lo: int, n: int, stack: np.ndarray, partial: np.ndarray) -> float:
    return _tree_sum(a, lo, n, stack, partial) / n


@numba.njit(cache=True)
def _t_parts(
    d: np.ndarray, n: int, scratch: np.ndarray, stack: np.ndarray, partial: np.ndarray
) -> tuple[int, float, float]:
    """``one_sided_paired_p``'s steps on ``d[:n]`` up to the CDF: (kind, df, t)."""
    mean = _mean(d, 0, n, stack, partial)
    sd = 0.0
    if n > 1:
        for r in range(n):
            x = d[r] - mean
            scratch[r] = x * x
        sd = math.sqrt(_tree_sum(scratch, 0, n, stack, partial) / (n - 1))
    if not sd >= ZERO:
        return (P_ZERO if mean < -ZERO else P_ONE), 0.0, 0.0
    return P_STUDENT, float(n - 1), mean / (sd / math.sqrt(n))


@numba.njit(cache=True)
def gloo_rules(
    own: np.ndarray, codes: np.ndarray, offsets: np.ndarray, n_classes: int
) -> np.ndarray:
    """GLOO errors ``1 - own`` of each set (rows ``offsets[s]:offsets[s + 1]`` of ``own``,
    their class codes ``codes``), with ``Runtime.loo_errors``'s rules: a single-class set
    errs 0 everywhere (1 - 1/C for a lone example); with two classes present, an example
    alone in its class errs 1 (the reduced set has the other class only)."""
    out = np.empty(own.shape[0])
    counts = np.zeros(n_classes, dtype=np.int64)
    for s in range(offsets.shape[0] - 1):
        lo, hi = offsets[s], offsets[s + 1]
        n = hi - lo
        for c in range(n_classes):
            counts[c] = 0
        for q in range(lo, hi):
            counts[codes[q]] += 1
        present = 0
        for c in range(n_classes):
            if counts[c] > 0:
                present += 1
        if present == 1:
            fill = 0.0 if n > 1 else 1.0 - 1.0 / n_classes
            for q in range(lo, hi):
                out[q] = fill
            continue
        for q in range(lo, hi):
            out[q] = 1.0 - own[q]
            if present == 2 and counts[codes[q]] == 1:
                out[q] = 1.0
    return out


@numba.njit(cache=True)
def pair_stats(
    block_loo: np.ndarray,
    block_start: np.ndarray,
    side_a: np.ndarray,
    side_b: np.ndarray,
    merged_loo: np.ndarray,
    merged_start: np.ndarray,
    cross: np.ndarray,
    cross_start: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """For pair p with sides ``side_a[p]``, ``side_b[p]`` (slots into ``block_loo``,
    their LOO vectors at ``block_start``), LOO(M) at ``merged_start[p]`` and
    ``cross[cross_start[2p]:]`` = A(i) on j's examples, ``cross[cross_start[2p + 1]:]`` =
    A(j) on i's: (the nine ē's in ``pairs.KEYS`` order, ER, t-test kinds (P, 2),
    (df, t) (P, 2, 2), failed codes)."""
    n_pairs = side_a.shape[0]
    errors = np.empty((n_pairs, 9))
    er = np.empty(n_pairs)
    kinds = np.empty((n_pairs, 2), dtype=np.int64)
    tests = np.zeros((n_pairs, 2, 2))
    failed = np.zeros(n_pairs, dtype=np.int64)
    longest = 0
    for p in range(n_pairs):
        size = merged_start[p + 1] - merged_start[p]
        longest = max(longest, size)
    joined = np.empty(longest)
    diff = np.empty(longest)
    scratch = np.empty(longest)
    st = np.empty((_DEPTH, 3), dtype=np.int64)
    pa = np.empty(_DEPTH)
    for p in range(n_pairs):
        a0 = block_start[side_a[p]]
        ni = block_start[side_a[p] + 1] - a0
        b0 = block_start[side_b[p]]
        nj = block_start[side_b[p] + 1] - b0
        m0 = merged_start[p]
        x_ij = cross_start[2 * p]
        x_ji = cross_start[2 * p + 1]
        n = ni + nj
        e_ii = _mean(block_loo, a0, ni, st, pa)
        e_ij = _mean(cross, x_ij, nj, st, pa)
        e_ji = _mean(cross, x_ji, ni, st, pa)
        e_jj = _mean(block_loo, b0, nj, st, pa)
        e_mi = _mean(merged_loo, m0, ni, st, pa)
        e_mj = _mean(merged_loo, m0 + ni, nj, st, pa)
        e_mm = _mean(merged_loo, m0, n, st, pa)
        # (i, M) = LOO(i) ++ e(i, j)
        for r in range(ni):
            joined[r] = block_loo[a0 + r]
        for r in range(nj):
            joined[ni + r] = cross[x_ij + r]
        e_im = _mean(joined, 0, n, st, pa)
        for r in range(n):
            diff[r] = merged_loo[m0 + r] - joined[r]
        kinds[p, 0], tests[p, 0, 0], tests[p, 0, 1] = _t_parts(diff, n, scratch, st, pa)
        # (j, M) = e(j, i) ++ LOO(j)
        for r in range(ni):
            joined[r] = cross[x_ji + r]
        for r in range(nj):
            joined[ni + r] = block_loo[b0 + r]
        e_jm = _mean(joined, 0, n, st, pa)
        for r in range(n):
            diff[r] = merged_loo[m0 + r] - joined[r]
        kinds[p, 1], tests[p, 1, 0], tests[p, 1, 1] = _t_parts(diff, n, scratch, st, pa)
        errors[p, 0] = e_ii
        errors[p, 1] = e_ij
        errors[p, 2] = e_im
        errors[p, 3] = e_ji
        errors[p, 4] = e_jj
        errors[p, 5] = e_jm
        errors[p, 6] = e_mi
        errors[p, 7] = e_mj
        errors[p, 8] = e_mm
        fi = float(ni)
        fj = float(nj)
        er[p] = (fi * e_ii + fj * e_jj) / float(n) - e_mm
        low = e_jm if e_jm < e_im else e_im  # Python's min(e_im, e_jm)
        if not er[p] >= -TOLERANCE:
            failed[p] = FAILED_ER_CODE
        elif not e_mm <= low + TOLERANCE:
            failed[p] = FAILED_COMPLEMENT_CODE
    return errors, er, kinds, tests, failed


def p_values(kinds: np.ndarray, tests: np.ndarray) -> np.ndarray:
    """p-values from :func:`pair_stats`'s kinds and (df, t): 0, 1, or ``stdtr(df, t)``."""
    p = np.where(kinds == P_ZERO, 0.0, 1.0)
    student = kinds == P_STUDENT
    if student.any():
        p[student] = stdtr(tests[..., 0][student], tests[..., 1][student])
    return p


__all__ = [
    "FAILED_COMPLEMENT_CODE",
    "FAILED_ER_CODE",
    "FAILED_MIN_EXAMPLES_CODE",
    "NOT_FAILED",
    "gloo_rules",
    "p_values",
    "pair_stats",
    "pairwise_sum",
]
