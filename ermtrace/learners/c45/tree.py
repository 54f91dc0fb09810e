"""Growing, collapsing and pruning a C4.5 tree the way J48 does, in compiled kernels.

Every step is a pure function of the rows at a node (plus the few whole-training-set
settings in ``Problem``), which is what makes the fast leave-one-out in ``loo.py``
possible:

- grow: C45ModelSelection at every node (leaf when fewer than ``2 * minNoObj`` rows,
  pure, or no useful split); numeric tests use as threshold the largest training
  value not above the midpoint (J48's ``setSplitPoint``), ``<=`` goes left.
- collapse: a subtree whose training errors are not below its root's (minus 1e-3)
  becomes a leaf (decided top-down, so a node's decision only looks at its subtree).
- prune: bottom-up C4.5 pessimistic pruning (``Stats.addErrs`` with CF) with subtree
  raising: a node becomes a leaf, is replaced by its largest branch (re-fed with all
  the node's rows and pruned again), or stays.

The kernels (numba, compiled once and cached on disk) work on flat arrays, passed in
named bundles (``typing.NamedTuple``s, which numba compiles as plain tuples: a field is
read at no run-time cost): ``Data`` (one training set and its settings), ``Grown``
(the grown tree and the rows of its nodes) and ``Pool`` (pruned nodes):

- the rows of a grown node are a segment ``[s, e)`` of ``order``: row 0 lists them
  by row number, and each numeric attribute with many distinct values has a row
  sorted by its value (``columns.py``; the others are read by counts per value);
  splitting a node partitions every row of ``order`` stably, so children stay sorted
  and no node sorts;
- the grown tree is ``Grown.ints`` (columns ``G_*``: attribute, first child, child
  count, segment, rows left, pruned node, collapse flag) and ``Grown.floats``
  (midpoint, threshold, training errors, class counts) with children listed in
  ``Grown.kids``;
- pruned trees live in a ``Pool``: ``ints`` (columns ``P_*``: attribute, first child,
  child count), ``floats`` (midpoint, threshold, estimated errors, total, class
  counts), ``kids``; nodes are immutable once made, so trees share subtrees (the
  leave-one-out reuses the full fit's). A pool that runs full makes the kernels
  return -1 and the caller retries with a bigger one. A fitted ``Tree`` is a pool of
  its own nodes, copied out in preorder.

Floating-point operations keep J48's order (sums of branch errors left to right, the
same ``addErrs`` expression), so near-ties resolve as in Weka.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numba import njit

from ermtrace.learners.c45.columns import counted_limit, prepare_columns
from ermtrace.learners.c45.split import (
    counts_in_rule,
    lnf_table,
    nominal_split_counts,
    numeric_split_held,
    numeric_split_rows,
)
from ermtrace.learners.c45.stats import (
    best_class,
    leaf_errors,
    num_incorrect,
    total_of,
    z_value,
)

# Columns of gi (grown nodes, int64)
G_ATTR, G_KID0, G_NK, G_S, G_E, G_NLEFT, G_PRUNED, G_COLLAPSE = range(8)
G_INT = 8
# Columns of gf (grown nodes, float64), class counts from G_COUNTS on
G_MID, G_THR, G_ERR, G_COUNTS = range(4)
# Columns of pi (pruned nodes, int64)
P_ATTR, P_KID0, P_NK = range(3)
P_INT = 3
# Columns of pf (pruned nodes, float64), class counts from P_COUNTS on
P_MID, P_THR, P_EST, P_TOTAL, P_COUNTS = range(5)
# meta counters: grown nodes and children, pruned nodes and children
M_GN, M_GK, M_PN, M_PK = range(4)
M_LEN = 4


class Values(NamedTuple):
    """Every numeric attribute's sorted distinct training values (J48's
    ``setSplitPoint`` reads them): attribute a's are ``uv[uoff[a]:uoff[a + 1]]``, ``uc``
    how many rows hold each."""

    uv: np.ndarray
    uc: np.ndarray
    uoff: np.ndarray


class Counted(NamedTuple):
    """The counted attributes' value codes laid out by row, so that one pass over a
    node's rows tallies all of them (``select``): ``attr[j]`` is the j-th counted
    attribute, its codes are the rows ``off[j]:off[j + 1]`` of one tally (as many as
    its values in ``scan``, or its declared nominal values), and ``codes[r, j]`` is
    row r's code plus ``off[j]``, its row in that tally."""

    codes: np.ndarray  # (rows, counted) int64
    attr: np.ndarray  # (counted,) int64
    off: np.ndarray  # (counted + 1,) int64


@njit(cache=True)
def counted_codes(
    codes: np.ndarray, orow: np.ndarray, nominal: np.ndarray, n_values: np.ndarray, uoff: np.ndarray
) -> Counted:
    """``Counted`` of a set whose attributes are read as ``orow`` says (-1: counted).
    A kernel: the same few numpy calls cost the robot domain's many small sets more."""
    n = codes.shape[1]
    attr = np.flatnonzero(orow < 0)
    k = attr.shape[0]
    off = np.zeros(k + 1, np.int64)
    for j in range(k):
        a = attr[j]
        off[j + 1] = off[j] + (n_values[a] if nominal[a] else uoff[a + 1] - uoff[a])
    by_row = np.empty((n, k), np.int64)
    for r in range(n):
        for j in range(k):
            by_row[r, j] = codes[attr[j], r] + off[j]
    return Counted(by_row, attr.astype(np.int64), off)


