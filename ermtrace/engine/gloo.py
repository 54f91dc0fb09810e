"""Generalized leave-one-out (GLOO), exactly as defined in the spec.

``GLOO(A, learn, test)``: for every example x of ``test``, build ``A(learn \\ {x})``
(x removed by identity; if x is not in ``learn`` the model is ``A(learn)``) and take
the prediction error ``e(M, x) = 1 - P_M(class(x) | x)``. A class the model never
saw has probability 0.

Degenerate training sets are handled here, the same for every learner (spec,
**choice**): a single-class training set gives a model predicting that class with
probability 1; an empty one gives the uniform distribution over the problem's
classes. So estimators that refuse single-class data still work.

How it is computed:

- **Generic path**: refit per left-out example (``clone`` + ``fit``), exactly the
  definition. For a :class:`~ermtrace.learners.sklearn_adapter.SklearnAdapter`
  whose nominal columns are Categoricals, attributes are one-hot encoded once and
  the wrapped estimator is refitted on row subsets of that array; because the
  encoding is row-wise with categories fixed by the dtype, this equals refitting
  the adapter on each reduced DataFrame.
- **Fast path**: a learner with ``loo_proba(X, y)`` (exact leave-one-out
  probabilities, columns on the classes ``fit(X, y)`` gives, i.e. ``np.unique(y)``)
  is used for plain leave-one-out. Rows whose reduced set has a single class are
  set by the rule above whatever the learner returns.
- **K-fold option** (``KFoldCV(k, seed)``, CLI ``--gloo-folds K``, off by
  default): "generalized K-fold CV", an *approximation* of GLOO. Each original
  object's examples get fold ids ``0..k-1`` (balanced, shuffled with a generator
  seeded by ``(seed, crc32(object_id))``); a merged set's examples keep their fold
  ids. For x in ``learn`` the model is ``A(learn \\ fold(x))``; for x not in
  ``learn`` it is ``A(learn)``. k refits instead of |learn|; a learner with
  ``kfold_proba_encoded`` (c45) makes all k in one call, the same numbers.
"""

from __future__ import annotations

import contextlib
import sys
import zlib
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from ermtrace.learners.encoded import EncodedData, supports_encoded

# scikit-learn and the adapter are imported only for learners that need them: an
# analysis with nbc or c45 fits LoessNaiveBayesCore or C45ClassifierCore and never
# pays scikit-learn's import (most of a second; docs/performance.md).
_ADAPTER = "ermtrace.learners.sklearn_adapter"

TOLERANCE = 1e-9
"""Tolerance of the criteria comparisons (spec: ``a >= b - 1e-9``)."""
ZERO = 1e-12
"""Below this a standard deviation counts as zero (spec's zero-variance rule)."""


class ConstantModel:
    """A fitted model that returns the same distribution for every example.

    Used for single-class (that class with probability 1) and empty (uniform over
    the problem's classes) training sets.
    """

    def __init__(
        self, classes: Sequence[Any] | np.ndarray, proba: Sequence[float] | np.ndarray
    ) -> None:
        self.classes_ = np.asarray(list(classes), dtype=object)
        self.proba_ = np.asarray(proba, dtype=np.float64)

    def predict_proba(self, X: Any) -> np.ndarray:
        return np.tile(self.proba_, (len(X), 1))

    def predict(self, X: Any) -> np.ndarray:
        return np.repeat(self.classes_[int(np.argmax(self.proba_))], len(X))

    def __repr__(self) -> str:
        dist = ", ".join(f"{c}: {p:g}" for c, p in zip(self.classes_, self.proba_, strict=True))
        return f"ConstantModel({{{dist}}})"


