"""Which topics and frames carry the robot, the objects and the actions.

A :class:`LogMapping` is built from CLI options, from a TOML file (``--map lab.toml``,
same keys as the options with ``-`` written ``_``), or both (options win). The
defaults are simgen's names, so simgen's logs need no configuration.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from ermtrace.errors import InputError
from ermtrace.ingest.actionbins import ActionBins, parse_bins
from ermtrace.parsing import loads_json, loads_toml, read_text, read_toml
from ermtrace.relation import Relation, relation_from_table

ROBOT = "robot"
DEFAULT_ROBOT_TOPIC = "/robot/pose"
DEFAULT_OBJECTS = ("/objects/*/pose",)
DEFAULT_ACTION_TOPIC = "/robot/action"
DEFAULT_CMD_VEL_TOPIC = "/robot/cmd_vel"
DEFAULT_BUMPER_TOPIC = "/robot/bumper"
DEFAULT_TF_TOPICS = ("/tf", "/tf_static")
METADATA_TOPIC = "/simgen/metadata"
ACTIONS = ("left", "straight", "right")
"""The paper's actions: what simgen logs and the default cmd_vel discretisation give."""


class MappingError(InputError):
    """A mapping that does not fit (its file, its options, or the log): every problem."""

    def __init__(self, path: str | Path | None, problems: list[str] | tuple[str, ...]) -> None:
        self.problems = list(problems)
        super().__init__(path, _join(self.problems))


MAX_SECONDS = 86_400.0
"""Largest max_age / step_period accepted (a day); larger values are typos, not intent."""
MAX_DEAD_BAND = 100.0
"""Largest cmd_vel dead band accepted (rad/s)."""


