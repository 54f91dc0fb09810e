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
    FAILED_MIN_EXAMPLES_CODE,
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


FAILED_NAMES: dict[int, str | None] = {
    NOT_FAILED: None,
    FAILED_MIN_EXAMPLES_CODE: FAILED_MIN_EXAMPLES,
    FAILED_ER_CODE: FAILED_ER,
    FAILED_COMPLEMENT_CODE: FAILED_COMPLEMENT,
}
"""``failed`` code (``ermtrace/engine/pairstats.py``) -> the criterion's name (None: passed)."""
FAILED_CODES = {name: code for code, name in FAILED_NAMES.items()}

Vectors = dict[tuple[str, str], np.ndarray]


@dataclass(eq=False)
class PairNumbers:
    """The numbers of consecutive pair evaluations as arrays, one row a pair: the nine
    ē's (``errors``, ``KEYS`` order), ER, ``(p_i, p_j)`` and the ``failed`` code
    (:data:`FAILED_NAMES`); a pair that failed criterion 1 has NaN for all of them (its
    estimate has none). ``vectors``: each pair's nine error vectors, when kept.

    What a worker sends back for a run of pairs (a few arrays pickle in one piece,
    where one :class:`PairEstimate` per pair cost more to make, pickle and unpickle
    than the numbers themselves); :class:`PairBatch` joins them to the pairs' sides."""

    errors: np.ndarray
    er: np.ndarray
    p: np.ndarray
    failed: np.ndarray
    vectors: list[Vectors] | None = None

    def __len__(self) -> int:
        return len(self.failed)

    @classmethod
    def blank(cls, pairs: int) -> PairNumbers:
        """``pairs`` rows of criterion-1 failures, to be filled."""
        return cls(
            np.full((pairs, len(KEYS)), np.nan),
            np.full(pairs, np.nan),
            np.full((pairs, 2), np.nan),
            np.full(pairs, FAILED_MIN_EXAMPLES_CODE, dtype=np.int8),
        )

    @classmethod
    def of(cls, estimates: Sequence[PairEstimate]) -> PairNumbers:
        """The numbers of these estimates (their vectors too, when they have some)."""
        out = cls.blank(len(estimates))
        nan = float("nan")
        for k, e in enumerate(estimates):
            out.failed[k] = FAILED_CODES[e.failed]
            if e.failed != FAILED_MIN_EXAMPLES:
                out.errors[k] = [e.errors.get(key, nan) for key in KEYS]
                out.er[k] = nan if e.er is None else e.er
                out.p[k] = (nan if e.p_i is None else e.p_i, nan if e.p_j is None else e.p_j)
        if any(e.vectors for e in estimates):
            out.vectors = [e.vectors for e in estimates]
        return out

    @classmethod
    def join(cls, parts: Sequence[PairNumbers]) -> PairNumbers:
        """The runs ``parts`` end to end."""
        if len(parts) == 1:
            return parts[0]
        if not parts:
            return cls.blank(0)
        vectors: list[Vectors] | None = None
        if any(p.vectors is not None for p in parts):
            vectors = []
            for p in parts:
                vectors.extend(p.vectors if p.vectors is not None else [{}] * len(p))
        return cls(
            np.concatenate([p.errors for p in parts]),
            np.concatenate([p.er for p in parts]),
            np.concatenate([p.p for p in parts]),
            np.concatenate([p.failed for p in parts]),
            vectors,
        )