class EncodedModel:
    """A learner fitted on encoded rows (``fit_encoded``), as a user-facing model.

    ``predict_proba_encoded`` gives probabilities on all the problem's classes (the
    engine's scoring path); ``predict_proba``/``predict`` take an attribute DataFrame
    like the learning sets' (encoded and validated on the fitted schema), so the
    model behaves like one fitted with ``fit(X, y)``, with ``classes_`` the
    problem's classes.
    """

    def __init__(self, model: Any, schema: Any, classes: Sequence[Any] | np.ndarray) -> None:
        self.model = model
        self.schema = schema
        self.classes_ = np.asarray(list(classes), dtype=object)

    def predict_proba_encoded(self, data: EncodedData) -> np.ndarray:
        return np.asarray(self.model.predict_proba_encoded(data), dtype=np.float64)

    def predict_proba(self, X: Any) -> np.ndarray:
        return self.predict_proba_encoded(EncodedData.from_frame(X, self.schema))

    def predict(self, X: Any) -> np.ndarray:
        return self.classes_[np.argmax(self.predict_proba(X), axis=1)]

    def __repr__(self) -> str:
        return repr(self.model)


@dataclass(frozen=True)
class KFoldCV:
    """Generalized K-fold CV (approximation of GLOO, see module doc)."""

    k: int
    seed: int = 0

    def __post_init__(self) -> None:
        if self.k < 2:
            raise ValueError(f"K-fold GLOO needs k >= 2, got {self.k}")

    def folds(self, object_id: str, n: int) -> np.ndarray:
        rng = np.random.default_rng([int(self.seed), zlib.crc32(str(object_id).encode("utf-8"))])
        f = np.arange(n, dtype=np.int64) % self.k
        rng.shuffle(f)
        return f

    def describe(self) -> str:
        return f"{self.k}-fold (seed {self.seed})"


_PLAIN_VALUES = (bool, int, float, str, type(None))


def _fresh_copier(estimator: Any) -> Any:
    """A function returning what ``clone(estimator)`` returns, without its per-call
    parameter introspection (two ``inspect.signature`` calls, 20-200 us: as much as
    a small fit), for the engine's thousands of fits. Only for estimators whose
    parameters are plain values (clone deep-copies those: the same values) and
    that keep scikit-learn's own cloning, or for learners outside scikit-learn with its
    ``get_params`` (``LoessNaiveBayesCore``, ``C45ClassifierCore``; ``clone`` does the
    same for them); None
    otherwise (use ``clone``)."""
    own = getattr(type(estimator), "__sklearn_clone__", None)
    if own is not None:
        from sklearn.base import BaseEstimator

        if own is not BaseEstimator.__sklearn_clone__:
            return None
    elif not callable(getattr(estimator, "get_params", None)):
        return None
    params = estimator.get_params(deep=False)
    if not all(type(v) in _PLAIN_VALUES for v in params.values()):
        return None
    klass = type(estimator)
    return lambda: klass(**params)


def _fast_sklearn() -> contextlib.AbstractContextManager[Any]:
    """scikit-learn's checks off (nothing to turn off when it was never imported)."""
    sklearn = sys.modules.get("sklearn")
    if sklearn is None:
        return contextlib.nullcontext()
    return sklearn.config_context(assume_finite=True, skip_parameter_validation=True)


def _clone(estimator: Any) -> Any:
    from sklearn.base import clone

    return clone(estimator)


def _is_adapter(estimator: Any) -> bool:
    """Whether ``estimator`` is a ``SklearnAdapter`` (none exists before its module loads)."""
    module = sys.modules.get(_ADAPTER)
    return module is not None and isinstance(estimator, module.SklearnAdapter)


def take_rows(Z: Any, rows: np.ndarray) -> Any:
    if isinstance(Z, EncodedData):
        return Z.take(rows)
    return Z.iloc[rows] if isinstance(Z, pd.DataFrame) else Z[rows]


def concat_rows(parts: Sequence[Any]) -> Any:
    if len(parts) == 1:
        return parts[0]
    if isinstance(parts[0], EncodedData):
        return EncodedData.concat(parts)
    if isinstance(parts[0], pd.DataFrame):
        return pd.concat(parts, ignore_index=True)
    return np.concatenate(parts, axis=0)


