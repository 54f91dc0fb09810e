"""Shared by the learner benches: robot-domain learning sets, timing, literal refits.

Not a bench itself (``python -m bench`` runs only ``bench_*`` modules).
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
import pandas as pd
from sklearn.base import clone

ACTIONS = ["left", "straight", "right"]


def repeated_poses(
    rng: np.random.Generator, n: int, ang_low: float, ang_decimals: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(dist, ang, action)`` of n views: dist (m, 3 decimals), ang (deg) in
    [ang_low, 180) rounded to ``ang_decimals``; about a fifth of the rows repeat an
    earlier view (a robot sees the same pose again, so the sets have ties)."""
    base = max(2, int(n * 0.8))
    dist = np.round(rng.uniform(0.05, 2.8, base), 3)
    ang = np.round(rng.uniform(ang_low, 180.0, base), ang_decimals)
    act = rng.choice(ACTIONS, base)
    pick = np.concatenate([np.arange(base), rng.integers(0, base, n - base)])[:n]
    return dist[pick], ang[pick], act[pick]


def static_rule(
    rng: np.random.Generator, ang: np.ndarray, act: np.ndarray, left: float, right: float
) -> np.ndarray:
    """A static object's labels ('+' as booleans): the object is behind the robot
    (|ang| beyond 90 degrees, shifted by the turn ``left``/``right``), 5 % flipped."""
    turn = np.where(act == "left", left, np.where(act == "right", right, 0.0))
    plus = np.abs(((ang - turn) + 180.0) % 360.0 - 180.0) > 90.0
    plus ^= rng.random(len(ang)) < 0.05
    return plus


def learning_set(
    dist: np.ndarray, ang: np.ndarray, act: np.ndarray, plus: np.ndarray
) -> tuple[pd.DataFrame, np.ndarray]:
    """The learner's input: ``X`` with the nominal action column, labels '+'/'-'."""
    X = pd.DataFrame({"dist": dist, "ang": ang, "action": pd.Categorical(act, categories=ACTIONS)})
    return X, np.where(plus, "+", "-").astype(object)


def one_hot(X: pd.DataFrame) -> np.ndarray:
    """dist, ang and the action one-hot encoded, for scikit-learn's baselines."""
    return np.column_stack(
        [X["dist"], X["ang"]] + [(X["action"] == a).to_numpy(float) for a in ACTIONS]
    )


def timed(fn: Callable[[], object], repeat: int = 1) -> tuple[float, object]:
    """(best wall time of ``repeat`` calls, the last result)."""
    best = float("inf")
    result: object = None
    for _ in range(repeat):
        start = time.perf_counter()
        result = fn()
        best = min(best, time.perf_counter() - start)
    return best, result


def refit_loo(est: object, X: pd.DataFrame, y: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """Literal leave-one-out of ``rows``: clone, fit without row i, predict row i."""
    classes = np.unique(y)
    out = np.zeros((len(rows), len(classes)))
    n = len(y)
    for r, i in enumerate(rows):
        keep = np.delete(np.arange(n), i)
        model = clone(est).fit(X.iloc[keep], y[keep])
        out[r, np.searchsorted(classes, model.classes_)] = model.predict_proba(X.iloc[[i]])[0]
    return out
