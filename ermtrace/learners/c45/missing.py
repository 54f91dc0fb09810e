"""C4.5 with missing values, as Weka's J48 handles them: fractional instances.

Used for a training set with a missing value (NaN in the attribute matrix; the
complete-data kernels of ``tree.py`` fit every other set) and for applying any tree
to rows with missing values. Reimplemented from the behaviour of J48's
``C45ModelSelection``, ``C45Split``, ``InfoGainSplitCrit``, ``GainRatioSplitCrit``,
``Distribution``, ``ClassifierTree`` and ``C45PruneableClassifierTree``:

- Every row carries a weight (1 at the root). A split's distribution holds the rows
  whose value is known; its information gain is scaled by their share of the node's
  weight and its split information counts the unknown weight as one more branch.
- The chosen split then adds each row with a missing value to every branch with its
  weight times the branch's share of the known weight, and the row goes down every
  branch whose share is positive with that fraction of its weight; leaf counts
  ``(weight/errors)`` become fractional.
- Collapsing, the pessimistic error estimates, pruning and subtree raising read
  these weights (raising re-spreads the rows of the raised node over the subtree).
- A row to classify whose split value is missing gets the sum over the non-empty
  branches of the branch's share times the branch's distribution.

Python with numpy (one candidate cut per vectorised step); leave-one-out is an exact
refit per held-out row (:func:`loo_proba`), as the compiled leave-one-out of
``loo.py`` works on integer counts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from ermtrace.learners.c45.split import counts_in_rule
from ermtrace.learners.c45.stats import add_errs
from ermtrace.learners.c45.tree import Problem, Tree

TOL = 1e-6  # weka.core.Utils.SMALL
_LOG2 = math.log(2.0)


def _gr(a: float, b: float) -> bool:
    return a - b > TOL


def _eq(a: float, b: float) -> bool:
    return a == b or (a - b < TOL and b - a < TOL)


def _gr_or_eq(a: float, b: float) -> bool:
    return b - a < TOL or a >= b


def _sm_or_eq(a: float, b: float) -> bool:
    return a - b < TOL or a <= b


def _lnf(x: np.ndarray | float) -> np.ndarray:
    """``EntropyBasedSplitCrit.lnFunc``: x ln x, 0 below 1e-6."""
    arr = np.asarray(x, dtype=np.float64)
    safe = np.where(arr < 1e-6, 1.0, arr)
    return np.where(arr < 1e-6, 0.0, safe * np.log(safe))


def _max_class(counts: np.ndarray) -> int:
    """``Distribution.maxClass``: the first class ahead by more than 1e-6."""
    best, index = 0.0, 0
    for k, c in enumerate(counts.tolist()):
        if c - best > TOL:
            best, index = c, k
    return index


def _max_bag(per_bag: np.ndarray) -> int:
    """``Distribution.maxBag``: the last bag within 1e-6 of the largest."""
    best, index = 0.0, -1
    for i, b in enumerate(per_bag.tolist()):
        if _gr_or_eq(b, best):
            best, index = b, i
    return index


def _incorrect(counts: np.ndarray) -> float:
    return float(counts.sum() - counts[_max_class(counts)])


@dataclass(frozen=True)
class Settings:
    """J48's options and the whole training set's facts its choices read."""

    mat: np.ndarray  # (attributes, rows): values, nominal codes as floats, NaN missing
    nominal: np.ndarray  # (attributes,) bool
    n_values: np.ndarray  # (attributes,) declared nominal values
    y: np.ndarray  # class codes
    n_classes: int
    min_obj: int
    cf: float
    raising: bool
    collapse: bool
    in_average: np.ndarray = field(init=False)
    known_sorted: tuple[np.ndarray, ...] = field(init=False)

    def __post_init__(self) -> None:
        n_all = self.mat.shape[1]
        rule = counts_in_rule(self.nominal.tolist(), self.n_values.tolist(), n_all)
        object.__setattr__(self, "in_average", np.asarray(rule, dtype=np.bool_))
        sorted_known = tuple(
            np.zeros(0) if self.nominal[a] else np.unique(row[~np.isnan(row)])
            for a, row in enumerate(self.mat)
        )
        object.__setattr__(self, "known_sorted", sorted_known)


@dataclass
class Node:
    """One node: a leaf's distribution (one bag) or a split's (one bag per branch)."""

    dist: np.ndarray  # (bags, classes) class weights
    rows: np.ndarray  # the training rows that reached it (m_train)
    weights: np.ndarray  # their weights
    attr: int = -1  # -1: a leaf
    thr: float = 0.0
    sons: list[Node] = field(default_factory=list)
    empty: bool = False

    @property
    def is_leaf(self) -> bool:
        return self.attr < 0

    def make_leaf(self) -> None:
        """``NoSplit(localModel().distribution())``: the node's classes in one bag."""
        self.dist = self.dist.sum(axis=0, keepdims=True)
        self.attr = -1
        self.sons = []


