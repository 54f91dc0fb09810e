"""Write the ``missing_*`` C4.5 reference fixtures of tests/fixtures/c45 with Weka's J48.

Each data set is drawn here (numpy, fixed seeds), written as ``train.csv``, ``test.csv``
and ``spec.json`` in the fixtures' format (a missing field is ``?``), and handed as
ARFF to ``J48Fixture`` (scripts/j48-fixtures/src/main/java/ermtrace/fixtures/J48Fixture.java),
which trains Weka 3.8.7's J48 with ``-C 0.25 -M 2`` and writes tree, sizes, fit, test
and leave-one-out distributions; this script adds the oracle fields and the manifest
entries. The test suite reads only the JSON; Java is needed to regenerate it.

Build the program once (scripts/j48-fixtures/README.md), then:

    python scripts/j48-fixtures/make_missing.py            # write every missing_* fixture
    python scripts/j48-fixtures/make_missing.py --check    # J48Fixture on the existing
                                                            # fixtures must give their j48.json
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import subprocess
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
FIXTURES = REPO / "tests" / "fixtures" / "c45"
PREFIX = "missing_"
MASTER_SEED = 2024
OPTIONS = ["-C", "0.25", "-M", "2"]
ARTIFACT = "nz.ac.waikato.cms.weka:weka-stable:3.8.7"


@dataclass(frozen=True)
class Attr:
    """One attribute: numeric (``normal``/``exp``/``uniform``, rounded) or nominal."""

    name: str
    kind: str
    values: tuple[str, ...] = ()
    loc: float = 0.0
    scale: float = 1.0
    decimals: int = 2
    #: Weight of the attribute in the class score (0: irrelevant).
    weight: float = 0.0
    #: Share of training and test rows where the value is removed (after the class is drawn).
    missing: float = 0.0

    def describe(self) -> dict[str, Any]:
        out: dict[str, Any] = {"name": self.name, "kind": self.kind}
        if self.kind == "nominal":
            out["values"] = list(self.values)
        else:
            out.update(loc=self.loc, scale=self.scale, decimals=self.decimals)
        out.update(weight=self.weight, missing=self.missing)
        return out


@dataclass(frozen=True)
class DataSet:
    """A fixture to draw: attributes, class names and shares, sizes, noise."""

    name: str
    description: str
    attrs: tuple[Attr, ...]
    classes: tuple[str, ...] = ("yes", "no")
    shares: tuple[float, ...] = (0.5, 0.5)
    n_train: int = 100
    n_test: int = 100
    noise: float = 0.05
    #: Scale the missing rates of the test rows by this (0: complete test rows).
    test_missing: float = 1.0
    #: Scale the missing rates of the training rows by this (0: complete training rows).
    train_missing: float = 1.0
    extra: dict[str, Any] = field(default_factory=dict)


def _num(name: str, kind: str, weight: float = 0.0, missing: float = 0.0, **kw: Any) -> Attr:
    return Attr(name, kind, weight=weight, missing=missing, **kw)


def _nom(name: str, values: str, weight: float = 0.0, missing: float = 0.0) -> Attr:
    return Attr(name, "nominal", tuple(values.split()), weight=weight, missing=missing)


DATASETS: tuple[DataSet, ...] = (
    DataSet(
        "missing_n60_3num_2cls_rate10",
        "3 numeric attributes, each 10% missing in train and test",
        (
            _num("a1", "normal", 1.0, 0.1, loc=0.0, scale=2.0),
            _num("a2", "exp", 0.6, 0.1, scale=1.5, decimals=3),
            _num("a3", "uniform", 0.0, 0.1, loc=-1.0, scale=2.0, decimals=1),
        ),
        n_train=60,
    ),
    DataSet(
        "missing_n80_3nom_2cls_rate20",
        "3 nominal attributes, each 20% missing",
        (
            _nom("b1", "p q r", 1.0, 0.2),
            _nom("b2", "lo mid hi max", 0.8, 0.2),
            _nom("b3", "red blue green", 0.0, 0.2),
        ),
        n_train=80,
    ),
    DataSet(
        "missing_n100_3num2nom_3cls_rate05",
        "3 numeric + 2 nominal attributes, 3 classes, 5% missing",
        (
            _num("a1", "normal", 1.0, 0.05, loc=1.0, scale=3.0),
            _nom("b1", "p q r s", 0.7, 0.05),
            _num("a2", "exp", 0.5, 0.05, scale=2.0, decimals=3),
            _nom("b2", "x y", 0.0, 0.05),
            _num("a3", "uniform", 0.3, 0.05, loc=0.0, scale=1.0, decimals=1),
        ),
        classes=("low", "mid", "high"),
        shares=(0.4, 0.35, 0.25),
        n_train=100,
    ),
    DataSet(
        "missing_n150_4num2nom_3cls_rate30",
        "4 numeric + 2 nominal attributes, 3 classes, 30% missing in every attribute",
        (
            _num("a1", "normal", 1.0, 0.3, loc=0.0, scale=1.0, decimals=3),
            _num("a2", "normal", 0.8, 0.3, loc=5.0, scale=2.0),
            _nom("b1", "u v w", 0.6, 0.3),
            _num("a3", "exp", 0.0, 0.3, scale=1.0, decimals=2),
            _nom("b2", "on off", 0.4, 0.3),
            _num("a4", "uniform", 0.2, 0.3, loc=-5.0, scale=10.0, decimals=1),
        ),
        classes=("c1", "c2", "c3"),
        shares=(0.5, 0.3, 0.2),
        n_train=150,
        noise=0.1,
    ),
    DataSet(
        "missing_n200_3num2nom_2cls_imb_rate15",
        "3 numeric + 2 nominal attributes, imbalanced classes, 15% missing",
        (
            _num("a1", "exp", 1.0, 0.15, scale=3.0, decimals=2),
            _nom("b1", "p q r", 0.8, 0.15),
            _num("a2", "normal", 0.5, 0.15, loc=-2.0, scale=1.0),
            _nom("b2", "s t", 0.0, 0.15),
            _num("a3", "normal", 0.0, 0.15, loc=0.0, scale=5.0, decimals=1),
        ),
        shares=(0.8, 0.2),
        n_train=200,
    ),
    DataSet(
        "missing_root_numeric_n80",
        "one strong numeric attribute (the root split) 20% missing, two weak complete ones",
        (
            _num("key", "normal", 3.0, 0.2, loc=0.0, scale=1.0),
            _num("w1", "uniform", 0.3, 0.0, loc=0.0, scale=1.0, decimals=2),
            _nom("w2", "a b c", 0.3, 0.0),
        ),
        n_train=80,
        noise=0.02,
    ),
    DataSet(
        "missing_root_nominal_n90",
        "one strong nominal attribute (the root split) 25% missing, one numeric 10% missing",
        (
            _nom("key", "north east south west", 3.0, 0.25),
            _num("w1", "normal", 0.6, 0.1, loc=2.0, scale=1.0),
        ),
        classes=("go", "stay", "turn"),
        shares=(0.4, 0.3, 0.3),
        n_train=90,
        noise=0.05,
    ),
    DataSet(
        "missing_all_missing_columns_n50",
        "a numeric and a nominal column missing in every row, two informative ones 10% missing",
        (
            _num("a1", "normal", 1.0, 0.1, loc=0.0, scale=1.0),
            _num("gone_num", "normal", 0.0, 1.0, loc=0.0, scale=1.0),
            _nom("b1", "p q r", 0.8, 0.1),
            _nom("gone_nom", "x y z", 0.0, 1.0),
        ),
        n_train=50,
    ),
    DataSet(
        "missing_test_only_n60",
        "complete training rows, test rows 25% missing in every attribute",
        (
            _num("a1", "normal", 1.0, 0.25, loc=0.0, scale=1.0),
            _nom("b1", "p q r", 0.8, 0.25),
            _num("a2", "exp", 0.4, 0.25, scale=1.0, decimals=3),
        ),
        n_train=60,
        train_missing=0.0,
    ),
    DataSet(
        "missing_train_only_n60",
        "training rows 25% missing in every attribute, complete test rows",
        (
            _num("a1", "normal", 1.0, 0.25, loc=0.0, scale=1.0),
            _nom("b1", "p q r", 0.8, 0.25),
            _num("a2", "exp", 0.4, 0.25, scale=1.0, decimals=3),
        ),
        n_train=60,
        test_missing=0.0,
    ),
    DataSet(
        "missing_robot_n120_rate10",
        "the robot domain (dist, ang, action) with 10% of each missing, noise 0.05",
        (
            _num("dist", "uniform", -1.0, 0.1, loc=0.0, scale=3.0, decimals=3),
            _num("ang", "uniform", 1.5, 0.1, loc=-180.0, scale=360.0, decimals=1),
            _nom("action", "left straight right", 0.5, 0.1),
        ),
        classes=("+", "-"),
        shares=(0.4, 0.6),
        n_train=120,
    ),
    DataSet(
        "missing_n40_2num2nom_3cls_rate25",
        "a small 3-class set, 25% missing",
        (
            _num("a1", "normal", 1.0, 0.25, loc=0.0, scale=1.0, decimals=2),
            _nom("b1", "p q r", 0.9, 0.25),
            _num("a2", "exp", 0.0, 0.25, scale=2.0, decimals=2),
            _nom("b2", "hi lo", 0.5, 0.25),
        ),
        classes=("a", "b", "c"),
        shares=(0.5, 0.3, 0.2),
        n_train=40,
    ),
    DataSet(
        "missing_heavy_n120_rate50",
        "half of every attribute missing",
        (
            _num("a1", "normal", 1.0, 0.5, loc=0.0, scale=1.0),
            _num("a2", "normal", 0.8, 0.5, loc=0.0, scale=1.0),
            _nom("b1", "p q r", 0.8, 0.5),
            _nom("b2", "s t", 0.4, 0.5),
        ),
        n_train=120,
    ),
    DataSet(
        "missing_n300_5num3nom_3cls_rate10",
        "5 numeric + 3 nominal attributes, 3 classes, 10% missing, noise 0.1",
        (
            _num("a1", "normal", 1.0, 0.1, loc=0.0, scale=1.0, decimals=3),
            _num("a2", "exp", 0.7, 0.1, scale=2.0, decimals=2),
            _nom("b1", "p q r s", 0.6, 0.1),
            _num("a3", "uniform", 0.0, 0.1, loc=0.0, scale=10.0, decimals=1),
            _nom("b2", "lo mid hi", 0.5, 0.1),
            _num("a4", "normal", 0.3, 0.1, loc=10.0, scale=3.0, decimals=2),
            _nom("b3", "x y", 0.0, 0.1),
            _num("a5", "normal", 0.0, 0.1, loc=0.0, scale=1.0, decimals=2),
        ),
        classes=("low", "mid", "high"),
        shares=(0.45, 0.35, 0.2),
        n_train=300,
        noise=0.1,
    ),
    DataSet(
        "missing_ties_n70_rate20",
        "coarse numeric values (many ties) and a nominal attribute, 20% missing",
        (
            _num("a1", "uniform", 1.0, 0.2, loc=0.0, scale=4.0, decimals=0),
            _num("a2", "uniform", 0.5, 0.2, loc=0.0, scale=3.0, decimals=0),
            _nom("b1", "p q", 0.5, 0.2),
        ),
        n_train=70,
        noise=0.1,
    ),
)


def _draw_numeric(rng: np.random.Generator, a: Attr, n: int) -> np.ndarray:
    if a.kind == "normal":
        raw = rng.normal(a.loc, a.scale, n)
    elif a.kind == "exp":
        raw = rng.exponential(a.scale, n)
    elif a.kind == "uniform":
        raw = a.loc + a.scale * rng.random(n)
    else:
        raise ValueError(f"unknown attribute kind {a.kind!r}")
    return np.round(raw, a.decimals)


def _draw(ds: DataSet, rng: np.random.Generator, n: int, missing_scale: float) -> list[list[str]]:
    """Rows of text fields (``?`` for missing), class last."""
    columns: list[np.ndarray] = []
    score = np.zeros(n)
    for a in ds.attrs:
        if a.kind == "nominal":
            codes = rng.integers(0, len(a.values), n)
            columns.append(codes)
            # a fixed random effect per value, so the class depends on the value
            effects = np.linspace(-1.0, 1.0, len(a.values))[
                rng.permutation(len(a.values)) if len(a.values) > 2 else np.arange(2)
            ]
            score += a.weight * effects[codes]
        else:
            values = _draw_numeric(rng, a, n)
            columns.append(values)
            spread = float(np.std(values)) or 1.0
            score += a.weight * (values - float(np.mean(values))) / spread
    score += rng.normal(0.0, 0.3, n)
    cuts = np.quantile(score, np.cumsum(ds.shares)[:-1])
    labels = np.searchsorted(cuts, score)
    flip = rng.random(n) < ds.noise
    labels[flip] = rng.integers(0, len(ds.classes), int(flip.sum()))
    rows: list[list[str]] = [[] for _ in range(n)]
    for a, col in zip(ds.attrs, columns, strict=True):
        gone = rng.random(n) < a.missing * missing_scale
        for i in range(n):
            if gone[i]:
                rows[i].append("?")
            elif a.kind == "nominal":
                rows[i].append(a.values[int(col[i])])
            else:
                rows[i].append(_number(float(col[i]), a.decimals))
    for i in range(n):
        rows[i].append(ds.classes[int(labels[i])])
    return rows


def _number(x: float, decimals: int) -> str:
    text = f"{x:.{decimals}f}" if decimals > 0 else f"{x:.0f}"
    return "0" if text in ("-0", "-0.0") else text.rstrip("0").rstrip(".") if "." in text else text


def _spec(ds: DataSet, seed: list[int]) -> dict[str, Any]:
    columns = [a.name for a in ds.attrs] + ["class"]
    nominal = {a.name: list(a.values) for a in ds.attrs if a.kind == "nominal"}
    nominal["class"] = list(ds.classes)
    return {
        "name": ds.name,
        "family": "missing",
        "description": ds.description,
        "columns": columns,
        "class_column": "class",
        "numeric": [a.name for a in ds.attrs if a.kind != "nominal"],
        "nominal": nominal,
        "n_train": ds.n_train,
        "n_test": ds.n_test,
        "seed": seed,
        "generator": {
            "script": "scripts/j48-fixtures/make_missing.py",
            "class_shares": list(ds.shares),
            "label_noise": ds.noise,
            "train_missing_scale": ds.train_missing,
            "test_missing_scale": ds.test_missing,
            "attributes": [a.describe() for a in ds.attrs],
            "rule": "class by quantiles of sum(weight * standardised value or per-value effect)"
            " + normal(0, 0.3) noise; then a share label_noise of labels redrawn; then each"
            " value removed with probability missing x the train/test scale",
        },
        "missing_marker": "?",
        "loo_included": True,
    }


def _csv(rows: list[list[str]], columns: list[str]) -> str:
    return "\n".join([",".join(columns), *(",".join(r) for r in rows)]) + "\n"


def _arff_name(text: str) -> str:
    return "'" + text.replace("\\", "\\\\").replace("'", "\\'") + "'"


def write_arff(path: Path, spec: dict[str, Any], rows: list[list[str]]) -> None:
    """``rows`` (text fields, ``?`` missing) as ARFF with the spec's declared value order."""
    lines = [f"@relation {_arff_name(spec['name'])}", ""]
    for c in spec["columns"]:
        if c in spec["nominal"]:
            values = ",".join(_arff_name(v) for v in spec["nominal"][c])
            lines.append(f"@attribute {_arff_name(c)} {{{values}}}")
        else:
            lines.append(f"@attribute {_arff_name(c)} numeric")
    lines += ["", "@data"]
    for r in rows:
        cells = []
        for c, v in zip(spec["columns"], r, strict=True):
            cells.append(v if v == "?" or c not in spec["nominal"] else _arff_name(v))
        lines.append(",".join(cells))
    path.write_text("\n".join(lines) + "\n")


