"""Compile every nbc kernel once, so numba's on-disk cache holds them.

The LOESS kernels (``loess.py``) and nbc's fit, prediction and leave-one-out
kernels (``core.py``) are ``@njit(cache=True)``; ``warm_up`` runs each on tiny inputs
of the dtypes real fits use (float64 values, int64 codes), so the compilation
happens at installation (``python -m ermtrace.warmup``) instead of inside the first
analysis.
"""

from __future__ import annotations

import numpy as np

from ermtrace.learners._tabular import Column, Schema
from ermtrace.learners.encoded import EncodedData
from ermtrace.learners.nbc.core import DISTINCT_FROM, LoessNaiveBayesCore
from ermtrace.learners.nbc.loess import (
    DEFAULT_N_POINTS,
    curve_at,
    curve_into,
    fit_loess,
    loo_curve_values,
    loo_values_into,
)

_SCHEMA = Schema(
    (
        Column("x0", "continuous"),
        Column("x1", "continuous"),
        Column("a", "nominal", ("p", "q", "r")),
    ),
    True,
)


def _warm_loess() -> None:
    x = np.array([0.0, 0.5, 0.5, 1.0, 2.0])
    y = np.array([0, 1, 1, 0, 1], dtype=np.int64)
    fit_loess(x, y, 2, 0.5)(x)
    loo_curve_values(x, y, 2, 0.5)
    points = np.empty(5)
    values = np.empty((5, 2))
    m = curve_into(x, y, 2, 3, DEFAULT_N_POINTS, points, values)
    curve_at(points, values, m, 0.7, np.empty(2))
    loo_values_into(x, y, 2, 3, DEFAULT_N_POINTS, np.empty((5, 2)))


def _warm_core() -> None:
    cont = np.array([[0.0, 1.0], [0.5, 0.0], [1.0, 2.0], [1.0, 0.5]])
    nom = np.array([[0], [1], [2], [0]], dtype=np.int64)
    codes = np.array([0, 1, 1, 0], dtype=np.int64)
    X_nom = EncodedData(_SCHEMA, cont, nom)
    model = LoessNaiveBayesCore(window_proportion=0.5).fit_encoded(X_nom, codes, 2)
    model.predict_proba_encoded(X_nom)
    many = np.zeros(DISTINCT_FROM, dtype=np.int64)  # a shared test set's size
    model.predict_proba_encoded(X_nom.take(many))
    LoessNaiveBayesCore(window_proportion=0.5).loo_proba_encoded(X_nom, codes, 2)
    only_cont = EncodedData(Schema(_SCHEMA.columns[:2], False), cont, np.zeros((4, 0), np.int64))
    LoessNaiveBayesCore().fit_encoded(only_cont, codes, 2).predict_proba_encoded(only_cont)
    LoessNaiveBayesCore().loo_proba_encoded(only_cont, codes, 2)


def warm_up() -> None:
    """Compile (or load from numba's on-disk cache) every LOESS and nbc kernel."""
    _warm_loess()
    _warm_core()