# -- a split (C45Split) --------------------------------------------------------------


def _class_weights(s: Settings, rows: np.ndarray, w: np.ndarray) -> np.ndarray:
    return np.bincount(s.y[rows], weights=w, minlength=s.n_classes).astype(np.float64)


def _old_ent(per_class: np.ndarray, total: float) -> float:
    return float((_lnf(total) - _lnf(per_class).sum()) / _LOG2)


def _new_ent(dist: np.ndarray) -> float:
    return float(-((_lnf(dist).sum(axis=1) - _lnf(dist.sum(axis=1))).sum()) / _LOG2)


def _info_gain(known: float, old: float, new: float, total_all: float) -> float:
    """``InfoGainSplitCrit.splitCritValue(bags, totalNoInst, oldEnt)``."""
    unknown_rate = (total_all - known) / total_all
    numerator = (1 - unknown_rate) * (old - new)
    if _eq(numerator, 0.0):
        return 0.0
    return numerator / known


def _gain_ratio(per_bag: np.ndarray, known: float, total_all: float, gain: float) -> float:
    """``GainRatioSplitCrit.splitCritValue``: the unknown weight is one more branch."""
    split_ent = 0.0
    if _gr(known, 0.0):
        split_ent = float(-_lnf(per_bag).sum() - _lnf(total_all - known) + _lnf(total_all))
    split_ent /= _LOG2
    if _eq(split_ent, 0.0):
        return 0.0
    return gain / (split_ent / total_all)


@dataclass
class Split:
    attr: int
    gain: float
    ratio: float
    dist: np.ndarray  # known rows only, (bags, classes)
    mid: float = 0.0


def _nominal_split(
    s: Settings, a: int, rows: np.ndarray, w: np.ndarray, total_all: float
) -> Split | None:
    x = s.mat[a, rows]
    known = ~np.isnan(x)
    nv = int(s.n_values[a])
    dist = np.zeros((nv, s.n_classes))
    np.add.at(dist, (x[known].astype(np.int64), s.y[rows[known]]), w[known])
    per_bag = dist.sum(axis=1)
    if sum(_gr_or_eq(float(b), float(s.min_obj)) for b in per_bag) <= 1:
        return None
    k_total = float(dist.sum())
    gain = _info_gain(k_total, _old_ent(dist.sum(axis=0), k_total), _new_ent(dist), total_all)
    return Split(a, gain, _gain_ratio(per_bag, k_total, total_all, gain), dist)