def _classpath() -> str:
    target = HERE / "target"
    jar = target / "j48-fixtures-1.0.jar"
    deps = target / "classpath.txt"
    if not jar.is_file() or not deps.is_file():
        sys.exit(
            f"{jar} or {deps} missing: build J48Fixture first (scripts/j48-fixtures/README.md)"
        )
    return f"{jar}:{deps.read_text().strip()}"


def _weka_jar_sha1() -> str:
    deps = (HERE / "target" / "classpath.txt").read_text().strip().split(":")
    weka = next(p for p in deps if Path(p).name == "weka-stable-3.8.7.jar")
    return hashlib.sha1(Path(weka).read_bytes()).hexdigest()


def run_j48(spec: dict[str, Any], train: list[list[str]], test: list[list[str]]) -> dict[str, Any]:
    """J48Fixture's JSON for one data set."""
    with tempfile.TemporaryDirectory() as tmp:
        t = Path(tmp)
        write_arff(t / "train.arff", spec, train)
        write_arff(t / "test.arff", spec, test)
        cmd = ["java", "-cp", _classpath(), "ermtrace.fixtures.J48Fixture"]
        args = [str(t / "train.arff"), str(t / "test.arff"), str(t / "out.json")]
        # stderr only holds netlib's notes that no native BLAS is installed (J48 uses none)
        done = subprocess.run([*cmd, *args], stderr=subprocess.PIPE, text=True)
        if done.returncode != 0:
            sys.exit(f"J48Fixture failed on {spec['name']}:\n{done.stderr}")
        result: dict[str, Any] = json.loads((t / "out.json").read_text())
    return result


