"""Exact leave-one-out for C4.5 without refitting n trees from scratch.

Why it is exact. Given the settings every fold shares (classes, ``minNoObj``, CF and
the training-set size n - 1 that the 0.3 rule reads), J48's grown, collapsed and
pruned subtree at a node is a pure function of the multiset of rows at that node:
the split choice reads only those rows; collapse compares the subtree's training
errors with the node's; pruning and subtree raising re-route only those rows through
tests of that subtree. (Numeric thresholds are the largest *training-set* value not
above the midpoint, but no training value lies between threshold and midpoint, so
routing training rows by either is the same; only the held-out row itself can fall
in between, and it is routed with thresholds recomputed on the training set without
it.)

Removing row i changes the rows of exactly the nodes on i's path in the tree grown
on all rows. At every grown node one kernel (``split.removal_choices``) computes the
split choice on the node's rows minus i for all of its rows i at once: unchanged,
the same test with a new midpoint, or a different test (or a leaf). Fold i then
walks its path from the root (``fold``): where the choice is unchanged every
sibling subtree receives the same rows as before, so the full fit's grown and pruned
forms are reused as they are; where it changes, the subtree is regrown on its rows
minus i. Collapse and prune decisions are redone bottom-up along the path with the
reused siblings, the recomputed child and the node's rows minus i. Exact duplicate
rows share their fold outright (their folds train on the same multiset of rows).

A class held by a single row (when the classes come from the labels, so the fold
has one class fewer and J48's ``minSplit`` changes) is handled by a literal refit.

Everything per fold runs in compiled kernels on the flat arrays of ``tree.py``.
"""

from __future__ import annotations

from dataclasses import replace
from typing import NamedTuple

import numpy as np
from numba import njit, types
from numba.typed import Dict

from ermtrace.learners.c45.split import (
    nominal_split,
    nominal_split_counts,
    numeric_split,
    numeric_split_held,
    numeric_split_rows,
    removal_choices,
)
from ermtrace.learners.c45.stats import best_class, num_incorrect
from ermtrace.learners.c45.tree import (
    G_ATTR,
    G_COUNTS,
    G_E,
    G_ERR,
    G_KID0,
    G_MID,
    G_NK,
    G_NLEFT,
    G_PRUNED,
    G_S,
    G_THR,
    M_GK,
    M_GN,
    M_LEN,
    NO_RAISING,
    P_ATTR,
    P_KID0,
    Data,
    Grown,
    Pool,
    Problem,
    Test,
    _partition,
    _sum_errors,
    branch_of,
    choose_attribute,
    decision,
    fit_tree,
    grow,
    largest_branch,
    leaf_for,
    leaves_below,
    make_pruned,
    new_grown,
    new_leaf,
    new_pool,
    prune_grown,
    raise_decision,
    threshold,
    training_leaf,
    write_distribution,
)

_SAME, _MID, _CHANGED = 0, 1, 2
_RECORD_KEY = types.Tuple((types.int64, types.int64, types.float64))
_MEMO_VALUE = types.UniTuple(types.int64, 3)


class Routes(NamedTuple):
    """Subtree raising's cached routes (``raising_routes``): per ``X * maxk + b`` the
    first entry (-1: none) and the entry count, then each entry's leaf and the class
    counts all of X's rows put there."""

    first: np.ndarray
    length: np.ndarray
    leaves: np.ndarray
    counts: np.ndarray


class FullFit(NamedTuple):
    """What every fold reads of the full fit (grown with the n - 1 setting): its root
    and grown node count, each row's position in ``order[0]``, per grown node the
    split choice without each of its rows (``node_choices``, at ``info_off[node]`` +
    position in the node: status, midpoint, new attribute), whether the full fit kept
    the node's own test over its children's pruned forms (``kept``), and the raising
    routes."""

    root: int
    n_grown: int
    pos: np.ndarray
    info_off: np.ndarray
    status: np.ndarray
    mids: np.ndarray
    new_attr: np.ndarray
    kept: np.ndarray
    routes: Routes


class Seen(NamedTuple):
    """Split choices without each row at the nodes of records' subtrees
    (``record_choice``): node -> offset (-1 once seen), the status, midpoint and
    attribute arrays, and how much of them is filled."""

    at: Dict
    status: np.ndarray
    mids: np.ndarray
    new_attr: np.ndarray
    used: np.ndarray


