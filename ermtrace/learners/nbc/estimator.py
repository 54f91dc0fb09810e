"""``LoessNaiveBayes``: naive Bayes with LOESS for continuous attributes, the paper's "nbc".

Orange 2's naive Bayes as ``docs/learners.md`` describes it: the prior is the
relative class frequency; a nominal attribute contributes P(c | value) (relative class
frequency among the training examples with that value; a value never seen in training
is skipped); a continuous one contributes the LOESS curve of
:mod:`ermtrace.learners.nbc.loess`. The posterior is the prior times, for every attribute,
P(c | a_i) / P(c) (a zero prior divides by 1), normalised; if that product is zero for
every class the posterior is uniform over the classes seen in training.

Missing values (NaN, None) are left out, as Orange's naive Bayes leaves them out: an
attribute's P(c | a) is estimated from the rows where it is known (a LOESS window is
a share of those rows), and a row missing it gets no factor for it; the prior counts
every row. ``loo_proba`` stays exact with them.

:meth:`LoessNaiveBayes.loo_proba` gives leave-one-out predictions equal (to 1e-12) to
refitting without each example, in time linear in the number of examples.

The engine's encoded path (:mod:`ermtrace.learners.encoded`): ``fit_encoded``,
``predict_proba_encoded`` and ``loo_proba_encoded`` run the same arithmetic on arrays,
without validation; the DataFrame methods validate once and call the same code. That
path and its compiled kernels live in :mod:`ermtrace.learners.nbc.core`, which does not
import scikit-learn: the engine fits the core itself.
"""

from __future__ import annotations

from numbers import Integral, Real
from typing import Any, ClassVar

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin, clone
from sklearn.utils._param_validation import Interval
from sklearn.utils.validation import check_is_fitted

from ermtrace.learners._tabular import (
    TablePredictions,
    infer_schema,
    validated_labels,
    validated_table,
)
from ermtrace.learners.encoded import EncodedData
from ermtrace.learners.nbc.core import LoessNaiveBayesCore
from ermtrace.learners.nbc.loess import LoessCurve


class LoessNaiveBayes(TablePredictions, ClassifierMixin, BaseEstimator, LoessNaiveBayesCore):
    """Naive Bayes with LOESS for continuous attributes (Orange 2, as the paper ran it).

    A scikit-learn classifier: :class:`~ermtrace.learners.nbc.core.LoessNaiveBayesCore`
    (the parameters and the encoded path) with validation and the DataFrame API.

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

    def __sklearn_tags__(self) -> Any:
        tags = super().__sklearn_tags__()
        tags.input_tags.allow_nan = True  # a missing value is left out of the product
        return tags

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

    # -- leave-one-out -------------------------------------------------------------

    def loo_proba(self, X: Any, y: Any) -> np.ndarray:
        """Leave-one-out class probabilities, exact to rounding (1e-12), without n refits.

        Row i equals ``clone(self).fit(X without row i, y without row i)
        .predict_proba(row i)`` with columns on the ``classes_`` of the full fit (0 for
        a class absent once row i is gone). Counts lose row i's contribution; each
        continuous attribute's curve is evaluated only at the one or two evaluation
        points of the reduced data that bracket row i's value, from window sums shared
        by all rows minus row i's term (:func:`ermtrace.learners.nbc.loess.loo_curve_values`)
        with the window size for n - 1 examples. Cost linear in n per continuous
        attribute, against O(n^2) for n refits. Does not modify the estimator.
        """
        data, classes, codes = clone(self)._prepare(X, y)  # the clone takes n_features_in_
        if len(data) < 2:
            raise ValueError("leave-one-out needs at least 2 examples")
        return self._loo_model(data, codes, len(classes))