def _j48_json(spec: dict[str, Any], result: dict[str, Any]) -> dict[str, Any]:
    return {
        "oracle": "weka.classifiers.trees.J48",
        "weka_version": result["weka_version"],
        "options": result["options"],
        "class_values": result["class_values"],
        "n_train": spec["n_train"],
        "n_test": spec["n_test"],
        **{k: result[k] for k in ("tree", "num_leaves", "tree_size", "fit_proba", "test_proba")},
        "test_empty_branch": result["test_empty_branch"],
        "loo_proba": result["loo_proba"],
        "loo_empty_branch": result["loo_empty_branch"],
    }


def _read_rows(path: Path) -> list[list[str]]:
    return [line.split(",") for line in path.read_text().splitlines()[1:] if line]


def check_existing() -> int:
    """J48Fixture on every existing (non-``missing_``) fixture must reproduce its j48.json."""
    bad = 0
    manifest = json.loads((FIXTURES / "manifest.json").read_text())
    for entry in manifest["datasets"]:
        folder = FIXTURES / entry["name"]
        if entry["name"].startswith(PREFIX):
            continue
        spec = json.loads((folder / "spec.json").read_text())
        want = json.loads((folder / "j48.json").read_text())
        got = run_j48(spec, _read_rows(folder / "train.csv"), _read_rows(folder / "test.csv"))
        same = got["tree"] == want["tree"] and all(
            _close(got[k], want[k]) for k in ("fit_proba", "test_proba")
        )
        if want.get("loo_proba") is not None:
            same = same and _close(got["loo_proba"], want["loo_proba"])
        print(f"{'ok ' if same else 'DIFF'} {entry['name']}")
        bad += not same
    return bad


