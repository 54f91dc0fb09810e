"""Naive Bayes with LOESS-estimated P(class | continuous attribute): the paper's "nbc".

Orange 2's naive Bayes as ``docs/learners.md`` describes it: the prior is the
relative class frequency; a nominal attribute contributes P(c | value) (relative class
frequency among the training examples with that value; a value never seen in training
is skipped); a continuous one contributes the LOESS curve of
:mod:`ermtrace.learners.loess`. The posterior is the prior times, for every attribute,
P(c | a_i) / P(c) (a zero prior divides by 1), normalised; if that product is zero for
every class the posterior is uniform over the classes seen in training.

:meth:`LoessNaiveBayes.loo_proba` gives leave-one-out predictions equal (to 1e-12) to
refitting without each example, in time linear in the number of examples.

The engine's encoded path (:mod:`ermtrace.learners.encoded`): ``fit_encoded``,
``predict_proba_encoded`` and ``loo_proba_encoded`` run the same arithmetic on arrays,
without validation; the DataFrame methods validate once and call the same code.
The fit, the prediction and the leave-one-out are each one numba kernel over the
packed arrays (curves padded to ``n_points``, count tables to the longest value list),
with the arithmetic of the LOESS module in the same order, so results do not depend
on the path.
"""

from __future__ import annotations

from numbers import Integral, Real
from typing import Any, ClassVar

import numba
import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin, clone
from sklearn.utils._param_validation import Interval
from sklearn.utils.validation import check_is_fitted

from ermtrace.learners._tabular import (
    Column,
    Schema,
    infer_schema,
    validated_labels,
    validated_table,
)
from ermtrace.learners.encoded import EncodedData, place_on_classes
from ermtrace.learners.loess import (
    DEFAULT_N_POINTS,
    LoessCurve,
    curve_at,
    curve_into,
    loo_values_into,
    window_size,
)


def present_codes(y: np.ndarray, n_classes: int) -> tuple[np.ndarray, np.ndarray]:
    """``(present, local)``: the class codes occurring in ``y`` (sorted) and ``y`` as
    indices into them, i.e. the classes and codes a DataFrame fit on ``classes[y]`` sees."""
    counts = np.bincount(y, minlength=n_classes)
    present = np.flatnonzero(counts)
    if len(present) == n_classes:
        return present, y
    remap = np.cumsum(counts > 0) - 1
    return present, remap[y]


