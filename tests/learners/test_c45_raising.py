"""c45's subtree-raising decision against its literal definition.

``tree.raise_decision`` decides a node's pruning (leaf, raise the largest branch, keep
the test) without feeding the branch's own rows through it again (its leaves hold
their counts) and stops routing the other rows once the misclassified count rules
raising out. Here, at every test of trees grown on seeded random robot-like data
(near-duplicate values, a nominal attribute, label noise), it must give the same
answer as ``decision`` with ``branch_errors`` (J48's getEstimatedErrorsForBranch:
every row routed), with no row left out and with a row of another branch left out,
as the leave-one-out does; and it must leave its scratch counts zeroed.
"""

from __future__ import annotations

import numpy as np
import pytest

from ermtrace.learners.c45.stats import java_float
from ermtrace.learners.c45.tree import (
    G_ATTR,
    G_COUNTS,
    G_E,
    G_KID0,
    G_NK,
    G_PRUNED,
    G_S,
    M_GN,
    M_LEN,
    Problem,
    branch_errors,
    decision,
    grow,
    largest_branch,
    new_grown,
    new_pool,
    prune_grown,
    raise_decision,
)


def _problem(rng: np.random.Generator, cf: float) -> Problem:
    n = int(rng.integers(40, 400))
    a0 = np.round(rng.random(n), int(rng.choice([2, 5])))  # ties, or values 1e-5 apart
    a1 = rng.normal(size=n)
    a2 = rng.integers(0, 3, size=n).astype(np.float64)
    y = ((a0 > 0.5) ^ (a2 == 1)).astype(np.int64)
    flip = rng.random(n) < rng.choice([0.05, 0.2, 0.35])
    y[flip] = 1 - y[flip]
    return Problem(
        mat=np.vstack([a0, a1, a2]),
        nominal=np.array([False, False, True]),
        n_values=np.array([0, 0, 3], np.int64),
        y=y,
        n_classes=2,
        min_obj=int(rng.integers(1, 4)),
        cf=java_float(cf),
    )


@pytest.mark.parametrize("seed", range(6))
def test_raise_decision_equals_routing_every_row(seed: int) -> None:
    rng = np.random.default_rng(seed)
    seen = set()
    for _ in range(25):
        prob = _problem(rng, float(rng.choice([0.1, 0.25, 0.5])))
        data = prob.pack()
        n, k = prob.n_rows, prob.n_classes
        cap = 4 * (1 + n * data.maxk)
        meta = np.zeros(M_LEN, np.int64)
        grown = new_grown(data, data.order.copy(), cap, meta)
        pool = new_pool(data, cap, meta)
        root = grow(data, grown, 0, n)
        assert prune_grown(data, grown, pool, root, True) >= 0
        gi, gf, gkids, order = grown.ints, grown.floats, grown.kids, grown.order
        for node in range(root, int(meta[M_GN])):
            if gi[node, G_ATTR] < 0:
                continue
            kids = gkids[gi[node, G_KID0] : gi[node, G_KID0] + gi[node, G_NK]]
            sons = np.array([gi[c, G_PRUNED] for c in kids], np.int64)
            sizes = np.array([gi[c, G_E] - gi[c, G_S] for c in kids], np.int64)
            rows = order[0, gi[node, G_S] : gi[node, G_E]]
            b = largest_branch(sizes)
            lo = int(sizes[:b].sum())
            hi = lo + int(sizes[b])
            others = np.concatenate([rows[:lo], rows[hi:]])
            skips = [-1, *rng.choice(others, size=min(3, len(others)), replace=False).tolist()]
            for skip in skips:
                counts = gf[node, G_COUNTS : G_COUNTS + k].copy()
                if skip >= 0:
                    counts[prob.y[skip]] -= 1.0
                err = branch_errors(data, pool, sons[b], rows, skip)
                want = decision(data, pool, sons, counts, err)
                got = raise_decision(data, pool, sons, counts, b, rows, skip, lo, hi)
                assert got == want, (seed, node, skip)
                assert not pool.lc.any()
                seen.add(want)
    assert seen == {0, 1, 2}  # leaves, raised branches and kept tests all occur
