"""Strategies that decide which objects share a model: NoMerging, MergeAll, Oracle, ERM, Split.

A strategy is one small class with a ``name`` and
``group(sets, learner, n) -> Grouping``. ``Grouping.groups`` lists the groups of
original object ids (members in collection order, groups by first member);
``group_ids`` names them (an object's own id, ``ALL``, ``behaviour:<class>``, or
ERM's merge ids such as ``M(box1,M(box2,box3))``). A strategy may hand back fitted
models (ERM does, from its cache); :func:`fit_group_models` fits the others.

A new strategy is a class and one entry in :data:`REGISTRY`, the one table of
strategy names (the analysis, the CLI and ``ERMClassifier`` read it)::

    class EveryOther:
        name = "EveryOther"
        def group(self, sets, learner, n):
            ids = sets.ids
            return Grouping.from_groups([ids[0::2], ids[1::2]])

    StrategyInfo("EveryOther", EveryOther, paper=False)  # in REGISTRY
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import partial
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

from ermtrace.engine.gloo import ConstantModel, EncodedModel, KFoldCV, Runtime
from ermtrace.engine.memo import fitted
from ermtrace.learningsets import LearningSets

if TYPE_CHECKING:
    from ermtrace.engine.erm import PairSink
    from ermtrace.engine.search import PairWorkers


def default_group_id(members: Sequence[str]) -> str:
    return members[0] if len(members) == 1 else "M(" + ",".join(members) + ")"


@dataclass(eq=False)
class Grouping:
    groups: list[list[str]]
    group_ids: list[str]
    record: Any = None
    """The strategy's record, when it has one (ERM's MergeRecord, Split's SplitRecord)."""
    models: dict[str, Any] | None = None
    """Fitted models by group id, when the strategy built them."""

    @classmethod
    def from_groups(
        cls, groups: Sequence[Sequence[str]], group_ids: Sequence[str] | None = None
    ) -> Grouping:
        members = [list(g) for g in groups if len(g)]
        ids = list(group_ids) if group_ids is not None else [default_group_id(g) for g in members]
        return cls(members, ids)

    def group_of(self) -> dict[str, str]:
        """Original object id -> id of its group."""
        return {o: gid for gid, g in zip(self.group_ids, self.groups, strict=True) for o in g}


@runtime_checkable
class Strategy(Protocol):
    name: str

    def group(self, sets: LearningSets, learner: Any, n: int) -> Grouping: ...


class NoMerging:
    """One model per object on its own data."""

    name = "NoMerging"

    def group(self, sets: LearningSets, learner: Any, n: int) -> Grouping:
        return Grouping.from_groups([[o] for o in sets.ids])


class MergeAll:
    """One model on all objects' data."""

    name = "MergeAll"

    def group(self, sets: LearningSets, learner: Any, n: int) -> Grouping:
        return Grouping.from_groups([list(sets.ids)], ["ALL"] if len(sets) else [])


class Oracle:
    """Objects of the same behaviour class together (needs ground-truth labels).

    An object without a behaviour label stays on its own.
    """

    name = "Oracle"

    def group(self, sets: LearningSets, learner: Any, n: int) -> Grouping:
        if not sets.has_behaviours():
            raise ValueError(
                "the Oracle strategy needs behaviour labels, and these learning sets have none"
            )
        groups: dict[str, list[str]] = {}
        ids: dict[str, str] = {}
        for o, beh in sets.behaviours().items():
            key = f"behaviour:{beh}" if beh is not None else f"object:{o}"
            groups.setdefault(key, []).append(o)
            ids[key] = f"behaviour:{beh}" if beh is not None else o
        return Grouping.from_groups(list(groups.values()), [ids[k] for k in groups])


class ERM:
    """Error Reduction Merging (``ermtrace.engine.erm.merge``); ``gloo_folds`` selects the
    K-fold approximation of GLOO (None: exact leave-one-out). The record keeps no error
    vectors unless ``vectors`` (memory: one vector per candidate, not nine per pair
    evaluated);
    ``progress(evaluated, merges)`` follows each run's pair search; ``workers``
    (``ermtrace.engine.search.PairWorkers``) spreads it (the same record); ``sink()``
    makes the :class:`~ermtrace.engine.erm.PairSink` each run hands its evaluated pairs
    to instead of keeping them in the record."""

    name = "ERM"

    def __init__(
        self,
        gloo_folds: int | None = None,
        seed: int = 0,
        progress: Callable[[int, int], None] | None = None,
        vectors: bool = False,
        workers: PairWorkers | None = None,
        sink: Callable[[], PairSink] | None = None,
    ) -> None:
        self.gloo_folds = gloo_folds
        self.seed = seed
        self.progress = progress
        self.vectors = vectors
        self.workers = workers
        self.sink = sink

    def cv(self) -> KFoldCV | None:
        return KFoldCV(self.gloo_folds, self.seed) if self.gloo_folds else None

    def group(self, sets: LearningSets, learner: Any, n: int) -> Grouping:
        from ermtrace.engine.erm import merge

        result = merge(
            sets,
            learner,
            n=n,
            cv=self.cv(),
            vectors=self.vectors,
            progress=self.progress,
            workers=self.workers,
            sink=self.sink() if self.sink is not None else None,
        )
        rec = result.record
        return Grouping(rec.groups, rec.group_ids, record=rec, models=result.models)

    def __repr__(self) -> str:
        return f"ERM(gloo_folds={self.gloo_folds!r}, seed={self.seed!r})"


