"""Wide multi-task tables for the c45 bench: many numeric and nominal attributes.

Not a bench itself. A table has ``groups`` groups (the tasks: users, sensors) of
``rows`` rows and ``attributes`` attributes of four kinds in turn, like the columns of
a per-user item table: continuous measurements (normal, 2 decimals: nearly every value
distinct), years (110 integers), small counts (0-5) and nominal flags or categories
(2 or 4 values). The class (2 or 3) follows a few attributes, with a weight per group
(so some groups behave alike and some do not) and noise; about 5 % of the rows repeat
another row of their group.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

KINDS = {
    "mixed": ("measure", "year", "count", "nominal"),
    "numeric": ("measure", "year", "count"),
    "nominal": ("nominal",),
}


def _column(rng: np.random.Generator, kind: str, n: int, j: int) -> np.ndarray | pd.Categorical:
    if kind == "measure":
        return np.round(rng.normal(0.0, 1.0, n), 2)
    if kind == "year":
        return rng.integers(1900, 2010, n).astype(np.float64)
    if kind == "count":
        return rng.integers(0, 6, n).astype(np.float64)
    k = 4 if j % 3 == 0 else 2
    return pd.Categorical.from_codes(rng.integers(0, k, n), [f"v{v}" for v in range(k)])


def wide_table(
    groups: int, rows: int, attributes: int, classes: int, kinds: str, seed: int = 0
) -> tuple[pd.DataFrame, np.ndarray, np.ndarray]:
    """``(X, y, group)``: the table, class codes 0..classes-1, group numbers."""
    rng = np.random.default_rng(seed)
    n = groups * rows
    cycle = KINDS[kinds]
    X = pd.DataFrame(
        {f"a{j}": _column(rng, cycle[j % len(cycle)], n, j) for j in range(attributes)}
    )
    group = np.repeat(np.arange(groups), rows)
    drivers = rng.choice(attributes, 6, replace=False)
    score = rng.normal(0.0, 0.7, n)
    flavour = rng.integers(0, 3, groups)  # groups of one flavour share their weights
    weights = rng.normal(0.0, 1.0, (3, len(drivers)))
    for d, a in enumerate(drivers):
        col = X[f"a{a}"]
        v = (col.cat.codes if isinstance(col.dtype, pd.CategoricalDtype) else col).to_numpy(
            np.float64
        )
        score += weights[flavour[group], d] * (v - v.mean()) / (v.std() + 1e-12)
    y = np.digitize(score, np.quantile(score, np.linspace(0, 1, classes + 1)[1:-1]))
    repeat = np.flatnonzero(rng.random(n) < 0.05)
    source = group[repeat] * rows + rng.integers(0, rows, len(repeat))
    X.iloc[repeat] = X.iloc[source].to_numpy()
    y[repeat] = y[source]
    return X, y.astype(np.int64), group