class Runtime:
    """How the engine fits and applies one learner for one problem (its classes).

    The data a fit takes is either an :class:`EncodedData` (the encoded path: when
    the learner ``supports_encoded`` and the learning sets are encoded, see
    :meth:`data_of`; no DataFrame and no validation per fit) or what ``prepare``
    makes of an attribute DataFrame (one-hot array for adapters, the DataFrame
    itself otherwise; the reference path, and the one for plain estimators).
    ``fit`` applies the degenerate-set rules; ``errors`` computes
    ``1 - P(class(x) | x)`` on the problem's classes; ``wrap`` returns a
    user-facing model that takes DataFrames.
    """

    def __init__(self, estimator: Any, classes: Sequence[Any]) -> None:
        if len(classes) == 0:
            raise ValueError("the problem has no classes (no labelled example)")
        self.estimator = estimator
        self.classes = np.asarray(list(classes), dtype=object)
        self._class_index = {c: k for k, c in enumerate(self.classes)}
        self._adapter = _is_adapter(estimator)
        self.native = supports_encoded(estimator)
        """The learner has the encoded path (``fit_encoded`` and friends)."""
        self._fresh = _fresh_copier(estimator) if self.native else None
        self.fits = 0  # number of real (non-constant) fits, for benchmarks and tests
        self.fast_loo_calls = 0

    # data
    def encodes(self, X: pd.DataFrame) -> bool:
        if not (self._adapter and isinstance(X, pd.DataFrame)):
            return False
        from ermtrace.learners.sklearn_adapter import is_stably_encodable

        return is_stably_encodable(X)

    def prepare(self, X: pd.DataFrame) -> Any:
        if self.encodes(X):
            from ermtrace.learners.sklearn_adapter import encode, encoding_spec

            return encode(X, encoding_spec(X))
        return X

    def use_encoded(self, sets: Any) -> bool:
        """Whether fits on these :class:`~ermtrace.learningsets.LearningSets` take the
        encoded path (and, if so, encode them: once, cached on the sets)."""
        return self.native and sets.encode()

    def data_of(self, s: Any, encoded: bool) -> Any:
        """What fits take for learning set ``s``: its arrays, or ``prepare(s.X)``."""
        return s.data if encoded else self.prepare(s.X)

    def labels_of(self, s: Any, encoded: bool) -> np.ndarray:
        """Class indices of ``s``'s labels on the problem's classes."""
        return s.codes(self.classes) if encoded else self.class_index(s.y)

    def class_index(self, y: np.ndarray) -> np.ndarray:
        try:
            return np.fromiter((self._class_index[v] for v in y), dtype=np.intp, count=len(y))
        except KeyError as exc:
            raise ValueError(
                f"label {exc.args[0]!r} is not one of the problem's classes {list(self.classes)}"
            ) from None

    # models
    def _target(self, Z: Any) -> Any:
        """The estimator that fits ``Z``: the adapter's inner one for encoded arrays."""
        if self._adapter and not isinstance(Z, pd.DataFrame):
            return self.estimator.estimator
        return self.estimator

    def fit(self, Z: Any, y: np.ndarray, yi: np.ndarray | None = None) -> Any:
        """``A(set)`` with the degenerate-set rules; ``yi`` (class indices) if known."""
        n = len(y)
        if n == 0:
            return ConstantModel(self.classes, np.full(len(self.classes), 1.0 / len(self.classes)))
        if yi is None:
            yi = self.class_index(y)
        if yi.min() == yi.max():
            return ConstantModel([y[0]], [1.0])
        self.fits += 1
        if isinstance(Z, EncodedData):
            fresh = self._fresh() if self._fresh is not None else _clone(self.estimator)
            fitted = fresh.fit_encoded(Z, yi, len(self.classes))
            return EncodedModel(fitted, Z.schema, self.classes)
        return _clone(self._target(Z)).fit(Z, y)

    def proba(self, model: Any, Z: Any) -> np.ndarray:
        """Probabilities on the problem's classes (a class the model lacks: 0)."""
        n = len(Z)
        if isinstance(model, EncodedModel):
            return (
                model.predict_proba_encoded(Z)
                if isinstance(Z, EncodedData)
                else model.predict_proba(Z)
            )
        P = np.asarray(model.predict_proba(Z), dtype=np.float64)
        cols = list(model.classes_)
        if len(cols) == len(self.classes) and all(
            a == b for a, b in zip(cols, self.classes, strict=True)
        ):
            return P
        out = np.zeros((n, len(self.classes)), dtype=np.float64)
        for k, c in enumerate(cols):
            pos = self._class_index.get(c)
            if pos is not None:
                out[:, pos] = P[:, k]
        return out

    def errors(self, model: Any, Z: Any, yi: np.ndarray) -> np.ndarray:
        if len(yi) == 0:
            return np.zeros(0, dtype=np.float64)
        P = self.proba(model, Z)
        return 1.0 - P[np.arange(len(yi)), yi]

    def wrap(self, model: Any, X_like: pd.DataFrame) -> Any:
        if not self._adapter:
            return model
        from ermtrace.learners.sklearn_adapter import SklearnAdapter

        if not isinstance(model, ConstantModel | SklearnAdapter | EncodedModel):
            return SklearnAdapter.from_fitted(self.estimator, model, X_like)
        return model

    # leave-one-out / K-fold on one set
    def loo_errors(
        self, Z: Any, y: np.ndarray, yi: np.ndarray, folds: np.ndarray | None = None
    ) -> np.ndarray:
        """Errors of ``A(set \\ {x})`` (or ``A(set \\ fold(x))``) on every x of the set."""
        n = len(y)
        C = len(self.classes)
        if n == 0:
            return np.zeros(0, dtype=np.float64)
        counts = np.bincount(yi, minlength=C)
        present = np.flatnonzero(counts)
        if len(present) == 1 and folds is None:
            # every reduced set has only x's class (or is empty when n == 1)
            return np.full(n, 0.0 if n > 1 else 1.0 - 1.0 / C)
        if folds is None and isinstance(Z, EncodedData):
            if n > 1:
                self.fast_loo_calls += 1
                P = self.estimator.loo_proba_encoded(Z, yi, C)
                e = 1.0 - P[np.arange(n), yi]
                if len(present) == 2:
                    # x alone in its class: the reduced set has the other class only
                    e[counts[yi] == 1] = 1.0
                return e
            folds = np.arange(n)
        if folds is None:
            target = self._target(Z)
            fast = getattr(target, "loo_proba", None)
            if fast is not None and n > 1:
                self.fast_loo_calls += 1
                P = np.asarray(fast(Z, y), dtype=np.float64)
                classes = np.unique(y)
                e = np.empty(n, dtype=np.float64)
                for k, c in enumerate(classes):
                    rows = np.flatnonzero(yi == self._class_index[c])
                    e[rows] = 1.0 - P[rows, k]
                if len(present) == 2:
                    # x alone in its class: the reduced set has the other class only
                    e[counts[yi] == 1] = 1.0
                return e
            folds = np.arange(n)
        if isinstance(Z, EncodedData) and hasattr(self.estimator, "kfold_proba_encoded"):
            return self._kfold_encoded(Z, yi, folds)
        e = np.empty(n, dtype=np.float64)
        order = np.argsort(folds, kind="stable")
        bounds = np.flatnonzero(np.diff(folds[order])) + 1
        all_rows = np.arange(n)
        for k, rows in enumerate(np.split(order, bounds)):
            keep = np.ones(n, dtype=bool)
            keep[rows] = False
            train = all_rows[keep]
            if k == 0:
                # the first fit and prediction validate parameters and every row ...
                model = self.fit(take_rows(Z, train), y[train], yi[train])
                e[rows] = self.errors(model, take_rows(Z, rows), yi[rows])
                continue
            # ... so the other refits skip scikit-learn's repeated checks (same numbers)
            with _fast_sklearn():
                model = self.fit(take_rows(Z, train), y[train], yi[train])
                e[rows] = self.errors(model, take_rows(Z, rows), yi[rows])
        return e

    def _kfold_encoded(self, Z: EncodedData, yi: np.ndarray, folds: np.ndarray) -> np.ndarray:
        """K-fold errors from the learner's one call for all folds
        (``kfold_proba_encoded``), with ``fit``'s degenerate-set rules per fold: the
        same numbers as fitting each fold's training rows."""
        C = len(self.classes)
        P = self.estimator.kfold_proba_encoded(Z, yi, C, folds)
        e = 1.0 - P[np.arange(len(yi)), yi]
        for k in np.unique(folds).tolist():
            rows = folds == k
            train = yi[~rows]
            if len(train) == 0:
                e[rows] = 1.0 - 1.0 / C  # the uniform model
            elif train.min() == train.max():
                e[rows] = np.where(yi[rows] == train[0], 0.0, 1.0)  # that class, probability 1
            else:
                self.fits += 1
        return e


