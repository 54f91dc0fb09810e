"""Any scikit-learn classifier on learning sets with nominal columns.

:class:`SklearnAdapter` wraps a plain scikit-learn classifier so it accepts the
engine's attribute DataFrames:

- numeric columns pass through as float64;
- each nominal column (a pandas ``Categorical``; other non-numeric columns are
  treated the same way) becomes one 0/1 column per category, in the order of the
  column's categorical dtype. The categories come from the dtype, not from the rows
  being fitted, so every fit and every prediction sees the same columns: a model
  built without any ``right`` action still has a ``action=right`` column (all zeros
  in its training data). An unknown nominal value encodes as all zeros, a missing
  one (NaN/None) as NaN in each of its 0/1 columns, so the estimator's own handling
  of missing values (an imputing ``Pipeline``, trees that take NaN) applies to it
  as to a missing number.
  A non-categorical string column falls back to the sorted values seen at ``fit``.

The encoded column order is the DataFrame's column order, each nominal column
expanded in place (``action=left, action=straight, action=right``).
NumPy input (no column types) passes through unchanged.

The engine's encoded path (:mod:`ermtrace.learners.encoded`): ``fit_encoded``,
``predict_proba_encoded`` and ``loo_proba_encoded`` one-hot the
:class:`~ermtrace.learners.encoded.EncodedData` arrays directly (value lists fixed
by the schema, the same columns :func:`encode` builds from the equivalent table) and
fit the wrapped estimator on class codes; leave-one-out refits it on row subsets.

The adapter is a scikit-learn meta-estimator: ``get_params``/``set_params`` (with
``estimator__<param>``), ``clone``; fitted attributes ``estimator_``, ``classes_``,
``feature_names_out_``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd
import sklearn
from sklearn.base import BaseEstimator, ClassifierMixin, clone

from ermtrace.learners._tabular import MISSING, is_nominal
from ermtrace.learners.encoded import EncodedData, place_on_classes


def _categories(col: pd.Series) -> list[Any]:
    if isinstance(col.dtype, pd.CategoricalDtype):
        return list(col.cat.categories)
    if pd.api.types.is_bool_dtype(col.dtype):
        return [False, True]
    return sorted(pd.unique(col.dropna().astype(str)))


def encoding_spec(X: pd.DataFrame) -> list[tuple[str, list[Any] | None]]:
    """``[(column, categories or None for numeric)]`` as :func:`encode` uses it."""
    spec: list[tuple[str, list[Any] | None]] = []
    for name in X.columns:
        col = X[name]
        if is_nominal(col.dtype):
            spec.append((name, _categories(col)))
        else:
            spec.append((name, None))
    return spec


def is_stably_encodable(X: pd.DataFrame) -> bool:
    """True when every nominal column is Categorical or bool (its values fixed by the
    dtype), so encoding is row-wise: encoding a subset of rows equals taking those rows
    of the encoded whole."""
    return all(
        not is_nominal(dtype)
        or isinstance(dtype, pd.CategoricalDtype)
        or pd.api.types.is_bool_dtype(dtype)
        for dtype in X.dtypes
    )


def encode(X: pd.DataFrame, spec: list[tuple[str, list[Any] | None]]) -> np.ndarray:
    """Numeric passthrough plus one-hot nominal columns, as a float64 array."""
    n = len(X)
    width = sum(1 if cats is None else len(cats) for _, cats in spec)
    out = np.zeros((n, width), dtype=np.float64)
    pos = 0
    for name, cats in spec:
        col = X[name]
        if cats is None:
            out[:, pos] = col.to_numpy(dtype=np.float64)
            pos += 1
            continue
        if isinstance(col.dtype, pd.CategoricalDtype) and list(col.cat.categories) == cats:
            codes = col.cat.codes.to_numpy()
        else:
            codes = pd.Categorical(
                col.astype(object).where(col.notna(), None), categories=cats
            ).codes
            codes = np.asarray(codes)
        ok = codes >= 0
        out[np.flatnonzero(ok), pos + codes[ok]] = 1.0
        out[col.isna().to_numpy(), pos : pos + len(cats)] = np.nan  # as one_hot
        pos += len(cats)
    return out


def feature_names(spec: list[tuple[str, list[Any] | None]]) -> list[str]:
    names = []
    for name, cats in spec:
        if cats is None:
            names.append(str(name))
        else:
            names.extend(f"{name}={c}" for c in cats)
    return names


def one_hot(data: EncodedData) -> np.ndarray:
    """:func:`encode`'s columns from encoded rows: schema column order, continuous values
    as they are (NaN stays NaN), each nominal column one 0/1 column per value of its list
    (-1, a value outside it: all 0; a missing value: all NaN, for the estimator to
    handle as it handles a missing number)."""
    schema = data.schema
    widths = [1 if c.kind == "continuous" else len(c.values) for c in schema.columns]
    n = len(data)
    out = np.zeros((n, sum(widths)), dtype=np.float64)
    pos = 0
    cont = nom = 0
    rows = np.arange(n)
    for col, width in zip(schema.columns, widths, strict=True):
        if col.kind == "continuous":
            out[:, pos] = data.continuous[:, cont]
            cont += 1
        else:
            codes = data.nominal[:, nom]
            ok = codes >= 0
            out[rows[ok], pos + codes[ok]] = 1.0
            out[codes == MISSING, pos : pos + width] = np.nan  # the estimator's own handling
            nom += 1
        pos += width
    return out


def _spec_of(data: EncodedData) -> list[tuple[Any, list[Any] | None]]:
    """The :func:`encoding_spec` of the table ``data`` encodes."""
    return [
        (c.name, None if c.kind == "continuous" else list(c.values)) for c in data.schema.columns
    ]


def _no_checks(parameters: bool = True) -> Any:
    """scikit-learn's finiteness checks (and parameter validation) off: inputs are valid."""
    return sklearn.config_context(assume_finite=True, skip_parameter_validation=parameters)


