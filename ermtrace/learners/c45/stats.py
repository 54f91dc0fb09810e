"""Weka's numeric helpers that J48's decisions depend on, in J48's arithmetic.

``Utils.eq/gr/sm/...`` compare with an absolute tolerance of 1e-6; pruning uses
``Stats.addErrs``, C4.5's upper confidence limit on the error count of a leaf
(normal approximation with a continuity correction, exact cases at both ends).
The order of floating-point operations follows Weka so that near-ties resolve the
same way.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from scipy.special import ndtri

TOL = 1e-6  # weka.core.Utils.SMALL


def eq(a: float, b: float) -> bool:
    """``Utils.eq``: equal within 1e-6."""
    return a - b < TOL and b - a < TOL


def sm(a: float, b: float) -> bool:
    """``Utils.sm``: smaller by more than 1e-6."""
    return b - a > TOL


def sm_or_eq(a: float, b: float) -> bool:
    """``Utils.smOrEq``."""
    return a - b < TOL


def java_float(x: float) -> float:
    """J48 keeps the confidence factor as a Java ``float``; round it the same way."""
    return float(np.float32(x))


@lru_cache(maxsize=16)
def _z(cf: float) -> float:
    # 1 - CF is evaluated in float (CF is a Java float), then widened to double.
    return float(ndtri(float(np.float32(1.0) - np.float32(cf))))


@lru_cache(maxsize=65536)
def add_errs(n: float, e: float, cf: float) -> float:
    """``Stats.addErrs(N, e, CF)``: extra errors on top of ``e`` observed in ``n`` cases."""
    if cf > 0.5:
        return 0.0
    if e < 1:
        base = n * (1 - math.pow(cf, 1 / n))
        if e == 0:
            return base
        return base + e * (add_errs(n, 1.0, cf) - base)
    if e + 0.5 >= n:
        return max(n - e, 0.0)
    z = _z(cf)
    f = (e + 0.5) / n
    r = (f + (z * z) / (2 * n) + z * math.sqrt((f / n) - (f * f / n) + (z * z / (4 * n * n)))) / (
        1 + (z * z) / n
    )
    return (r * n) - e


def max_class(counts: list[float] | np.ndarray) -> int:
    """``Distribution.maxClass``: the first class with the largest count (ties: declared order)."""
    best = 0.0
    index = 0
    for k, c in enumerate(counts):
        if c - best > TOL:
            best = float(c)
            index = k
    return index


def num_incorrect(counts: list[float] | np.ndarray) -> float:
    """Training errors of a leaf predicting its majority class."""
    total = float(sum(counts))
    return total - float(counts[max_class(counts)])