@dataclass(frozen=True)
class GlooResult:
    errors: np.ndarray
    """Per-example errors over ``test`` (its blocks concatenated in order)."""

    @property
    def mean(self) -> float:
        return float(self.errors.mean()) if len(self.errors) else float("nan")


def gloo(
    estimator: Any,
    learn: Sequence[Any],
    test: Sequence[Any],
    classes: Sequence[Any] | None = None,
    cv: KFoldCV | None = None,
) -> GlooResult:
    """``GLOO(A, learn, test)`` on learning sets.

    ``learn`` and ``test`` are sequences of :class:`~ermtrace.learningsets.LearningSet`;
    the examples of a test set whose ``object_id`` is among ``learn``'s are *the same
    examples* (identity), and are left out when predicted. ``classes`` defaults to
    the sorted labels of all the sets.
    """
    learn = list(learn)
    test = list(test)
    if classes is None:
        labels = [s.y for s in learn + test if len(s)]
        classes = sorted(pd.unique(np.concatenate(labels))) if labels else []
    rt = Runtime(estimator, classes)
    learn_ids = [s.object_id for s in learn]
    if len(set(learn_ids)) != len(learn_ids):
        raise ValueError("learn has the same object twice")
    encoded = False
    if rt.native and (learn or test):
        from ermtrace.learningsets import LearningSets

        unique = {s.object_id: s for s in test}
        unique.update({s.object_id: s for s in learn})
        encoded = rt.use_encoded(LearningSets(list(unique.values()), classes))
    offsets = {}
    pos = 0
    for s in learn:
        offsets[s.object_id] = (pos, pos + len(s))
        pos += len(s)
    if encoded:
        Z_learn = EncodedData.concat([s.data for s in learn]) if learn else None
    else:
        Z_learn = concat_rows([rt.prepare(s.X) for s in learn]) if learn else None
    y_learn = np.concatenate([s.y for s in learn]) if learn else np.zeros(0, dtype=object)
    yi_learn = (
        np.concatenate([rt.labels_of(s, encoded) for s in learn])
        if learn
        else np.zeros(0, dtype=np.intp)
    )
    out = []
    loo = None
    full = None
    for s in test:
        if s.object_id in offsets:
            if loo is None:
                folds = None
                if cv is not None:
                    folds = np.concatenate([cv.folds(b.object_id, len(b)) for b in learn])
                loo = rt.loo_errors(Z_learn, y_learn, yi_learn, folds)
            a, b = offsets[s.object_id]
            out.append(loo[a:b])
        else:
            if full is None:
                full = rt.fit(
                    Z_learn if Z_learn is not None else np.zeros((0, 0)), y_learn, yi_learn
                )
            out.append(rt.errors(full, rt.data_of(s, encoded), rt.labels_of(s, encoded)))
    return GlooResult(np.concatenate(out) if out else np.zeros(0))