class Split:
    """The divisive counterpart of ERM (``ermtrace.engine.split.split``): start with one
    group, split a group in two when its parts' models predict the group's objects
    better than the group's model, with statistical support (``alpha`` before the
    Bonferroni correction). Its errors are leave-one-object-out GLOO, so the
    K-fold option does not apply to it."""

    name = "Split"

    def __init__(
        self,
        alpha: float = 0.05,
        workers: PairWorkers | None = None,
        progress: Callable[[int, int], None] | None = None,
    ) -> None:
        self.alpha = alpha
        self.workers = workers
        self.progress = progress

    def group(self, sets: LearningSets, learner: Any, n: int) -> Grouping:
        from ermtrace.engine.split import split

        rec = split(
            sets, learner, n=n, alpha=self.alpha, workers=self.workers, progress=self.progress
        )
        return Grouping(rec.groups, rec.group_ids, record=rec)

    def __repr__(self) -> str:
        return f"Split(alpha={self.alpha!r})"


@dataclass(frozen=True)
class StrategyInfo:
    """One strategy of the registry: its name, class and what the analysis must know."""

    name: str
    make: type
    aliases: tuple[str, ...] = ()
    paper: bool = True
    """One of the paper's four, run when no strategy is named (Split is not, so reports
    and sweep caches mean what they meant before it existed)."""
    needs_ground_truth: bool = False
    pair_search: bool = False
    """Searches pairs of objects (its cost: docs/engine.md, refused above max_objects)."""


REGISTRY: tuple[StrategyInfo, ...] = (
    StrategyInfo("NoMerging", NoMerging, ("no-merging",)),
    StrategyInfo("MergeAll", MergeAll, ("merge-all",)),
    StrategyInfo("Oracle", Oracle, needs_ground_truth=True),
    StrategyInfo("ERM", ERM, pair_search=True),
    StrategyInfo("Split", Split, paper=False, pair_search=True),
)
"""Every strategy, in the order reports list them (the paper's four, then Split;
docs/strategies.md). A new strategy is one entry here."""
ALL_STRATEGIES = tuple(s.name for s in REGISTRY)
PAPER_STRATEGIES = tuple(s.name for s in REGISTRY if s.paper)
NEEDS_GROUND_TRUTH = frozenset(s.name for s in REGISTRY if s.needs_ground_truth)
PAIR_SEARCH = frozenset(s.name for s in REGISTRY if s.pair_search)
STRATEGIES: dict[str, type] = {s.name.lower(): s.make for s in REGISTRY}
_BY_KEY = {key: s for s in REGISTRY for key in (s.name.lower(), *s.aliases)}


def lookup(name: str) -> StrategyInfo:
    """The registry entry of a (case-insensitive) name or alias; ValueError if none."""
    info = _BY_KEY.get(name.strip().lower()) if isinstance(name, str) else None
    if info is None:
        raise ValueError(f"unknown strategy {name!r}; choose from {', '.join(ALL_STRATEGIES)}")
    return info


def by_name(name: str | Strategy, **params: Any) -> Strategy:
    """A strategy by (case-insensitive) name, e.g. ``"ERM"``, ``"NoMerging"``;
    instances are returned as they are."""
    if not isinstance(name, str):
        return name
    return lookup(name).make(**params)


def _fit(rt: Runtime, s: Any, encoded: bool) -> Any:
    return rt.fit(rt.data_of(s, encoded), s.y, rt.labels_of(s, encoded))


def fit_group_models(sets: LearningSets, grouping: Grouping, learner: Any) -> dict[str, Any]:
    """One model per group on the concatenation of its members' sets (in group order).

    Models the strategy already built are kept; a fit the other strategies of the
    slice made already is reused (``ermtrace/engine/memo.py``). Degenerate sets follow the GLOO rules
    (single class: probability 1; empty: uniform over the problem's classes).
    """
    models = dict(grouping.models or {})
    rt = None
    encoded = False
    for gid, members in zip(grouping.group_ids, grouping.groups, strict=True):
        if gid in models:
            continue
        if rt is None:
            rt = Runtime(learner, sets.classes)
            encoded = rt.use_encoded(sets)
        s = sets.concat(members, gid)
        model = fitted(sets, learner, members, partial(_fit, rt, s, encoded))
        models[gid] = (
            model if isinstance(model, ConstantModel | EncodedModel) else rt.wrap(model, s.X)
        )
    return models


__all__ = [
    "ALL_STRATEGIES",
    "ERM",
    "NEEDS_GROUND_TRUTH",
    "PAIR_SEARCH",
    "PAPER_STRATEGIES",
    "REGISTRY",
    "STRATEGIES",
    "Grouping",
    "MergeAll",
    "NoMerging",
    "Oracle",
    "Split",
    "Strategy",
    "StrategyInfo",
    "by_name",
    "default_group_id",
    "fit_group_models",
    "lookup",
]