@dataclass(frozen=True)
class LogMapping:
    """How to read a log's content; every field has a default that fits simgen.

    ``None`` for a topic field means "use the default name if the log has it".
    ``actions`` optionally renames or merges a log's own action labels
    (``forward = "straight"``; labels it does not name are used as they are);
    ``action_bins`` discretises velocity commands into named actions (None: the
    paper's three, with ``dead_band``);
    ``array_names`` names the elements of an array topic without ids
    (``geometry_msgs/PoseArray``) in order (``"/mocap/poses" = ["box1", "box2"]``);
    ``problems`` holds what was wrong with a leniently built mapping (see
    :func:`build_mapping`), so one run can report every problem at once.
    """

    robot_topic: str | None = None
    objects: tuple[str, ...] | dict[str, str] | None = None
    array_names: dict[str, tuple[str, ...]] = field(default_factory=dict)
    robot_frame: str | None = None
    object_frames: tuple[str, ...] | None = None
    world_frame: str | None = None
    tf_topics: tuple[str, ...] | None = None
    action_topic: str | None = None
    action_field: str = "data"
    cmd_vel_topic: str | None = None
    dead_band: float = 0.05
    cmd_vel_steps: str = "change"
    step_period: float | None = None
    step_tolerance: float | None = None
    min_step: float | None = None
    bumper_topic: str | None = None
    bumper_field: str = "data"
    renames: dict[str, str] = field(default_factory=dict)
    actions: dict[str, str] = field(default_factory=dict)
    action_bins: ActionBins | None = None
    behaviours: dict[str, str] = field(default_factory=dict)
    behaviours_file: str | None = None
    max_age: float = 0.2
    stamp: str = "header"
    relation: Relation | None = None
    """A ``[relation]`` table: what each example learns (docs/relations.md); None:
    the analysis' own (``--relation``, default the paper's)."""
    problems: tuple[str, ...] = field(default=(), compare=False)

    def __post_init__(self) -> None:
        if self.problems:
            return  # a lenient build already checked the values and recorded what was wrong
        found = value_problems({f.name: getattr(self, f.name) for f in fields(self)})
        if found:
            raise InputError(None, "; ".join(found))

    @property
    def step_tolerance_s(self) -> float | None:
        """How far (s) a run of one action may be from a whole number of ``step_period``s."""
        if self.step_period is None:
            return None
        return self.step_tolerance if self.step_tolerance is not None else self.step_period / 4

    @property
    def min_step_s(self) -> float:
        """Steps shorter than this (s) are merged into the step before them."""
        if self.min_step is not None:
            return self.min_step
        return self.step_period / 2 if self.step_period is not None else 0.0

    def action_label(self, raw: str) -> str | None:
        """The action for a log's label: its ``[actions]`` rename, else the label itself
        (stripped, lower-cased); ``None`` for an empty label."""
        label = raw.strip().lower()
        mapped = self.actions.get(label)
        if mapped is not None:
            return mapped
        return label or None

    @property
    def bins(self) -> ActionBins:
        """The cmd_vel discretisation: ``action_bins``, else the paper's three."""
        return self.action_bins or ActionBins.default(self.dead_band)

    @property
    def uses_tf(self) -> bool:
        """True when poses come from tf (a robot frame or object frames were named)."""
        return self.robot_frame is not None or self.object_frames is not None

    def display_name(self, raw: str) -> str:
        """The object id used downstream: the rename if one is given."""
        return self.renames.get(raw, raw)

    def all_behaviours(self) -> dict[str, str]:
        """Labels from ``behaviours_file`` overlaid by inline ``behaviours``."""
        out: dict[str, str] = {}
        if self.behaviours_file:
            out.update(read_behaviours_file(self.behaviours_file))
        out.update(self.behaviours)
        return out

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready view (for reports and ``inspect``)."""
        out: dict[str, Any] = {}
        for f in fields(self):
            if f.name == "problems" or (f.name == "relation" and self.relation is None):
                continue
            v = getattr(self, f.name)
            if isinstance(v, (Relation, ActionBins)):
                v = v.to_dict()
            if isinstance(v, dict):
                v = {k: list(x) if isinstance(x, tuple) else x for k, x in v.items()}
            out[f.name] = list(v) if isinstance(v, tuple) else v
        return out


def value_problems(values: dict[str, Any]) -> list[str]:
    """Every out-of-range value among ``values`` (field name -> value), as messages."""
    out = []

    def positive(key: str, allow_zero: bool = False) -> None:
        v = values.get(key)
        if v is None and key not in ("dead_band", "max_age"):
            return
        # finite and at most a day (100 rad/s for the dead band): an infinite max_age or
        # step_period would overflow the nanosecond arithmetic instead of meaning "no limit"
        top = MAX_DEAD_BAND if key == "dead_band" else MAX_SECONDS
        ok = v is not None and (v >= 0 if allow_zero else v > 0) and v <= top
        if not ok:
            low = "[0" if allow_zero else "(0"
            unit = " rad/s" if key == "dead_band" else " seconds"
            out.append(f"{key} must be in {low}, {top:g}]{unit}, got {v}")

    if "dead_band" in values:
        positive("dead_band", allow_zero=True)
    if "max_age" in values:
        positive("max_age")
    for key in ("step_period", "step_tolerance"):
        positive(key)
    if values.get("min_step") is not None:
        positive("min_step", allow_zero=True)
    if values.get("cmd_vel_steps", "change") not in ("change", "message"):
        out.append(f"cmd_vel_steps must be 'change' or 'message', got {values['cmd_vel_steps']!r}")
    if values.get("stamp", "header") not in ("header", "log"):
        out.append(f"stamp must be 'header' or 'log', got {values['stamp']!r}")
    for key in ("action_field", "bumper_field"):
        name = values.get(key, "data")
        if not isinstance(name, str) or not all(p.isidentifier() for p in name.split(".")):
            out.append(f"{key} must be a field name (a.b for a nested one), got {name!r}")
    for label, action in (values.get("actions") or {}).items():
        if not _is_label(action) or not _is_label(label):
            out.append(f"[actions] {label} = {action!r}: labels and actions must be non-empty")
    return out


def _is_label(name: Any) -> bool:
    return isinstance(name, str) and bool(name.strip())


_LIST_KEYS = {"object_frames", "tf_topics"}
_FLOAT_KEYS = {"dead_band", "max_age", "step_period", "step_tolerance", "min_step"}
_STR_KEYS = {
    "robot_topic",
    "robot_frame",
    "world_frame",
    "action_topic",
    "action_field",
    "cmd_vel_topic",
    "cmd_vel_steps",
    "bumper_topic",
    "bumper_field",
    "behaviours_file",
    "stamp",
}


def mapping_from_dict(
    data: dict[str, Any], source: str | Path | None = None, lenient: bool = False
) -> LogMapping:
    """Build a LogMapping from TOML-like data, rejecting unknown keys, wrong types and values.

    Every problem is collected: strict (the default) raises one :class:`InputError`
    naming them all; ``lenient`` drops the bad keys and keeps the messages in
    ``LogMapping.problems`` so that a later stage can add its own before reporting.
    """
    kwargs, problems = _parse(data, source)
    if problems and not lenient:
        raise MappingError(source, problems)
    if problems:
        where = f"{source}: " if source is not None else ""
        kwargs["problems"] = tuple(where + p for p in problems)
    return LogMapping(**kwargs)


def _parse(data: dict[str, Any], source: str | Path | None) -> tuple[dict[str, Any], list[str]]:
    """The valid keys of ``data`` as LogMapping arguments, and a message per invalid one."""
    known = {f.name for f in fields(LogMapping)} - {"problems"}
    kwargs: dict[str, Any] = {}
    problems: list[str] = []
    for key, value in data.items():
        k = key.replace("-", "_")
        if k == "behaviours" and isinstance(value, str):
            k = "behaviours_file"
        if k not in known:
            problems.append(f"unknown mapping key {key!r} (known: {', '.join(sorted(known))})")
            continue
        if k == "relation":
            try:
                kwargs[k] = relation_from_table(value, source)
            except InputError as exc:
                problems.append(f"[relation]: {exc.message}")
            continue
        if k == "action_bins":
            bins, bad = parse_bins(value)
            problems += bad
            if bins is not None:
                kwargs[k] = bins
            continue
        try:
            kwargs[k] = _coerce(k, value)
        except (TypeError, ValueError) as exc:
            problems.append(f"mapping key {key!r}: {exc}")
    for k in list(kwargs):
        bad = value_problems({k: kwargs[k]})
        if bad:
            problems += bad
            if k == "actions":  # keep the labels that are fine
                kwargs[k] = {a: v for a, v in kwargs[k].items() if _is_label(v) and _is_label(a)}
            else:
                del kwargs[k]
    if source is not None and "behaviours_file" in kwargs:
        bf = Path(kwargs["behaviours_file"])
        if not bf.is_absolute():
            kwargs["behaviours_file"] = str(Path(source).parent / bf)
    return kwargs, problems


def _join(problems: list[str] | tuple[str, ...]) -> str:
    if len(problems) == 1:
        return problems[0]
    return f"{len(problems)} problems: " + "; ".join(problems)


def _coerce(key: str, value: Any) -> Any:
    if key == "objects" and isinstance(value, dict):
        return {str(k): _str(v) for k, v in value.items()}
    if key == "objects" or key in _LIST_KEYS:
        items = [value] if isinstance(value, str) else list(value)
        # "a,b" and ["a", "b"] alike (topic names and frames never contain commas)
        return tuple(p.strip() for v in items for p in _str(v).split(",") if p.strip())
    if key == "array_names":
        if not isinstance(value, dict):
            raise TypeError('expected a table of "topic" = ["name", ...]')
        out = {}
        for topic, names in value.items():
            if isinstance(names, str) or not isinstance(names, list | tuple):
                raise TypeError(f"array_names {topic!r}: expected a list of names, got {names!r}")
            out[str(topic)] = tuple(_str(n).strip() for n in names)
        return out
    if key in ("renames", "behaviours"):
        if not isinstance(value, dict):
            raise TypeError("expected a table of name = value")
        return {str(k): _str(v) for k, v in value.items()}
    if key == "actions":
        return _renames(value)
    if key in _FLOAT_KEYS:
        if isinstance(value, bool):
            raise TypeError("expected a number")
        return float(value)
    if key in _STR_KEYS:
        return _str(value)
    return value


def _renames(value: Any) -> dict[str, str]:
    """``[actions]``: ``label = "action"`` renames a label, ``action = ["a", "b"]`` merges
    several labels into one action; both read as ``{label: action}``."""
    if not isinstance(value, dict):
        raise TypeError('expected a table of label = "action" or action = ["label", ...]')
    out: dict[str, str] = {}
    clashes: list[str] = []
    for k, v in value.items():
        key = str(k).strip().lower()
        if isinstance(v, list):
            pairs = [(_str(x).strip().lower(), key) for x in v]
        else:
            pairs = [(key, _str(v).strip().lower())]
        for label, action in pairs:
            if label in out and out[label] != action:
                clashes.append(f"{label!r} -> {out[label]!r} and {action!r}")
            out[label] = action
    if clashes:
        raise ValueError("[actions] maps a label to two actions: " + "; ".join(clashes))
    return out


def _str(v: Any) -> str:
    if not isinstance(v, str):
        raise TypeError(f"expected a string, got {v!r}")
    return v


def load_mapping_file(path: str | Path, lenient: bool = False) -> LogMapping:
    """Read ``--map FILE`` (TOML)."""
    p = Path(path)
    return mapping_from_dict(read_toml(p, "mapping file"), p, lenient=lenient)


def build_mapping(
    map_file: str | Path | None = None, lenient: bool = False, **options: Any
) -> LogMapping:
    """LogMapping from an optional file overlaid by the options that were given (not None).

    ``lenient``: problems of the file and the options are kept in ``problems`` instead
    of raised, so ``load`` reports them together with those found against the log.
    """
    base = load_mapping_file(map_file, lenient=lenient) if map_file else LogMapping()
    given = {k: v for k, v in options.items() if v is not None and v != () and v != {}}
    if not given:
        return base
    keep, bad = _parse(given, None)
    problems = base.problems + tuple(bad)
    if problems and not lenient:
        raise MappingError(None, problems)
    return replace(base, **keep, problems=problems)


def read_behaviours_file(path: str | Path) -> dict[str, str]:
    """Object → class from TOML/JSON (a table) or CSV (columns ``object, behaviour``)."""
    p = Path(path)
    text = read_text(p, "behaviour labels file")
    suffix = p.suffix.lower()
    try:
        if suffix == ".json":
            data = loads_json(text, p, "behaviour labels file")
        elif suffix == ".toml":
            data = loads_toml(text, p, "behaviour labels file")
            data = data.get("behaviours", data)
        elif suffix not in (".csv", ".txt", ""):
            raise ValueError(f"unknown file type {suffix!r} (give .toml, .json or .csv)")
        else:
            rows = list(csv.DictReader(text.splitlines()))
            if rows and not {"object", "behaviour"} <= set(rows[0]):
                raise ValueError("CSV needs columns 'object' and 'behaviour'")
            data = {r["object"]: r["behaviour"] for r in rows}
    except ValueError as exc:
        raise InputError(p, f"invalid behaviour labels: {exc}") from None
    if not isinstance(data, dict) or not all(isinstance(v, str) for v in data.values()):
        raise InputError(p, "behaviour labels must map object names to class names")
    return {str(k): v for k, v in data.items()}
