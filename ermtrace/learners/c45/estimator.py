"""``C45Classifier``: C4.5 Release 8 as Weka's J48 (``-C 0.25 -M 2``), a scikit-learn estimator."""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.utils.validation import check_is_fitted

from ermtrace.learners._tabular import Column, Schema, encode, encode_labels, infer_schema
from ermtrace.learners.c45 import render
from ermtrace.learners.c45.stats import java_float
from ermtrace.learners.c45.tree import PNode, Problem, distributions, fit_tree


def attribute_columns(X: Any, schema: Schema) -> list[np.ndarray]:
    """``X`` as one array per attribute in input order (floats, or nominal codes, -1 unknown)."""
    fast = _fast_columns(X, schema)
    if fast is not None:
        return fast
    enc = encode(X, schema)
    cont = iter(range(enc.continuous.shape[1]))
    nom = iter(range(enc.nominal.shape[1]))
    cols: list[np.ndarray] = []
    for c in schema.columns:
        if c.kind == "nominal":
            cols.append(np.ascontiguousarray(enc.nominal[:, next(nom)]))
        else:
            cols.append(np.ascontiguousarray(enc.continuous[:, next(cont)]))
    return cols


def _fast_columns(X: Any, schema: Schema) -> list[np.ndarray] | None:
    """The common case (float columns, Categoricals with the fitted categories) without copies
    through generic encoding; None when any column needs the general path."""
    if not (isinstance(X, pd.DataFrame) and schema.from_frame) or len(X) == 0:
        return None
    cols: list[np.ndarray] = []
    for c in schema.columns:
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
            cols.append(codes)
        else:
            if dtype.kind not in "fiu":
                return None
            values = series.to_numpy(dtype=np.float64)
            if not np.isfinite(values).all():
                return None
            cols.append(np.ascontiguousarray(values))
    return cols


def _read_training_frame(X: Any) -> tuple[Schema, list[np.ndarray]] | None:
    """Schema and columns of a training frame of float and Categorical columns in one
    pass (what ``infer_schema`` + ``attribute_columns`` give); None for anything else."""
    if not isinstance(X, pd.DataFrame) or X.shape[0] == 0 or not X.columns.is_unique:
        return None
    columns: list[Column] = []
    cols: list[np.ndarray] = []
    for name, series in X.items():
        dtype = series.dtype
        if isinstance(dtype, pd.CategoricalDtype):
            codes = series.cat.codes.to_numpy()
            if (codes < 0).any():
                return None
            columns.append(Column(name, "nominal", tuple(dtype.categories)))
            cols.append(codes.astype(np.int64))
        elif dtype.kind in "fiu":
            values = series.to_numpy(dtype=np.float64)
            if not np.isfinite(values).all():
                return None
            columns.append(Column(name, "continuous"))
            cols.append(np.ascontiguousarray(values))
        else:
            return None
    return Schema(tuple(columns), True), cols


def _is_categorical(y: Any) -> bool:
    """Whether y's class list is declared (Categorical) rather than read from its values."""
    return isinstance(getattr(y, "dtype", None), pd.CategoricalDtype)


class C45Classifier(ClassifierMixin, BaseEstimator):
    """C4.5 decision tree, exactly as Weka's J48 builds and applies it.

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

    def __init__(
        self,
        confidence: float = 0.25,
        min_objects: int = 2,
        subtree_raising: bool = True,
        collapse: bool = True,
    ) -> None:
        self.confidence = confidence
        self.min_objects = min_objects
        self.subtree_raising = subtree_raising
        self.collapse = collapse

    # -- building -------------------------------------------------------------

    def _check_params(self) -> None:
        if not 0.0 < float(self.confidence) < 1.0:
            raise ValueError(f"confidence must be in (0, 1); got {self.confidence!r}")
        if int(self.min_objects) != self.min_objects or self.min_objects < 1:
            raise ValueError(f"min_objects must be a positive integer; got {self.min_objects!r}")

    def _problem(self, X: Any, y: Any) -> tuple[Schema, np.ndarray, Problem]:
        """Validate the training set and turn it into arrays."""
        self._check_params()
        read = _read_training_frame(X)
        if read is None:
            schema = infer_schema(X)
            cols = attribute_columns(X, schema)
        else:
            schema, cols = read
        n = len(cols[0]) if cols else int(np.asarray(X).shape[0])
        classes, codes = encode_labels(y, n)
        prob = Problem(
            cols=cols,
            nominal=[c.kind == "nominal" for c in schema.columns],
            n_values=[len(c.values) for c in schema.columns],
            y=codes,
            n_classes=len(classes),
            min_obj=int(self.min_objects),
            cf=java_float(self.confidence),
            n_all=n,
            raising=bool(self.subtree_raising),
            do_collapse=bool(self.collapse),
        )
        return schema, classes, prob

    def fit(self, X: Any, y: Any) -> C45Classifier:
        """Grow, collapse and prune the tree on ``X`` (DataFrame or numeric array), ``y``."""
        schema, classes, prob = self._problem(X, y)
        self.schema_ = schema
        self.classes_ = classes
        self.n_features_in_ = len(schema.columns)
        if schema.from_frame:
            self.feature_names_in_ = np.asarray([str(c.name) for c in schema.columns], dtype=object)
        self.problem_ = prob
        self.tree_: PNode = fit_tree(prob)
        self.n_leaves_ = render.n_leaves(self.tree_)
        self.tree_size_ = render.n_nodes(self.tree_)
        return self

    # -- applying -------------------------------------------------------------

    def predict_proba(self, X: Any) -> np.ndarray:
        """Class distribution of the leaf each row reaches, columns in ``classes_`` order."""
        check_is_fitted(self, "tree_")
        cols = attribute_columns(X, self.schema_)
        n = len(cols[0]) if cols else len(X)
        return distributions(self.problem_, self.tree_, cols, n)

    def predict(self, X: Any) -> np.ndarray:
        """The most probable class (first in ``classes_`` order on ties, as J48)."""
        proba = self.predict_proba(X)
        return self.classes_[np.argmax(proba, axis=1)]

    def loo_proba(self, X: Any, y: Any) -> np.ndarray:
        """Exact leave-one-out: row i as predicted by this estimator fitted without row i.

        Columns follow the ``classes_`` a fit on all of ``(X, y)`` gives; a class the
        reduced training set lacks gets 0. Does not change this estimator.
        """
        from ermtrace.learners.c45.loo import loo_proba

        _, _, prob = self._problem(X, y)
        return loo_proba(prob, fixed_classes=_is_categorical(y))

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
