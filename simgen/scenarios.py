"""Scenarios: which objects share the arena with the learning robot.

The paper's five (1B, 2B, 4B, 4B4R, 4B8R: boxes and faster mobile robots, each also
with its robots at another speed, ``4B4R-s3``), any
`--boxes N --robots M` mix, and TOML scenario files for worlds the paper never tried
(robots of several speeds, cylinders, light balls that roll when pushed).
"""

from __future__ import annotations

import math
import re
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from ermtrace.errors import InputError
from ermtrace.parsing import read_toml
from simgen.arena import ArenaParams
from simgen.bodies import OBJECT_KINDS, OBJECT_PARAMS, RobotParams, footprint_radius
from simgen.controller import ACTIONS, ExtraAction
from simgen.observe import MAX_RANGE, FieldOfView

MOBILE_SPEED_FACTOR = 12.0
"""Other mobile robots move this many times faster than the learner (paper: "substantially
faster"): 12, from the study in docs/robot-study.md; 3 before it, which the worlds
``4B4R-s3`` and ``4B8R-s3`` keep (`SPEED_SUFFIX`)."""
SHADOW_SPEED_FACTOR = 3.0
"""A shadow robot's top speed as a multiple of the learner's (4B4C's, not the mobile robots')."""
SPEED_RANGE = (0.0, 20.0)
"""A robot's speed factor lies in (lo, hi]."""
SPEED_SUFFIX = "-s"
"""``4B4R-s3``: a named world with its mobile robots at 3x the learner's speeds."""

KINDS = (*OBJECT_KINDS, "robot")
DEFAULT_BEHAVIOUR = {"box": "static", "cylinder": "static", "ball": "rolling", "robot": "moving"}
DRIVES = ("random", "foresight", "shadow")
"""How a robot object moves: random actions reacting with the bumper only (the paper's
mobile robots), random actions drawn among those `simgen.foresight` finds safe (like
the learner), or shadowing the learner (`simgen.controller.ShadowController`)."""
DRIVE_BEHAVIOUR = {"random": "moving", "foresight": "moving", "shadow": "shadowing"}
DRIVE_PREFIX = {"random": "mobile", "foresight": "mobile", "shadow": "shadow"}
MAX_OBJECTS = 1000
"""Most objects besides the learner (300 fit in a 6 m arena, 1,000 in an 8 m one)."""
ARENA_SIZES = (0.5, 50.0)  # m: the range of square sides an arena may have
PLACEMENT_GAP = 0.04  # m of free floor kept between initial footprints
MAX_FILL = 0.4  # at most this share of the floor covered by footprints plus gaps

MOTION_KEYS: dict[str, tuple[float, float, str]] = {
    "action_duration": (0.0, 10.0, "s"),
    "turn_rate": (0.0, 2000.0, "°/s"),
    "backup_length": (0.0, 1.0, "m"),
    "avoid_turn": (0.0, 360.0, "°"),
    "bumper_half_angle": (0.0, 90.0, "°"),
}
"""A mobile robot's motion settings a scenario file may give (range (lo, hi], unit);
unset, each follows from the learner's parameters and the speed factor
(`ObjectSpec.params`). docs/simgen.md, "Mobile robots' motion"."""

WALL_CONTACTS = ("bumper", "slide")
"""What a mobile robot does when its bumper touches a wall: the manoeuvre (back up and
turn, as on any front contact), or nothing (it keeps its action and slides along)."""

_NAME = re.compile(r"^[a-z][a-z0-9_]{0,31}$")
_BEHAVIOUR = re.compile(r"^[A-Za-z0-9_.-]{1,40}$")