class LoessNaiveBayes(ClassifierMixin, BaseEstimator):
    """Naive Bayes with LOESS for continuous attributes (Orange 2, as the paper ran it).

    Parameters
    ----------
    window_proportion : float, default 0.1
        Share of the examples in each LOESS window (the paper's value; Orange's own
        default was 0.5, see docs/learners.md).
    n_points : int, default 50
        Evaluation points of a curve when an attribute has more distinct values.

    Attributes
    ----------
    classes_ : ndarray
        y's categories if y is Categorical, else ``np.unique(y)``; after
        ``fit_encoded`` the class codes ``0..K-1``.
    model_classes_ : ndarray of int
        Positions in ``classes_`` of the classes the tables below are over (all of
        ``classes_`` for ``fit``; the codes present in y for ``fit_encoded``).
    class_counts_ : ndarray, prior_ : ndarray
        Class counts and relative frequencies over ``model_classes_``.
    curves_ : dict column name -> LoessCurve, for the continuous columns
    nominal_counts_ : dict column name -> ndarray (n_values, len(model_classes_)) of
        class counts per value
    schema_ : the input columns, kinds and nominal value lists
    """

    _parameter_constraints: ClassVar[dict] = {
        "window_proportion": [Interval(Real, 0.0, 1.0, closed="right")],
        "n_points": [Interval(Integral, 2, None, closed="left")],
    }

    def __init__(self, window_proportion: float = 0.1, n_points: int = DEFAULT_N_POINTS) -> None:
        self.window_proportion = window_proportion
        self.n_points = n_points

    def _prepare(self, X: Any, y: Any) -> tuple[EncodedData, np.ndarray, np.ndarray]:
        """The boundary: parameters, X and y validated and encoded once."""
        self._validate_params()
        X = validated_table(self, X, reset=True)
        data = EncodedData.from_frame(X, infer_schema(X))
        classes, codes = validated_labels(self, y, len(data))
        return data, classes, codes

    # -- fitting -----------------------------------------------------------------

    def fit(self, X: Any, y: Any) -> LoessNaiveBayes:
        """Fit on a DataFrame (numeric columns continuous, others nominal) or numeric array."""
        data, classes, codes = self._prepare(X, y)
        self._fit_model(data, codes, len(classes))
        self.classes_ = classes
        self.model_classes_ = np.arange(len(classes))
        return self

    def fit_encoded(self, data: EncodedData, y: np.ndarray, n_classes: int) -> LoessNaiveBayes:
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
        window = window_size(n, float(self.window_proportion))
        counts, points, values, lengths, tables = _fit_kernel(
            data.continuous, data.nominal, codes, k, n_values, window, int(self.n_points)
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

    @property
    def curves_(self) -> dict[Any, LoessCurve]:
        """The LOESS curve of each continuous column, by column name."""
        check_is_fitted(self, "classes_")
        names = [self.schema_.columns[i].name for i in self.schema_.continuous]
        return {
            name: LoessCurve(self._curve_points[j, :m].copy(), self._curve_values[j, :m].copy())
            for j, (name, m) in enumerate(zip(names, self._curve_lengths.tolist(), strict=True))
        }

    @property
    def nominal_counts_(self) -> dict[Any, np.ndarray]:
        """Class counts per value, (n_values, len(model_classes_)), of each nominal column."""
        check_is_fitted(self, "classes_")
        names = [self.schema_.columns[i].name for i in self.schema_.nominal]
        return {
            name: self._tables[j, :v].copy()
            for j, (name, v) in enumerate(zip(names, self._n_values.tolist(), strict=True))
        }

    # -- prediction --------------------------------------------------------------

    def _model_proba(self, data: EncodedData) -> np.ndarray:
        """Posteriors over ``model_classes_`` for encoded rows.

        Large row sets (a shared test set) evaluate each continuous column's curve once
        per distinct value (the same numbers: a curve's value depends on x alone)."""
        if len(data) >= _DISTINCT_FROM and data.continuous.shape[1]:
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

    def predict_proba(self, X: Any) -> np.ndarray:
        """Class probabilities, columns in ``classes_`` order."""
        check_is_fitted(self, "classes_")
        X = validated_table(self, X, reset=False)
        return self.predict_proba_encoded(EncodedData.from_frame(X, self.schema_))

    def predict(self, X: Any) -> np.ndarray:
        """Most probable class (first in ``classes_`` order on ties)."""
        proba = self.predict_proba(X)  # checks the fit first
        return self.classes_[np.argmax(proba, axis=1)]

    # -- leave-one-out -------------------------------------------------------------

    def loo_proba(self, X: Any, y: Any) -> np.ndarray:
        """Leave-one-out class probabilities, exact to rounding (1e-12), without n refits.

        Row i equals ``clone(self).fit(X without row i, y without row i)
        .predict_proba(row i)`` with columns on the ``classes_`` of the full fit (0 for
        a class absent once row i is gone). Counts lose row i's contribution; each
        continuous attribute's curve is evaluated only at the one or two evaluation
        points of the reduced data that bracket row i's value, from window sums shared
        by all rows minus row i's term (:func:`ermtrace.learners.loess.loo_curve_values`)
        with the window size for n - 1 examples. Cost linear in n per continuous
        attribute, against O(n^2) for n refits. Does not modify the estimator.
        """
        data, classes, codes = clone(self)._prepare(X, y)  # the clone takes n_features_in_
        if len(data) < 2:
            raise ValueError("leave-one-out needs at least 2 examples")
        return self._loo_model(data, codes, len(classes))

    def loo_proba_encoded(self, data: EncodedData, y: np.ndarray, n_classes: int) -> np.ndarray:
        """:meth:`loo_proba` on encoded rows and class codes, columns on ``n_classes``.

        The classes are those present in ``y`` (as in a fit on ``classes[y]``), placed on
        all ``n_classes`` columns. No validation; does not modify the estimator.
        """
        present, local = present_codes(y, n_classes)
        return place_on_classes(self._loo_model(data, local, len(present)), present, n_classes)

    def _loo_model(self, data: EncodedData, codes: np.ndarray, k: int) -> np.ndarray:
        """Leave-one-out posteriors over the ``k`` classes the codes index."""
        window = window_size(len(data) - 1, float(self.window_proportion))
        return _nbc_loo_kernel(
            data.continuous,
            data.nominal,
            codes,
            k,
            _n_values(data.schema),
            window,
            int(self.n_points),
        )


#: Rows from which a prediction evaluates the curves on distinct values only.
_DISTINCT_FROM = 1000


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
    window: int,
    n_points: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(class counts, curve points, curve values, curve lengths, nominal count tables)."""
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
        x = np.ascontiguousarray(cont[:, j])
        lengths[j] = curve_into(x, codes, n_classes, window, n_points, points[j], values[j])
    v_max = 0
    for j in range(n_nom):
        v_max = max(v_max, n_values[j])
    tables = np.zeros((n_nom, v_max, n_classes))
    for j in range(n_nom):
        for i in range(n):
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
            continue  # a value outside the list: skipped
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
    """Posteriors of the rows ``cont``/``nom`` (the arithmetic of ``_combine``)."""
    n = cont.shape[0]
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
        for j in range(cont.shape[1]):
            curve_at(points[j], values[j], lengths[j], cont[r, j], factor)
            _times_factor(product, factor, denom)
        _nominal_and_posterior(tables, nom[r], product, factor, denom, present, out, r)
    return out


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
    n, n_cont = index.shape
    k = counts.shape[0]
    at = np.empty((n_cont, distinct.shape[1], k))
    for j in range(n_cont):
        for u in range(n_distinct[j]):
            curve_at(points[j], values[j], lengths[j], distinct[j, u], at[j, u])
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
            for c in range(k):
                product[c] = product[c] * (at[j, u, c] / denom[c])
        _nominal_and_posterior(tables, nom[r], product, factor, denom, present, out, r)
    return out


@numba.njit(cache=True)
def _nbc_loo_kernel(
    cont: np.ndarray,
    nom: np.ndarray,
    codes: np.ndarray,
    n_classes: int,
    n_values: np.ndarray,
    window: int,
    n_points: int,
) -> np.ndarray:
    """Leave-one-out posteriors; ``window`` is the LOESS window for n - 1 examples."""
    n, n_cont = cont.shape
    n_nom = nom.shape[1]
    k = n_classes
    counts = np.zeros(k)
    for i in range(n):
        counts[codes[i]] += 1.0
    curve = np.empty((n_cont, n, k))
    for j in range(n_cont):
        loo_values_into(np.ascontiguousarray(cont[:, j]), codes, k, window, n_points, curve[j])
    v_max = 0
    for j in range(n_nom):
        v_max = max(v_max, n_values[j])
    tables = np.zeros((n_nom, v_max, k))
    for j in range(n_nom):
        for i in range(n):
            tables[j, nom[i, j], codes[i]] += 1.0
    out = np.empty((n, k))
    reduced = np.empty(k)
    prior = np.empty(k)
    denom = np.empty(k)
    present = np.empty(k, dtype=np.bool_)
    product = np.empty(k)
    factor = np.empty(k)
    for r in range(n):
        own = codes[r]
        for c in range(k):
            reduced[c] = counts[c] - (1.0 if c == own else 0.0)
            prior[c] = reduced[c] / (n - 1)
            denom[c] = prior[c] if prior[c] > 0 else 1.0
            present[c] = reduced[c] > 0
            product[c] = prior[c]
        for j in range(n_cont):
            _times_factor(product, curve[j, r], denom)
        for j in range(n_nom):
            code = nom[r, j]
            size = 0.0
            for c in range(k):
                factor[c] = tables[j, code, c] - (1.0 if c == own else 0.0)
                size += factor[c]
            if size == 0.0:
                continue  # the value's only example is row r: skipped
            for c in range(k):
                factor[c] = factor[c] / size
            _times_factor(product, factor, denom)
        _posterior_into(product, present, out[r])
    return out


def warm_up() -> None:
    """Compile (or load from numba's on-disk cache) every kernel on tiny inputs of the
    dtypes real fits use, so the first fit of an analysis does not pay for it."""
    cont = np.array([[0.0, 1.0], [0.5, 0.0], [1.0, 2.0], [1.0, 0.5]])
    nom = np.array([[0], [1], [2], [0]], dtype=np.int64)
    codes = np.array([0, 1, 1, 0], dtype=np.int64)
    X_nom = EncodedData(_WARM_SCHEMA, cont, nom)
    model = LoessNaiveBayes(window_proportion=0.5).fit_encoded(X_nom, codes, 2)
    model.predict_proba_encoded(X_nom)
    many = np.zeros(_DISTINCT_FROM, dtype=np.int64)  # a shared test set's size
    model.predict_proba_encoded(X_nom.take(many))
    LoessNaiveBayes(window_proportion=0.5).loo_proba_encoded(X_nom, codes, 2)
    only_cont = EncodedData(
        Schema(_WARM_SCHEMA.columns[:2], False), cont, np.zeros((4, 0), dtype=np.int64)
    )
    LoessNaiveBayes().fit_encoded(only_cont, codes, 2).predict_proba_encoded(only_cont)
    LoessNaiveBayes().loo_proba_encoded(only_cont, codes, 2)


_WARM_SCHEMA = Schema(
    (
        Column("x0", "continuous"),
        Column("x1", "continuous"),
        Column("a", "nominal", ("p", "q", "r")),
    ),
    True,
)