class Records(NamedTuple):
    """Changed split choices shared by the folds making them (``make_record``):
    (node, new attribute, midpoint) -> record; per record its first child in ``kids``
    and child count (``info``) and threshold (``thr``); ``meta``: records, children and
    ``order`` columns used; ``seen`` the choices inside them."""

    index: Dict
    info: np.ndarray
    thr: np.ndarray
    kids: np.ndarray
    meta: np.ndarray
    seen: Seen


@njit(cache=True)
def node_choices(
    data: Data,
    grown: Grown,
    node: int,
    status: np.ndarray,
    mids: np.ndarray,
    new_attr: np.ndarray,
) -> None:
    """What removing each row of grown ``node`` does to its split choice, written per
    position in ``order[0, s:e]``: status (same / new midpoint / changed), the fold's
    midpoint and, where changed, the fold's attribute (-1: the node becomes a leaf)."""
    mat, nominal, y = data.mat, data.nominal, data.y
    gi, gf = grown.ints, grown.floats
    n_classes = data.n_classes
    min_obj = data.min_obj
    s = gi[node, G_S]
    e = gi[node, G_E]
    m = e - s
    idx = grown.order[0, s:e]
    counts = gf[node, G_COUNTS : G_COUNTS + n_classes]
    a = gi[node, G_ATTR]
    for t in range(m):
        status[t] = _SAME
        mids[t] = gf[node, G_MID]
        new_attr[t] = -1
    stop_by_class = np.zeros(n_classes, np.bool_)
    all_stop = True
    for c in range(n_classes):
        if counts[c] > 0:
            reduced = counts.copy()
            reduced[c] -= 1.0
            total = 0.0
            for k in range(n_classes):
                total += reduced[k]
            top = reduced[best_class(reduced)]
            stop_by_class[c] = (2 * min_obj - total > 1e-6) or (
                total - top < 1e-6 and top - total < 1e-6
            )
    for t in range(m):
        if not stop_by_class[y[idx[t]]]:
            all_stop = False
    if a < 0 and all_stop:
        return
    best, n_left, mid = removal_choices(
        mat, nominal, data.n_values, y, idx, n_classes, min_obj, data.in_average, data.lnf
    )
    thr = gf[node, G_THR]
    for t in range(m):
        r = idx[t]
        b = -1 if stop_by_class[y[r]] else best[t]
        if a < 0:
            changed = b >= 0
        else:
            changed = b != a
            if not nominal[a]:
                was_left = 1 if mat[a, r] - thr < 1e-6 else 0
                if n_left[a, t] != gi[node, G_NLEFT] - was_left:
                    changed = True
                elif not changed and mid[a, t] != gf[node, G_MID]:
                    status[t] = _MID
                    mids[t] = mid[a, t]
        if changed:
            status[t] = _CHANGED
            new_attr[t] = b
            if b >= 0 and not nominal[b]:
                mids[t] = mid[b, t]


@njit(cache=True)
def raising_routes(data: Data, grown: Grown, pool: Pool, n_grown: int) -> Routes:
    """Subtree raising's routes, once per leave-one-out: for every grown test X and
    branch b the largest branch can be in a fold (some branch one row smaller), the
    class counts at each leaf of the full fit's pruned branch b when all of X's rows
    are fed through it. A fold that only removes row i from what reaches that branch
    gets ``branch_errors`` from these minus i at i's leaf (``routed_errors``)."""
    y, maxk, lc = data.y, data.maxk, pool.lc
    gi, gkids, order = grown.ints, grown.kids, grown.order
    first = np.full(n_grown * maxk + 1, -1, np.int64)
    length = np.zeros(n_grown * maxk + 1, np.int64)
    wanted = np.zeros(n_grown * maxk, np.bool_)
    total = 0
    for node in range(n_grown):
        nk = gi[node, G_NK]
        if gi[node, G_ATTR] < 0:
            continue
        kid0 = gi[node, G_KID0]
        sizes = np.empty(nk, np.int64)
        for j in range(nk):
            kid = gkids[kid0 + j]
            sizes[j] = gi[kid, G_E] - gi[kid, G_S]
        for k in range(nk):
            if sizes[k] == 0:
                continue
            sizes[k] -= 1
            b = largest_branch(sizes)
            sizes[k] += 1
            if not wanted[node * maxk + b]:
                wanted[node * maxk + b] = True
                total += len(leaves_below(pool, gi[gkids[kid0 + b], G_PRUNED]))
    leaves = np.empty(max(total, 1), np.int64)
    counts = np.zeros((max(total, 1), lc.shape[1]))
    at = 0
    for node in range(n_grown):
        if gi[node, G_ATTR] < 0:
            continue
        kid0 = gi[node, G_KID0]
        for b in range(gi[node, G_NK]):
            if not wanted[node * maxk + b]:
                continue
            top = gi[gkids[kid0 + b], G_PRUNED]
            for t in range(gi[node, G_S], gi[node, G_E]):
                r = order[0, t]
                lc[training_leaf(data, pool, top, r), y[r]] += 1.0
            first[node * maxk + b] = at
            for leaf in leaves_below(pool, top):
                leaves[at] = leaf
                counts[at] = lc[leaf]
                lc[leaf, :] = 0.0
                at += 1
            length[node * maxk + b] = at - first[node * maxk + b]
    return Routes(first, length, leaves, counts)