@dataclass(frozen=True)
class ObjectSpec:
    """One object besides the learner: its id, kind, ground-truth class and speed factor."""

    name: str
    kind: str
    behaviour: str
    speed: float = 1.0  # robots only: multiple of the learner's speeds
    drive: str = "random"  # robots only: one of DRIVES
    motion: tuple[tuple[str, float], ...] = ()  # robots only: MOTION_KEYS settings given
    collide_robots: bool = True  # robots only: False = passes through other such robots
    walls: str = "bumper"  # robots only: one of WALL_CONTACTS

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        del d["motion"], d["collide_robots"], d["walls"]
        if self.kind != "robot":
            del d["speed"], d["drive"]
        # Only the settings given, so the paper's scenarios' metadata stays as it was.
        if self.motion:
            d["motion"] = dict(self.motion)
        if not self.collide_robots:
            d["collide_robots"] = False
        if self.walls != "bumper":
            d["walls"] = self.walls
        return d

    def params(self, learner: RobotParams) -> RobotParams:
        """This robot's parameters: the learner's scaled by `speed`, then the motion
        settings given (lengths and angles become durations at the scaled speeds)."""
        p = learner.scaled(self.speed)
        m = dict(self.motion)
        changes: dict[str, float] = {}
        if "action_duration" in m:
            changes["action_duration"] = m["action_duration"]
        if "turn_rate" in m:
            changes["turn_rate"] = math.radians(m["turn_rate"])
        if "backup_length" in m:
            changes["backup_duration"] = m["backup_length"] / p.backup_speed
        if "avoid_turn" in m:
            changes["avoid_turn_duration"] = math.radians(m["avoid_turn"]) / p.avoid_turn_rate
        if "bumper_half_angle" in m:
            changes["bumper_half_angle"] = math.radians(m["bumper_half_angle"])
        return replace(p, **changes) if changes else p


@dataclass(frozen=True)
class Scenario:
    """A world: the objects, the learner's parameters and the arena."""

    name: str
    objects: tuple[ObjectSpec, ...]
    robot: RobotParams = field(default_factory=RobotParams)
    arena: ArenaParams = field(default_factory=ArenaParams)
    learner_foresight: bool = True  # the learner draws among actions it foresees as safe
    view: FieldOfView | None = None  # None: the learner sees every object all the time
    actions: tuple[ExtraAction, ...] = ()  # the learner's actions besides the paper's three

    @property
    def behaviours(self) -> dict[str, str]:
        return {o.name: o.behaviour for o in self.objects}

    @property
    def action_names(self) -> tuple[str, ...]:
        """The learner's action set: the paper's three, then the scenario's extra ones."""
        return (*ACTIONS, *(a.name for a in self.actions))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready; the arena size and the view only when not the paper's (so the
        paper's scenarios keep the metadata they always had)."""
        d: dict[str, Any] = {
            "name": self.name,
            "learner_foresight": self.learner_foresight,
            "objects": [o.to_dict() for o in self.objects],
        }
        if self.arena.size != ArenaParams().size:
            d["arena_size"] = self.arena.size
        if self.view is not None:
            d["view"] = self.view.to_dict()
        if self.actions:  # only then: the paper's scenarios keep their metadata
            d["actions"] = [x.to_dict() for x in self.actions]
        return d

    def check_fits(self) -> None:
        """Raise InputError when the objects cannot be placed without overlap."""
        radii = [footprint_radius("robot", self.robot)]
        radii += [footprint_radius(o.kind, self.robot) for o in self.objects]
        covered = sum(math.pi * (r + PLACEMENT_GAP / 2) ** 2 for r in radii)
        floor = self.arena.size**2
        if len(self.objects) > MAX_OBJECTS or covered > MAX_FILL * floor:
            raise InputError(
                None,
                f"scenario {self.name}: {len(self.objects)} objects and the robot do not fit "
                f"in the {self.arena.size:g} m x {self.arena.size:g} m arena "
                f"(they would cover {covered / floor:.0%} of the floor; at most {MAX_FILL:.0%}; "
                f"at most {MAX_OBJECTS:,} objects): give a larger arena (--arena-size, [arena] size) "
                "or fewer objects",
            )


