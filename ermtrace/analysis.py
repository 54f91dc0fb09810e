"""One analysis: learning sets + learner + strategies + evaluation -> typed slice results.

Shared by ``analyze``, ``compare`` and each repetition of ``sweep``, so all three
compute the same numbers the same way. It replays the LEARNING-LOOP
(``ermtrace.engine.loop.replay``, which also scores: a test set, or prequentially the
next u steps), then keeps of each slice what the report shows
(``ermtrace.report.build.SliceReport``: groups, purity, scores, the strategy's record).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from ermtrace.errors import AnalysisError, InputError
from ermtrace.evaluation import Evaluation, scored_objects
from ermtrace.learningsets import LearningSets
from ermtrace.report.build import SliceReport, slice_report

#: Every strategy: the paper's four in the paper's order, then Split (docs/strategies.md).
ALL_STRATEGIES = ("NoMerging", "MergeAll", "Oracle", "ERM", "Split")
#: What analyze and sweep run when no strategy is named: the paper's four (so their
#: reports and sweep caches mean what they meant before Split existed); compare runs all.
PAPER_STRATEGIES = ("NoMerging", "MergeAll", "Oracle", "ERM")
NEEDS_GROUND_TRUTH = frozenset({"Oracle"})
PAIR_SEARCH = frozenset({"ERM", "Split"})
MAX_OBJECTS = 200
"""Default limit on the objects entering ERM's (or Split's) pair search: those with at
least n examples at the last slice. Above it the analysis is refused before it starts
(``max_objects`` / ``--max-objects`` raise it); the cost is in docs/engine.md."""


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


def applicable_strategies(
    requested: Sequence[str] | None, ground_truth: bool, every: bool = False
) -> list[str]:
    """The strategies to run: the requested ones (checked), or else the applicable ones
    of the paper's four (``every``: of all strategies, Split included)."""
    if not requested:
        pool = ALL_STRATEGIES if every else PAPER_STRATEGIES
        return [s for s in pool if ground_truth or s not in NEEDS_GROUND_TRUTH]
    by_lower = {s.lower(): s for s in ALL_STRATEGIES}
    out: list[str] = []
    for name in requested:
        canonical = by_lower.get(name.lower())
        if canonical is None:
            raise InputError(
                None, f"unknown strategy {name!r}; choose from {', '.join(ALL_STRATEGIES)}"
            )
        if canonical in NEEDS_GROUND_TRUTH and not ground_truth:
            raise InputError(
                None,
                f"strategy {canonical} needs ground-truth behaviours, which "
                "this log does not have (add a behaviour-labels file in --map)",
            )
        if canonical not in out:
            out.append(canonical)
    return out


def check_pair_search(sets: LearningSets, n: int, actions: int, max_objects: int | None) -> None:
    """Refuse a pair search over more than ``max_objects`` objects: one with k objects
    of at least n examples evaluates k(k-1)/2 pairs, and more after each merge, each
    a leave-one-out over the pair's merged examples (objects below n never enter it)."""
    if max_objects is None:
        return
    searched = sum(size >= max(n, 1) for size in sets.upto(actions).sizes().values())
    if searched > max_objects:
        raise InputError(
            None,
            f"{searched:,} objects have at least n = {n} examples by action {actions}: "
            f"ERM's pair search would evaluate at least {searched * (searched - 1) // 2:,} "
            f"pairs per slice (limit: {max_objects:,} objects; raise it with "
            f"--max-objects {searched} at the cost of a long run, see docs/engine.md, "
            f"or raise n)",
        )


def learning_sets(
    observations: Any,
    behaviours: Mapping[str, str] | None,
    exclude_interrupted: bool,
    path: str | None,
) -> LearningSets:
    """Learning sets from an observations table, with the log's behaviour labels."""
    try:
        return LearningSets.from_observations(
            observations, exclude_interrupted, behaviours=behaviours
        )
    except ValueError as exc:
        raise InputError(path, str(exc)) from None


