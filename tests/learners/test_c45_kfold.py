"""c45 on wide sets: the K-fold kernel and the counted reading give the previous numbers.

- ``kfold_proba_encoded`` (every fold in one kernel call, ``ermtrace/learners/c45/kfold.py``)
  equals fitting each fold's training rows with ``fit_encoded`` and predicting its
  held-out rows, bit for bit, and the engine's K-fold GLOO through it equals the
  engine's fold-by-fold loop, degenerate folds included;
- with missing values (J48's fractional path, ``missing.py``) it is the same fold by
  fold fit, each fold's tree predicting its rows' missing values as J48 does;
- reading numeric attributes by counts per distinct value (``columns.py``) gives the
  same trees, predictions, leave-one-out and K-fold numbers as sorting every one
  (``Problem(counted=0)``, the reading before), and ``numeric_split_counts`` equals
  ``numeric_split`` on the same rows;
- the exact leave-one-out's duplicate rows are found the same way by the small-set
  kernel as by the sort (signed zeros equal, as the sort compares them);
- the cut scan's shortcuts (a cut's gain only above ``split._r_limit``, counts in
  registers) keep the cut, gain and midpoint of J48's literal scan;
- ``tree.select``'s tally of every counted attribute in one pass over a node's rows
  (``tree.Counted``) holds each attribute's class counts per code, and the codes a
  node holds come out sorted and distinct, on both of ``_held_codes``' paths;
- a set's columns (``columns.prepare_columns``: numpy's unstable sort, the stable
  row orders counted out of the value indexes) are those a stable argsort of every
  attribute defines, ties and signed zeros included.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pandas as pd
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from ermtrace.engine.gloo import Runtime
from ermtrace.learners._tabular import MISSING
from ermtrace.learners.c45 import columns, loo, tree
from ermtrace.learners.c45.core import C45ClassifierCore
from ermtrace.learners.c45.kfold import kfold_proba
from ermtrace.learners.c45.loo import loo_proba
from ermtrace.learners.c45.split import lnf_table, numeric_split, numeric_split_counts
from ermtrace.learners.c45.tree import fit_tree
from ermtrace.learners.encoded import EncodedData

from .wide_strategies import wide_sets

_options = st.fixed_dictionaries(
    {
        "min_objects": st.sampled_from([2, 1, 3]),
        "subtree_raising": st.booleans(),
        "collapse": st.booleans(),
    }
)


def _folds(n: int, k: int, seed: int) -> np.ndarray:
    f = np.arange(n, dtype=np.int64) % k
    np.random.default_rng(seed).shuffle(f)
    return f


def _fold_by_fold(
    est: C45ClassifierCore, D: EncodedData, codes: np.ndarray, K: int, folds: np.ndarray
) -> np.ndarray:
    """Each fold's training rows fitted alone (``fit_encoded``), its rows predicted."""
    out = np.zeros((len(D), K))
    for k in np.unique(folds):
        test = np.flatnonzero(folds == k)
        train = np.flatnonzero(folds != k)
        if len(np.unique(codes[train])) < 2:
            continue
        model = C45ClassifierCore(**est.get_params()).fit_encoded(D.take(train), codes[train], K)
        out[test] = model.predict_proba_encoded(D.take(test))
    return out


@settings(max_examples=60, deadline=None)
@given(wide_sets(), _options, st.integers(2, 6), st.integers(0, 99))
def test_kfold_kernel_equals_fitting_each_fold(drawn, options, k, seed) -> None:
    D, codes, K = drawn
    est = C45ClassifierCore(**options)
    folds = _folds(len(D), k, seed)
    got = est.kfold_proba_encoded(D, codes, K, folds)
    assert np.array_equal(got, _fold_by_fold(est, D, codes, K, folds))