def with_world(
    scenario: Scenario, arena_size: float | None = None, view: FieldOfView | None = None
) -> Scenario:
    """`scenario` in an arena of side `arena_size` metres and/or seen through `view`
    (None keeps what it has); checked to fit."""
    import dataclasses

    if arena_size is not None:
        lo, hi = ARENA_SIZES
        if isinstance(arena_size, bool) or not lo <= arena_size <= hi:
            raise InputError(None, f"arena size must be in {lo:g}..{hi:g} m, got {arena_size!r}")
        arena = dataclasses.replace(scenario.arena, size=float(arena_size))
        scenario = dataclasses.replace(scenario, arena=arena)
    if view is not None:
        scenario = dataclasses.replace(scenario, view=view)
    scenario.check_fits()
    return scenario


def from_counts(
    boxes: int,
    robots: int,
    speed: float = MOBILE_SPEED_FACTOR,
    shadows: int = 0,
    learner_foresight: bool = True,
    check: bool = True,
) -> Scenario:
    """`boxes` boxes, `robots` mobile robots at `speed` times the learner's speeds and
    `shadows` shadow robots, named like the paper's scenarios (``4B8R``; shadows add
    ``<n>C``, for conflicting: ``4B4C``).

    Mobile robots at another speed than `MOBILE_SPEED_FACTOR` get the suffix ``-s<speed>``
    (``4B4R-s3``), a learner without foresight (only the bumper, as simgen's before it
    had one) the suffix ``-nofs``. `check=False` leaves the fit to the caller
    (`with_world`, once it has given the scenario its arena).
    """
    for what, n in (("boxes", boxes), ("robots", robots), ("shadows", shadows)):
        if isinstance(n, bool) or not isinstance(n, int) or n < 0 or n > MAX_OBJECTS:
            raise InputError(None, f"--{what} must be an integer in 0..{MAX_OBJECTS}, got {n!r}")
    lo, hi = SPEED_RANGE
    if isinstance(speed, bool) or not isinstance(speed, int | float) or not lo < speed <= hi:
        raise InputError(
            None,
            f"the mobile robots' speed (--robot-speed, -s<N>) must be in ({lo:g}, {hi:g}], "
            f"got {speed!r}",
        )
    speed = float(speed)
    objs = [ObjectSpec(f"box{i + 1}", "box", "static") for i in range(boxes)]
    objs += [ObjectSpec(f"mobile{i + 1}", "robot", "moving", speed) for i in range(robots)]
    objs += [
        ObjectSpec(f"shadow{i + 1}", "robot", "shadowing", SHADOW_SPEED_FACTOR, "shadow")
        for i in range(shadows)
    ]
    name = f"{boxes}B" + (f"{robots}R" if robots else "") + (f"{shadows}C" if shadows else "")
    # Only a speed that changes the world names it, so 4B4R-s12 is 4B4R and 4B-s3 is 4B.
    if robots and speed != MOBILE_SPEED_FACTOR:
        name += SPEED_SUFFIX + f"{speed:.6f}".rstrip("0").rstrip(".")
    if not learner_foresight:
        name += "-nofs"
    scenario = Scenario(name, tuple(objs), learner_foresight=learner_foresight)
    if check:
        scenario.check_fits()
    return scenario


PAPER_SCENARIOS: dict[str, tuple[int, int]] = {
    "1B": (1, 0),
    "2B": (2, 0),
    "4B": (4, 0),
    "4B4R": (4, 4),
    "4B8R": (4, 8),
}

CONFLICT_SCENARIOS: dict[str, tuple[int, int, int]] = {
    "4B4C": (4, 0, 4),
}
"""Named worlds beyond the paper's: boxes with shadow robots, whose labels contradict
the boxes' rule (docs/simgen.md), so that pooling everything must hurt."""

_COUNTS = re.compile(r"^(\d+)B(?:(\d+)R)?(?:(\d+)C)?(?:-S(\d+(?:\.\d+)?))?(-NOFS)?$")
NO_FORESIGHT_SUFFIX = "-nofs"


