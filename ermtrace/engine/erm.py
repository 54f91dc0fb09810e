"""ERM merging with its full merge record.

1. C = every candidate pair among the objects (all pairs are evaluated, in the
   order of the collection: (o1,o2), (o1,o3), ..., (o2,o3), ...).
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

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ermtrace.engine.gloo import KFoldCV
from ermtrace.engine.pairs import Block, PairEstimate, PairEstimator
from ermtrace.learningsets import LearningSets

P_TIE = 1e-12
"""p-values closer than this count as tied when choosing the next merge."""


@dataclass(eq=False)
class Merge:
    """One merge: its position, the pair, the new object's id and members."""

    order: int
    pair: tuple[str, str]
    new_id: str
    members: tuple[str, ...]
    estimate: PairEstimate

    def to_dict(self, vectors: bool = False) -> dict[str, Any]:
        est = self.estimate
        return {
            "order": self.order,
            "pair": list(self.pair),
            "new_id": self.new_id,
            "members": list(self.members),
            "er": est.er,
            "p_i": est.p_i,
            "p_j": est.p_j,
            "errors": {f"{a},{b}": v for (a, b), v in est.errors.items()},
            **({"vectors": est.to_dict(vectors=True)["vectors"]} if vectors else {}),
        }


@dataclass(eq=False)
class MergeRecord:
    """Everything ERM decided: every pair evaluated, the merges in order, the groups."""

    objects: list[str]
    sizes: dict[str, int]
    n: int
    evaluations: list[PairEstimate] = field(default_factory=list)
    merges: list[Merge] = field(default_factory=list)
    groups: list[list[str]] = field(default_factory=list)
    group_ids: list[str] = field(default_factory=list)
    gloo: str = "leave-one-out"

    def to_dict(self, vectors: bool = False) -> dict[str, Any]:
        return {
            "objects": list(self.objects),
            "sizes": dict(self.sizes),
            "n": self.n,
            "gloo": self.gloo,
            "groups": [list(g) for g in self.groups],
            "group_ids": list(self.group_ids),
            "merges": [m.to_dict(vectors) for m in self.merges],
            "evaluations": [e.to_dict(vectors) for e in self.evaluations],
        }

    def merge_tree(self) -> list[tuple[str, str, str]]:
        """``[(left, right, new_id)]`` in merge order."""
        return [(m.pair[0], m.pair[1], m.new_id) for m in self.merges]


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


def merge(
    sets: LearningSets,
    learner: Any,
    n: int = 5,
    cv: KFoldCV | None = None,
    cache: bool = True,
    fit_models: bool = True,
    vectors: bool = True,
    progress: SearchProgress | None = None,
) -> ERMResult:
    """Run ERM on ``sets`` with base learner ``learner`` and threshold ``n``.

    ``vectors=False`` keeps no error vectors in the record (each evaluation's ē's,
    ER and p-values stay): a candidate keeps only its LOO(M), the merged object's LOO
    should it be merged, until it is merged or dropped. Memory is then about one
    vector per current candidate instead of nine per evaluated pair, and the record
    (``to_dict()``) is the same. ``progress(evaluated, merges)`` is called every
    :data:`PROGRESS_EVERY` pairs and after each merge."""
    est = PairEstimator(sets, learner, n=n, cv=cv, cache=cache)
    record = MergeRecord(
        objects=list(sets.ids),
        sizes=sets.sizes(),
        n=n,
        gloo=cv.describe() if cv is not None else "leave-one-out",
    )
    current: list[Block] = [est.originals[o] for o in sets.ids]
    by_id = {b.id: b for b in current}
    cands: dict[tuple[str, str], PairEstimate] = {}
    loo_m: dict[tuple[str, str], np.ndarray] = {}
    """A candidate's LOO(M) when the evaluations keep no vectors."""

    def judged(e: PairEstimate) -> None:
        record.evaluations.append(e)
        if e.passed:
            cands[e.pair] = e
            if not vectors:
                loo_m[e.pair] = e.vectors[("M", "M")]
        if not vectors:
            e.vectors = {}
        if progress is not None and len(record.evaluations) % PROGRESS_EVERY == 0:
            progress(len(record.evaluations), len(record.merges))

    for x in range(len(current)):
        for z in range(x + 1, len(current)):
            judged(est.estimate(current[x], current[z]))
    while cands:
        best = select(list(cands.values()))
        a, b = by_id.pop(best.i), by_id.pop(best.j)
        loo = best.vectors[("M", "M")] if vectors else loo_m[best.pair]
        m = est.merged(a, b, best.merged_id, loo=loo)
        record.merges.append(Merge(len(record.merges), best.pair, m.id, m.members, best))
        cands = {k: v for k, v in cands.items() if a.id not in k and b.id not in k}
        if not vectors:
            loo_m = {k: loo_m[k] for k in cands}
        est.forget(a)
        est.forget(b)
        current = [c for c in current if c is not a and c is not b]
        for k in current:
            judged(est.estimate(k, m))
        current.append(m)
        by_id[m.id] = m
        if progress is not None:
            progress(len(record.evaluations), len(record.merges))
    groups, ordered = canonical_groups(current, sets.ids)
    record.groups = groups
    record.group_ids = [b.id for b in ordered]
    models = {b.id: est.user_model(b) for b in ordered} if fit_models else {}
    return ERMResult(record, models)


__all__ = [
    "P_TIE",
    "PROGRESS_EVERY",
    "ERMResult",
    "Merge",
    "MergeRecord",
    "SearchProgress",
    "canonical_groups",
    "merge",
    "select",
]
