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

import time
from collections.abc import Callable

import numpy as np
import pandas as pd
from sklearn.base import clone
from sklearn.tree import DecisionTreeClassifier

from ermtrace.learners.c45 import C45Classifier

ACTIONS = ["left", "straight", "right"]
SIZES = (50, 200, 1200)
KINDS = ("static", "merged", "moving")


def robot_set(n: int, kind: str, seed: int = 0) -> tuple[pd.DataFrame, np.ndarray]:
    """Robot-domain examples: dist (m, 3 decimals), ang (deg, 2 decimals), action.

    ``static``: '+' iff |ang| beyond 90 degrees shifted by the turn, 5 % flipped;
    ``moving``: a fair coin; ``merged``: the first half static, the rest moving.
    About a fifth of the rows repeat an earlier pose (a robot sees the same view).
    """
    rng = np.random.default_rng(seed)
    base = max(2, int(n * 0.8))
    dist = np.round(rng.uniform(0.05, 2.8, base), 3)
    ang = np.round(rng.uniform(-179.99, 180.0, base), 2)
    act = rng.choice(ACTIONS, base)
    pick = np.concatenate([np.arange(base), rng.integers(0, base, n - base)])[:n]
    dist, ang, act = dist[pick], ang[pick], act[pick]
    turn = np.where(act == "left", 17.8, np.where(act == "right", -19.5, 0.0))
    plus = np.abs(((ang - turn) + 180.0) % 360.0 - 180.0) > 90.0
    plus ^= rng.random(n) < 0.05
    coin = rng.random(n) < 0.5
    if kind == "moving":
        plus = coin
    elif kind == "merged":
        plus = np.where(np.arange(n) < n // 2, plus, coin)
    X = pd.DataFrame({"dist": dist, "ang": ang, "action": pd.Categorical(act, categories=ACTIONS)})
    return X, np.where(plus, "+", "-").astype(object)


def _timed(fn: Callable[[], object], repeat: int = 1) -> tuple[float, object]:
    best = float("inf")
    result: object = None
    for _ in range(repeat):
        start = time.perf_counter()
        result = fn()
        best = min(best, time.perf_counter() - start)
    return best, result


def _refit_loo(est: C45Classifier, X: pd.DataFrame, y: np.ndarray, rows: np.ndarray) -> np.ndarray:
    classes = np.unique(y)
    out = np.zeros((len(rows), len(classes)))
    n = len(y)
    for r, i in enumerate(rows):
        keep = np.delete(np.arange(n), i)
        model = clone(est).fit(X.iloc[keep], y[keep])
        out[r, np.searchsorted(classes, model.classes_)] = model.predict_proba(X.iloc[[i]])[0]
    return out


def _one_hot(X: pd.DataFrame) -> np.ndarray:
    return np.column_stack(
        [X["dist"], X["ang"]] + [(X["action"] == a).to_numpy(float) for a in ACTIONS]
    )


def main(quick: bool) -> None:
    C45Classifier().loo_proba(*robot_set(30, "merged"))  # load the numba kernels first
    print(" leave-one-out, fast loo_proba vs n literal refits (same run):")
    for kind in KINDS:
        for n in SIZES:
            X, y = robot_set(n, kind)
            est = C45Classifier()
            fast_t, fast = _timed(lambda est=est, X=X, y=y: est.loo_proba(X, y), repeat=3)
            rows = np.arange(n)
            sample = n if n <= 200 else (30 if quick else 120)
            if sample < n:
                rows = np.sort(np.random.default_rng(1).choice(n, sample, replace=False))
            refit_t, ref = _timed(lambda est=est, X=X, y=y, rows=rows: _refit_loo(est, X, y, rows))
            total = refit_t * n / len(rows)
            note = "" if len(rows) == n else f" (extrapolated from {len(rows)} refits)"
            diff = float(np.abs(np.asarray(fast)[rows] - ref).max())
            fit_t, model = _timed(lambda X=X, y=y: C45Classifier().fit(X, y), repeat=5)
            print(
                f"   {kind:<7} n={n:<5} leaves {model.n_leaves_:<3} fast {fast_t * 1e3:8.1f} ms"
                f"   refit {total * 1e3:9.1f} ms{note}   ratio {total / fast_t:6.1f}x"
                f"   (vs n x bare fit {fit_t * n / fast_t:5.1f}x)   max |diff| {diff:.1e}"
            )
    print(" fit time, c45 vs scikit-learn DecisionTreeClassifier on the same data:")
    for kind in ("static", "merged"):
        for n in SIZES:
            X, y = robot_set(n, kind)
            Z = _one_hot(X)
            c45_t, _ = _timed(lambda X=X, y=y: C45Classifier().fit(X, y), repeat=7)
            dt_t, _ = _timed(
                lambda Z=Z, y=y: DecisionTreeClassifier(random_state=0).fit(Z, y), repeat=7
            )
            print(
                f"   {kind:<7} n={n:<5} c45 {c45_t * 1e3:7.2f} ms   DecisionTree {dt_t * 1e3:7.2f} ms"
                f"   c45/DecisionTree {c45_t / dt_t:5.1f}x"
            )
