"""The arithmetic of :class:`ermtrace.learners.nbc.LoessNaiveBayes`, without scikit-learn.

:class:`LoessNaiveBayesCore` holds nbc's parameters and its encoded path (fit,
prediction and leave-one-out on :class:`~ermtrace.learners.encoded.EncodedData`, no
validation), with the compiled kernels it runs. ``LoessNaiveBayes`` is this class
plus scikit-learn's estimator API (validation, DataFrames, ``get_params``...); the
engine fits the core itself, so an analysis with nbc does not import scikit-learn,
whose import (with the scipy.stats, joblib and sparse-matrix modules it pulls in)
costs most of a second of the command's start-up (docs/performance.md). Both run
the same methods, so their numbers are the same.

The fit, the prediction and the leave-one-out are each one numba kernel over the
packed arrays (curves padded to ``n_points``, count tables to the longest value list),
with the arithmetic of the LOESS module in the same order, so results do not depend
on the path.

Missing values (NaN, a nominal code :data:`~ermtrace.learners._tabular.MISSING`) are
left out as Orange's naive Bayes leaves them out: the prior counts every row; an
attribute's curve or count table is built from the rows where it is known (its
LOESS window a share of those rows); a row missing the attribute gets no factor
for it. A column known in no training row contributes nothing.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Self

import numba
import numpy as np

from ermtrace.learners._tabular import Schema
from ermtrace.learners.encoded import EncodedData, place_on_classes
from ermtrace.learners.nbc.loess import (
    DEFAULT_N_POINTS,
    curve_at,
    curve_into,
    loo_values_rows,
    window_size,
)
from ermtrace.learners.plain_params import PlainParams

if TYPE_CHECKING:
    from ermtrace.learners.nbc.many import ModelTable


def present_codes(y: np.ndarray, n_classes: int) -> tuple[np.ndarray, np.ndarray]:
    """``(present, local)``: the class codes occurring in ``y`` (sorted) and ``y`` as
    indices into them, i.e. the classes and codes a DataFrame fit on ``classes[y]`` sees."""
    counts = np.bincount(y, minlength=n_classes)
    present = np.flatnonzero(counts)
    if len(present) == n_classes:
        return present, y
    remap = np.cumsum(counts > 0) - 1
    return present, remap[y]


class LoessNaiveBayesCore(PlainParams):
    """nbc's parameters and encoded path (the engine's learner for ``nbc``).

    Parameters and fitted state as :class:`~ermtrace.learners.nbc.LoessNaiveBayes`
    documents them; ``get_params`` and ``_get_param_names`` follow scikit-learn's
    conventions, so the engine copies and keys it as it does an estimator.
    """

    _PARAM_NAMES = ("n_points", "window_proportion")

    def __init__(self, window_proportion: float = 0.1, n_points: int = DEFAULT_N_POINTS) -> None:
        self.window_proportion = window_proportion
        self.n_points = n_points

    def fit_encoded(self, data: EncodedData, y: np.ndarray, n_classes: int) -> Self:
        """Fit on encoded rows and class codes in ``[0, n_classes)``, without validation.

        The model is the one ``fit`` builds on the present classes only (as a fit on
        ``classes[y]`` does); predictions are placed on all ``n_classes`` columns.
        """
        present, local = present_codes(y, n_classes)
        self._fit_model(data, local, len(present))
        self.classes_ = np.arange(n_classes)
        self.model_classes_ = present
        return self

    def _fit_model(self, data: EncodedData, codes: np.ndarray, k: int) -> None:
        schema = data.schema
        n = len(data)
        n_values = _n_values(schema)
        windows = _windows(data.continuous, float(self.window_proportion), 0)
        counts, points, values, lengths, tables = _fit_kernel(
            data.continuous, data.nominal, codes, k, n_values, windows, int(self.n_points)
        )
        self.schema_ = schema
        self.class_counts_ = counts
        self.prior_ = counts / n
        self._curve_points = points
        self._curve_values = values
        self._curve_lengths = lengths
        self._tables = tables
        self._n_values = n_values
        self.n_features_in_ = len(schema.columns)
        if schema.from_frame and all(isinstance(c, str) for c in schema.names):
            self.feature_names_in_ = np.asarray(schema.names, dtype=object)
        elif hasattr(self, "feature_names_in_"):
            del self.feature_names_in_

    def _model_proba(self, data: EncodedData) -> np.ndarray:
        """Posteriors over ``model_classes_`` for encoded rows.

        Large row sets (a shared test set) evaluate each continuous column's curve once
        per distinct value (the same numbers: a curve's value depends on x alone)."""
        if len(data) >= DISTINCT_FROM and data.continuous.shape[1]:
            values, lengths, index = data.continuous_distinct
            return _predict_distinct_kernel(
                self.class_counts_,
                self.prior_,
                self._curve_points,
                self._curve_values,
                self._curve_lengths,
                self._tables,
                values,
                lengths,
                index,
                data.nominal,
            )
        return _predict_kernel(
            self.class_counts_,
            self.prior_,
            self._curve_points,
            self._curve_values,
            self._curve_lengths,
            self._tables,
            data.continuous,
            data.nominal,
        )

    def predict_proba_encoded(self, data: EncodedData) -> np.ndarray:
        """Class probabilities of encoded rows, columns on all of ``classes_``."""
        return place_on_classes(self._model_proba(data), self.model_classes_, len(self.classes_))

    def loo_proba_encoded(self, data: EncodedData, y: np.ndarray, n_classes: int) -> np.ndarray:
        """Leave-one-out probabilities (``LoessNaiveBayes.loo_proba``) of encoded rows and
        class codes, columns on ``n_classes``.

        The classes are those present in ``y`` (as in a fit on ``classes[y]``), placed on
        all ``n_classes`` columns. No validation; does not modify the estimator.
        """
        present, local = present_codes(y, n_classes)
        return place_on_classes(self._loo_model(data, local, len(present)), present, n_classes)

    def loo_own_many(
        self,
        data: EncodedData,
        codes: np.ndarray,
        n_classes: int,
        index: np.ndarray,
        offsets: np.ndarray,
    ) -> np.ndarray:
        """For each set s, rows ``index[offsets[s]:offsets[s + 1]]`` of ``data`` with class
        codes ``codes[index]``: each row's leave-one-out probability of its own class, the
        number :meth:`loo_proba_encoded` gives on that set, all sets in one compiled call
        (``ermtrace/learners/nbc/many.py``). NaN for sets with fewer than two classes."""
        from ermtrace.learners.nbc.many import loo_own_many

        proportion = float(self.window_proportion)
        cont = data.continuous
        # each set's column windows, as _windows gives them for that set alone: from the
        # rows where the column is known (all of them without missing values), less one
        if np.isnan(cont).any():
            flags = ~np.isnan(cont[index])
            cum = np.concatenate([np.zeros((1, cont.shape[1]), np.int64), np.cumsum(flags, 0)])
            rows = cum[offsets[1:]] - cum[offsets[:-1]]
        else:
            rows = np.repeat(np.diff(offsets)[:, None], cont.shape[1], axis=1)
        windows = np.zeros(rows.shape, dtype=np.int64)
        known: dict[int, int] = {}
        for (s, j), n in np.ndenumerate(rows):
            if n >= 2:
                w = known.get(int(n))
                if w is None:
                    w = known[int(n)] = window_size(int(n) - 1, proportion)
                windows[s, j] = w
        return loo_own_many(
            data.continuous,
            data.nominal,
            codes,
            n_classes,
            _n_values(data.schema),
            int(self.n_points),
            index,
            offsets,
            windows,
        )

    def model_table(self, schema: Schema, n_classes: int) -> ModelTable:
        """An empty :class:`~ermtrace.learners.nbc.many.ModelTable` for models of this
        learner fitted on ``schema``'s rows (``fit_encoded``)."""
        from ermtrace.learners.nbc.many import ModelTable

        n_values = _n_values(schema)
        n_cont = sum(c.kind != "nominal" for c in schema.columns)
        v_max = int(n_values.max()) if len(n_values) else 0
        return ModelTable(n_classes, n_cont, len(n_values), v_max, int(self.n_points))

    def _loo_model(self, data: EncodedData, codes: np.ndarray, k: int) -> np.ndarray:
        """Leave-one-out posteriors over the ``k`` classes the codes index."""
        return _nbc_loo_kernel(
            data.continuous,
            data.nominal,
            codes,
            k,
            _n_values(data.schema),
            _windows(data.continuous, float(self.window_proportion), 1),
            int(self.n_points),
        )


#: Rows from which a prediction evaluates the curves on distinct values only.
DISTINCT_FROM = 1000


def _windows(cont: np.ndarray, proportion: float, left_out: int) -> np.ndarray:
    """Each continuous column's LOESS window: a share of the rows where it is known,
    less ``left_out`` (1 for leave-one-out); 0 where fewer than one row would remain."""
    known = np.sum(~np.isnan(cont), axis=0) - left_out
    return np.array([window_size(int(m), proportion) if m > 0 else 0 for m in known], np.int64)


def _n_values(schema: Schema) -> np.ndarray:
    """Length of each nominal column's value list (the count tables' rows)."""
    return np.array([len(c.values) for c in schema.columns if c.kind == "nominal"], dtype=np.int64)


# -- compiled kernels: fit, prediction and leave-one-out on packed arrays ----------------


@numba.njit(cache=True)
def _posterior_into(product: np.ndarray, present: np.ndarray, out: np.ndarray) -> None:
    """:func:`_combine`'s last step for one row: normalise, or the uniform/single rules."""
    k = product.shape[0]
    total = 0.0
    n_present = 0
    for c in range(k):
        total += product[c]
        if present[c]:
            n_present += 1
    for c in range(k):
        if n_present == 1:
            out[c] = 1.0 if present[c] else 0.0
        elif total == 0.0:
            out[c] = (1.0 if present[c] else 0.0) / n_present
        else:
            out[c] = product[c] / total


@numba.njit(cache=True)
def _times_factor(product: np.ndarray, factor: np.ndarray, denom: np.ndarray) -> None:
    for c in range(product.shape[0]):
        product[c] = product[c] * (factor[c] / denom[c])


@numba.njit(cache=True)
def _fit_kernel(
    cont: np.ndarray,
    nom: np.ndarray,
    codes: np.ndarray,
    n_classes: int,
    n_values: np.ndarray,
    windows: np.ndarray,
    n_points: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(class counts, curve points, curve values, curve lengths, nominal count tables).

    A column's curve and table are built from the rows where it is known; a curve
    length 0 marks a column known in no row."""
    n, n_cont = cont.shape
    n_nom = nom.shape[1]
    counts = np.zeros(n_classes)
    for i in range(n):
        counts[codes[i]] += 1.0
    width = min(n, n_points)
    points = np.zeros((n_cont, width))
    values = np.zeros((n_cont, width, n_classes))
    lengths = np.zeros(n_cont, dtype=np.int64)
    for j in range(n_cont):
        known = ~np.isnan(cont[:, j])
        if not known.any():
            continue
        x = np.ascontiguousarray(cont[known, j])
        lengths[j] = curve_into(
            x, codes[known], n_classes, windows[j], n_points, points[j], values[j]
        )
    v_max = 0
    for j in range(n_nom):
        v_max = max(v_max, n_values[j])
    tables = np.zeros((n_nom, v_max, n_classes))
    for j in range(n_nom):
        for i in range(n):
            if nom[i, j] >= 0:
                tables[j, nom[i, j], codes[i]] += 1.0
    return counts, points, values, lengths, tables


@numba.njit(cache=True)
def _nominal_and_posterior(
    tables: np.ndarray,
    nom_row: np.ndarray,
    product: np.ndarray,
    factor: np.ndarray,
    denom: np.ndarray,
    present: np.ndarray,
    out: np.ndarray,
    r: int,
) -> None:
    """The nominal attributes' factors of one row, then its posterior into out[r]."""
    k = product.shape[0]
    for j in range(nom_row.shape[0]):
        code = nom_row[j]
        if code < 0 or code >= tables.shape[1]:
            continue  # missing, or a value outside the list: skipped
        size = 0.0
        for c in range(k):
            size += tables[j, code, c]
        if size == 0.0:
            continue  # never seen in training: skipped
        for c in range(k):
            factor[c] = tables[j, code, c] / size
        _times_factor(product, factor, denom)
    _posterior_into(product, present, out[r])


@numba.njit(cache=True)
def _posteriors(
    counts: np.ndarray,
    prior: np.ndarray,
    tables: np.ndarray,
    at: np.ndarray,
    index: np.ndarray,
    nom: np.ndarray,
) -> np.ndarray:
    """Posteriors of the rows whose continuous attribute j has the curve value
    ``at[j, index[r, j]]`` and whose nominal codes are ``nom`` (the arithmetic of
    ``_combine``): the prior times every factor over the prior, normalised."""
    n, n_cont = index.shape
    k = counts.shape[0]
    out = np.empty((n, k))
    present = counts > 0
    denom = np.empty(k)
    for c in range(k):
        denom[c] = prior[c] if prior[c] > 0 else 1.0
    product = np.empty(k)
    factor = np.empty(k)
    for r in range(n):
        for c in range(k):
            product[c] = prior[c]
        for j in range(n_cont):
            u = index[r, j]
            if np.isnan(at[j, u, 0]):
                continue  # missing value, or a column known in no training row
            for c in range(k):
                product[c] = product[c] * (at[j, u, c] / denom[c])
        _nominal_and_posterior(tables, nom[r], product, factor, denom, present, out, r)
    return out


@numba.njit(cache=True)
def _curve_or_nan(
    points: np.ndarray, values: np.ndarray, m: int, x: float, out: np.ndarray
) -> None:
    """:func:`curve_at`, or NaN (no factor) for a missing x or a curve without points."""
    if m == 0 or np.isnan(x):
        out[:] = np.nan
        return
    curve_at(points, values, m, x, out)


@numba.njit(cache=True)
def _predict_kernel(
    counts: np.ndarray,
    prior: np.ndarray,
    points: np.ndarray,
    values: np.ndarray,
    lengths: np.ndarray,
    tables: np.ndarray,
    cont: np.ndarray,
    nom: np.ndarray,
) -> np.ndarray:
    """Posteriors of the rows ``cont``/``nom``: each row's curve values (NaN where the
    factor is left out), then :func:`_posteriors`."""
    n, n_cont = cont.shape
    k = counts.shape[0]
    at = np.empty((n_cont, n, k))
    index = np.empty((n, n_cont), np.int64)
    for j in range(n_cont):
        for r in range(n):
            _curve_or_nan(points[j], values[j], lengths[j], cont[r, j], at[j, r])
            index[r, j] = r
    return _posteriors(counts, prior, tables, at, index, nom)


@numba.njit(cache=True)
def _predict_distinct_kernel(
    counts: np.ndarray,
    prior: np.ndarray,
    points: np.ndarray,
    values: np.ndarray,
    lengths: np.ndarray,
    tables: np.ndarray,
    distinct: np.ndarray,
    n_distinct: np.ndarray,
    index: np.ndarray,
    nom: np.ndarray,
) -> np.ndarray:
    """:func:`_predict_kernel` with each column's curve evaluated once per distinct
    value (``EncodedData.continuous_distinct``), the same operations per row."""
    n_cont = index.shape[1]
    k = counts.shape[0]
    at = np.empty((n_cont, distinct.shape[1], k))
    for j in range(n_cont):
        for u in range(n_distinct[j]):
            _curve_or_nan(points[j], values[j], lengths[j], distinct[j, u], at[j, u])
    return _posteriors(counts, prior, tables, at, index, nom)


@numba.njit(cache=True)
def _nbc_loo_kernel(
    cont: np.ndarray,
    nom: np.ndarray,
    codes: np.ndarray,
    n_classes: int,
    n_values: np.ndarray,
    windows: np.ndarray,
    n_points: int,
) -> np.ndarray:
    """Leave-one-out posteriors; ``windows[j]`` is column j's LOESS window for its known
    rows less one."""
    out = np.empty((cont.shape[0], n_classes))
    _loo_into(cont, nom, codes, n_classes, n_values, windows, n_points, out, False)
    return out


@numba.njit(cache=True)
def _nbc_loo_own_kernel(
    cont: np.ndarray,
    nom: np.ndarray,
    codes: np.ndarray,
    n_classes: int,
    n_values: np.ndarray,
    windows: np.ndarray,
    n_points: int,
) -> np.ndarray:
    """:func:`_nbc_loo_kernel`'s posterior of each row's own class only (the batched
    pair search's number): the same operations for that class."""
    out = np.empty((cont.shape[0], 1))
    _loo_into(cont, nom, codes, n_classes, n_values, windows, n_points, out, True)
    return out[:, 0]


@numba.njit(cache=True)
def _loo_into(
    cont: np.ndarray,
    nom: np.ndarray,
    codes: np.ndarray,
    n_classes: int,
    n_values: np.ndarray,
    windows: np.ndarray,
    n_points: int,
    out: np.ndarray,
    own_only: bool,
) -> None:
    """Leave-one-out posteriors into ``out`` (n, n_classes), or with ``own_only`` each
    row's own class's into ``out[:, 0]`` (:func:`_posterior_into`'s number for that
    class). ``curve[j, r]`` is NaN where row r gets no factor for column j (its value
    is missing, or it is the column's only known row). Written element by element:
    a view per row cost as much as a row's arithmetic."""
    n, n_cont = cont.shape
    n_nom = nom.shape[1]
    k = n_classes
    counts = np.zeros(k)
    for i in range(n):
        counts[codes[i]] += 1.0
    curve = np.full((n_cont, n, k), np.nan)
    every = np.arange(n)
    for j in range(n_cont):
        n_known = 0
        for i in range(n):
            if not np.isnan(cont[i, j]):
                n_known += 1
        if n_known < 2:
            continue
        if n_known == n:
            loo_values_rows(
                np.ascontiguousarray(cont[:, j]), codes, k, windows[j], n_points, curve[j], every
            )
            continue
        known = np.flatnonzero(~np.isnan(cont[:, j]))
        x = np.ascontiguousarray(cont[known, j])
        loo_values_rows(x, codes[known], k, windows[j], n_points, curve[j], known)
    v_max = 0
    for j in range(n_nom):
        v_max = max(v_max, n_values[j])
    tables = np.zeros((n_nom, v_max, k))
    for j in range(n_nom):
        for i in range(n):
            if nom[i, j] >= 0:
                tables[j, nom[i, j], codes[i]] += 1.0
    # what depends on the row's own class only: the reduced prior, its denominators and
    # which classes remain; each nominal value's factor over the denominators (or none)
    prior = np.empty((k, k))
    denom = np.empty((k, k))
    present = np.empty((k, k), dtype=np.bool_)
    n_present = np.zeros(k, dtype=np.int64)
    for own in range(k):
        for c in range(k):
            reduced = counts[c] - (1.0 if c == own else 0.0)
            prior[own, c] = reduced / (n - 1)
            denom[own, c] = prior[own, c] if prior[own, c] > 0 else 1.0
            present[own, c] = reduced > 0
            if present[own, c]:
                n_present[own] += 1
    ratio = np.empty((n_nom, v_max, k, k))
    has = np.zeros((n_nom, v_max, k), dtype=np.bool_)
    factor = np.empty(k)
    for j in range(n_nom):
        for code in range(n_values[j]):
            for own in range(k):
                size = 0.0
                for c in range(k):
                    factor[c] = tables[j, code, c] - (1.0 if c == own else 0.0)
                    size += factor[c]
                if size == 0.0:
                    continue  # the value's only example is the row left out: skipped
                has[j, code, own] = True
                for c in range(k):
                    factor[c] = factor[c] / size
                    ratio[j, code, own, c] = factor[c] / denom[own, c]
    product = np.empty(k)
    for r in range(n):
        own = codes[r]
        for c in range(k):
            product[c] = prior[own, c]
        for j in range(n_cont):
            if not np.isnan(curve[j, r, 0]):
                for c in range(k):
                    product[c] = product[c] * (curve[j, r, c] / denom[own, c])
        for j in range(n_nom):
            code = nom[r, j]
            if code < 0 or not has[j, code, own]:
                continue  # missing (no factor), or the value's only example is row r
            for c in range(k):
                product[c] = product[c] * ratio[j, code, own, c]
        # _posterior_into, for every class or the own class only
        total = 0.0
        for c in range(k):
            total += product[c]
        m = n_present[own]
        for c in range(k):
            if own_only and c != own:
                continue
            if m == 1:
                value = 1.0 if present[own, c] else 0.0
            elif total == 0.0:
                value = (1.0 if present[own, c] else 0.0) / m
            else:
                value = product[c] / total
            out[r, 0 if own_only else c] = value