@njit(cache=True)
def routed_errors(data: Data, pool: Pool, top: int, routes: Routes, slot: int, i: int) -> float:
    """``branch_errors`` of the full fit's pruned branch ``top`` fed with its node's
    rows without row i, from the cached routes of all rows at ``slot`` (the same
    counts, summed by the same recursion)."""
    lc = pool.lc
    start = routes.first[slot]
    for t in range(start, start + routes.length[slot]):
        lc[routes.leaves[t]] = routes.counts[t]
    lc[training_leaf(data, pool, top, i), data.y[i]] -= 1.0
    return _sum_errors(data, pool, top)


@njit(cache=True)
def row_choice(data: Data, grown: Grown, node: int, i: int) -> tuple[int, float, int]:
    """``node_choices`` for the one row i of grown ``node``: (status, midpoint, new
    attribute). For the nodes of a regrown subtree (``make_record``), which only a
    few folds reach, so the split scan runs once per fold that does."""
    mat, nominal, n_values, y, lnf = data.mat, data.nominal, data.n_values, data.y, data.lnf
    gi, gf = grown.ints, grown.floats
    n_classes = data.n_classes
    min_obj = data.min_obj
    a = gi[node, G_ATTR]
    reduced = gf[node, G_COUNTS : G_COUNTS + n_classes].copy()
    reduced[y[i]] -= 1.0
    total = 0.0
    for k in range(n_classes):
        total += reduced[k]
    top = reduced[best_class(reduced)]
    if (2 * min_obj - total > 1e-6) or (total - top < 1e-6 and top - total < 1e-6):
        return (_SAME if a < 0 else _CHANGED), gf[node, G_MID], -1
    s = gi[node, G_S]
    e = gi[node, G_E]
    m = e - s
    rows = grown.order[0, s:e]
    n_attr = mat.shape[0]
    ok = np.zeros(n_attr, np.bool_)
    gain = np.zeros(n_attr)
    ratio = np.zeros(n_attr)
    n_left = np.zeros(n_attr, np.int64)
    mid = np.zeros(n_attr)
    vals = np.empty(m)
    cls = np.empty(m, np.int64)
    per_class = np.zeros(n_classes, np.int64)
    fast = False  # row i is one of the node's (else the scans below, as written)
    for t in range(m):
        if rows[t] != i:
            per_class[y[rows[t]]] += 1
        else:
            fast = True
    inside = np.zeros(0, np.bool_)
    left = np.empty(n_classes, np.int64)
    for b in range(n_attr):
        width = n_values[b] if nominal[b] else data.scan.uoff[b + 1] - data.scan.uoff[b]
        if fast and (nominal[b] or (data.orow[b] < 0 and 4 * m >= width)):
            # counted (columns.py): the node's class counts per value, without row i
            table = np.zeros((width, n_classes), np.int64)
            codes = data.codes[b]
            for t in range(m):
                r = rows[t]
                table[codes[r], y[r]] += 1
            table[codes[i], y[i]] -= 1
            if nominal[b]:
                ok[b], gain[b], ratio[b] = nominal_split_counts(table, width, min_obj, lnf)
                continue
            held = np.empty(width, np.int64)
            n_held = 0
            for j in range(width):
                for k in range(n_classes):
                    if table[j, k] > 0:
                        held[n_held] = j
                        n_held += 1
                        break
            lo, hi = data.scan.uoff[b], data.scan.uoff[b + 1]
            ok[b], gain[b], ratio[b], n_left[b], mid[b] = numeric_split_held(
                table, held[:n_held], data.scan.uv[lo:hi], m - 1, per_class, min_obj, lnf, left
            )
            continue
        if nominal[b]:
            table = np.zeros((n_values[b], n_classes))
            for t in range(m):
                r = rows[t]
                table[int(mat[b, r]), y[r]] += 1.0
            table[int(mat[b, i]), y[i]] -= 1.0
            ok[b], gain[b], ratio[b] = nominal_split(table, min_obj)
            continue
        if fast and data.orow[b] >= 0 and 8 * m >= data.order.shape[1]:
            # the whole set's sorted row, filtered: the node's rows by value (ties by
            # row number, as the stable sort below), row i left out
            if inside.shape[0] == 0:
                inside = np.zeros(data.order.shape[1], np.bool_)
                for t in range(m):
                    inside[rows[t]] = True
                inside[i] = False
            srow = data.order[data.orow[b]]
            kept = np.empty(m - 1, np.int64)
            j = 0
            for t in range(srow.shape[0]):
                if inside[srow[t]]:
                    kept[j] = srow[t]
                    j += 1
            ok[b], gain[b], ratio[b], n_left[b], mid[b] = numeric_split_rows(
                mat[b], y, kept, False, per_class, min_obj, lnf
            )
            continue
        for t in range(m):
            vals[t] = mat[b, rows[t]]
        srt = np.argsort(vals, kind="mergesort")
        skip = -1
        for t in range(m):
            r = rows[srt[t]]
            cls[t] = y[r]
            if r == i:
                skip = t
        ok[b], gain[b], ratio[b], n_left[b], mid[b] = numeric_split(
            vals[srt], cls, skip, n_classes, min_obj, lnf
        )
    best = choose_attribute(ok, gain, ratio, data.in_average)
    if a < 0:
        if best < 0:
            return _SAME, gf[node, G_MID], -1
        return _CHANGED, (gf[node, G_MID] if nominal[best] else mid[best]), best
    changed = best != a
    if not nominal[a]:
        was_left = 1 if mat[a, i] - gf[node, G_THR] < 1e-6 else 0
        if n_left[a] != gi[node, G_NLEFT] - was_left:
            changed = True
        elif not changed and mid[a] != gf[node, G_MID]:
            return _MID, mid[a], -1
    if changed:
        return _CHANGED, (mid[best] if best >= 0 and not nominal[best] else gf[node, G_MID]), best
    return _SAME, gf[node, G_MID], -1


