"""ERM merging with its full merge record.

1. C = every candidate pair among the objects with at least n examples (all their
   pairs are evaluated, in the order of the collection: (o1,o2), (o1,o3), ...,
   (o2,o3), ...). An object below n would fail criterion 1 with every other one, so
   it enters no pair: the record lists it once (``MergeRecord.below_n``) instead of
   one failed pair per other object, and it stays a group of its own.
2. While C is not empty: pick the pair with the smallest ``max(p_i, p_j)``, ties
   broken by the smaller ``min(p_i, p_j)``, then by the members (each side's original
   ids sorted, the two sides sorted, compared lexicographically). p-values within
   1e-12 of each other count as tied (engine choice, so that ties decide the same
   however the errors were computed). Merge it into ``M(a,b)`` (examples of a, then
   of b); drop every pair holding a or b; evaluate ``(k, M(a,b))`` for every other
   current object k, in current order, and add those that pass. The merged object
   is placed after the current objects.
3. One model per remaining object on its learning set.

``merge(...)`` returns an :class:`ERMResult`: the :class:`MergeRecord` and one
fitted model per group.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from ermtrace.engine.gloo import KFoldCV
from ermtrace.engine.pairs import Block, PairBatch, PairEstimate, PairEstimator, finite
from ermtrace.learningsets import LearningSets

if TYPE_CHECKING:
    from ermtrace.engine.search import PairWorkers, Searcher

P_TIE = 1e-12
"""p-values closer than this count as tied when choosing the next merge."""


@dataclass
class Merge:
    """One merge: its position (1, 2, ...), the pair, the new object's id, the original
    objects on each side (tracked from the merge order, never parsed from ids: names
    may contain commas) and the pair's estimate.

    :meth:`to_dict` is its one JSON form, a ``merge_record.merges[]`` entry of
    report.json (docs/report-schema.md)."""

    order: int
    pair: tuple[str, str]
    merged: str
    members: tuple[tuple[str, ...], tuple[str, ...]]
    estimate: PairEstimate

    @property
    def er(self) -> float | None:
        return self.estimate.er

    @property
    def p_i(self) -> float | None:
        return self.estimate.p_i

    @property
    def p_j(self) -> float | None:
        return self.estimate.p_j

    def to_dict(self) -> dict[str, Any]:
        """``order``, ``pair``, ``members`` (two lists), ``merged``, ``er``, ``p_i``, ``p_j``."""
        return {
            "order": self.order,
            "pair": list(self.pair),
            "members": [list(self.members[0]), list(self.members[1])],
            "merged": self.merged,
            "er": finite(self.er),
            "p_i": finite(self.p_i),
            "p_j": finite(self.p_j),
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], estimate: PairEstimate) -> Merge:
        """The merge :meth:`to_dict` wrote, with the estimate of its pair (its ER and
        p-values are the estimate's)."""
        a, b = (str(x) for x in data["pair"])
        left, right = (tuple(str(m) for m in side) for side in data["members"])
        return cls(int(data["order"]), (a, b), str(data["merged"]), (left, right), estimate)


class PairSink(Protocol):
    """Where ``merge(sink=...)`` hands the evaluated pairs, in evaluation order, instead
    of keeping them in the record (``ermtrace/report/pair_table.py`` spools them to
    disk): a batch at a time (:meth:`add_batch`; its candidates' estimates are made,
    the other pairs are arrays), or one at a time (:meth:`add`)."""

    def add(self, estimate: PairEstimate) -> None: ...

    def add_batch(self, batch: PairBatch) -> None: ...


@dataclass
class MergeRecord:
    """Everything ERM decided: every pair evaluated, the merges in order, the groups,
    and the objects below n (``below_n``: id -> examples, in collection order), which
    enter no pair (each would fail criterion 1 with every other object). A record made
    with a :class:`PairSink` keeps no evaluations: they went to ``sink``, in order.

    :meth:`to_dict` is its one JSON form, ``ermtrace merge --json``'s record
    (``evaluations``, ``below_n``, ``merges``, ``groups``). ``objects``, ``sizes``, ``n`` and
    ``gloo`` describe the run (report.json states them once, in ``log`` and
    ``parameters``), so they are not in that form and not compared."""

    objects: list[str] = field(compare=False)
    sizes: dict[str, int] = field(compare=False)
    n: int = field(compare=False)
    evaluations: list[PairEstimate] = field(default_factory=list)
    merges: list[Merge] = field(default_factory=list)
    groups: list[list[str]] = field(default_factory=list)
    group_ids: list[str] = field(default_factory=list)
    gloo: str = field(default="leave-one-out", compare=False)
    below_n: dict[str, int] = field(default_factory=dict)
    sink: PairSink | None = field(default=None, compare=False, repr=False)

    def to_dict(self) -> dict[str, Any]:
        return {
            "evaluations": [e.to_dict() for e in self.evaluations],
            "below_n": dict(self.below_n),
            "merges": [m.to_dict() for m in self.merges],
            "groups": [list(g) for g in self.groups],
        }

    @classmethod
    def from_dict(
        cls,
        data: Mapping[str, Any],
        *,
        objects: Sequence[str] | None = None,
        sizes: Mapping[str, int] | None = None,
        n: int = 5,
        gloo: str = "leave-one-out",
    ) -> MergeRecord:
        """The record :meth:`to_dict` wrote. Each pair's members come from the merges
        (an id not merged is one original object); each merge gets the estimate of its
        pair; ``group_ids`` are the ids ERM gave the final groups. ``objects`` (default:
        the groups' members), ``sizes``, ``n`` and ``gloo`` describe the run. A record
        written before ``below_n`` existed lists its objects below n as failed pairs
        (``min_examples``) and reads with an empty ``below_n``."""
        merges_data = list(data["merges"])
        members: dict[str, tuple[str, ...]] = {}
        for m in merges_data:
            left, right = (tuple(str(x) for x in side) for side in m["members"])
            members[str(m["merged"])] = left + right

        def of(block: str) -> tuple[str, ...]:
            return members.get(block, (block,))

        evaluations = []
        by_pair: dict[tuple[str, str], PairEstimate] = {}
        for e in data["evaluations"]:
            i, j = (str(x) for x in e["pair"])
            est = PairEstimate.from_dict(e, (of(i), of(j)))
            evaluations.append(est)
            by_pair[est.pair] = est
        merges = [
            Merge.from_dict(m, by_pair[(str(m["pair"][0]), str(m["pair"][1]))]) for m in merges_data
        ]
        groups = [[str(o) for o in g] for g in data["groups"]]
        made = {frozenset(of(m.merged)): m.merged for m in merges}
        group_ids = [g[0] if len(g) == 1 else made[frozenset(g)] for g in groups]
        return cls(
            objects=list(objects) if objects is not None else [o for g in groups for o in g],
            sizes=dict(sizes or {}),
            n=n,
            evaluations=evaluations,
            merges=merges,
            groups=groups,
            group_ids=group_ids,
            gloo=gloo,
            below_n={str(k): int(v) for k, v in (data.get("below_n") or {}).items()},
        )

    def merge_tree(self) -> list[tuple[str, str, str]]:
        """``[(left, right, merged id)]`` in merge order."""
        return [(m.pair[0], m.pair[1], m.merged) for m in self.merges]


@dataclass(eq=False)
class ERMResult:
    record: MergeRecord
    models: dict[str, Any]
    """Group id -> fitted model (takes attribute DataFrames)."""

    @property
    def groups(self) -> list[list[str]]:
        return self.record.groups

    @property
    def group_ids(self) -> list[str]:
        return self.record.group_ids


def select(candidates: Sequence[PairEstimate]) -> PairEstimate:
    """The next pair to merge (the spec's rule with the p-tie tolerance)."""
    keys = [c.rank_key() for c in candidates]  # (max(p_i, p_j), min(p_i, p_j))
    best_max = min(k[0] for k in keys)
    pool = [(c, k) for c, k in zip(candidates, keys, strict=True) if k[0] <= best_max + P_TIE]
    best_min = min(k[1] for _, k in pool)
    return min((c for c, k in pool if k[1] <= best_min + P_TIE), key=lambda c: c.members_key())


class Candidates:
    """The pairs that passed and hold no merged-away object, in the order they passed,
    with their rank keys in arrays: :meth:`best` is :func:`select` over them, and
    :meth:`drop` removes an object's pairs, each in a few numpy passes instead of a
    Python loop over every candidate (10^4 of them per merge at a few hundred objects).
    A candidate may carry its LOO(M) (``merge(vectors=False)``)."""

    def __init__(self) -> None:
        self.items: list[PairEstimate] = []
        self.loo: list[np.ndarray | None] = []
        self._number: dict[str, int] = {}
        self._keys = np.empty((0, 2))  # max(p_i, p_j), min(p_i, p_j)
        self._sides = np.empty((0, 2), dtype=np.int64)
        self._alive = np.empty(0, dtype=np.bool_)
        self._live = 0
        self._member_keys: dict[int, list[list[str]]] = {}  # members_key, once asked

    def __len__(self) -> int:
        return self._live

    def add(self, e: PairEstimate, loo: np.ndarray | None = None) -> None:
        k = len(self.items)
        if k == len(self._alive):
            grow = max(1024, k)
            self._keys = np.concatenate([self._keys, np.empty((grow, 2))])
            self._sides = np.concatenate([self._sides, np.empty((grow, 2), dtype=np.int64)])
            self._alive = np.concatenate([self._alive, np.zeros(grow, dtype=np.bool_)])
        self._keys[k] = e.rank_key()
        self._sides[k] = (self._of(e.i), self._of(e.j))
        self._alive[k] = True
        self.items.append(e)
        self.loo.append(loo)
        self._live += 1

    def add_many(self, estimates: Sequence[PairEstimate], p: np.ndarray) -> None:
        """:meth:`add` of each of these estimates (no LOO(M)), ``p`` their ``(p_i,
        p_j)``: the rank keys computed on the arrays, as ``rank_key`` computes them."""
        if not estimates:
            return
        k = len(self.items)
        end = k + len(estimates)
        if end > len(self._alive):
            grow = max(1024, end, k)
            self._keys = np.concatenate([self._keys, np.empty((grow, 2))])
            self._sides = np.concatenate([self._sides, np.empty((grow, 2), dtype=np.int64)])
            self._alive = np.concatenate([self._alive, np.zeros(grow, dtype=np.bool_)])
        p_i, p_j = p[:, 0], p[:, 1]
        # Python's max(p_i, p_j) and min(p_i, p_j): the first unless the second is
        # larger (smaller), NaN and signed zeros included
        self._keys[k:end, 0] = np.where(p_j > p_i, p_j, p_i)
        self._keys[k:end, 1] = np.where(p_j < p_i, p_j, p_i)
        of = self._of
        self._sides[k:end] = [(of(e.i), of(e.j)) for e in estimates]
        self._alive[k:end] = True
        self.items.extend(estimates)
        self.loo.extend([None] * len(estimates))
        self._live += len(estimates)

    def _member_key(self, k: int) -> list[list[str]]:
        key = self._member_keys.get(k)
        if key is None:
            key = self._member_keys[k] = self.items[k].members_key()
        return key

    def _of(self, block_id: str) -> int:
        return self._number.setdefault(block_id, len(self._number))

    def best(self) -> int:
        """The position of :func:`select`'s choice among the live candidates."""
        live = np.flatnonzero(self._alive[: len(self.items)])
        keys = self._keys[live]
        if np.isnan(keys).any():  # NaN orders differently in numpy: the plain rule
            choice = select([self.items[k] for k in live])
            return int(next(k for k in live if self.items[k] is choice))
        pool = live[keys[:, 0] <= keys[:, 0].min() + P_TIE]
        lows = self._keys[pool, 1]
        tied = pool[lows <= lows.min() + P_TIE]
        return int(min(tied.tolist(), key=self._member_key))

    def drop(self, *block_ids: str) -> None:
        """Drop every candidate holding one of these objects."""
        n = len(self.items)
        numbers = [self._number[b] for b in block_ids if b in self._number]
        hit = np.isin(self._sides[:n], numbers).any(axis=1) & self._alive[:n]
        for k in np.flatnonzero(hit):
            self.loo[k] = None  # its LOO(M) is no longer needed
        self._alive[:n] &= ~hit
        self._live -= int(hit.sum())


def canonical_groups(
    blocks: Sequence[Block], order: Sequence[str]
) -> tuple[list[list[str]], list[Block]]:
    """Groups with members in collection order, sorted by their first member."""
    pos = {o: k for k, o in enumerate(order)}
    keyed = sorted(blocks, key=lambda b: min(pos[m] for m in b.members))
    return [sorted(b.members, key=pos.__getitem__) for b in keyed], keyed


SearchProgress = Callable[[int, int], None]
"""``progress(pairs evaluated, merges made)`` during one ERM run."""
PROGRESS_EVERY = 1000
"""Pairs evaluated between two calls of a run's progress callback (and one per merge)."""
FIRST_ROUND_CHUNK = 1 << 14
"""Pairs of the first round evaluated per ``estimate_batch`` call."""


def merge(
    sets: LearningSets,
    learner: Any,
    n: int = 5,
    cv: KFoldCV | None = None,
    cache: bool = True,
    fit_models: bool = True,
    vectors: bool = True,
    progress: SearchProgress | None = None,
    workers: PairWorkers | None = None,
    sink: PairSink | None = None,
) -> ERMResult:
    """Run ERM on ``sets`` with base learner ``learner`` and threshold ``n``.

    Objects with fewer than ``max(n, 1)`` examples enter no pair: the record lists them
    in ``below_n`` and each stays a group of its own (every pair of one would fail
    criterion 1, so the merges and groups are those of the search that records them).

    ``vectors=False`` keeps no error vectors in the record (each evaluation's ē's,
    ER and p-values stay): a candidate keeps only its LOO(M), the merged object's LOO
    should it be merged, until it is merged or dropped. Memory is then about one
    vector per current candidate instead of nine per evaluated pair, and the record
    (``to_dict()``) is the same. ``progress(evaluated, merges)`` is called every
    :data:`PROGRESS_EVERY` pairs and after each merge. ``workers``
    (:class:`ermtrace.engine.search.PairWorkers`, made for ``sets`` or the log they were
    cut from) evaluates each round's pairs on its workers: the same record, bit for bit.
    ``sink`` (:class:`PairSink`) receives each evaluated pair as it is judged and the
    record keeps none (``record.evaluations`` stays empty, ``record.sink`` is it), so
    memory holds the candidates, not every pair of the search."""
    est = PairEstimator(sets, learner, n=n, cv=cv, cache=cache)
    est.keep_vectors = vectors
    # the batched path keeps no candidate's LOO(M): a merged object's LOO is computed
    # again when its first pair is (once per merge, the same numbers)
    keep_loo = not vectors and not est.batched and workers is None
    search: PairEstimator | Searcher = est
    if workers is not None:
        search = workers.searcher(sets, n, cv, vectors)
    record = MergeRecord(
        objects=list(sets.ids),
        sizes=sets.sizes(),
        n=n,
        gloo=cv.describe() if cv is not None else "leave-one-out",
        sink=sink,
    )
    # an object below n fails criterion 1 with every other: it is listed once, not paired
    # (k objects below n made k(k-1)/2 failed records per slice, 500,000 at k = 1,000)
    everyone = [est.originals[o] for o in sets.ids]
    below = [b for b in everyone if len(b) < max(n, 1)]
    record.below_n = {b.id: len(b) for b in below}
    current: list[Block] = [b for b in everyone if len(b) >= max(n, 1)]
    by_id = {b.id: b for b in current}
    cands = Candidates()
    evaluated = 0

    def judged(batch: PairBatch) -> None:
        nonlocal evaluated
        before = evaluated
        evaluated += len(batch)
        passed = np.flatnonzero(batch.passed)
        made = batch.estimates_at(passed.tolist())
        if keep_loo:
            for e in made:
                cands.add(e, e.vectors[("M", "M")])
        else:
            cands.add_many(made, batch.numbers.p[passed])
        if sink is None:
            record.evaluations.extend(batch.estimates())
        if not vectors:
            batch.drop_vectors()
        if sink is not None:
            sink.add_batch(batch)
        if progress is not None:
            every = PROGRESS_EVERY
            for done in range(before + every - before % every, evaluated + 1, every):
                progress(done, len(record.merges))

    _alive(search, current)
    # the first round in chunks, so that one chunk's estimates are alive at a time (with
    # a sink, the k(k-1)/2 of them are never all in memory); the same pairs in order
    first = itertools.combinations(current, 2)
    while chunk := list(itertools.islice(first, FIRST_ROUND_CHUNK)):
        judged(search.estimate_batch(chunk))
    while cands:
        k = cands.best()
        best, loo = cands.items[k], cands.loo[k]
        a, b = by_id.pop(best.i), by_id.pop(best.j)
        m = est.merged(a, b, best.merged_id, loo=best.vectors.get(("M", "M")) if vectors else loo)
        record.merges.append(
            Merge(len(record.merges) + 1, best.pair, m.id, (a.members, b.members), best)
        )
        cands.drop(a.id, b.id)
        est.forget(a)
        est.forget(b)
        current = [c for c in current if c is not a and c is not b]
        _alive(search, [*current, m])
        judged(search.estimate_batch([(c, m) for c in current]))
        current.append(m)
        by_id[m.id] = m
        if progress is not None:
            progress(evaluated, len(record.merges))
    groups, ordered = canonical_groups([*current, *below], sets.ids)
    record.groups = groups
    record.group_ids = [b.id for b in ordered]
    models = {b.id: est.user_model(b) for b in ordered} if fit_models else {}
    return ERMResult(record, models)


def _alive(search: PairEstimator | Searcher, current: Sequence[Block]) -> None:
    """Tell the workers which objects are current (they forget the others)."""
    if not isinstance(search, PairEstimator):
        search.alive = frozenset(b.id for b in current)


__all__ = [
    "FIRST_ROUND_CHUNK",
    "PROGRESS_EVERY",
    "P_TIE",
    "Candidates",
    "ERMResult",
    "Merge",
    "MergeRecord",
    "PairSink",
    "SearchProgress",
    "canonical_groups",
    "merge",
    "select",
]
