"""What a log holds, before any mapping is right: ``ermtrace inspect``'s discovery.

:func:`discover` lists every topic (type, encoding, count, rate, time span), the tf
tree's edges, and for each role (robot pose, objects, actions, cmd_vel, bumper) the
candidate topics or frames, which one it would choose and why (or why none).
:func:`suggest_mapping` turns that into a commented starter mapping TOML.

Only small topics are decoded: tf, String, Twist and Bool topics. Pose topics are
classified by their type and name, never read here.
"""

from __future__ import annotations

import re
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ermtrace.errors import InputError
from ermtrace.ingest import messages as m
from ermtrace.ingest import tf
from ermtrace.ingest.cmdvel import segment
from ermtrace.ingest.mapping import (
    ACTIONS,
    DEFAULT_ACTION_TOPIC,
    DEFAULT_BUMPER_TOPIC,
    DEFAULT_CMD_VEL_TOPIC,
    DEFAULT_ROBOT_TOPIC,
    METADATA_TOPIC,
    LogMapping,
)
from ermtrace.ingest.readers.base import MessageSource, TopicInfo
from ermtrace.ingest.topics import POSE_LEAVES, _name_from_topic, glob_name

NS = 1_000_000_000
ROBOT_HINTS = (
    "robot",
    "base_link",
    "base_footprint",
    "turtlebot",
    "amcl",
    "jackal",
    "husky",
    "pioneer",
    "kobuki",
    "create3",
    "tiago",
    "fetch",
    "ego",
    "self",
)
LABEL_HINTS = {
    "left": ("left", "ccw", "counterclockwise", "turn_l", "rotate_l"),
    "right": ("right", "cw", "clockwise", "turn_r", "rotate_r"),
    "straight": ("straight", "forward", "fwd", "ahead", "go", "move", "drive", "front"),
}
BUMPER_HINTS = ("bump", "collision", "contact", "crash", "cliff", "avoid", "interrupt")
MAX_LABELS = 50


@dataclass
class TopicStats:
    """One topic as the index and a pass over its recording times describe it."""

    topic: str
    msgtype: str
    encoding: str
    count: int
    first_s: float | None = None
    last_s: float | None = None

    @property
    def rate_hz(self) -> float | None:
        if (
            self.first_s is None
            or self.last_s is None
            or self.count < 2
            or self.last_s <= self.first_s
        ):
            return None
        return (self.count - 1) / (self.last_s - self.first_s)


@dataclass
class FrameEdge:
    parent: str
    child: str
    count: int
    static: bool


@dataclass
class Role:
    """Candidates for one role, the choice and the reason."""

    name: str
    candidates: list[str] = field(default_factory=list)
    chosen: str | None = None
    why: str = ""
    detail: dict[str, Any] = field(default_factory=dict)


@dataclass
class Discovery:
    topics: list[TopicStats]
    frames: list[FrameEdge]
    roles: dict[str, Role]
    world: str | None = None

    def to_dict(self) -> dict[str, Any]:
        return {
            "topics": [
                {
                    "topic": t.topic,
                    "type": t.msgtype,
                    "encoding": t.encoding,
                    "count": t.count,
                    "first_s": t.first_s,
                    "last_s": t.last_s,
                    "rate_hz": t.rate_hz,
                }
                for t in self.topics
            ],
            "tf_frames": [
                {"parent": e.parent, "child": e.child, "count": e.count, "static": e.static}
                for e in self.frames
            ],
            "world_frame": self.world,
            "roles": {
                k: {"candidates": r.candidates, "chosen": r.chosen, "why": r.why, **r.detail}
                for k, r in self.roles.items()
            },
        }


def _kind(info: TopicInfo) -> str:
    t = m.normalise_type(info.msgtype) if info.msgtype else ""
    if t in m.TF_TYPES:
        return "tf"
    if t in m.TOPIC_POSE_TYPES:
        return "pose"
    if t in m.STRING_TYPES:
        return "string"
    if t in m.TWIST_TYPES:
        return "twist"
    if t in m.BOOL_TYPES:
        return "bool"
    return "other"


def _tokens(name: str) -> list[str]:
    return [p for p in re.split(r"[/_\-.\s]+", name.lower()) if p]


def _robot_score(name: str) -> int:
    low = name.lower()
    score = sum(3 for h in ROBOT_HINTS if h in low)
    if low.strip("/") in ("odom", "odometry", "pose", "amcl_pose", "robot_pose"):
        score += 2
    return score


