"""A log made ready for an analysis: ingest -> learning sets -> evaluation source.

One chain for ``analyze``/``compare`` (``ermtrace/pipeline.py``) and for each
repetition of a sweep (``ermtrace/repetitions.py``), so both read, clean and score a
log the same way. :func:`prepare` reads a log file; :func:`prepared_run` takes a
simgen run, which has no file (its observations and dense test grid are in memory).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pandas as pd

from ermtrace import evaluation
from ermtrace.config import AnalysisConfig
from ermtrace.errors import InputError
from ermtrace.evaluation import Evaluation
from ermtrace.learningsets import LearningSets
from ermtrace.relation import DIST, Relation, bad_relation, check_relation

if TYPE_CHECKING:
    from ermtrace.ingest import IngestResult
    from ermtrace.ingest.mapping import LogMapping


@dataclass(eq=False)
class Prepared:
    """What an analysis of one log starts from."""

    sets: LearningSets
    evaluation: Evaluation
    ingested: IngestResult | None = None
    """The ingest result (None for a simgen run)."""


def prepare(
    log: str | Path,
    config: AnalysisConfig,
    *,
    mapping: LogMapping | None = None,
    test: str | Path | pd.DataFrame | None = None,
    on_warning: Callable[[str], None] | None = None,
) -> Prepared:
    """Read ``log`` (with ``mapping``), apply ``config.strict``, build its learning sets
    and its evaluation source: ``test`` (a file or a DataFrame), else the test set
    the log ships, else prequential scoring. ``on_warning`` gets each warning."""
    from ermtrace.ingest import load
    from ermtrace.ingest.mapping import MappingError

    relation = config.relation
    try:
        ingested = load(Path(log), mapping)
    except MappingError as exc:
        # the actions' bins (or another mapping problem) and a relation's own problems
        # are one error, so a bad relation is fixed in one go
        own = [] if relation.is_paper else relation.problems()
        if not own:
            raise
        raise InputError(
            exc.path, bad_relation(relation.name, [*exc.problems, *own], relation.source)
        ) from None
    ingested.check_strict(config.strict)
    if on_warning is not None:
        for warning in ingested.warnings:
            on_warning(str(warning))
    if not relation.is_paper:
        check_relation(relation, ingested.observations, ingested.positions, str(log))
    sets = learning_sets(
        ingested.observations,
        ingested.behaviours,
        config.exclude_interrupted,
        str(log),
        relation,
        ingested.positions,
    )
    ev = evaluation_source(test, mapping, config, ingested.test_set, str(log))
    check_test_actions(ev, sets, test if isinstance(test, str | Path) else log)
    return Prepared(sets, ev, ingested)


def check_test_actions(ev: Evaluation, sets: LearningSets, source: str | Path) -> None:
    """Refuse a test set whose actions the log's action set lacks: the learners would
    meet a value they never had a code for (``source`` is the file to name)."""
    actions = sets.actions
    if ev.test is None or actions is None or "action" not in ev.test.columns:
        return
    unknown = sorted(set(ev.test["action"].astype(str)) - {str(a) for a in actions})
    if unknown:
        raise InputError(
            source,
            f"test set action(s) {unknown[:5]} are not in the log's action set "
            f"[{', '.join(map(str, actions))}]",
        )


def prepared_run(run: Any, config: AnalysisConfig, label: str) -> Prepared:
    """A simgen run (``simgen.run.SimRun``) as :func:`prepare` makes a log: its
    observations, behaviours and dense test grid (``label`` names it in the report)."""
    behaviours = dict(run.metadata.get("behaviours") or {}) or None
    relation = config.relation
    positions = getattr(run, "positions", None)
    if not relation.is_paper:
        check_relation(relation, run.observations, positions, label)
    sets = learning_sets(
        run.observations, behaviours, config.exclude_interrupted, None, relation, positions
    )
    return Prepared(sets, evaluation.shipped_for(run.testgrid, label, relation, config.u))


def learning_sets(
    observations: Any,
    behaviours: Mapping[str, str] | None,
    exclude_interrupted: bool,
    path: str | None,
    relation: Relation = DIST,
    positions: pd.DataFrame | None = None,
) -> LearningSets:
    """Learning sets of ``relation`` from an observations table, with the log's
    behaviour labels (``positions``: the objects' own, for the motion columns)."""
    try:
        return LearningSets.from_observations(
            observations,
            exclude_interrupted,
            behaviours=behaviours,
            relation=relation,
            positions=positions,
        )
    except ValueError as exc:
        raise InputError(path, str(exc)) from None


def evaluation_source(
    test: str | Path | pd.DataFrame | None,
    mapping: LogMapping | None,
    config: AnalysisConfig,
    shipped: pd.DataFrame | None,
    label: str,
) -> Evaluation:
    """The evaluation source: ``test``, else the log's own test set, else prequential."""
    relation = config.relation
    if isinstance(test, pd.DataFrame):
        table = evaluation.check_test_table(None, test, relation)
        return evaluation.Evaluation(
            "file", f"a test table given in Python ({len(table)} examples)", table
        )
    if test is not None:
        return evaluation.load_test_file(Path(test), mapping, config.exclude_interrupted, relation)
    if shipped is not None:
        return evaluation.shipped_for(shipped, label, relation, config.u)
    return evaluation.prequential(config.u)