class Data(NamedTuple):
    """One training set as the kernels read it (``Problem.pack``)."""

    mat: np.ndarray  # (attributes, rows) float64; nominal codes as floats
    codes: np.ndarray  # (attributes, rows) int64: nominal code or rank in ``scan``
    orow: np.ndarray  # (attributes,) int64: the row of ``order`` sorting a (-1: counted)
    order: (
        np.ndarray
    )  # the rows' initial order (``columns.prepare_columns``); copied, never changed
    scan: Values  # the distinct values ``codes`` index (a K-fold fit's: the whole set's)
    counted: Counted  # the counted attributes' codes by row, for ``select``'s tally
    nominal: np.ndarray  # (attributes,) bool
    n_values: np.ndarray  # (attributes,) int64, declared nominal values (0 numeric)
    y: np.ndarray  # int64 class codes
    in_average: np.ndarray  # (attributes,) bool: counts in the average gain (0.3 rule)
    values: Values
    lnf: np.ndarray  # ``split.lnf_table``: x ln x of the counts
    n_classes: int
    min_obj: int  # minNoObj
    raising: bool  # subtree raising
    collapse: bool
    maxk: int  # the widest branching (at least 2)
    cf: float  # the confidence factor, as a Java float
    z: float  # ``stats.z_value(cf)``


class Grown(NamedTuple):
    """A grown tree under construction and the row segments of its nodes.

    ``order`` holds one row of row numbers per attribute (a node's rows are a segment,
    each row sorted by its attribute); ``branch`` is scratch indexed by row number;
    ``meta`` the counters ``M_*``, the same array as the pool's (a leave-one-out fold
    saves and restores all four at once)."""

    order: np.ndarray
    branch: np.ndarray
    ints: np.ndarray  # (nodes, G_INT) int64
    floats: np.ndarray  # (nodes, G_COUNTS + classes) float64
    kids: np.ndarray
    meta: np.ndarray


class Pool(NamedTuple):
    """Pruned nodes (immutable once made; trees share them). ``lc``: per-node class
    counts, zeroed scratch for routing rows through a subtree; ``meta`` as ``Grown``'s."""

    ints: np.ndarray  # (nodes, P_INT) int64
    floats: np.ndarray  # (nodes, P_COUNTS + classes) float64
    kids: np.ndarray
    lc: np.ndarray
    meta: np.ndarray


class Test(NamedTuple):
    """A node's test: attribute, midpoint and threshold (numeric attributes)."""

    attr: int
    mid: float
    thr: float


@njit(cache=True)
def new_grown(data: Data, order: np.ndarray, capacity: int, meta: np.ndarray) -> Grown:
    """Room for ``capacity`` grown nodes over the row order ``order``."""
    return Grown(
        order,
        np.empty(data.y.shape[0], np.int64),
        np.empty((capacity, G_INT), np.int64),
        np.empty((capacity, G_COUNTS + data.n_classes)),
        np.empty(capacity, np.int64),
        meta,
    )


@njit(cache=True)
def new_pool(data: Data, capacity: int, meta: np.ndarray) -> Pool:
    """Room for ``capacity`` pruned nodes."""
    return Pool(
        np.empty((capacity, P_INT), np.int64),
        np.empty((capacity, P_COUNTS + data.n_classes)),
        np.empty(capacity * data.maxk, np.int64),
        np.zeros((capacity, data.n_classes)),
        meta,
    )


@dataclass
class Problem:
    """One training set as arrays, with the settings J48 reads from the whole set."""

    mat: np.ndarray  # (attributes, rows) float64; nominal codes as floats
    nominal: np.ndarray  # (attributes,) bool
    n_values: np.ndarray  # (attributes,) int64, declared nominal values (0 numeric)
    y: np.ndarray  # int64 class codes
    n_classes: int
    min_obj: int
    cf: float  # as a Java float
    raising: bool = True
    do_collapse: bool = True
    n_all: int = -1  # training-set size the 0.3 rule reads (-1: the rows here)
    counted: int = -1  # most distinct values of a counted numeric attribute (-1: the default)
    in_average: np.ndarray = field(init=False)
    uv: np.ndarray = field(init=False)  # sorted distinct values of every numeric attribute
    uc: np.ndarray = field(init=False)  # how many rows hold each
    uoff: np.ndarray = field(init=False)  # attribute a's values: uv[uoff[a]:uoff[a + 1]]
    order: np.ndarray = field(init=False)  # row 0 by row number, then the sorted attributes
    orow: np.ndarray = field(init=False)  # attribute a's row in ``order`` (-1: counted)
    codes: np.ndarray = field(init=False)  # nominal codes, numeric values' ranks in uv
    tallied: Counted = field(init=False)  # the counted attributes' codes by row
    missing: bool = field(init=False)  # a value is NaN: J48's fractional path (``missing.py``)

    def __post_init__(self) -> None:
        n = self.mat.shape[1]
        if self.n_all < 0:
            self.n_all = n
        self.in_average = np.asarray(
            counts_in_rule(self.nominal.tolist(), self.n_values.tolist(), self.n_all), np.bool_
        )
        self.mat = np.ascontiguousarray(self.mat, dtype=np.float64)
        self.missing = bool(np.isnan(self.mat).any())
        if self.missing:  # the fractional path reads ``mat`` only
            empty = np.zeros((0, 0), np.int64)
            self.order, self.orow, self.codes = empty, np.zeros(0, np.int64), empty
            self.uv, self.uc, self.uoff = np.zeros(0), np.zeros(0, np.int64), np.zeros(1, np.int64)
            self.tallied = Counted(empty, np.zeros(0, np.int64), np.zeros(1, np.int64))
            return
        limit = counted_limit(n) if self.counted < 0 else self.counted
        self.order, self.orow, self.codes, self.uv, self.uc, self.uoff = prepare_columns(
            self.mat, np.ascontiguousarray(self.nominal, dtype=np.bool_), limit
        )
        self._signed_zeros()
        self.tallied = counted_codes(
            self.codes,
            self.orow,
            np.ascontiguousarray(self.nominal, dtype=np.bool_),
            np.ascontiguousarray(self.n_values, dtype=np.int64),
            self.uoff,
        )

    def _signed_zeros(self) -> None:
        """Where an attribute holds both zeros, take ``np.unique``'s one as the value
        (the printed threshold), which is what J48's values were read as before."""
        zeros = (self.mat == 0.0) & np.signbit(self.mat)
        for a in np.flatnonzero(zeros.any(axis=1) & ~self.nominal).tolist():
            self.uv[self.uoff[a] : self.uoff[a + 1]] = np.unique(self.mat[a])

    @property
    def n_rows(self) -> int:
        return int(self.mat.shape[1])

    def pack(self, n_all: int | None = None) -> Data:
        """The arrays and settings the kernels take (``n_all``: read the 0.3 rule on
        that training-set size instead)."""
        in_average = self.in_average
        if n_all is not None and n_all != self.n_all:
            in_average = np.asarray(
                counts_in_rule(self.nominal.tolist(), self.n_values.tolist(), n_all), np.bool_
            )
        values = Values(self.uv, self.uc, self.uoff)
        return Data(
            mat=self.mat,
            codes=self.codes,
            orow=self.orow,
            order=self.order,
            scan=values,
            counted=self.tallied,
            nominal=self.nominal,
            n_values=self.n_values,
            y=self.y,
            in_average=in_average,
            values=values,
            lnf=lnf_table(self.n_rows + 1),
            n_classes=int(self.n_classes),
            min_obj=int(self.min_obj),
            raising=bool(self.raising),
            collapse=bool(self.do_collapse),
            maxk=int(max([2, *self.n_values.tolist()])),
            cf=float(self.cf),
            z=float(z_value(self.cf)),
        )


