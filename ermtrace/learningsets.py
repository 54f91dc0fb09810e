"""Per-object learning sets, built from an observations table or any grouped table.

A :class:`LearningSet` holds one object's examples: attributes ``X`` (a pandas
DataFrame whose numeric columns are continuous and whose categorical columns are
nominal), labels ``y`` (object ndarray), the step ``t`` of each example and the
object's behaviour class when known. A :class:`LearningSets` is an ordered mapping
``object_id -> LearningSet`` with the problem's classes, slicing by number of actions
and concatenation.

The robot domain (``docs/architecture.md``): the example of object k at step t has
attributes ``(dist[k,t], ang[k,t], action[t])`` and class ``"+"`` when
``dist[k,t+1] >= dist[k,t]``, else ``"-"``. It needs observations of k at both t and
t+1. ``action`` is a Categorical whose categories are the log's own action set
(:func:`action_set`): the paper's ``["left", "straight", "right"]`` for a log of the
paper's domain, any labels for another.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd

from ermtrace.geometry import distance_label
from ermtrace.learners._tabular import Column, Schema, is_nominal
from ermtrace.learners.encoded import EncodedData
from ermtrace.relation import Relation
from ermtrace.relation import examples as relation_examples

ROBOT_ATTRIBUTES: tuple[str, ...] = ("dist", "ang", "action")
ACTIONS: tuple[str, ...] = ("left", "straight", "right")
"""The paper's three actions, in the paper's order (the default action set)."""
LABELS: tuple[str, ...] = ("+", "-")
ACTION_DTYPE = pd.CategoricalDtype(list(ACTIONS), ordered=False)


def action_set(labels: Iterable[str]) -> tuple[str, ...]:
    """The action set of a log whose steps carry ``labels``, in a stable order.

    A log whose labels are all among the paper's three gets the paper's set, all three
    in the paper's order, even when a short log never took one of them: its learning
    sets, and every result, are the paper's whatever the log. Otherwise the paper's
    labels the log has come first in the paper's order, then the others sorted: the
    order never depends on which label the log happened to take first, so two logs with
    the same labels encode their actions alike (a nominal value's position is its code
    in the learners' arrays, and a tie between equal scores goes to the first value).
    """
    seen = {str(a) for a in labels}
    if seen <= set(ACTIONS):
        return ACTIONS
    return (*(a for a in ACTIONS if a in seen), *sorted(seen - set(ACTIONS)))


def robot_schema(actions: Sequence[str] = ACTIONS) -> Schema:
    """The learners' schema of the robot domain's attributes with the action set
    ``actions`` (what a fit on X infers)."""
    return Schema(
        (
            Column("dist", "continuous"),
            Column("ang", "continuous"),
            Column("action", "nominal", tuple(actions), True),
        ),
        True,
    )


#: The schema with the paper's three actions.
ROBOT_SCHEMA = robot_schema(ACTIONS)


def normalize_attributes(
    X: pd.DataFrame, categories: Mapping[str, Sequence[Any]] | None = None
) -> pd.DataFrame:
    """Return ``X`` with numeric columns as float64 and nominal columns as Categorical.

    ``categories`` fixes the categories of named nominal columns (a string column not
    named there gets its sorted distinct values). Which columns are nominal is the
    learners' rule (``ermtrace.learners._tabular.is_nominal``): a bool column becomes
    a Categorical with the categories ``[False, True]``, the value list a learner
    gives it when fitted on the frame directly.
    """
    categories = dict(categories or {})
    out = {}
    for name in X.columns:
        col = X[name]
        if isinstance(col.dtype, pd.CategoricalDtype):
            if name in categories and list(col.cat.categories) != list(categories[name]):
                col = col.astype(str).astype(pd.CategoricalDtype(list(categories[name])))
            out[name] = col
        elif pd.api.types.is_bool_dtype(col.dtype):
            out[name] = col.astype(pd.CategoricalDtype([False, True]))
        elif not is_nominal(col.dtype):
            out[name] = col.astype(np.float64)
        else:
            cats = categories.get(name)
            if cats is None:
                cats = sorted(pd.unique(col.dropna().astype(str)))
            out[name] = (
                col.astype(str).where(col.notna(), None).astype(pd.CategoricalDtype(list(cats)))
            )
    return pd.DataFrame(out, index=X.index)


def coerce_like(X: pd.DataFrame, like: pd.DataFrame) -> pd.DataFrame:
    """Select ``like``'s columns from ``X`` and give them ``like``'s dtypes.

    Used to bring a test set's attribute columns to a learning set's form (e.g. the
    ``action`` column becomes the same Categorical). Values outside a categorical
    column's categories become NaN (unseen values).
    """
    missing = [c for c in like.columns if c not in X.columns]
    if missing:
        raise ValueError(f"missing attribute column(s): {', '.join(map(str, missing))}")
    out = {}
    for name in like.columns:
        dtype = like[name].dtype
        col = X[name]
        if isinstance(dtype, pd.CategoricalDtype):
            if not (isinstance(col.dtype, pd.CategoricalDtype) and col.dtype == dtype):
                col = col.astype(str).where(col.notna(), None).astype(dtype)
        else:
            col = col.astype(dtype)
        out[name] = col.reset_index(drop=True)
    return pd.DataFrame(out)


class LearningSet:
    """One object's examples. Row order is the order of its steps.

    ``X`` is the attribute DataFrame; the engine works on :attr:`data`, the same rows
    encoded as arrays (:class:`~ermtrace.learners.encoded.EncodedData`), and on
    :attr:`codes`, the labels as indices into the collection's classes. Both are built
    once (by the constructors of :class:`LearningSets`, or on first use) and row
    subsets and concatenations carry them along, so slicing never re-encodes. A set
    built from arrays materialises ``X`` only when someone asks for it.
    """

    __slots__ = (
        "_X",
        "_codes",
        "_data",
        "_frame_from_data",
        "behaviour",
        "object_id",
        "steps",
        "y",
    )

    def __init__(
        self,
        object_id: str,
        X: pd.DataFrame | None,
        y: np.ndarray,
        steps: np.ndarray,
        behaviour: str | None = None,
        *,
        data: EncodedData | None = None,
        codes: tuple[tuple[Any, ...], np.ndarray] | None = None,
    ) -> None:
        if X is None and data is None:
            raise ValueError(f"learning set {object_id!r}: give X or its encoded data")
        n_x = len(X) if X is not None else len(data)  # type: ignore[arg-type]
        if n_x != len(y) or len(y) != len(steps) or (data is not None and len(data) != len(y)):
            raise ValueError(
                f"learning set {object_id!r}: X, y and steps differ in length "
                f"({n_x}, {len(y)}, {len(steps)})"
            )
        self.object_id = object_id
        self._X = X
        self.y = y
        self.steps = steps
        self.behaviour = behaviour
        self._data = data
        self._codes = codes
        # X can be rebuilt from the arrays exactly when they were made from float64 and
        # Categorical columns (EncodedData.to_frame gives those dtypes back)
        self._frame_from_data = X is None or _round_trips(X)

    @property
    def X(self) -> pd.DataFrame:
        """The attributes as a DataFrame (numeric continuous, categorical nominal)."""
        if self._X is None:
            self._X = self._data.to_frame()  # type: ignore[union-attr]
        return self._X

    @property
    def data(self) -> EncodedData | None:
        """The rows as arrays, when encoded (see :meth:`LearningSets.encoded`)."""
        return self._data

    def codes(self, classes: Sequence[Any]) -> np.ndarray:
        """Labels as positions in ``classes`` (kept after the first call)."""
        key = tuple(classes)
        if self._codes is not None and self._codes[0] == key:
            return self._codes[1]
        index = {c: k for k, c in enumerate(key)}
        try:
            codes = np.fromiter((index[v] for v in self.y), dtype=np.int64, count=len(self.y))
        except KeyError as exc:
            raise ValueError(
                f"label {exc.args[0]!r} is not one of the problem's classes {list(key)}"
            ) from None
        self._codes = (key, codes)
        return codes

    def _with_data(self, data: EncodedData) -> None:
        self._data = data

    def __len__(self) -> int:
        return len(self.y)

    def __reduce__(self):
        rebuildable = self._data is not None and self._frame_from_data
        X = None if rebuildable else self.X
        return (
            _rebuild_set,
            (self.object_id, X, self.y, self.steps, self.behaviour, self._data, self._codes),
        )

    def take(self, positions: np.ndarray) -> LearningSet:
        """The examples at the given positions (in that order)."""
        positions = np.asarray(positions, dtype=np.intp)
        data = self._data.take(positions) if self._data is not None else None
        X = None
        if data is None or not self._frame_from_data:
            X = self.X.iloc[positions].reset_index(drop=True)
        codes = None
        if self._codes is not None:
            codes = (self._codes[0], self._codes[1][positions])
        return LearningSet(
            self.object_id,
            X,
            self.y[positions],
            self.steps[positions],
            self.behaviour,
            data=data,
            codes=codes,
        )

    def upto(self, n_actions: int) -> LearningSet:
        """The examples with ``step < n_actions``."""
        return self.between(None, n_actions)

    def between(self, start: int | None, stop: int | None) -> LearningSet:
        """The examples with ``start <= step < stop`` (either bound may be None)."""
        mask = np.ones(len(self.steps), dtype=bool)
        if start is not None:
            mask &= self.steps >= start
        if stop is not None:
            mask &= self.steps < stop
        if mask.all():
            return self
        return self.take(np.flatnonzero(mask))

    def __repr__(self) -> str:
        columns = list(self._X.columns) if self._X is not None else list(self._data.schema.names)  # type: ignore[union-attr]
        return (
            f"LearningSet({self.object_id!r}, n={len(self)}, "
            f"columns={columns}, behaviour={self.behaviour!r})"
        )


def _columns(s: LearningSet) -> list[Any]:
    """A set's attribute column names without building its DataFrame."""
    return list(s._X.columns) if s._X is not None else list(s._data.schema.names)  # type: ignore[union-attr]


def _rebuild_set(object_id, X, y, steps, behaviour, data, codes) -> LearningSet:
    return LearningSet(object_id, X, y, steps, behaviour, data=data, codes=codes)


def _round_trips(X: pd.DataFrame) -> bool:
    """True when every column is float64 or Categorical (what ``to_frame`` rebuilds)."""
    return (
        isinstance(X.index, pd.RangeIndex)
        and X.index.start == 0
        and X.index.step == 1
        and all(
            X[c].dtype == np.float64 or isinstance(X[c].dtype, pd.CategoricalDtype)
            for c in X.columns
        )
    )


def frame_schema(X: pd.DataFrame) -> Schema:
    """The learners' schema of ``X`` read from its dtypes alone (no rows needed).

    The same kinds and value lists ``ermtrace.learners._tabular.infer_schema`` gives a
    fit on any rows of ``X``, except for plain string columns, whose values depend on
    the rows (they are marked not fixed, so the engine does not encode them).
    """
    columns: list[Column] = []
    for name in X.columns:
        dtype = X[name].dtype
        if isinstance(dtype, pd.CategoricalDtype):
            columns.append(Column(name, "nominal", tuple(dtype.categories), True))
        elif pd.api.types.is_bool_dtype(dtype):
            columns.append(Column(name, "nominal", (False, True), True))
        elif not is_nominal(dtype):
            columns.append(Column(name, "continuous"))
        else:
            columns.append(Column(name, "nominal", (), False))
    return Schema(tuple(columns), True)


class LearningSets(Mapping[str, LearningSet]):
    """Ordered mapping ``object_id -> LearningSet`` with the problem's classes.

    ``classes`` is the sorted label list of the whole collection (or given): slices
    made with :meth:`upto` keep it, so "uniform over the problem's classes" and the
    probability columns mean the same in every slice.
    """

    __slots__ = ("_index", "_schema", "classes", "sets")

    def __init__(
        self,
        sets: Iterable[LearningSet] | Mapping[str, LearningSet],
        classes: Sequence[Any] | None = None,
    ) -> None:
        items = tuple(sets.values()) if isinstance(sets, Mapping) else tuple(sets)
        index: dict[str, int] = {}
        for pos, s in enumerate(items):
            if s.object_id in index:
                raise ValueError(f"duplicate object id {s.object_id!r}")
            index[s.object_id] = pos
        if items:
            cols = _columns(items[0])
            for s in items[1:]:
                if _columns(s) != cols:
                    raise ValueError(
                        f"learning set {s.object_id!r} has columns {_columns(s)}, expected {cols}"
                    )
        if classes is None:
            labels = [s.y for s in items if len(s)]
            classes = sorted(pd.unique(np.concatenate(labels))) if labels else []
        self.sets: tuple[LearningSet, ...] = items
        self.classes: tuple[Any, ...] = tuple(classes)
        self._index: dict[str, int] = index
        self._schema: Schema | None = None

    # the encoded form the engine works on
    @property
    def schema(self) -> Schema | None:
        """The learners' schema of the attribute columns (None without objects)."""
        if self._schema is None and self.sets:
            first = self.sets[0]
            self._schema = first.data.schema if first.data is not None else frame_schema(first.X)
        return self._schema

    def encodable(self) -> bool:
        """True when the sets can be encoded once for every fit (:meth:`encode`).

        That needs nominal value lists fixed by the dtypes (Categorical or bool
        columns, not plain strings) and sorted classes (the learners' class codes are
        positions in the sorted class list).
        """
        schema = self.schema
        if schema is None or not all(c.fixed_values for c in schema.columns):
            return False
        try:
            return list(self.classes) == sorted(self.classes)
        except TypeError:
            return False

    def encode(self) -> bool:
        """Give every set its arrays and class codes, once (validating its values: an
        infinite attribute raises ``ValueError`` naming the set, row and column; NaN
        is a missing value). False when not :meth:`encodable` (the engine then works
        on the DataFrames)."""
        if not self.encodable():
            return False
        schema = self.schema
        for s in self.sets:
            if s.data is None:
                try:
                    data = (
                        EncodedData.from_frame(s.X, schema) if len(s) else EncodedData.empty(schema)  # type: ignore[arg-type]
                    )
                except ValueError as exc:
                    raise ValueError(f"learning set {s.object_id!r}: {exc}") from None
                s._with_data(data)
            elif s.data.schema != schema:
                raise ValueError(f"learning set {s.object_id!r} is encoded on another schema")
            s.codes(self.classes)
        return True

    def _derived(self, sets: Iterable[LearningSet]) -> LearningSets:
        out = LearningSets(sets, self.classes)
        out._schema = self._schema
        return out

    # Mapping protocol
    def __getitem__(self, object_id: str) -> LearningSet:
        return self.sets[self._index[object_id]]

    def __iter__(self) -> Iterator[str]:
        return (s.object_id for s in self.sets)

    def __len__(self) -> int:
        return len(self.sets)

    def __repr__(self) -> str:
        sizes = ", ".join(f"{s.object_id}:{len(s)}" for s in self.sets)
        return f"LearningSets([{sizes}], classes={list(self.classes)})"

    def __reduce__(self):
        return (LearningSets, (self.sets, self.classes))

    @property
    def actions(self) -> tuple[Any, ...] | None:
        """The values of the ``action`` attribute (the log's action set, in its code
        order), or None when the sets have no nominal ``action`` column."""
        schema = self.schema
        if schema is None:
            return None
        col = next((c for c in schema.columns if c.name == "action"), None)
        if col is None or col.kind != "nominal" or not col.fixed_values:
            return None
        return tuple(col.values)

    @property
    def ids(self) -> list[str]:
        return [s.object_id for s in self.sets]

    @property
    def columns(self) -> list[str]:
        return _columns(self.sets[0]) if self.sets else []

    def sizes(self) -> dict[str, int]:
        return {s.object_id: len(s) for s in self.sets}

    def n_actions(self) -> int:
        """Number of action steps covered: ``max(step) + 1`` over all examples (0 if none)."""
        steps = [s.steps.max() for s in self.sets if len(s)]
        return int(max(steps)) + 1 if steps else 0

    def upto(self, n_actions: int) -> LearningSets:
        """Examples with ``step < n_actions``. Objects with no example yet stay, empty."""
        return self._derived(s.upto(n_actions) for s in self.sets)

    def between(self, start: int | None, stop: int | None) -> LearningSets:
        """Examples with ``start <= step < stop``."""
        return self._derived(s.between(start, stop) for s in self.sets)

    def subset(self, ids: Iterable[str]) -> LearningSets:
        return self._derived(self[i] for i in ids)

    def behaviours(self) -> dict[str, str | None]:
        return {s.object_id: s.behaviour for s in self.sets}

    def has_behaviours(self) -> bool:
        return any(s.behaviour is not None for s in self.sets)

    def concat(self, ids: Sequence[str], object_id: str | None = None) -> LearningSet:
        """One learning set: the examples of ``ids`` concatenated in that order."""
        parts = [self[i] for i in ids]
        if object_id is None:
            object_id = ids[0] if len(ids) == 1 else "M(" + ",".join(ids) + ")"
        return concat_sets(parts, object_id)

    # constructors
    @classmethod
    def from_observations(
        cls,
        obs: pd.DataFrame,
        exclude_interrupted: bool = False,
        behaviours: Mapping[str, str] | None = None,
        relation: Relation | None = None,
        positions: pd.DataFrame | None = None,
        actions: Sequence[str] | None = None,
    ) -> LearningSets:
        """Learning sets from the observations table (``step, object, dist, ang, action``
        and optional ``behaviour``, ``interrupted``).

        Objects keep the order of their first appearance. An example needs rows of the
        object at t and t+1; steps flagged ``interrupted`` are dropped when
        ``exclude_interrupted``. ``behaviours`` overrides the table's column.
        ``relation`` (default the paper's, ``ermtrace.relation.DIST``) chooses the
        features and the class; ``positions`` (``step, object, x, y, t``: the objects'
        own world positions at the step starts) feeds the relations that need them.
        ``actions`` fixes the action set (a label outside it is an error); by default
        it is the table's own (:func:`action_set`).
        """
        if relation is not None and not relation.is_paper:
            return cls._from_relation(
                obs, exclude_interrupted, behaviours, relation, positions, actions
            )
        required = ["step", "object", "dist", "ang", "action"]
        missing = [c for c in required if c not in obs.columns]
        if missing:
            raise ValueError(f"observations table lacks column(s): {', '.join(missing)}")
        df = obs.reset_index(drop=True)
        # each object's rows by one sort (by object code, then step; stable), not a scan
        # of the whole table per object: 10^5 objects would take hours
        codes, objects = pd.factorize(df["object"].astype(str), sort=False)
        step = df["step"].to_numpy(dtype=np.int64)
        order = np.lexsort((step, codes))
        bounds = np.concatenate([[0], np.cumsum(np.bincount(codes, minlength=len(objects)))])
        dist = df["dist"].to_numpy(dtype=np.float64)
        ang = df["ang"].to_numpy(dtype=np.float64)
        action = df["action"].astype(str).to_numpy()
        interrupted = (
            df["interrupted"].fillna(False).to_numpy(dtype=bool)
            if "interrupted" in df.columns
            else np.zeros(len(df), dtype=bool)
        )
        beh_col = df["behaviour"] if "behaviour" in df.columns else None
        if df["action"].isna().any() or "" in (seen := set(pd.unique(action))):
            raise ValueError("an observation row has no action label")
        acts = action_set(seen) if actions is None else tuple(str(a) for a in actions)
        bad = seen - set(acts)
        if bad:
            raise ValueError(f"unknown action(s) {sorted(bad)}; expected {list(acts)}")
        schema = ROBOT_SCHEMA if acts == ACTIONS else robot_schema(acts)
        action_codes = pd.Categorical(action, categories=list(acts)).codes.astype(np.int64)
        sets = []
        for k, obj in enumerate(objects):
            rows = order[bounds[k] : bounds[k + 1]]
            s = step[rows]
            if len(s) > 1 and np.any(np.diff(s) == 0):
                raise ValueError(f"object {obj!r} has more than one row for a step")
            nxt = np.flatnonzero(np.diff(s) == 1)  # positions p with a row at s[p] + 1
            cur, after = rows[nxt], rows[nxt + 1]
            keep = ~interrupted[cur] if exclude_interrupted else np.ones(len(cur), dtype=bool)
            cur, after = cur[keep], after[keep]
            used = np.concatenate([cur, after])
            bad_rows = used[~(np.isfinite(dist[used]) & np.isfinite(ang[used]))]
            if len(bad_rows):
                raise ValueError(
                    f"object {obj!r} has a missing or non-finite dist/ang at step "
                    f"{int(step[bad_rows].min())}"
                )
            data = EncodedData(
                schema,
                np.ascontiguousarray(np.column_stack([dist[cur], ang[cur]])),
                np.ascontiguousarray(action_codes[cur, None]),
            )
            y = distance_label(dist[cur], dist[after])
            codes = (LABELS, np.where(y == LABELS[0], 0, 1).astype(np.int64))
            beh = None
            if behaviours is not None and obj in behaviours:
                beh = str(behaviours[obj])
            elif beh_col is not None:
                vals = beh_col.iloc[rows].dropna()
                beh = str(vals.iloc[0]) if len(vals) else None
            sets.append(
                LearningSet(
                    str(obj), None, y, step[cur].astype(np.int64), beh, data=data, codes=codes
                )
            )
        out = cls(sets, classes=list(LABELS))
        out._schema = schema
        return out

    @classmethod
    def _from_relation(
        cls,
        obs: pd.DataFrame,
        exclude_interrupted: bool,
        behaviours: Mapping[str, str] | None,
        relation: Relation,
        positions: pd.DataFrame | None,
        actions: Sequence[str] | None = None,
    ) -> LearningSets:
        """Learning sets of any relation (``ermtrace.relation.examples``): its features
        as continuous columns, then ``action`` (the same Categorical as the paper's)."""
        missing = [c for c in ("step", "object", "dist", "ang", "action") if c not in obs.columns]
        if missing:
            raise ValueError(f"observations table lacks column(s): {', '.join(missing)}")
        if obs["action"].isna().any() or "" in (seen := set(pd.unique(obs["action"].astype(str)))):
            raise ValueError("an observation row has no action label")
        acts_set = action_set(seen) if actions is None else tuple(str(a) for a in actions)
        bad = seen - set(acts_set)
        if bad:
            raise ValueError(f"unknown action(s) {sorted(bad)}; expected {list(acts_set)}")
        table = relation_examples(relation, obs, positions)
        if exclude_interrupted and "interrupted" in table.columns:
            table = table[~table["interrupted"].fillna(False).to_numpy(dtype=bool)]
        schema = Schema(
            (
                *(Column(f, "continuous") for f in relation.features),
                Column("action", "nominal", acts_set, True),
            ),
            True,
        )
        classes = relation.classes
        class_index = {c: k for k, c in enumerate(classes)}
        obj_col = table["object"].to_numpy(dtype=object)
        cont = table[list(relation.features)].to_numpy(dtype=np.float64).reshape(len(table), -1)
        acts = pd.Categorical(table["action"], categories=list(acts_set)).codes.astype(np.int64)
        labels = table["label"].to_numpy(dtype=object)
        steps = table["step"].to_numpy(dtype=np.int64)
        beh_col = table["behaviour"] if "behaviour" in table.columns else None
        sets = []
        order = pd.unique(obs["object"].astype(str))
        for obj in order:
            rows = np.flatnonzero(obj_col == obj)
            data = EncodedData(
                schema,
                np.ascontiguousarray(cont[rows]),
                np.ascontiguousarray(acts[rows, None]),
            )
            y = labels[rows]
            codes = (classes, np.fromiter((class_index[v] for v in y), np.int64, len(y)))
            beh = None
            if behaviours is not None and obj in behaviours:
                beh = str(behaviours[obj])
            elif beh_col is not None:
                vals = beh_col.iloc[rows].dropna()
                beh = str(vals.iloc[0]) if len(vals) else None
            elif "behaviour" in obs.columns:
                vals = obs.loc[obs["object"].astype(str) == obj, "behaviour"].dropna()
                beh = str(vals.iloc[0]) if len(vals) else None
            sets.append(LearningSet(str(obj), None, y, steps[rows], beh, data=data, codes=codes))
        out = cls(sets, classes=list(classes))
        out._schema = schema
        return out

    @classmethod
    def from_table(
        cls,
        table: pd.DataFrame,
        object_column: str = "object",
        label_column: str = "label",
        attributes: Sequence[str] | None = None,
        step_column: str | None = "step",
        behaviour_column: str | None = "behaviour",
    ) -> LearningSets:
        """Learning sets from a table with an object column, attributes and labels.

        ``attributes`` defaults to every other column except ``step_column`` and
        ``behaviour_column`` when present. Without a step column, an example's step is
        its position within its object. String columns become Categoricals whose
        categories are the sorted values of the whole table, so every subset encodes
        the same way.
        """
        for col in (object_column, label_column):
            if col not in table.columns:
                raise ValueError(
                    f"no column {col!r} (columns: {', '.join(map(str, table.columns))})"
                )
        df = table.reset_index(drop=True)
        has_step = step_column is not None and step_column in df.columns
        has_beh = behaviour_column is not None and behaviour_column in df.columns
        if attributes is None:
            skip = {object_column, label_column}
            if step_column is not None and has_step:
                skip.add(step_column)
            if behaviour_column is not None and has_beh:
                skip.add(behaviour_column)
            attributes = [c for c in df.columns if c not in skip]
        else:
            attributes = list(attributes)
            missing = [c for c in attributes if c not in df.columns]
            if missing:
                raise ValueError(f"no attribute column(s) {', '.join(map(str, missing))}")
        if not attributes:
            raise ValueError("no attribute columns")
        if df[label_column].isna().any():
            raise ValueError(f"column {label_column!r} has missing labels")
        X_all = normalize_attributes(df[attributes])
        obj_col = df[object_column].astype(str).to_numpy()
        y_all = df[label_column].to_numpy(dtype=object)
        steps_all = df[step_column].to_numpy(dtype=np.int64) if has_step else None
        sets = []
        for obj in pd.unique(obj_col):
            rows = np.flatnonzero(obj_col == obj)
            if steps_all is not None:
                rows = rows[np.argsort(steps_all[rows], kind="stable")]
                steps = steps_all[rows]
            else:
                steps = np.arange(len(rows), dtype=np.int64)
            beh = None
            if has_beh:
                vals = df[behaviour_column].iloc[rows].dropna()
                beh = str(vals.iloc[0]) if len(vals) else None
            sets.append(
                LearningSet(
                    str(obj), X_all.iloc[rows].reset_index(drop=True), y_all[rows], steps, beh
                )
            )
        return cls(sets)

    @classmethod
    def from_arrays(
        cls,
        X: pd.DataFrame,
        y: np.ndarray,
        groups: np.ndarray,
        classes: Sequence[Any] | None = None,
    ) -> LearningSets:
        """Learning sets from aligned ``X`` (DataFrame), ``y`` (its dtype kept) and group
        ids (as str); groups keep the order of first appearance."""
        X = X.reset_index(drop=True)
        y = np.asarray(y)
        g = np.asarray([str(v) for v in groups], dtype=object)
        sets = []
        for obj in pd.unique(g):
            rows = np.flatnonzero(g == obj)
            sets.append(
                LearningSet(
                    str(obj),
                    X.iloc[rows].reset_index(drop=True),
                    y[rows],
                    np.arange(len(rows), dtype=np.int64),
                )
            )
        return cls(sets, classes=classes)


def concat_sets(parts: Sequence[LearningSet], object_id: str) -> LearningSet:
    """Concatenate learning sets in the given order (behaviour kept when all agree).

    Encoded parts give an encoded result (arrays concatenated, no DataFrame built)."""
    if len(parts) == 1:
        p = parts[0]
        return LearningSet(object_id, p._X, p.y, p.steps, p.behaviour, data=p._data, codes=p._codes)
    y = np.concatenate([p.y for p in parts]).astype(object)
    steps = np.concatenate([p.steps for p in parts]).astype(np.int64)
    behs = {p.behaviour for p in parts}
    beh = behs.pop() if len(behs) == 1 else None
    datas = [p.data for p in parts if p.data is not None]
    codes = None
    part_codes = [p._codes for p in parts if p._codes is not None]
    keys = {c[0] for c in part_codes}
    if len(part_codes) == len(parts) and len(keys) == 1:
        codes = (keys.pop(), np.concatenate([c[1] for c in part_codes]))
    if len(datas) == len(parts) and all(p._frame_from_data for p in parts):
        return LearningSet(
            object_id, None, y, steps, beh, data=EncodedData.concat(datas), codes=codes
        )
    X = pd.concat([p.X for p in parts], ignore_index=True)
    return LearningSet(object_id, X, y, steps, beh, codes=codes)