def guess_label(label: str) -> str | None:
    """A likely canonical action for a log's label (``turn_left`` → ``left``), or None."""
    low = label.strip().lower()
    if low in ACTIONS:
        return low
    hits = [
        a
        for a, hints in LABEL_HINTS.items()
        if any(h in _tokens(low) or h in low for h in hints if len(h) > 2)
    ]
    if not hits:
        hits = [a for a, hints in LABEL_HINTS.items() if any(h in _tokens(low) for h in hints)]
    return hits[0] if len(hits) == 1 else None


def discover(source: MessageSource, mapping: LogMapping | None = None) -> Discovery:
    """Index the log's topics, decode its small ones, and propose a role for each."""
    mapping = mapping or LogMapping()
    infos = source.topics()
    times = source.message_times() if hasattr(source, "message_times") else {}
    stats = []
    for t in infos:
        span = times.get(t.topic)
        stats.append(
            TopicStats(
                t.topic,
                t.msgtype,
                t.encoding,
                t.count,
                None if span is None else span[0] / NS,
                None if span is None else span[1] / NS,
            )
        )
    kinds = {t.topic: _kind(t) for t in infos}
    decode = [
        t.topic
        for t in infos
        if kinds[t.topic] in ("tf", "string", "twist") and t.topic != METADATA_TOPIC
    ]
    tree = tf.Tree()
    labels: dict[str, Counter[str]] = {}
    twists: dict[str, list[tuple[int, float, float]]] = {}
    readable = {t.topic for t in infos if t.encoding in ("cdr", "ros1", "json")}
    for topic, msgtype, log_ns, msg in source.messages([t for t in decode if t in readable]):
        try:
            k = kinds[topic]
            if k == "tf":
                for s in m.pose_samples(msg, msgtype, log_ns, True):
                    tree.add(
                        s.parent or "",
                        s.frame or "",
                        tf.is_static_topic(topic),
                        s.t,
                        log_ns,
                        s.x,
                        s.y,
                        s.yaw,
                        s.quat_norm,
                    )
            elif k == "string":
                c = labels.setdefault(topic, Counter())
                if len(c) < MAX_LABELS or m.string_data(msg) in c:
                    c[m.string_data(msg)] += 1
            elif k == "twist":
                twists.setdefault(topic, []).append(m.twist_sample(msg, msgtype, log_ns, True))
        except (AttributeError, TypeError, ValueError):
            continue  # a message that does not fit its type: the full read reports it
    frames = [
        FrameEdge(e.parent, e.child, len(e), e.static)
        for e in sorted(tree.edges.values(), key=lambda e: (e.parent, e.child))
    ]
    roles: dict[str, Role] = {}
    by_kind: dict[str, list[str]] = {}
    for t in infos:
        by_kind.setdefault(kinds[t.topic], []).append(t.topic)
    parents = tree.parents()
    roles["robot"], world = _robot_role(mapping, by_kind.get("pose", []), tree, parents)
    roles["objects"] = _objects_role(
        mapping, by_kind.get("pose", []), roles["robot"], tree, parents, world
    )
    roles["actions"] = _actions_role(mapping, labels)
    roles["cmd_vel"] = _cmd_vel_role(mapping, twists, roles["actions"])
    roles["bumper"] = _bumper_role(mapping, by_kind.get("bool", []))
    return Discovery(stats, frames, roles, world)