def _with_missing(D: EncodedData, seed: int) -> EncodedData:
    """``D`` with about a fifth of its values missing (NaN, ``MISSING``), at least one."""
    rng = np.random.default_rng(seed)
    cont, nom = D.continuous.copy(), D.nominal.copy()
    cont[rng.random(cont.shape) < 0.2] = np.nan
    nom[rng.random(nom.shape) < 0.2] = MISSING
    if cont.size:
        cont[0, 0] = np.nan
    else:
        nom[0, 0] = MISSING
    return EncodedData(D.schema, cont, nom)


@settings(max_examples=25, deadline=None)
@given(wide_sets(max_rows=40, max_attrs=6), _options, st.integers(2, 5), st.integers(0, 99))
def test_kfold_with_missing_values_equals_fitting_each_fold(drawn, options, k, seed) -> None:
    D, codes, K = drawn
    D = _with_missing(D, seed)
    est = C45ClassifierCore(**options)
    folds = _folds(len(D), k, seed)
    got = est.kfold_proba_encoded(D, codes, K, folds)
    assert np.array_equal(got, _fold_by_fold(est, D, codes, K, folds))


class _FoldByFold(C45ClassifierCore):
    """c45 without its K-fold kernel: the engine fits every fold itself."""

    @property
    def kfold_proba_encoded(self):  # type: ignore[override]
        raise AttributeError("kfold_proba_encoded")


@settings(max_examples=40, deadline=None)
@given(wide_sets(max_rows=40), st.integers(2, 5), st.integers(0, 99))
def test_engine_kfold_errors_equal_its_fold_loop(drawn, k, seed) -> None:
    D, codes, K = drawn
    folds = _folds(len(D), k, seed)
    # a fold of only class-0 rows makes the others' training sets lose class 0
    if seed % 3 == 0:
        folds = np.where(codes == codes[0], 0, 1 + folds % max(k - 1, 1))
    fast = Runtime(C45ClassifierCore(), list(range(K)))
    slow = Runtime(_FoldByFold(), list(range(K)))
    assert not hasattr(slow.estimator, "kfold_proba_encoded")
    y = codes.astype(object)
    got = fast.loo_errors(D, y, codes, folds)
    assert np.array_equal(got, slow.loo_errors(D, y, codes, folds))
    assert fast.fits == slow.fits


def _problems(D: EncodedData, codes: np.ndarray, est: C45ClassifierCore):
    present, local = np.unique(codes, return_inverse=True)
    base = est._problem(D, local.ravel(), len(present))
    every = type(base)(
        mat=base.mat,
        nominal=base.nominal,
        n_values=base.n_values,
        y=base.y,
        n_classes=base.n_classes,
        min_obj=base.min_obj,
        cf=base.cf,
        raising=base.raising,
        do_collapse=base.do_collapse,
        counted=0,
    )
    assert (every.orow[~every.nominal] > 0).all()  # every numeric attribute sorted
    return base, every


@settings(max_examples=60, deadline=None)
@given(wide_sets(), _options, st.integers(0, 99))
def test_counted_reading_equals_sorting_every_attribute(drawn, options, seed) -> None:
    D, codes, _ = drawn
    assume(len(np.unique(codes)) >= 2)
    counted, every = _problems(D, codes, C45ClassifierCore(**options))
    a, b = fit_tree(counted), fit_tree(every)
    assert np.array_equal(a.pi, b.pi)
    assert np.array_equal(a.pf, b.pf)
    assert [a.kids(k) for k in range(a.size)] == [b.kids(k) for k in range(b.size)]
    assert np.array_equal(loo_proba(counted, False), loo_proba(every, False))
    folds = _folds(len(D), 5, seed)
    assert np.array_equal(kfold_proba(counted, folds), kfold_proba(every, folds))


