"""c45's "split without one row" kernel against the literal rescan of the reduced rows.

``numeric_split_removals`` answers, for every removed row at once, what
``numeric_split`` gives on the node's sorted rows without that row; the leave-one-out
reads only it. Here every removal is checked against ``numeric_split(..., skip)``
bit for bit, on seeded random nodes with repeated values, groups of one row (which
vanish with their row, taking a cut with them, the last group included), two and
three classes and every ``minNoObj`` the tests use.
"""

from __future__ import annotations

import numpy as np
import pytest

from ermtrace.learners.c45.split import lnf_table, numeric_split, numeric_split_removals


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
        got = numeric_split_removals(gvals, counts, rem_group, rem_class, min_obj, lnf)
        for t, (g, c) in enumerate(kinds):
            skip = int(np.flatnonzero((vals == gvals[g]) & (cls == c))[0])
            ok, gain, ratio, n_left, mid = numeric_split(vals, cls, skip, n_classes, min_obj, lnf)
            assert bool(got[0][t]) == ok, (seed, g, c)
            if ok:
                assert (got[1][t], got[2][t], got[3][t], got[4][t]) == (gain, ratio, n_left, mid)
