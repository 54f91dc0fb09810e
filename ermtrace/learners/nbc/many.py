"""nbc's GLOO pieces for many learning sets in one compiled call (ERM's batched pair search).

ERM evaluates tens of thousands of pairs per slice; one Python round trip per pair
(and per piece of a pair) cost as much as the arithmetic. These kernels take every
set of a batch at once, each set given as rows of one packed table (``index`` into
the table, ``offsets`` per set), and run on each the kernels ``core.py`` runs for
one set (the same functions on the same rows in the same order), so every number is
the one the per-set call gives, bit for bit:

- :func:`loo_own_many`: each row's leave-one-out probability of its own class
  (``LoessNaiveBayesCore.loo_proba_encoded`` at the row's class);
- :class:`ModelTable` and :func:`own_proba_many`: fitted models packed into padded
  arrays, and the probability each model gives each row's own class
  (``predict_proba_encoded`` at the row's class; 0 for a class the model never saw).

Sets with fewer than two classes are left to the engine (its degenerate-set rules,
``ermtrace/engine/gloo.py``): their rows are NaN here.
"""

from __future__ import annotations

import numba
import numpy as np

from ermtrace.learners.nbc.core import _curve_or_nan, _nbc_loo_own_kernel, _nominal_and_posterior


@numba.njit(cache=True)
def _present(codes: np.ndarray, n_classes: int) -> tuple[np.ndarray, np.ndarray, int]:
    """``core.present_codes`` inside numba: (local codes, class counts, classes present)."""
    counts = np.zeros(n_classes, dtype=np.int64)
    for i in range(codes.shape[0]):
        counts[codes[i]] += 1
    remap = np.empty(n_classes, dtype=np.int64)
    k = 0
    for c in range(n_classes):
        remap[c] = k
        if counts[c] > 0:
            k += 1
    local = np.empty(codes.shape[0], dtype=np.int64)
    for i in range(codes.shape[0]):
        local[i] = remap[codes[i]] if k < n_classes else codes[i]
    return local, counts, k


@numba.njit(cache=True)
def loo_own_many(
    cont: np.ndarray,
    nom: np.ndarray,
    codes: np.ndarray,
    n_classes: int,
    n_values: np.ndarray,
    n_points: int,
    index: np.ndarray,
    offsets: np.ndarray,
    windows: np.ndarray,
) -> np.ndarray:
    """For each set s (rows ``index[offsets[s]:offsets[s + 1]]`` of ``cont``/``nom``,
    class codes ``codes`` on ``n_classes``): each row's leave-one-out probability of its
    own class, ``windows[s, j]`` being column j's LOESS window for set s (its rows where
    the column is known, less one). Rows
    of sets with fewer than two classes present: NaN."""
    out = np.empty(index.shape[0])
    n_cont = cont.shape[1]
    n_nom = nom.shape[1]
    for s in range(offsets.shape[0] - 1):
        lo = offsets[s]
        n = offsets[s + 1] - lo
        rows = index[lo : lo + n]
        sub_codes = np.empty(n, dtype=np.int64)
        for r in range(n):
            sub_codes[r] = codes[rows[r]]
        local, _, k = _present(sub_codes, n_classes)
        if k < 2 or n < 2:
            for r in range(n):
                out[lo + r] = np.nan
            continue
        sub_cont = np.empty((n, n_cont))
        sub_nom = np.empty((n, n_nom), dtype=np.int64)
        for r in range(n):
            for j in range(n_cont):
                sub_cont[r, j] = cont[rows[r], j]
            for j in range(n_nom):
                sub_nom[r, j] = nom[rows[r], j]
        own = _nbc_loo_own_kernel(sub_cont, sub_nom, local, k, n_values, windows[s], n_points)
        for r in range(n):
            out[lo + r] = own[r]
    return out


