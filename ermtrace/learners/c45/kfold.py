"""Generalized K-fold CV for C4.5 in one kernel call: every fold's tree and predictions.

The engine's K-fold GLOO (``ermtrace/engine/gloo.py``) predicts each row of a set with
the model fitted on the rows of the other folds. Fitting those K models one by one
costs, per fold, a Python round trip, the fold's arrays and a sort of every numeric
attribute; on wide sets that was as much as the growing itself. Here the set is
prepared once (``Problem``: distinct values, value codes, sorted orders) and each
fold's training rows take their sorted orders and distinct values from it
(``columns.fold_columns``: a filter, no sort), then grow, prune and predict in the
same kernel.

Each fold is exactly ``fit_encoded`` on its training rows: the classes present
there (J48's ``minSplit`` reads their number), the 0.3 rule on the fold's size,
thresholds among the fold's own values, rows in the same order; so the numbers are
the same as fitting the folds one by one (tests: ``tests/learners/test_c45_kfold.py``).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ermtrace.learners.c45.columns import fold_columns
from ermtrace.learners.c45.split import in_average_of
from ermtrace.learners.c45.tree import (
    M_LEN,
    Data,
    Problem,
    Values,
    grow,
    leaf_for,
    new_grown,
    new_pool,
    prune_grown,
    write_distribution,
)


@njit(cache=True)
def fold_data(data: Data, keep: np.ndarray) -> tuple[Data, np.ndarray]:
    """The training set of the rows with ``keep`` as a fit on them alone reads it
    (row numbers stay the whole set's), and its classes (codes of ``data``)."""
    y = data.y
    held = np.zeros(data.n_classes, np.int64)
    for r in range(y.shape[0]):
        if keep[r]:
            held[y[r]] += 1
    present = np.flatnonzero(held > 0)
    code = np.zeros(data.n_classes, np.int64)
    for j in range(present.shape[0]):
        code[present[j]] = j
    fy = np.zeros(y.shape[0], np.int64)
    for r in range(y.shape[0]):
        fy[r] = code[y[r]]
    order, uv, uc, uoff = fold_columns(
        data.order, data.codes, data.nominal, data.scan.uv, data.scan.uoff, keep
    )
    fold = Data(
        mat=data.mat,
        codes=data.codes,
        orow=data.orow,
        order=order,
        scan=data.scan,
        counted=data.counted,
        nominal=data.nominal,
        n_values=data.n_values,
        y=fy,
        in_average=in_average_of(data.nominal, data.n_values, order.shape[1]),
        values=Values(uv, uc, uoff),
        lnf=data.lnf,
        n_classes=present.shape[0],
        min_obj=data.min_obj,
        raising=data.raising,
        collapse=data.collapse,
        maxk=data.maxk,
        cf=data.cf,
        z=data.z,
    )
    return fold, present


@njit(cache=True)
def kfold_kernel(
    data: Data, folds: np.ndarray, n_folds: int, capacity: int, out: np.ndarray, start: int
) -> int:
    """Rows of fold k (for k from ``start``) predicted by the tree grown, collapsed and
    pruned on the other folds' rows, into ``out`` (columns on ``data``'s class codes).
    A fold whose training rows hold fewer than two classes is left at 0 (the engine
    applies its rules there). Returns the folds done: fewer than ``n_folds`` when the
    pool of ``capacity`` pruned nodes ran full (call again from there, bigger)."""
    mat, nominal = data.mat, data.nominal
    n = data.y.shape[0]
    x = np.empty(mat.shape[0])
    for k in range(start, n_folds):
        keep = folds != k
        if keep.all():
            continue
        fold, present = fold_data(data, keep)
        if present.shape[0] < 2:
            continue
        m = fold.order.shape[1]
        meta = np.zeros(M_LEN, np.int64)
        grown = new_grown(fold, fold.order, 1 + m * fold.maxk, meta)
        pool = new_pool(fold, capacity, meta)
        top = prune_grown(fold, grown, pool, grow(fold, grown, 0, m), False)
        if top < 0:
            return k
        dist = np.empty(present.shape[0])
        for r in range(n):
            if keep[r]:
                continue
            for a in range(mat.shape[0]):
                x[a] = mat[a, r]
            leaf = leaf_for(pool, nominal, x, top, fold.values, mat, -1)
            write_distribution(pool.floats, leaf, dist)
            for j in range(present.shape[0]):
                out[r, present[j]] = dist[j]
    return n_folds


def kfold_proba(prob: Problem, folds: np.ndarray) -> np.ndarray:
    """Each row's class distribution from the tree fitted without its fold (``folds``:
    fold ids 0..K-1 per row), columns on ``prob``'s classes; rows whose fold leaves
    fewer than two classes to train on are 0."""
    folds = np.ascontiguousarray(folds, dtype=np.int64)
    n_folds = int(folds.max()) + 1 if len(folds) else 0
    data = prob.pack()
    out = np.zeros((prob.n_rows, prob.n_classes))
    capacity = 4 * (1 + prob.n_rows * data.maxk)
    done = 0
    while done < n_folds:
        done = kfold_kernel(data, folds, n_folds, capacity, out, done)
        capacity *= 2
    return out
