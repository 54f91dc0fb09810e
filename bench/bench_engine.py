"""Engine benchmark on the learning sets of a simgen 4B8R run (12 objects, 100 actions,
seed 5; ``--quick``: 40 actions), exact GLOO.

1. One ERM run with nbc and with c45: the DataFrame path (the learner behind a wrapper
   that hides its encoded methods, so every fit and prediction takes a DataFrame, as
   before the encoded path) versus the encoded path (arrays, no validation per fit)
   -> ratio. Both give the same merge record (asserted).
2. One ERM run with nbc: the generic path (every pair recomputes its objects' LOO and
   models, ``cache=False``) versus per-object caching -> ratio, same record.
3. The LEARNING-LOOP replay (NoMerging, MergeAll, Oracle, ERM every 10 actions, the
   shipped test grid) with nbc on 1 versus 2 joblib workers -> ratio (identical
   results asserted).

Run: ``.venv/bin/python -m bench engine [--quick]``.
"""

from __future__ import annotations

import os
import time
from typing import Any

from sklearn.base import BaseEstimator, ClassifierMixin, clone


class FrameOnly(ClassifierMixin, BaseEstimator):
    """``estimator`` through its DataFrame API only (the pre-encoding engine path)."""

    def __init__(self, estimator: Any = None) -> None:
        self.estimator = estimator

    def fit(self, X, y):
        self.estimator_ = clone(self.estimator).fit(X, y)
        self.classes_ = self.estimator_.classes_
        return self

    def predict_proba(self, X):
        return self.estimator_.predict_proba(X)

    def loo_proba(self, X, y):
        return self.estimator.loo_proba(X, y)


def _time(fn):
    start = time.perf_counter()
    out = fn()
    return time.perf_counter() - start, out


def main(quick: bool = False) -> None:
    from ermtrace.engine import erm
    from ermtrace.engine.loop import replay
    from ermtrace.learners import make
    from ermtrace.learningsets import LearningSets
    from simgen.run import simulate
    from simgen.scenarios import builtin

    actions = 40 if quick else 100
    run = simulate(builtin("4B8R-s3"), actions=actions, seed=5)
    sets = LearningSets.from_observations(run.observations, behaviours=run.metadata["behaviours"])
    test = run.testgrid
    print(
        f"problem: simgen 4B8R-s3, {actions} actions, seed 5: {len(sets)} objects x "
        f"{max(sets.sizes().values())} examples, exact GLOO",
        flush=True,
    )
    for name in ("nbc", "c45"):
        erm.merge(sets.upto(10), make(name))  # first use (numba's cache, imports)
        t_frame, frame = _time(lambda: erm.merge(sets, FrameOnly(make(name)), fit_models=False))  # noqa: B023
        t_enc, enc = _time(lambda: erm.merge(sets, make(name), fit_models=False))  # noqa: B023
        assert frame.record.to_dict() == enc.record.to_dict(), (
            f"{name}: the two paths' records differ"
        )
        print(
            f"ERM run, {name}: DataFrame path {t_frame:7.3f} s, encoded path {t_enc:7.3f} s, "
            f"ratio {t_frame / t_enc:5.1f}x ({len(enc.record.evaluations)} pairs, "
            f"{len(enc.record.merges)} merges, identical records)",
            flush=True,
        )

    nbc = make("nbc")
    t_gen, gen = _time(lambda: erm.merge(sets, nbc, cache=False, fit_models=False))
    t_cache, cached = _time(lambda: erm.merge(sets, nbc, cache=True, fit_models=False))
    assert gen.record.to_dict() == cached.record.to_dict(), "cached and generic records differ"
    print(
        f"ERM run, nbc: generic (no caching) {t_gen:7.3f} s, per-object caching {t_cache:7.3f} s, "
        f"ratio {t_gen / t_cache:5.1f}x",
        flush=True,
    )

    strategies = ["NoMerging", "MergeAll", "Oracle", "ERM"]
    kw = dict(u=10, test=test, keep_models=False)
    replay(sets, nbc, strategies, n_jobs=2, actions=[10, 20], **kw)  # start the workers
    t1, r1 = _time(lambda: replay(sets, nbc, strategies, n_jobs=1, **kw))
    t2, r2 = _time(lambda: replay(sets, nbc, strategies, n_jobs=2, **kw))
    assert r1.to_dict() == r2.to_dict(), "replay results differ between 1 and 2 workers"
    n_slices = len({s.actions for s in r1.slices})
    print(
        f"loop replay, nbc, {n_slices} slices x {len(strategies)} strategies (u = 10), "
        f"cores here: {os.cpu_count()}: 1 worker {t1:6.2f} s, 2 workers {t2:6.2f} s, "
        f"speed-up {t1 / t2:4.2f}x (identical results)",
        flush=True,
    )


if __name__ == "__main__":
    import sys

    main(quick="--quick" in sys.argv)
