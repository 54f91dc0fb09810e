"""What report.json keeps of one ERM slice: the merges, the closest rejected pairs, counts.

ERM's :class:`~ermtrace.engine.erm.MergeRecord` holds every pair it evaluated: k(k-1)/2
and more per slice, so a report listing them all grows with pairs x slices (1.39 GB for
300 objects x 100 actions). :class:`MergeSummary` is the part a reader of the report
needs: the merges in order (each with its pair's errors), the ``top_rejected`` rejected
pairs that came closest to a merge (:func:`rejection_key`) with why each was rejected,
how many pairs were evaluated and how each was decided, the objects below n (listed
once, with their examples: they enter no pair) and the final groups. Every evaluated
pair goes to ``pairs.parquet`` instead (``ermtrace/report/pair_table.py``).

Each pair's *decision*: ``merged``; ``outranked`` (it passed every criterion, but a pair
sharing one of its objects was merged first, which dropped it); or the criterion it
failed (``er``, ``complement``; ``min_examples`` only in reports written before the
objects below n were listed in ``below_n`` instead of paired).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ermtrace.engine.erm import Merge, MergeRecord
from ermtrace.engine.pairs import (
    FAILED_COMPLEMENT,
    FAILED_ER,
    FAILED_MIN_EXAMPLES,
    FAILED_NAMES,
    PairBatch,
    PairEstimate,
)
from ermtrace.report.schema import TOP_REJECTED

MERGED = "merged"
OUTRANKED = "outranked"
DECISIONS = (MERGED, OUTRANKED, FAILED_MIN_EXAMPLES, FAILED_ER, FAILED_COMPLEMENT)
"""Every decision a pair can get, in the order ``outcomes`` lists them."""


def _low(v: float | None) -> float:
    return math.inf if v is None or math.isnan(v) else float(v)


def rejection_key(e: PairEstimate, evaluation: int) -> tuple[float, float, float, int]:
    """The order rejected pairs are listed in, closest to a merge first: ERM's own rank
    of candidates, the larger p-value ``max(p_i, p_j)`` then the smaller, ascending;
    then the larger ER; then evaluation order. Pairs without p-values (criterion 1,
    ``min_examples``) or ER come after those with them."""
    p = [_low(e.p_i), _low(e.p_j)]
    larger_er_first = _low(None if e.er is None else -e.er)
    return (max(p), min(p), larger_er_first, evaluation)


@dataclass
class RejectedPair:
    """One rejected pair: its position in the slice's evaluation order (1, 2, ...,
    the ``evaluation`` column of pairs.parquet), its decision and its estimate."""

    evaluation: int
    decision: str
    estimate: PairEstimate

    def to_dict(self) -> dict[str, Any]:
        return {"evaluation": self.evaluation, "decision": self.decision, **self.estimate.to_dict()}


@dataclass
class MergeSummary:
    """report.json's ``merge_record`` (schema version 2) of one ERM slice, typed.

    ``merges`` are ERM's merges (each with its pair's estimate), ``merged_at`` the
    evaluation position of each merge's pair, ``rejected`` the listed rejected pairs
    in :func:`rejection_key` order, ``evaluated`` how many pairs ERM evaluated,
    ``outcomes`` how many got each decision and ``below_n`` the objects with fewer
    than n examples (id -> examples), which entered no pair."""

    evaluated: int
    outcomes: dict[str, int]
    below_n: dict[str, int] = field(default_factory=dict)
    merges: list[Merge] = field(default_factory=list)
    merged_at: list[int] = field(default_factory=list)
    rejected: list[RejectedPair] = field(default_factory=list)
    groups: list[list[str]] = field(default_factory=list)
    group_ids: list[str] = field(default_factory=list)

    @classmethod
    def of(cls, record: MergeRecord, top_rejected: int = TOP_REJECTED) -> MergeSummary:
        """The summary of a full record, listing its ``top_rejected`` closest rejected
        pairs; of a record whose evaluations went to a :class:`SummarySink`, that sink's
        summary (its own number of rejected pairs)."""
        if isinstance(record.sink, SummarySink):
            return record.sink.finish(record)
        if record.sink is not None:
            raise ValueError("the record's evaluations went to its sink: it cannot be summarized")
        sink = SummarySink(top_rejected)
        for e in record.evaluations:
            sink.add(e)
        return sink.finish(record)

    def to_dict(self) -> dict[str, Any]:
        return {
            "evaluated": self.evaluated,
            "outcomes": dict(self.outcomes),
            "below_n": dict(self.below_n),
            "merges": [
                {
                    **m.to_dict(),
                    "evaluation": k,
                    "sizes": [int(m.estimate.n_i), int(m.estimate.n_j)],
                    "errors": m.estimate.to_dict()["errors"],
                }
                for m, k in zip(self.merges, self.merged_at, strict=True)
            ],
            "rejected": [r.to_dict() for r in self.rejected],
            "groups": [list(g) for g in self.groups],
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> MergeSummary:
        """The summary :meth:`to_dict` wrote. Each side's original objects come from
        the merges (an id not merged is one original object); ``group_ids`` are the
        ids ERM gave the final groups. A summary written before ``below_n`` existed
        (its objects below n counted as ``min_examples`` pairs) reads with none."""
        members: dict[str, tuple[str, ...]] = {}
        merges, merged_at = [], []
        for m in data["merges"]:
            left, right = (tuple(str(x) for x in side) for side in m["members"])
            estimate = PairEstimate.from_dict({**m, "passed": True, "failed": None}, (left, right))
            merges.append(Merge.from_dict(m, estimate))
            merged_at.append(int(m["evaluation"]))
            members[str(m["merged"])] = left + right

        def of(block: str) -> tuple[str, ...]:
            return members.get(block, (block,))

        rejected = []
        for r in data["rejected"]:
            i, j = (str(x) for x in r["pair"])
            estimate = PairEstimate.from_dict(r, (of(i), of(j)))
            rejected.append(RejectedPair(int(r["evaluation"]), str(r["decision"]), estimate))
        groups = [[str(o) for o in g] for g in data["groups"]]
        made = {frozenset(of(m.merged)): m.merged for m in merges}
        return cls(
            evaluated=int(data["evaluated"]),
            outcomes={str(k): int(v) for k, v in data["outcomes"].items()},
            below_n={str(k): int(v) for k, v in (data.get("below_n") or {}).items()},
            merges=merges,
            merged_at=merged_at,
            rejected=rejected,
            groups=groups,
            group_ids=[g[0] if len(g) == 1 else made[frozenset(g)] for g in groups],
        )

    def failed_counts(self) -> list[tuple[str, int]]:
        """``[(criterion, pairs)]`` of the criteria some pair failed, by name."""
        return sorted(
            (d, c) for d, c in self.outcomes.items() if d not in (MERGED, OUTRANKED) and c
        )


Ranked = tuple[tuple[float, float, float, int], RejectedPair]


class SummarySink:
    """A slice's :class:`MergeSummary` gathered from its evaluations as
    ``erm.merge(sink=...)`` hands them on (:meth:`add_batch`, or one at a time with
    :meth:`add`), so that no list of every pair is kept: it holds the pairs that passed
    (ERM's candidates; whether each was merged or outranked is known once the search is
    done, :meth:`finish`), the
    ``top_rejected`` failed pairs closest to a merge and a count per criterion failed.
    :meth:`MergeSummary.of` a full record feeds one with its evaluations."""

    def __init__(self, top_rejected: int = TOP_REJECTED) -> None:
        self.top_rejected = max(top_rejected, 0)
        self.evaluated = 0
        self._passed: list[tuple[int, PairEstimate]] = []
        self._failed: list[Ranked] = []
        self._failures: dict[str, int] = {}

    def add(self, estimate: PairEstimate) -> None:
        """The next evaluated pair (its position: one more than the last's)."""
        self.evaluated += 1
        if estimate.passed:
            self._passed.append((self.evaluated, estimate))
            return
        decision = str(estimate.failed)
        self._failures[decision] = self._failures.get(decision, 0) + 1
        if self.top_rejected:
            self._keep_failed(self.evaluated, decision, estimate)

    def _keep_failed(self, evaluation: int, decision: str, estimate: PairEstimate) -> None:
        """A failed pair among the candidates for :attr:`top_rejected`, the list cut
        back to the closest ones once it has grown well past them."""
        ranked = RejectedPair(evaluation, decision, estimate)
        self._failed.append((rejection_key(estimate, evaluation), ranked))
        if len(self._failed) >= 2 * self.top_rejected + 256:
            self._failed = _closest(self._failed, self.top_rejected)

    def add_batch(self, batch: PairBatch) -> None:
        """The next evaluated pairs, as :meth:`add` of each in order: a record is made
        only for those that passed and the batch's ``top_rejected`` closest failed
        ones (their keys computed on the arrays, as :func:`rejection_key` orders them)."""
        first = self.evaluated + 1
        self.evaluated += len(batch)
        codes = batch.numbers.failed
        passed = batch.passed
        for k in np.flatnonzero(passed).tolist():
            self._passed.append((first + k, batch.estimate(k)))
        failed = np.flatnonzero(~passed)
        if not len(failed):
            return
        for code, count in enumerate(np.bincount(codes[failed]).tolist()):
            if count:
                decision = str(FAILED_NAMES[code])
                self._failures[decision] = self._failures.get(decision, 0) + count
        if not self.top_rejected:
            return
        nums = batch.numbers
        p = nums.p[failed]
        p = np.where(np.isnan(p), np.inf, p)
        larger_er_first = -nums.er[failed]
        larger_er_first[np.isnan(larger_er_first)] = np.inf
        # rejection_key: (max p, min p, -ER, evaluation); lexsort's last key comes first
        order = np.lexsort((failed, larger_er_first, p.min(axis=1), p.max(axis=1)))
        for k in failed[order[: self.top_rejected]].tolist():
            e = batch.estimate(k)
            self._keep_failed(first + k, str(e.failed), e)

    def finish(self, record: MergeRecord) -> MergeSummary:
        """The summary, once ERM's search (``record``: its merges, groups) is done."""
        merged = {m.pair for m in record.merges}
        position = {e.pair: k for k, e in self._passed}
        outranked: list[Ranked] = [
            (rejection_key(e, k), RejectedPair(k, OUTRANKED, e))
            for k, e in self._passed
            if e.pair not in merged
        ]
        outcomes = {d: self._failures.get(d, 0) for d in DECISIONS}
        outcomes[MERGED] = len(self._passed) - len(outranked)
        outcomes[OUTRANKED] = len(outranked)
        return MergeSummary(
            evaluated=self.evaluated,
            outcomes=outcomes,
            below_n=dict(record.below_n),
            merges=list(record.merges),
            merged_at=[position[m.pair] for m in record.merges],
            rejected=[r for _, r in _closest(self._failed + outranked, self.top_rejected)],
            groups=[list(g) for g in record.groups],
            group_ids=list(record.group_ids),
        )


def _closest(ranked: list[Ranked], k: int) -> list[Ranked]:
    """The ``k`` first in :func:`rejection_key` order (the keys differ: their evaluations do)."""
    return sorted(ranked, key=lambda item: item[0])[:k]


__all__ = [
    "DECISIONS",
    "MERGED",
    "OUTRANKED",
    "MergeSummary",
    "RejectedPair",
    "SummarySink",
    "rejection_key",
]
