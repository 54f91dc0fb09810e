"""Engine benchmark on a 4B8R-sized problem (12 objects x 100 examples, 8 of them
random-labelled; robot-domain attributes dist, ang, action).

1. One full ERM run: generic path (every pair recomputes its objects' LOO and models)
   versus per-object caching (an object's LOO vector, full model and cross errors
   are reused across pairs) -> ratio. Both give the same merge record.
2. The LEARNING-LOOP replay (NoMerging, MergeAll, Oracle, ERM) with 1 versus 2
   joblib workers -> ratio (identical results asserted).

Default learner: scikit-learn's GaussianNB through the adapter (generic refit GLOO).
When the paper's nbc learner imports, ERM with it (exact fast LOO) is timed too.
``--quick``: 30 examples per object (so 3 slices).
"""

from __future__ import annotations

import time


def _time(fn):
    start = time.perf_counter()
    out = fn()
    return time.perf_counter() - start, out


def main(quick: bool = False) -> None:
    import os

    from ermtrace import erm
    from ermtrace.learners import make
    from ermtrace.learningsets import LearningSets
    from ermtrace.loop import replay
    from ermtrace.synthetic import robot_like_table, robot_like_test_set

    n_ex = 30 if quick else 100
    u = 10
    sets = LearningSets.from_table(robot_like_table(4, 8, n_ex, seed=0))
    test = robot_like_test_set(600)
    learner = make("sklearn:sklearn.naive_bayes.GaussianNB")
    print(f"problem: 12 objects x {n_ex} examples (4 rule, 8 random), learner GaussianNB (generic GLOO)")

    t_gen, gen = _time(lambda: erm.merge(sets, learner, cache=False, fit_models=False))
    t_cache, cached = _time(lambda: erm.merge(sets, learner, cache=True, fit_models=False))
    assert gen.record.to_dict() == cached.record.to_dict(), "cached and generic records differ"
    print(f"ERM run, generic (no caching): {t_gen:8.2f} s")
    print(f"ERM run, per-object caching:   {t_cache:8.2f} s   ratio generic/cached = {t_gen / t_cache:.2f}x")
    print(f"   ({len(cached.record.evaluations)} pairs evaluated, {len(cached.record.merges)} merges)")

    actions = list(range(u, n_ex + 1, u))
    strategies = ["NoMerging", "MergeAll", "Oracle", "ERM"]
    t1, r1 = _time(lambda: replay(sets, learner, strategies, u=u, test=test, n_jobs=1, actions=actions))
    t2, r2 = _time(lambda: replay(sets, learner, strategies, u=u, test=test, n_jobs=2, actions=actions))
    assert r1.to_dict() == r2.to_dict(), "replay results differ between 1 and 2 workers"
    print(f"loop replay, {len(actions)} slices x {len(strategies)} strategies (u={u}), cores here: {os.cpu_count()}")
    print(f"   1 worker:  {t1:8.2f} s")
    print(f"   2 workers: {t2:8.2f} s   speed-up = {t1 / t2:.2f}x (identical results)")

    try:
        nbc = make("nbc")
    except Exception as exc:  # the paper's learner may not be there yet
        print(f"nbc: not available ({exc})")
        return
    tn_gen, a = _time(lambda: erm.merge(sets, nbc, cache=False, fit_models=False))
    tn, b = _time(lambda: erm.merge(sets, nbc, cache=True, fit_models=False))
    assert a.record.groups == b.record.groups
    print(f"ERM run with nbc (fast exact LOO): generic {tn_gen:.2f} s, cached {tn:.2f} s, ratio {tn_gen / tn:.2f}x")


if __name__ == "__main__":
    import sys

    main(quick="--quick" in sys.argv)
