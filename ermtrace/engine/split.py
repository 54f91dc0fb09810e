"""Split: the divisive counterpart of ERM, with its full split record.

Start with every object in one group (MergeAll); split a group in two only when each
part's own model predicts the part's objects significantly better than the group's
model does. Every slice starts again from the one group (slices are independent, as
in ERM), so a split the evidence no longer supports is undone by the next slice.
docs/strategies.md gives the design and its reasons.

Errors are *leave-one-object-out* GLOO: an object's examples are predicted by the
model of its group (or part) built without that object, ``GLOO(A, G \\ {o}, o)``,
a plain train/test case of the engine's :func:`~ermtrace.engine.gloo.gloo`. (Leaving out
single examples rewards small parts: an object's consecutive examples are nearly
alike, so its own remaining examples predict the left-out one.)

For a group G (members in collection order), with m = max(n, 1):

1. *Eligible* members have at least m examples; each part needs two of them (a
   lone object's held-out model would be built from nothing). Fewer than four: G
   stays whole (``failed = "min_examples"``; nothing is estimated).
2. Seed: the two eligible members a, b with the largest dissimilarity
   ``ē(a -> b) + ē(b -> a)`` (a's own model on b's examples plus the converse,
   rounded to 1e-9; ties to the earlier pair in collection order); every other
   eligible member joins b when it is nearer to b by more than 1e-9, else a.
3. Refine (2-means on models, at most ``max_passes`` passes): with parts P, Q, an
   eligible member o of P moves to Q when ``ē(A(Q), o) < ē(A(P \\ {o}), o) - 1e-9``;
   all moves of a pass at once. It stops when nothing moves; when a part would keep
   fewer than two eligible members (``failed = "no_bipartition"``: one model serves
   them); or when a partition repeats or the passes run out (the last partition is
   tested, unless a part has fewer than two eligible members: ``no_bipartition``).
   Members below m examples never move on their own evidence: in every pass they
   belong to the part with more examples (ties: the part holding the earlier member).
4. Test, over G's examples in G's order: ``e_G`` (each example under
   ``A(G \\ {o})``) and ``e_split`` (under ``A(part \\ {o})``).
   ``ER = mean(e_G) - mean(e_split)`` (the error reduction of splitting) and each
   part's own reduction ``ē(G,P) - ē(P,P)``, ``ē(G,Q) - ē(Q,Q)``; ``p_P``, ``p_Q``: the
   engine's paired one-sided t-test (:func:`~ermtrace.engine.pairs.one_sided_paired_p`) of
   H0 "mean e_split >= mean e_G" on each part's examples (``p``: the same on all of
   G, recorded). Split when ER and both parts' reductions exceed 1e-9 (else
   ``failed = "er"``) and ``max(p_P, p_Q) <= alpha / (2**(k-1) - 1)`` with k the
   eligible members: both parts gain significantly (ERM's ``max(p_i, p_j)`` turned
   round), with Bonferroni's correction for every bipartition the search could have
   proposed (else ``"significance"``).
5. The parts are tested the same way, breadth first, until no group splits.

Group ids: ``ALL`` for the start group, ``<parent>.1`` / ``<parent>.2`` for its parts
(``.1`` holds the parent's earliest member), an object's own id for a one-object
group. ``split(...)`` returns the :class:`SplitRecord`; the strategy
(``ermtrace.engine.strategies.Split``) leaves the models to ``fit_group_models``.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ermtrace.engine.gloo import TOLERANCE, gloo
from ermtrace.engine.pairs import finite, one_sided_paired_p
from ermtrace.learningsets import LearningSets

if TYPE_CHECKING:
    from ermtrace.engine.search import PairWorkers

ROOT_ID = "ALL"
GLOO_MODE = "leave-one-object-out"
"""How Split's errors are estimated (recorded as ``SplitRecord.gloo``)."""
FAILED_MIN_EXAMPLES = "min_examples"
FAILED_NO_BIPARTITION = "no_bipartition"
FAILED_ER = "er"
FAILED_SIGNIFICANCE = "significance"
MIN_PART = 2
"""Eligible members each part needs: a lone object's held-out model would be built
from nothing (the uniform model), which says nothing about its own model."""
DEFAULT_ALPHA = 0.05
DEFAULT_MAX_PASSES = 10
ROUND = 9
"""Decimals the seed's dissimilarities are rounded to, so equal errors compare the
same however they were computed."""