# -- thresholds and routing ------------------------------------------------------


@njit(cache=True)
def threshold(values: Values, mat: np.ndarray, a: int, mid: float, without: int) -> float:
    """J48's ``setSplitPoint``: the largest training value <= ``mid`` (within 1e-6).

    ``without``: a row (a column of ``mat``) whose value does not count (the held-out
    row of a leave-one-out fold; its duplicates still do), -1 for none.
    """
    uv, uc, uoff = values
    lo = uoff[a]
    u = uv[lo : uoff[a + 1]]
    j = np.searchsorted(u, mid + 1e-6) - 1
    while j >= 0 and u[j] - mid >= 1e-6:
        j -= 1
    if j >= 0 and without >= 0 and uc[lo + j] == 1 and u[j] == mat[a, without]:
        j -= 1
    if j >= 0:
        return u[j]
    return -1.7976931348623157e308  # Java's -Double.MAX_VALUE: no value <= mid


@njit(cache=True)
def branch_of(mat: np.ndarray, nominal: np.ndarray, a: int, thr: float, r: int) -> int:
    """The branch training row ``r`` takes at a test on ``a`` (J48's whichSubset)."""
    if nominal[a]:
        return int(mat[a, r])
    return 0 if mat[a, r] - thr < 1e-6 else 1


@njit(cache=True)
def training_leaf(data: Data, pool: Pool, root: int, r: int) -> int:
    """The leaf of the pruned subtree at ``root`` that training row ``r`` reaches."""
    pi, pf, pkids = pool.ints, pool.floats, pool.kids
    node = root
    while pi[node, P_ATTR] >= 0:
        k = branch_of(data.mat, data.nominal, pi[node, P_ATTR], pf[node, P_THR], r)
        node = pkids[pi[node, P_KID0] + k]
    return node


# -- growing -----------------------------------------------------------------------


@njit(cache=True)
def choose_attribute(
    ok: np.ndarray, gain: np.ndarray, ratio: np.ndarray, in_average: np.ndarray
) -> int:
    """C45ModelSelection's attribute from per-attribute split results: the best gain
    ratio among the splits whose gain is at least the average gain (over the
    ``in_average`` attributes with a valid split) minus 1e-3; -1 when none splits
    (``split._choose_one`` is the same rule for every removal at once)."""
    n_attr = ok.shape[0]
    total = 0.0
    valid = 0
    for a in range(n_attr):
        if ok[a] and in_average[a]:
            total = total + gain[a]
            valid += 1
    if valid == 0:
        return -1
    average = total / valid
    best = -1
    best_ratio = 0.0
    for a in range(n_attr):
        if ok[a] and gain[a] >= average - 1e-3 and ratio[a] - best_ratio > 1e-6:
            best = a
            best_ratio = ratio[a]
    if best_ratio < 1e-6 and -best_ratio < 1e-6:
        return -1
    return best


@njit(cache=True)
def select(data: Data, order: np.ndarray, s: int, e: int) -> tuple[int, float, int]:
    """C45ModelSelection's choice on the node ``order[:, s:e]``: (attribute or -1,
    midpoint, rows left). The chosen attribute has the best gain ratio among those
    whose gain is at least the average gain (over ``in_average`` attributes with a
    valid split) minus 1e-3. Counted attributes are tallied together, in one pass
    over the node's rows (``order[0]``) that reads each row's codes side by side
    (``Counted``), sorted ones scanned along their row of ``order``."""
    mat, nominal, y, lnf = data.mat, data.nominal, data.y, data.lnf
    n_classes = data.n_classes
    min_obj = data.min_obj
    n_attr = mat.shape[0]
    m = e - s
    ok = np.zeros(n_attr, np.bool_)
    gain = np.zeros(n_attr)
    ratio = np.zeros(n_attr)
    n_left = np.zeros(n_attr, np.int64)
    mid = np.zeros(n_attr)
    per_class = np.zeros(n_classes, np.int64)
    for t in range(s, e):
        per_class[y[order[0, t]]] += 1
    for a in range(n_attr):
        if data.orow[a] >= 0:
            ok[a], gain[a], ratio[a], n_left[a], mid[a] = numeric_split_rows(
                mat[a], y, order[data.orow[a], s:e], False, per_class, min_obj, lnf
            )
    cc, cattr, coff = data.counted
    n_counted = cattr.shape[0]
    if n_counted == 0:
        return _chosen(data, ok, gain, ratio, n_left, mid)
    tally = _tally(cc, y, order[0, s:e], coff[n_counted], n_classes)
    held = np.empty(max(m, 1), np.int64)
    left = np.empty(n_classes, np.int64)
    uoff = data.scan.uoff
    for j in range(n_counted):
        a = cattr[j]
        lo = coff[j]
        width = coff[j + 1] - lo
        table = tally[lo : lo + width]
        if nominal[a]:
            ok[a], gain[a], ratio[a] = nominal_split_counts(table, width, min_obj, lnf)
            continue
        n_held = _held_codes(table, data.codes[a], order[0, s:e], held)
        ok[a], gain[a], ratio[a], n_left[a], mid[a] = numeric_split_held(
            table,
            held[:n_held],
            data.scan.uv[uoff[a] : uoff[a + 1]],
            m,
            per_class,
            min_obj,
            lnf,
            left,
        )
    return _chosen(data, ok, gain, ratio, n_left, mid)


