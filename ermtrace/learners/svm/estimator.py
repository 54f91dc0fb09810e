"""``PaperSVM``: libsvm C-SVC with Orange 2's preprocessing and Platt scaling (the paper's "svm").

As ``docs/learners.md`` describes Orange 2's SVMLearner with the paper's
overrides: C-SVC, C = 100, polynomial kernel (gamma <x, y> + coef0)^degree with degree 3,
coef0 1 and gamma 1/k (k = input columns after nominal expansion); continuous columns
scaled to [0, 1] by the training min and max (zero span counts as 1; test values are
not clipped); a nominal attribute with more than two values becomes one 0/1 column per
value, a binary (or single-valued) one a single 0/1 column. libsvm is scikit-learn's
(``sklearn.svm.SVC``, eps 1e-3, shrinking on), called through
:class:`ermtrace.learners.svm.libsvm.CSVC`, which makes ``SVC``'s own libsvm calls
without its input validation (the same model bit for bit, several times faster on
ERM's small learning sets).

Probabilities follow libsvm's own ``-b 1`` procedure, reimplemented here on top of
``SVC`` because ``SVC(probability=True)`` is deprecated in scikit-learn 1.9 and
``CalibratedClassifierCV`` (stratified folds, one-vs-rest sigmoids) would be a
different model and fails on the tiny learning sets ERM sees: for every pair of
classes, decision values from a 5-fold cross-validation on a seeded random
permutation (libsvm's fold layout and its rule for folds whose training part has one
class), a sigmoid fitted by libsvm's Newton method (Lin, Lin & Weng 2007, with Platt's
prior-corrected targets), pairwise probabilities clipped to [1e-7, 1 - 1e-7] and, for
more than two classes, coupled by libsvm's ``multiclass_probability``. The only
departure from libsvm is the random generator of the permutation (numpy's, from
``random_state``), so results are deterministic for a seed but not bit-equal to a
given libsvm binary.

Leave-one-out (:meth:`PaperSVM.loo_proba`): ``loo="exact"`` (default) refits without
each row with the same seed, so it equals the literal refit; ``loo="reuse_sv"`` is a
documented approximation that reuses the full model where it can (see its docstring).
Both refit on arrays (the encoded path of :mod:`ermtrace.learners.encoded`), not on
DataFrames: ``fit_encoded``, ``predict_proba_encoded`` and ``loo_proba_encoded`` run
without validation, and the DataFrame methods validate once and call them.
"""

from __future__ import annotations

from itertools import combinations
from numbers import Integral, Real
from typing import Any, ClassVar, Literal

import numpy as np
import sklearn
from sklearn.base import BaseEstimator, ClassifierMixin, clone
from sklearn.utils._param_validation import Interval, StrOptions
from sklearn.utils.validation import check_is_fitted

from ermtrace.learners._tabular import (
    TablePredictions,
    infer_schema,
    take_labels,
    take_rows,
    validated_labels,
    validated_table,
)
from ermtrace.learners.encoded import EncodedData
from ermtrace.learners.svm.core import (
    MIN_PROB,
    Expansion,
    multiclass_probability,
    sigmoid_predict,
    sigmoid_train,
)
from ermtrace.learners.svm.libsvm import CSVC


def _no_checks() -> Any:
    """scikit-learn's input and parameter checks off (the encoded path: inputs are valid)."""
    return sklearn.config_context(assume_finite=True, skip_parameter_validation=True)