@njit(cache=True)
def record_choice(
    data: Data, grown: Grown, node: int, i: int, seen: Seen
) -> tuple[int, float, int]:
    """``row_choice`` for a node of a record's subtree. The first fold that reaches the
    node scans it for its row; from the second on, ``node_choices`` of all its rows
    (one sort per attribute instead of one per fold) is kept in ``seen``."""
    at, status, mids, new, used = seen
    gi, order = grown.ints, grown.order
    s = gi[node, G_S]
    m = gi[node, G_E] - s
    off = at.get(node, -2)
    if off == -2:
        at[node] = -1
        return row_choice(data, grown, node, i)
    if off == -1:
        if used[0] + m > status.shape[0]:
            return row_choice(data, grown, node, i)
        off = used[0]
        end = off + m
        node_choices(data, grown, node, status[off:end], mids[off:end], new[off:end])
        used[0] = end
        at[node] = off
    for t in range(m):
        if order[0, s + t] == i:
            return status[off + t], mids[off + t], new[off + t]
    return row_choice(data, grown, node, i)


@njit(cache=True)
def _sorted_rows(data: Data, order: np.ndarray, p: int, m: int) -> None:
    """Every sorted attribute's row of ``order[:, p:p + m]`` from the rows listed in
    ``order[0, p:p + m]`` (by row number): the whole set's sorted row filtered when the
    segment holds an eighth of the rows or more (linear), else sorted (ties by row
    number either way, so the same order)."""
    mat, n = data.mat, data.order.shape[1]
    inside = np.zeros(n, np.bool_)
    for t in range(m):
        inside[order[0, p + t]] = True
    vals = np.empty(m)
    for b in range(mat.shape[0]):
        row = data.orow[b]
        if row < 0:
            continue
        if 8 * m >= n:
            j = p
            for t in range(n):
                r = data.order[row, t]
                if inside[r]:
                    order[row, j] = r
                    j += 1
            continue
        for t in range(m):
            vals[t] = mat[b, order[0, p + t]]
        order[row, p : p + m] = order[0, p : p + m][np.argsort(vals, kind="mergesort")]