def bonferroni_threshold(alpha: float, k: int) -> float:
    """``alpha / (2**(k-1) - 1)``: the p-value a split of k eligible members needs
    (0.0 when the count of bipartitions overflows a float)."""
    if k < 2:
        return 0.0
    try:
        return alpha / (math.ldexp(1.0, k - 1) - 1.0)
    except OverflowError:
        return 0.0


@dataclass
class SplitTest:
    """One group's test: the proposed bipartition, its errors, ER, p and the verdict.

    ``errors`` holds the mean held-out errors ``"G,G"`` (the group's models on its
    examples), ``"P,P"``/``"Q,Q"`` (each part's models on its own examples) and
    ``"G,P"``/``"G,Q"`` (the group's models on each part's examples); ``vectors`` the
    per-example ``"G"`` and ``"split"`` vectors in the group's order. ``p_parts`` are
    ``(p_P, p_Q)``, the criterion's p-values; ``p`` is over all of G (recorded only).
    ``parts``/``errors`` are empty when ``failed`` is ``min_examples``; ``parts`` is
    the last partition tried when it is ``no_bipartition``.

    :meth:`to_dict` is its one JSON form, a ``split_record.tests[]`` entry of
    report.json (docs/report-schema.md). ``eligible``, ``size``, ``seed`` and
    ``vectors`` are the search's working data: not in that form, not compared.
    """

    group: str
    members: tuple[str, ...]
    eligible: tuple[str, ...] = field(compare=False)
    size: int = field(compare=False)
    parts: tuple[tuple[str, ...], ...] = ()
    seed: tuple[tuple[str, ...], ...] = field(default=(), compare=False)
    passes: int = 0
    errors: dict[str, float] = field(default_factory=dict)
    vectors: dict[str, np.ndarray] = field(default_factory=dict, repr=False, compare=False)
    er: float | None = None
    p: float | None = None
    part_sizes: tuple[int, ...] = ()
    p_parts: tuple[float, float] | None = None
    threshold: float | None = None
    passed: bool = False
    failed: str | None = None

    def to_dict(self) -> dict[str, Any]:
        """``group``, ``members``, ``parts``, ``sizes`` (examples per part), ``passes``,
        ``errors``, ``er``, ``p``, ``p_parts``, ``threshold``, ``passed``, ``failed``."""
        return {
            "group": self.group,
            "members": list(self.members),
            "parts": [list(p) for p in self.parts],
            "sizes": [int(v) for v in self.part_sizes],
            "passes": int(self.passes),
            "errors": {k: finite(v) for k, v in self.errors.items()},
            "er": finite(self.er),
            "p": finite(self.p),
            "p_parts": None if self.p_parts is None else [finite(v) for v in self.p_parts],
            "threshold": finite(self.threshold),
            "passed": bool(self.passed),
            "failed": self.failed,
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> SplitTest:
        """The test :meth:`to_dict` wrote (``eligible`` and ``seed`` empty, ``size`` the
        parts' examples); a null error or p-value reads as NaN."""
        sizes = tuple(int(v) for v in data["sizes"])
        p_parts = data["p_parts"]
        return cls(
            group=str(data["group"]),
            members=tuple(str(m) for m in data["members"]),
            eligible=(),
            size=sum(sizes),
            parts=tuple(tuple(str(m) for m in part) for part in data["parts"]),
            passes=int(data["passes"]),
            errors={str(k): _nan_if_none(v) for k, v in data["errors"].items()},
            er=_optional(data["er"]),
            p=_optional(data["p"]),
            part_sizes=sizes,
            p_parts=None
            if p_parts is None
            else (_nan_if_none(p_parts[0]), _nan_if_none(p_parts[1])),
            threshold=_optional(data["threshold"]),
            passed=bool(data["passed"]),
            failed=data["failed"],
        )


@dataclass
class SplitStep:
    """One split made: its position (1, 2, ...), the group split, the two parts' ids
    and members, and the group's test. :meth:`to_dict` is its one JSON form, a
    ``split_record.splits[]`` entry of report.json."""

    order: int
    group: str
    parts: tuple[str, str]
    members: tuple[tuple[str, ...], tuple[str, ...]]
    test: SplitTest

    @property
    def er(self) -> float | None:
        return self.test.er

    @property
    def p(self) -> float | None:
        return self.test.p

    def to_dict(self) -> dict[str, Any]:
        """``order``, ``group``, ``parts``, ``members`` (two lists), ``er``, ``p``."""
        return {
            "order": self.order,
            "group": self.group,
            "parts": list(self.parts),
            "members": [list(m) for m in self.members],
            "er": finite(self.er),
            "p": finite(self.p),
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], test: SplitTest) -> SplitStep:
        """The split :meth:`to_dict` wrote, with the test of its group."""
        a, b = (str(x) for x in data["parts"])
        left, right = (tuple(str(m) for m in side) for side in data["members"])
        return cls(int(data["order"]), str(data["group"]), (a, b), (left, right), test)