def _close(a: list[list[float]], b: list[list[float]]) -> bool:
    return len(a) == len(b) and all(
        len(r) == len(s)
        and all(math.isclose(x, y, rel_tol=0, abs_tol=1e-12) for x, y in zip(r, s, strict=True))
        for r, s in zip(a, b, strict=True)
    )


def write_all() -> None:
    """Draw every ``missing_*`` data set, run J48 and write the fixture folders and manifest."""
    manifest = json.loads((FIXTURES / "manifest.json").read_text())
    manifest["datasets"] = [d for d in manifest["datasets"] if not d["name"].startswith(PREFIX)]
    if manifest["oracle"]["jar_sha1"] != _weka_jar_sha1():
        sys.exit("the Weka jar on the class path is not the one the manifest names")
    for k, ds in enumerate(DATASETS):
        seed = [MASTER_SEED, k]
        rng = np.random.default_rng(seed)
        train = _draw(ds, rng, ds.n_train, ds.train_missing)
        test = _draw(ds, rng, ds.n_test, ds.test_missing)
        spec = _spec(ds, seed)
        j48 = _j48_json(spec, run_j48(spec, train, test))
        folder = FIXTURES / ds.name
        folder.mkdir(exist_ok=True)
        (folder / "train.csv").write_text(_csv(train, spec["columns"]))
        (folder / "test.csv").write_text(_csv(test, spec["columns"]))
        (folder / "spec.json").write_text(json.dumps(spec, indent=2) + "\n")
        (folder / "j48.json").write_text(json.dumps(j48, indent=2) + "\n")
        manifest["datasets"].append(
            {
                "name": ds.name,
                "family": "missing",
                "n_train": ds.n_train,
                "n_test": ds.n_test,
                "n_classes": len(ds.classes),
                "num_leaves": j48["num_leaves"],
                "tree_size": j48["tree_size"],
                "loo_included": True,
            }
        )
        print(f"{ds.name}: {j48['num_leaves']} leaves")
    manifest["datasets"].sort(key=lambda d: d["name"])
    (FIXTURES / "manifest.json").write_text(json.dumps(manifest, indent=2) + "\n")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="reproduce the existing fixtures")
    if parser.parse_args().check:
        sys.exit(1 if check_existing() else 0)
    write_all()


if __name__ == "__main__":
    main()