def analyse(
    sets: LearningSets,
    learner: str,
    learner_params: Mapping[str, Any],
    strategies: Sequence[str] | None,
    u: int,
    n: int,
    evaluation: Evaluation,
    repetition: int = 0,
    seed: int = 0,
    n_jobs: int = 1,
    progress: Callable[[int, int], None] | None = None,
    gloo_folds: int | None = None,
    slices: Sequence[int] | None = None,
    every: bool = False,
    max_objects: int | None = MAX_OBJECTS,
    search_progress: Callable[[int, int], None] | None = None,
) -> AnalysisResult:
    """Replay the LEARNING-LOOP over ``sets`` and score each slice per ``evaluation``.

    Ground truth comes from the sets' behaviour labels (give them to
    ``LearningSets.from_observations``); scoring is the engine's
    (:mod:`ermtrace.engine.scoring`): box average over static objects, else over all.
    ``progress(done, total)`` is called after each slice when ``n_jobs == 1`` (the
    slices are then replayed one by one, which gives the same results: they are
    independent); with several workers, once at the end. ``search_progress(evaluated,
    merges)`` follows ERM's pair search inside a slice (``n_jobs == 1`` only;
    :data:`ermtrace.engine.erm.PROGRESS_EVERY`). ``gloo_folds``: ERM's GLOO
    by generalized K-fold CV seeded with ``seed`` (an approximation); None is exact
    leave-one-out. ``slices``: run the strategies only after these numbers of actions
    (each between 1 and the log's action steps) instead of every u actions; the
    prequential scores still predict the next u steps.
    ``strategies=None`` runs the paper's four, or with ``every`` all strategies
    (Split too). ``max_objects``: refuse (InputError) when more objects than this
    enter the pair search (None: no limit).
    """
    from ermtrace.engine.loop import replay, slice_points
    from ermtrace.engine.strategies import ERM
    from ermtrace.learners import make, make_for_engine

    if not len(sets) or sets.n_actions() == 0 or not any(len(s) for s in sets.sets):
        raise InputError(
            None, "the log gives no examples (no object is observed at two consecutive steps)"
        )
    behaviours = sets.behaviours()
    ground_truth = all(behaviours.get(o) for o in sets.ids)
    names = applicable_strategies(strategies, ground_truth, every)
    # Encodable sets take the encoded path only, where nbc's and c45's scikit-learn-free
    # forms compute what the estimators do (and a run never imports scikit-learn for it).
    build = make_for_engine if sets.encodable() else make
    try:
        estimator = build(learner, **dict(learner_params))
    except ValueError as exc:
        raise InputError(None, str(exc)) from None
    _seed_learner(estimator, learner_params, seed)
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
        check_pair_search(sets, n, max(points), max_objects)
    entries: list[SliceReport] = []
    runs: list[dict[str, Any]] = []
    scored, boxes = scored_objects(behaviours, sets.ids)
    last = 0

    def report(slices: Sequence[Any]) -> None:
        # each slice keeps only what the report shows (its record, without error
        # vectors, and no models), as soon as it is done
        nonlocal scored, boxes, last
        for sl in slices:
            score = sl.prequential if prequential else sl.score
            ca = None if score is None else score.ca
            box = None if score is None else score.box_average
            if score is not None:
                scored, boxes = score.averaged_over, list(score.scored)
            entries.append(
                slice_report(
                    sl.strategy,
                    sl.actions,
                    sl.groups,
                    sl.record,
                    ca,
                    box,
                    behaviours if ground_truth else None,
                )
            )
            runs.append(
                {
                    "repetition": repetition,
                    "strategy": sl.strategy,
                    "actions": sl.actions,
                    "ca": box,
                }
            )
            last = max(last, sl.actions)

    try:
        if n_jobs == 1:
            run: list[Any] = [
                ERM(gloo_folds, seed, search_progress) if s == "ERM" else s for s in names
            ]
            for k, a in enumerate(points, start=1):
                report(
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
                    ).slices
                )
                if progress is not None:
                    progress(k, len(points))
        else:
            report(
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
                ).slices
            )
            if progress is not None:
                progress(len(points), len(points))
    except (InputError, AnalysisError):
        raise
    except ValueError as exc:
        raise AnalysisError(f"the analysis failed: {exc}") from exc
    return AnalysisResult(entries, runs, names, sets.ids, scored, boxes, last, list(points), chosen)


def parse_slices(text: str | None) -> list[int] | None:
    """``"100,500,1000"`` -> ``[100, 500, 1000]`` (the ``--slices`` option; None for none)."""
    if text is None or not text.strip():
        return None
    out = []
    for part in text.split(","):
        part = part.strip()
        try:
            value = int(part)
        except ValueError:
            raise InputError(
                None,
                f"--slices takes action counts separated by commas, "
                f"such as 100,500,1000; got {part!r}",
            ) from None
        if value < 1:
            raise InputError(None, f"--slices: action counts must be at least 1, got {value}")
        out.append(value)
    return sorted(set(out))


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


def _seed_learner(estimator: Any, given: Mapping[str, Any], seed: int) -> None:
    """Give a learner that draws random numbers the analysis seed, unless set by the user."""
    try:
        params = estimator.get_params(deep=True)
    except (AttributeError, TypeError):
        return
    for key in ("random_state", "seed", "estimator__random_state"):
        if key in params and key.rsplit("__", 1)[-1] not in given:
            estimator.set_params(**{key: seed})
