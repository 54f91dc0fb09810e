"""``ERMClassifier``: ERM as a scikit-learn meta-estimator for any grouped tabular data.

``fit(X, y, groups=...)`` runs ERM over the groups (customers, sensors, patients,
objects seen by a robot): groups that behave alike are merged and share one model
of the base ``estimator``. ``predict_proba(X, groups=...)`` predicts each row with
the model of the merged group that contains its group.

- ``groups=None`` at ``fit`` means one group: then the classifier is the base
  estimator with the engine's degenerate-set rules (so scikit-learn's estimator
  checks apply to it).
- A group not seen at ``fit``, or ``groups=None`` at prediction time, is predicted
  with the *fallback model*, fitted on all the training data (the MergeAll model).
- ``X``: a NumPy array (all columns continuous) or a pandas DataFrame (numeric
  columns continuous; categorical/string columns nominal). Plain scikit-learn
  estimators get nominal columns one-hot encoded (``SklearnAdapter``).
- Labels are encoded as ``0..k-1`` internally; ``classes_`` are the sorted labels.
- Missing values (NaN, None) are passed to the estimator when it takes them (its
  ``allow_nan`` tag: ``nbc``, ``c45`` once it handles them, an imputing scikit-learn
  ``Pipeline``, trees that take NaN); this classifier's ``allow_nan`` tag is the
  estimator's. For an estimator that does not, ``fit`` and ``predict_proba`` raise a
  ``ValueError`` naming the group, the row and the column of the first missing value.
- ``gloo_folds``: approximate GLOO by generalized K-fold CV (``random_state`` seeds
  the fold assignment); None (default) is the exact leave-one-out. The K folds are
  drawn over the rows of both groups of a pair together (docs/api.md); the original
  author's K-fold code kept the other group whole in every fold.

- ``strategy``: ``"erm"`` (default), ``"split"`` (the divisive strategy: one model for
  all groups, split apart where the data support it), ``"mergeall"``, ``"nomerging"``.

Fitted attributes: ``classes_``, ``groups_`` (list of lists of original group
values), ``group_ids_``, ``record_`` (the strategy's record, or None),
``merge_record_`` (:class:`ermtrace.engine.erm.MergeRecord` for ERM, ids as strings),
``split_record_`` (:class:`ermtrace.engine.split.SplitRecord` for Split), ``models_`` (group
id -> model), ``fallback_model_``, ``n_features_in_``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pandas as pd
from sklearn.base import BaseEstimator, ClassifierMixin, clone
from sklearn.utils.multiclass import check_classification_targets
from sklearn.utils.validation import check_is_fitted, column_or_1d, validate_data


def _default_estimator():
    from sklearn.tree import DecisionTreeClassifier

    return DecisionTreeClassifier(random_state=0)


class ERMClassifier(ClassifierMixin, BaseEstimator):
    """Error Reduction Merging over groups of rows (see module doc).

    Parameters
    ----------
    estimator : classifier with ``fit``/``predict_proba``, default
        ``DecisionTreeClassifier(random_state=0)``.
    min_examples : int, default 5
        ERM's n (at least 1): both groups of a pair need at least this many rows.
    gloo_folds : int or None, default None
        K of the generalized K-fold approximation; None for exact GLOO (ERM only:
        Split's errors are leave-one-object-out).
    random_state : int, default 0
        Seed of the K-fold assignment.
    strategy : str, default "erm"
        How groups are put together: ``"erm"`` (merge alike groups, bottom up),
        ``"split"`` (start with one model for all, split apart where the data
        support it; docs/strategies.md), or ``"mergeall"`` / ``"nomerging"``.
    n_jobs : int, default 1
        Worker processes for the search (ERM's pairs, Split's held-out and cross
        errors; ``ermtrace/engine/search.py``): the same groups, records and
        predictions as with 1, bit for bit. The data go to each worker once.
    progress : callable or None, default None
        ``progress(done, found)`` during ``fit``: ERM's pairs evaluated and merges
        made (every 1,000 pairs and at each merge), Split's groups tested and splits.
    """

    def __init__(
        self,
        estimator: Any = None,
        min_examples: int = 5,
        gloo_folds: int | None = None,
        random_state: int = 0,
        strategy: str = "erm",
        n_jobs: int = 1,
        progress: Callable[[int, int], None] | None = None,
    ) -> None:
        self.estimator = estimator
        self.min_examples = min_examples
        self.gloo_folds = gloo_folds
        self.random_state = random_state
        self.strategy = strategy
        self.n_jobs = n_jobs
        self.progress = progress

    # input handling
    def _base(self) -> Any:
        return self.estimator if self.estimator is not None else _default_estimator()

    def _finite(self) -> bool | str:
        """``validate_data``'s ``ensure_all_finite``: NaN passes when the estimator takes it."""
        return "allow-nan" if _takes_nan(self._base()) else True

    def _frame(self, X: Any, reset: bool) -> pd.DataFrame:
        if isinstance(X, pd.DataFrame):
            validate_data(self, X, reset=reset, skip_check_array=True)
            if not reset and list(X.columns) != self._columns:
                X = X[self._columns]
            return X.reset_index(drop=True)
        X = validate_data(self, X, reset=reset, dtype="numeric", ensure_all_finite=self._finite())
        return pd.DataFrame(
            np.asarray(X, dtype=np.float64), columns=[f"x{k}" for k in range(X.shape[1])]
        )

    def _refuse_missing(self, frame: pd.DataFrame, keys: np.ndarray | None) -> None:
        """The error for a missing value the estimator cannot take: its group, row
        (position in X) and column. Infinite numbers are refused whatever the estimator."""
        for name in frame.columns:
            col = frame[name]
            if pd.api.types.is_numeric_dtype(col.dtype) and not pd.api.types.is_bool_dtype(
                col.dtype
            ):
                inf = np.flatnonzero(np.isinf(col.to_numpy(dtype=np.float64, na_value=np.nan)))
                if len(inf):
                    raise ValueError(
                        f"{_where(keys, int(inf[0]))}, column {name!r}: infinite value"
                        " (a missing value must be NaN)"
                    )
        if _takes_nan(self._base()):
            return
        gone = frame.isna().to_numpy()
        hits = np.argwhere(gone)
        if len(hits):
            row, col = (int(v) for v in hits[0])
            raise ValueError(
                f"{_where(keys, row)}, column {frame.columns[col]!r}: missing value (NaN);"
                f" {type(self._base()).__name__} does not take missing values (impute them,"
                " e.g. estimator=make_pipeline(SimpleImputer(), ...), or use nbc)"
            )

    def _group_keys(self, groups: Any, n: int) -> np.ndarray | None:
        if groups is None:
            return None
        g = np.asarray(groups, dtype=object).ravel()
        if len(g) != n:
            raise ValueError(f"groups has {len(g)} values for {n} rows")
        return np.asarray([str(v) for v in g], dtype=object)

    def fit(self, X: Any, y: Any, groups: Any = None) -> ERMClassifier:
        from ermtrace.engine.gloo import Runtime
        from ermtrace.learners import as_engine_learner
        from ermtrace.learningsets import LearningSets, normalize_attributes

        if y is None:
            raise ValueError("requires y to be passed, but the target y is None")
        if isinstance(X, pd.DataFrame):
            frame = self._frame(X, reset=True)
            self._columns = list(X.columns)
            frame = normalize_attributes(frame)
            y = column_or_1d(np.asarray(y), warn=True)
            if len(y) != len(frame):
                raise ValueError(f"X has {len(frame)} rows but y has {len(y)}")
        else:
            X, y = validate_data(self, X, y, dtype="numeric", ensure_all_finite=self._finite())
            frame = pd.DataFrame(
                np.asarray(X, dtype=np.float64), columns=[f"x{k}" for k in range(X.shape[1])]
            )
            self._columns = list(frame.columns)
        check_classification_targets(y)
        self.classes_, y_enc = np.unique(y, return_inverse=True)
        y_enc = y_enc.astype(np.int64)
        self._dtypes = frame.dtypes
        keys = self._group_keys(groups, len(y_enc))
        self._refuse_missing(frame, keys)
        if keys is None:
            keys = np.full(len(y_enc), "all", dtype=object)
            raw = {"all": None}
        else:
            raw = {}
            for k, v in zip(keys, np.asarray(groups, dtype=object).ravel(), strict=True):
                if k in raw and not _same(raw[k], v):
                    raise ValueError(f"group values {raw[k]!r} and {v!r} have the same text {k!r}")
                raw.setdefault(k, v)
        strategy = self._strategy()
        sets = LearningSets.from_arrays(frame, y_enc, keys, classes=list(range(len(self.classes_))))
        learner = as_engine_learner(clone(self._base()))
        workers = None
        if self.n_jobs > 1 and strategy.name in ("ERM", "Split"):
            from ermtrace.engine.search import PairWorkers

            workers = PairWorkers.local(sets, learner, self.n_jobs)
        if strategy.name in ("ERM", "Split"):
            strategy.workers = workers
            strategy.progress = self.progress
        try:
            grouping = strategy.group(sets, learner, self.min_examples)
        finally:
            if workers is not None:
                workers.close()
            if strategy.name in ("ERM", "Split"):
                strategy.workers = None
        record, groups, group_ids = grouping.record, grouping.groups, grouping.group_ids
        models = dict(grouping.models or {})
        if not models:
            rt = Runtime(learner, sets.classes)
            for gid, members in zip(group_ids, groups, strict=True):
                # members' rows in group order, labels kept as integers (the codes)
                rows = np.concatenate([np.flatnonzero(keys == k) for k in members])
                part = frame.iloc[rows].reset_index(drop=True)
                models[gid] = rt.wrap(rt.fit(rt.prepare(part), y_enc[rows]), part)
        self.record_ = record
        self.merge_record_ = record if strategy.name == "ERM" else None
        self.split_record_ = record if strategy.name == "Split" else None
        self.group_ids_ = list(group_ids)
        self.groups_ = [[raw[k] for k in g] for g in groups]
        self.models_ = models
        self._model_of = {k: gid for gid, g in zip(group_ids, groups, strict=True) for k in g}
        if len(models) == 1:
            self.fallback_model_ = next(iter(models.values()))
        else:
            rt = Runtime(learner, sets.classes)
            self.fallback_model_ = rt.wrap(rt.fit(rt.prepare(frame), y_enc), frame)
        return self

    def _strategy(self) -> Any:
        """The strategy, by its name in the engine's registry, with the ERM options
        checked as the analysis's (``ermtrace/config.py``: n, gloo_folds, seed)."""
        from ermtrace.config import AnalysisConfig
        from ermtrace.engine.strategies import REGISTRY, lookup
        from ermtrace.errors import InputError

        try:
            AnalysisConfig.check(
                n=self.min_examples,
                gloo_folds=self.gloo_folds,
                seed=self.random_state,
                jobs=self.n_jobs,
            )
        except InputError as exc:
            raise ValueError(exc.message) from None
        usable = [s for s in REGISTRY if not s.needs_ground_truth]  # no behaviours here
        try:
            info = lookup(self.strategy)
        except ValueError:
            info = None
        if info is None or info not in usable:
            names = [f"'{s.name.lower()}'" for s in usable]
            raise ValueError(
                f"strategy must be {', '.join(names[:-1])} or {names[-1]}, got {self.strategy!r}"
            )
        if info.name == "ERM":
            # the meta-estimator keeps the record's error vectors (merge_record_)
            return info.make(self.gloo_folds, self.random_state, vectors=True)
        return info.make()

    def _predict_frame(self, X: Any) -> pd.DataFrame:
        from ermtrace.learningsets import coerce_like

        frame = self._frame(X, reset=False)
        like = pd.DataFrame({c: pd.Series([], dtype=t) for c, t in self._dtypes.items()})
        return coerce_like(frame, like) if isinstance(X, pd.DataFrame) else frame

    def predict_proba(self, X: Any, groups: Any = None) -> np.ndarray:
        from ermtrace.engine.scoring import aligned_proba

        check_is_fitted(self, "models_")
        frame = self._predict_frame(X)
        n = len(frame)
        k = len(self.classes_)
        out = np.zeros((n, k), dtype=np.float64)
        keys = self._group_keys(groups, n)
        self._refuse_missing(frame, keys)
        codes = list(range(k))
        if keys is None:
            if n:
                out[:] = aligned_proba(self.fallback_model_, frame, codes)
            return out
        for key in pd.unique(keys):
            rows = np.flatnonzero(keys == key)
            gid = self._model_of.get(key)
            model = self.models_[gid] if gid is not None else self.fallback_model_
            out[rows] = aligned_proba(model, frame.iloc[rows], codes)
        return out

    def predict(self, X: Any, groups: Any = None) -> np.ndarray:
        proba = self.predict_proba(X, groups=groups)
        return self.classes_[np.argmax(proba, axis=1)]

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.input_tags.allow_nan = _takes_nan(self._base())
        return tags


def _takes_nan(estimator: Any) -> bool:
    """Whether ``estimator`` takes missing values (scikit-learn's ``allow_nan`` tag; for a
    ``Pipeline``, its first step's, which sees the input)."""
    from sklearn.pipeline import Pipeline
    from sklearn.utils import get_tags

    if isinstance(estimator, Pipeline) and estimator.steps:
        first = estimator.steps[0][1]
        if first is not None and first != "passthrough":
            return _takes_nan(first)
    try:
        return bool(get_tags(estimator).input_tags.allow_nan)
    except Exception:  # an estimator without tags: assume it does not
        return False


def _where(keys: np.ndarray | None, row: int) -> str:
    """``group 'u3', row 17`` (row: position in X) for messages."""
    if keys is None:
        return f"row {row}"
    return f"group {keys[row]!r}, row {row}"


def _same(a: Any, b: Any) -> bool:
    try:
        return bool(a == b)
    except Exception:
        return a is b