def builtin(name: str, speed: float | None = None) -> Scenario:
    """A named scenario (case-insensitive): the paper's five or ``4B4C``, each also with
    ``-s<N>`` for mobile robots at N times the learner's speeds (``4B4R-s3``) and
    ``-nofs`` for a learner without collision foresight (``2B-nofs``, ``4B8R-s3-nofs``).
    `speed` (``--robot-speed``) is the same as the suffix."""
    match = _COUNTS.match(name.strip().upper())
    base = name.strip().upper().split("-")[0]
    if match is None or (base not in PAPER_SCENARIOS and base not in CONFLICT_SCENARIOS):
        known = ", ".join((*PAPER_SCENARIOS, *CONFLICT_SCENARIOS))
        raise InputError(
            None,
            f"unknown scenario {name!r} (known: {known}, each also with {SPEED_SUFFIX}<N> "
            f"for robots N times the learner's speed and {NO_FORESIGHT_SUFFIX}; "
            "or --boxes/--robots/--shadows, --scenario-file)",
        )
    scenario = from_name(name, speed)
    if scenario is None:  # pragma: no cover - every known name has the counts form
        raise InputError(None, f"unknown scenario {name!r}")
    return scenario


def from_name(name: str, speed: float | None = None) -> Scenario | None:
    """Any ``<boxes>B[<robots>R][<shadows>C][-s<speed>][-nofs]`` name (case-insensitive)
    as a scenario (`from_counts`), or None when the name is not of that form. `speed`
    gives the mobile robots' speed factor instead of the suffix (both: they must agree)."""
    match = _COUNTS.match(name.strip().upper())
    if match is None:
        return None
    boxes, robots, shadows = (int(g or 0) for g in match.group(1, 2, 3))
    suffix = None if match.group(4) is None else float(match.group(4))
    if suffix is not None and speed is not None and suffix != speed:
        raise InputError(
            None,
            f"scenario {name!r} gives the robots' speed {suffix:g} and --robot-speed {speed:g}: "
            "give it once",
        )
    chosen = next((x for x in (speed, suffix) if x is not None), MOBILE_SPEED_FACTOR)
    return from_counts(
        boxes, robots, chosen, shadows=shadows, learner_foresight=match.group(5) is None
    )


def _check_keys(path: Path, where: str, table: dict[str, Any], allowed: set[str]) -> None:
    extra = sorted(set(table) - allowed)
    if extra:
        raise InputError(
            path,
            f"{where}: unknown key(s) {', '.join(extra)} (allowed: {', '.join(sorted(allowed))})",
        )


def _number(path: Path, where: str, value: Any, lo: float, hi: float) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise InputError(path, f"{where} must be a number, got {value!r}")
    if not lo < value <= hi:
        raise InputError(path, f"{where} must be in ({lo:g}, {hi:g}], got {value!r}")
    return float(value)


def _robot_params(path: Path, table: Any) -> RobotParams:
    if not isinstance(table, dict):
        raise InputError(path, "[robot] must be a table")
    names = {f.name for f in fields(RobotParams)}
    _check_keys(path, "[robot]", table, names)
    degrees = {"turn_rate", "avoid_turn_rate", "bumper_half_angle"}
    limits = {"radius": (0.0, 0.2), "mass": (0.0, 100.0), "bumper_half_angle": (0.0, 90.0)}
    values: dict[str, float] = {}
    for key, value in table.items():
        lo, hi = limits.get(key, (0.0, 10.0) if key.endswith("duration") else (0.0, 1000.0))
        v = _number(path, f"[robot] {key}", value, lo, hi)
        values[key] = math.radians(v) if key in degrees else v
    return RobotParams(**values)


def _motion(
    path: Path, where: str, g: dict[str, Any], kind: str, drive: str
) -> tuple[tuple[tuple[str, float], ...], bool, str]:
    """A robot group's motion settings (MOTION_KEYS, collide_robots, walls), checked."""
    given = [k for k in (*MOTION_KEYS, "collide_robots", "walls") if k in g]
    if given and (kind != "robot" or drive == "shadow"):
        raise InputError(
            path,
            f'{where}: {given[0]} applies to kind = "robot" with drive random or foresight only',
        )
    motion = tuple(
        (
            key,
            _number(path, f"{where} {key} ({MOTION_KEYS[key][2]})", g[key], *MOTION_KEYS[key][:2]),
        )
        for key in MOTION_KEYS
        if key in g
    )
    collide = g.get("collide_robots", True)
    if not isinstance(collide, bool):
        raise InputError(path, f"{where}: collide_robots must be true or false, got {collide!r}")
    walls = g.get("walls", "bumper")
    if walls not in WALL_CONTACTS:
        raise InputError(
            path, f"{where}: walls must be one of {', '.join(WALL_CONTACTS)}, got {walls!r}"
        )
    return motion, collide, walls