def _numeric_split(
    s: Settings, a: int, rows: np.ndarray, w: np.ndarray, total_all: float
) -> Split | None:
    x = s.mat[a, rows]
    known = np.flatnonzero(~np.isnan(x))
    order = known[np.argsort(x[known], kind="mergesort")]
    xs, ys, ws = x[order], s.y[rows[order]], w[order]
    first_miss = len(order)
    k = s.n_classes
    onehot = np.zeros((first_miss, k))
    onehot[np.arange(first_miss), ys] = ws
    all_known = onehot.sum(axis=0)
    k_total = float(all_known.sum())
    min_split = 0.1 * k_total / k
    if _sm_or_eq(min_split, s.min_obj):
        min_split = float(s.min_obj)
    elif _gr(min_split, 25.0):
        min_split = 25.0
    if first_miss < 2 * min_split - TOL:  # Utils.sm(firstMiss, 2 * minSplit)
        return None
    default_ent = _old_ent(all_known, k_total)
    # cut after position i (rows 0..i left) where xs[i] + 1e-5 < xs[i + 1]
    cuts = np.flatnonzero(xs[:-1] + 1e-5 < xs[1:])
    if not len(cuts):
        return None
    left = np.cumsum(onehot, axis=0)[cuts]
    right = all_known - left
    left_w, right_w = left.sum(axis=1), right.sum(axis=1)
    usable = np.array(
        [
            _gr_or_eq(float(a_), min_split) and _gr_or_eq(float(b_), min_split)
            for a_, b_ in zip(left_w, right_w, strict=True)
        ],
        dtype=bool,
    )
    n_index = int(usable.sum())
    if n_index == 0:
        return None
    new_ent = (
        -(_lnf(left).sum(axis=1) - _lnf(left_w) + _lnf(right).sum(axis=1) - _lnf(right_w)) / _LOG2
    )
    best_gain, best = 0.0, -1
    for c in np.flatnonzero(usable).tolist():
        g = _info_gain(k_total, default_ent, float(new_ent[c]), total_all)
        if _gr(g, best_gain):
            best_gain, best = g, c
    if best < 0:
        return None
    gain = best_gain - math.log2(n_index) / total_all  # Release 8's MDL correction
    if _sm_or_eq(gain, 0.0):
        return None
    i = int(cuts[best])
    mid = (xs[i + 1] + xs[i]) / 2
    if mid == xs[i + 1]:
        mid = xs[i]
    dist = np.vstack([left[best], right[best]])
    return Split(a, gain, _gain_ratio(dist.sum(axis=1), k_total, total_all, gain), dist, mid)


def _with_unknown(
    s: Settings, dist: np.ndarray, a: int, rows: np.ndarray, w: np.ndarray
) -> np.ndarray:
    """``Distribution.addInstWithUnknown``: each row missing ``a`` added to every bag
    with its weight times the bag's share of the known weight."""
    out = dist.copy()
    total = float(dist.sum())
    nb = dist.shape[0]
    probs = np.full(nb, 1.0 / nb) if _eq(total, 0.0) else dist.sum(axis=1) / total
    gone = np.isnan(s.mat[a, rows])
    if gone.any():
        extra = np.zeros(s.n_classes)
        np.add.at(extra, s.y[rows[gone]], w[gone])
        out += probs[:, None] * extra[None, :]
    return out


def _threshold(s: Settings, a: int, mid: float) -> float:
    """``C45Split.setSplitPoint``: the largest training value (of all rows) <= mid."""
    values = s.known_sorted[a]
    return float(values[np.searchsorted(values, mid, side="right") - 1])


def _select(s: Settings, rows: np.ndarray, w: np.ndarray) -> tuple[int, float, np.ndarray] | None:
    """``C45ModelSelection.selectModel``: (attribute, threshold, distribution) or None."""
    per_class = _class_weights(s, rows, w)
    total = float(per_class.sum())
    if total < 2 * s.min_obj - TOL or _eq(total, float(per_class[_max_class(per_class)])):
        return None
    splits: list[Split | None] = []
    average, valid = 0.0, 0
    for a in range(s.mat.shape[0]):
        make = _nominal_split if s.nominal[a] else _numeric_split
        sp = make(s, a, rows, w, total)
        splits.append(sp)
        if sp is not None and s.in_average[a]:
            average += sp.gain
            valid += 1
    if valid == 0:
        return None
    average /= valid
    best: Split | None = None
    best_ratio = 0.0
    for sp in splits:
        if sp is not None and sp.gain >= average - 1e-3 and _gr(sp.ratio, best_ratio):
            best, best_ratio = sp, sp.ratio
    if best is None or _eq(best_ratio, 0.0):
        return None
    dist = _with_unknown(s, best.dist, best.attr, rows, w)
    thr = 0.0 if s.nominal[best.attr] else _threshold(s, best.attr, best.mid)
    return best.attr, thr, dist


def _branch(s: Settings, a: int, thr: float, rows: np.ndarray) -> np.ndarray:
    """Each row's branch at a test on ``a`` (-1: missing)."""
    x = s.mat[a, rows]
    out = np.full(len(rows), -1, dtype=np.int64)
    known = ~np.isnan(x)
    if s.nominal[a]:
        out[known] = x[known].astype(np.int64)
    else:
        out[known] = np.where(x[known] <= thr, 0, 1)
    return out