@dataclass
class SplitRecord:
    """Everything Split decided: every group tested, the splits in order, the groups.

    :meth:`to_dict` is its one JSON form, report.json's ``split_record``. ``objects``,
    ``sizes`` and ``n`` describe the run (report.json states them in ``log`` and
    ``parameters``): not in that form, not compared."""

    objects: list[str] = field(compare=False)
    sizes: dict[str, int] = field(compare=False)
    n: int = field(compare=False)
    alpha: float
    tests: list[SplitTest] = field(default_factory=list)
    splits: list[SplitStep] = field(default_factory=list)
    groups: list[list[str]] = field(default_factory=list)
    group_ids: list[str] = field(default_factory=list)
    gloo: str = GLOO_MODE

    def to_dict(self) -> dict[str, Any]:
        return {
            "alpha": finite(self.alpha),
            "gloo": self.gloo,
            "tests": [t.to_dict() for t in self.tests],
            "splits": [s.to_dict() for s in self.splits],
            "groups": [list(g) for g in self.groups],
            "group_ids": list(self.group_ids),
        }

    @classmethod
    def from_dict(
        cls,
        data: Mapping[str, Any],
        *,
        objects: Sequence[str] | None = None,
        sizes: Mapping[str, int] | None = None,
        n: int = 5,
    ) -> SplitRecord:
        """The record :meth:`to_dict` wrote; each split gets the test of its group.
        ``objects`` (default: the groups' members), ``sizes`` and ``n`` describe the run."""
        tests = [SplitTest.from_dict(t) for t in data["tests"]]
        passed = {t.group: t for t in tests if t.passed}
        groups = [[str(o) for o in g] for g in data["groups"]]
        return cls(
            objects=list(objects) if objects is not None else [o for g in groups for o in g],
            sizes=dict(sizes or {}),
            n=n,
            alpha=float(data["alpha"]),
            tests=tests,
            splits=[SplitStep.from_dict(sp, passed[str(sp["group"])]) for sp in data["splits"]],
            groups=groups,
            group_ids=[str(g) for g in data["group_ids"]],
            gloo=str(data["gloo"]),
        )

    def split_tree(self) -> list[tuple[str, str, str]]:
        """``[(group, part_1, part_2)]`` in split order."""
        return [(s.group, s.parts[0], s.parts[1]) for s in self.splits]


def _optional(v: Any) -> float | None:
    return None if v is None else float(v)


def _nan_if_none(v: Any) -> float:
    return float("nan") if v is None else float(v)