@njit(cache=True)
def make_record(
    data: Data, grown: Grown, pool: Pool, recs: Records, node: int, a: int, mid: float
) -> int:
    """The split of grown ``node``'s rows (all of them) by a new test on ``a`` at
    ``mid``, each branch grown and pruned (every subtree, as the full fit's) in fresh
    segments of ``order``: a record (-1: a pool is full). Every fold whose choice at
    ``node`` becomes this test shares it: its tree takes the branches without its row
    as they are, and walks the branch holding its row like the full fit's tree."""
    mat, nominal, n_values, maxk = data.mat, data.nominal, data.n_values, data.maxk
    gi, gkids, order, meta = grown.ints, grown.kids, grown.order, grown.meta
    rinfo, rthr, rkids, rmeta = recs.info, recs.thr, recs.kids, recs.meta
    s = gi[node, G_S]
    e = gi[node, G_E]
    m = e - s
    nk = n_values[a] if nominal[a] else 2
    p = rmeta[2]
    rid = rmeta[0]
    if (
        p + m > order.shape[1]
        or rid >= rinfo.shape[0]
        or rmeta[1] + nk > rkids.shape[0]
        or meta[M_GN] + nk + m * maxk > gi.shape[0]
        or meta[M_GK] + nk + m * maxk > gkids.shape[0]
    ):
        return -1
    thr = 0.0
    if not nominal[a]:
        thr = threshold(data.values, mat, a, mid, -1)
    # The node's segment is its children's runs one after the other: its rows by row
    # number again (row 0), then sorted by value for every sorted attribute.
    order[0, p : p + m] = np.sort(order[0, s:e])
    _sorted_rows(data, order, p, m)
    sizes = _partition(data, grown, p, p + m, a, thr, nk)
    rmeta[2] += m
    kid0 = rmeta[1]
    at = p
    for k in range(nk):
        top = grow(data, grown, at, at + sizes[k])
        if prune_grown(data, grown, pool, top, True) < 0:
            return -1
        rkids[kid0 + k] = top
        at += sizes[k]
    rmeta[1] += nk
    rinfo[rid, 0] = kid0
    rinfo[rid, 1] = nk
    rthr[rid] = thr
    rmeta[0] += 1
    return rid