MAX_EXTRA_ACTIONS = 20


def _extra_actions(path: Path, groups: Any) -> tuple[ExtraAction, ...]:
    """``[[actions]]``: the learner's actions besides the paper's three, each with its
    motion (``speed`` m/s, negative backwards; ``turn_rate`` degrees/s, CCW positive)."""
    if not isinstance(groups, list) or not all(isinstance(g, dict) for g in groups):
        raise InputError(path, "actions must be an array of tables ([[actions]])")
    if len(groups) > MAX_EXTRA_ACTIONS:
        raise InputError(path, f"at most {MAX_EXTRA_ACTIONS} [[actions]], got {len(groups)}")
    out: list[ExtraAction] = []
    for i, g in enumerate(groups, start=1):
        where = f"[[actions]] #{i}"
        _check_keys(path, where, g, {"name", "speed", "turn_rate"})
        name = g.get("name")
        if not isinstance(name, str) or not _NAME.match(name):
            raise InputError(path, f"{where}: name must match [a-z][a-z0-9_]*, got {name!r}")
        if name in ACTIONS or name in {a.name for a in out}:
            raise InputError(
                path, f"{where}: action {name!r} is already one of the learner's actions"
            )
        speed = _signed(path, f"{where} speed", g.get("speed", 0.0), 2.0)
        turn = _signed(path, f"{where} turn_rate", g.get("turn_rate", 0.0), 720.0)
        out.append(ExtraAction(name, speed, math.radians(turn)))
    return tuple(out)


def _signed(path: Path, where: str, value: Any, top: float) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise InputError(path, f"{where} must be a number, got {value!r}")
    if not -top <= value <= top:
        raise InputError(path, f"{where} must be in [{-top:g}, {top:g}], got {value!r}")
    return float(value)


def _arena_params(path: Path, table: Any) -> ArenaParams:
    if not isinstance(table, dict):
        raise InputError(path, "[arena] must be a table")
    _check_keys(path, "[arena]", table, {"size"})
    lo, hi = ARENA_SIZES
    size = _number(path, "[arena] size", table.get("size", ArenaParams().size), 0.0, hi)
    if size < lo:
        raise InputError(path, f"[arena] size must be in {lo:g}..{hi:g} m, got {size:g}")
    return ArenaParams(size=size)


def _view(path: Path, table: Any) -> FieldOfView:
    if not isinstance(table, dict):
        raise InputError(path, "[view] must be a table")
    _check_keys(path, "[view]", table, {"range", "angle"})
    rng = math.inf
    if "range" in table:
        rng = _number(path, "[view] range", table["range"], 0.0, MAX_RANGE)
    angle = _number(path, "[view] angle", table.get("angle", 360.0), 0.0, 360.0)
    return FieldOfView(rng, angle)


