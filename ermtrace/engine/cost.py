"""How long a pair search would take: the estimate the ``--max-objects`` refusal gives.

A pair search (ERM's, Split's) over the k objects with at least n examples evaluates
k(k-1)/2 pairs, then k - 1 - r more after its r-th merge (the new object with every
other one): at most ``(k - 1)^2`` pairs per slice, when it merges down to one group,
and near that when objects of a few behaviours merge into a few groups (88,660 of
89,401 at k = 300 on the bench's log). The model takes ``(k - 1)^2``. Each evaluation is a
leave-one-out over the pair's merged examples plus a fixed cost (the t-tests, the
record, one Python round trip), so a slice costs about

    pairs x (per_pair + per_example x examples per merged set)

with ``examples per merged set`` twice the mean size of the searched objects. Objects
below n cost nothing: they enter no pair (ERM lists them once per slice).
The constants are per learner, measured on this project's machine by
``python -m bench cost`` (``bench/bench_cost.py``; method and figures in
docs/engine.md, "Cost of the pair search"); a learner without its own constants
(svm, ``sklearn:...``) is costed as nbc, which the refusal says.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

__all__ = ["PAIR_COSTS", "PairCost", "SearchEstimate", "duration", "estimate"]


@dataclass(frozen=True)
class PairCost:
    """CPU seconds of one pair evaluation: ``per_pair + per_example x m`` for a merged
    set of m examples."""

    per_pair: float
    per_example: float


PAIR_COSTS: dict[str, PairCost] = {
    "nbc": PairCost(per_pair=2.72e-8, per_example=2.85e-6),
    "c45": PairCost(per_pair=8.1e-5, per_example=2.32e-5),
}
"""Measured on the shared 2-core machine (docs/engine.md: nbc by ``python -m bench cost
--whole``, fitted to whole ``--jobs 2`` analyses of 100, 200 and 300 objects, so the
workers' round trips and the other strategies are in ``per_example``; c45 from the k =
300 slices timed there). Other learners are costed as nbc, and the refusal names whose
speed it used."""

FALLBACK = "nbc"


@dataclass(frozen=True)
class SearchEstimate:
    """A pair search's estimated size and CPU time over all its slices."""

    pairs: int  # pairs evaluated, all slices and strategies
    seconds: float  # CPU seconds
    learner: str  # whose constants were used


def estimate(
    sizes_by_slice: Iterable[Sequence[int]], learner: str, n: int, searches: int = 1
) -> SearchEstimate:
    """The cost of ``searches`` pair searches (ERM, Split) at each slice, given the
    example counts of every object at that slice."""
    key = learner if learner in PAIR_COSTS else FALLBACK
    cost = PAIR_COSTS[key]
    pairs = 0
    seconds = 0.0
    for sizes in sizes_by_slice:
        searched = [s for s in sizes if s >= max(n, 1)]
        k = len(searched)
        slice_pairs = (k - 1) ** 2 if k else 0
        merged = 2.0 * sum(searched) / k if k else 0.0
        pairs += searches * slice_pairs
        seconds += searches * slice_pairs * (cost.per_pair + cost.per_example * merged)
    return SearchEstimate(pairs, seconds, key)


def duration(seconds: float) -> str:
    """``40 s``, ``12 min``, ``3.5 h``, ``2.1 days``: a duration to read at a glance."""
    if seconds < 90:
        return f"{max(seconds, 1):.0f} s"
    if seconds < 90 * 60:
        return f"{seconds / 60:.0f} min"
    if seconds < 48 * 3600:
        return f"{seconds / 3600:.1f} h"
    return f"{seconds / 86400:.1f} days"
