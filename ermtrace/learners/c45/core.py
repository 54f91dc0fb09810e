"""C4.5's parameters and encoded path without scikit-learn: what the engine fits for c45.

:class:`C45ClassifierCore` holds c45's parameters and the encoded path (fit,
prediction and leave-one-out on :class:`~ermtrace.learners.encoded.EncodedData`, no
validation; the contract of :mod:`ermtrace.learners.encoded`).
:class:`~ermtrace.learners.c45.estimator.C45Classifier` is this class plus
scikit-learn's estimator API (validation, DataFrames, ``get_params``...); the engine
fits the core itself, so an analysis with c45 does not import scikit-learn, whose
import (with the scipy.stats, joblib and sparse-matrix modules it pulls in) costs most
of a second of the command's start-up (docs/performance.md). Both run the same
methods, so their numbers are the same.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Self

import numpy as np

from ermtrace.learners._tabular import MISSING
from ermtrace.learners.c45 import missing
from ermtrace.learners.c45.kfold import kfold_proba
from ermtrace.learners.c45.loo import loo_proba
from ermtrace.learners.c45.stats import java_float
from ermtrace.learners.c45.tree import Problem, Tree, fit_tree
from ermtrace.learners.encoded import EncodedData, place_on_classes
from ermtrace.learners.plain_params import PlainParams


def attribute_matrix(data: EncodedData) -> np.ndarray:
    """``data`` as one row per attribute in schema order (nominal codes as floats; a
    missing value is NaN)."""
    schema = data.schema
    mat = np.empty((len(schema.columns), len(data)), dtype=np.float64)
    if schema.continuous:
        mat[schema.continuous] = data.continuous.T
    if schema.nominal:
        mat[schema.nominal] = np.where(data.nominal == MISSING, np.nan, data.nominal).T
    return mat


def fit_problem(prob: Problem) -> Tree | missing.WeightedTree:
    """J48's tree: the compiled kernels on complete rows, fractional instances
    (``missing.py``) when a training value is missing."""
    if missing.has_missing(prob):
        return missing.fit(missing.settings_of(prob))
    return fit_tree(prob)


def loo_problem(prob: Problem, fixed_classes: bool) -> np.ndarray:
    """Exact leave-one-out: the compiled one on complete rows, a refit per row with
    missing values (``missing.loo_proba``)."""
    if missing.has_missing(prob):
        return missing.loo_proba(missing.settings_of(prob), fixed_classes)
    return loo_proba(prob, fixed_classes=fixed_classes)


def kfold_problem(prob: Problem, folds: np.ndarray) -> np.ndarray:
    """Each row as the tree fitted without its fold predicts it: all folds in one
    compiled call on complete rows, a fit per fold (``fit_problem``, ``missing.predict``)
    when a value is missing; rows whose fold leaves fewer than two classes are 0."""
    if not missing.has_missing(prob):
        return kfold_proba(prob, folds)
    out = np.zeros((prob.n_rows, prob.n_classes))
    for k in np.unique(folds).tolist():
        held = folds == k
        present, codes = np.unique(prob.y[~held], return_inverse=True)
        if len(present) < 2:
            continue
        train = replace(
            prob, mat=prob.mat[:, ~held], y=codes.ravel(), n_classes=len(present), n_all=-1
        )  # n_all -1: the 0.3 rule on the fold's rows, as a fit on them reads it
        proba = missing.predict(fit_problem(train), prob.mat[:, held])
        out[np.ix_(np.flatnonzero(held), present)] = proba
    return out


class C45ClassifierCore(PlainParams):
    """c45's parameters and encoded path (the engine's learner for ``c45``).

    Parameters and fitted state as :class:`~ermtrace.learners.c45.estimator.C45Classifier`
    documents them; ``get_params`` and ``_get_param_names`` follow scikit-learn's
    conventions, so the engine copies and keys it as it does an estimator.
    """

    _PARAM_NAMES = ("collapse", "confidence", "min_objects", "subtree_raising")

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

    def _settings(self) -> tuple[int, float, bool, bool]:
        return (
            int(self.min_objects),
            java_float(self.confidence),
            bool(self.subtree_raising),
            bool(self.collapse),
        )

    def _problem(self, data: EncodedData, codes: np.ndarray, n_classes: int) -> Problem:
        min_obj, cf, raising, collapse = self._settings()
        schema = data.schema
        return Problem(
            mat=attribute_matrix(data),
            nominal=np.asarray([c.kind == "nominal" for c in schema.columns], dtype=np.bool_),
            n_values=np.asarray([len(c.values) for c in schema.columns], dtype=np.int64),
            y=np.ascontiguousarray(codes, dtype=np.int64),
            n_classes=n_classes,
            min_obj=min_obj,
            cf=cf,
            raising=raising,
            do_collapse=collapse,
        )

    def _fit_codes(self, data: EncodedData, codes: np.ndarray, n_classes: int) -> None:
        """Grow, collapse and prune on arrays (class codes over ``n_classes`` classes)."""
        self.schema_ = data.schema
        self.n_features_in_ = len(data.schema.columns)
        self.tree_: Tree | missing.WeightedTree = fit_problem(self._problem(data, codes, n_classes))
        self.n_leaves_ = self.tree_.n_leaves
        self.tree_size_ = self.tree_.size

    def fit_encoded(self, data: EncodedData, y: np.ndarray, n_classes: int) -> Self:
        """Fit on arrays; class codes ``y`` over ``n_classes`` problem classes (the tree
        knows only the classes present, as a fit on ``classes[y]`` would)."""
        present, codes = np.unique(y, return_inverse=True)
        self._fit_codes(data, codes.ravel(), len(present))
        self.classes_ = present
        self.class_codes_ = present
        self.n_codes_ = int(n_classes)
        return self

    def predict_proba_encoded(self, data: EncodedData) -> np.ndarray:
        """Leaf distributions of the rows of ``data``, columns on all ``n_codes_`` codes."""
        proba = missing.predict(self.tree_, attribute_matrix(data))
        return place_on_classes(proba, self.class_codes_, self.n_codes_)

    def loo_proba_encoded(self, data: EncodedData, y: np.ndarray, n_classes: int) -> np.ndarray:
        """Exact leave-one-out on arrays, columns on all ``n_classes`` codes (a class a
        fold lacks, or ``y`` lacks, gets 0)."""
        present, codes = np.unique(y, return_inverse=True)
        prob = self._problem(data, codes.ravel(), len(present))
        return place_on_classes(loo_problem(prob, fixed_classes=False), present, int(n_classes))

    def kfold_proba_encoded(
        self, data: EncodedData, y: np.ndarray, n_classes: int, folds: np.ndarray
    ) -> np.ndarray:
        """Row r as predicted by ``fit_encoded`` on the rows of the other folds (fold ids
        ``folds``), columns on all ``n_classes`` codes, all folds in one kernel call
        (``kfold.py``); rows whose other folds hold fewer than two classes are 0 (the
        engine's degenerate-set rules decide those)."""
        codes = np.ascontiguousarray(y, dtype=np.int64)
        return kfold_problem(self._problem(data, codes, int(n_classes)), folds)
