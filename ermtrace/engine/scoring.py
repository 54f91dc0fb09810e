"""Scoring: classification accuracy (CA) per object and the box average.

- A model's prediction is the class of highest probability on the problem's
  classes in sorted order (ties go to the first, as ``numpy.argmax``); a model that
  lacks a class gives it probability 0. An empty training set's uniform model
  therefore predicts the first class.
- CA of an object = accuracy of the model of the group that contains it.
- Box average (spec, **choice**): the mean CA over objects whose behaviour is
  ``static``, each weighing the same; a box merged with moving objects is scored
  with that merged model. When the sets have no behaviour labels, or none is
  ``static``, the average is over all objects, and ``averaged_over``/``note`` say so.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import partial
from typing import Any

import numpy as np
import pandas as pd

from ermtrace.engine.gloo import ConstantModel, EncodedModel
from ermtrace.engine.memo import SliceMemo
from ermtrace.learners.encoded import EncodedData
from ermtrace.learningsets import LearningSets, coerce_like

STATIC = "static"


@dataclass(frozen=True, eq=False)
class TestSet:
    """A shared test set brought once to the learning sets' form (:meth:`prepare`):
    attribute columns coerced like the sets' (``X``), labels, and the same rows
    encoded on the sets' schema (``data``, None when they cannot be: plain string
    columns, or values outside a column's categories), for models fitted on arrays."""

    X: pd.DataFrame
    y: np.ndarray
    data: EncodedData | None = None

    def __len__(self) -> int:
        return len(self.y)

    @classmethod
    def prepare(
        cls, test: pd.DataFrame, sets: LearningSets, label_column: str = "label"
    ) -> TestSet:
        if label_column not in test.columns:
            raise ValueError(f"test set has no {label_column!r} column")
        y = test[label_column].to_numpy(dtype=object)
        if not sets.sets:
            return cls(test, y)
        X = coerce_like(test, sets.sets[0].X)
        data = None
        if sets.encodable() and len(X):
            try:
                data = EncodedData.from_frame(X, sets.schema)
            except ValueError:
                data = None  # models predict on the DataFrame (the reference path)
        return cls(X, y, data)


def _model_proba(
    model: Any, X: Any, data: EncodedData | None, classes: Sequence[Any]
) -> np.ndarray:
    """Probabilities on ``classes``: on the arrays when the model was fitted on arrays."""
    if data is not None and isinstance(model, EncodedModel):
        return model.predict_proba_encoded(data)
    if data is not None and isinstance(model, ConstantModel):
        return aligned_proba(model, data, classes)
    return aligned_proba(model, X, classes)


def _accuracy(
    model: Any, X: Any, data: EncodedData | None, y: np.ndarray, classes: Sequence[Any]
) -> float | None:
    if len(y) == 0:
        return None
    classes_arr = np.asarray(list(classes), dtype=object)
    predicted = classes_arr[np.argmax(_model_proba(model, X, data, classes), axis=1)]
    return float(np.mean(predicted == y))


def aligned_proba(model: Any, X: Any, classes: Sequence[Any]) -> np.ndarray:
    P = np.asarray(model.predict_proba(X), dtype=np.float64)
    cols = list(model.classes_)
    if cols == list(classes):
        return P
    out = np.zeros((len(X), len(classes)), dtype=np.float64)
    index = {c: k for k, c in enumerate(classes)}
    for k, c in enumerate(cols):
        if c in index:
            out[:, index[c]] = P[:, k]
    return out


def predict(model: Any, X: Any, classes: Sequence[Any]) -> np.ndarray:
    classes_arr = np.asarray(list(classes), dtype=object)
    return classes_arr[np.argmax(aligned_proba(model, X, classes), axis=1)]


def accuracy(model: Any, X: Any, y: Sequence[Any], classes: Sequence[Any]) -> float | None:
    """Fraction of ``y`` predicted right (None for no example)."""
    truth = np.asarray(y, dtype=object)
    if len(truth) == 0:
        return None
    return float(np.mean(predict(model, X, classes) == truth))