def load_file(path: str | Path, check: bool = True) -> Scenario:
    """Read and validate a TOML scenario file (format in docs/simgen.md); `check=False`
    leaves the fit to the caller, as in `from_counts`."""
    path = Path(path)
    data = read_toml(path, "scenario file")
    _check_keys(
        path,
        "top level",
        data,
        {"name", "robot", "objects", "learner_foresight", "arena", "view", "actions"},
    )
    extra = _extra_actions(path, data.get("actions", []))
    foresight = data.get("learner_foresight", True)
    if not isinstance(foresight, bool):
        raise InputError(path, f"learner_foresight must be true or false, got {foresight!r}")
    name = data.get("name", path.stem)
    if not isinstance(name, str) or not _BEHAVIOUR.match(name):
        raise InputError(
            path, f"name must be 1-40 characters of letters, digits, _.-; got {name!r}"
        )
    robot = _robot_params(path, data["robot"]) if "robot" in data else RobotParams()
    groups = data.get("objects", [])
    if not isinstance(groups, list) or not all(isinstance(g, dict) for g in groups):
        raise InputError(path, "objects must be an array of tables ([[objects]])")
    objs: list[ObjectSpec] = []
    seen: set[str] = set()
    counters: dict[str, int] = {}
    for i, g in enumerate(groups, start=1):
        where = f"[[objects]] #{i}"
        _check_keys(
            path,
            where,
            g,
            {"kind", "count", "behaviour", "speed", "name", "drive", "collide_robots", "walls"}
            | set(MOTION_KEYS),
        )
        kind = g.get("kind")
        if kind not in KINDS:
            raise InputError(path, f"{where}: kind must be one of {', '.join(KINDS)}, got {kind!r}")
        drive = g.get("drive", "random")
        if kind != "robot" and "drive" in g:
            raise InputError(path, f'{where}: drive applies to kind = "robot" only')
        if drive not in DRIVES:
            raise InputError(
                path, f"{where}: drive must be one of {', '.join(DRIVES)}, got {drive!r}"
            )
        count = g.get("count", 1)
        if isinstance(count, bool) or not isinstance(count, int) or not 0 <= count <= MAX_OBJECTS:
            raise InputError(
                path, f"{where}: count must be an integer in 0..{MAX_OBJECTS}, got {count!r}"
            )
        behaviour = g.get(
            "behaviour", DRIVE_BEHAVIOUR[drive] if kind == "robot" else DEFAULT_BEHAVIOUR[kind]
        )
        if not isinstance(behaviour, str) or not _BEHAVIOUR.match(behaviour):
            raise InputError(
                path,
                f"{where}: behaviour must be 1-40 characters of letters, digits, _.-; got {behaviour!r}",
            )
        speed = 1.0
        if kind == "robot":
            default = SHADOW_SPEED_FACTOR if drive == "shadow" else MOBILE_SPEED_FACTOR
            speed = _number(path, f"{where} speed", g.get("speed", default), *SPEED_RANGE)
        elif "speed" in g:
            raise InputError(path, f'{where}: speed applies to kind = "robot" only')
        motion, collide, walls = _motion(path, where, g, kind, drive)
        prefix = g.get("name", DRIVE_PREFIX[drive] if kind == "robot" else kind)
        if not isinstance(prefix, str) or not _NAME.match(prefix) or prefix == "robot":
            raise InputError(
                path, f"{where}: name must match [a-z][a-z0-9_]* (not 'robot'), got {prefix!r}"
            )
        for _ in range(count):
            counters[prefix] = counters.get(prefix, 0) + 1
            obj_name = f"{prefix}{counters[prefix]}"
            if obj_name in seen:
                raise InputError(path, f"{where}: object name {obj_name} is used twice")
            seen.add(obj_name)
            objs.append(ObjectSpec(obj_name, kind, behaviour, speed, drive, motion, collide, walls))
    arena = _arena_params(path, data["arena"]) if "arena" in data else ArenaParams()
    view = _view(path, data["view"]) if "view" in data else None
    scenario = Scenario(
        name,
        tuple(objs),
        robot=robot,
        arena=arena,
        learner_foresight=foresight,
        view=view,
        actions=extra,
    )
    if check:
        try:
            scenario.check_fits()
        except InputError as exc:
            raise InputError(path, exc.message) from None
    return scenario


__all__ = [
    "CONFLICT_SCENARIOS",
    "DRIVES",
    "MOBILE_SPEED_FACTOR",
    "MOTION_KEYS",
    "OBJECT_PARAMS",
    "PAPER_SCENARIOS",
    "SHADOW_SPEED_FACTOR",
    "SPEED_RANGE",
    "SPEED_SUFFIX",
    "WALL_CONTACTS",
    "ObjectSpec",
    "Scenario",
    "builtin",
    "from_counts",
    "from_name",
    "load_file",
    "with_world",
]
