"""Leave-one-out and fit speed of c45 (C4.5 as J48) on robot-domain learning sets.

For 50, 200 and 1200 examples (the sizes of 4B8R's merged sets) and three kinds of
set (a static object's rule with 5 % label noise; a merged set, half static and half
a moving object whose class is a coin flip; all moving), this prints the fast
``loo_proba`` time against n literal refits (clone, fit without row i, predict row i)
and their ratio, plus the largest difference between the two on the rows refitted
(it must be 0). At 1200 examples n refits take long, so a seeded sample of rows is
refitted and the mean time per refit multiplied by n ("extrapolated from k"). The
literal refit includes what the generic leave-one-out pays besides fitting (slicing the
DataFrame, cloning, predicting one row); "vs n x bare fit" compares with n times the
best time of ``fit`` alone on the full set, a lower bound on any refitting approach.

Fit time is printed next to scikit-learn's DecisionTreeClassifier on the same data
(action one-hot encoded), best of several runs.

Run: ``.venv/bin/python -m bench c45 [--quick]`` (``--quick``: fewer sampled refits).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from sklearn.tree import DecisionTreeClassifier

from bench._robot_data import learning_set, one_hot, refit_loo, repeated_poses, static_rule, timed
from ermtrace.learners.c45 import C45Classifier

SIZES = (50, 200, 1200)
KINDS = ("static", "merged", "moving")


def robot_set(n: int, kind: str, seed: int = 0) -> tuple[pd.DataFrame, np.ndarray]:
    """Robot-domain examples: dist (m, 3 decimals), ang (deg, 2 decimals), action.

    ``static``: '+' iff |ang| beyond 90 degrees shifted by the turn, 5 % flipped;
    ``moving``: a fair coin; ``merged``: the first half static, the rest moving.
    About a fifth of the rows repeat an earlier pose (a robot sees the same view).
    """
    rng = np.random.default_rng(seed)
    dist, ang, act = repeated_poses(rng, n, -179.99, 2)
    plus = static_rule(rng, ang, act, 17.8, -19.5)
    coin = rng.random(n) < 0.5
    if kind == "moving":
        plus = coin
    elif kind == "merged":
        plus = np.where(np.arange(n) < n // 2, plus, coin)
    return learning_set(dist, ang, act, plus)


def main(quick: bool) -> None:
    C45Classifier().loo_proba(*robot_set(30, "merged"))  # load the numba kernels first
    print(" leave-one-out, fast loo_proba vs n literal refits (same run):")
    for kind in KINDS:
        for n in SIZES:
            X, y = robot_set(n, kind)
            est = C45Classifier()
            fast_t, fast = timed(lambda est=est, X=X, y=y: est.loo_proba(X, y), repeat=3)
            rows = np.arange(n)
            sample = n if n <= 200 else (30 if quick else 120)
            if sample < n:
                rows = np.sort(np.random.default_rng(1).choice(n, sample, replace=False))
            refit_t, ref = timed(lambda est=est, X=X, y=y, rows=rows: refit_loo(est, X, y, rows))
            total = refit_t * n / len(rows)
            note = "" if len(rows) == n else f" (extrapolated from {len(rows)} refits)"
            diff = float(np.abs(np.asarray(fast)[rows] - ref).max())
            fit_t, model = timed(lambda X=X, y=y: C45Classifier().fit(X, y), repeat=5)
            print(
                f"   {kind:<7} n={n:<5} leaves {model.n_leaves_:<3} fast {fast_t * 1e3:8.1f} ms"
                f"   refit {total * 1e3:9.1f} ms{note}   ratio {total / fast_t:6.1f}x"
                f"   (vs n x bare fit {fit_t * n / fast_t:5.1f}x)   max |diff| {diff:.1e}"
            )
    print(" fit time, c45 vs scikit-learn DecisionTreeClassifier on the same data:")
    for kind in ("static", "merged"):
        for n in SIZES:
            X, y = robot_set(n, kind)
            Z = one_hot(X)
            c45_t, _ = timed(lambda X=X, y=y: C45Classifier().fit(X, y), repeat=7)
            dt_t, _ = timed(
                lambda Z=Z, y=y: DecisionTreeClassifier(random_state=0).fit(Z, y), repeat=7
            )
            print(
                f"   {kind:<7} n={n:<5} c45 {c45_t * 1e3:7.2f} ms   DecisionTree {dt_t * 1e3:7.2f} ms"
                f"   c45/DecisionTree {c45_t / dt_t:5.1f}x"
            )
