"""LEARNING-LOOP, replayed offline.

After every u actions (u, 2u, ... up to the trace length), the examples so far
(``step < a``) become learning sets, each strategy groups the objects, one model per
group is fitted, and the models are scored; every slice starts again from the
single objects. Slices are independent, so ``replay`` runs each (slice, strategy)
as one joblib task in worker processes; results come back in task order and each
task is deterministic (given a deterministic learner), so they are identical for
any ``n_jobs``.

Scoring (``test=``):

- a DataFrame: a shared test set (attribute columns and ``label``): CA per object
  and the box average (:mod:`ermtrace.engine.scoring`);
- ``"prequential"``: each slice's models predict the examples of the next u steps
  (``a <= step < a + u``) of each object — the robot's next actions, scored as it
  would meet them. The last slice has no next steps when the trace ends there;
  :func:`prequential_scores` does the same after the fact from kept models;
- None: no scoring (groups, merge records and models only).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import pandas as pd

from ermtrace.engine.gloo import KFoldCV
from ermtrace.engine.memo import open_memo, sharing
from ermtrace.engine.scoring import Score, TestSet, score_own_examples, score_test_set
from ermtrace.engine.strategies import (
    NEEDS_GROUND_TRUTH,
    PAPER_STRATEGIES,
    Strategy,
    by_name,
    fit_group_models,
)
from ermtrace.learners.encoded import supports_encoded
from ermtrace.learningsets import LearningSets

if TYPE_CHECKING:
    from ermtrace.engine.erm import MergeRecord
    from ermtrace.engine.split import SplitRecord

DEFAULT_STRATEGIES = PAPER_STRATEGIES


def slice_points(total_actions: int, u: int, actions: Sequence[int] | None = None) -> list[int]:
    """``[u, 2u, ...]`` up to ``total_actions`` (or the given action counts)."""
    if actions is not None:
        return sorted({int(a) for a in actions if int(a) > 0})
    if u < 1:
        raise ValueError(f"u must be at least 1, got {u}")
    return list(range(u, total_actions + 1, u))


@dataclass(eq=False)
class SliceResult:
    actions: int
    strategy: str
    sizes: dict[str, int]
    groups: list[list[str]]
    group_ids: list[str]
    record: MergeRecord | SplitRecord | None = None
    """ERM's MergeRecord, Split's SplitRecord (None for the other strategies)."""
    models: dict[str, Any] | None = None
    score: Score | None = None
    prequential: Score | None = None
    elapsed_s: float = field(default=0.0, compare=False)

    @property
    def ca(self) -> dict[str, float | None] | None:
        return self.score.ca if self.score is not None else None

    @property
    def box_average(self) -> float | None:
        return self.score.box_average if self.score is not None else None

    def to_dict(self, timing: bool = False) -> dict[str, Any]:
        out: dict[str, Any] = {
            "actions": self.actions,
            "strategy": self.strategy,
            "sizes": dict(self.sizes),
            "groups": [list(g) for g in self.groups],
            "group_ids": list(self.group_ids),
            "record": self.record.to_dict() if self.record is not None else None,
            "models": {k: repr(v) for k, v in self.models.items()}
            if self.models is not None
            else None,
            "score": self.score.to_dict() if self.score is not None else None,
            "prequential": self.prequential.to_dict() if self.prequential is not None else None,
        }
        if timing:
            out["elapsed_s"] = self.elapsed_s
        return out


@dataclass(eq=False)
class LoopResult:
    u: int
    n: int
    learner: str
    strategies: list[str]
    total_actions: int
    test: str | None
    gloo: str
    slices: list[SliceResult]

    def for_strategy(self, name: str) -> list[SliceResult]:
        return [s for s in self.slices if s.strategy == name]

    def curve(self, name: str, prequential: bool = False) -> list[tuple[int, float | None]]:
        """``[(actions, box average)]`` for one strategy."""
        out = []
        for s in self.for_strategy(name):
            sc = s.prequential if prequential else s.score
            out.append((s.actions, sc.box_average if sc is not None else None))
        return out

    def to_frame(self) -> pd.DataFrame:
        """One row per (slice, strategy): actions, strategy, box average, groups count."""
        rows = []
        for s in self.slices:
            rows.append(
                {
                    "actions": s.actions,
                    "strategy": s.strategy,
                    "box_average": s.box_average,
                    "prequential": s.prequential.box_average if s.prequential is not None else None,
                    "n_groups": len(s.groups),
                }
            )
        return pd.DataFrame(rows)

    def to_dict(self, timing: bool = False) -> dict[str, Any]:
        return {
            "u": self.u,
            "n": self.n,
            "learner": self.learner,
            "strategies": list(self.strategies),
            "total_actions": self.total_actions,
            "test": self.test,
            "gloo": self.gloo,
            "slices": [s.to_dict(timing) for s in self.slices],
        }


def _cost(strategy: Strategy, actions: int) -> float:
    """Rough relative cost of a task, only to schedule the heavy ones first."""
    heavy = getattr(strategy, "name", "") in ("ERM", "Split")
    return float(actions) ** 2 * (100.0 if heavy else 1.0)


def run_slice(
    sets: LearningSets,
    actions: int,
    strategy: Strategy,
    learner: Any,
    n: int = 5,
    test: pd.DataFrame | TestSet | None = None,
    next_examples: LearningSets | None = None,
    keep_models: bool = True,
    label_column: str = "label",
) -> SliceResult:
    """One slice: ``sets`` already cut to the first ``actions`` actions."""
    start = time.perf_counter()
    grouping = strategy.group(sets, learner, n)
    models = fit_group_models(sets, grouping, learner)
    memo = open_memo(sets)
    score = None
    if test is not None:
        score = score_test_set(
            sets, grouping.groups, grouping.group_ids, models, test, label_column, memo=memo
        )
    preq = None
    if next_examples is not None:
        preq = score_own_examples(
            sets, next_examples, grouping.groups, grouping.group_ids, models, memo=memo
        )
    return SliceResult(
        actions=actions,
        strategy=strategy.name,
        sizes=sets.sizes(),
        groups=grouping.groups,
        group_ids=grouping.group_ids,
        record=grouping.record,
        models=models if keep_models else None,
        score=score,
        prequential=preq,
        elapsed_s=time.perf_counter() - start,
    )


def replay(
    sets: LearningSets,
    learner: Any,
    strategies: Sequence[str | Strategy] | None = None,
    u: int = 5,
    n: int = 5,
    test: pd.DataFrame | str | None = None,
    n_jobs: int = 1,
    actions: Sequence[int] | None = None,
    gloo_folds: int | None = None,
    seed: int = 0,
    keep_models: bool = True,
    label_column: str = "label",
    on_result: Callable[[SliceResult], None] | None = None,
) -> LoopResult:
    """Replay the LEARNING-LOOP over ``sets``.

    ``strategies``: names or instances; default NoMerging, MergeAll, ERM, and Oracle
    when the sets have behaviour labels. ``gloo_folds``/``seed`` configure ERM
    strategies given by name. ``test``: a DataFrame, ``"prequential"`` or None (see
    module doc). ``n_jobs``: joblib workers (processes); -1 for all cores.
    ``on_result(slice result)``: called with each (slice, strategy) result as soon as
    it is done instead of keeping it (the returned ``slices`` are then empty), so a
    caller can keep what it needs of each record and let the rest go; with several
    workers in the order they are dispatched (heaviest first), else in task order.
    """
    if strategies is None:
        strategies = [
            s for s in DEFAULT_STRATEGIES if s not in NEEDS_GROUND_TRUTH or sets.has_behaviours()
        ]
    strats: list[Strategy] = []
    for s in strategies:
        if isinstance(s, str) and s.strip().lower() == "erm":
            strats.append(by_name(s, gloo_folds=gloo_folds, seed=seed))
        else:
            strats.append(by_name(s))
    prequential = isinstance(test, str)
    if prequential and test != "prequential":
        raise ValueError(f"test must be a DataFrame, 'prequential' or None, not {test!r}")
    if supports_encoded(learner):
        sets.encode()  # once for the whole replay: every slice takes rows of these arrays
    total = sets.n_actions()
    points = slice_points(total, u, actions)
    table = TestSet.prepare(test, sets, label_column) if isinstance(test, pd.DataFrame) else None

    def cuts():
        for a in points:
            yield a, sets.upto(a), (sets.between(a, a + u) if prequential else None)

    if n_jobs == 1 or len(points) * len(strats) <= 1:
        # one slice at a time; its strategies share the models (and scores) they have
        # in common, e.g. NoMerging's and ERM's single objects (same data, same fit)
        results = []
        for a, cut, nxt in cuts():
            with sharing(cut):
                for st in strats:
                    done = run_slice(cut, a, st, learner, n, table, nxt, keep_models, label_column)
                    if on_result is not None:
                        on_result(done)
                    else:
                        results.append(done)
    else:
        tasks = [(cut, a, st, nxt) for a, cut, nxt in cuts() for st in strats]
        from joblib import Parallel, delayed

        # heaviest first (ERM's cost grows with the square of the set sizes), one task
        # per dispatch, then back to task order: the results do not depend on it
        order = sorted(range(len(tasks)), key=lambda k: -_cost(tasks[k][2], tasks[k][1]))
        # results as they come back (in dispatch order): each can be handed on and
        # dropped before the next, rather than all held at once
        arriving = Parallel(n_jobs=n_jobs, backend="loky", batch_size=1, return_as="generator")(
            delayed(run_slice)(
                tasks[k][0],
                tasks[k][1],
                tasks[k][2],
                learner,
                n,
                table,
                tasks[k][3],
                keep_models,
                label_column,
            )
            for k in order
        )
        by_task: dict[int, SliceResult] = {}
        for k, result in zip(order, arriving, strict=True):
            if on_result is not None:
                on_result(result)
            else:
                by_task[k] = result
        results = [by_task[k] for k in sorted(by_task)]
    gloo = KFoldCV(gloo_folds, seed).describe() if gloo_folds else "leave-one-out"
    return LoopResult(
        u=u,
        n=n,
        learner=repr(learner),
        strategies=[s.name for s in strats],
        total_actions=total,
        test="prequential" if prequential else ("test set" if test is not None else None),
        gloo=gloo,
        slices=list(results),
    )


def prequential_scores(sets: LearningSets, result: SliceResult, u: int) -> Score:
    """Score a kept slice's models on the next u steps of each object's examples
    (``result.actions <= step < result.actions + u``); ``sets`` is the full collection."""
    if result.models is None:
        raise ValueError("this slice kept no models (replay(..., keep_models=False))")
    cut = sets.upto(result.actions)
    nxt = sets.between(result.actions, result.actions + u)
    return score_own_examples(cut, nxt, result.groups, result.group_ids, result.models)


__all__ = [
    "DEFAULT_STRATEGIES",
    "LoopResult",
    "SliceResult",
    "prequential_scores",
    "replay",
    "run_slice",
    "slice_points",
]