@dataclass
class Score:
    ca: dict[str, float | None]
    """CA per original object."""
    box_average: float | None
    averaged_over: str
    """``"static"`` (the boxes) or ``"all"`` (no static behaviour label)."""
    scored: list[str]
    """Objects the average is over."""
    note: str | None = None

    def to_dict(self) -> dict[str, Any]:
        return {
            "ca": dict(self.ca),
            "box_average": self.box_average,
            "averaged_over": self.averaged_over,
            "scored": list(self.scored),
            "note": self.note,
        }


def _average(
    sets: LearningSets, ca: Mapping[str, float | None]
) -> tuple[float | None, str, list[str], str | None]:
    beh = sets.behaviours()
    boxes = [o for o in sets.ids if beh.get(o) == STATIC]
    note = None
    if boxes:
        over = "static"
    else:
        over = "all"
        boxes = list(sets.ids)
        note = (
            "no behaviour labels: averaged over all objects"
            if not sets.has_behaviours()
            else "no object is static: averaged over all objects"
        )
    vals = [v for v in (ca.get(o) for o in boxes) if v is not None]
    avg = float(np.mean(vals)) if vals else None
    return avg, over, boxes, note


def score_test_set(
    sets: LearningSets,
    groups: Sequence[Sequence[str]],
    group_ids: Sequence[str],
    models: Mapping[str, Any],
    test: pd.DataFrame | TestSet,
    label_column: str = "label",
    memo: SliceMemo | None = None,
) -> Score:
    """CA of each object's group model on one shared test set, and the box average.

    ``test``: a DataFrame (attribute columns and ``label_column``) or a
    :class:`TestSet` prepared once for many calls. ``memo``: the slice's memo, whose
    accuracies are reused (the strategies of one slice share models)."""
    if not isinstance(test, TestSet):
        test = TestSet.prepare(test, sets, label_column)
    if not sets.sets:
        return Score({}, None, "all", [], "no objects")
    ca: dict[str, float | None] = {}
    for gid, members in zip(group_ids, groups, strict=True):
        model = models[gid]
        compute = partial(_accuracy, model, test.X, test.data, test.y, sets.classes)
        acc = compute() if memo is None else memo.score("score", model, test, compute)
        for o in members:
            ca[o] = acc
    ca = {o: ca.get(o) for o in sets.ids}
    avg, over, boxes, note = _average(sets, ca)
    return Score(ca, avg, over, boxes, note)


def _own_accuracy(model: Any, ex: Any, classes: Sequence[Any]) -> float | None:
    """CA of ``model`` on the learning set ``ex`` (its arrays when the model takes them)."""
    data = ex.data if isinstance(model, EncodedModel | ConstantModel) else None
    X = None if data is not None else ex.X
    return _accuracy(model, X, data, np.asarray(ex.y, dtype=object), classes)


def score_own_examples(
    sets: LearningSets,
    examples: LearningSets,
    groups: Sequence[Sequence[str]],
    group_ids: Sequence[str],
    models: Mapping[str, Any],
    memo: SliceMemo | None = None,
) -> Score:
    """CA of each object's group model on that object's own ``examples`` (e.g. the
    next u steps, for prequential scoring). Objects without examples get None.
    ``memo`` as in :func:`score_test_set`."""
    gof = {o: gid for gid, g in zip(group_ids, groups, strict=True) for o in g}
    ca: dict[str, float | None] = {}
    for o in sets.ids:
        ex = examples.get(o)
        if ex is None or len(ex) == 0:
            ca[o] = None
            continue
        model = models[gof[o]]
        compute = partial(_own_accuracy, model, ex, sets.classes)
        ca[o] = compute() if memo is None else memo.score("own", model, ex, compute)
    avg, over, boxes, note = _average(sets, ca)
    return Score(ca, avg, over, boxes, note)


__all__ = [
    "STATIC",
    "Score",
    "TestSet",
    "accuracy",
    "aligned_proba",
    "predict",
    "score_own_examples",
    "score_test_set",
]
