"""A round of pairs handed to the report's sinks as arrays (``PairBatch``) gives the
summary and the pairs table that the same pairs give one record at a time: the
rejected pairs' order (ties, NaN p-values, criterion-1 failures), the counts, every
row of pairs.parquet."""

from __future__ import annotations

import itertools

import numpy as np
import pandas as pd
from hypothesis import given, settings
from hypothesis import strategies as st

from ermtrace.engine.erm import Merge, MergeRecord
from ermtrace.engine.pairs import KEYS, PairBatch, PairNumbers, finite
from ermtrace.engine.pairstats import (
    FAILED_COMPLEMENT_CODE,
    FAILED_ER_CODE,
    FAILED_MIN_EXAMPLES_CODE,
    NOT_FAILED,
)
from ermtrace.report import pair_table
from ermtrace.report.merge_summary import SummarySink
from ermtrace.report.pair_table import PairSpool

CODES = np.array([NOT_FAILED, FAILED_ER_CODE, FAILED_COMPLEMENT_CODE, FAILED_MIN_EXAMPLES_CODE])


def _batch(seed: int, pairs: int) -> PairBatch:
    """``pairs`` pairs of made-up numbers: p-values on a coarse grid (ties), some NaN
    and infinite numbers, every kind of outcome."""
    rng = np.random.default_rng(seed)
    failed = CODES[rng.integers(0, len(CODES), pairs)].astype(np.int8)
    numbers = PairNumbers(
        rng.random((pairs, len(KEYS))),
        rng.normal(0.0, 0.1, pairs),
        np.round(rng.random((pairs, 2)), 1),
        failed,
    )
    numbers.p[rng.random((pairs, 2)) < 0.1] = np.nan
    numbers.errors[rng.random((pairs, len(KEYS))) < 0.05] = np.inf
    numbers.er[rng.random(pairs) < 0.05] = np.nan
    below = failed == FAILED_MIN_EXAMPLES_CODE
    numbers.errors[below] = numbers.er[below] = numbers.p[below] = np.nan
    ids = [f"o{k}" for k in range(pairs + 1)]
    return PairBatch(
        ids[:-1],
        ids[1:],
        [(o,) for o in ids[:-1]],
        [(o,) for o in ids[1:]],
        rng.integers(5, 50, pairs),
        rng.integers(5, 50, pairs),
        numbers,
    )


def _cut(batch: PairBatch, lo: int, hi: int) -> PairBatch:
    n = batch.numbers
    return PairBatch(
        batch.i[lo:hi],
        batch.j[lo:hi],
        batch.members_i[lo:hi],
        batch.members_j[lo:hi],
        batch.n_i[lo:hi],
        batch.n_j[lo:hi],
        PairNumbers(n.errors[lo:hi], n.er[lo:hi], n.p[lo:hi], n.failed[lo:hi]),
    )


def _record(batch: PairBatch) -> MergeRecord:
    """A record merging the first pair that passed (if any)."""
    record = MergeRecord(objects=[], sizes={}, n=5)
    passed = np.flatnonzero(batch.passed)
    if len(passed):
        e = batch.estimate(int(passed[0]))
        record.merges = [Merge(1, e.pair, e.merged_id, (e.members_i, e.members_j), e)]
    return record


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    pairs=st.integers(0, 300),
    cuts=st.lists(st.integers(0, 300), max_size=3),
    top=st.integers(0, 12),
)
def test_a_batch_summarizes_as_its_pairs_one_by_one(
    seed: int, pairs: int, cuts: list[int], top: int
) -> None:
    whole = _batch(seed, pairs)
    one_by_one, batched = SummarySink(top), SummarySink(top)
    for e in _batch(seed, pairs).estimates():
        one_by_one.add(e)
    bounds = [0, *sorted(min(c, pairs) for c in cuts), pairs]
    for lo, hi in itertools.pairwise(bounds):
        batched.add_batch(_cut(whole, lo, hi))
    record = _record(_batch(seed, pairs))
    want = one_by_one.finish(record).to_dict()
    assert batched.finish(record).to_dict() == want
    assert len(want["rejected"]) == min(top, pairs - len(record.merges))


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 10_000), pairs=st.integers(1, 120), cut=st.integers(0, 120))
def test_a_batch_spools_the_rows_of_its_pairs_one_by_one(seed: int, pairs: int, cut: int) -> None:
    pair_table.ROW_GROUP, saved = 32, pair_table.ROW_GROUP  # several spool batches a slice
    try:
        whole = _batch(seed, pairs)
        one_by_one, batched = PairSpool(), PairSpool()
        single = one_by_one.slice("ERM", 5)
        for e in _batch(seed, pairs).estimates():
            single.add(e)
        single.finish(_record(_batch(seed, pairs)))
        many = batched.slice("ERM", 5)
        cut = min(cut, pairs)
        many.add_batch(_cut(whole, 0, cut))
        many.add_batch(_cut(whole, cut, pairs))
        many.finish(_record(whole))
        want = one_by_one.frame()
        assert len(want) == pairs
        pd.testing.assert_frame_equal(batched.frame(), want)
        # and the rows are the records' numbers, non-finite ones null
        records = _batch(seed, pairs).estimates()
        merged = _record(whole).merges
        for name, value in (
            ("object_i", lambda e: e.i),
            ("size_j", lambda e: e.n_j),
            ("er", lambda e: finite(e.er)),
            ("p_j", lambda e: finite(e.p_j)),
            ("e_i_M", lambda e: finite(e.errors.get(("i", "M")))),
            ("e_M_M", lambda e: finite(e.errors.get(("M", "M")))),
            ("failed", lambda e: e.failed),
        ):
            got = [None if v is None or v != v else v for v in want[name].tolist()]
            assert got == [value(e) for e in records], name
        decided = ["outranked" if e.passed else e.failed for e in records]
        for m in merged:
            decided[[e.pair for e in records].index(m.pair)] = "merged"
        assert want["decision"].tolist() == decided
    finally:
        pair_table.ROW_GROUP = saved


def test_a_batchs_records_are_its_numbers() -> None:
    """``PairBatch.estimate``: criterion-1 failures have no numbers; the others keep
    every number as it is (NaN and infinities too) and their criterion."""
    batch = _batch(3, 200)
    again = PairBatch.of(batch.estimates())
    for k, e in enumerate(batch.estimates()):
        code = int(batch.numbers.failed[k])
        if code == FAILED_MIN_EXAMPLES_CODE:
            assert (e.errors, e.er, e.p_i, e.failed, e.passed) == (
                {},
                None,
                None,
                "min_examples",
                False,
            )
        else:
            assert list(e.errors) == list(KEYS) and e.passed == (code == NOT_FAILED)
        assert again.estimate(k) is e
    np.testing.assert_array_equal(again.numbers.errors, batch.numbers.errors)
    np.testing.assert_array_equal(again.numbers.p, batch.numbers.p)
    np.testing.assert_array_equal(again.numbers.failed, batch.numbers.failed)