class ModelTable:
    """Fitted ``LoessNaiveBayesCore`` models packed into padded arrays, one slot each
    (:meth:`add`), for :func:`own_proba_many`. Curves are padded to the widest one,
    class columns to the problem's ``n_classes``; each slot keeps its own number of
    curve points and of classes, so the arithmetic is the unpadded model's."""

    def __init__(self, n_classes: int, n_cont: int, n_nom: int, v_max: int, n_points: int) -> None:
        self.n_classes = n_classes
        self.size = 0
        cap = 16
        self.counts = np.zeros((cap, n_classes))
        self.prior = np.zeros((cap, n_classes))
        self.points = np.zeros((cap, n_cont, n_points))
        self.values = np.zeros((cap, n_cont, n_points, n_classes))
        self.lengths = np.zeros((cap, n_cont), dtype=np.int64)
        self.tables = np.zeros((cap, n_nom, v_max, n_classes))
        self.present = np.zeros((cap, n_classes), dtype=np.int64)
        self.k = np.zeros(cap, dtype=np.int64)
        self.constant = np.zeros(cap, dtype=np.bool_)

    _FIELDS = (
        "counts",
        "prior",
        "points",
        "values",
        "lengths",
        "tables",
        "present",
        "k",
        "constant",
    )

    def _grow(self) -> None:
        for name in self._FIELDS:
            a = getattr(self, name)
            bigger = np.zeros((2 * a.shape[0], *a.shape[1:]), dtype=a.dtype)
            bigger[: a.shape[0]] = a
            setattr(self, name, bigger)

    def add(self, model: object) -> int:
        """The slot of a model fitted by ``fit_encoded`` (its arrays copied in)."""
        if self.size == self.k.shape[0]:
            self._grow()
        t = self.size
        m: object = model
        present = m.model_classes_  # type: ignore[attr-defined]
        k = len(present)
        width = m._curve_points.shape[1]  # type: ignore[attr-defined]
        self.counts[t, :k] = m.class_counts_  # type: ignore[attr-defined]
        self.prior[t, :k] = m.prior_  # type: ignore[attr-defined]
        self.points[t, :, :width] = m._curve_points  # type: ignore[attr-defined]
        self.values[t, :, :width, :k] = m._curve_values  # type: ignore[attr-defined]
        self.lengths[t] = m._curve_lengths  # type: ignore[attr-defined]
        tables = m._tables  # type: ignore[attr-defined]
        self.tables[t, :, : tables.shape[1], :k] = tables
        self.present[t, :k] = present
        self.k[t] = k
        self.size += 1
        return t

    def add_constant(self, code: int) -> int:
        """The slot of a model giving class ``code`` probability 1 (the engine's model of
        a single-class set)."""
        if self.size == self.k.shape[0]:
            self._grow()
        t = self.size
        self.present[t, 0] = code
        self.k[t] = 1
        self.constant[t] = True
        self.size += 1
        return t

    def own_proba(
        self,
        slots: np.ndarray,
        cont: np.ndarray,
        nom: np.ndarray,
        codes: np.ndarray,
        index: np.ndarray,
        offsets: np.ndarray,
    ) -> np.ndarray:
        """:func:`own_proba_many` over this table."""
        return own_proba_many(
            self.counts,
            self.prior,
            self.points,
            self.values,
            self.lengths,
            self.tables,
            self.present,
            self.k,
            self.constant,
            slots,
            cont,
            nom,
            codes,
            index,
            offsets,
        )


@numba.njit(cache=True)
def own_proba_many(
    counts: np.ndarray,
    prior: np.ndarray,
    points: np.ndarray,
    values: np.ndarray,
    lengths: np.ndarray,
    tables: np.ndarray,
    present: np.ndarray,
    ks: np.ndarray,
    constant: np.ndarray,
    slots: np.ndarray,
    cont: np.ndarray,
    nom: np.ndarray,
    codes: np.ndarray,
    index: np.ndarray,
    offsets: np.ndarray,
) -> np.ndarray:
    """For each set s: the probability model ``slots[s]`` gives each of the set's rows'
    own class (``core._predict_kernel``'s posterior, row by row: a row's posterior does
    not depend on the other rows; a missing value gives no factor), 0 for a class the model never saw; a constant
    model's: 1 for its class, else 0."""
    out = np.empty(index.shape[0])
    n_cont = cont.shape[1]
    own_local = np.empty(present.shape[1], dtype=np.int64)
    for s in range(offsets.shape[0] - 1):
        t = slots[s]
        k = ks[t]
        if constant[t]:
            for q in range(offsets[s], offsets[s + 1]):
                out[q] = 1.0 if codes[index[q]] == present[t, 0] else 0.0
            continue
        for c in range(present.shape[1]):
            own_local[c] = -1
        for c in range(k):
            own_local[present[t, c]] = c
        cnt = counts[t, :k]
        pri = prior[t, :k]
        tab = np.ascontiguousarray(tables[t, :, :, :k])
        is_present = cnt > 0
        denom = np.empty(k)
        for c in range(k):
            denom[c] = pri[c] if pri[c] > 0 else 1.0
        product = np.empty(k)
        factor = np.empty(k)
        at = np.empty(k)
        post = np.empty((1, k))
        for q in range(offsets[s], offsets[s + 1]):
            row = index[q]
            c_own = own_local[codes[row]]
            if c_own < 0:
                out[q] = 0.0
                continue
            for c in range(k):
                product[c] = pri[c]
            for j in range(n_cont):
                _curve_or_nan(points[t, j], values[t, j, :, :k], lengths[t, j], cont[row, j], at)
                if np.isnan(at[0]):
                    continue  # missing value, or a column known in no training row
                for c in range(k):
                    product[c] = product[c] * (at[c] / denom[c])
            _nominal_and_posterior(tab, nom[row], product, factor, denom, is_present, post, 0)
            out[q] = post[0, c_own]
    return out


__all__ = ["ModelTable", "loo_own_many", "own_proba_many"]
