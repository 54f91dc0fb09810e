"""ERM's pair search at scale: 300 objects x 100 actions (``bench/_scale.py``; ``--quick``:
100 objects), exact GLOO, nbc.

Times ERM on the first slice (u = 5 actions: 5 examples per object, every object in
the pair search) with the engine's per-object caching against the literal pair loop
(``cache=False``: every pair recomputes both objects' LOO and models) -> ratio, same
record asserted; then the cached search at 10 actions, to show how the cost grows with
the examples per object. Prints pairs evaluated and merges. A whole 20-slice analysis at
this size is far longer (docs/engine.md, "Cost of the pair search"); ``ermtrace analyze``
refuses it unless ``--max-objects`` allows it.

Run: ``.venv/bin/python -m bench scale [--quick]``.
"""

from __future__ import annotations

import time


def main(quick: bool = False) -> None:
    from bench._scale import observations
    from ermtrace.engine import erm
    from ermtrace.learners import make
    from ermtrace.learningsets import LearningSets

    k = 100 if quick else 300
    sets = LearningSets.from_observations(observations(k, 100).drop(columns="behaviour"))
    nbc = make("nbc")
    sets.encode()
    erm.merge(sets.upto(5).subset(list(sets.ids)[:4]), nbc)  # first use (numba's cache)
    print(f"problem: {k} objects x 100 actions (bench/_scale.py, seed 0), nbc, exact GLOO")
    cut = sets.upto(5)
    start = time.perf_counter()
    literal = erm.merge(cut, nbc, cache=False, fit_models=False)
    t_lit = time.perf_counter() - start
    start = time.perf_counter()
    cached = erm.merge(cut, nbc, fit_models=False)
    t_cached = time.perf_counter() - start
    assert literal.record.to_dict() == cached.record.to_dict(), "the two searches differ"
    rec = cached.record
    print(
        f"slice at 5 actions: literal pair loop {t_lit:7.2f} s, cached search {t_cached:7.2f} s, "
        f"ratio {t_lit / t_cached:4.1f}x ({len(rec.evaluations):,} pairs evaluated, "
        f"{len(rec.merges)} merges, identical records)",
        flush=True,
    )
    start = time.perf_counter()
    rec10 = erm.merge(sets.upto(10), nbc, fit_models=False).record
    t10 = time.perf_counter() - start
    print(
        f"slice at 10 actions: cached search {t10:7.2f} s ({len(rec10.evaluations):,} pairs, "
        f"{len(rec10.merges)} merges), {t10 / t_cached:4.1f}x the 5-action slice",
        flush=True,
    )


if __name__ == "__main__":
    import sys

    main(quick="--quick" in sys.argv)
