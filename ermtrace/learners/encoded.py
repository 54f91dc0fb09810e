"""The engine's encoded path: learning data as arrays, encoded once per analysis.

The public learner API takes DataFrames and validates every call; the engine fits
thousands of models on row subsets of the same learning sets, so it encodes each
set once (:class:`EncodedData`) and talks to learners that support it through three
array methods (:class:`EncodedLearner`), with no validation and no DataFrame on the
hot path. Validation happens once, at the boundary (:meth:`EncodedData.from_frame`).

The contract, for a learner ``A`` with the encoded path, an ``EncodedData`` ``D``
whose nominal columns all have fixed value lists (``D.stable``), class codes ``y``
(``0 <= y < K``, codes into the problem's sorted class list ``classes``) and any
``T`` on the same schema:

- ``clone(A).fit_encoded(D, y, K).predict_proba_encoded(T)`` equals
  ``clone(A).fit(D.to_frame(), classes[y]).predict_proba(T.to_frame())`` with its
  columns placed on all ``K`` classes (a class absent from ``y`` gets 0): the same
  numbers (to 1e-12, in practice bit for bit).
- ``A.loo_proba_encoded(D, y, K)`` row ``i`` equals the above fitted on ``D``
  without row ``i`` and applied to row ``i``; it does not modify ``A``.
- Optionally, ``A.kfold_proba_encoded(D, y, K, folds)`` gives row ``i`` as
  ``clone(A).fit_encoded`` on the rows whose fold id differs from ``folds[i]``
  predicts it, every row in one call (generalized K-fold GLOO); rows whose other folds hold fewer
  than two classes are 0 (the engine applies its rules there). The engine uses it
  when present (``ermtrace/engine/gloo.py``), else fits the folds one by one.
- Missing values are NaN (continuous) and ``MISSING`` (nominal codes,
  ``ermtrace/learners/_tabular.py``); a learner that cannot take them raises
  ``ValueError`` naming the row and column (``refuse_missing``).
- The caller guarantees no infinite values, ``len(D) >= 1`` for a fit, ``len(D) >= 2``
  for leave-one-out, and at least two classes present in ``y`` (the engine handles
  single-class and empty sets itself, the same for every learner).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Any, Protocol, Self, runtime_checkable

import numpy as np
import pandas as pd

from ermtrace.learners._tabular import Schema, encode, infer_schema


@dataclass(frozen=True, eq=False)
class EncodedData:
    """Rows of a table on a fixed schema: continuous matrix and nominal value codes.

    ``nominal[r, j]`` indexes ``schema.columns[schema.nominal[j]].values``; -1 marks a
    value outside the list, ``MISSING`` (-2) a missing value; a missing continuous
    value is NaN.
    """

    schema: Schema
    continuous: np.ndarray
    """float64, shape (n, number of continuous columns), C-contiguous."""
    nominal: np.ndarray
    """int64, shape (n, number of nominal columns), C-contiguous."""

    def __len__(self) -> int:
        return int(self.continuous.shape[0])

    @cached_property
    def continuous_distinct(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(values, lengths, index)``: each continuous column's distinct values (row j
        of ``values``, padded; ``lengths[j]`` of them) and each row's position among
        them (``index[r, j]``). A shared test set (a grid of positions times actions)
        repeats its values, so a model evaluates each value once; computed on first
        use and kept with the data."""
        n, n_cont = self.continuous.shape
        columns = [np.unique(self.continuous[:, j], return_inverse=True) for j in range(n_cont)]
        width = max((len(u) for u, _ in columns), default=0)
        values = np.zeros((n_cont, width))
        lengths = np.zeros(n_cont, dtype=np.int64)
        index = np.zeros((n, n_cont), dtype=np.int64)
        for j, (u, inverse) in enumerate(columns):
            values[j, : len(u)] = u
            lengths[j] = len(u)
            index[:, j] = inverse.reshape(-1)
        return values, lengths, index

    @property
    def stable(self) -> bool:
        """True when every nominal value list is fixed by the dtype, not by the rows.

        Only then do row subsets of this encoding equal the encoding of the subset
        (a string column's values are its distinct training values).
        """
        return all(c.fixed_values for c in self.schema.columns if c.kind == "nominal")

    @classmethod
    def from_frame(cls, X: Any, schema: Schema | None = None) -> EncodedData:
        """Validate and encode ``X`` (the boundary: inf and empty tables raise ValueError;
        NaN/None are missing values)."""
        if schema is None:
            schema = infer_schema(X)
        enc = encode(X, schema)
        return cls(
            schema,
            np.ascontiguousarray(enc.continuous, dtype=np.float64),
            np.ascontiguousarray(enc.nominal, dtype=np.int64),
        )

    @classmethod
    def empty(cls, schema: Schema) -> EncodedData:
        """No rows on ``schema``."""
        return cls(
            schema,
            np.zeros((0, len(schema.continuous)), dtype=np.float64),
            np.zeros((0, len(schema.nominal)), dtype=np.int64),
        )

    def take(self, rows: Sequence[int] | np.ndarray) -> EncodedData:
        """The rows at these positions, in this order."""
        idx = np.asarray(rows, dtype=np.intp)
        return EncodedData(self.schema, self.continuous[idx], self.nominal[idx])

    @classmethod
    def concat(cls, parts: Sequence[EncodedData]) -> EncodedData:
        """Rows of ``parts`` one after the other (all on the same schema)."""
        if not parts:
            raise ValueError("concat needs at least one part")
        if len(parts) == 1:
            return parts[0]
        schema = parts[0].schema
        for p in parts[1:]:
            if p.schema != schema:
                raise ValueError("cannot concatenate encodings of different schemas")
        return cls(
            schema,
            np.concatenate([p.continuous for p in parts], axis=0),
            np.concatenate([p.nominal for p in parts], axis=0),
        )

    def to_frame(self) -> pd.DataFrame:
        """The table these arrays encode (nominal columns as Categoricals on their values).

        For the fallback path and for tests; numpy-born schemas give integer column names.
        """
        cols: dict[Any, Any] = {}
        cont = iter(range(self.continuous.shape[1]))
        nom = iter(range(self.nominal.shape[1]))
        for col in self.schema.columns:
            if col.kind == "continuous":
                cols[col.name] = self.continuous[:, next(cont)]
            else:
                codes = self.nominal[:, next(nom)]
                cols[col.name] = pd.Categorical.from_codes(codes, categories=list(col.values))
        return pd.DataFrame(cols, index=pd.RangeIndex(len(self)))