class SklearnAdapter(ClassifierMixin, BaseEstimator):
    """A scikit-learn classifier with nominal columns one-hot encoded (see module doc)."""

    def __init__(self, estimator: Any = None) -> None:
        self.estimator = estimator

    def _base(self):
        if self.estimator is None:
            raise ValueError("SklearnAdapter needs an estimator")
        return self.estimator

    def fit(self, X: Any, y: Any) -> SklearnAdapter:
        self.encoding_ = encoding_spec(X) if isinstance(X, pd.DataFrame) else None
        Z = self._z(X)
        self.estimator_ = clone(self._base()).fit(Z, y)
        self.classes_ = self.estimator_.classes_
        self.feature_names_out_ = (
            feature_names(self.encoding_) if self.encoding_ is not None else None
        )
        return self

    def _z(self, X: Any) -> np.ndarray:
        if self.encoding_ is not None and isinstance(X, pd.DataFrame):
            return encode(X, self.encoding_)
        return np.asarray(X)

    def predict_proba(self, X: Any) -> np.ndarray:
        return self.estimator_.predict_proba(self._z(X))

    def predict(self, X: Any) -> np.ndarray:
        return self.estimator_.predict(self._z(X))

    # -- the engine's encoded path ----------------------------------------------------

    def fit_encoded(self, data: EncodedData, y: np.ndarray, n_classes: int) -> SklearnAdapter:
        """Fit the wrapped estimator on :func:`one_hot` of ``data`` and class codes ``y``.

        ``classes_`` become the codes ``0..n_classes-1``; the estimator's own parameters
        are still validated by scikit-learn (its fit is the cost, not the check), the
        finiteness of the data is not.
        """
        with _no_checks(parameters=False):
            self.estimator_ = clone(self._base()).fit(one_hot(data), y)
        self.encoding_ = _spec_of(data)
        self.classes_ = np.arange(n_classes)
        self.feature_names_out_ = feature_names(self.encoding_)
        return self

    def predict_proba_encoded(self, data: EncodedData) -> np.ndarray:
        """Probabilities of encoded rows, columns on all of ``classes_`` (absent: 0)."""
        with _no_checks():
            P = np.asarray(self.estimator_.predict_proba(one_hot(data)), dtype=np.float64)
        present = np.asarray(self.estimator_.classes_, dtype=np.intp)
        return place_on_classes(P, present, len(self.classes_))

    def loo_proba_encoded(self, data: EncodedData, y: np.ndarray, n_classes: int) -> np.ndarray:
        """Row i: the wrapped estimator refitted on the one-hot rows without i, applied to i.

        A reduced set with one class predicts it with probability 1 (the engine's rule
        for single-class sets, as many estimators refuse one class). The first refit
        validates the estimator's parameters, the others skip scikit-learn's checks.
        """
        Z = one_hot(data)
        n = len(data)
        counts = np.bincount(y, minlength=n_classes)
        out = np.zeros((n, n_classes), dtype=np.float64)
        checked = False
        for i in range(n):
            keep = np.delete(np.arange(n), i)
            if np.count_nonzero(counts - (np.arange(n_classes) == y[i])) == 1:
                out[i, y[keep[0]]] = 1.0
                continue
            with _no_checks(parameters=checked):
                model = clone(self._base()).fit(Z[keep], y[keep])
                P = np.asarray(model.predict_proba(Z[i : i + 1]), dtype=np.float64)
            checked = True
            out[i, np.asarray(model.classes_, dtype=np.intp)] = P[0]
        return out

    @classmethod
    def from_fitted(
        cls, template: SklearnAdapter, fitted_inner: Any, X_like: pd.DataFrame
    ) -> SklearnAdapter:
        """An adapter whose inner estimator was fitted on ``encode(X)`` by the engine."""
        out = clone(template)
        out.encoding_ = encoding_spec(X_like)
        out.estimator_ = fitted_inner
        out.classes_ = fitted_inner.classes_
        out.feature_names_out_ = feature_names(out.encoding_)
        return out

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        try:
            inner = self._base().__sklearn_tags__()
            tags.input_tags = inner.input_tags
        except Exception:  # pragma: no cover - tags are advisory
            pass
        return tags

    def __repr__(self, N_CHAR_MAX: int = 700) -> str:
        return f"SklearnAdapter({self.estimator!r})"
