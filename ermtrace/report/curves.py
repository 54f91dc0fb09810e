"""Learning curves: classification accuracy against actions, per strategy.

Two tables:

- *runs*: one row per (repetition, strategy, actions) with the box-average CA of
  that slice (what one replay of the LEARNING-LOOP produced);
- *curves*: one row per (strategy, actions) with the mean over repetitions and a
  95% confidence interval from Student's t distribution (n - 1 degrees of
  freedom), as the paper draws its learning curves. With a single repetition the
  interval is undefined and left empty (NaN) rather than invented.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping

import numpy as np
import pandas as pd
from scipy.special import stdtrit

RUN_COLUMNS = ["repetition", "strategy", "actions", "ca"]
CURVE_COLUMNS = ["strategy", "actions", "repetitions", "ca_mean", "ca_sd", "ci_low", "ci_high"]

#: Strategy order used in tables and plots (others follow alphabetically).
STRATEGY_ORDER = ["NoMerging", "MergeAll", "Oracle", "ERM", "Split"]


def strategy_sort_key(name: str) -> tuple[int, str]:
    """Sort the paper's strategies first, in the paper's order, then any other."""
    try:
        return (STRATEGY_ORDER.index(name), name)
    except ValueError:
        return (len(STRATEGY_ORDER), name)


def runs_table(rows: Iterable[Mapping[str, object]]) -> pd.DataFrame:
    """Build the runs table from mappings with the keys of ``RUN_COLUMNS``.

    Slices without a score (``ca`` None, e.g. the last slice under prequential
    scoring, which has no later steps to predict) are dropped.
    """
    frame = pd.DataFrame(list(rows), columns=RUN_COLUMNS)
    frame = frame[frame["ca"].notna()].copy()
    frame["repetition"] = frame["repetition"].astype("int64")
    frame["strategy"] = frame["strategy"].astype(object)
    frame["actions"] = frame["actions"].astype("int64")
    frame["ca"] = frame["ca"].astype("float64")
    return frame.sort_values(
        ["strategy", "actions", "repetition"],
        key=lambda col: col.map(strategy_sort_key) if col.name == "strategy" else col,
        kind="stable",
    ).reset_index(drop=True)


def t_interval(values: np.ndarray, level: float = 0.95) -> tuple[float, float, float, float]:
    """Mean, sample sd and the two-sided t confidence interval of ``values``.

    Returns NaN for sd and the bounds when fewer than two values exist.
    """
    values = np.asarray(values, dtype=float)
    n = values.size
    if n == 0:
        return (math.nan, math.nan, math.nan, math.nan)
    mean = float(values.mean())
    if n < 2:
        return (mean, math.nan, math.nan, math.nan)
    sd = float(values.std(ddof=1))
    half = t_quantile(0.5 + level / 2.0, n - 1) * sd / math.sqrt(n)
    return (mean, sd, mean - half, mean + half)


def t_quantile(q: float, df: int) -> float:
    """Student's t quantile: what ``scipy.stats.t.ppf(q, df)`` returns, bit for bit.

    The same kernel (``scipy.special.stdtrit``) with ``ppf``'s rules for q outside
    (0, 1), without importing ``scipy.stats``, whose distribution classes cost most
    of a second at start-up (docs/performance.md).
    """
    if not 0.0 < q < 1.0:
        return -math.inf if q == 0.0 else (math.inf if q == 1.0 else math.nan)
    return float(stdtrit(df, q))


def mean_curves(runs: pd.DataFrame, level: float = 0.95) -> pd.DataFrame:
    """Mean learning curve per strategy with t-based confidence intervals."""
    out: list[dict[str, object]] = []
    for (strategy, actions), part in runs.groupby(["strategy", "actions"], sort=False):
        mean, sd, low, high = t_interval(part["ca"].to_numpy(), level)
        out.append(
            {
                "strategy": strategy,
                "actions": int(actions),
                "repetitions": len(part),
                "ca_mean": mean,
                "ca_sd": sd,
                "ci_low": low,
                "ci_high": high,
            }
        )
    frame = pd.DataFrame(out, columns=CURVE_COLUMNS)
    if frame.empty:
        return frame
    frame["strategy"] = frame["strategy"].astype(object)
    frame = frame.sort_values(
        ["strategy", "actions"],
        key=lambda col: col.map(strategy_sort_key) if col.name == "strategy" else col,
        kind="stable",
    )
    return frame.reset_index(drop=True)


def curves_records(curves: pd.DataFrame) -> list[dict[str, object]]:
    """The curves table as JSON-ready records (NaN becomes None)."""
    records: list[dict[str, object]] = []
    for row in curves.itertuples(index=False):
        records.append(
            {
                "strategy": str(row.strategy),
                "actions": int(row.actions),
                "repetitions": int(row.repetitions),
                "ca_mean": _num(row.ca_mean),
                "ca_sd": _num(row.ca_sd),
                "ci_low": _num(row.ci_low),
                "ci_high": _num(row.ci_high),
            }
        )
    return records


def curves_from_records(records: Iterable[Mapping[str, object]]) -> pd.DataFrame:
    """Inverse of :func:`curves_records` (None becomes NaN)."""
    frame = pd.DataFrame(list(records), columns=CURVE_COLUMNS)
    for col in ("ca_mean", "ca_sd", "ci_low", "ci_high"):
        frame[col] = pd.to_numeric(frame[col], errors="coerce").astype("float64")
    frame["strategy"] = frame["strategy"].astype(object)
    return frame


def _num(value: object) -> float | None:
    value = float(value)  # type: ignore[arg-type]
    return None if math.isnan(value) else value