@pytest.mark.parametrize("seed", range(6))
def test_numeric_split_counts_equals_the_row_scan(seed: int) -> None:
    rng = np.random.default_rng(seed)
    lnf = lnf_table(4096)
    for _ in range(300):
        n = int(rng.integers(1, 120))
        n_classes = int(rng.integers(2, 5))  # 2 and 3 have their own loops
        step = float(rng.choice([1.0, 1e-5, 4e-6, 0.3]))
        distinct = np.unique(np.round(rng.integers(0, int(rng.integers(1, 40)), n) * step, 9))
        vals = np.sort(rng.choice(distinct, n))
        cls = rng.integers(0, n_classes, n).astype(np.int64)
        min_obj = int(rng.integers(1, 4))
        table = np.zeros((len(distinct), n_classes), np.int64)
        np.add.at(table, (np.searchsorted(distinct, vals), cls), 1)
        want = numeric_split(vals, cls, -1, n_classes, min_obj, lnf)
        got = numeric_split_counts(table, distinct, n, n_classes, min_obj, lnf)
        assert got == want


@settings(max_examples=60, deadline=None)
@given(wide_sets(max_rows=60, max_attrs=6), st.booleans())
def test_small_set_duplicates_equal_the_sort(drawn, zeros) -> None:
    D, codes, _ = drawn
    present, local = np.unique(codes, return_inverse=True)
    prob = C45ClassifierCore()._problem(D, local.ravel(), len(present))
    if zeros and not prob.nominal.all():
        a = int(np.flatnonzero(~prob.nominal)[0])
        prob.mat[a, ::2] = np.where(prob.mat[a, ::2] > 0, 0.0, -0.0)
    assert prob.n_rows * prob.mat.shape[0] <= loo.SMALL_SET
    small = loo.first_duplicates(prob)
    loo.SMALL_SET, saved = -1, loo.SMALL_SET
    try:
        assert np.array_equal(small, loo.first_duplicates(prob))
    finally:
        loo.SMALL_SET = saved


@pytest.mark.parametrize("seed", range(40))
def test_kfold_with_missing_values_reads_the_fold_size(seed: int) -> None:
    """15 rows, 5 folds: a 4-valued nominal attribute is in J48's average gain on 15
    rows (4 < 0.3 x 15) but not on a fold's 12; the fold whose training rows are
    complete (row 0's value is missing) must read 12."""
    rng = np.random.default_rng(seed)
    n = 15
    codes = rng.integers(0, 2, n)
    nom = np.where(rng.random(n) < 0.8, codes * 2 + rng.integers(0, 2, n), rng.integers(0, 4, n))
    X = pd.DataFrame(
        {
            "x": np.round(codes + rng.normal(0.0, 0.6, n), 2),
            "c": pd.Categorical.from_codes(nom, list("pqrs")),
        }
    )
    D = EncodedData.from_frame(X)
    cont = D.continuous.copy()
    cont[0, 0] = np.nan
    D = EncodedData(D.schema, cont, D.nominal)
    folds = np.arange(n, dtype=np.int64) % 5
    est = C45ClassifierCore(min_objects=1)
    got = est.kfold_proba_encoded(D, codes, 2, folds)
    assert np.array_equal(got, _fold_by_fold(est, D, codes, 2, folds))


