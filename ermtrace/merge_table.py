"""ERM over a table of per-object learning sets: what ``ermtrace merge`` computes.

The table (CSV or Parquet, :func:`ermtrace.files.read_table`) has an object column,
a label column and attribute columns; :func:`merge_table` reads it, builds the
learner and runs ERM (``ermtrace.engine.erm.merge``) over its objects, giving a
:class:`TableMerge`: the run's settings and its typed
:class:`~ermtrace.engine.erm.MergeRecord`, whose JSON form is the one report.json's
``merge_record`` uses (docs/engine.md, "ermtrace merge").
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ermtrace.engine.erm import MergeRecord
from ermtrace.errors import InputError


@dataclass
class TableMerge:
    """One ERM run over a table: its input, learner, settings and merge record.

    :meth:`to_dict` is the one JSON form (``ermtrace merge --json``): the settings,
    the objects, their sizes and the final groups' ids, then the record's
    ``evaluations``, ``merges`` and ``groups`` exactly as report.json writes them."""

    input: str
    learner: str
    learner_params: dict[str, Any]
    n: int
    gloo: str
    seed: int
    classes: list[str]
    attributes: list[str]
    record: MergeRecord
    version: str = field(default="", compare=False)
    """The ermtrace version that ran it."""

    def to_dict(self) -> dict[str, Any]:
        record = self.record
        return {
            "ermtrace_version": self.version,
            "input": self.input,
            "learner": self.learner,
            "learner_params": dict(self.learner_params),
            "n": self.n,
            "gloo": self.gloo,
            "seed": self.seed,
            "classes": list(self.classes),
            "attributes": list(self.attributes),
            "objects": list(record.objects),
            "sizes": dict(record.sizes),
            "group_ids": list(record.group_ids),
            **record.to_dict(),
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> TableMerge:
        """The run :meth:`to_dict` wrote."""
        record = MergeRecord.from_dict(
            data,
            objects=[str(o) for o in data["objects"]],
            sizes={str(k): int(v) for k, v in data["sizes"].items()},
            n=int(data["n"]),
            gloo=str(data["gloo"]),
        )
        return cls(
            input=str(data["input"]),
            learner=str(data["learner"]),
            learner_params=dict(data["learner_params"]),
            n=int(data["n"]),
            gloo=str(data["gloo"]),
            seed=int(data["seed"]),
            classes=[str(c) for c in data["classes"]],
            attributes=[str(a) for a in data["attributes"]],
            record=record,
            version=str(data["ermtrace_version"]),
        )

    def write(self, path: Path) -> None:
        """:meth:`to_dict` as JSON (strict: no NaN), written atomically; parents created."""
        from ermtrace.files import write_text

        text = json.dumps(self.to_dict(), indent=2, allow_nan=False) + "\n"
        write_text(path, text, parents=True)


def merge_table(
    path: Path,
    learner: str = "c45",
    n: int = 5,
    *,
    learner_params: Mapping[str, Any] | None = None,
    object_column: str = "object",
    label_column: str = "label",
    gloo_folds: int | None = None,
    seed: int = 0,
) -> TableMerge:
    """Run ERM with ``learner`` (and ``learner_params``) and threshold ``n`` over the
    objects of the learning-set table at ``path``; ``gloo_folds``: GLOO by
    generalized K-fold CV seeded with ``seed`` (None: exact leave-one-out). Bad input
    (the file, the options, a learner failing on these sets) raises InputError."""
    from ermtrace import __version__
    from ermtrace.config import AnalysisConfig
    from ermtrace.engine.erm import merge
    from ermtrace.engine.gloo import KFoldCV
    from ermtrace.files import read_table
    from ermtrace.learningsets import LearningSets

    params = dict(learner_params or {})
    # the analysis's rules for these options (n >= 1, gloo_folds >= 2, seed >= 0)
    config = AnalysisConfig(
        learner=learner, learner_params=params, n=n, gloo_folds=gloo_folds, seed=seed
    )
    estimator = config.make_learner(engine=False)
    table = read_table(path, text_columns=(object_column,))
    try:
        sets = LearningSets.from_table(
            table, object_column=object_column, label_column=label_column
        )
    except ValueError as exc:
        raise InputError(path, str(exc)) from None
    if len(sets) == 0:
        raise InputError(path, "no rows")
    cv = KFoldCV(gloo_folds, seed) if gloo_folds else None
    try:
        result = merge(sets, estimator, n=n, cv=cv, fit_models=False, vectors=False)
    except ValueError as exc:
        raise InputError(path, f"the learner failed on these sets: {exc}") from None
    return TableMerge(
        input=str(path),
        learner=learner,
        learner_params=params,
        n=n,
        gloo=result.record.gloo,
        seed=seed,
        classes=[str(c) for c in sets.classes],
        attributes=list(sets.columns),
        record=result.record,
        version=__version__,
    )


__all__ = ["TableMerge", "merge_table"]