def _split_rows(
    s: Settings, a: int, thr: float, dist: np.ndarray, rows: np.ndarray, w: np.ndarray
) -> list[tuple[np.ndarray, np.ndarray]]:
    """``ClassifierSplitModel.split``: a missing value goes to every branch whose share
    of ``dist`` is positive, with that share of its weight."""
    branch = _branch(s, a, thr, rows)
    per_bag = dist.sum(axis=1)
    shares = per_bag / float(dist.sum())
    gone = branch < 0
    out = []
    for j in range(dist.shape[0]):
        here = branch == j
        if _gr(float(shares[j]), 0.0) and gone.any():
            here = here | gone
            weights = np.where(gone, w * shares[j], w)[here]
        else:
            weights = w[here]
        out.append((rows[here], weights))
    return out


def _reset(s: Settings, node: Node, rows: np.ndarray, w: np.ndarray) -> np.ndarray:
    """``resetDistribution``: the node's test applied to other rows."""
    if node.is_leaf:
        return _class_weights(s, rows, w)[None, :]
    branch = _branch(s, node.attr, node.thr, rows)
    nb = len(node.sons)
    dist = np.zeros((nb, s.n_classes))
    known = branch >= 0
    np.add.at(dist, (branch[known], s.y[rows[known]]), w[known])
    return _with_unknown(s, dist, node.attr, rows, w)


# -- growing, collapsing, pruning (C45PruneableClassifierTree) ------------------------


def _grow(s: Settings, rows: np.ndarray, w: np.ndarray) -> Node:
    chosen = _select(s, rows, w)
    if chosen is None:
        dist = _class_weights(s, rows, w)[None, :]
        return Node(dist, rows, w, empty=_eq(float(w.sum()), 0.0))
    a, thr, dist = chosen
    node = Node(dist, rows, w, attr=a, thr=thr)
    node.sons = [_grow(s, r, ww) for r, ww in _split_rows(s, a, thr, dist, rows, w)]
    return node


def _training_errors(node: Node) -> float:
    if node.is_leaf:
        return _incorrect(node.dist[0])
    return sum((_training_errors(son) for son in node.sons), 0.0)


def _collapse(node: Node) -> None:
    if node.is_leaf:
        return
    if _training_errors(node) >= _incorrect(node.dist.sum(axis=0)) - 1e-3:
        node.make_leaf()
        return
    for son in node.sons:
        _collapse(son)


def _estimate(s: Settings, counts: np.ndarray) -> float:
    total = float(counts.sum())
    if _eq(total, 0.0):
        return 0.0
    wrong = _incorrect(counts)
    return wrong + add_errs(total, wrong, s.cf)


def _estimated(s: Settings, node: Node) -> float:
    if node.is_leaf:
        return _estimate(s, node.dist[0])
    return sum((_estimated(s, son) for son in node.sons), 0.0)


def _branch_estimate(s: Settings, node: Node, rows: np.ndarray, w: np.ndarray) -> float:
    """``getEstimatedErrorsForBranch``: the subtree's estimate on other rows."""
    if node.is_leaf:
        return _estimate(s, _class_weights(s, rows, w))
    dist = _reset(s, node, rows, w)
    parts = _split_rows(s, node.attr, node.thr, dist, rows, w)
    return sum(
        (_branch_estimate(s, son, r, ww) for son, (r, ww) in zip(node.sons, parts, strict=True)),
        0.0,
    )


def _redistribute(s: Settings, node: Node, rows: np.ndarray, w: np.ndarray) -> None:
    """``newDistribution``: the subtree's distributions rebuilt from other rows."""
    node.dist = _reset(s, node, rows, w)
    node.rows, node.weights = rows, w
    if node.is_leaf:
        if not _eq(float(w.sum()), 0.0):
            node.empty = False
        return
    parts = _split_rows(s, node.attr, node.thr, node.dist, rows, w)
    for son, (r, ww) in zip(node.sons, parts, strict=True):
        _redistribute(s, son, r, ww)


def _prune(s: Settings, node: Node) -> None:
    if node.is_leaf:
        return
    for son in node.sons:
        _prune(s, son)
    largest = _max_bag(node.dist.sum(axis=1))
    if s.raising:
        err_largest = _branch_estimate(s, node.sons[largest], node.rows, node.weights)
    else:
        err_largest = float(np.finfo(np.float64).max)
    err_leaf = _estimate(s, node.dist.sum(axis=0))
    err_tree = _estimated(s, node)
    if _sm_or_eq(err_leaf, err_tree + 0.1) and _sm_or_eq(err_leaf, err_largest + 0.1):
        node.make_leaf()
        return
    if _sm_or_eq(err_largest, err_tree + 0.1):
        raised = node.sons[largest]
        node.attr, node.thr, node.sons = raised.attr, raised.thr, raised.sons
        _redistribute(s, node, node.rows, node.weights)
        _prune(s, node)


