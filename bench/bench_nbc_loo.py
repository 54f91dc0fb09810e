"""nbc's batched leave-one-out kernel (``loo_own_many``) on the sets a real pair search gives it.

One ERM run (``erm.merge`` as an analysis runs it) on ``bench/_scale.py``'s log of 120
objects x 100 actions (seed 0; ``--quick``: 60 x 40), on the slice at the last action,
records every call of ``ermtrace/learners/nbc/many.py``'s ``loo_own_many`` (the merged
sets of each round of pairs, as the workers compute them); then each recorded call is
run again, the whole batch timed in CPU seconds, the least of several rounds (a loaded
machine inflates single measurements), and its outputs asserted identical bit for bit
to the search's own. It prints the microseconds per merged example (rows of the sets),
the number docs/engine.md's cost section quotes. To compare two commits, run it in
each checkout on the same machine at the same time of load.

Run: ``.venv/bin/python -m bench nbc_loo [--quick]``.
"""

from __future__ import annotations

import sys
import time
from typing import Any

import numpy as np

from bench._scale import observations

ROUNDS = 5


def recorded_calls(objects: int, actions: int) -> list[tuple[tuple[Any, ...], np.ndarray]]:
    """Every ``loo_own_many`` call of one ERM run on the slice at ``actions``, with its output."""
    import ermtrace.learners.nbc.many as many
    from ermtrace.engine import erm
    from ermtrace.learners import make
    from ermtrace.learningsets import LearningSets

    sets = LearningSets.from_observations(observations(objects, actions).drop(columns="behaviour"))
    sets.encode()
    est = make("nbc")
    erm.merge(sets.upto(5).subset(list(sets.ids)[:4]), est)  # compiled kernels
    calls: list[tuple[tuple[Any, ...], np.ndarray]] = []
    kernel = many.loo_own_many

    def record(*args: Any) -> np.ndarray:
        out: np.ndarray = kernel(*args)
        calls.append((args, out))
        return out

    many.loo_own_many = record
    try:
        erm.merge(sets.upto(actions), est, fit_models=False, vectors=False)
    finally:
        many.loo_own_many = kernel
    return calls


def main(quick: bool = False) -> None:
    from ermtrace.learners.nbc.many import loo_own_many

    objects, actions = (60, 40) if quick else (120, 100)
    calls = recorded_calls(objects, actions)
    rows = sum(len(args[6]) for args, _ in calls)
    sets = sum(len(args[7]) - 1 for args, _ in calls)
    best = float("inf")
    for _ in range(ROUNDS):
        start = time.process_time()
        outs = [loo_own_many(*args) for args, _ in calls]
        best = min(best, time.process_time() - start)
        for got, (_, want) in zip(outs, calls, strict=True):
            assert np.array_equal(got.view(np.int64), want.view(np.int64)), "outputs differ"
    print(
        f"   {objects} objects x {actions} actions, the slice at {actions}: {len(calls)} calls, "
        f"{sets:,} merged sets, {rows:,} merged examples; loo_own_many {best:.2f} s CPU "
        f"(least of {ROUNDS}) = {1e6 * best / rows:.3f} us per merged example "
        f"(outputs identical to the search's)",
        flush=True,
    )


if __name__ == "__main__":
    main(quick="--quick" in sys.argv)