@njit(cache=True)
def fold(
    data: Data,
    grown: Grown,
    pool: Pool,
    full: FullFit,
    recs: Records,
    saved: np.ndarray,
    i: int,
) -> tuple[int, bool]:
    """The pruned tree of the training set without row i (-1: a pool is full), and
    whether every fold with i's key (``fold_key``) gets the same tree.

    Walks i's path down to its leaf. Where the split choice without i changes to a
    new test, the path goes on in the record of that test (``make_record``, shared
    by the folds making the same change) down the branch holding i, whose nodes'
    choices without i come from ``record_choice``. Then collapse and pruning are redone
    upwards. Records made on the way stay in the pools (``saved``).
    The tree is shared by the key when no choice on the path changed, no node raised a
    branch, and every raising candidate routed by the key had the full fit's tests
    (``same``: the recomputed child has the shape of the full fit's pruned child;
    ``kept[X]``: the full fit kept X's own test and pruned sons).
    """
    mat, nominal, y, n_classes = data.mat, data.nominal, data.y, data.n_classes
    gi, gf, gkids, order, meta = grown.ints, grown.floats, grown.kids, grown.order, grown.meta
    pi = pool.ints
    n_grown, info_off, pos, kept = full.n_grown, full.info_off, full.pos, full.kept
    rinfo, rthr, rkids = recs.info, recs.thr, recs.kids
    path = [0]
    path_rec = [0]
    path_attr = [0]
    path_mid = [0.0]
    path_thr = [0.0]
    path_k = [0]
    path.pop()
    path_rec.pop()
    path_attr.pop()
    path_mid.pop()
    path_thr.pop()
    path_k.pop()
    reusable = True
    plain = True  # no split choice or midpoint changes on i's path
    node = full.root
    to_leaf = True  # the walk ends at a leaf (else: the choice at ``node`` is a leaf)
    while True:
        a = gi[node, G_ATTR]
        mid = gf[node, G_MID]
        thr = gf[node, G_THR]
        if node < n_grown:
            at = info_off[node] + pos[i] - gi[node, G_S]
            st, new_mid, new_attr = full.status[at], full.mids[at], full.new_attr[at]
        else:
            st, new_mid, new_attr = record_choice(data, grown, node, i, recs.seen)
        if st == _MID:
            reusable = False
            plain = False
            mid = new_mid
            thr = threshold(data.values, mat, a, mid, -1)
        elif st == _CHANGED:
            reusable = False
            plain = False
            if new_attr < 0:
                to_leaf = False
                break
            if nominal[new_attr]:
                new_mid = 0.0
            key = (np.int64(node), np.int64(new_attr), new_mid)
            if key in recs.index:
                rid = recs.index[key]
            else:
                rid = make_record(data, grown, pool, recs, node, new_attr, new_mid)
                if rid < 0:
                    return -1, False
                recs.index[key] = rid
            k = branch_of(mat, nominal, new_attr, rthr[rid], i)
            path.append(node)
            path_rec.append(rid)
            path_attr.append(new_attr)
            path_mid.append(new_mid)
            path_thr.append(rthr[rid])
            path_k.append(k)
            node = rkids[rinfo[rid, 0] + k]
            continue
        if a < 0:
            break
        k = branch_of(mat, nominal, a, gf[node, G_THR], i)  # the child holding row i
        path.append(node)
        path_rec.append(-1)
        path_attr.append(a)
        path_mid.append(mid)
        path_thr.append(thr)
        path_k.append(k)
        node = gkids[gi[node, G_KID0] + k]
    saved[:] = meta  # keep the records made on the way
    counts = gf[node, G_COUNTS : G_COUNTS + n_classes].copy()
    counts[y[i]] -= 1.0
    err = num_incorrect(counts)
    sub = new_leaf(data, pool, counts)
    # the subtree so far has the shape of the full fit's pruned subtree
    same = to_leaf and node < n_grown
    for d in range(len(path) - 1, -1, -1):
        if sub < 0:
            return -1, False
        node = path[d]
        rid = path_rec[d]
        k = path_k[d]
        top_test = node < n_grown and rid < 0  # a test of the full fit, as it grew
        s = gi[node, G_S]
        e = gi[node, G_E]
        counts = gf[node, G_COUNTS : G_COUNTS + n_classes].copy()
        counts[y[i]] -= 1.0
        if rid < 0:
            nk = gi[node, G_NK]
            kids = gkids[gi[node, G_KID0] : gi[node, G_KID0] + nk]
        else:
            nk = rinfo[rid, 1]
            kids = rkids[rinfo[rid, 0] : rinfo[rid, 0] + nk]
        train_err = 0.0
        for j in range(nk):
            train_err = train_err + (err if j == k else gf[kids[j], G_ERR])
        err = train_err
        full_leaf = top_test and pi[gi[node, G_PRUNED], P_ATTR] < 0
        if data.collapse and train_err >= num_incorrect(counts) - 1e-3:
            sub = new_leaf(data, pool, counts)
            same = full_leaf
            continue
        sons = np.empty(nk, np.int64)
        sizes = np.empty(nk, np.int64)
        for j in range(nk):
            kid = kids[j]
            sons[j] = sub if j == k else gi[kid, G_PRUNED]
            sizes[j] = gi[kid, G_E] - gi[kid, G_S] - (1 if j == k else 0)
        rows = order[0, s:e]
        b = largest_branch(sizes)
        if not data.raising:
            what = decision(data, pool, sons, counts, NO_RAISING)
        elif top_test and (b != k or (same and plain)):
            # branch b is the full fit's (or, b == k, has its shape and tests): its
            # routes of the node's rows are cached, minus row i
            slot = node * data.maxk + b
            branch_err = routed_errors(data, pool, gi[kids[b], G_PRUNED], full.routes, slot, i)
            what = decision(data, pool, sons, counts, branch_err)
        else:
            # the node's rows by branch: the grown children's segments of ``order``
            at = gi[kids[0], G_S]
            by_branch = order[0, at : gi[kids[nk - 1], G_E]]
            lo = gi[kids[b], G_S] - at
            hi = gi[kids[b], G_E] - at
            what = raise_decision(data, pool, sons, counts, b, by_branch, i, lo, hi)
        if what == 1 or (data.raising and b == k and not same):
            reusable = False
        test = Test(path_attr[d], path_mid[d], path_thr[d])
        sub = make_pruned(data, pool, test, sons, rows, i, counts, what, b)
        if not top_test:
            same = False
        else:
            same = full_leaf if what == 0 else (what == 2 and kept[node] and same)
    return sub, reusable and sub >= 0