# -- the fitted tree ----------------------------------------------------------------


class WeightedTree:
    """A pruned tree fitted with fractional instances: the accessors rendering and
    prediction use (as :class:`ermtrace.learners.c45.tree.Tree`), nodes in preorder."""

    def __init__(self, root: Node, nominal: np.ndarray, n_classes: int) -> None:
        self.nodes: list[Node] = []
        self._kids: list[list[int]] = []
        self._label: list[np.ndarray] = []
        self.nominal = nominal
        self.n_classes = n_classes
        self._add(root, root.dist.sum(axis=0))
        self.size = len(self.nodes)
        self.n_leaves = sum(1 for n in self.nodes if n.is_leaf)

    def _add(self, node: Node, label: np.ndarray) -> int:
        at = len(self.nodes)
        self.nodes.append(node)
        self._kids.append([])
        # a leaf's printed counts are its parent's bag (J48's dumpLabel); a test's, its own
        self._label.append(label if node.is_leaf else node.dist.sum(axis=0))
        self._kids[at] = [self._add(son, node.dist[k]) for k, son in enumerate(node.sons)]
        return at

    def attr(self, node: int) -> int:
        return self.nodes[node].attr

    def is_leaf(self, node: int) -> bool:
        return self.nodes[node].is_leaf

    def kids(self, node: int) -> list[int]:
        return self._kids[node]

    def thr(self, node: int) -> float:
        return self.nodes[node].thr

    def counts(self, node: int) -> list[float]:
        return self._label[node].tolist()

    # what apply() reads
    def is_empty(self, node: int) -> bool:
        return self.nodes[node].empty

    def shares(self, node: int) -> np.ndarray:
        dist = self.nodes[node].dist
        return dist.sum(axis=1) / float(dist.sum())

    def leaf_proba(self, node: int) -> np.ndarray:
        return _proba(self.nodes[node].dist.sum(axis=0))

    def branch_proba(self, node: int, k: int) -> np.ndarray:
        """``C45Split.classProb`` for branch k: its bag, or the node's classes when empty."""
        dist = self.nodes[node].dist
        if _gr(float(dist[k].sum()), 0.0):
            return dist[k] / float(dist[k].sum())
        return _proba(dist.sum(axis=0))

    def node_proba(self, node: int) -> np.ndarray:
        return _proba(self.nodes[node].dist.sum(axis=0))

    def predict(self, mat: np.ndarray) -> np.ndarray:
        return apply(self, mat)


def _proba(counts: np.ndarray) -> np.ndarray:
    total = float(counts.sum())
    return np.zeros_like(counts) if _eq(total, 0.0) else counts / total


class Applicable(Protocol):
    """What :func:`apply` reads from a tree."""

    nominal: np.ndarray
    n_classes: int

    def attr(self, node: int) -> int: ...
    def is_leaf(self, node: int) -> bool: ...
    def kids(self, node: int) -> list[int]: ...
    def thr(self, node: int) -> float: ...
    def is_empty(self, node: int) -> bool: ...
    def shares(self, node: int) -> np.ndarray: ...
    def leaf_proba(self, node: int) -> np.ndarray: ...
    def branch_proba(self, node: int, k: int) -> np.ndarray: ...
    def node_proba(self, node: int) -> np.ndarray: ...


def apply(tree: Applicable, mat: np.ndarray) -> np.ndarray:
    """``ClassifierTree.getProbs`` for every row (column of ``mat``): a missing split
    value mixes the non-empty branches by their shares; a known value follows its
    branch (an empty one gives the node's distribution for that branch); a nominal
    code -1 (a value outside the fitted list) stops at the node."""
    out = np.zeros((mat.shape[1], tree.n_classes))

    def walk(node: int, x: np.ndarray, weight: float, into: np.ndarray) -> None:
        if tree.is_leaf(node):
            into += weight * tree.leaf_proba(node)
            return
        a = tree.attr(node)
        v = x[a]
        kids = tree.kids(node)
        if math.isnan(v):
            shares = tree.shares(node)
            for k, son in enumerate(kids):
                if not tree.is_empty(son):
                    walk(son, x, weight * float(shares[k]), into)
            return
        if tree.nominal[a]:
            k = int(v)
            if k < 0:
                into += weight * tree.node_proba(node)
                return
        else:
            k = 0 if v <= tree.thr(node) else 1
        if tree.is_empty(kids[k]):
            into += weight * tree.branch_proba(node, k)
        else:
            walk(kids[k], x, weight, into)

    for r in range(mat.shape[1]):
        walk(0, mat[:, r], 1.0, out[r])
    return out


