"""Reading a learner's input table into continuous and nominal parts.

The paper's learners take a pandas DataFrame directly: numeric columns are
continuous, categorical/string/bool columns nominal. A column's nominal value list
comes from its Categorical categories when it has them (so every fit sees the same
values, including ones absent from the training rows), otherwise from the sorted
distinct training values. Plain numpy input is all continuous.

Missing values pass: NaN (or None/NA) stays NaN in a continuous column and becomes
the code :data:`MISSING` in a nominal one; each learner says what it does with them
(docs/learners.md), and one that cannot take them refuses them with
:func:`refuse_missing`. Everything else validates: infinite values, empty tables and
mismatched lengths raise ``ValueError`` with a message naming the column (and row).
"""

from __future__ import annotations

from collections.abc import Hashable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
import pandas as pd

if TYPE_CHECKING:
    from ermtrace.learners.encoded import EncodedData

Kind = Literal["continuous", "nominal"]

#: The nominal code of a missing value (-1 is a value outside the column's list).
MISSING = -2


@dataclass(frozen=True)
class Column:
    """One input column: its name, kind and (nominal only) its value list."""

    name: Hashable
    kind: Kind
    values: tuple[Any, ...] = ()
    #: True when ``values`` do not depend on the rows (Categorical categories, bool);
    #: False when they are the distinct training values (string columns).
    fixed_values: bool = True


@dataclass(frozen=True)
class Schema:
    """The columns a learner was fitted on, in input order."""

    columns: tuple[Column, ...]
    from_frame: bool

    @property
    def continuous(self) -> list[int]:
        """Positions of the continuous columns."""
        return [i for i, c in enumerate(self.columns) if c.kind == "continuous"]

    @property
    def nominal(self) -> list[int]:
        """Positions of the nominal columns."""
        return [i for i, c in enumerate(self.columns) if c.kind == "nominal"]

    @property
    def names(self) -> list[Hashable]:
        return [c.name for c in self.columns]


@dataclass(frozen=True)
class Encoded:
    """A table as arrays: continuous values and nominal value indices.

    ``nominal[r, j]`` indexes ``schema.columns[schema.nominal[j]].values``; -1 marks a
    value outside the list (unseen in training), which learners skip or zero;
    :data:`MISSING` a missing value. A missing continuous value is NaN.
    """

    continuous: np.ndarray  # float64, (n, n_continuous)
    nominal: np.ndarray  # int64, (n, n_nominal)

    @property
    def n_rows(self) -> int:
        return int(self.continuous.shape[0])


def is_nominal(dtype: Any) -> bool:
    """The one rule for a column's kind: Categorical, bool and non-numeric dtypes are
    nominal, every other (numeric) dtype continuous. ``ermtrace/learningsets.py``
    reads learning-set columns by it too, so a table and a learner agree on every
    column (a bool column is nominal with the values ``(False, True)``)."""
    if isinstance(dtype, pd.CategoricalDtype) or pd.api.types.is_bool_dtype(dtype):
        return True
    return not pd.api.types.is_numeric_dtype(dtype)


def _as_frame(X: Any) -> tuple[pd.DataFrame, bool]:
    if isinstance(X, pd.DataFrame):
        return X, True
    arr = np.asarray(X)
    if arr.ndim != 2:
        raise ValueError(f"X must be a 2-D table; got an array with {arr.ndim} dimension(s)")
    if not np.issubdtype(arr.dtype, np.number) or np.issubdtype(arr.dtype, np.complexfloating):
        raise ValueError(
            f"numpy X must be real numeric (all columns continuous); got dtype {arr.dtype}; "
            "pass a DataFrame for nominal columns"
        )
    return pd.DataFrame(arr.astype(np.float64, copy=False)), False


def infer_schema(X: Any) -> Schema:
    """The schema a fit on ``X`` uses (kinds and nominal value lists)."""
    frame, from_frame = _as_frame(X)
    if frame.shape[0] == 0:
        raise ValueError("empty input: X has no rows")
    if not frame.columns.is_unique:
        raise ValueError("X has duplicate column names")
    columns: list[Column] = []
    for name in frame.columns:
        series = frame[name]
        if not is_nominal(series.dtype):
            columns.append(Column(name, "continuous"))
            continue
        fixed = True
        if isinstance(series.dtype, pd.CategoricalDtype):
            values = tuple(series.cat.categories)
        elif pd.api.types.is_bool_dtype(series.dtype):
            values = (False, True)
        else:
            fixed = False
            try:
                values = tuple(sorted(pd.unique(series.dropna())))
            except TypeError as exc:
                raise ValueError(f"column {name!r} mixes values that cannot be ordered") from exc
        columns.append(Column(name, "nominal", values, fixed))
    return Schema(tuple(columns), from_frame)