@runtime_checkable
class EncodedLearner(Protocol):
    """A learner with the engine's array path (see the module doc for the contract)."""

    def fit_encoded(self, data: EncodedData, y: np.ndarray, n_classes: int) -> Self: ...

    def predict_proba_encoded(self, data: EncodedData) -> np.ndarray: ...

    def loo_proba_encoded(self, data: EncodedData, y: np.ndarray, n_classes: int) -> np.ndarray: ...


def supports_encoded(estimator: Any) -> bool:
    """True when ``estimator`` implements the encoded path."""
    return all(
        callable(getattr(estimator, name, None))
        for name in ("fit_encoded", "predict_proba_encoded", "loo_proba_encoded")
    )


def supports_many(estimator: Any) -> bool:
    """True when ``estimator`` also evaluates many sets per call (ERM's batched pair
    search): ``loo_own_many(data, codes, n_classes, index, offsets)`` (each row's
    leave-one-out probability of its own class, for each set of rows; NaN for sets of
    fewer than two classes) and ``model_table(schema, n_classes)`` (a table its fitted
    models are added to, ``add(model) -> slot`` and ``add_constant(code) -> slot``, whose
    ``own_proba(slots, continuous, nominal, codes, index, offsets)`` gives the
    probability of each row's own class under each set's model), with the numbers of
    the one-set methods, bit for bit."""
    return supports_encoded(estimator) and all(
        callable(getattr(estimator, name, None)) for name in ("loo_own_many", "model_table")
    )


def place_on_classes(proba: np.ndarray, present: np.ndarray, n_classes: int) -> np.ndarray:
    """Probabilities over ``present`` class codes as columns over all ``n_classes`` (others 0)."""
    if len(present) == n_classes:
        return proba
    out = np.zeros((proba.shape[0], n_classes), dtype=np.float64)
    out[:, present] = proba
    return out
