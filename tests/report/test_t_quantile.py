"""The curves' t intervals without scipy.stats: bit for bit what scipy.stats gave.

``report.curves`` calls the Student t quantile kernel (``scipy.special.stdtrit``)
instead of ``scipy.stats.t.ppf``; these tests import scipy.stats to compare, on
a grid of quantiles and degrees of freedom, on random samples, and on the committed
reproduction sweeps (100 repetitions per point).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from ermtrace.report.curves import mean_curves, runs_table, t_interval, t_quantile

DATA = Path(__file__).resolve().parents[2] / "docs" / "reproduction" / "data"


def _bits(value: float) -> int:
    return int(np.float64(value).view(np.int64))


def _same(a: float, b: float) -> bool:
    return (math.isnan(a) and math.isnan(b)) or _bits(a) == _bits(b)


def _reference_interval(values: np.ndarray, level: float = 0.95) -> tuple[float, ...]:
    """t_interval as it was, with scipy.stats.t.ppf."""
    n = values.size
    mean = float(values.mean())
    if n < 2:
        return (mean, math.nan, math.nan, math.nan)
    sd = float(values.std(ddof=1))
    half = float(stats.t.ppf(0.5 + level / 2.0, df=n - 1)) * sd / math.sqrt(n)
    return (mean, sd, mean - half, mean + half)


@pytest.mark.parametrize("df", [1, 2, 3, 4, 5, 7, 9, 10, 19, 29, 30, 49, 99, 100, 999, 10**6])
def test_quantile_is_scipy_stats_ppf(df: int) -> None:
    qs = [0.0, 1.0, -0.1, 1.5, math.nan, 0.5, 0.975, 0.95, 0.995, 0.9, 0.6, 0.025, 1e-9]
    qs += list(np.random.default_rng(df).uniform(0.0, 1.0, 50))
    for q in qs:
        assert _same(t_quantile(float(q), df), float(stats.t.ppf(q, df=df))), (q, df)


def test_intervals_are_the_previous_ones_on_random_samples() -> None:
    rng = np.random.default_rng(0)
    for _ in range(2000):
        n = int(rng.integers(1, 120))
        values = rng.uniform(0.0, 1.0, n).round(int(rng.integers(2, 17)))
        level = float(rng.choice([0.95, 0.9, 0.99, 0.5]))
        got = t_interval(values, level)
        want = _reference_interval(values, level)
        assert all(_same(a, b) for a, b in zip(got, want, strict=True)), (values, level)


@pytest.mark.parametrize("sweep", sorted(p.parent.name for p in DATA.glob("*/runs.csv.gz")))
def test_reproduction_curves_are_unchanged(sweep: str) -> None:
    """The committed sweeps' curves (written with scipy.stats) come out bit for bit."""
    runs = runs_table(pd.read_csv(DATA / sweep / "runs.csv.gz").to_dict("records"))
    curves = mean_curves(runs)
    committed = pd.read_csv(DATA / sweep / "curves.csv")
    assert len(curves) == len(committed)
    for col in ("ca_mean", "ca_sd", "ci_low", "ci_high"):
        assert all(
            _same(a, b)
            for a, b in zip(curves[col].to_numpy(), committed[col].to_numpy(), strict=True)
        ), col
    for _, part in runs.groupby(["strategy", "actions"], sort=False):
        values = part["ca"].to_numpy()
        got, want = t_interval(values), _reference_interval(values)
        assert all(_same(a, b) for a, b in zip(got, want, strict=True))
