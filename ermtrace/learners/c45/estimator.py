"""``C45Classifier``: C4.5 Release 8 as Weka's J48 (``-C 0.25 -M 2``), a scikit-learn estimator.

The public methods take DataFrames (or numeric arrays), validate them once and call
the encoded path (``fit_encoded`` / ``predict_proba_encoded`` / ``loo_proba_encoded``,
the contract of ``ermtrace.learners.encoded``), which works on arrays only. That path
and the parameters live in :mod:`ermtrace.learners.c45.core`, which does not import
scikit-learn: the engine fits the core itself.
"""

from __future__ import annotations

from numbers import Integral, Real
from typing import Any, ClassVar, Self

import numpy as np
import pandas as pd
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.utils._param_validation import Interval
from sklearn.utils.multiclass import check_classification_targets
from sklearn.utils.validation import check_is_fitted, column_or_1d, validate_data

from ermtrace.learners._tabular import Column, Schema, TablePredictions, encode_labels
from ermtrace.learners.c45 import render
from ermtrace.learners.c45.core import C45ClassifierCore, loo_problem
from ermtrace.learners.encoded import EncodedData


def _frame_arrays(X: pd.DataFrame, columns: list[Column]) -> EncodedData | None:
    """``X`` on ``columns`` when it holds only float columns and Categoricals with exactly
    the columns' values (the common case, read without generic encoding); else None."""
    if len(X) == 0:
        return None
    cont: list[np.ndarray] = []
    nom: list[np.ndarray] = []
    for c in columns:
        if c.name not in X.columns:
            return None
        series = X[c.name]
        dtype = series.dtype
        if c.kind == "nominal":
            if not isinstance(dtype, pd.CategoricalDtype) or tuple(dtype.categories) != c.values:
                return None
            codes = series.cat.codes.to_numpy().astype(np.int64)
            if (codes < 0).any():
                return None
            nom.append(codes)
        else:
            if dtype.kind not in "fiu":
                return None
            values = series.to_numpy(dtype=np.float64)
            if not np.isfinite(values).all():
                return None
            cont.append(values)
    n = len(X)
    return EncodedData(
        Schema(tuple(columns), True),
        np.ascontiguousarray(np.column_stack(cont)) if cont else np.zeros((n, 0)),
        np.ascontiguousarray(np.column_stack(nom)) if nom else np.zeros((n, 0), np.int64),
    )


def _training_frame(X: pd.DataFrame) -> EncodedData:
    """The schema and arrays a fit on the DataFrame ``X`` uses (validated)."""
    if X.shape[0] > 0 and X.columns.is_unique:
        columns: list[Column] = []
        for name, dtype in X.dtypes.items():
            if isinstance(dtype, pd.CategoricalDtype):
                columns.append(Column(name, "nominal", tuple(dtype.categories)))
            elif dtype.kind in "fiu":
                columns.append(Column(name, "continuous"))
            else:
                columns = []
                break
        if columns or X.shape[1] == 0:
            fast = _frame_arrays(X, columns) if columns else None
            if fast is not None:
                return fast
    return EncodedData.from_frame(X)


def _labels(y: Any, n: int) -> tuple[np.ndarray, np.ndarray, bool]:
    """``(classes, codes, declared)``; ``declared``: the class list is y's Categorical
    categories (kept even where no row has them), else the sorted distinct labels."""
    if isinstance(getattr(y, "dtype", None), pd.CategoricalDtype):
        classes, codes = encode_labels(y, n)
        return classes, codes, True
    arr = np.asarray(y)
    if arr.ndim != 1 or arr.dtype.kind not in "OUSbiu":
        arr = column_or_1d(y, warn=True)
        check_classification_targets(arr)  # rejects continuous targets, NaN and inf
    classes, codes = encode_labels(arr, n)
    return classes, codes, False