@njit(cache=True)
def _chosen(
    data: Data,
    ok: np.ndarray,
    gain: np.ndarray,
    ratio: np.ndarray,
    n_left: np.ndarray,
    mid: np.ndarray,
) -> tuple[int, float, int]:
    """``select``'s answer from every attribute's split."""
    best = choose_attribute(ok, gain, ratio, data.in_average)
    if best < 0:
        return -1, 0.0, 0
    return best, mid[best], n_left[best]


@njit(cache=True)
def _tally(
    codes: np.ndarray, y: np.ndarray, rows: np.ndarray, n_codes: int, n_classes: int
) -> np.ndarray:
    """Class counts per code of every counted attribute over ``rows`` (``Counted``:
    attribute j's are the tally's rows ``off[j]:off[j + 1]``). Row by row, the
    attributes side by side: consecutive counts go to different cells, which a
    per-attribute pass over a two- or four-valued attribute did not (each count
    waited for the one before in the same cell)."""
    tally = np.zeros((n_codes, n_classes), np.int64)
    n_counted = codes.shape[1]
    for t in range(rows.shape[0]):
        r = rows[t]
        c = y[r]
        for j in range(n_counted):
            tally[codes[r, j], c] += 1
    return tally


@njit(cache=True)
def _held_codes(table: np.ndarray, codes: np.ndarray, rows: np.ndarray, held: np.ndarray) -> int:
    """The codes the node's ``rows`` hold of one counted attribute (``codes``, its
    tally ``table``), in increasing order, into ``held``; how many. A node of a few
    rows sorts its rows' codes (a year column has 110 values), a larger one reads
    the tally."""
    width = table.shape[0]
    m = rows.shape[0]
    n_held = 0
    if 8 * m < width:
        for t in range(m):  # insertion sort of the rows' codes, duplicates dropped
            c = codes[rows[t]]
            i = n_held
            while i > 0 and held[i - 1] > c:
                i -= 1
            if i > 0 and held[i - 1] == c:
                continue
            for k in range(n_held, i, -1):
                held[k] = held[k - 1]
            held[i] = c
            n_held += 1
        return n_held
    for u in range(width):
        for k in range(table.shape[1]):
            if table[u, k] > 0:
                held[n_held] = u
                n_held += 1
                break
    return n_held


@njit(cache=True)
def _partition(data: Data, grown: Grown, s: int, e: int, a: int, thr: float, nk: int) -> np.ndarray:
    """Reorder every row of ``grown.order[:, s:e]`` stably by branch; the branch sizes."""
    mat, nominal, order, branch = data.mat, data.nominal, grown.order, grown.branch
    m = e - s
    sizes = np.zeros(nk, np.int64)
    for t in range(s, e):
        r = order[0, t]
        k = branch_of(mat, nominal, a, thr, r)
        branch[r] = k
        sizes[k] += 1
    start = np.zeros(nk, np.int64)
    for k in range(1, nk):
        start[k] = start[k - 1] + sizes[k - 1]
    tmp = np.empty(m, np.int64)
    if nk == 2:  # a numeric split: two write positions, no branch on the side
        for b in range(order.shape[0]):
            p0 = 0
            p1 = sizes[0]
            for t in range(s, e):
                r = order[b, t]
                k = branch[r]
                tmp[p0 + k * (p1 - p0)] = r
                p0 += 1 - k
                p1 += k
            order[b, s:e] = tmp
        return sizes
    for b in range(order.shape[0]):
        pos = start.copy()
        for t in range(s, e):
            r = order[b, t]
            k = branch[r]
            tmp[pos[k]] = r
            pos[k] += 1
        order[b, s:e] = tmp
    return sizes


@njit(cache=True)
def _new_grown(data: Data, grown: Grown, s: int, e: int) -> int:
    """A grown leaf on the rows ``grown.order[:, s:e]`` (class counts, training errors)."""
    y, n_classes = data.y, data.n_classes
    gi, gf, order, meta = grown.ints, grown.floats, grown.order, grown.meta
    node = meta[M_GN]
    meta[M_GN] += 1
    gi[node, G_ATTR] = -1
    gi[node, G_KID0] = 0
    gi[node, G_NK] = 0
    gi[node, G_S] = s
    gi[node, G_E] = e
    gi[node, G_NLEFT] = 0
    gi[node, G_PRUNED] = -1
    gi[node, G_COLLAPSE] = 0
    gf[node, G_MID] = 0.0
    gf[node, G_THR] = 0.0
    counts = gf[node, G_COUNTS : G_COUNTS + n_classes]
    counts[:] = 0.0
    for t in range(s, e):
        counts[y[order[0, t]]] += 1.0
    gf[node, G_ERR] = num_incorrect(counts)
    return node


