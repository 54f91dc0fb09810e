"""Hypothesis strategies for wide learning sets: many numeric and nominal attributes.

Each attribute is drawn as one of four kinds: numeric with a few distinct values (ties,
the counted reading), numeric with values 1e-5 apart or closer (J48's cut tolerance
chains them), numeric with many distinct values (the sorted reading), nominal with 2-4
declared values (one of them possibly unused). Rows repeat part of the time (exact
duplicates), and classes come from 2-3 codes, one possibly absent.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from hypothesis import strategies as st

from ermtrace.learners.encoded import EncodedData

KINDS = ("few", "close", "many", "nominal")


def _column(rng: np.random.Generator, kind: str, n: int) -> np.ndarray | pd.Categorical:
    if kind == "few":
        return rng.integers(0, int(rng.integers(1, 6)), n).astype(np.float64)
    if kind == "close":
        return 1.0 + rng.integers(0, 8, n) * float(rng.choice([4e-6, 1e-5, 2e-5]))
    if kind == "many":
        return np.round(rng.normal(0.0, 1.0, n), int(rng.choice([1, 3])))
    k = int(rng.integers(2, 5))
    return pd.Categorical.from_codes(rng.integers(0, k - 1 if k > 2 else k, n), list("pqrs"[:k]))


@st.composite
def wide_sets(
    draw: st.DrawFn, max_rows: int = 80, max_attrs: int = 12
) -> tuple[EncodedData, np.ndarray, int]:
    """``(D, codes, K)``: a wide set's arrays and class codes over K problem classes."""
    seed = draw(st.integers(0, 2**32 - 1))
    n_base = draw(st.integers(4, max_rows))
    kinds = draw(st.lists(st.sampled_from(KINDS), min_size=1, max_size=max_attrs))
    rng = np.random.default_rng(seed)
    X = pd.DataFrame({f"a{j}": _column(rng, kind, n_base) for j, kind in enumerate(kinds)})
    K = draw(st.sampled_from([2, 3]))
    signal = rng.normal(size=n_base)
    for j, kind in enumerate(kinds[:3]):
        col = X[f"a{j}"]
        signal += (col.cat.codes if kind == "nominal" else col).to_numpy(np.float64)
    codes = np.digitize(signal, np.quantile(signal, np.linspace(0, 1, K + 1)[1:-1]))
    flip = rng.random(n_base) < 0.15
    codes[flip] = rng.integers(0, K, int(flip.sum()))
    if K == 3 and draw(st.booleans()):
        codes = np.where(codes == 1, 2, codes)  # class 1 absent
    extra = draw(st.integers(0, n_base // 3))
    rows = np.concatenate([np.arange(n_base), rng.integers(0, n_base, extra)])
    return EncodedData.from_frame(X.iloc[rows].reset_index(drop=True)), codes[rows], K