class PaperSVM(TablePredictions, ClassifierMixin, BaseEstimator):
    """C-SVC with a cubic polynomial kernel and Platt probabilities, as the paper ran it.

    Parameters
    ----------
    C, degree, coef0 : the paper's overrides (100, 3, 1).
    gamma : float or None, default None
        None means 1 / k, k the number of columns after nominal expansion (Orange).
    tol : float, default 1e-3
        libsvm's stopping tolerance (eps).
    shrinking : bool, default True
    probability_folds : int, default 5
        Folds of the internal cross-validation that fits the Platt sigmoids.
    random_state : int, default 0
        Seed of the cross-validation permutation; fits are deterministic for a seed.
    cache_size : float, default 200
        libsvm kernel cache in MB (speed only).
    loo : {"exact", "reuse_sv"}, default "exact"
        Leave-one-out method of :meth:`loo_proba`.
    max_iter : int or None, default None
        Bound on libsvm's SMO iterations per training: None is the reference libsvm's
        max(10^7, 100 l) for l rows, -1 none (``SVC``'s default, under which some
        problems never finish). A training that reaches it warns (``ConvergenceWarning``);
        ``n_iter_`` holds the full model's iterations per class pair, as ``SVC``'s does.
    """

    _parameter_constraints: ClassVar[dict] = {
        "C": [Interval(Real, 0.0, None, closed="neither")],
        "degree": [Interval(Integral, 0, None, closed="left")],
        "coef0": [Interval(Real, None, None, closed="neither")],
        "gamma": [Interval(Real, 0.0, None, closed="neither"), None],
        "tol": [Interval(Real, 0.0, None, closed="neither")],
        "shrinking": ["boolean"],
        "probability_folds": [Interval(Integral, 2, None, closed="left")],
        "random_state": [Interval(Integral, 0, None, closed="left"), None],
        "cache_size": [Interval(Real, 0.0, None, closed="neither")],
        "loo": [StrOptions({"exact", "reuse_sv"})],
        "max_iter": [Interval(Integral, -1, None, closed="left"), None],
    }

    def __init__(
        self,
        C: float = 100.0,
        degree: int = 3,
        coef0: float = 1.0,
        gamma: float | None = None,
        tol: float = 1e-3,
        shrinking: bool = True,
        probability_folds: int = 5,
        random_state: int | None = 0,
        cache_size: float = 200.0,
        loo: Literal["exact", "reuse_sv"] = "exact",
        max_iter: int | None = None,
    ) -> None:
        self.C = C
        self.degree = degree
        self.coef0 = coef0
        self.gamma = gamma
        self.tol = tol
        self.shrinking = shrinking
        self.probability_folds = probability_folds
        self.random_state = random_state
        self.cache_size = cache_size
        self.loo = loo
        self.max_iter = max_iter

    # -- fitting -----------------------------------------------------------------

    def _svc_params(self) -> dict[str, Any]:
        """The C-SVC's parameters, as ``CSVC`` and ``sklearn.svm.SVC`` both take them."""
        return dict(
            C=float(self.C),
            kernel="poly",
            degree=int(self.degree),
            gamma=self.gamma_,
            coef0=float(self.coef0),
            tol=float(self.tol),
            shrinking=bool(self.shrinking),
            cache_size=float(self.cache_size),
        )

    def _svc(self) -> CSVC:
        """libsvm's C-SVC as ``SVC(**self._svc_params(), decision_function_shape="ovo")``
        would train it."""
        return CSVC(**self._svc_params(), max_iter=self.max_iter)

    def fit(self, X: Any, y: Any) -> PaperSVM:
        """Fit on a DataFrame (numeric columns continuous, others nominal) or numeric array."""
        self._validate_params()
        X = validated_table(self, X, reset=True)
        schema = infer_schema(X)
        data = EncodedData.from_frame(X, schema)
        classes, codes = validated_labels(self, y, len(data))
        if not schema.columns:
            raise ValueError("the SVM needs at least one attribute column")
        self.classes_ = classes
        self._fit_model(data, codes)
        return self

    def fit_encoded(self, data: EncodedData, y: np.ndarray, n_classes: int) -> PaperSVM:
        """Fit on encoded rows and class codes in ``[0, n_classes)``, without validation.

        ``classes_`` become the codes ``0..n_classes-1``; a class absent from ``y`` gets
        probability 0, exactly as a fit on ``classes[y]`` placed on all classes.
        """
        self.classes_ = np.arange(n_classes)
        with _no_checks():
            self._fit_model(data, y)
        return self

    def _fit_model(self, data: EncodedData, codes: np.ndarray) -> None:
        """The fit on validated arrays; ``classes_`` is set, ``codes`` index it."""
        schema = data.schema
        self.schema_ = schema
        self.class_counts_ = np.bincount(codes, minlength=len(self.classes_))
        self.present_ = np.flatnonzero(self.class_counts_ > 0)
        self.expansion_ = Expansion(schema, data)
        self.n_columns_ = self.expansion_.n_columns
        self.gamma_ = float(self.gamma) if self.gamma is not None else 1.0 / self.n_columns_
        self.n_features_in_ = len(schema.columns)
        if schema.from_frame and all(isinstance(c, str) for c in schema.names):
            self.feature_names_in_ = np.asarray(schema.names, dtype=object)
        elif hasattr(self, "feature_names_in_"):
            del self.feature_names_in_
        self._fit_arrays(self.expansion_.transform(data), codes)

    def _fit_arrays(self, Z: np.ndarray, codes: np.ndarray) -> None:
        self.pairs_: list[tuple[int, int]] = list(combinations(self.present_.tolist(), 2))
        if len(self.present_) < 2:
            self.svc_ = None
            self.n_iter_ = np.ones(0, dtype=np.int32)
            self.prob_a_ = np.zeros(0)
            self.prob_b_ = np.zeros(0)
            return
        self.svc_ = self._svc().fit(Z, codes)
        self.n_iter_ = self.svc_.n_iter_
        rng = np.random.default_rng(self.random_state)
        a_list, b_list = [], []
        for ci, cj in self.pairs_:
            rows = np.flatnonzero((codes == ci) | (codes == cj))
            labels = np.where(codes[rows] == ci, 1, -1)
            dec = self._cv_decision_values(Z[rows], labels, rng)
            a, b = sigmoid_train(dec, labels)
            a_list.append(a)
            b_list.append(b)
        self.prob_a_ = np.array(a_list)
        self.prob_b_ = np.array(b_list)

    def _cv_decision_values(
        self, Z: np.ndarray, labels: np.ndarray, rng: np.random.Generator
    ) -> np.ndarray:
        """Out-of-fold decision values (positive favours label +1), libsvm's fold layout."""
        n = len(labels)
        folds = int(self.probability_folds)
        perm = rng.permutation(n)
        dec = np.zeros(n)
        for f in range(folds):
            begin, end = f * n // folds, (f + 1) * n // folds
            test = perm[begin:end]
            if len(test) == 0:
                continue
            train = np.concatenate([perm[:begin], perm[end:]])
            lab = labels[train]
            n_pos = int((lab > 0).sum())
            n_neg = len(lab) - n_pos
            if n_pos == 0 and n_neg == 0:
                dec[test] = 0.0
            elif n_neg == 0:
                dec[test] = 1.0
            elif n_pos == 0:
                dec[test] = -1.0
            else:
                model = self._svc().fit(Z[train], lab)
                dec[test] = model.decision_function(Z[test])
        return dec

    # -- prediction --------------------------------------------------------------

    def _pairwise_decisions(self, Z: np.ndarray) -> np.ndarray:
        """(n, n_pairs) decision values, positive favouring the pair's first class."""
        assert self.svc_ is not None, "a one-class model has no pairwise decisions"
        dec = self.svc_.decision_function(Z)
        if dec.ndim == 1:  # binary: scikit-learn's sign favours the second class
            return -dec[:, None]
        return dec

    def _proba_from_decisions(self, dec: np.ndarray) -> np.ndarray:
        n = dec.shape[0]
        out = np.zeros((n, len(self.classes_)))
        present = self.present_
        if len(present) == 1:
            out[:, present[0]] = 1.0
            return out
        r = np.clip(sigmoid_predict(dec, self.prob_a_, self.prob_b_), MIN_PROB, 1 - MIN_PROB)
        if len(present) == 2:
            out[:, present[0]] = r[:, 0]
            out[:, present[1]] = 1.0 - r[:, 0]
            return out
        position = {c: k for k, c in enumerate(present.tolist())}
        for row in range(n):
            pair_r = np.zeros((len(present), len(present)))
            for p, (ci, cj) in enumerate(self.pairs_):
                pair_r[position[ci], position[cj]] = r[row, p]
                pair_r[position[cj], position[ci]] = 1.0 - r[row, p]
            out[row, present] = multiclass_probability(pair_r)
        return out

    def _transform(self, X: Any) -> np.ndarray:
        X = validated_table(self, X, reset=False)
        return self.expansion_.transform(EncodedData.from_frame(X, self.schema_))

    def predict_proba_encoded(self, data: EncodedData) -> np.ndarray:
        """Platt-scaled probabilities of encoded rows, columns on all of ``classes_``."""
        Z = self.expansion_.transform(data)
        if self.svc_ is None:
            return self._proba_from_decisions(np.zeros((Z.shape[0], 0)))
        with _no_checks():
            return self._proba_from_decisions(self._pairwise_decisions(Z))

    def pairwise_decision_function(self, X: Any) -> np.ndarray:
        """libsvm's pairwise decision values (n, n_pairs), positive favouring the first
        class of each pair in ``pairs_`` (for two classes: ``classes_[present_[0]]``).

        Not scikit-learn's ``decision_function`` (whose binary sign favours
        ``classes_[1]`` and whose columns are per class): the model predicts from the
        Platt-coupled probabilities, which these values feed.
        """
        check_is_fitted(self, "classes_")
        Z = self._transform(X)
        if self.svc_ is None:
            return np.zeros((Z.shape[0], 0))
        return self._pairwise_decisions(Z)

    # -- leave-one-out -------------------------------------------------------------

    def loo_proba(self, X: Any, y: Any) -> np.ndarray:
        """Leave-one-out probabilities, columns on the full fit's ``classes_``.

        ``loo="exact"``: row i is ``clone(self).fit(X without i, y without i)
        .predict_proba(row i)`` with the same seed, literally (cost: n refits, each
        ``probability_folds + 1`` SVC trainings per class pair).

        ``loo="reuse_sv"`` (approximate, opt-in): rows whose removal changes the
        preprocessing or the class set (the only example of its class, the unique
        minimum or maximum of a continuous column, the only holder of a string value)
        are refitted exactly as above. For the others, the scaling, k and gamma are
        provably those of the full fit; a support vector of the full model gets an
        SVC retrained without it (its decision values then equal the refit's
        exactly), any other row the full model's decision values (equal to the
        refit's up to libsvm's tolerance, as a non-support vector does not constrain
        the solution); both then use the full fit's Platt sigmoids instead of
        sigmoids re-fitted by a new internal cross-validation, which is the
        approximation. Cost: about one SVC training per support vector. Does not
        modify the estimator.
        """
        est = clone(self)
        est._validate_params()
        X = validated_table(est, X, reset=True)
        data = EncodedData.from_frame(X, infer_schema(X))
        classes, codes = validated_labels(est, y, len(data))
        if not data.schema.columns:
            raise ValueError("the SVM needs at least one attribute column")
        if len(data) < 2:
            raise ValueError("leave-one-out needs at least 2 examples")
        # a string column's values (so its expansion) follow the rows: refit frames then
        if not data.stable:
            return est._loo_arrays(data, codes, classes, (X, y))
        with _no_checks():  # validated above; the refits see only valid arrays
            return est._loo_arrays(data, codes, classes)

    def loo_proba_encoded(self, data: EncodedData, y: np.ndarray, n_classes: int) -> np.ndarray:
        """:meth:`loo_proba` on encoded rows (``data.stable``) and class codes, columns on
        ``n_classes``; refits on arrays, without validation. Does not modify the estimator."""
        with _no_checks():
            return clone(self)._loo_arrays(data, y, np.arange(n_classes))

    def _loo_arrays(
        self,
        data: EncodedData,
        codes: np.ndarray,
        classes: np.ndarray,
        frames: tuple[Any, Any] | None = None,
    ) -> np.ndarray:
        """Leave-one-out on a private clone: refits of :meth:`_fit_model` on row subsets
        (of the original ``frames`` (X, y) instead when given)."""
        n = len(data)
        if self.loo == "exact":
            return self._refit_rows(data, codes, classes, np.arange(n), frames)
        self.classes_ = classes
        self._fit_model(data, codes)
        out = np.zeros((n, len(classes)))
        structural = self._structural_rows(data, codes)
        if structural.any():
            rows = np.flatnonzero(structural)
            out[rows] = self._refit_rows(data, codes, classes, rows, frames)
        rest = ~structural
        if not rest.any():
            return out
        if self.svc_ is None:  # one class: every reduced fit predicts it
            out[rest] = self._proba_from_decisions(np.zeros((int(rest.sum()), 0)))
            return out
        Z = self.expansion_.transform(data)
        support = np.zeros(n, dtype=bool)
        support[self.svc_.support_] = True
        reuse = rest & ~support
        if reuse.any():
            out[reuse] = self._proba_from_decisions(self._pairwise_decisions(Z[reuse]))
        full_svc = self.svc_
        try:  # self is a private clone; svc_ is swapped per retrained row
            for i in np.flatnonzero(rest & support):
                keep = np.delete(np.arange(n), i)
                self.svc_ = self._svc().fit(Z[keep], codes[keep])
                out[i] = self._proba_from_decisions(self._pairwise_decisions(Z[i : i + 1]))[0]
        finally:
            self.svc_ = full_svc
        return out

    def _refit_rows(
        self,
        data: EncodedData,
        codes: np.ndarray,
        classes: np.ndarray,
        rows: np.ndarray,
        frames: tuple[Any, Any] | None = None,
    ) -> np.ndarray:
        """Row r: a fresh fit without ``rows[r]`` (same seed) applied to it, on ``classes``."""
        n = len(data)
        out = np.zeros((len(rows), len(classes)))
        for r, i in enumerate(rows):
            keep = np.delete(np.arange(n), i)
            model = clone(self)
            if frames is None:
                model.classes_ = classes
                model._fit_model(data.take(keep), codes[keep])
                out[r] = model.predict_proba_encoded(data.take([i]))[0]
                continue
            X, y = frames
            model.fit(take_rows(X, keep), take_labels(y, keep))
            proba = model.predict_proba(take_rows(X, [i]))[0]
            column = {c: k for k, c in enumerate(classes.tolist())}
            out[r, [column[c] for c in model.classes_.tolist()]] = proba
        return out

    def _structural_rows(self, enc: EncodedData, codes: np.ndarray) -> np.ndarray:
        """Rows whose removal changes the class set, the scaling or the expansion."""
        flag = self.class_counts_[codes] == 1
        for j in range(enc.continuous.shape[1]):
            col = enc.continuous[:, j]
            for extreme in (col.min(), col.max()):
                hits = col == extreme
                if hits.sum() == 1:
                    flag |= hits
        for j, i in enumerate(self.schema_.nominal):
            if not self.schema_.columns[i].fixed_values:
                _, inverse, counts = np.unique(
                    enc.nominal[:, j], return_inverse=True, return_counts=True
                )
                flag |= counts[inverse.ravel()] == 1
        return flag
