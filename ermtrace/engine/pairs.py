"""ESTIMATE-ERRORS-AND-SIGNIFICANCES: the nine error vectors of a pair, ER, t-tests, criteria.

For objects i, j with learning sets L_i, L_j and L_M = L_i ++ L_j, the model built on
X in {i, j, M} is tested on Y in {i, j, M} by GLOO. By the definition (identity of
examples), everything follows from five pieces:

- ``LOO(i)``, ``LOO(j)``, ``LOO(M)``: leave-one-out errors on each set;
- ``A(L_i)`` on ``L_j`` and ``A(L_j)`` on ``L_i`` (disjoint: plain train/test).

``e(i,M) = LOO(i) ++ e(i,j)``, ``e(j,M) = e(j,i) ++ LOO(j)``, ``e(M,i)`` and
``e(M,j)`` are the two parts of ``LOO(M)``.

:class:`PairEstimator` caches per-object work across the pairs of one ERM run: a
(possibly merged) object's LOO vector and its full-data model, and that model's
error vector on each original object's examples (a merged set is a concatenation of
original ones, so ``e(k, M(a,b)) = e(k, a) ++ e(k, b)``). Only ``LOO(M)`` is new
for a pair, and it becomes the merged object's LOO if the pair is merged.
:meth:`PairEstimator.forget` drops a merged-away object's error vectors (no later
pair uses its model), so the cache holds about k x (objects) vectors, not one per
object ever made.
``cache=False`` recomputes every piece for every pair (the generic path, for
benchmarks); the numbers are the same.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.special import stdtr

from ermtrace.engine.gloo import (
    TOLERANCE,
    ZERO,
    ConstantModel,
    EncodedModel,
    KFoldCV,
    Runtime,
    concat_rows,
)
from ermtrace.engine.memo import fitted
from ermtrace.engine.pairstats import (
    FAILED_COMPLEMENT_CODE,
    FAILED_ER_CODE,
    NOT_FAILED,
    gloo_rules,
    p_values,
    pair_stats,
)
from ermtrace.learners.encoded import supports_many
from ermtrace.learningsets import LearningSets

ROLES = ("i", "j", "M")
KEYS: tuple[tuple[str, str], ...] = tuple((a, b) for a in ROLES for b in ROLES)
FAILED_MIN_EXAMPLES = "min_examples"
FAILED_ER = "er"
FAILED_COMPLEMENT = "complement"


def _mean(v: np.ndarray) -> float:
    """``float(v.mean())`` of a float64 vector with the same arithmetic (numpy's
    pairwise ``add.reduce``, then one division) without ``ndarray.mean``'s Python
    wrapper, which costs more than the sum on vectors of a few hundred errors."""
    return float(np.add.reduce(v) / v.shape[0])


def _sd(d: np.ndarray, mean: float) -> float:
    """``float(d.std(ddof=1))`` with numpy's own steps (deviations from the mean,
    squared, pairwise-summed, divided by N - 1, square root), ``mean`` being
    :func:`_mean` of ``d``."""
    x = d - mean
    return math.sqrt(float(np.add.reduce(x * x) / (d.shape[0] - 1)))


def one_sided_paired_p(a: np.ndarray, b: np.ndarray) -> float:
    """p of H0 "mean(a) >= mean(b)" against "less" (R: ``t.test(a, b, paired=TRUE,
    alternative="less")``), with the spec's zero-variance rule: when sd(a - b) is
    below 1e-12, p = 0 if mean(a - b) < -1e-12, else 1."""
    d = np.asarray(a, dtype=np.float64) - np.asarray(b, dtype=np.float64)
    N = len(d)
    if N == 0:
        return 1.0
    mean = _mean(d)
    sd = _sd(d, mean) if N > 1 else 0.0
    if not sd >= ZERO:  # also catches N == 1
        return 0.0 if mean < -ZERO else 1.0
    tstat = mean / (sd / math.sqrt(N))
    # Student's t CDF: the kernel scipy.stats.t.cdf calls, without its argument
    # handling (same numbers; that wrapper cost ~60 us per call, two per pair)
    return float(stdtr(N - 1, tstat))


@dataclass(slots=True)
class PairEstimate:
    """One pair's evaluation. ``errors``/``vectors`` are empty when criterion 1 failed.

    :meth:`to_dict` is its one JSON form, a ``merge_record.evaluations[]`` entry of
    report.json (docs/report-schema.md); the members of each side and the error vectors
    are not in it (the members follow from the record's merges, see
    :meth:`ermtrace.engine.erm.MergeRecord.from_dict`; the vectors are large and not
    compared for equality). Slotted: an analysis keeps every pair it evaluated."""

    i: str
    j: str
    members_i: tuple[str, ...]
    members_j: tuple[str, ...]
    n_i: int
    n_j: int
    errors: dict[tuple[str, str], float] = field(default_factory=dict)
    vectors: dict[tuple[str, str], np.ndarray] = field(
        default_factory=dict, repr=False, compare=False
    )
    er: float | None = None
    p_i: float | None = None
    p_j: float | None = None
    passed: bool = False
    failed: str | None = None

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        """Pickled as one flat tuple (workers send back tens of thousands per round): the
        slotted dataclass's default state (a field list walked per object) cost about
        twice as much to load."""
        errors = self.errors
        values: tuple[Any, ...] | None = None
        if tuple(errors) == KEYS:
            values = tuple(errors.values())
        elif errors:
            values = tuple(errors.items())
        return (
            _rebuild_estimate,
            (
                self.i,
                self.j,
                self.members_i,
                self.members_j,
                self.n_i,
                self.n_j,
                values,
                self.vectors or None,
                self.er,
                self.p_i,
                self.p_j,
                self.passed,
                self.failed,
            ),
        )

    @property
    def pair(self) -> tuple[str, str]:
        return (self.i, self.j)

    @property
    def sizes(self) -> tuple[int, int]:
        return (self.n_i, self.n_j)

    @property
    def merged_id(self) -> str:
        return f"M({self.i},{self.j})"

    def p_values(self) -> tuple[float, float]:
        """``(p_i, p_j)`` of a pair that passed criterion 1 (the only ones ranked)."""
        if self.p_i is None or self.p_j is None:
            raise ValueError(f"pair ({self.i}, {self.j}) has no p-values: {self.failed}")
        return self.p_i, self.p_j

    def rank_key(self) -> tuple[float, float]:
        p_i, p_j = self.p_values()
        return (max(p_i, p_j), min(p_i, p_j))

    def members_key(self) -> list[list[str]]:
        return sorted([sorted(self.members_i), sorted(self.members_j)])

    def to_dict(self) -> dict[str, Any]:
        """The report form: ``pair``, ``sizes``, ``er``, ``p_i``, ``p_j``, ``errors``
        (the nine ē's keyed ``"i,M"``..., non-finite as null), ``passed``, ``failed``."""
        errors = self.errors
        return {
            "pair": [self.i, self.j],
            "sizes": [int(self.n_i), int(self.n_j)],
            "er": finite(self.er),
            "p_i": finite(self.p_i),
            "p_j": finite(self.p_j),
            "errors": {ERROR_NAMES[k]: finite(errors[k]) for k in KEYS if k in errors},
            "passed": bool(self.passed),
            "failed": self.failed,
        }

    @classmethod
    def from_dict(
        cls,
        data: Mapping[str, Any],
        members: tuple[tuple[str, ...], tuple[str, ...]] | None = None,
    ) -> PairEstimate:
        """The estimate :meth:`to_dict` wrote; ``members`` the original objects of each
        side (default: each side is one original object). A null ē reads as NaN."""
        i, j = (str(x) for x in data["pair"])
        n_i, n_j = (int(x) for x in data["sizes"])
        errors = {
            ERROR_KEYS[name]: float("nan") if v is None else float(v)
            for name, v in data["errors"].items()
        }
        return cls(
            i,
            j,
            members[0] if members is not None else (i,),
            members[1] if members is not None else (j,),
            n_i,
            n_j,
            errors,
            er=_optional(data["er"]),
            p_i=_optional(data["p_i"]),
            p_j=_optional(data["p_j"]),
            passed=bool(data["passed"]),
            failed=data["failed"],
        )


def _rebuild_estimate(
    i: str,
    j: str,
    members_i: tuple[str, ...],
    members_j: tuple[str, ...],
    n_i: int,
    n_j: int,
    values: tuple[Any, ...] | None,
    vectors: dict[tuple[str, str], np.ndarray] | None,
    er: float | None,
    p_i: float | None,
    p_j: float | None,
    passed: bool,
    failed: str | None,
) -> PairEstimate:
    """:meth:`PairEstimate.__reduce__`'s inverse."""
    if values is None:
        errors: dict[tuple[str, str], float] = {}
    elif len(values) == len(KEYS) and not isinstance(values[0], tuple):
        errors = dict(zip(KEYS, values, strict=True))
    else:
        errors = dict(values)
    return PairEstimate(
        i, j, members_i, members_j, n_i, n_j, errors, vectors or {}, er, p_i, p_j, passed, failed
    )


ERROR_NAMES = {key: ",".join(key) for key in KEYS}
"""``("i", "M") -> "i,M"``: one string per key, shared by every serialized pair."""
ERROR_KEYS = {name: key for key, name in ERROR_NAMES.items()}


def finite(v: float | None) -> float | None:
    """A number as the report writes it: a float, or None for None, NaN and infinities."""
    if v is None:
        return None
    v = float(v)
    return v if math.isfinite(v) else None


def _optional(v: Any) -> float | None:
    return None if v is None else float(v)


def judge(n_i: int, n_j: int, errors: dict[tuple[str, str], float], n: int) -> str | None:
    """Which criterion fails first (None: a candidate). ``errors`` may be empty for 1."""
    if min(n_i, n_j) < max(n, 1):
        return FAILED_MIN_EXAMPLES
    er = (n_i * errors[("i", "i")] + n_j * errors[("j", "j")]) / (n_i + n_j) - errors[("M", "M")]
    if not er >= -TOLERANCE:
        return FAILED_ER
    if not errors[("M", "M")] <= min(errors[("i", "M")], errors[("j", "M")]) + TOLERANCE:
        return FAILED_COMPLEMENT
    return None


def estimate_from_vectors(
    i: str,
    j: str,
    members_i: Sequence[str],
    members_j: Sequence[str],
    vectors: dict[tuple[str, str], np.ndarray],
    n: int,
) -> PairEstimate:
    """ē's, ER, p-values and criteria from the nine vectors."""
    n_i = len(vectors[("i", "i")])
    n_j = len(vectors[("j", "j")])
    errors = {k: _mean(v) if len(v) else float("nan") for k, v in vectors.items()}
    est = PairEstimate(i, j, tuple(members_i), tuple(members_j), n_i, n_j, errors, vectors)
    est.er = (n_i * errors[("i", "i")] + n_j * errors[("j", "j")]) / (n_i + n_j) - errors[
        ("M", "M")
    ]
    est.p_i = one_sided_paired_p(vectors[("M", "M")], vectors[("i", "M")])
    est.p_j = one_sided_paired_p(vectors[("M", "M")], vectors[("j", "M")])
    est.failed = judge(n_i, n_j, errors, n)
    est.passed = est.failed is None
    return est


def _nine(
    loo_i: np.ndarray,
    loo_j: np.ndarray,
    e_ij: np.ndarray,
    e_ji: np.ndarray,
    loo_m: np.ndarray,
    ni: int,
) -> dict[tuple[str, str], np.ndarray]:
    """The nine error vectors from the five pieces (module doc)."""
    return {
        ("i", "i"): loo_i,
        ("i", "j"): e_ij,
        ("i", "M"): np.concatenate([loo_i, e_ij]),
        ("j", "i"): e_ji,
        ("j", "j"): loo_j,
        ("j", "M"): np.concatenate([e_ji, loo_j]),
        ("M", "i"): loo_m[:ni],
        ("M", "j"): loo_m[ni:],
        ("M", "M"): loo_m,
    }


BATCH_ROWS = 1_000_000
"""Merged rows per batch of :meth:`PairEstimator.estimate_many` (its arrays' length)."""


@dataclass(eq=False)
class Block:
    """A current object of an ERM run: an original object or a merger of several."""

    id: str
    members: tuple[str, ...]
    Z: Any
    y: np.ndarray
    yi: np.ndarray
    folds: np.ndarray | None
    loo: np.ndarray | None = None
    model: Any = None
    slot: int | None = None
    """Its model's slot in the batched path's model table (``PairEstimator.estimate_many``)."""
    rows: np.ndarray | None = None
    """Its rows in the batched path's packed table of every original's rows."""

    def __len__(self) -> int:
        return len(self.y)


class PairEstimator:
    """Pair estimation over one collection of learning sets, with per-object caching."""

    def __init__(
        self,
        sets: LearningSets,
        learner: Any,
        n: int = 5,
        cv: KFoldCV | None = None,
        cache: bool = True,
    ) -> None:
        self.sets = sets
        self.n = n
        self.cv = cv
        self.cache = cache
        self.rt = Runtime(learner, sets.classes)
        self.encoded = self.rt.use_encoded(sets)
        """Fits take the sets' arrays (the learner's encoded path), not DataFrames."""
        self.originals: dict[str, Block] = {}
        for s in sets.sets:
            folds = cv.folds(s.object_id, len(s)) if cv is not None else None
            self.originals[s.object_id] = Block(
                s.object_id,
                (s.object_id,),
                self.rt.data_of(s, self.encoded),
                s.y,
                self.rt.labels_of(s, self.encoded),
                folds,
            )
        self._cross: dict[str, dict[str, np.ndarray]] = {}
        """Block id -> original member id -> errors of the block's model on it."""
        self.batched = cache and cv is None and self.encoded and supports_many(learner)
        """Pairs are evaluated many per compiled call (:meth:`estimate_many`)."""
        self._rows: Any = None  # the batched path's packed rows of every original
        self._table: Any = None  # and its model table
        if self.batched:
            ids = list(sets.ids)
            sizes = np.array([len(self.originals[o]) for o in ids], dtype=np.int64)
            self._start = dict(
                zip(ids, np.concatenate([[0], np.cumsum(sizes)]).tolist(), strict=False)
            )
            self._codes = np.zeros(0, dtype=np.int64)
            if ids:
                self._rows = concat_rows([self.originals[o].Z for o in ids])
                self._codes = np.concatenate([self.originals[o].yi for o in ids]).astype(np.int64)
                self._table = learner.model_table(self._rows.schema, len(sets.classes))

    # building blocks
    def merged(
        self, a: Block, b: Block, new_id: str | None = None, loo: np.ndarray | None = None
    ) -> Block:
        folds = None
        if self.cv is not None:
            folds = np.concatenate([a.folds, b.folds])
        return Block(
            new_id or f"M({a.id},{b.id})",
            a.members + b.members,
            concat_rows([a.Z, b.Z]),
            np.concatenate([a.y, b.y]),
            np.concatenate([a.yi, b.yi]),
            folds,
            loo=loo if self.cache else None,
        )

    def loo(self, block: Block) -> np.ndarray:
        if block.loo is not None:
            return block.loo
        e = self.rt.loo_errors(block.Z, block.y, block.yi, block.folds)
        if self.cache:
            block.loo = e
        return e

    def model(self, block: Block) -> Any:
        if block.model is not None:
            return block.model
        if self.cache:
            # one model per member list per slice, shared with the other strategies
            m = fitted(
                self.sets,
                self.rt.estimator,
                block.members,
                lambda: self.rt.fit(block.Z, block.y, block.yi),
            )
        else:
            m = self.rt.fit(block.Z, block.y, block.yi)
        if self.cache:
            block.model = m
        return m

    def cross(self, block: Block, target: Block) -> np.ndarray:
        """Errors of ``A(block)`` on ``target``'s examples (disjoint sets)."""
        if not self.cache:
            return self.rt.errors(self.model(block), target.Z, target.yi)
        cache = self._cross.setdefault(block.id, {})
        parts = []
        for m in target.members:
            e = cache.get(m)
            if e is None:
                o = self.originals[m]
                e = self.rt.errors(self.model(block), o.Z, o.yi)
                cache[m] = e
            parts.append(e)
        return np.concatenate(parts) if len(parts) > 1 else parts[0]

    def forget(self, block: Block) -> None:
        """Drop ``block``'s cached error vectors (it was merged away: no pair uses its
        model again). Its LOO and model go with the block itself."""
        self._cross.pop(block.id, None)

    def vectors(self, a: Block, b: Block) -> tuple[dict[tuple[str, str], np.ndarray], np.ndarray]:
        """The nine vectors and LOO(M)."""
        loo_i = self.loo(a)
        loo_j = self.loo(b)
        e_ij = self.cross(a, b)
        e_ji = self.cross(b, a)
        mb = self.merged(a, b)
        loo_m = self.rt.loo_errors(mb.Z, mb.y, mb.yi, mb.folds)
        return _nine(loo_i, loo_j, e_ij, e_ji, loo_m, len(a)), loo_m

    def estimate(self, a: Block, b: Block) -> PairEstimate:
        if min(len(a), len(b)) < max(self.n, 1):
            return PairEstimate(
                a.id, b.id, a.members, b.members, len(a), len(b), failed=FAILED_MIN_EXAMPLES
            )
        v, _ = self.vectors(a, b)
        return estimate_from_vectors(a.id, b.id, a.members, b.members, v, self.n)

    keep_vectors = True
    """The batched path gives each estimate its nine vectors (set False to keep only
    the numbers, as an analysis does)."""

    # many pairs per call -------------------------------------------------------------
    def _index(self, block: Block) -> np.ndarray:
        """The block's rows in the packed table of every original's rows (kept on it)."""
        if block.rows is None:
            parts = [self._original_rows(m) for m in block.members]
            block.rows = parts[0] if len(parts) == 1 else np.concatenate(parts)
        return block.rows

    def _loo_many(self, indexes: Sequence[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """GLOO leave-one-out errors of each set of packed rows: (errors, offsets)."""
        offsets = np.zeros(len(indexes) + 1, dtype=np.int64)
        np.cumsum([len(ix) for ix in indexes], out=offsets[1:])
        index = np.concatenate(indexes) if indexes else np.zeros(0, dtype=np.int64)
        own = self.rt.estimator.loo_own_many(
            self._rows, self._codes, len(self.rt.classes), index, offsets
        )
        self.rt.fast_loo_calls += len(indexes)
        return gloo_rules(own, self._codes[index], offsets, len(self.rt.classes)), offsets

    def _slot(self, block: Block) -> int:
        if block.slot is None:
            model = self.model(block)
            if isinstance(model, ConstantModel):
                code = self.rt._class_index[model.classes_[0]]
                block.slot = self._table.add_constant(code)
            else:
                block.slot = self._table.add(model.model)
        return block.slot

    def _original_rows(self, member: str) -> np.ndarray:
        start = self._start[member]
        return np.arange(start, start + len(self.originals[member]), dtype=np.int64)

    def _cross_many(self, pairs: Sequence[tuple[Block, Block]]) -> tuple[np.ndarray, np.ndarray]:
        """Each pair's ``A(i)`` errors on j's examples, then ``A(j)``'s on i's, end to end,
        and where each run starts. Errors of a block's model on an original object's
        examples are kept (``cross``'s cache: a merged set's are its members' end to end),
        so only those not seen before are computed, in one call of the model table."""
        need: list[tuple[Block, str]] = []
        cache = self._cross
        for a, b in pairs:
            for block, target in ((a, b), (b, a)):
                known = cache.get(block.id)
                if known is None:
                    known = cache[block.id] = {}
                for m in target.members:
                    if m not in known:
                        known[m] = None  # type: ignore[assignment]  # filled below
                        need.append((block, m))
        if need:
            models = np.array([self._slot(block) for block, _ in need], dtype=np.int64)
            rows = [self._original_rows(m) for _, m in need]
            starts = np.zeros(len(rows) + 1, dtype=np.int64)
            np.cumsum([len(r) for r in rows], out=starts[1:])
            own = self._table.own_proba(
                models,
                self._rows.continuous,
                self._rows.nominal,
                self._codes,
                np.concatenate(rows),
                starts,
            )
            errors = 1.0 - own
            for (block, m), lo, hi in zip(need, starts[:-1], starts[1:], strict=True):
                self._cross[block.id][m] = errors[lo:hi].copy()
        parts: list[np.ndarray] = []
        lengths: list[int] = []
        for a, b in pairs:
            known = cache[a.id]
            if len(b.members) == 1:
                parts.append(known[b.members[0]])
            else:
                parts.extend([known[m] for m in b.members])
            lengths.append(len(b))
            known = cache[b.id]
            if len(a.members) == 1:
                parts.append(known[a.members[0]])
            else:
                parts.extend([known[m] for m in a.members])
            lengths.append(len(a))
        starts = np.zeros(len(lengths) + 1, dtype=np.int64)
        np.cumsum(lengths, out=starts[1:])
        return np.concatenate(parts), starts

    def estimate_many(self, pairs: Sequence[tuple[Block, Block]]) -> list[PairEstimate]:
        """:meth:`estimate` of each pair, in order, the same numbers bit for bit; on the
        batched path (``self.batched``) with a few compiled calls per batch
        (``ermtrace/engine/pairstats.py``, the learner's ``loo_own_many`` and model
        table) instead of several Python round trips per pair."""
        if not self.batched:
            return [self.estimate(a, b) for a, b in pairs]
        out: list[PairEstimate | None] = [None] * len(pairs)
        todo: list[int] = []
        least = max(self.n, 1)
        for p, (a, b) in enumerate(pairs):
            if min(len(a), len(b)) < least:
                out[p] = PairEstimate(
                    a.id, b.id, a.members, b.members, len(a), len(b), failed=FAILED_MIN_EXAMPLES
                )
            else:
                todo.append(p)
        start = 0
        while start < len(todo):
            # batches of at most BATCH_ROWS merged rows (memory: a few arrays of that size)
            end, rows = start, 0
            while end < len(todo) and (end == start or rows < BATCH_ROWS):
                a, b = pairs[todo[end]]
                rows += len(a) + len(b)
                end += 1
            chunk = todo[start:end]
            for p, e in zip(chunk, self._estimate_batch([pairs[p] for p in chunk]), strict=True):
                out[p] = e
            start = end
        return out  # type: ignore[return-value]

    def _estimate_batch(self, pairs: Sequence[tuple[Block, Block]]) -> list[PairEstimate]:
        blocks: dict[int, Block] = {}
        for a, b in pairs:
            blocks.setdefault(id(a), a)
            blocks.setdefault(id(b), b)
        order = list(blocks.values())
        indexes = {id(b): self._index(b) for b in order}
        missing = [b for b in order if b.loo is None]
        if missing:
            e, offsets = self._loo_many([indexes[id(b)] for b in missing])
            for b, lo, hi in zip(missing, offsets[:-1], offsets[1:], strict=True):
                b.loo = e[lo:hi].copy()
        slot_of = {id(b): k for k, b in enumerate(order)}
        block_start = np.zeros(len(order) + 1, dtype=np.int64)
        np.cumsum([len(b) for b in order], out=block_start[1:])
        block_loo = np.concatenate([b.loo for b in order])
        merged, merged_start = self._loo_many(
            [np.concatenate([indexes[id(a)], indexes[id(b)]]) for a, b in pairs]
        )
        cross, cross_start = self._cross_many(pairs)
        side_a = np.array([slot_of[id(a)] for a, _ in pairs], dtype=np.int64)
        side_b = np.array([slot_of[id(b)] for _, b in pairs], dtype=np.int64)
        errors, er, kinds, tests, failed = pair_stats(
            block_loo, block_start, side_a, side_b, merged, merged_start, cross, cross_start
        )
        p_both = p_values(kinds, tests)
        found = []
        codes = {FAILED_ER_CODE: FAILED_ER, FAILED_COMPLEMENT_CODE: FAILED_COMPLEMENT}
        for k, ((a, b), row, er_k, (p_i, p_j), f) in enumerate(
            zip(pairs, errors.tolist(), er.tolist(), p_both.tolist(), failed.tolist(), strict=True)
        ):
            est = PairEstimate(
                a.id,
                b.id,
                a.members,
                b.members,
                len(a),
                len(b),
                dict(zip(KEYS, row, strict=True)),
                er=er_k,
                p_i=p_i,
                p_j=p_j,
                failed=codes.get(f),
                passed=f == NOT_FAILED,
            )
            if self.keep_vectors:
                ni = len(a)
                loo_m = merged[merged_start[k] : merged_start[k + 1]].copy()
                e_ij = cross[cross_start[2 * k] : cross_start[2 * k + 1]].copy()
                e_ji = cross[cross_start[2 * k + 1] : cross_start[2 * k + 2]].copy()
                assert a.loo is not None and b.loo is not None
                est.vectors = _nine(a.loo, b.loo, e_ij, e_ji, loo_m, ni)
            found.append(est)
        return found

    def user_model(self, block: Block) -> Any:
        """The block's full-data model as a user-facing model taking DataFrames."""
        model = self.model(block)
        if isinstance(model, ConstantModel | EncodedModel):
            return model
        return self.rt.wrap(model, self.sets[block.members[0]].X)


def estimate_pair(
    sets: LearningSets, i: str, j: str, learner: Any, n: int = 5, cv: KFoldCV | None = None
) -> PairEstimate:
    """Estimate one pair of original objects (convenience wrapper)."""
    pe = PairEstimator(sets.subset([i, j]), learner, n=n, cv=cv)
    return pe.estimate(pe.originals[i], pe.originals[j])


__all__ = [
    "FAILED_COMPLEMENT",
    "FAILED_ER",
    "FAILED_MIN_EXAMPLES",
    "KEYS",
    "Block",
    "PairEstimate",
    "PairEstimator",
    "estimate_from_vectors",
    "estimate_pair",
    "finite",
    "judge",
    "one_sided_paired_p",
]