def encode(X: Any, schema: Schema) -> Encoded:
    """``X`` as arrays on ``schema`` (columns by name for a DataFrame, by position otherwise)."""
    frame, from_frame = _as_frame(X)
    if frame.shape[0] == 0:
        raise ValueError("empty input: X has no rows")
    if from_frame and schema.from_frame:
        missing = [c.name for c in schema.columns if c.name not in frame.columns]
        if missing:
            raise ValueError(f"X lacks the column(s) the learner was fitted on: {missing}")
        frame = frame[schema.names]
    else:
        if frame.shape[1] != len(schema.columns):
            raise ValueError(
                f"X has {frame.shape[1]} columns; the learner was fitted on {len(schema.columns)}"
            )
        if not from_frame and schema.nominal:
            raise ValueError("numpy X cannot carry nominal columns; pass a DataFrame")
        frame = frame.set_axis(schema.names, axis=1)
    n = frame.shape[0]
    cont = np.empty((n, len(schema.continuous)), dtype=np.float64)
    for j, i in enumerate(schema.continuous):
        col = schema.columns[i]
        series = frame[col.name]
        if is_nominal(series.dtype):
            raise ValueError(f"column {col.name!r} was continuous in training but is not numeric")
        values = series.to_numpy(dtype=np.float64, na_value=np.nan)
        infinite = np.flatnonzero(np.isinf(values))
        if len(infinite):
            raise ValueError(
                f"column {col.name!r} has an infinite value (row {int(infinite[0])}); "
                "only NaN is read as missing"
            )
        cont[:, j] = values
    nom = np.empty((n, len(schema.nominal)), dtype=np.int64)
    for j, i in enumerate(schema.nominal):
        col = schema.columns[i]
        series = frame[col.name]
        lookup = {v: k for k, v in enumerate(col.values)}
        missing = series.isna().to_numpy()
        nom[:, j] = [
            MISSING if gone else lookup.get(v, -1)
            for v, gone in zip(series.tolist(), missing, strict=True)
        ]
    return Encoded(cont, nom)


def encode_labels(y: Any, n_rows: int) -> tuple[np.ndarray, np.ndarray]:
    """``(classes, codes)``: classes are y's categories if Categorical, else ``np.unique(y)``."""
    if isinstance(y, pd.Series | pd.Categorical | pd.Index) and isinstance(
        y.dtype, pd.CategoricalDtype
    ):
        cat = pd.Categorical(y)
        if len(cat) != n_rows:
            raise ValueError(f"y has {len(cat)} labels for {n_rows} rows of X")
        if (cat.codes < 0).any():
            raise ValueError("y has missing labels")
        return np.asarray(cat.categories, dtype=object), cat.codes.astype(np.int64)
    arr = np.asarray(y.to_numpy() if isinstance(y, pd.Series) else y)
    if arr.ndim != 1:
        raise ValueError(f"y must be one-dimensional; got shape {arr.shape}")
    if len(arr) != n_rows:
        raise ValueError(f"y has {len(arr)} labels for {n_rows} rows of X")
    if len(arr) == 0:
        raise ValueError("empty input: y has no labels")
    if pd.isna(arr).any():
        raise ValueError("y has missing labels")
    try:
        classes, codes = np.unique(arr, return_inverse=True)
    except TypeError as exc:
        raise ValueError("y mixes labels that cannot be ordered") from exc
    return classes, codes.astype(np.int64).ravel()


def take_rows(X: Any, rows: Sequence[int] | np.ndarray) -> Any:
    """Rows of ``X`` by position, keeping its type (DataFrame dtypes, Categoricals)."""
    if isinstance(X, pd.DataFrame):
        return X.iloc[np.asarray(rows)]
    return np.asarray(X)[np.asarray(rows)]


def take_labels(y: Any, rows: Sequence[int] | np.ndarray) -> Any:
    """Labels of ``y`` by position, keeping a Categorical's categories."""
    idx = np.asarray(rows)
    if isinstance(y, pd.Series):
        return y.iloc[idx]
    if isinstance(y, pd.Categorical):
        return y[idx]
    return np.asarray(y)[idx]


