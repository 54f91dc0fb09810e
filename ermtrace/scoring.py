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
from typing import Any

import numpy as np
import pandas as pd

from ermtrace.learningsets import LearningSets, coerce_like

STATIC = "static"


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
    y = np.asarray(y, dtype=object)
    if len(y) == 0:
        return None
    return float(np.mean(predict(model, X, classes) == y))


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


def _average(sets: LearningSets, ca: Mapping[str, float | None]) -> tuple[float | None, str, list[str], str | None]:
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
    vals = [ca[o] for o in boxes if ca.get(o) is not None]
    avg = float(np.mean(vals)) if vals else None
    return avg, over, boxes, note


def score_test_set(
    sets: LearningSets,
    groups: Sequence[Sequence[str]],
    group_ids: Sequence[str],
    models: Mapping[str, Any],
    test: pd.DataFrame,
    label_column: str = "label",
) -> Score:
    """CA of each object's group model on one shared test set, and the box average."""
    if label_column not in test.columns:
        raise ValueError(f"test set has no {label_column!r} column")
    if not sets.sets:
        return Score({}, None, "all", [], "no objects")
    X = coerce_like(test, sets.sets[0].X)
    y = test[label_column].to_numpy(dtype=object)
    ca: dict[str, float | None] = {}
    for gid, members in zip(group_ids, groups, strict=True):
        acc = accuracy(models[gid], X, y, sets.classes)
        for o in members:
            ca[o] = acc
    ca = {o: ca.get(o) for o in sets.ids}
    avg, over, boxes, note = _average(sets, ca)
    return Score(ca, avg, over, boxes, note)


def score_own_examples(
    sets: LearningSets,
    examples: LearningSets,
    groups: Sequence[Sequence[str]],
    group_ids: Sequence[str],
    models: Mapping[str, Any],
) -> Score:
    """CA of each object's group model on that object's own ``examples`` (e.g. the
    next u steps, for prequential scoring). Objects without examples get None."""
    gof = {o: gid for gid, g in zip(group_ids, groups, strict=True) for o in g}
    ca: dict[str, float | None] = {}
    for o in sets.ids:
        ex = examples.get(o)
        if ex is None or len(ex) == 0:
            ca[o] = None
            continue
        ca[o] = accuracy(models[gof[o]], ex.X, ex.y, sets.classes)
    avg, over, boxes, note = _average(sets, ca)
    return Score(ca, avg, over, boxes, note)


__all__ = ["STATIC", "Score", "accuracy", "aligned_proba", "predict", "score_own_examples", "score_test_set"]