@njit(cache=True)
def fold_key(data: Data, grown: Grown, pool: Pool, full: FullFit, i: int, key: np.ndarray) -> int:
    """What fold i's tree depends on when ``fold`` calls it shareable, written to
    ``key``: the removed row's class, its grown leaf, and at each node of its path its
    leaf in the full fit's pruned largest branch (whose errors minus row i decide
    raising). Returns the key's length, or 0 when some choice on the path changes."""
    mat, nominal = data.mat, data.nominal
    gi, gf, gkids = grown.ints, grown.floats, grown.kids
    key[0] = data.y[i]
    n = 1
    node = full.root
    while True:
        if full.status[full.info_off[node] + full.pos[i] - gi[node, G_S]] != _SAME:
            return 0
        if gi[node, G_ATTR] < 0:
            key[n] = node
            return n + 1
        a = gi[node, G_ATTR]
        k = branch_of(mat, nominal, a, gf[node, G_THR], i)
        kid0 = gi[node, G_KID0]
        if data.raising:
            nk = gi[node, G_NK]
            sizes = np.empty(nk, np.int64)
            for j in range(nk):
                kid = gkids[kid0 + j]
                sizes[j] = gi[kid, G_E] - gi[kid, G_S] - (1 if j == k else 0)
            b = largest_branch(sizes)
            key[n] = training_leaf(data, pool, gi[gkids[kid0 + b], G_PRUNED], i)
            n += 1
        node = gkids[kid0 + k]


@njit(cache=True)
def loo_kernel(data: Data, folds: np.ndarray, capacity: int, out: np.ndarray, start: int) -> int:
    """Leave-one-out predictions of rows ``folds[start:]`` into ``out`` (one row each);
    returns how many folds are done (less than all when the pool of ``capacity``
    pruned nodes ran full: call again from there with a bigger one)."""
    mat, nominal = data.mat, data.nominal
    n = data.y.shape[0]
    # The full fit's rows in columns 0..n-1, the records' (``make_record``) after them.
    order = np.empty((data.order.shape[0], capacity), np.int64)
    order[:, :n] = data.order
    meta = np.zeros(M_LEN, np.int64)
    grown = new_grown(data, order, capacity, meta)
    pool = new_pool(data, capacity, meta)
    gi, gkids, pi, pkids = grown.ints, grown.kids, pool.ints, pool.kids
    root = grow(data, grown, 0, n)
    n_grown = meta[M_GN]
    if prune_grown(data, grown, pool, root, True) < 0:
        return start
    pos = np.empty(n, np.int64)
    for t in range(n):
        pos[order[0, t]] = t
    info_off = np.zeros(n_grown + 1, np.int64)
    for node in range(n_grown):
        info_off[node + 1] = info_off[node] + gi[node, G_E] - gi[node, G_S]
    status = np.empty(info_off[n_grown], np.int64)
    smid = np.empty(info_off[n_grown])
    snew = np.empty(info_off[n_grown], np.int64)
    for node in range(n_grown):
        lo = info_off[node]
        hi = info_off[node + 1]
        node_choices(data, grown, node, status[lo:hi], smid[lo:hi], snew[lo:hi])
    # kept[X]: the full fit's pruned X is X's own test over its children's pruned forms.
    kept = np.zeros(n_grown, np.bool_)
    for node in range(n_grown):
        p = gi[node, G_PRUNED]
        if gi[node, G_ATTR] >= 0 and pi[p, P_ATTR] == gi[node, G_ATTR]:
            kept[node] = True
            for j in range(gi[node, G_NK]):
                if pkids[pi[p, P_KID0] + j] != gi[gkids[gi[node, G_KID0] + j], G_PRUNED]:
                    kept[node] = False
    routes = raising_routes(data, grown, pool, n_grown)
    full = FullFit(root, n_grown, pos, info_off, status, smid, snew, kept, routes)
    # Folds with equal keys share one tree: key hash -> (key start, length, tree).
    memo = Dict.empty(key_type=types.int64, value_type=_MEMO_VALUE)
    store = np.empty(0, np.int64)
    stored = 0
    key = np.empty(2 * n + 2, np.int64)
    recs = Records(
        Dict.empty(key_type=_RECORD_KEY, value_type=types.int64),
        np.empty((capacity, 2), np.int64),
        np.empty(capacity),
        np.empty(capacity * data.maxk, np.int64),
        np.array([0, 0, n], np.int64),
        Seen(
            Dict.empty(key_type=types.int64, value_type=types.int64),
            np.empty(capacity, np.int64),
            np.empty(capacity),
            np.empty(capacity, np.int64),
            np.zeros(1, np.int64),
        ),
    )
    saved = meta.copy()
    x = np.empty(mat.shape[0])
    for f in range(start, folds.shape[0]):
        i = folds[f]
        length = fold_key(data, grown, pool, full, i, key)
        h = np.int64(length)
        for t in range(length):
            h = h * np.int64(1000003) ^ key[t]
        tree = -1
        if length > 0 and h in memo:
            s0, l0, t0 = memo[h]
            if l0 == length and np.array_equal(store[s0 : s0 + l0], key[:length]):
                tree = t0
        if tree < 0:
            tree, shareable = fold(data, grown, pool, full, recs, saved, i)
            if tree < 0:
                return f
            if shareable and length > 0 and h not in memo:
                if stored + length > store.shape[0]:
                    bigger = np.empty(2 * (stored + length), np.int64)
                    bigger[:stored] = store[:stored]
                    store = bigger
                store[stored : stored + length] = key[:length]
                memo[h] = (stored, length, tree)
                stored += length
                saved[:] = meta  # keep the shared tree's nodes in the pool
            else:
                meta[:] = saved
        for a in range(mat.shape[0]):
            x[a] = mat[a, i]
        leaf = leaf_for(pool, nominal, x, tree, data.values, mat, i)
        write_distribution(pool.floats, leaf, out[f])
    return folds.shape[0]