@njit(cache=True)
def grow(data: Data, grown: Grown, s: int, e: int) -> int:
    """Grow J48's unpruned tree on the rows ``grown.order[:, s:e]``; returns its root.

    Nodes are numbered after their parents (children consecutively). Sets every
    node's training errors and collapse flag; thresholds are read from all rows of
    ``data`` (routing training rows by threshold or midpoint is the same).
    """
    mat, nominal, n_values = data.mat, data.nominal, data.n_values
    gi, gf, gkids, meta, order = grown.ints, grown.floats, grown.kids, grown.meta, grown.order
    n_classes = data.n_classes
    root = _new_grown(data, grown, s, e)
    stack = [root]
    while len(stack) > 0:
        node = stack.pop()
        s = gi[node, G_S]
        e = gi[node, G_E]
        counts = gf[node, G_COUNTS : G_COUNTS + n_classes]
        total = float(e - s)
        if 2 * data.min_obj - total > 1e-6:
            continue
        top = counts[best_class(counts)]
        if total - top < 1e-6 and top - total < 1e-6:
            continue
        a, mid, n_left = select(data, order, s, e)
        if a < 0:
            continue
        thr = 0.0
        nk = n_values[a]
        if not nominal[a]:
            thr = threshold(data.values, mat, a, mid, -1)
            gf[node, G_MID] = mid
            gf[node, G_THR] = thr
            gi[node, G_NLEFT] = n_left
            nk = 2
        gi[node, G_ATTR] = a
        sizes = _partition(data, grown, s, e, a, thr, nk)
        kid0 = meta[M_GK]
        meta[M_GK] += nk
        gi[node, G_KID0] = kid0
        gi[node, G_NK] = nk
        at = s
        for k in range(nk):
            kid = _new_grown(data, grown, at, at + sizes[k])
            gkids[kid0 + k] = kid
            stack.append(kid)
            at += sizes[k]
    # Children before parents: training errors of subtrees and the collapse decision.
    for node in range(meta[M_GN] - 1, root - 1, -1):
        if gi[node, G_ATTR] < 0:
            continue
        kid0 = gi[node, G_KID0]
        err = 0.0
        for k in range(gi[node, G_NK]):
            err = err + gf[gkids[kid0 + k], G_ERR]
        counts = gf[node, G_COUNTS : G_COUNTS + n_classes]
        gf[node, G_ERR] = err
        if data.collapse and err >= num_incorrect(counts) - 1e-3:
            gi[node, G_COLLAPSE] = 1
    return root


# -- the pruned-tree pool ----------------------------------------------------------


@njit(cache=True)
def new_leaf(data: Data, pool: Pool, counts: np.ndarray) -> int:
    """A leaf holding ``counts``; -1 when the pool is full."""
    pi, pf, meta = pool.ints, pool.floats, pool.meta
    node = meta[M_PN]
    if node >= pi.shape[0]:
        return -1
    meta[M_PN] += 1
    pi[node, P_ATTR] = -1
    pi[node, P_KID0] = 0
    pi[node, P_NK] = 0
    pf[node, P_MID] = 0.0
    pf[node, P_THR] = 0.0
    pf[node, P_EST] = leaf_errors(counts, data.cf, data.z)
    pf[node, P_TOTAL] = total_of(counts)
    pf[node, P_COUNTS:] = counts
    return node


@njit(cache=True)
def new_test(pool: Pool, counts: np.ndarray, test: Test, sons: np.ndarray) -> int:
    """A node with ``test`` and these sons (estimated errors: their sum); -1 when full."""
    pi, pf, pkids, meta = pool.ints, pool.floats, pool.kids, pool.meta
    node = meta[M_PN]
    nk = sons.shape[0]
    if node >= pi.shape[0] or meta[M_PK] + nk > pkids.shape[0]:
        return -1
    meta[M_PN] += 1
    kid0 = meta[M_PK]
    meta[M_PK] += nk
    est = 0.0
    for k in range(nk):
        pkids[kid0 + k] = sons[k]
        est = est + pf[sons[k], P_EST]
    pi[node, P_ATTR] = test.attr
    pi[node, P_KID0] = kid0
    pi[node, P_NK] = nk
    pf[node, P_MID] = test.mid
    pf[node, P_THR] = test.thr
    pf[node, P_EST] = est
    pf[node, P_TOTAL] = total_of(counts)
    pf[node, P_COUNTS:] = counts
    return node


# -- pruning -----------------------------------------------------------------------


@njit(cache=True)
def largest_branch(sizes: np.ndarray) -> int:
    """``Distribution.maxBag``: the last branch with the most rows."""
    best = 0.0
    index = -1
    for b in range(sizes.shape[0]):
        if sizes[b] - best > -1e-6:
            best = sizes[b]
            index = b
    return index


@njit(cache=True)
def _sum_errors(data: Data, pool: Pool, root: int) -> float:
    """Leaf errors of the counts routed into ``pool.lc``, summed as J48's recursion
    does (each node: its sons left to right); zeroes ``lc`` again."""
    pi, pkids, lc, cf, z = pool.ints, pool.kids, pool.lc, data.cf, data.z
    nodes = [root]
    nxt = [0]
    acc = [0.0]
    value = 0.0
    while len(nodes) > 0:
        node = nodes[-1]
        if pi[node, P_ATTR] < 0:
            value = leaf_errors(lc[node], cf, z)
            lc[node, :] = 0.0
        elif nxt[-1] < pi[node, P_NK]:
            k = nxt[-1]
            nxt[-1] = k + 1
            nodes.append(pkids[pi[node, P_KID0] + k])
            nxt.append(0)
            acc.append(0.0)
            continue
        else:
            value = acc[-1]
        nodes.pop()
        nxt.pop()
        acc.pop()
        if len(acc) > 0:
            acc[-1] = acc[-1] + value
    return value


@njit(cache=True)
def branch_errors(data: Data, pool: Pool, root: int, rows: np.ndarray, skip: int) -> float:
    """``getEstimatedErrorsForBranch``: pessimistic errors of the pruned subtree at
    ``root`` re-fed with ``rows`` (except row ``skip``), counted in ``pool.lc``.
    The literal definition that ``raise_decision`` shortcuts (its tests compare)."""
    y, lc = data.y, pool.lc
    for t in range(rows.shape[0]):
        r = rows[t]
        if r == skip:
            continue
        lc[training_leaf(data, pool, root, r), y[r]] += 1.0
    return _sum_errors(data, pool, root)


@njit(cache=True)
def leaves_below(pool: Pool, root: int) -> list[int]:
    """The leaves of the pruned subtree at ``root``."""
    pi, pkids = pool.ints, pool.kids
    out = [root]
    out.pop()
    stack = [root]
    while stack:
        node = stack.pop()
        if pi[node, P_ATTR] < 0:
            out.append(node)
            continue
        for k in range(pi[node, P_NK]):
            stack.append(pkids[pi[node, P_KID0] + k])
    return out