class C45Classifier(TablePredictions, ClassifierMixin, BaseEstimator, C45ClassifierCore):
    """C4.5 decision tree, exactly as Weka's J48 builds and applies it.

    A scikit-learn classifier: :class:`~ermtrace.learners.c45.core.C45ClassifierCore`
    (the parameters and the encoded path) with validation and the DataFrame API.

    Gain ratio with the average-gain restriction, numeric cuts with Release 8's MDL
    correction and thresholds at training values, multiway nominal splits, at least
    two branches with ``min_objects`` rows, collapsing, pessimistic pruning with
    ``confidence`` and subtree raising. ``predict_proba`` gives the reached leaf's
    class frequencies (no Laplace correction); a branch no training row reached
    gives its parent's frequencies. A nominal value outside the fitted value list
    stops at the node testing that attribute and gets that node's frequencies (J48
    would treat it as missing and spread it over the branches; we have no missing
    values, so the node's own distribution is the faithful analogue of "unknown").

    ``loo_proba(X, y)`` is the exact leave-one-out of this estimator, computed by
    rebuilding only what removing each row can change (see ``loo.py``).
    """

    _parameter_constraints: ClassVar[dict] = {
        "confidence": [Interval(Real, 0.0, 1.0, closed="neither")],
        "min_objects": [Interval(Integral, 1, None, closed="left")],
        "subtree_raising": ["boolean"],
        "collapse": ["boolean"],
    }

    def __sklearn_tags__(self) -> Any:
        tags = super().__sklearn_tags__()
        tags.input_tags.categorical = True
        tags.input_tags.string = True
        tags.input_tags.allow_nan = True  # J48's fractional instances (missing.py)
        return tags

    # -- the boundary: validation, then the encoded path ---------------------------

    def _training_data(self, X: Any, y: Any) -> tuple[EncodedData, np.ndarray, np.ndarray, bool]:
        """Validate ``(X, y)`` once: arrays, class list, class codes, declared classes."""
        self._validate_params()
        if y is None:
            raise ValueError(
                f"{type(self).__name__} requires y to be passed, but the target y is None"
            )
        if isinstance(X, pd.DataFrame):
            data = _training_frame(X)
        else:
            X = validate_data(self, X, dtype=np.float64, ensure_all_finite="allow-nan")
            data = EncodedData.from_frame(X)
        classes, codes, declared = _labels(y, len(data))
        return data, classes, codes, declared

    def _test_data(self, X: Any) -> EncodedData:
        check_is_fitted(self, "tree_")
        if isinstance(X, pd.DataFrame):
            fast = _frame_arrays(X, list(self.schema_.columns)) if self.schema_.from_frame else None
            return fast if fast is not None else EncodedData.from_frame(X, self.schema_)
        X = validate_data(self, X, dtype=np.float64, reset=False, ensure_all_finite="allow-nan")
        return EncodedData.from_frame(X, self.schema_)

    # -- the public API -------------------------------------------------------------

    def fit(self, X: Any, y: Any) -> Self:
        """Grow, collapse and prune the tree on ``X`` (DataFrame or numeric array), ``y``."""
        data, classes, codes, _ = self._training_data(X, y)
        self._fit_codes(data, codes, len(classes))
        self.classes_ = classes
        self.class_codes_ = np.arange(len(classes))
        self.n_codes_ = len(classes)
        if isinstance(X, pd.DataFrame):
            names = [c.name for c in data.schema.columns]
            if names and all(isinstance(n, str) for n in names):
                self.feature_names_in_ = np.asarray(names, dtype=object)
            elif hasattr(self, "feature_names_in_"):
                del self.feature_names_in_
        return self

    def predict_proba(self, X: Any) -> np.ndarray:
        """Class distribution of the leaf each row reaches, columns in ``classes_`` order
        (Categorical-only frames are read without generic encoding); ``predict`` takes
        the first most probable class, as J48 (``TablePredictions``)."""
        return self.predict_proba_encoded(self._test_data(X))

    def loo_proba(self, X: Any, y: Any) -> np.ndarray:
        """Exact leave-one-out: row i as predicted by this estimator fitted without row i.

        Columns follow the ``classes_`` a fit on all of ``(X, y)`` gives; a class the
        reduced training set lacks gets 0. Does not change this estimator.
        """
        probe = type(self)(**self.get_params())
        data, classes, codes, declared = probe._training_data(X, y)
        if len(data) < 2:
            raise ValueError("leave-one-out needs at least two rows")
        return loo_problem(probe._problem(data, codes, len(classes)), fixed_classes=declared)

    # -- showing --------------------------------------------------------------

    def export_text(self) -> str:
        """The tree in J48's text format (body only: one line per branch)."""
        check_is_fitted(self, "tree_")
        return "\n".join(render.tree_lines(self.tree_, *self._labels()))

    def __str__(self) -> str:
        if not hasattr(self, "tree_"):
            return repr(self)
        return render.j48_text(self.tree_, *self._labels())

    def _labels(self) -> tuple[list[str], list[bool], list[list[str]], list[str]]:
        names = [str(c.name) for c in self.schema_.columns]
        nominal = [c.kind == "nominal" for c in self.schema_.columns]
        values = [[str(v) for v in c.values] for c in self.schema_.columns]
        return names, nominal, values, [str(c) for c in self.classes_]
