"""One analysis: learning sets + learner + strategies + evaluation -> report slices.

Shared by ``analyze``, ``compare`` and each repetition of ``sweep``, so all three
compute the same numbers the same way. It replays the LEARNING-LOOP
(``ermtrace.loop.replay``), then turns each slice into report data; with
prequential evaluation it scores each slice's models on the next u steps itself.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from ermtrace.errors import AnalysisError, InputError
from ermtrace.evaluation import Evaluation, prequential_scores, scored_objects
from ermtrace.learningsets import LearningSets, coerce_like
from ermtrace.report.build import slice_entry

#: Every strategy, in the paper's order; Oracle needs ground truth.
ALL_STRATEGIES = ("NoMerging", "MergeAll", "Oracle", "ERM")
NEEDS_GROUND_TRUTH = frozenset({"Oracle"})


@dataclass
class AnalysisResult:
    """Report slices and runs rows of one replay."""

    slices: list[dict[str, Any]]
    runs: list[dict[str, Any]]
    strategies: list[str]
    objects: list[str]
    scored: str
    scored_objects: list[str]
    last_actions: int


def applicable_strategies(requested: Sequence[str] | None, ground_truth: bool) -> list[str]:
    """The strategies to run: the requested ones (checked), or all applicable ones."""
    if not requested:
        return [s for s in ALL_STRATEGIES if ground_truth or s not in NEEDS_GROUND_TRUTH]
    by_lower = {s.lower(): s for s in ALL_STRATEGIES}
    out: list[str] = []
    for name in requested:
        canonical = by_lower.get(name.lower())
        if canonical is None:
            raise InputError(None, f"unknown strategy {name!r}; choose from {', '.join(ALL_STRATEGIES)}")
        if canonical in NEEDS_GROUND_TRUTH and not ground_truth:
            raise InputError(None, f"strategy {canonical} needs ground-truth behaviours, which "
                                   "this log does not have (add a behaviour-labels file in --map)")
        if canonical not in out:
            out.append(canonical)
    return out


def make_strategies(names: Sequence[str], n: int) -> list[Any]:
    """Strategy objects for the names (``ermtrace.strategies``)."""
    from ermtrace import strategies

    return [strategies.make(name, n=n) for name in names]


def analyse(
    sets: LearningSets,
    learner: str,
    learner_params: Mapping[str, Any],
    strategies: Sequence[str] | None,
    u: int,
    n: int,
    evaluation: Evaluation,
    behaviours: Mapping[str, str | None] | None = None,
    repetition: int = 0,
    seed: int = 0,
    n_jobs: int = 1,
) -> AnalysisResult:
    """Replay the LEARNING-LOOP over ``sets`` and score each slice per ``evaluation``."""
    from ermtrace.learners import make
    from ermtrace.loop import replay

    if not len(sets) or sets.n_actions() == 0:
        raise InputError(None, "the log gives no examples (no object is observed at two "
                               "consecutive steps)")
    if behaviours is None and sets.has_behaviours():
        behaviours = sets.behaviours()
    ground_truth = bool(behaviours) and all(behaviours.get(o) for o in sets.ids)
    names = applicable_strategies(strategies, ground_truth)
    try:
        estimator = make(learner, **dict(learner_params))
    except ValueError as exc:
        raise InputError(None, str(exc)) from None
    _seed_learner(estimator, learner_params, seed)
    scored, boxes = scored_objects(behaviours, sets.ids)
    test = None
    if evaluation.test is not None:
        like = next((s.X for s in sets.sets if len(s)), None)
        test = evaluation.test if like is None else _coerce_test(evaluation.test, like)
    try:
        result = replay(sets, estimator, make_strategies(names, n), u=u, n=n, test=test,
                        n_jobs=n_jobs)
    except (InputError, AnalysisError):
        raise
    except ValueError as exc:
        raise AnalysisError(f"the analysis failed: {exc}") from exc
    slices: list[dict[str, Any]] = []
    runs: list[dict[str, Any]] = []
    last = max(int(_get(s, "actions")) for s in _slices(result))
    for sl in _slices(result):
        strategy = str(_get(sl, "strategy"))
        if hasattr(strategy, "name"):
            strategy = strategy.name
        actions = int(_get(sl, "actions"))
        groups = [list(g) for g in _get(sl, "groups")]
        ca: dict[str, float | None] | None
        if evaluation.source == "prequential":
            ca, box = prequential_scores(sets, _models_by_object(sl, groups), actions,
                                         actions + u, boxes)
        elif test is not None:
            per_object = dict(_get(sl, "ca", "ca_per_object") or {})
            ca = {o: per_object.get(o) for o in sets.ids}
            values = [ca[o] for o in boxes if ca.get(o) is not None]
            box = sum(values) / len(values) if values else None
        else:
            ca, box = None, None
        slices.append(slice_entry(strategy, actions, groups, _get(sl, "record"), ca, box,
                                  behaviours, sets.ids))
        runs.append({"repetition": repetition, "strategy": strategy, "actions": actions, "ca": box})
    return AnalysisResult(slices, runs, names, sets.ids, scored, boxes, last)


def _seed_learner(estimator: Any, given: Mapping[str, Any], seed: int) -> None:
    """Give a learner that draws random numbers the analysis seed, unless set by the user."""
    try:
        params = estimator.get_params(deep=True)
    except (AttributeError, TypeError):
        return
    for key in ("random_state", "seed", "estimator__random_state"):
        if key in params and key.rsplit("__", 1)[-1] not in given and params[key] is None:
            estimator.set_params(**{key: seed})


def _coerce_test(test: Any, like: Any) -> Any:
    out = coerce_like(test, like)
    out["label"] = test["label"].to_numpy(dtype=object)
    return out


def _get(obj: Any, *names: str) -> Any:
    for name in names:
        if hasattr(obj, name):
            return getattr(obj, name)
    return None


def _slices(result: Any) -> list[Any]:
    return list(_get(result, "slices", "results") or [])


def _models_by_object(sl: Any, groups: Sequence[Sequence[str]]) -> dict[str, Any]:
    """Each original object -> the fitted model of its group."""
    models = _get(sl, "models")
    out: dict[str, Any] = {}
    if isinstance(models, Mapping):
        record = _get(sl, "record")
        ids = list(_get(record, "group_ids") or []) if record is not None else []
        for index, group in enumerate(groups):
            model = None
            for key in (tuple(group), ids[index] if index < len(ids) else None, index,
                        group[0] if len(group) == 1 else None):
                if key is not None and key in models:
                    model = models[key]
                    break
            if model is None:
                raise AnalysisError("the loop result has no model for a group")
            for member in group:
                out[member] = model
    else:
        for group, model in zip(groups, list(models or []), strict=True):
            for member in group:
                out[member] = model
    return out
