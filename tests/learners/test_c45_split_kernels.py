"""c45's "split without one row" kernel against the literal rescan of the reduced rows.

``numeric_split_removals`` answers, for every removed row at once, what
``numeric_split`` gives on the node's sorted rows without that row; the leave-one-out
reads only it. Here every removal is checked against ``numeric_split(..., skip)``
bit for bit, on seeded random nodes with repeated values, groups of one row (which
vanish with their row, taking a cut with them, the last group included), two and
three classes and every ``minNoObj`` the tests use. ``numeric_removals`` (what the
leave-one-out calls, from a node's sorted rows) is checked the same way on values
closer than J48's 1e-5, whose removal can join, split or shift the runs between cuts.
"""

from __future__ import annotations

import numpy as np
import pytest

from ermtrace.learners.c45.split import (
    lnf_table,
    numeric_removals,
    numeric_split,
    numeric_split_removals,
)


def _node(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, int]:
    n_groups = int(rng.integers(1, 45))
    n_classes = int(rng.integers(2, 4))
    counts = rng.integers(0, int(rng.integers(1, 5)) + 1, size=(n_groups, n_classes))
    counts[counts.sum(axis=1) == 0, int(rng.integers(n_classes))] = 1
    gvals = np.round(np.cumsum(rng.random(n_groups) * 3 + 0.001), 3)
    return gvals, counts.astype(np.int64), n_classes


@pytest.mark.parametrize("seed", range(8))
def test_every_removal_equals_the_rescan_without_it(seed: int) -> None:
    rng = np.random.default_rng(seed)
    lnf = lnf_table(4096)
    for _ in range(150):
        gvals, counts, n_classes = _node(rng)
        min_obj = int(rng.integers(1, 4))
        vals = np.repeat(gvals, counts.sum(axis=1))
        cls = np.concatenate([np.repeat(np.arange(n_classes), c) for c in counts])
        kinds = [(g, c) for g in range(len(gvals)) for c in range(n_classes) if counts[g, c]]
        rem_group = np.array([g for g, _ in kinds], np.int64)
        rem_class = np.array([c for _, c in kinds], np.int64)
        bounds = np.repeat(gvals[:, None], 4, axis=1)  # one distinct value per group
        edge = np.zeros(len(kinds), np.int64)
        got = numeric_split_removals(bounds, counts, rem_group, rem_class, edge, min_obj, lnf)
        for t, (g, c) in enumerate(kinds):
            skip = int(np.flatnonzero((vals == gvals[g]) & (cls == c))[0])
            ok, gain, ratio, n_left, mid = numeric_split(vals, cls, skip, n_classes, min_obj, lnf)
            assert bool(got[0][t]) == ok, (seed, g, c)
            if ok:
                assert (got[1][t], got[2][t], got[3][t], got[4][t]) == (gain, ratio, n_left, mid)


def _chained_node(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, int]:
    """Sorted values whose gaps are 0, just below, about or above 1e-5, or wide."""
    m = int(rng.integers(1, 90))
    n_classes = int(rng.integers(2, 4))
    gaps = rng.choice(
        [0.0, 4e-6, 6e-6, 9e-6, 1e-5, 1.1e-5, 2e-5, 0.3],
        size=m,
        p=[0.2, 0.15, 0.1, 0.1, 0.05, 0.1, 0.1, 0.2],
    )
    vals = 1.0 + np.cumsum(gaps)
    if rng.random() < 0.5:
        vals = vals * float(rng.choice([1.0, 7.3, -1.0]))
        vals.sort()
    cls = rng.integers(0, n_classes, size=m).astype(np.int64)
    return vals, cls, n_classes


@pytest.mark.parametrize("seed", range(8))
def test_removals_near_the_cut_tolerance_equal_the_rescan(seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    lnf = lnf_table(4096)
    for _ in range(200):
        vals, cls, n_classes = _chained_node(rng)
        min_obj = int(rng.integers(1, 4))
        got = numeric_removals(vals, cls, n_classes, min_obj, lnf)
        for t in range(len(vals)):
            ok, gain, ratio, n_left, mid = numeric_split(vals, cls, t, n_classes, min_obj, lnf)
            assert bool(got[0][t]) == ok, (seed, t)
            if ok:
                assert (got[1][t], got[2][t], got[3][t], got[4][t]) == (gain, ratio, n_left, mid)