def _robot_role(
    mapping: LogMapping, poses: list[str], tree: tf.Tree, parents: dict[str, tf.Edge]
) -> tuple[Role, str | None]:
    role = Role("robot")
    frames = sorted(parents)
    role.candidates = [*poses, *(f"tf frame {f}" for f in frames)]
    world = mapping.world_frame.lstrip("/") if mapping.world_frame else None
    if mapping.robot_frame is not None:
        f = mapping.robot_frame.lstrip("/")
        role.chosen = f"tf frame {f}"
        role.why = (
            "named by robot_frame"
            if f in parents
            else f"robot_frame {f} is not a child frame of the log's tf tree"
        )
        role.detail["kind"] = "frame"
        world = world or (tree.root(f, parents) if f in parents else None)
        return role, world
    if mapping.robot_topic is not None:
        role.chosen = mapping.robot_topic
        role.why = (
            "named by robot_topic"
            if mapping.robot_topic in poses
            else f"robot_topic {mapping.robot_topic} is not a pose topic of the log"
        )
        role.detail["kind"] = "topic"
        return role, world
    if DEFAULT_ROBOT_TOPIC in poses:
        role.chosen, role.why = DEFAULT_ROBOT_TOPIC, "simgen's default name"
        role.detail["kind"] = "topic"
        return role, world
    scored = sorted(((_robot_score(p), p, "topic") for p in poses), reverse=True)
    scored += sorted(((_robot_score(f), f, "frame") for f in frames), reverse=True)
    scored.sort(key=lambda s: -s[0])
    if not scored:
        role.why = "the log has no pose topic and no tf frame"
        return role, world
    best = [s for s in scored if s[0] == scored[0][0]]
    if scored[0][0] > 0 and len(best) == 1:
        _, name, kind = best[0]
        role.chosen = name if kind == "topic" else f"tf frame {name}"
        role.why = "its name looks like a robot's (guess: check it)"
        role.detail["kind"] = kind
        if kind == "frame":
            world = world or tree.root(name, parents)
    elif len(role.candidates) == 1:
        _, name, kind = scored[0]
        role.chosen = name if kind == "topic" else f"tf frame {name}"
        role.why = "the only candidate"
        role.detail["kind"] = kind
    else:
        role.why = f"{len(role.candidates)} candidates and no name that says robot: set robot_topic or robot_frame"
    return role, world


def infer_glob(topics: list[str]) -> str | None:
    """One glob naming every topic in ``topics`` and telling them apart, if there is one:
    the topics must share their segments except where the glob puts ``*``."""
    if len(topics) < 2:
        return None
    parts = [t.strip("/").split("/") for t in topics]
    if len({len(p) for p in parts}) != 1:
        return None
    pattern = []
    for i in range(len(parts[0])):
        segs = {p[i] for p in parts}
        if len(segs) == 1:
            pattern.append(parts[0][i])
            continue
        pre = _common_prefix(list(segs))
        pattern.append(pre + "*" if not any(s == pre for s in segs) else "*")
    glob = "/" + "/".join(pattern)
    names = [glob_name(glob, t) for t in topics]
    return glob if None not in names and len(set(names)) == len(names) else None


def _common_prefix(words: list[str]) -> str:
    pre = words[0]
    for w in words[1:]:
        while not w.startswith(pre):
            pre = pre[:-1]
    # a prefix ending mid-word ("crate_" of "crate_a") is kept; a stray first letter is not
    return pre if pre.endswith(("_", "-")) else ""


def _objects_role(
    mapping: LogMapping,
    poses: list[str],
    robot: Role,
    tree: tf.Tree,
    parents: dict[str, tf.Edge],
    world: str | None,
) -> Role:
    role = Role("objects")
    robot_kind = robot.detail.get("kind")
    robot_name = (robot.chosen or "").removeprefix("tf frame ")
    topics = [p for p in poses if p != robot.chosen]
    frames: list[str] = []
    if world is not None:
        between = (
            {e.parent for e in tree.path(robot_name, parents)} if robot_kind == "frame" else set()
        )
        frames = [
            c
            for c, e in sorted(parents.items())
            if e.parent == world and c != robot_name and c not in between
        ]
    role.candidates = [*topics, *(f"tf frame {f}" for f in frames)]
    role.detail["topics"] = topics
    role.detail["frames"] = frames
    role.detail["static_frames"] = [f for f in frames if parents[f].static]
    if mapping.objects is not None or mapping.object_frames is not None:
        named = mapping.objects or ()
        shown = [f"{k} = {v}" for k, v in named.items()] if isinstance(named, dict) else list(named)
        shown += [f"tf frames {f}" for f in mapping.object_frames or ()]
        role.chosen = ", ".join(shown)
        role.why = "named by the mapping"
        return role
    glob = infer_glob(topics)
    role.detail["glob"] = glob
    if glob:
        role.chosen = glob
        role.why = f"{len(topics)} pose topics that one pattern names"
    elif topics:
        role.chosen = ", ".join(topics)
        role.why = "pose topics other than the robot's (no one pattern names them all)"
    elif frames:
        role.chosen = ", ".join(f"tf frame {f}" for f in frames)
        role.why = f"children of the world frame {world!r} other than the robot"
    else:
        role.why = "no pose topic or tf frame besides the robot's"
    return role