class _Splitter:
    """One Split run over one collection of learning sets (see module doc)."""

    def __init__(
        self,
        sets: LearningSets,
        learner: Any,
        n: int,
        alpha: float,
        max_passes: int,
        workers: PairWorkers | None = None,
        progress: Callable[[int, int], None] | None = None,
    ) -> None:
        self.sets = sets
        self.workers = workers
        self.progress = progress
        self._actions = None if workers is None or sets is workers.source else sets.n_actions()
        self.learner = learner
        self.n = n
        self.m = max(n, 1)
        self.alpha = alpha
        self.max_passes = max_passes
        self.classes = list(sets.classes)
        self.pos = {o: k for k, o in enumerate(sets.ids)}
        self.size = {o: len(sets[o]) for o in sets.ids}
        self._held_out: dict[tuple[tuple[str, ...], str], np.ndarray] = {}

    def ordered(self, members: Sequence[str]) -> tuple[str, ...]:
        return tuple(sorted(members, key=self.pos.__getitem__))

    # GLOO pieces, through the engine's gloo(): learn and test sets are disjoint
    def held_out(self, part: tuple[str, ...], o: str) -> np.ndarray:
        """``GLOO(A, part \\ {o}, o)``: errors on o's examples of the part's model
        built without o (the uniform model when nothing is left)."""
        rest = tuple(x for x in part if x != o)
        key = (rest, o)
        e = self._held_out.get(key)
        if e is None:
            e = gloo(
                self.learner, [self.sets[x] for x in rest], [self.sets[o]], classes=self.classes
            ).errors
            self._held_out[key] = e
        return e

    def prefetch(self, wanted: Sequence[tuple[tuple[str, ...], str]]) -> None:
        """Compute the ``held_out(part, o)`` not yet known on the workers, if any (the
        same numbers as here: each is one deterministic fit and prediction)."""
        if self.workers is None:
            return
        todo = []
        for part, o in wanted:
            key = (tuple(x for x in part if x != o), o)
            if key not in self._held_out and self.size[o] and key not in todo:
                todo.append(key)
        if len(todo) < 2:
            return
        items = [(self._actions, rest, o) for rest, o in todo]
        for key, e in zip(todo, self.workers.map(_held_out_task, items), strict=True):
            self._held_out[key] = e

    def vector(self, part: tuple[str, ...]) -> np.ndarray:
        """Every member's held-out errors, members in collection order."""
        pieces = [self.held_out(part, o) for o in part if self.size[o]]
        return np.concatenate(pieces) if pieces else np.zeros(0)

    def mean_held_out(self, part: tuple[str, ...], members: Sequence[str]) -> dict[str, float]:
        return {o: float(self.held_out(part, o).mean()) for o in members if self.size[o]}

    def cross(self, part: tuple[str, ...], targets: Sequence[str]) -> dict[str, float]:
        """Mean error of ``A(part)`` on each target's examples (targets outside the part)."""
        targets = [o for o in targets if self.size[o]]
        if not targets:
            return {}
        e = gloo(
            self.learner,
            [self.sets[o] for o in part],
            [self.sets[o] for o in targets],
            classes=self.classes,
        ).errors
        out = {}
        start = 0
        for o in targets:
            out[o] = float(e[start : start + self.size[o]].mean())
            start += self.size[o]
        return out

    def with_minor(
        self, p: tuple[str, ...], q: tuple[str, ...], minor: Sequence[str]
    ) -> tuple[tuple[str, ...], tuple[str, ...]]:
        """Attach the members below m examples to the part with more eligible examples."""
        if not minor:
            return p, q
        sp = sum(self.size[o] for o in p)
        sq = sum(self.size[o] for o in q)
        if sp > sq or (sp == sq and self.pos[p[0]] < self.pos[q[0]]):
            return self.ordered(p + tuple(minor)), q
        return p, self.ordered(q + tuple(minor))

    def by_first(self, parts: Sequence[tuple[str, ...]]) -> tuple[tuple[str, ...], ...]:
        return tuple(sorted(parts, key=lambda s: self.pos[s[0]]))

    def seed(self, eligible: tuple[str, ...]) -> tuple[tuple[str, ...], tuple[str, ...]]:
        """The two most dissimilar members, and every other member with the nearer one.

        Dissimilarity of a and b: ``ē(a -> b) + ē(b -> a)``, the mean error of a's own
        model on b's examples plus the converse (rounded to 1e-9). Largest wins, ties
        to the earlier pair in collection order; a member goes with b only when it is
        nearer to b by more than 1e-9."""
        if self.workers is not None:
            items = [(self._actions, (a,), [b for b in eligible if b != a]) for a in eligible]
            found = self.workers.map(_cross_task, items)
            cross = dict(zip(eligible, found, strict=True))
        else:
            cross = {a: self.cross((a,), [b for b in eligible if b != a]) for a in eligible}

        def dis(a: str, b: str) -> float:
            return round(cross[a][b] + cross[b][a], ROUND)

        best = None
        for x, a in enumerate(eligible):
            for b in eligible[x + 1 :]:
                key = (-dis(a, b), x)
                if best is None or key < best[0]:
                    best = (key, a, b)
        assert best is not None
        _, a, b = best
        p = [a]
        q = [b]
        for o in eligible:
            if o in (a, b):
                continue
            (q if dis(o, b) < dis(o, a) - TOLERANCE else p).append(o)
        return self.ordered(p), self.ordered(q)

    # one group
    def test(self, gid: str, members: tuple[str, ...]) -> SplitTest:
        eligible = tuple(o for o in members if self.size[o] >= self.m)
        minor = tuple(o for o in members if self.size[o] < self.m)
        t = SplitTest(gid, members, eligible, sum(self.size[o] for o in members))
        if len(eligible) < 2 * MIN_PART:
            t.failed = FAILED_MIN_EXAMPLES
            return t
        p_el, q_el = self.seed(eligible)
        t.seed = self.by_first((p_el, q_el))
        seen = {frozenset(p_el)}
        while True:
            t.passes += 1
            p, q = self.with_minor(p_el, q_el, minor)
            self.prefetch([(p, o) for o in p_el] + [(q, o) for o in q_el])
            own_p = self.mean_held_out(p, p_el)
            own_q = self.mean_held_out(q, q_el)
            other_p = self.cross(q, p_el)  # A(Q) on P's eligible members
            other_q = self.cross(p, q_el)
            move_p = [o for o in p_el if other_p[o] < own_p[o] - TOLERANCE]
            move_q = [o for o in q_el if other_q[o] < own_q[o] - TOLERANCE]
            if not move_p and not move_q:
                break
            new_p = self.ordered([o for o in p_el if o not in move_p] + move_q)
            new_q = self.ordered([o for o in q_el if o not in move_q] + move_p)
            if len(new_p) < MIN_PART or len(new_q) < MIN_PART:
                t.parts = self.by_first((p, q))
                t.failed = FAILED_NO_BIPARTITION
                return t
            if frozenset(new_p) in seen or frozenset(new_q) in seen or t.passes >= self.max_passes:
                break
            seen.add(frozenset(new_p))
            p_el, q_el = new_p, new_q
        parts = self.by_first((p, q))
        t.parts = parts
        if len(p_el) < MIN_PART or len(q_el) < MIN_PART:
            t.failed = FAILED_NO_BIPARTITION
            return t
        t.part_sizes = tuple(sum(self.size[o] for o in s) for s in parts)
        # the test: each example's held-out error under its part's model vs the group's
        part_of = {o: k for k, s in enumerate(parts) for o in s}
        self.prefetch([(members, o) for o in members] + [(parts[part_of[o]], o) for o in members])
        e_g = self.vector(members)
        e_split = np.concatenate(
            [self.held_out(parts[part_of[o]], o) for o in members if self.size[o]]
        )
        in_part = [
            np.concatenate([np.full(self.size[o], part_of[o] == k) for o in members])
            for k in (0, 1)
        ]
        t.vectors = {"G": e_g, "split": e_split}
        t.errors = {
            "G,G": float(e_g.mean()),
            "P,P": float(e_split[in_part[0]].mean()),
            "Q,Q": float(e_split[in_part[1]].mean()),
            "G,P": float(e_g[in_part[0]].mean()),
            "G,Q": float(e_g[in_part[1]].mean()),
        }
        t.er = t.errors["G,G"] - float(e_split.mean())
        t.p = one_sided_paired_p(e_split, e_g)
        t.p_parts = (
            one_sided_paired_p(e_split[in_part[0]], e_g[in_part[0]]),
            one_sided_paired_p(e_split[in_part[1]], e_g[in_part[1]]),
        )
        t.threshold = bonferroni_threshold(self.alpha, len(eligible))
        gains = (t.errors["G,P"] - t.errors["P,P"], t.errors["G,Q"] - t.errors["Q,Q"])
        if not (t.er > TOLERANCE and min(gains) > TOLERANCE):
            t.failed = FAILED_ER
        elif not max(t.p_parts) <= t.threshold:
            t.failed = FAILED_SIGNIFICANCE
        t.passed = t.failed is None
        return t

    def run(self) -> SplitRecord:
        ids = list(self.sets.ids)
        record = SplitRecord(
            objects=ids,
            sizes=self.sets.sizes(),
            n=self.n,
            alpha=self.alpha,
            gloo=GLOO_MODE,
        )
        if not ids:
            return record
        leaves: list[tuple[str, tuple[str, ...]]] = []
        queue: deque[tuple[str, tuple[str, ...]]] = deque(
            [(ROOT_ID if len(ids) > 1 else ids[0], tuple(ids))]
        )
        while queue:
            gid, members = queue.popleft()
            t = self.test(gid, members)
            record.tests.append(t)
            if self.progress is not None:
                self.progress(len(record.tests), len(record.splits) + int(t.passed))
            if not t.passed:
                leaves.append((gid, members))
                continue
            a, b = t.parts
            ida = a[0] if len(a) == 1 else f"{gid}.1"
            idb = b[0] if len(b) == 1 else f"{gid}.2"
            record.splits.append(SplitStep(len(record.splits) + 1, gid, (ida, idb), (a, b), t))
            queue.append((ida, a))
            queue.append((idb, b))
        leaves.sort(key=lambda g: self.pos[g[1][0]])
        record.groups = [list(m) for _, m in leaves]
        record.group_ids = [g for g, _ in leaves]
        return record


