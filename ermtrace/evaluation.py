"""Where the learning curves' accuracies come from, stated in every report.

Three sources, in the order ``analyze`` picks them:

- ``file``: ``--test FILE``. A CSV/Parquet table with ``dist, ang, action, label``
  columns (a test set or a learning-set file) is used as it is; any other supported
  log is ingested and the examples of its objects become the test set (only its
  static objects' examples when it has ground truth, since the scores are of box
  models).
- ``shipped``: the test set the log carries (simgen's dense 3600-example grid),
  labelled by the analysis' relation (``ermtrace.relation.grid_test_set``); when the
  grid cannot give the relation's features or target, prequential scoring instead,
  and the description says so.
- ``prequential``: for real logs without either, each slice's models predict the
  next u steps of each object before those steps are learned (the last slice has
  no future steps and gets no score). The engine scores it (``replay(test=
  "prequential")``).

Scores are the engine's (:mod:`ermtrace.engine.scoring`): classification accuracy of the
model used for each object, averaged over the static objects (the paper's boxes)
when behaviours are known, otherwise over every object, each weighing the same.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ermtrace.errors import InputError
from ermtrace.files import read_csv
from ermtrace.learningsets import ROBOT_ATTRIBUTES, LearningSets
from ermtrace.relation import DIST, Relation, grid_test_set

TEST_COLUMNS = (*ROBOT_ATTRIBUTES, "label")
STATIC = "static"


@dataclass
class Evaluation:
    """The evaluation source of one analysis."""

    source: str  # "shipped" | "file" | "prequential" | "none"
    description: str
    test: pd.DataFrame | None = None
    path: str | None = None
    input_entry: dict[str, Any] | None = None

    def report_entry(self, scored: str, scored_objects: Sequence[str]) -> dict[str, Any]:
        return {
            "source": self.source,
            "description": self.description,
            "examples": None if self.test is None else len(self.test),
            "path": self.path,
            "scored": scored,
            "scored_objects": [str(o) for o in scored_objects],
        }


def scored_objects(
    behaviours: Mapping[str, str | None] | None, objects: Sequence[str]
) -> tuple[str, list[str]]:
    """``("static", boxes)`` when ground truth names static objects, else ``("all", objects)``."""
    if behaviours:
        boxes = [o for o in objects if behaviours.get(o) == STATIC]
        if boxes:
            return STATIC, boxes
    return "all", list(objects)


def check_test_table(
    path: Path | str | None, table: pd.DataFrame, relation: Relation = DIST
) -> pd.DataFrame:
    """Validate a test table's columns and labels; returns the relation's attributes
    and ``label`` (the paper's: ``dist, ang, action, label``)."""
    columns = (*relation.attributes, "label")
    missing = [c for c in columns if c not in table.columns]
    if missing:
        raise InputError(path, f"test set lacks column(s) {', '.join(missing)}")
    out = table[list(columns)].reset_index(drop=True).copy()
    out["label"] = out["label"].astype(str).astype(object)
    bad = sorted(set(out["label"]) - set(relation.classes))
    if bad:
        allowed = " or ".join(f"'{c}'" for c in relation.labels_in_order())
        raise InputError(path, f"test set labels must be {allowed}, found {bad[:5]}")
    for col in relation.features:
        values = pd.to_numeric(out[col], errors="coerce").to_numpy(dtype=float)
        if not np.isfinite(values).all():
            raise InputError(path, f"test set column {col!r} has missing or non-finite values")
        out[col] = values
    # any action labels (a log's own); one the learning sets lack is an unseen value
    if out["action"].isna().any() or (out["action"].astype(str).str.strip() == "").any():
        raise InputError(path, "test set column 'action' has empty values")
    out["action"] = out["action"].astype(str)
    if out.empty:
        raise InputError(path, "test set is empty")
    return out


def examples_table(sets: LearningSets, objects: Sequence[str] | None = None) -> pd.DataFrame:
    """The examples of ``objects`` (default all) as one table: the attributes, ``label``."""
    ids = list(objects) if objects is not None else sets.ids
    parts = []
    for obj in ids:
        s = sets[obj]
        if len(s):
            part = s.X[list(sets.columns)].copy()
            part["label"] = s.y
            parts.append(part)
    if not parts:
        return pd.DataFrame({c: [] for c in (*sets.columns, "label")})
    return pd.concat(parts, ignore_index=True)


def load_test_file(
    path: Path, mapping: Any = None, exclude_interrupted: bool = False, relation: Relation = DIST
) -> Evaluation:
    """``--test FILE``: a test/learning-set table, or any log whose examples (of the
    ``relation``) are used."""
    from ermtrace.ingest import load
    from ermtrace.report.build import input_entry

    path = Path(path)
    if not path.exists():
        raise InputError(path, "test file not found")
    table = _read_labelled_table(path)
    if table is not None:
        test = check_test_table(path, table, relation)
        entry = input_entry(path, "test", path.suffix.lstrip(".").lower())
        return Evaluation(
            "file", f"test set {path.name} ({len(test)} examples)", test, str(path), entry
        )
    ingested = load(path, mapping)
    try:
        sets = LearningSets.from_observations(
            ingested.observations,
            exclude_interrupted,
            relation=relation,
            positions=ingested.positions,
        )
    except ValueError as exc:
        raise InputError(path, str(exc)) from None
    kind, objects = scored_objects(ingested.behaviours, sets.ids)
    test = check_test_table(path, examples_table(sets, objects), relation)
    which = "its static objects" if kind == STATIC else "all its objects"
    src = ingested.source
    entry = input_entry(path, "test", src.get("format"), src.get("sha256"), src.get("size_bytes"))
    return Evaluation(
        "file",
        f"examples of {which} in log {path.name} ({len(test)} examples)",
        test,
        str(path),
        entry,
    )


def _read_labelled_table(path: Path) -> pd.DataFrame | None:
    """A CSV/Parquet file with a ``label`` column, or None if it is something else."""
    suffix = path.suffix.lower()
    try:
        if suffix == ".csv":
            head = read_csv(path, nrows=0)
            if "label" not in head.columns:
                return None
            return read_csv(path, dtype={"label": str, "action": str})
        if suffix in (".parquet", ".pq"):
            import pyarrow.parquet as pq

            if "label" not in pq.read_schema(path).names:
                return None
            return pd.read_parquet(path)
    except (OSError, ValueError) as exc:
        raise InputError(path, f"cannot read test table: {exc}") from None
    return None


def shipped(test: pd.DataFrame, path: str) -> Evaluation:
    """The log's own test set."""
    test = check_test_table(path, test)
    return Evaluation("shipped", f"the test set shipped in the log ({len(test)} examples)", test)


def shipped_for(test: pd.DataFrame, path: str, relation: Relation, u: int) -> Evaluation:
    """The log's own test set labelled by ``relation``; prequential scoring when the
    test set cannot give the relation (its features or its target's measurements)."""
    if relation.is_paper:
        return shipped(test, path)
    grid = grid_test_set(relation, test)
    if grid is None:
        ev = prequential(u)
        ev.description = (
            f"the log's test set has no ground truth for relation {relation.name!r}, so "
            + ev.description
        )
        return ev
    test = check_test_table(path, grid, relation)
    return Evaluation(
        "shipped",
        f"the test set shipped in the log, labelled by relation {relation.name!r} "
        f"({len(test)} examples)",
        test,
    )


def prequential(u: int) -> Evaluation:
    return Evaluation(
        "prequential",
        f"prequential: each slice's models predict each object's next {u} steps before "
        "they are learned",
    )


def none() -> Evaluation:
    return Evaluation("none", "no evaluation: no test set and no future steps to predict")