@njit(cache=True)
def _seed_leaves(pool: Pool, root: int) -> float:
    """Write into ``pool.lc`` each leaf's own class counts (those of the rows the pruned
    subtree at ``root`` was made from, routed through it: every leaf, collapsed
    node and raised branch counts exactly the rows that reach it); returns how many
    of those rows the leaves misclassify."""
    pf, lc = pool.floats, pool.lc
    wrong = 0.0
    for leaf in leaves_below(pool, root):
        total = 0.0
        top = 0.0
        for k in range(lc.shape[1]):
            c = pf[leaf, P_COUNTS + k]
            lc[leaf, k] = c
            total += c
            if c > top:
                top = c
        wrong += total - top
    return wrong


@njit(cache=True)
def raise_decision(
    data: Data,
    pool: Pool,
    sons: np.ndarray,
    counts: np.ndarray,
    b: int,
    rows: np.ndarray,
    skip: int,
    lo: int,
    hi: int,
) -> int:
    """``decision`` with branch b's errors when re-fed with ``rows`` minus ``skip``,
    of which ``rows[lo:hi]`` are branch b's own (those ``sons[b]`` was made from).

    Branch b's own rows need no routing: its leaves hold their counts already. The
    other rows are routed only until the answer is known: a leaf's pessimistic
    errors are at least its misclassified rows, and that count only grows as rows
    arrive; once it rules raising out where the node is not to become a leaf anyway
    (the test is kept then), the rest cannot change the answer. The same answer as
    routing every row."""
    y, pf, lc = data.y, pool.floats, pool.lc
    err_leaf = leaf_errors(counts, data.cf, data.z)
    err_tree = 0.0
    for k in range(sons.shape[0]):
        err_tree = err_tree + pf[sons[k], P_EST]
    leaf_first = err_leaf - (err_tree + 0.1) < 1e-6
    root = sons[b]
    wrong = _seed_leaves(pool, root)
    m = rows.shape[0]
    for step in range(-1, m - (hi - lo)):  # step -1: the seeded count alone
        if step >= 0:
            t = step if step < lo else step + (hi - lo)
            r = rows[t]
            if r == skip:
                continue
            node = training_leaf(data, pool, root, r)
            c = y[r]
            top = 0.0
            for k in range(lc.shape[1]):
                if lc[node, k] > top:
                    top = lc[node, k]
            lc[node, c] += 1.0
            if lc[node, c] > top:
                continue
            wrong += 1.0
        if not leaf_first and wrong - (err_tree + 0.1) >= 1e-6:
            for leaf in leaves_below(pool, root):
                lc[leaf, :] = 0.0
            return 2
    return decision(data, pool, sons, counts, _sum_errors(data, pool, root))


@njit(cache=True)
def decide(
    data: Data,
    pool: Pool,
    sons: np.ndarray,
    rows: np.ndarray,
    skip: int,
    counts: np.ndarray,
    sizes: np.ndarray,
) -> tuple[int, int]:
    """C45PruneableClassifierTree.prune at one node whose sons are pruned: (0, -) make a
    leaf, (1, b) raise branch b (re-fed with the node's rows), (2, -) keep the test.
    ``rows`` are the node's rows by branch, in branch order, ``sizes`` their counts
    (``raise_decision`` takes branch b's from its leaves); ``skip`` -1 here."""
    b = largest_branch(sizes)
    if not data.raising:
        return decision(data, pool, sons, counts, NO_RAISING), b
    lo = 0
    for k in range(b):
        lo += sizes[k]
    return raise_decision(data, pool, sons, counts, b, rows, skip, lo, lo + sizes[b]), b


NO_RAISING = 1.7976931348623157e308
"""The raised branch's error when J48 does not raise: never chosen."""


@njit(cache=True)
def decision(
    data: Data, pool: Pool, sons: np.ndarray, counts: np.ndarray, branch_err: float
) -> int:
    """``decide``'s answer from the raised branch's errors ``branch_err``: 0 leaf,
    1 raise, 2 keep the test."""
    pf = pool.floats
    err_leaf = leaf_errors(counts, data.cf, data.z)
    err_tree = 0.0
    for k in range(sons.shape[0]):
        err_tree = err_tree + pf[sons[k], P_EST]
    if err_leaf - (err_tree + 0.1) < 1e-6 and err_leaf - (branch_err + 0.1) < 1e-6:
        return 0
    if branch_err - (err_tree + 0.1) < 1e-6:
        return 1
    return 2


@njit(cache=True)
def _counts_of(y: np.ndarray, rows: np.ndarray, n_classes: int) -> np.ndarray:
    counts = np.zeros(n_classes)
    for t in range(rows.shape[0]):
        counts[y[rows[t]]] += 1.0
    return counts