def split(
    sets: LearningSets,
    learner: Any,
    n: int = 5,
    alpha: float = DEFAULT_ALPHA,
    max_passes: int = DEFAULT_MAX_PASSES,
    workers: PairWorkers | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> SplitRecord:
    """Run Split on ``sets`` with base learner ``learner``, threshold ``n`` and
    significance level ``alpha`` (before the Bonferroni correction). ``workers``
    (``ermtrace.engine.search.PairWorkers`` made for ``sets`` or the log they were cut
    from) computes the seed's cross errors and each pass's held-out errors on its
    workers (the same record); ``progress(groups tested, splits)`` after each test."""
    if not 0.0 < alpha < 1.0:
        raise ValueError(f"alpha must be in (0, 1), got {alpha}")
    if max_passes < 1:
        raise ValueError(f"max_passes must be at least 1, got {max_passes}")
    return _Splitter(sets, learner, n, alpha, max_passes, workers, progress).run()


def _worker_splitter(sets: LearningSets, learner: Any, actions: int | None) -> _Splitter:
    cut = sets if actions is None else sets.upto(actions)
    return _Splitter(cut, learner, 1, DEFAULT_ALPHA, DEFAULT_MAX_PASSES)


def _cross_task(sets: LearningSets, learner: Any, item: Any) -> dict[str, float]:
    """``_Splitter.cross`` on a worker (``PairWorkers.map``)."""
    actions, part, targets = item
    return _worker_splitter(sets, learner, actions).cross(part, targets)


def _held_out_task(sets: LearningSets, learner: Any, item: Any) -> np.ndarray:
    """``GLOO(A, rest, o)`` (``_Splitter.held_out``) on a worker."""
    actions, rest, o = item
    return _worker_splitter(sets, learner, actions).held_out((*rest, o), o)


__all__ = [
    "DEFAULT_ALPHA",
    "DEFAULT_MAX_PASSES",
    "FAILED_ER",
    "FAILED_MIN_EXAMPLES",
    "FAILED_NO_BIPARTITION",
    "FAILED_SIGNIFICANCE",
    "MIN_PART",
    "ROOT_ID",
    "SplitRecord",
    "SplitStep",
    "SplitTest",
    "bonferroni_threshold",
    "split",
]
