"""C45Classifier against Weka J48 (``-C 0.25 -M 2``) on every fixture in tests/fixtures/c45
(copied from the independent reference implementation's data; the ``missing_*`` ones,
with missing values, written with Weka by scripts/j48-fixtures/make_missing.py; see
their READMEs).

Per fixture: the printed tree (attributes, nesting, branch order, thresholds, leaf
classes and ``(weight/errors)``), leaf count and size, and ``fit_proba``,
``test_proba`` and ``loo_proba`` within 1e-9, columns in the fixture's class order.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from ermtrace.learners.c45 import C45Classifier

FIXTURES = Path(__file__).resolve().parents[1] / "fixtures" / "c45"


def _names() -> list[str]:
    manifest = FIXTURES / "manifest.json"
    if not manifest.is_file():
        return []
    return [d["name"] for d in json.loads(manifest.read_text())["datasets"]]


def _frame(path: Path, spec: dict) -> pd.DataFrame:
    """The table with declared nominal values; ``?`` (``missing_*`` fixtures) is NaN."""
    raw = pd.read_csv(path, dtype=str, keep_default_na=False)
    cols = {}
    for c in spec["columns"]:
        known = raw[c] != "?"
        if c in spec["nominal"]:
            cols[c] = pd.Categorical(raw[c].where(known), categories=spec["nominal"][c])
        else:
            cols[c] = raw[c].where(known).astype(np.float64)
    return pd.DataFrame(cols)


def _tree_lines(text: str) -> list[str]:
    """J48's printout without header, footer and layout whitespace."""
    skip = ("J48 pruned tree", "---", "Number of Leaves", "Size of the tree")
    lines = [" ".join(line.split()) for line in text.splitlines()]
    return [line for line in lines if line and not line.startswith(skip)]


def _in_fixture_order(proba: np.ndarray, classes: np.ndarray, order: list[str]) -> np.ndarray:
    at = [list(classes).index(c) for c in order]
    return proba[:, at]


@pytest.mark.parametrize("name", _names())
def test_matches_j48(name: str) -> None:
    folder = FIXTURES / name
    spec = json.loads((folder / "spec.json").read_text())
    j48 = json.loads((folder / "j48.json").read_text())
    target = spec["class_column"]
    train = _frame(folder / "train.csv", spec)
    test = _frame(folder / "test.csv", spec)
    X, y = train.drop(columns=[target]), train[target]
    model = C45Classifier().fit(X, y)

    assert _tree_lines(str(model)) == _tree_lines(j48["tree"])
    assert model.n_leaves_ == j48["num_leaves"]
    assert model.tree_size_ == j48["tree_size"]
    assert _tree_lines(model.export_text()) == _tree_lines(j48["tree"])

    order = j48["class_values"]
    fit = _in_fixture_order(model.predict_proba(X), model.classes_, order)
    np.testing.assert_allclose(fit, np.array(j48["fit_proba"]), rtol=0, atol=1e-9)
    got = _in_fixture_order(model.predict_proba(test.drop(columns=[target])), model.classes_, order)
    np.testing.assert_allclose(got, np.array(j48["test_proba"]), rtol=0, atol=1e-9)
    if j48.get("loo_proba") is not None:
        if name.startswith("missing_"):
            # leave-one-out with missing values is a refit per row (c45/missing.py):
            # here on up to 12 rows spread over the set, every row in the long test below
            rows = np.unique(np.linspace(0, len(X) - 1, min(12, len(X))).astype(int))
            got = [_refit_without(X, y, i, model.classes_, order) for i in rows]
            want = np.array(j48["loo_proba"])[rows]
            np.testing.assert_allclose(np.array(got), want, rtol=0, atol=1e-9)
        else:
            loo = _in_fixture_order(model.loo_proba(X, y), model.classes_, order)
            np.testing.assert_allclose(loo, np.array(j48["loo_proba"]), rtol=0, atol=1e-9)


def _refit_without(X: pd.DataFrame, y: pd.Series, i: int, classes, order) -> np.ndarray:
    """Row i as a C45Classifier fitted on every other row predicts it."""
    keep = np.delete(np.arange(len(X)), i)
    model = C45Classifier().fit(X.iloc[keep], y.iloc[keep])
    proba = model.predict_proba(X.iloc[[i]])
    return _in_fixture_order(proba, model.classes_, order)[0]


@pytest.mark.long
@pytest.mark.parametrize("name", [n for n in _names() if n.startswith("missing_")])
def test_loo_with_missing_values_matches_j48_on_every_row(name: str) -> None:
    """``loo_proba`` itself (every row) on the fixtures with missing values."""
    folder = FIXTURES / name
    spec = json.loads((folder / "spec.json").read_text())
    j48 = json.loads((folder / "j48.json").read_text())
    train = _frame(folder / "train.csv", spec)
    X, y = train.drop(columns=[spec["class_column"]]), train[spec["class_column"]]
    model = C45Classifier()
    classes = C45Classifier().fit(X, y).classes_
    loo = _in_fixture_order(model.loo_proba(X, y), classes, j48["class_values"])
    np.testing.assert_allclose(loo, np.array(j48["loo_proba"]), rtol=0, atol=1e-9)


def test_every_fixture_is_collected() -> None:
    folders = sorted(p.name for p in FIXTURES.iterdir() if p.is_dir())
    assert folders == sorted(_names())
    assert len(folders) >= 40