def fit(s: Settings) -> WeightedTree:
    """J48 on every row of ``s`` (weights 1): grow, collapse, prune."""
    n = s.mat.shape[1]
    root = _grow(s, np.arange(n), np.ones(n))
    if s.collapse:
        _collapse(root)
    _prune(s, root)
    return WeightedTree(root, s.nominal, s.n_classes)


def loo_proba(s: Settings, fixed_classes: bool) -> np.ndarray:
    """Exact leave-one-out by refitting without each row (columns on ``s.n_classes``).

    ``fixed_classes``: the reduced set keeps every class (declared classes); else a
    class the reduced set lacks is dropped from its fit, as a fit on it would."""
    n = s.mat.shape[1]
    out = np.zeros((n, s.n_classes))
    for i in range(n):
        keep = np.delete(np.arange(n), i)
        y = s.y[keep]
        present = np.arange(s.n_classes) if fixed_classes else np.unique(y)
        codes = np.searchsorted(present, y)
        sub = Settings(
            np.ascontiguousarray(s.mat[:, keep]),
            s.nominal,
            s.n_values,
            codes,
            len(present),
            s.min_obj,
            s.cf,
            s.raising,
            s.collapse,
        )
        out[i, present] = fit(sub).predict(s.mat[:, i : i + 1])[0]
    return out


class PoolView:
    """:func:`apply`'s view of a tree fitted on complete rows (``tree.Tree``): a branch's
    share is its son's count over the node's, an empty son is a leaf without rows."""

    def __init__(self, tree: Tree) -> None:
        self.tree = tree
        self.nominal = tree.nominal
        self.n_classes = tree.n_classes

    def attr(self, node: int) -> int:
        return self.tree.attr(node)

    def is_leaf(self, node: int) -> bool:
        return bool(self.tree.is_leaf(node))

    def kids(self, node: int) -> list[int]:
        return self.tree.kids(node)

    def thr(self, node: int) -> float:
        return self.tree.thr(node)

    def _counts(self, node: int) -> np.ndarray:
        return np.asarray(self.tree.counts(node), dtype=np.float64)

    def is_empty(self, node: int) -> bool:
        return self.is_leaf(node) and _eq(float(self._counts(node).sum()), 0.0)

    def shares(self, node: int) -> np.ndarray:
        sizes = np.array([self._counts(k).sum() for k in self.kids(node)])
        return sizes / float(sizes.sum())

    def leaf_proba(self, node: int) -> np.ndarray:
        return _proba(self._counts(node))

    def branch_proba(self, node: int, k: int) -> np.ndarray:
        return _proba(self._counts(node))

    def node_proba(self, node: int) -> np.ndarray:
        return _proba(self._counts(node))


def predict(tree: Tree | WeightedTree, mat: np.ndarray) -> np.ndarray:
    """Class distributions of the columns of ``mat`` (NaN: missing) for either kind of tree;
    complete rows of a complete-data tree keep the compiled path."""
    if isinstance(tree, WeightedTree):
        return tree.predict(mat)
    gone = np.isnan(mat).any(axis=0)
    if not gone.any():
        return tree.predict(mat)
    out = np.empty((mat.shape[1], tree.n_classes))
    if (~gone).any():
        out[~gone] = tree.predict(mat[:, ~gone])
    out[gone] = apply(PoolView(tree), mat[:, gone])
    return out


def settings_of(prob: Problem) -> Settings:
    """The settings of a :class:`~ermtrace.learners.c45.tree.Problem`."""
    return Settings(
        prob.mat,
        prob.nominal,
        prob.n_values,
        prob.y,
        int(prob.n_classes),
        int(prob.min_obj),
        float(prob.cf),
        bool(prob.raising),
        bool(prob.do_collapse),
    )


def has_missing(prob: Problem) -> bool:
    return prob.missing