def _actions_role(mapping: LogMapping, labels: dict[str, Counter[str]]) -> Role:
    role = Role("actions", candidates=sorted(labels))
    role.detail["labels"] = {t: dict(c.most_common()) for t, c in sorted(labels.items())}
    if mapping.action_topic is not None:
        role.chosen = mapping.action_topic
        role.why = (
            "named by action_topic"
            if mapping.action_topic in labels
            else f"action_topic {mapping.action_topic} is not a String topic of the log"
        )
    elif mapping.cmd_vel_topic is not None:
        role.why = "cmd_vel_topic is set: actions come from velocity commands"
    elif DEFAULT_ACTION_TOPIC in labels:
        role.chosen, role.why = DEFAULT_ACTION_TOPIC, "simgen's default name"
    elif len(labels) == 1:
        role.chosen = next(iter(labels))
        role.why = "the only String topic"
    elif labels:
        known = [t for t, c in labels.items() if all(guess_label(x) for x in c)]
        if len(known) == 1:
            role.chosen, role.why = known[0], "the only String topic whose labels read as actions"
        else:
            role.why = f"{len(labels)} String topics: set action_topic"
    else:
        role.why = "the log has no String topic"
    if role.chosen in labels:
        seen = labels[role.chosen]
        role.detail["translation"] = {
            lab: mapping.action_label(lab) or guess_label(lab) for lab in sorted(seen)
        }
    return role


def _cmd_vel_role(
    mapping: LogMapping, twists: dict[str, list[tuple[int, float, float]]], actions: Role
) -> Role:
    role = Role("cmd_vel", candidates=sorted(twists))
    wanted = mapping.cmd_vel_topic
    if wanted is None and actions.chosen is None:
        if DEFAULT_CMD_VEL_TOPIC in twists:
            wanted = DEFAULT_CMD_VEL_TOPIC
        elif len(twists) == 1:
            wanted = next(iter(twists))
    if wanted is not None and wanted in twists:
        role.chosen = wanted
        role.why = (
            "named by cmd_vel_topic"
            if mapping.cmd_vel_topic
            else "no action topic; the only Twist topic"
        )
        try:
            seg = segment(twists[wanted], mapping)
        except InputError as exc:  # a step_period the commands cannot hold: load reports it
            role.why = exc.message
            return role
        role.detail.update(
            dead_band=mapping.dead_band,
            commands=len(twists[wanted]),
            command_period_s=seg.command_period_s,
            runs=len(seg.runs),
            steps=len(seg.starts_ns),
            suggested_step_period_s=seg.suggested_period_s,
            warnings=[str(w) for w in seg.warnings],
        )
    elif wanted is not None:
        role.why = f"cmd_vel_topic {wanted} is not a Twist topic of the log"
    elif actions.chosen is not None:
        role.why = "not needed: actions come from " + actions.chosen
    else:
        role.why = (
            "no Twist topic" if not twists else f"{len(twists)} Twist topics: set cmd_vel_topic"
        )
    return role


def _bumper_role(mapping: LogMapping, bools: list[str]) -> Role:
    role = Role("bumper", candidates=list(bools))
    if mapping.bumper_topic is not None:
        role.chosen = mapping.bumper_topic if mapping.bumper_topic in bools else None
        role.why = (
            "named by bumper_topic"
            if role.chosen
            else f"bumper_topic {mapping.bumper_topic} is not a Bool topic of the log"
        )
    elif DEFAULT_BUMPER_TOPIC in bools:
        role.chosen, role.why = DEFAULT_BUMPER_TOPIC, "simgen's default name"
    else:
        named = [b for b in bools if any(h in b.lower() for h in BUMPER_HINTS)]
        if len(named) == 1:
            role.chosen, role.why = named[0], "its name looks like a bumper's (guess: check it)"
        else:
            role.why = (
                "no Bool topic"
                if not bools
                else "no Bool topic named like a bumper: set bumper_topic"
            )
    return role


# ---------------------------------------------------------------- starter mapping