def _j48_scan(vals: np.ndarray, cls: np.ndarray, n_classes: int, min_obj: int) -> tuple:
    """J48's C45Split.handleNumericAttribute literally (every cut's gain computed, the
    first one more than 1e-6 above the best kept): what the scan's shortcuts must give."""
    import math

    def lnf(x: float) -> float:
        return 0.0 if x < 1e-6 else x * math.log(x)

    n = len(vals)
    total = float(n)
    min_split = 0.1 * total / n_classes
    if min_split - min_obj < 1e-6:
        min_split = float(min_obj)
    elif min_split - 25.0 > 1e-6:
        min_split = 25.0
    if 2 * min_split - n > 1e-6:
        return (False, 0.0, 0, 0.0)
    per_class = [float((cls == k).sum()) for k in range(n_classes)]
    rv = 0.0
    for k in range(n_classes):
        rv += lnf(per_class[k])
    default_ent = (lnf(total) - rv) / math.log(2.0)
    left, right = [0.0] * n_classes, list(per_class)
    best, split, index = 0.0, -1, 0
    for nxt in range(1, n):
        left[cls[nxt - 1]] += 1.0
        right[cls[nxt - 1]] -= 1.0
        if not vals[nxt - 1] + 1e-5 < vals[nxt]:
            continue
        bag0, bag1 = float(nxt), float(n - nxt)
        if not (min_split - bag0 < 1e-6 and min_split - bag1 < 1e-6):
            continue
        r = 0.0
        for k in range(n_classes):
            r += lnf(left[k])
        r -= lnf(bag0)
        for k in range(n_classes):
            r += lnf(right[k])
        r -= lnf(bag1)
        num = default_ent - (-(r / math.log(2.0)))
        gain = 0.0 if (num < 1e-6 and -num < 1e-6) else num / total
        if gain - best > 1e-6:
            best, split = gain, nxt - 1
        index += 1
    if index == 0:
        return (False, 0.0, 0, 0.0)
    best = best - (math.log(index) / math.log(2.0)) / total
    if best < 1e-6:
        return (False, 0.0, 0, 0.0)
    mid = (vals[split + 1] + vals[split]) / 2
    if mid == vals[split + 1]:
        mid = vals[split]
    return (True, best, split + 1, mid)


@pytest.mark.parametrize("seed", range(4))
def test_cut_scan_equals_j48s_literal_scan(seed: int) -> None:
    """The scan's pre-test (``split._r_limit``) and register counts keep J48's cut, gain
    and midpoint on 2-4 classes, ties, values 1e-5 apart and near-equal gains."""
    rng = np.random.default_rng(seed)
    lnf = lnf_table(4096)
    for _ in range(250):
        n = int(rng.integers(1, 150))
        n_classes = int(rng.integers(2, 5))
        kind = int(rng.integers(0, 4))
        if kind == 0:
            vals = np.round(rng.normal(size=n), 2)
        elif kind == 1:
            vals = rng.integers(0, int(rng.integers(1, 12)), n).astype(np.float64)
        elif kind == 2:
            vals = np.cumsum(rng.choice([0.0, 5e-6, 1e-5, 2e-5, 1.0], n))
        else:
            vals = rng.normal(size=n)
        noise = float(rng.choice([0.0, 0.2, 3.0]))
        cls = np.digitize(vals + rng.normal(0.0, noise, n), np.sort(rng.normal(size=n_classes - 1)))
        if rng.random() < 0.3:
            cls = rng.integers(0, n_classes, n)
        order = np.argsort(vals, kind="mergesort")
        vals, cls = vals[order], cls[order].astype(np.int64)
        min_obj = int(rng.integers(1, 4))
        ok, gain, _, n_left, mid = numeric_split(vals, cls, -1, n_classes, min_obj, lnf)
        want = _j48_scan(vals, cls, n_classes, min_obj)
        assert (ok, gain, n_left, mid) == want


def _columns_by_stable_sort(
    mat: np.ndarray, nominal: np.ndarray, limit: int
) -> tuple[np.ndarray, ...]:
    """``prepare_columns``' arrays by their definition: each numeric attribute's rows
    sorted stably, value indexes counted along them, the first row of each value (in
    row order) giving its value."""
    n_attr, n = mat.shape
    codes = np.zeros((n_attr, n), np.int64)
    orow = np.full(n_attr, -1, np.int64)
    uv: list[float] = []
    uc: list[int] = []
    uoff = [0]
    rows = [np.arange(n)]
    for a in range(n_attr):
        if nominal[a]:
            codes[a] = mat[a].astype(np.int64)
            uoff.append(uoff[-1])
            continue
        srt = np.argsort(mat[a], kind="stable")
        j = -1
        for t, r in enumerate(srt.tolist()):
            if t == 0 or mat[a, r] != mat[a, srt[t - 1]]:
                j += 1
                first = int(srt[t:][mat[a, srt[t:]] == mat[a, r]].min())
                uv.append(float(mat[a, first]))
                uc.append(0)
            uc[-1] += 1
            codes[a, r] = j
        uoff.append(uoff[-1] + j + 1)
        if j + 1 > limit:
            orow[a] = len(rows)
            rows.append(srt)
    return (
        np.array(rows, dtype=np.int64).reshape(len(rows), n),
        orow,
        codes,
        np.array(uv, dtype=np.float64),
        np.array(uc, dtype=np.int64),
        np.array(uoff, dtype=np.int64),
    )