@njit(cache=True)
def reprune(data: Data, pool: Pool, shape: int, rows: np.ndarray) -> int:
    """Subtree raising: give ``shape``'s tests all of ``rows`` and prune it again.

    ``rows`` is scratch: it is reordered in place by branch. -1: the pool is full.
    Each frame of the explicit stack is a shape node on a segment of ``rows``; on the
    way up it decides, and raising one of its sons restarts the frame on that son.
    """
    mat, nominal, y, n_classes = data.mat, data.nominal, data.y, data.n_classes
    pi, pf, pkids = pool.ints, pool.floats, pool.kids
    f_shape = [shape]
    f_s = [0]
    f_e = [rows.shape[0]]
    f_up = [False]
    f_slot = [0]
    f_base = [0]
    res = [-1]
    size = [0]
    while len(f_shape) > 0:
        top = len(f_shape) - 1
        sh = f_shape[top]
        s = f_s[top]
        e = f_e[top]
        seg = rows[s:e]
        a = pi[sh, P_ATTR]
        nk = pi[sh, P_NK]
        if not f_up[top]:
            if a < 0:
                leaf = new_leaf(data, pool, _counts_of(y, seg, n_classes))
                if leaf < 0:
                    return -1
                res[f_slot[top]] = leaf
                f_shape.pop()
                f_s.pop()
                f_e.pop()
                f_up.pop()
                f_slot.pop()
                f_base.pop()
                continue
            thr = pf[sh, P_THR]
            m = e - s
            sizes = np.zeros(nk, np.int64)
            br = np.empty(m, np.int64)
            for t in range(m):
                k = branch_of(mat, nominal, a, thr, seg[t])
                br[t] = k
                sizes[k] += 1
            pos = np.zeros(nk, np.int64)
            for k in range(1, nk):
                pos[k] = pos[k - 1] + sizes[k - 1]
            tmp = np.empty(m, np.int64)
            for t in range(m):
                tmp[pos[br[t]]] = seg[t]
                pos[br[t]] += 1
            seg[:] = tmp
            base = len(res)
            f_up[top] = True
            f_base[top] = base
            at = s
            kid0 = pi[sh, P_KID0]
            for k in range(nk):
                res.append(-1)
                size.append(sizes[k])
                f_shape.append(pkids[kid0 + k])
                f_s.append(at)
                f_e.append(at + sizes[k])
                f_up.append(False)
                f_slot.append(base + k)
                f_base.append(0)
                at += sizes[k]
            continue
        base = f_base[top]
        sons = np.empty(nk, np.int64)
        sizes = np.empty(nk, np.int64)
        for k in range(nk):
            sons[k] = res[base + k]
            sizes[k] = size[base + k]
        counts = _counts_of(y, seg, n_classes)
        what, b = decide(data, pool, sons, seg, -1, counts, sizes)
        if what == 1:  # raise son b: prune it again on all of this frame's rows
            f_shape[top] = sons[b]
            f_up[top] = False
            continue
        if what == 0:
            out = new_leaf(data, pool, counts)
        else:
            out = new_test(pool, counts, Test(a, pf[sh, P_MID], pf[sh, P_THR]), sons)
        if out < 0:
            return -1
        res[f_slot[top]] = out
        f_shape.pop()
        f_s.pop()
        f_e.pop()
        f_up.pop()
        f_slot.pop()
        f_base.pop()
    return res[0]


@njit(cache=True)
def finish_prune(
    data: Data,
    pool: Pool,
    test: Test,
    sons: np.ndarray,
    rows: np.ndarray,
    skip: int,
    counts: np.ndarray,
    sizes: np.ndarray,
) -> int:
    """The pruned node for ``test`` whose sons are pruned (``decide``, then make it);
    ``rows`` minus ``skip`` are the node's rows (left as they are)."""
    what, b = decide(data, pool, sons, rows, skip, counts, sizes)
    return make_pruned(data, pool, test, sons, rows, skip, counts, what, b)


@njit(cache=True)
def make_pruned(
    data: Data,
    pool: Pool,
    test: Test,
    sons: np.ndarray,
    rows: np.ndarray,
    skip: int,
    counts: np.ndarray,
    what: int,
    b: int,
) -> int:
    """The node ``decide``'s answer ``(what, b)`` makes: a leaf, branch b raised (re-fed
    with ``rows`` minus ``skip``, copied), or ``test`` with ``sons``."""
    if what == 0:
        return new_leaf(data, pool, counts)
    if what == 1:
        buf = np.empty(rows.shape[0] - (1 if skip >= 0 else 0), np.int64)
        j = 0
        for t in range(rows.shape[0]):
            if rows[t] != skip:
                buf[j] = rows[t]
                j += 1
        return reprune(data, pool, sons[b], buf)
    return new_test(pool, counts, test, sons)


@njit(cache=True)
def prune_node(data: Data, grown: Grown, pool: Pool, node: int) -> int:
    """The collapsed and pruned tree J48 makes from grown ``node`` whose children are
    pruned already (kept in ``grown.ints``); -1 when the pool is full."""
    gi, gf, gkids = grown.ints, grown.floats, grown.kids
    counts = gf[node, G_COUNTS : G_COUNTS + data.n_classes]
    if gi[node, G_ATTR] < 0 or gi[node, G_COLLAPSE]:
        out = new_leaf(data, pool, counts)
    else:
        nk = gi[node, G_NK]
        kid0 = gi[node, G_KID0]
        sons = np.empty(nk, np.int64)
        sizes = np.empty(nk, np.int64)
        for k in range(nk):
            kid = gkids[kid0 + k]
            sons[k] = gi[kid, G_PRUNED]
            sizes[k] = gi[kid, G_E] - gi[kid, G_S]
        rows = grown.order[0, gi[node, G_S] : gi[node, G_E]]
        test = Test(gi[node, G_ATTR], gf[node, G_MID], gf[node, G_THR])
        out = finish_prune(data, pool, test, sons, rows, -1, counts, sizes)
    gi[node, G_PRUNED] = out
    return out


@njit(cache=True)
def prune_grown(data: Data, grown: Grown, pool: Pool, root: int, every: bool) -> int:
    """Prune the grown tree at ``root`` (nodes ``root`` .. last grown) bottom-up; with
    ``every``, also subtrees J48 never prunes (below a collapsed node), which the
    leave-one-out reuses. The pruned root, or -1 when the pool is full."""
    gi, gkids = grown.ints, grown.kids
    last = grown.meta[M_GN]
    need = np.zeros(last - root, np.bool_)
    need[0] = True
    for node in range(root, last):
        if (
            (need[node - root] or every)
            and gi[node, G_ATTR] >= 0
            and (every or not gi[node, G_COLLAPSE])
        ):
            kid0 = gi[node, G_KID0]
            for k in range(gi[node, G_NK]):
                need[gkids[kid0 + k] - root] = True
    for node in range(last - 1, root - 1, -1):
        if (need[node - root] or every) and prune_node(data, grown, pool, node) < 0:
            return -1
    return gi[root, G_PRUNED]


# -- one fit -----------------------------------------------------------------------