class PairBatch:
    """Consecutive evaluated pairs: each pair's two sides (ids, original members,
    examples) and its :class:`PairNumbers`. A :class:`PairEstimate` is made only for a
    pair that needs one (:meth:`estimate`, kept: ERM's candidates and a summary's
    closest rejected pairs), the same record the per-pair path makes, bit for bit;
    the rest stays in the arrays (a report's pair table reads them as columns)."""

    def __init__(
        self,
        i: list[str],
        j: list[str],
        members_i: list[tuple[str, ...]],
        members_j: list[tuple[str, ...]],
        n_i: np.ndarray,
        n_j: np.ndarray,
        numbers: PairNumbers,
    ) -> None:
        self.i, self.j = i, j
        self.members_i, self.members_j = members_i, members_j
        self.n_i, self.n_j = n_i, n_j
        self.numbers = numbers
        self._made: dict[int, PairEstimate] = {}

    @classmethod
    def of_pairs(cls, pairs: Sequence[tuple[Block, Block]], numbers: PairNumbers) -> PairBatch:
        """The batch of these pairs of blocks, evaluated as ``numbers``."""
        return cls(
            [a.id for a, _ in pairs],
            [b.id for _, b in pairs],
            [a.members for a, _ in pairs],
            [b.members for _, b in pairs],
            np.array([len(a) for a, _ in pairs], dtype=np.int64),
            np.array([len(b) for _, b in pairs], dtype=np.int64),
            numbers,
        )

    @classmethod
    def of(cls, estimates: Sequence[PairEstimate]) -> PairBatch:
        """The batch of these estimates (each is its own :meth:`estimate`)."""
        batch = cls(
            [e.i for e in estimates],
            [e.j for e in estimates],
            [e.members_i for e in estimates],
            [e.members_j for e in estimates],
            np.array([e.n_i for e in estimates], dtype=np.int64),
            np.array([e.n_j for e in estimates], dtype=np.int64),
            PairNumbers.of(estimates),
        )
        batch._made = dict(enumerate(estimates))
        return batch

    def __len__(self) -> int:
        return len(self.numbers)

    @property
    def passed(self) -> np.ndarray:
        """Which pairs passed every criterion (booleans)."""
        return np.asarray(self.numbers.failed == NOT_FAILED)

    def estimate(self, k: int) -> PairEstimate:
        """The ``k``-th pair's record (made once, then the same object)."""
        e = self._made.get(k)
        if e is None:
            e = self.estimates_at([k])[0]
        return e

    def estimates_at(self, at: Sequence[int]) -> list[PairEstimate]:
        """The records of the pairs at these positions (each made once: the numbers
        read from the arrays in one pass, not one numpy read per number)."""
        made = self._made
        new = [k for k in at if k not in made]
        if new:
            nums = self.numbers
            ix = np.array(new, dtype=np.int64)
            errors = nums.errors[ix].tolist()
            er = nums.er[ix].tolist()
            p = nums.p[ix].tolist()
            codes = nums.failed[ix].tolist()
            n_i = self.n_i[ix].tolist()
            n_j = self.n_j[ix].tolist()
            vectors = nums.vectors
            for r, k in enumerate(new):
                e = PairEstimate(
                    self.i[k], self.j[k], self.members_i[k], self.members_j[k], n_i[r], n_j[r]
                )
                code = codes[r]
                if code != FAILED_MIN_EXAMPLES_CODE:
                    e.errors = dict(zip(KEYS, errors[r], strict=True))
                    e.er = er[r]
                    e.p_i, e.p_j = p[r]
                e.failed = FAILED_NAMES[code]
                e.passed = code == NOT_FAILED
                if vectors is not None:
                    e.vectors = vectors[k]
                made[k] = e
        return [made[k] for k in at]

    def estimates(self) -> list[PairEstimate]:
        """Every pair's record, in order."""
        return self.estimates_at(range(len(self)))

    def drop_vectors(self) -> None:
        """Forget every pair's error vectors (the records made so far keep none either)."""
        self.numbers.vectors = None
        for e in self._made.values():
            e.vectors = {}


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
    positions: np.ndarray | None = None
    """The positions of its original members in the collection (the batched path)."""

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
            self._position = {o: k for k, o in enumerate(ids)}
            self._orig_start: list[int] = np.concatenate([[0], np.cumsum(sizes)]).tolist()
            self._orig_rows = [
                np.arange(lo, lo + size, dtype=np.int64)
                for lo, size in zip(self._orig_start, sizes.tolist(), strict=False)
            ]
            self._orig_first = np.array(self._orig_start[:-1], dtype=np.int64)
            self._orig_len = sizes
            self._errors = np.empty((0, int(sizes.sum())))
            """Row r: the errors of one current block's model on every packed row, those
            computed so far (``_filled[r]``: which originals' rows); the batched path's
            ``_cross``, one row per model (``_error_rows``: block id -> row)."""
            self._filled = np.zeros((0, len(ids)), dtype=np.bool_)
            self._error_rows: dict[str, int] = {}
            self._row_block: list[Block | None] = []
            self._free_rows: list[int] = []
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
        if self.batched:
            row = self._error_rows.pop(block.id, None)
            if row is not None:
                self._row_block[row] = None
                self._free_rows.append(row)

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
        return self._orig_rows[self._position[member]]

    def _positions(self, block: Block) -> np.ndarray:
        """The positions of the block's original members in the collection (kept on it)."""
        if block.positions is None:
            block.positions = np.array([self._position[m] for m in block.members], dtype=np.int64)
        return block.positions

    def _error_row(self, block: Block) -> int:
        """``block``'s row of the kept model errors (:attr:`_errors`), taken on first use
        (a row freed by :meth:`forget` if any)."""
        row = self._error_rows.get(block.id)
        if row is None:
            if not self._free_rows:
                self._grow_errors()
            row = self._error_rows[block.id] = self._free_rows.pop()
            self._filled[row] = False
            self._row_block[row] = block
        return row

    def _grow_errors(self) -> None:
        have = len(self._errors)
        rows = max(2 * have, len(self._orig_rows) + 16)
        errors = np.empty((rows, len(self._codes)))
        errors[:have] = self._errors
        filled = np.zeros((rows, len(self._orig_rows)), dtype=np.bool_)
        filled[:have] = self._filled
        self._errors, self._filled = errors, filled
        self._row_block.extend([None] * (rows - have))
        self._free_rows.extend(range(rows - 1, have - 1, -1))

    def _runs(self, starts: np.ndarray, lengths: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The rows ``starts[k] .. starts[k] + lengths[k]`` end to end, and where each run
        starts (``offsets``, one more than the runs)."""
        offsets = np.zeros(len(lengths) + 1, dtype=np.int64)
        np.cumsum(lengths, out=offsets[1:])
        index = np.repeat(starts - offsets[:-1], lengths) + np.arange(offsets[-1], dtype=np.int64)
        return index, offsets

    def _cross_many(self, pairs: Sequence[tuple[Block, Block]]) -> tuple[np.ndarray, np.ndarray]:
        """Each pair's ``A(i)`` errors on j's examples, then ``A(j)``'s on i's, end to end,
        and where each run starts. Errors of a block's model on an original object's
        examples are kept for the slice (as ``cross``'s cache keeps them: a merged set's
        are its members' end to end), one row over every packed row per model, so only
        those not seen before are computed, in one call of the model table, and the
        round's are read with one gather: array passes, not Python loops over the
        pairs' members."""
        models: list[int] = []
        targets: list[Block] = []
        for a, b in pairs:
            models.append(self._error_row(a))
            targets.append(b)
            models.append(self._error_row(b))
            targets.append(a)
        model_rows = np.array(models, dtype=np.int64)
        members = np.array([len(t.members) for t in targets], dtype=np.int64)
        positions = np.concatenate([self._positions(t) for t in targets])
        wanted = np.repeat(model_rows, members)
        missing = ~self._filled[wanted, positions]
        if missing.any():
            need_rows, need_at = wanted[missing], positions[missing]
            self._filled[need_rows, need_at] = True
            unique = np.unique(need_rows)
            slot = np.zeros(len(self._errors), dtype=np.int64)
            slot[unique] = [self._slot(self._row_block[r]) for r in unique.tolist()]
            lengths = self._orig_len[need_at]
            index, starts = self._runs(self._orig_first[need_at], lengths)
            own = self._table.own_proba(
                slot[need_rows],
                self._rows.continuous,
                self._rows.nominal,
                self._codes,
                index,
                starts,
            )
            self._errors[np.repeat(need_rows, lengths), index] = 1.0 - own
        sizes = np.array([len(t) for t in targets], dtype=np.int64)
        starts = np.zeros(len(targets) + 1, dtype=np.int64)
        np.cumsum(sizes, out=starts[1:])
        index = np.concatenate([self._index(t) for t in targets])
        return self._errors[np.repeat(model_rows, sizes), index], starts

    def estimate_many(self, pairs: Sequence[tuple[Block, Block]]) -> list[PairEstimate]:
        """:meth:`estimate` of each pair, in order, the same numbers bit for bit (see
        :meth:`estimate_numbers`)."""
        if not self.batched:
            return [self.estimate(a, b) for a, b in pairs]
        return self.estimate_batch(pairs).estimates()

    def estimate_batch(self, pairs: Sequence[tuple[Block, Block]]) -> PairBatch:
        """The pairs and their :meth:`estimate_numbers`, as one :class:`PairBatch`."""
        if not self.batched:
            return PairBatch.of([self.estimate(a, b) for a, b in pairs])
        return PairBatch.of_pairs(pairs, self.estimate_numbers(pairs))

    def estimate_numbers(self, pairs: Sequence[tuple[Block, Block]]) -> PairNumbers:
        """The numbers of :meth:`estimate` of each pair, in order, bit for bit, as arrays
        (each pair's vectors too with :attr:`keep_vectors`, or on the per-pair path); on
        the batched path (``self.batched``) with a few compiled calls per batch
        (``ermtrace/engine/pairstats.py``, the learner's ``loo_own_many`` and model
        table) instead of several Python round trips per pair."""
        if not self.batched:
            return PairNumbers.of([self.estimate(a, b) for a, b in pairs])
        out = PairNumbers.blank(len(pairs))
        if self.keep_vectors:
            out.vectors = [{} for _ in pairs]
        least = max(self.n, 1)
        todo = [p for p, (a, b) in enumerate(pairs) if min(len(a), len(b)) >= least]
        start = 0
        while start < len(todo):
            # batches of at most BATCH_ROWS merged rows (memory: a few arrays of that size)
            end, rows = start, 0
            while end < len(todo) and (end == start or rows < BATCH_ROWS):
                a, b = pairs[todo[end]]
                rows += len(a) + len(b)
                end += 1
            chunk = todo[start:end]
            if end - start == len(pairs):
                self._estimate_batch(pairs, out, slice(None))
            else:
                self._estimate_batch([pairs[p] for p in chunk], out, np.array(chunk))
            start = end
        return out

    def _estimate_batch(
        self, pairs: Sequence[tuple[Block, Block]], out: PairNumbers, rows: Any
    ) -> None:
        """Evaluate ``pairs`` (each side with at least n examples) into ``out``'s
        ``rows`` (an index array, or every row)."""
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
        out.errors[rows] = errors
        out.er[rows] = er
        out.p[rows] = p_values(kinds, tests)
        out.failed[rows] = failed
        if out.vectors is not None:
            targets = range(len(out))[rows] if isinstance(rows, slice) else rows.tolist()
            for k, ((a, b), row) in enumerate(zip(pairs, targets, strict=True)):
                loo_m = merged[merged_start[k] : merged_start[k + 1]].copy()
                e_ij = cross[cross_start[2 * k] : cross_start[2 * k + 1]].copy()
                e_ji = cross[cross_start[2 * k + 1] : cross_start[2 * k + 2]].copy()
                assert a.loo is not None and b.loo is not None
                out.vectors[row] = _nine(a.loo, b.loo, e_ij, e_ji, loo_m, len(a))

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
    "FAILED_CODES",
    "FAILED_COMPLEMENT",
    "FAILED_ER",
    "FAILED_MIN_EXAMPLES",
    "FAILED_NAMES",
    "KEYS",
    "Block",
    "PairBatch",
    "PairEstimate",
    "PairEstimator",
    "PairNumbers",
    "estimate_from_vectors",
    "estimate_pair",
    "finite",
    "judge",
    "one_sided_paired_p",
]