@pytest.mark.parametrize("numpy_sort", [False, True])
@pytest.mark.parametrize("seed", range(6))
def test_prepared_columns_equal_a_stable_sort_of_every_attribute(
    seed: int, numpy_sort: bool, monkeypatch: pytest.MonkeyPatch
) -> None:
    # both ways of sorting: the kernel's (small sets) and numpy's (from NUMPY_SORT_FROM)
    monkeypatch.setattr(columns, "NUMPY_SORT_FROM", 0 if numpy_sort else 10**9)
    rng = np.random.default_rng(seed)
    pool = np.array([0.0, -0.0, 1.0, -1.5, 2.0, 1e-6, 2e-6])
    for _ in range(60):
        n = int(rng.integers(0, 50))
        n_attr = int(rng.integers(1, 7))
        nominal = rng.random(n_attr) < 0.3
        mat = np.empty((n_attr, n))
        for a in range(n_attr):
            kind = int(rng.integers(0, 3))
            if nominal[a]:
                mat[a] = rng.integers(0, 3, n)
            elif kind == 0:  # few values, both zeros
                mat[a] = rng.choice(pool, n)
            else:
                mat[a] = np.round(rng.normal(size=n), 1 if kind == 1 else 6)
        limit = int(rng.integers(0, 10))
        got = columns.prepare_columns(mat, nominal, limit)
        want = _columns_by_stable_sort(mat, nominal, limit)
        for g, w in zip(got, want, strict=True):
            assert g.dtype == w.dtype and np.array_equal(g, w)
        assert np.array_equal(np.signbit(got[3]), np.signbit(want[3]))  # which zero


@settings(max_examples=60, deadline=None)
@given(wide_sets(max_rows=80, max_attrs=8), st.integers(0, 2**32 - 1), st.booleans())
def test_joint_tally_holds_each_attributes_counts(drawn, seed, every) -> None:
    D, codes, _ = drawn
    present, local = np.unique(codes, return_inverse=True)
    prob = C45ClassifierCore()._problem(D, local.ravel(), len(present))
    if every:  # every numeric attribute counted, not only the few-valued ones
        prob = replace(prob, counted=10**6)
    counted = prob.tallied
    rng = np.random.default_rng(seed)
    rows = rng.permutation(prob.n_rows)[: int(rng.integers(1, prob.n_rows + 1))]
    got = tree._tally(counted.codes, prob.y, rows.astype(np.int64), counted.off[-1], prob.n_classes)
    held = np.empty(len(rows), np.int64)
    for j, a in enumerate(counted.attr.tolist()):
        want = np.zeros((counted.off[j + 1] - counted.off[j], prob.n_classes), np.int64)
        np.add.at(want, (prob.codes[a, rows], prob.y[rows]), 1)
        table = got[counted.off[j] : counted.off[j + 1]]
        assert np.array_equal(table, want)
        n_held = tree._held_codes(table, prob.codes[a], rows.astype(np.int64), held)
        assert np.array_equal(held[:n_held], np.unique(prob.codes[a, rows]))
        wide = np.zeros((max(8 * len(rows) + 1, len(table)), prob.n_classes), np.int64)  # sorting
        wide[: len(table)] = table
        n_held = tree._held_codes(wide, prob.codes[a], rows.astype(np.int64), held)
        assert np.array_equal(held[:n_held], np.unique(prob.codes[a, rows]))
