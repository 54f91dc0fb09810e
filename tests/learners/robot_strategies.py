"""Hypothesis strategies for robot-domain learning sets (dist, ang, action -> +/-).

Values come from small pools part of the time so that ties and duplicate rows are
common, as in real logs where a static object is seen from the same pose repeatedly.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from hypothesis import strategies as st

ACTIONS = ["left", "straight", "right"]

_dist = st.one_of(
    st.sampled_from([0.0, 0.5, 1.0, 1.25, 2.8]),
    st.integers(0, 2800).map(lambda v: v / 1000),
)
_ang = st.one_of(
    st.sampled_from([180.0, 90.0, 0.0, -90.0, -179.9]),
    st.integers(-1799, 1800).map(lambda v: v / 10),
)


def _row(actions: list[str]) -> st.SearchStrategy[tuple[float, float, str, str]]:
    return st.tuples(_dist, _ang, st.sampled_from(actions), st.sampled_from(["+", "-"]))


@st.composite
def robot_sets(
    draw: st.DrawFn, min_size: int = 2, max_size: int = 40, actions: list[str] | None = None
) -> tuple[pd.DataFrame, np.ndarray]:
    """A learning set: X with dist, ang, Categorical action (categories ``actions``,
    default the paper's three); y of '+'/'-' (object dtype)."""
    actions = ACTIONS if actions is None else actions
    base = draw(st.lists(_row(actions), min_size=1, max_size=max_size))
    n = draw(st.integers(min_size, max(min_size, max_size)))
    picks = draw(st.lists(st.integers(0, len(base) - 1), min_size=n, max_size=n))
    rows = [base[i] for i in picks]
    X = pd.DataFrame(
        {
            "dist": [r[0] for r in rows],
            "ang": [r[1] for r in rows],
            "action": pd.Categorical([r[2] for r in rows], categories=actions),
        }
    )
    y = np.array([r[3] for r in rows], dtype=object)
    return X, y


def literal_loo(estimator: object, X: pd.DataFrame, y: np.ndarray) -> np.ndarray:
    """Leave-one-out by refitting a clone without each row (the reference for loo_proba)."""
    from sklearn.base import clone

    classes = np.unique(y)
    out = np.zeros((len(y), len(classes)))
    for i in range(len(y)):
        keep = np.delete(np.arange(len(y)), i)
        model = clone(estimator).fit(X.iloc[keep], y[keep])
        proba = model.predict_proba(X.iloc[[i]])[0]
        out[i, np.searchsorted(classes, model.classes_)] = proba
    return out