def _q(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _key(label: str) -> str:
    return label if re.fullmatch(r"[A-Za-z0-9_-]+", label) else _q(label)


def suggest_mapping(d: Discovery, log: str | Path) -> str:
    """A commented starter mapping TOML from the discovery (every guess marked)."""
    r = d.roles
    lines = [
        f"# Starter mapping for {Path(log).name}, from `ermtrace inspect --suggest-map`.",
        "# Check every line (guesses say so), then: ermtrace inspect LOG --map THIS_FILE",
        "",
    ]
    robot = r["robot"]
    lines.append(f"# robot: {robot.why}; candidates: {', '.join(robot.candidates) or 'none'}")
    if robot.chosen is None:
        lines.append('# robot_topic = "/..."   # or robot_frame = "base_link"')
    elif robot.detail.get("kind") == "frame":
        lines.append(f"robot_frame = {_q(robot.chosen.removeprefix('tf frame '))}")
        if d.world:
            lines.append(f"world_frame = {_q(d.world)}")
    else:
        lines.append(f"robot_topic = {_q(robot.chosen)}")
    obj = r["objects"]
    table = _object_table(obj.detail.get("topics") or [])
    lines.append("")
    lines.append(f"# objects: {obj.why}")
    if obj.detail.get("glob"):
        names = [glob_name(obj.detail["glob"], t) for t in obj.detail["topics"]]
        lines.append(
            f"objects = [{_q(obj.detail['glob'])}]   # names: {', '.join(n for n in names if n)}"
        )
    elif obj.detail.get("topics"):
        lines.append("# objects: the [objects] table at the end")
    elif obj.detail.get("frames"):
        static = obj.detail.get("static_frames") or []
        note = f"   # static (/tf_static): {', '.join(static)}" if static else ""
        lines.append(
            "object_frames = [" + ", ".join(_q(f) for f in obj.detail["frames"]) + "]" + note
        )
    else:
        lines.append('# objects = ["/mocap/*/pose"]')
    acts = r["actions"]
    cmd = r["cmd_vel"]
    lines.append("")
    if acts.chosen is not None:
        seen = acts.detail["labels"].get(acts.chosen, {})
        shown = ", ".join(f"{k} ({n})" for k, n in list(seen.items())[:12])
        lines.append(f"# actions: {acts.why}; labels seen: {shown}")
        lines.append(f"action_topic = {_q(acts.chosen)}")
    elif cmd.chosen is not None:
        det = cmd.detail
        cp = det.get("command_period_s")
        lines.append(
            f"# actions from velocity commands: {cmd.chosen}, {det['commands']} commands"
            + (f" every {cp:.3g} s" if cp else "")
            + f", {det['runs']} runs of one action"
        )
        lines.append(f"cmd_vel_topic = {_q(cmd.chosen)}")
        lines.append(
            f"dead_band = {det['dead_band']:g}   # rad/s: |angular.z| at or below is 'straight'"
        )
        period = det.get("suggested_step_period_s")
        if period:
            lines.append(
                f"step_period = {float(period)!r}   # guess: runs last whole multiples of {period:g} s, one action each"
            )
        else:
            lines.append(
                "# step_period = 1.0   # seconds one action lasts, if the planner holds each for a fixed time"
            )
    else:
        lines.append(f"# actions: {acts.why}; cmd_vel: {cmd.why}")
        lines.append(
            '# action_topic = "/..."   # std_msgs/String labels, or cmd_vel_topic = "/cmd_vel"'
        )
    bump = r["bumper"]
    lines.append("")
    lines.append(f"# bumper: {bump.why}; Bool topics: {', '.join(bump.candidates) or 'none'}")
    lines.append(f"bumper_topic = {_q(bump.chosen)}" if bump.chosen else '# bumper_topic = "/..."')
    lines += [
        "",
        "max_age = 0.2   # seconds: a pose sample farther than this from a step start is a gap",
        '# behaviours = "labels.csv"   # optional ground truth: CSV object,behaviour',
    ]
    if obj.detail.get("topics") and not obj.detail.get("glob"):
        lines += ["", "[objects]   # name = topic", *table]
    if acts.chosen is not None:
        trans = acts.detail.get("translation", {})
        odd = {k: v for k, v in trans.items() if k.strip().lower() not in ACTIONS}
        if odd:
            lines += [
                "",
                "[actions]   # each label seen -> left / straight / right (guesses: check them)",
            ]
            for lab, guess in odd.items():
                lines.append(
                    f"{_key(lab.strip().lower())} = {_q(guess or '?')}"
                    + ("" if guess else "   # edit: left, straight or right")
                )
    return "\n".join(lines) + "\n"


def _object_table(topics: list[str]) -> list[str]:
    out, seen = [], set()
    for t in topics:
        name = _name_from_topic(t)
        if name in seen or name in POSE_LEAVES:
            name = t.strip("/").replace("/", "_")
        seen.add(name)
        out.append(f"{_key(name)} = {_q(t)}")
    return out