def validated_table(estimator: Any, X: Any, *, reset: bool) -> Any:
    """``X`` as a fit (``reset``) or prediction takes it: a DataFrame as it is (its columns
    are checked by :func:`infer_schema` / :func:`encode`); anything else through
    scikit-learn's ``validate_data`` (2-D, real, dense, ``n_features_in_``; finite, or
    finite or NaN for an estimator whose ``allow_nan`` tag is set)."""
    if isinstance(X, pd.DataFrame):
        return X
    from sklearn.utils import get_tags
    from sklearn.utils.validation import validate_data

    finite: bool | str = "allow-nan" if get_tags(estimator).input_tags.allow_nan else True
    return validate_data(estimator, X, dtype=np.float64, reset=reset, ensure_all_finite=finite)


def first_missing(
    data: EncodedData | Encoded, schema: Schema | None = None
) -> tuple[int, Hashable] | None:
    """``(row, column name)`` of the first missing value of ``data`` (row-major), or None;
    ``schema``: the columns of arrays that do not carry theirs (:class:`Encoded`)."""
    if schema is None:
        schema = data.schema  # type: ignore[union-attr]
    gone = np.zeros((data.continuous.shape[0], len(schema.columns)), dtype=np.bool_)
    if len(schema.continuous):
        gone[:, schema.continuous] = np.isnan(data.continuous)
    if len(schema.nominal):
        gone[:, schema.nominal] = data.nominal == MISSING
    hits = np.argwhere(gone)
    if not len(hits):
        return None
    row, col = (int(v) for v in hits[0])
    return row, schema.columns[col].name


def refuse_missing(who: str, data: EncodedData | Encoded, schema: Schema | None = None) -> None:
    """``ValueError`` naming the row and column when ``data`` has a missing value and the
    learner ``who`` cannot take one."""
    hit = first_missing(data, schema)
    if hit is not None:
        row, column = hit
        raise ValueError(
            f"{who} cannot take missing values: column {column!r} is missing in row {row} "
            "(impute them first, e.g. a scikit-learn Pipeline with SimpleImputer)"
        )


def validated_labels(estimator: Any, y: Any, n_rows: int) -> tuple[np.ndarray, np.ndarray]:
    """:func:`encode_labels` after scikit-learn's checks of a classifier's target
    (given, one-dimensional, classes rather than continuous values)."""
    if y is None:
        raise ValueError(
            f"{type(estimator).__name__} requires y to be passed, but the target y is None"
        )
    if isinstance(getattr(y, "dtype", None), pd.CategoricalDtype):
        return encode_labels(y, n_rows)
    from sklearn.utils.multiclass import check_classification_targets
    from sklearn.utils.validation import column_or_1d

    arr = column_or_1d(y.to_numpy() if isinstance(y, pd.Series) else y, warn=True)
    if arr.dtype == object and pd.isna(arr).any():  # before sorting mixed None/str fails
        raise ValueError("y has missing labels")
    check_classification_targets(arr)
    return encode_labels(arr, n_rows)


class TablePredictions:
    """``predict_proba`` and ``predict`` of an estimator with an encoded path: the table
    validated once (:func:`validated_table`), encoded on the fitted ``schema_`` and
    handed to ``predict_proba_encoded``; ``predict`` takes the first most probable
    class in ``classes_`` order. Written once for the paper's learners."""

    classes_: np.ndarray
    schema_: Schema

    if TYPE_CHECKING:

        def predict_proba_encoded(self, data: EncodedData) -> np.ndarray: ...

    def predict_proba(self, X: Any) -> np.ndarray:
        """Class probabilities of the rows of ``X``, columns in ``classes_`` order."""
        from sklearn.utils.validation import check_is_fitted

        from ermtrace.learners.encoded import EncodedData

        check_is_fitted(self, "classes_")
        X = validated_table(self, X, reset=False)
        return self.predict_proba_encoded(EncodedData.from_frame(X, self.schema_))

    def predict(self, X: Any) -> np.ndarray:
        """The most probable class of each row (the first in ``classes_`` order on ties)."""
        proba = self.predict_proba(X)  # checks the fit first
        return self.classes_[np.argmax(proba, axis=1)]
