"""Relations: what one example of an object's learning set says (docs/relations.md).

A :class:`Relation` is the per-object features of an example at step t, the action
attribute (the action started at t) and the target: the qualitative change of one
observed per-object quantity from step t to step t+1, discretised by
:class:`Discretisation` (the sign, or bins with sorted edges). The paper's relation is
:data:`DIST` (features ``dist, ang``, class ``sgn(Δdist)``: "+" when the distance grew
or stayed); :data:`ANG` and :data:`MOTION` are the other built-ins (:data:`BUILTINS`).

The columns a relation may use (:data:`FEATURES`, :data:`TARGETS`) are the observation
columns and ones derived from them per object: the changes over the previous step and,
where the log has the objects' own poses, the object's speed and displacement. This
module computes them (:func:`examples`) and checks a relation against a log
(:func:`relation_problems`, every problem at once). It knows nothing of learners:
``ermtrace.learningsets`` turns the examples into learning sets.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ermtrace.errors import InputError
from ermtrace.geometry import wrap_degrees

ACTION = "action"

#: Feature columns of an example at step t: what each is (docs/relations.md).
FEATURES: dict[str, str] = {
    "dist": "distance from the robot to the object at t (m)",
    "ang": "bearing of the object at t (degrees, counter-clockwise positive)",
    "abs_ang": "|ang| at t: how far from straight ahead the object is (degrees)",
    "ddist": "dist[t] - dist[t-1]: the distance change over the previous step (m)",
    "dang": "ang[t] - ang[t-1] wrapped to (-180, 180]: the bearing change over the previous step",
    "speed": "the object's own speed over the previous step (m/s; needs the objects' poses)",
}
#: Target quantities: the change from t to t+1 that the class discretises.
TARGETS: dict[str, str] = {
    "dist": "dist[t+1] - dist[t] (m)",
    "ang": "ang[t+1] - ang[t] wrapped to (-180, 180] (degrees)",
    "abs_ang": "|ang[t+1]| - |ang[t]|: towards (<0) or away from (>=0) straight ahead (degrees)",
    "position": "the object's own displacement from t to t+1 (m, >= 0; needs the objects' poses)",
    "speed": "speed[t+1] - speed[t]: the object's speed change (m/s; needs the objects' poses)",
}
#: How a target's change is written in messages and on the report page.
TARGET_TEXT = {"abs_ang": "Δ|ang|", "position": "displacement"}
#: Columns that need the objects' own world positions (a positions table).
NEEDS_POSITIONS = frozenset({"speed", "position"})
#: Columns the dense test grid can give (simgen/testgrid.py): its features and targets.
GRID_FEATURES = frozenset({"dist", "ang", "abs_ang"})
GRID_TARGETS = {
    "dist": "dist_next",
    "ang": "ang_next",
    "abs_ang": "ang_next",
    "position": "box_shift",
}

SIGN_EDGES: tuple[float, ...] = (0.0,)
SIGN_LABELS: tuple[str, ...] = ("-", "+")


@dataclass(frozen=True)
class Discretisation:
    """Change -> class: ``labels[i]`` for ``edges[i-1] <= change < edges[i]``.

    The sign is the one edge 0 with labels ``-``/``+`` (a change of exactly 0 is "+",
    the paper's ``dist[t+1] >= dist[t]``). Edges must be finite and strictly
    increasing (each bin non-empty, none overlapping), with one label more than edges.
    """

    edges: tuple[float, ...] = SIGN_EDGES
    labels: tuple[str, ...] = SIGN_LABELS

    @property
    def is_sign(self) -> bool:
        return self.edges == SIGN_EDGES and self.labels == SIGN_LABELS

    @property
    def classes(self) -> tuple[str, ...]:
        """The class list, sorted (the engine's class codes are sorted positions)."""
        return tuple(sorted(self.labels))

    def problems(self) -> list[str]:
        out: list[str] = []
        if not self.edges:
            out.append("bins need at least one edge")
        if not all(math.isfinite(e) for e in self.edges):
            out.append(f"bin edges must be finite numbers, got {list(self.edges)}")
        else:
            for a, b in zip(self.edges, self.edges[1:], strict=False):
                if b < a:
                    out.append(f"bin edges are not sorted ({a:g} before {b:g})")
                elif b == a:
                    out.append(f"bins overlap: edge {a:g} is given twice (an empty bin)")
        if len(self.labels) != len(self.edges) + 1:
            out.append(
                f"{len(self.edges)} bin edge(s) need {len(self.edges) + 1} labels, "
                f"got {len(self.labels)}"
            )
        dup = sorted({x for x in self.labels if self.labels.count(x) > 1})
        if dup:
            out.append(f"bin labels repeat: {', '.join(dup)}")
        if any(not x for x in self.labels):
            out.append("bin labels must be non-empty")
        return out

    def apply(self, change: np.ndarray) -> np.ndarray:
        """Classes of finite ``change`` values (object array)."""
        idx = np.searchsorted(np.asarray(self.edges, dtype=float), change, side="right")
        return np.asarray(self.labels, dtype=object)[idx]

    def to_dict(self) -> dict[str, Any]:
        if self.is_sign:
            return {"kind": "sign", "edges": list(self.edges), "labels": list(self.labels)}
        return {"kind": "bins", "edges": list(self.edges), "labels": list(self.labels)}


SIGN = Discretisation()


@dataclass(frozen=True)
class Relation:
    """Features at t, the action at t, and the discretised change of ``target`` to t+1."""

    name: str
    features: tuple[str, ...]
    target: str
    discretisation: Discretisation = SIGN
    description: str = field(default="", compare=False)
    source: str | None = field(default=None, compare=False)
    """The file the relation was read from (named in its error messages)."""

    @property
    def attributes(self) -> tuple[str, ...]:
        """The learning sets' attribute columns, in order: the features, then the action."""
        return (*self.features, ACTION)

    @property
    def classes(self) -> tuple[str, ...]:
        return self.discretisation.classes

    def labels_in_order(self) -> tuple[str, ...]:
        """The class labels in their bins' order (the sign's: '+' then '-')."""
        if self.discretisation.is_sign:
            return ("+", "-")
        return self.discretisation.labels

    @property
    def is_paper(self) -> bool:
        """True for the paper's relation (the one the fast, bit-identical path builds)."""
        return self == DIST

    @property
    def needs_positions(self) -> bool:
        return bool(NEEDS_POSITIONS & {*self.features, self.target})

    def label(self) -> str:
        """One line naming the relation, for the report page and the curves."""
        return f"{self.name}: ({', '.join(self.attributes)}) -> {self.class_text()}"

    def class_text(self) -> str:
        d = self.discretisation
        change = TARGET_TEXT.get(self.target, f"Δ{self.target}")
        if d.is_sign:
            return f"sgn({change})"
        return f"{change} in bins at {', '.join(f'{e:g}' for e in d.edges)}"

    def problems(self) -> list[str]:
        """What is wrong with the relation itself, before any log is read."""
        out: list[str] = []
        if not self.name.strip():
            out.append("the relation needs a name")
        for f in self.features:
            if f not in FEATURES:
                out.append(f"unknown feature column {f!r} (known: {', '.join(FEATURES)})")
        dup = sorted({f for f in self.features if self.features.count(f) > 1})
        if dup:
            out.append(f"feature(s) given twice: {', '.join(dup)}")
        if ACTION in self.features:
            out.append("'action' is always the last attribute; do not list it in features")
        if self.target not in TARGETS:
            out.append(f"unknown target {self.target!r} (known: {', '.join(TARGETS)})")
        out += self.discretisation.problems()
        return out

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "features": list(self.features),
            "action": ACTION,
            "target": self.target,
            "discretisation": self.discretisation.to_dict(),
            "classes": list(self.classes),
            "description": self.description,
        }


DIST = Relation(
    "dist",
    ("dist", "ang"),
    "dist",
    description="the paper's: does the distance to the object grow (or stay) or shrink",
)
ANG = Relation(
    "ang",
    ("dist", "ang"),
    "abs_ang",
    description=("does the object's bearing move away from straight ahead (or stay) or towards it"),
)
MOTION_EDGE = 0.01  # m: a displacement over a step below this is "still"
MOTION = Relation(
    "motion",
    ("dist", "ang"),
    "position",
    Discretisation((MOTION_EDGE,), ("still", "moved")),
    description=f"does the object itself move during the step (by {MOTION_EDGE:g} m or more)",
)
BUILTINS: dict[str, Relation] = {r.name: r for r in (DIST, ANG, MOTION)}


# ------------------------------------------------------------------ reading


RELATION_KEYS = ("name", "features", "target", "bins", "labels", "description")


def relation_from_table(data: Any, source: str | Path | None = None) -> Relation:
    """A relation from a ``[relation]`` table (an :class:`InputError` listing every key
    of the wrong type or unknown).

    ``features`` (list), ``target`` (a name), optional ``bins`` (edges) with
    ``labels`` (one more than edges; default ``b0, b1, ...``), ``name``,
    ``description``. Without ``bins`` the class is the sign of the change. What the
    values mean (unknown columns, unsorted bins) is checked with the log, so that one
    message lists those problems and the log's (:func:`check_relation`).
    """
    problems: list[str] = []
    if not isinstance(data, Mapping):
        raise InputError(source, f"[relation] must be a table, got {data!r}")
    for key in data:
        if key not in RELATION_KEYS:
            problems.append(f"unknown relation key {key!r} (known: {', '.join(RELATION_KEYS)})")
    name = data.get("name", "custom")
    if not isinstance(name, str):
        problems.append(f"name must be a string, got {name!r}")
        name = "custom"
    features = data.get("features", [])
    if isinstance(features, str) or not isinstance(features, Sequence):
        problems.append(f"features must be a list of column names, got {features!r}")
        features = []
    feats = tuple(str(f) for f in features)
    target = data.get("target")
    if not isinstance(target, str):
        problems.append(f"target must be a column name, got {target!r}")
        target = ""
    disc = SIGN
    if "bins" in data:
        edges = data["bins"]
        if (
            isinstance(edges, str)
            or not isinstance(edges, Sequence)
            or not all(isinstance(e, int | float) and not isinstance(e, bool) for e in edges)
        ):
            problems.append(f"bins must be a list of numbers (the edges), got {edges!r}")
            edges = []
        labels = data.get("labels", [f"b{i}" for i in range(len(edges) + 1)])
        if isinstance(labels, str) or not isinstance(labels, Sequence):
            problems.append(f"labels must be a list of strings, got {labels!r}")
            labels = [f"b{i}" for i in range(len(edges) + 1)]
        disc = Discretisation(tuple(float(e) for e in edges), tuple(str(x) for x in labels))
    elif "labels" in data:
        problems.append("labels need bins (the sign's classes are '-' and '+')")
    description = data.get("description", "")
    relation = Relation(
        name, feats, target, disc, str(description), None if source is None else str(source)
    )
    if problems:
        raise InputError(source, bad_relation(name, problems))
    return relation


def read_relation_file(path: Path) -> Relation:
    """A relation file: a TOML file with a ``[relation]`` table (or its keys at the top)."""
    from ermtrace.parsing import read_toml

    data = read_toml(path, "relation file")
    table = data.get("relation", data) if isinstance(data, Mapping) else data
    return relation_from_table(table, path)


def as_relation(value: Any) -> Relation:
    """A :class:`Relation` from itself, a built-in's name, a relation file, or a table."""
    if isinstance(value, Relation):
        return value
    if value is None:
        return DIST
    if isinstance(value, Mapping):
        return relation_from_table(value)
    if isinstance(value, str | Path):
        text = str(value)
        if text in BUILTINS:
            return BUILTINS[text]
        path = Path(text)
        if path.is_file():
            return read_relation_file(path)
        raise InputError(
            None,
            f"--relation: {text!r} is neither a built-in relation ({', '.join(BUILTINS)}) "
            "nor a relation file",
        )
    raise InputError(None, f"relation must be a name, a file or a table, got {value!r}")


def bad_relation(name: str, problems: Sequence[str], source: str | None = None) -> str:
    """The one message for a bad relation, every problem listed."""
    n = len(problems)
    where = f" (from {source})" if source else ""
    head = f"relation {name!r}{where} cannot be used ({n} problem{'s' * (n != 1)})"
    return head + ": " + "; ".join(f"({k}) {p}" for k, p in enumerate(problems, 1))


# ------------------------------------------------------------------ computing


def examples(
    relation: Relation,
    observations: pd.DataFrame,
    positions: pd.DataFrame | None = None,
) -> pd.DataFrame:
    """One row per example: ``object, step``, the features, ``action``, ``label`` (and
    ``interrupted``, ``behaviour`` when the observations have them).

    An example of object k at step t needs k observed at t and t+1 (and at t-1 for a
    feature over the previous step, with poses for those needing positions); rows
    missing any of them are left out. Objects keep their order of first appearance.
    """
    df = observations.reset_index(drop=True)
    codes, _ = pd.factorize(df["object"].astype(str), sort=False)
    step = df["step"].to_numpy(dtype=np.int64)
    order = np.lexsort((step, codes))
    df = df.iloc[order].reset_index(drop=True)
    codes, step = codes[order], step[order]
    same_prev = np.zeros(len(df), dtype=bool)
    same_prev[1:] = (codes[1:] == codes[:-1]) & (step[1:] == step[:-1] + 1)
    same_next = np.zeros(len(df), dtype=bool)
    same_next[:-1] = same_prev[1:]
    cols = _columns(df, positions, same_prev)
    nan = np.full(len(df), np.nan)

    def nxt(v: np.ndarray) -> np.ndarray:
        out = nan.copy()
        out[:-1] = v[1:]
        return np.where(same_next, out, np.nan)

    target = _target(relation.target, cols, nxt)
    keep = same_next & np.isfinite(target)
    for f in relation.features:
        keep &= np.isfinite(cols[f])
    out = pd.DataFrame({"object": df["object"].astype(str).to_numpy()[keep], "step": step[keep]})
    for f in relation.features:
        out[f] = cols[f][keep]
    out[ACTION] = df[ACTION].astype(str).to_numpy()[keep]
    out["label"] = relation.discretisation.apply(target[keep])
    for extra in ("interrupted", "behaviour"):
        if extra in df.columns:
            out[extra] = df[extra].to_numpy()[keep]
    return out


def _columns(
    df: pd.DataFrame, positions: pd.DataFrame | None, same_prev: np.ndarray
) -> dict[str, np.ndarray]:
    """Every feature column per observation row (NaN where it cannot be computed)."""
    dist = df["dist"].to_numpy(dtype=np.float64)
    ang = df["ang"].to_numpy(dtype=np.float64)
    nan = np.full(len(df), np.nan)

    def prev(v: np.ndarray) -> np.ndarray:
        out = nan.copy()
        out[1:] = v[:-1]
        return np.where(same_prev, out, np.nan)

    cols = {
        "dist": dist,
        "ang": ang,
        "abs_ang": np.abs(ang),
        "ddist": dist - prev(dist),
        "dang": wrap_degrees(ang - prev(ang)),
        "speed": nan,
    }
    cols["dang"] = np.where(np.isfinite(cols["dang"]), cols["dang"], np.nan)
    if positions is not None and len(positions):
        key = pd.MultiIndex.from_arrays([df["object"].astype(str), df["step"].astype(np.int64)])
        pos = positions.assign(object=positions["object"].astype(str)).set_index(["object", "step"])
        pos = pos[~pos.index.duplicated()].reindex(key)
        x, y = pos["x"].to_numpy(float), pos["y"].to_numpy(float)
        t = pos["t"].to_numpy(float) if "t" in pos.columns else np.arange(len(df), dtype=float)
        moved = np.hypot(x - prev(x), y - prev(y))
        dt = t - prev(t)
        with np.errstate(divide="ignore", invalid="ignore"):
            cols["speed"] = np.where(dt > 0, moved / dt, np.nan)
        cols["_x"], cols["_y"] = x, y
    return cols


def _target(name: str, cols: Mapping[str, np.ndarray], nxt: Any) -> np.ndarray:
    if name == "dist":
        return nxt(cols["dist"]) - cols["dist"]
    if name == "ang":
        change = wrap_degrees(nxt(cols["ang"]) - cols["ang"])
        return np.where(np.isfinite(change), change, np.nan)
    if name == "abs_ang":
        return nxt(cols["abs_ang"]) - cols["abs_ang"]
    if name == "position":
        if "_x" not in cols:
            return np.full(len(cols["dist"]), np.nan)
        x, y = cols["_x"], cols["_y"]
        return np.hypot(nxt(x) - x, nxt(y) - y)
    if name == "speed":
        return nxt(cols["speed"]) - cols["speed"]
    raise ValueError(f"unknown target {name!r}")


def relation_problems(
    relation: Relation,
    observations: pd.DataFrame,
    positions: pd.DataFrame | None = None,
) -> list[str]:
    """Every problem of ``relation`` on a log, as strings (empty when it can be used).

    The relation's own problems (unknown columns, bins), columns the log cannot give
    (the objects' poses), and a target with fewer than two classes in the whole log.
    Other checks (e.g. the actions' bins) add their strings to the same list before
    one error is raised (:func:`check_relation`).
    """
    out = relation.problems()
    has_positions = positions is not None and len(positions) > 0
    known = tuple(f for f in dict.fromkeys(relation.features) if f in FEATURES)
    if not has_positions:
        for col in sorted(NEEDS_POSITIONS & {*known, relation.target}):
            out.append(f"column {col!r} needs the objects' own poses, which this log does not give")
    edges = relation.discretisation.edges
    if relation.target not in TARGETS or not edges or not all(math.isfinite(e) for e in edges):
        return out  # no class to count
    if not has_positions and NEEDS_POSITIONS & {*known, relation.target}:
        return out
    # the classes are counted with the known features and, for bad bins, in the bins of
    # the sorted distinct edges, so that one message lists every problem
    disc = relation.discretisation
    if disc.problems():
        cuts = tuple(sorted(set(edges)))
        disc = Discretisation(cuts, tuple(f"bin {k + 1}" for k in range(len(cuts) + 1)))
    checked = Relation(relation.name, known, relation.target, disc)
    table = examples(checked, observations, positions)
    if table.empty:
        out.append("the log gives no example of this relation")
        return out
    found = sorted(set(table["label"]))
    if len(found) < 2:
        out.append(
            f"target {relation.class_text()} has a single class ({found[0]!r}) in the whole "
            f"log ({len(table)} examples): there is nothing to learn"
        )
    return out


def check_relation(
    relation: Relation,
    observations: pd.DataFrame,
    positions: pd.DataFrame | None = None,
    path: str | Path | None = None,
    more: Sequence[str] = (),
) -> None:
    """Raise one :class:`InputError` listing every problem (``more``: other checks')."""
    problems = [*relation_problems(relation, observations, positions), *more]
    if problems:
        raise InputError(path, bad_relation(relation.name, problems, relation.source))


def grid_test_set(relation: Relation, grid: pd.DataFrame) -> pd.DataFrame | None:
    """The dense test grid labelled by ``relation`` (features, action, label), or None
    when the grid cannot give it (a feature or target it does not have)."""
    column = GRID_TARGETS.get(relation.target)
    if column is None or column not in grid.columns:
        return None
    if not set(relation.features) <= GRID_FEATURES:
        return None
    dist = grid["dist"].to_numpy(dtype=float)
    ang = grid["ang"].to_numpy(dtype=float)
    nxt = grid[column].to_numpy(dtype=float)
    if relation.target == "dist":
        change = nxt - dist
    elif relation.target == "ang":
        change = wrap_degrees(nxt - ang)
    elif relation.target == "abs_ang":
        change = np.abs(nxt) - np.abs(ang)
    else:  # position: the box's own displacement
        change = nxt
    cols = {"dist": dist, "ang": ang, "abs_ang": np.abs(ang)}
    out = pd.DataFrame({f: cols[f] for f in relation.features})
    out[ACTION] = grid[ACTION].astype(str).to_numpy()
    out["label"] = relation.discretisation.apply(change)
    return out