@njit(cache=True)
def compact(pool: Pool, root: int) -> Pool:
    """The tree at ``root`` copied out of the pool in preorder (root 0), as a full pool
    of its own (``lc`` and ``meta`` unused)."""
    pi, pf, pkids = pool.ints, pool.floats, pool.kids
    stack = [root]
    seen = []
    while stack:
        node = stack.pop()
        seen.append(node)
        kid0 = pi[node, P_KID0]
        for k in range(pi[node, P_NK] - 1, -1, -1):
            stack.append(pkids[kid0 + k])
    m = len(seen)
    where = {}
    for j in range(m):
        where[seen[j]] = j
    ci = np.empty((m, P_INT), np.int64)
    cf = np.empty((m, pf.shape[1]))
    ckids = np.empty(max(m - 1, 1), np.int64)
    at = 0
    for j in range(m):
        node = seen[j]
        ci[j, P_ATTR] = pi[node, P_ATTR]
        ci[j, P_NK] = pi[node, P_NK]
        ci[j, P_KID0] = at
        cf[j] = pf[node]
        kid0 = pi[node, P_KID0]
        for k in range(pi[node, P_NK]):
            ckids[at] = where[pkids[kid0 + k]]
            at += 1
    meta = np.zeros(M_LEN, np.int64)
    meta[M_PN] = m
    meta[M_PK] = at
    return Pool(ci, cf, ckids, np.zeros((0, pool.lc.shape[1])), meta)


@njit(cache=True)
def fit_kernel(data: Data, capacity: int) -> tuple[Pool, bool]:
    """Grow, collapse and prune on all rows of ``data``: the compact pruned tree, and
    False if the pruned-node pool of ``capacity`` nodes ran full."""
    n = data.y.shape[0]
    meta = np.zeros(M_LEN, np.int64)
    grown = new_grown(data, data.order.copy(), 1 + n * data.maxk, meta)
    pool = new_pool(data, capacity, meta)
    root = grow(data, grown, 0, n)
    top = prune_grown(data, grown, pool, root, False)
    if top < 0:
        return pool, False
    return compact(pool, top), True


# -- applying a tree ---------------------------------------------------------------


@njit(cache=True)
def leaf_for(
    pool: Pool,
    nominal: np.ndarray,
    x: np.ndarray,
    root: int,
    values: Values,
    mat: np.ndarray,
    without: int,
) -> int:
    """The node whose distribution J48 gives the row with attribute values ``x``.

    A branch that no training row reached predicts its parent's distribution; a
    nominal code of -1 (a value unknown to the fit) stops at the node testing it.
    With ``without`` >= 0, numeric thresholds are those of the training set ``mat``
    (with its ``values``) minus that row (leave-one-out), recomputed from the nodes'
    midpoints.
    """
    pi, pf, pkids = pool.ints, pool.floats, pool.kids
    node = root
    while pi[node, P_ATTR] >= 0:
        a = pi[node, P_ATTR]
        v = x[a]
        if nominal[a]:
            k = int(v)
            if k < 0:
                break
        else:
            thr = pf[node, P_THR]
            if without >= 0:
                thr = threshold(values, mat, a, pf[node, P_MID], without)
            k = 0 if v - thr < 1e-6 else 1
        son = pkids[pi[node, P_KID0] + k]
        total = pf[son, P_TOTAL]
        if pi[son, P_ATTR] < 0 and total - 0.0 < 1e-6 and 0.0 - total < 1e-6:
            break
        node = son
    return node


@njit(cache=True)
def write_distribution(pf: np.ndarray, node: int, out: np.ndarray) -> None:
    """The class frequencies of ``node`` into ``out`` (zeros for an empty node)."""
    total = pf[node, P_TOTAL]
    if total - 0.0 < 1e-6 and 0.0 - total < 1e-6:
        out[:] = 0.0
        return
    for k in range(out.shape[0]):
        out[k] = pf[node, P_COUNTS + k] / total


@njit(cache=True)
def predict_kernel(tree: Pool, nominal: np.ndarray, mat: np.ndarray) -> np.ndarray:
    """Class distributions for the rows whose attributes are the columns of ``mat``."""
    n = mat.shape[1]
    n_classes = tree.floats.shape[1] - P_COUNTS
    out = np.zeros((n, n_classes))
    x = np.empty(mat.shape[0])
    none = Values(np.zeros(0), np.zeros(0, np.int64), np.zeros(1, np.int64))
    for r in range(n):
        for a in range(mat.shape[0]):
            x[a] = mat[a, r]
        node = leaf_for(tree, nominal, x, 0, none, mat, -1)
        write_distribution(tree.floats, node, out[r])
    return out


class Tree:
    """A fitted (compact, preorder) pruned tree: ``attr``/``kids`` per node, thresholds,
    midpoints and class counts; what applying and printing it needs."""

    def __init__(self, nodes: Pool, nominal: np.ndarray, n_classes: int) -> None:
        self.nodes = nodes
        self.pi = nodes.ints
        self.pf = nodes.floats
        self.pkids = nodes.kids
        self.nominal = nominal
        self.n_classes = n_classes
        self.size = int(self.pi.shape[0])
        self.n_leaves = int((self.pi[:, P_ATTR] < 0).sum())

    def attr(self, node: int) -> int:
        return int(self.pi[node, P_ATTR])

    def is_leaf(self, node: int) -> bool:
        return self.pi[node, P_ATTR] < 0

    def kids(self, node: int) -> list[int]:
        kid0 = int(self.pi[node, P_KID0])
        return self.pkids[kid0 : kid0 + int(self.pi[node, P_NK])].tolist()

    def thr(self, node: int) -> float:
        return float(self.pf[node, P_THR])

    def counts(self, node: int) -> list[float]:
        return self.pf[node, P_COUNTS:].tolist()

    def predict(self, mat: np.ndarray) -> np.ndarray:
        """Class distributions of the rows whose attributes are the columns of ``mat``."""
        return predict_kernel(self.nodes, self.nominal, np.ascontiguousarray(mat, dtype=np.float64))


def fit_tree(prob: Problem) -> Tree:
    """The tree J48 builds on all rows of ``prob``."""
    data = prob.pack()
    capacity = 4 * (1 + prob.n_rows * data.maxk)
    while True:
        nodes, ok = fit_kernel(data, capacity)
        if ok:
            return Tree(nodes, prob.nominal, prob.n_classes)
        capacity *= 2