SMALL_SET = 1024
"""Rows x attributes up to which ``first_duplicates`` compares rows directly (a
kernel) rather than sorting them with numpy, whose per-call cost dominates there."""


@njit(cache=True)
def _first_duplicates_small(mat: np.ndarray, y: np.ndarray) -> np.ndarray:
    """``first_duplicates`` by comparing each row with the earlier first rows (equal
    values compared with ``==``, as the sort's comparisons do)."""
    n_attr, n = mat.shape
    first = np.arange(n)
    for i in range(n):
        for j in range(i):
            if first[j] != j or y[j] != y[i]:
                continue
            same = True
            for a in range(n_attr):
                if mat[a, j] != mat[a, i]:
                    same = False
                    break
            if same:
                first[i] = j
                break
    return first


def refit_row(prob: Problem, i: int, fixed_classes: bool) -> np.ndarray:
    """Row i's leave-one-out prediction by literally refitting without it."""
    keep = np.delete(np.arange(prob.n_rows), i)
    y = prob.y[keep]
    present = np.arange(prob.n_classes)
    if not fixed_classes:
        present = np.unique(y)
        y = np.searchsorted(present, y)
    fold_prob = replace(
        prob,
        mat=np.ascontiguousarray(prob.mat[:, keep]),
        y=y,
        n_classes=len(present),
        n_all=len(keep),
    )
    out = np.zeros(prob.n_classes)
    out[present] = fit_tree(fold_prob).predict(prob.mat[:, [i]])[0]
    return out


def first_duplicates(prob: Problem) -> np.ndarray:
    """Per row, the first row with the same attribute values and class (itself if none)."""
    if prob.n_rows * prob.mat.shape[0] <= SMALL_SET:
        return _first_duplicates_small(prob.mat, prob.y)
    keys = np.vstack([prob.mat, prob.y[None, :].astype(np.float64)])
    order = np.lexsort(keys)  # stable: equal rows keep their order
    ordered = keys[:, order]
    starts = np.ones(len(order), bool)
    starts[1:] = (ordered[:, 1:] != ordered[:, :-1]).any(axis=0)
    group = np.cumsum(starts) - 1
    first = np.empty(len(order), np.int64)
    first[order] = order[np.flatnonzero(starts)][group]
    return first


def loo_proba(prob: Problem, fixed_classes: bool = True) -> np.ndarray:
    """Exact leave-one-out class distributions, one row per training row.

    ``fixed_classes``: the class list does not depend on the rows (y Categorical);
    otherwise a fold that loses a class is refitted with one class fewer.
    """
    n = prob.n_rows
    if n < 2:
        raise ValueError("leave-one-out needs at least two rows")
    first = first_duplicates(prob)
    reps = np.flatnonzero(first == np.arange(n))
    counts = np.bincount(prob.y, minlength=prob.n_classes)
    alone = np.zeros(len(reps), bool) if fixed_classes else counts[prob.y[reps]] == 1
    out = np.zeros((n, prob.n_classes))
    for i in reps[alone].tolist():
        out[i] = refit_row(prob, i, fixed_classes)
    folds = np.ascontiguousarray(reps[~alone], dtype=np.int64)
    res = np.zeros((len(folds), prob.n_classes))
    data = prob.pack(n_all=n - 1)  # every fold is a fit on n - 1 rows
    capacity = 4 * (1 + n * data.maxk)
    done = 0
    while done < len(folds):
        done = loo_kernel(data, folds, capacity, res, done)
        capacity *= 2
    out[folds] = res
    return out[first]
