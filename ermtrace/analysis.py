"""One analysis: learning sets + learner + strategies + evaluation -> typed slice results.

Shared by ``analyze``, ``compare`` and each repetition of ``sweep``, so all three
compute the same numbers the same way. It replays the LEARNING-LOOP
(``ermtrace.engine.loop.replay``, which also scores: a test set, or prequentially the
next u steps), then keeps of each slice what the report shows
(``ermtrace.report.build.SliceReport``: groups, purity, scores, the strategy's record).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import partial
from typing import Any

from ermtrace.config import AnalysisConfig
from ermtrace.engine.cost import SearchEstimate, duration, estimate
from ermtrace.engine.strategies import (
    ALL_STRATEGIES,
    NEEDS_GROUND_TRUTH,
    PAIR_SEARCH,
    PAPER_STRATEGIES,
    lookup,
)
from ermtrace.errors import AnalysisError, InputError
from ermtrace.evaluation import Evaluation, scored_objects
from ermtrace.learningsets import LearningSets
from ermtrace.report.build import SliceReport, slice_report
from ermtrace.report.merge_summary import SummarySink
from ermtrace.report.pair_table import PairSpool


@dataclass
class AnalysisResult:
    """Typed report slices and runs rows of one replay."""

    slices: list[SliceReport]
    runs: list[dict[str, Any]]
    strategies: list[str]
    objects: list[str]
    scored: str
    scored_objects: list[str]
    last_actions: int
    evaluated: list[int] = field(default_factory=list)
    """The action counts the strategies ran at (every u-th, or the chosen ``slices``)."""
    chosen: bool = False
    """True when ``slices`` chose them (``--slices``), False for every u actions."""
    pairs: PairSpool | None = None
    """Every pair ERM evaluated, slice by slice (None: not kept, ``keep_pairs=False``)."""


def applicable_strategies(
    requested: Sequence[str] | None, ground_truth: bool, every: bool = False
) -> list[str]:
    """The strategies to run: the requested ones (checked), or else the applicable ones
    of the paper's four (``every``: of all strategies, Split included); names from the
    strategy registry (``ermtrace/engine/strategies.py``)."""
    if not requested:
        pool = ALL_STRATEGIES if every else PAPER_STRATEGIES
        return [s for s in pool if ground_truth or s not in NEEDS_GROUND_TRUTH]
    out: list[str] = []
    for name in requested:
        try:
            canonical = lookup(name).name
        except ValueError as exc:
            raise InputError(None, str(exc)) from None
        if canonical in NEEDS_GROUND_TRUTH and not ground_truth:
            raise InputError(
                None,
                f"strategy {canonical} needs ground-truth behaviours, which "
                "this log does not have (add a behaviour-labels file in --map)",
            )
        if canonical not in out:
            out.append(canonical)
    return out


def search_estimate(
    sets: LearningSets, n: int, points: Sequence[int], learner: str, searches: int = 1
) -> SearchEstimate:
    """The pair search's cost over the slices at ``points`` (docs/engine.md's model,
    :mod:`ermtrace.engine.cost`): what the refusal says and the bench checks."""
    sizes = (list(sets.upto(a).sizes().values()) for a in points)
    return estimate(sizes, learner, n, searches)


def _cost_text(cost: SearchEstimate, slices: int, jobs: int) -> str:
    wall = f", {duration(cost.seconds / jobs)} with --jobs {jobs}" if jobs > 1 else ""
    return (
        f"the run would take about {duration(cost.seconds)} of CPU{wall} "
        f"({cost.pairs:,} pairs over {slices} slice(s), {cost.learner}'s speed on this "
        "project's machine, docs/engine.md)"
    )


def check_pair_search(
    sets: LearningSets,
    n: int,
    points: Sequence[int],
    max_objects: int | None,
    learner: str = "nbc",
    searches: int = 1,
    jobs: int = 1,
) -> None:
    """Refuse a pair search over more than ``max_objects`` objects: one with k objects
    of at least n examples evaluates k(k-1)/2 pairs, and more after each merge, each
    a leave-one-out over the pair's merged examples. Objects below n never enter it
    (ERM lists them once per slice), so however many there are they do not count.
    The refusal says how long the run would take (``search_estimate``) for
    ``searches`` pair-search strategies at each of the slices at ``points``."""
    if max_objects is None:
        return
    actions = max(points)
    searched = sum(size >= max(n, 1) for size in sets.upto(actions).sizes().values())
    if searched > max_objects:
        cost = search_estimate(sets, n, points, learner, searches)
        raise InputError(
            None,
            f"{searched:,} objects have at least n = {n} examples by action {actions}: "
            f"{_cost_text(cost, len(points), jobs)}; limit: {max_objects:,} objects "
            f"(raise it with --max-objects {searched}, or raise n, or run fewer slices "
            "with --slices or a larger -u)",
        )


def run_analysis(
    sets: LearningSets,
    config: AnalysisConfig,
    evaluation: Evaluation,
    *,
    repetition: int = 0,
    every: bool = False,
    progress: Callable[[int, int], None] | None = None,
    search_progress: Callable[[int, int], None] | None = None,
    keep_pairs: bool = True,
) -> AnalysisResult:
    """Replay the LEARNING-LOOP over ``sets`` with ``config``'s options and score each
    slice per ``evaluation``.

    Ground truth comes from the sets' behaviour labels (give them to
    ``LearningSets.from_observations``); scoring is the engine's
    (:mod:`ermtrace.engine.scoring`): box average over static objects, else over all.
    ``progress(done, total)`` is called after each slice when the slices are replayed
    one by one (``config.jobs == 1``, or ERM's pair search spread over ``config.jobs``
    worker processes or the Dask cluster at ``config.scheduler``; the same results:
    slices are independent and a spread search decides as one worker does); when
    several workers replay whole slices (no ERM), once at the end.
    ``search_progress(evaluated, merges)`` follows ERM's pair search inside a slice
    (:data:`ermtrace.engine.erm.PROGRESS_EVERY`). ``config.gloo_folds``: ERM's GLOO
    by generalized K-fold CV seeded with ``config.seed`` (an approximation); None is
    exact leave-one-out. ``config.slices``: run the strategies only after these numbers
    of actions (each between 1 and the log's action steps) instead of every u actions;
    the prequential scores still predict the next u steps. No ``config.strategies``
    runs the paper's four, or with ``every`` all strategies (Split too).
    ``config.max_objects``: refuse (InputError) when more objects than this enter the
    pair search (None: no limit).

    Each slice is kept as its report entry as soon as it is done: ERM's record
    summarized (``config.top_rejected`` rejected pairs listed) and, with
    ``keep_pairs``, every pair it evaluated appended to the result's ``pairs`` spool
    (on disk). When the slices run one by one, ERM streams its pairs there as it
    evaluates them (``erm.merge(sink=...)``), so memory holds ERM's candidates, not
    the slice's evaluated pairs.
    """
    from ermtrace.engine.loop import replay, slice_points
    from ermtrace.engine.strategies import ERM, Split

    if not len(sets) or sets.n_actions() == 0 or not any(len(s) for s in sets.sets):
        raise InputError(
            None, "the log gives no examples (no object is observed at two consecutive steps)"
        )
    behaviours = sets.behaviours()
    ground_truth = all(behaviours.get(o) for o in sets.ids)
    names = applicable_strategies(config.strategies, ground_truth, every)
    # Encodable sets take the encoded path only, where nbc's and c45's scikit-learn-free
    # forms compute what the estimators do (and a run never imports scikit-learn for it).
    estimator = config.make_learner(engine=sets.encodable())
    u, n, seed, slices = config.u, config.n, config.seed, config.slices
    gloo_folds, n_jobs = config.gloo_folds, config.jobs
    prequential = evaluation.source == "prequential"
    test: Any = "prequential" if prequential else evaluation.test
    if not slices and sets.n_actions() < u:
        raise InputError(
            None,
            f"the log has {sets.n_actions()} action steps, fewer than u = {u}: no slice to analyse",
        )
    chosen = bool(slices)
    points = (
        chosen_slices(slices, sets.n_actions()) if slices else slice_points(sets.n_actions(), u)
    )
    if PAIR_SEARCH & set(names):
        check_pair_search(
            sets,
            n,
            points,
            config.max_objects,
            config.learner,
            len(PAIR_SEARCH & set(names)),
            n_jobs,
        )
    pairs = PairSpool(config.pair_table) if keep_pairs else None
    done: dict[tuple[int, str], tuple[SliceReport, Any]] = {}

    def take(sl: Any) -> None:
        # each slice keeps only what the report shows (its record summarized, its
        # pairs spooled to disk, no models), as soon as it is done
        score = sl.prequential if prequential else sl.score
        entry = slice_report(
            sl.strategy,
            sl.actions,
            sl.groups,
            sl.record,
            None if score is None else score.ca,
            None if score is None else score.box_average,
            behaviours if ground_truth else None,
            top_rejected=config.top_rejected,
            pairs=pairs,
        )
        done[(sl.actions, sl.strategy)] = (entry, score)

    workers = None
    if (n_jobs > 1 or config.scheduler) and PAIR_SEARCH & set(names):
        # the pair search (ERM's, Split's) dominates an analysis: spread each slice's
        # over the workers and replay the slices one after another (docs/engine.md)
        from ermtrace.engine.search import PairWorkers

        if config.scheduler:
            workers = PairWorkers.dask(config.scheduler, sets, estimator)
        else:
            workers = PairWorkers.local(sets, estimator, n_jobs)
    try:
        if n_jobs == 1 or workers is not None:
            for k, a in enumerate(points, start=1):
                # ERM hands each evaluated pair to this slice's sink (spooled to disk,
                # summarized) as it is judged: no record of every pair is kept
                sink = (
                    partial(pairs.slice, "ERM", a, config.top_rejected)
                    if pairs is not None
                    else partial(SummarySink, config.top_rejected)
                )
                run: list[Any] = [
                    ERM(gloo_folds, seed, search_progress, workers=workers, sink=sink)
                    if s == "ERM"
                    else Split(workers=workers)
                    if s == "Split"
                    else s
                    for s in names
                ]
                replay(
                    sets,
                    estimator,
                    run,
                    u=u,
                    n=n,
                    test=test,
                    n_jobs=1,
                    actions=[a],
                    seed=seed,
                    keep_models=False,
                    gloo_folds=gloo_folds,
                    on_result=take,
                )
                if progress is not None:
                    progress(k, len(points))
        else:
            replay(
                sets,
                estimator,
                names,
                u=u,
                n=n,
                test=test,
                n_jobs=n_jobs,
                actions=points,
                seed=seed,
                keep_models=False,
                gloo_folds=gloo_folds,
                on_result=take,
            )
            if progress is not None:
                progress(len(points), len(points))
    except (InputError, AnalysisError):
        raise
    except ValueError as exc:
        raise AnalysisError(f"the analysis failed: {exc}") from exc
    finally:
        if workers is not None:
            workers.close()
        if pairs is not None:
            pairs.close()
    # back to task order (slices, then strategies), whatever order they finished in
    rank = {name: k for k, name in enumerate(names)}
    entries: list[SliceReport] = []
    runs: list[dict[str, Any]] = []
    scored, boxes = scored_objects(behaviours, sets.ids)
    last = 0
    for key in sorted(done, key=lambda key: (key[0], rank.get(key[1], len(rank)))):
        entry, score = done[key]
        if score is not None:
            scored, boxes = score.averaged_over, list(score.scored)
        entries.append(entry)
        runs.append(
            {
                "repetition": repetition,
                "strategy": entry.strategy,
                "actions": entry.actions,
                "ca": None if score is None else score.box_average,
            }
        )
        last = max(last, entry.actions)
    return AnalysisResult(
        entries, runs, names, sets.ids, scored, boxes, last, list(points), chosen, pairs
    )


def chosen_slices(slices: Sequence[int], n_actions: int) -> list[int]:
    """The chosen action counts, checked against the log's number of action steps."""
    points = sorted({int(a) for a in slices})
    if points and points[0] < 1:
        raise InputError(None, f"--slices: action counts must be at least 1, got {points[0]}")
    beyond = [a for a in points if a > n_actions]
    if beyond:
        raise InputError(
            None, f"--slices: {beyond[0]} actions is beyond the log's {n_actions} action steps"
        )
    return points
