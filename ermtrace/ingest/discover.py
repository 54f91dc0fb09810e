"""What a log holds, before any mapping is right: ``ermtrace inspect``'s discovery.

:func:`discover` lists every topic (type, encoding, count, rate, time span), the tf
tree's edges, and for each role (robot pose, objects, actions, cmd_vel, bumper) the
candidate topics or frames, which one it would choose and why (or why none).
:func:`suggest_mapping` turns that into a commented starter mapping TOML.

Small topics are decoded: tf, String, Twist and Bool topics, and the topics of many
objects (PoseArray, MarkerArray, ...) for the object ids they hold. When neither the
mapping nor simgen's name gives the robot, the one-body pose topics are read too (once,
bounded) so that :mod:`ermtrace.ingest.evidence` can rank the candidates by how their
motion follows the commands; :func:`evidence_mapping` lets ``load`` take a confident
choice.
"""

from __future__ import annotations

import re
from collections import Counter
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from ermtrace.errors import InputError
from ermtrace.ingest import bulk, tf
from ermtrace.ingest import evidence as ev
from ermtrace.ingest import messages as m
from ermtrace.ingest.cmdvel import segment
from ermtrace.ingest.mapping import (
    ACTIONS,
    DEFAULT_ACTION_TOPIC,
    DEFAULT_BUMPER_TOPIC,
    DEFAULT_CMD_VEL_TOPIC,
    DEFAULT_OBJECTS,
    DEFAULT_ROBOT_TOPIC,
    METADATA_TOPIC,
    LogMapping,
)
from ermtrace.ingest.readers.base import MessageSource, TopicInfo
from ermtrace.ingest.topics import POSE_LEAVES, TopicPlan, _name_from_topic, glob_name
from ermtrace.ingest.warning import IngestWarning, WarningKind

NS = 1_000_000_000
LABEL_HINTS = {
    "left": ("left", "ccw", "counterclockwise", "turn_l", "rotate_l"),
    "right": ("right", "cw", "clockwise", "turn_r", "rotate_r"),
    "straight": ("straight", "forward", "fwd", "ahead", "go", "move", "drive", "front"),
}
BUMPER_HINTS = ("bump", "collision", "contact", "crash", "cliff", "avoid", "interrupt")
MAX_LABELS = 50
MAX_IDS = 200
"""Object ids listed per array topic; more are counted, not kept."""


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
class ArrayIds:
    """The bodies one topic of many objects held: ``ids`` (the element's index for an
    array without ids, else its id) with their sample counts, the most in one message,
    and how many ids were seen beyond :data:`MAX_IDS`."""

    ids: dict[str, int] = field(default_factory=dict)
    most_per_message: int = 0
    more: int = 0

    def add(self, elements: list[str], samples: list[int] | None = None) -> None:
        """One message's element ids (or, with ``samples``, distinct ids and their counts)."""
        if samples is None:
            self.most_per_message = max(self.most_per_message, len(elements))
        for e, n in zip(elements, samples or [1] * len(elements), strict=True):
            if e in self.ids:
                self.ids[e] += n
            elif len(self.ids) < MAX_IDS:
                self.ids[e] = n
            else:
                self.more += 1


def _array_ids(source: MessageSource, arrays: dict[str, ArrayIds], readable: set[str]) -> None:
    """The element ids of each array topic: in bulk where :mod:`ermtrace.ingest.bulk` reads
    the type (PoseArray), else message by message through the library decoder."""
    wanted = {t for t in arrays if t in readable}
    if not wanted:
        return
    for batch in source.batches(wanted):
        ids = arrays[batch.topic]
        p = bulk.poses(batch)
        if p is not None and p.element is not None:
            idx, n = np.unique(p.element, return_counts=True)
            ids.add([str(k) for k in idx.tolist()], n.tolist())
            if len(p.msg):
                ids.most_per_message = max(ids.most_per_message, int(np.bincount(p.msg).max()))
            continue
        for log_ns, msg in zip(batch.log_ns.tolist(), batch.decoded(), strict=True):
            try:
                ids.add([s.frame or "" for s in m.pose_samples(msg, batch.msgtype, log_ns)])
            except (AttributeError, TypeError, ValueError):
                continue  # a message that does not fit its type: the full read reports it


@dataclass
class Discovery:
    topics: list[TopicStats]
    frames: list[FrameEdge]
    roles: dict[str, Role]
    world: str | None = None
    arrays: dict[str, ArrayIds] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {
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
        if self.arrays:  # only logs with array topics carry the key
            out["arrays"] = {
                topic: {
                    "ids": list(a.ids),
                    "samples": a.ids,
                    "most_per_message": a.most_per_message,
                    "more_ids": a.more,
                }
                for topic, a in self.arrays.items()
            }
        return out


def _kind(info: TopicInfo) -> str:
    t = m.normalise_type(info.msgtype) if info.msgtype else ""
    if t in m.TF_TYPES:
        return "tf"
    if m.is_multi_pose_type(t):
        return "array"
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
    """Index the log's topics, decode its small ones, and propose a role for each; the
    robot, when nothing names it, by evidence (its pose topics read once)."""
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
    by_topic = {t.topic: t for t in infos}
    named = by_topic.get(mapping.action_topic or "")
    if (
        named is not None
        and kinds[named.topic] == "other"
        and (mapping.action_field != "data" or named.encoding in m.FIELD_ENCODINGS)
    ):
        kinds[named.topic] = "string"  # labels in the mapping's action_field, any schema
    decode = [
        t.topic
        for t in infos
        if kinds[t.topic] in ("tf", "string", "twist") and t.topic != METADATA_TOPIC
    ]
    tree = tf.Tree()
    labels: dict[str, Counter[str]] = {}
    label_times: dict[str, list[tuple[int, str]]] = {}
    twists: dict[str, list[tuple[int, float, float]]] = {}
    arrays = {t.topic: ArrayIds() for t in infos if kinds[t.topic] == "array"}
    readable = {t.topic for t in infos if t.encoding in ("cdr", "ros1", "protobuf", "json")}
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
                text = m.string_data(
                    msg, mapping.action_field if topic == mapping.action_topic else "data"
                )
                if len(c) < MAX_LABELS or text in c:
                    c[text] += 1
                timed = label_times.setdefault(topic, [])
                if len(timed) < ev.MAX_LABELS_TIMED:
                    timed.append((log_ns, text))
            elif k == "twist":
                twists.setdefault(topic, []).append(m.twist_sample(msg, msgtype, log_ns, True))
        except (AttributeError, TypeError, ValueError):
            continue  # a message that does not fit its type: the full read reports it
    _array_ids(source, arrays, readable)
    frames = [
        FrameEdge(e.parent, e.child, len(e), e.static)
        for e in sorted(tree.edges.values(), key=lambda e: (e.parent, e.child))
    ]
    by_kind: dict[str, list[str]] = {}
    for t in infos:
        by_kind.setdefault(kinds[t.topic], []).append(t.topic)
    parents = tree.parents()
    actions = _actions_role(mapping, labels)
    cmd_vel = _cmd_vel_role(mapping, twists, actions)
    poses = [p for p in by_kind.get("pose", []) if not m.is_multi_pose_type(_type_of(infos, p))]
    commands = _Commands(mapping, actions, cmd_vel, label_times, twists)
    robot, world = _robot_role(mapping, poses, tree, parents, source, infos, readable, commands)
    roles = {
        "robot": robot,
        "objects": _objects_role(
            mapping,
            by_kind.get("pose", []) + by_kind.get("array", []),
            robot,
            tree,
            parents,
            world,
        ),
        "actions": actions,
        "cmd_vel": cmd_vel,
        "bumper": _bumper_role(mapping, by_kind.get("bool", [])),
    }
    return Discovery(stats, frames, roles, world, arrays)


def _type_of(infos: list[TopicInfo], topic: str) -> str:
    return next((t.msgtype for t in infos if t.topic == topic), "")


@dataclass
class _Commands:
    """The command streams a candidate's motion is compared with: the chosen action
    topic (or every String topic whose labels all read as actions) and the chosen
    cmd_vel topic (or every Twist topic, up to three)."""

    mapping: LogMapping
    actions: Role
    cmd_vel: Role
    label_times: dict[str, list[tuple[int, str]]]
    twists: dict[str, list[tuple[int, float, float]]]

    def label_topics(self) -> list[str]:
        if self.actions.chosen in self.label_times:
            return [self.actions.chosen or ""]
        if self.mapping.action_topic is not None or self.mapping.cmd_vel_topic is not None:
            return []
        return [
            t
            for t, c in self.actions.detail.get("labels", {}).items()
            if t in self.label_times and all(self.translate(lab) for lab in c)
        ][:3]

    def twist_topics(self) -> list[str]:
        if self.cmd_vel.chosen in self.twists:
            return [self.cmd_vel.chosen or ""]
        if self.mapping.cmd_vel_topic is not None or self.mapping.action_topic is not None:
            return []
        return sorted(self.twists)[:3] if len(self.twists) <= 3 else []

    def translate(self, label: str) -> str | None:
        """The paper's action a label's motion reads as (for the evidence), or None."""
        return guess_label(self.mapping.action_label(label) or "") or guess_label(label)

    def names(self) -> list[str]:
        return [*self.label_topics(), *self.twist_topics()]

    def tests(self) -> list[Any]:
        """One test per stream: ``motion -> Follow | None``."""
        out: list[Any] = []
        for t in self.label_topics():
            starts = _action_starts(self.label_times[t])
            out.append(lambda mo, t=t, s=starts: ev.follows_labels(mo, t, s, self.translate))
        for t in self.twist_topics():
            out.append(lambda mo, t=t: ev.follows_twists(mo, t, self.twists[t]))
        return out


def _action_starts(timed: list[tuple[int, str]]) -> list[tuple[int, str]]:
    """Labels sorted by recording time."""
    return sorted(timed, key=lambda r: r[0])


def needs_robot(mapping: LogMapping, topics: list[TopicInfo]) -> bool:
    """Neither the mapping nor simgen's default name gives the robot."""
    return (
        mapping.robot_topic is None
        and mapping.robot_frame is None
        and DEFAULT_ROBOT_TOPIC not in {t.topic for t in topics}
    )


def _robot_role(
    mapping: LogMapping,
    poses: list[str],
    tree: tf.Tree,
    parents: dict[str, tf.Edge],
    source: MessageSource,
    infos: list[TopicInfo],
    readable: set[str],
    commands: _Commands,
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
    ranking = _rank_robots(poses, tree, parents, source, infos, readable, commands)
    role.why = ranking.why
    role.detail["confidence"] = ranking.confidence
    role.detail["commands"] = commands.names()
    role.detail["ranked"] = [c.to_dict() for c in ranking.ranked]
    best = ranking.chosen
    if best is not None:
        role.chosen = best.label
        role.detail["kind"] = best.kind
        if best.kind == "frame":
            world = world or tree.root(best.name, parents)
    return role, world


def _rank_robots(
    poses: list[str],
    tree: tf.Tree,
    parents: dict[str, tf.Edge],
    source: MessageSource,
    infos: list[TopicInfo],
    readable: set[str],
    commands: _Commands,
) -> ev.Ranking:
    """Every pose topic and tf child frame scored by its evidence, best first."""
    counts = {t.topic: t.count for t in infos}
    odometry = [p for p in poses if m.normalise_type(_type_of(infos, p)) == "nav_msgs/Odometry"]
    motions = _topic_motions(source, poses, counts, readable)
    tests = commands.tests()
    cands: list[ev.Candidate] = []
    for p in poses:
        c = ev.Candidate(p, "topic")
        ev.name_evidence(c, [])
        if odometry == [p]:
            c.evidence.append((ev.W_ODOMETRY, "the only nav_msgs/Odometry"))
        ev.motion_evidence(c, motions.get(p), tests)
        cands.append(c)
    for f in sorted(parents):
        c = ev.Candidate(f, "frame")
        path = tree.path(f, parents)
        ev.name_evidence(c, [e.parent for e in path])
        edge = parents[f]
        if all(e.static for e in path):
            c.static, c.moving = True, False
        elif edge.static and edge.parent in parents:
            c.attached_to = edge.parent
        else:
            ev.motion_evidence(c, ev.frame_motion(tree, parents, f), tests)
        cands.append(c)
    return ev.rank(cands, commands.names())


def _topic_motions(
    source: MessageSource, poses: list[str], counts: dict[str, int], readable: set[str]
) -> dict[str, ev.Motion]:
    """The pose topics' motions by recording time, read once together (topics with too
    few messages to show motion, and beyond the busiest ``MAX_READ``, are not read)."""
    wanted = [p for p in poses if p in readable and counts.get(p, 0) >= ev.MIN_MESSAGES]
    wanted = sorted(wanted, key=lambda p: -counts.get(p, 0))[: ev.MAX_READ]
    if not wanted:
        return {}
    from ermtrace.ingest.decode import read_messages

    try:
        msgs = read_messages(source, TopicPlan(object_topics={p: p for p in wanted}), False)
    except InputError:
        return {}  # a pose topic that does not decode: the full read reports it
    out = {}
    for p in wanted:
        s = msgs.poses.get(p)
        if s is not None and len(s):
            out[p] = ev.Motion.of(s.column("log"), s.column("x"), s.column("y"), s.column("yaw"))
    return out


def evidence_mapping(
    d: Discovery, mapping: LogMapping, topics: list[TopicInfo]
) -> tuple[LogMapping, list[IngestWarning]]:
    """The mapping with the robot the evidence chose with high confidence (its motion
    follows the commands), when nothing names one; with it the command stream it
    follows and the other pose topics as objects, when the mapping and simgen's names
    give none. A warning says what was taken and why."""
    robot = d.roles["robot"]
    if not needs_robot(mapping, topics) or robot.detail.get("confidence") != "high":
        return mapping, []
    best = (robot.detail.get("ranked") or [{}])[0]
    names = {t.topic for t in topics}
    changes: dict[str, Any] = {}
    took = [f"{robot.chosen} as the robot ({robot.why.removesuffix(' (evidence: check it)')})"]
    if best.get("kind") == "frame":
        changes["robot_frame"] = (robot.chosen or "").removeprefix("tf frame ")
        if mapping.world_frame is None and d.world:
            changes["world_frame"] = d.world
    else:
        changes["robot_topic"] = robot.chosen
    follows = best.get("follows") or {}
    cmd = follows.get("commands")
    no_actions = mapping.action_topic is None and mapping.cmd_vel_topic is None
    if no_actions and cmd and not names & {DEFAULT_ACTION_TOPIC, DEFAULT_CMD_VEL_TOPIC}:
        key = "action_topic" if cmd in d.roles["actions"].candidates else "cmd_vel_topic"
        changes[key] = cmd
        took.append(f"{cmd} as its commands")
    objects = _evidence_objects(d, mapping, names)
    if objects:
        changes["objects"] = objects
        took.append(f"{', '.join(objects.values())} as the objects")
    text = (
        f"no robot_topic or robot_frame and no {DEFAULT_ROBOT_TOPIC}: took "
        + "; ".join(took)
        + " (name them in a mapping to silence this; ermtrace inspect ranks the candidates)"
    )
    return replace(mapping, **changes), [IngestWarning(WarningKind.GUESSED, "robot", text)]


def _evidence_objects(d: Discovery, mapping: LogMapping, names: set[str]) -> dict[str, str]:
    """``{name: topic}``: the pose topics other than the robot's and other than those
    that follow the commands too (the robot seen again), when nothing names objects
    and simgen's pattern matches no topic."""
    if mapping.objects is not None or mapping.object_frames is not None:
        return {}
    if any(glob_name(g, t) is not None for g in DEFAULT_OBJECTS for t in names):
        return {}
    ranked = d.roles["robot"].detail.get("ranked") or []
    following = {c["candidate"] for c in ranked if (c.get("follows") or {}).get("significant")}
    topics = [t for t in d.roles["objects"].detail.get("topics", []) if t not in following]
    return _object_names(topics)


def robot_by_evidence(
    source: MessageSource, mapping: LogMapping
) -> tuple[LogMapping, list[IngestWarning]]:
    """For ``load``: when nothing names the robot, the discovery's confident choice
    (:func:`evidence_mapping`); otherwise the mapping as it is, nothing read."""
    topics = source.topics()
    if not needs_robot(mapping, topics):
        return mapping, []
    return evidence_mapping(discover(source, mapping), mapping, topics)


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
        role.detail["translation"] = {lab: mapping.action_label(lab) for lab in sorted(seen)}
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
    ranked = robot.detail.get("ranked") or []
    if ranked:
        lines.append("# robot candidates by evidence (score: evidence):")
        for i, c in enumerate(ranked[:5], 1):
            lines.append(
                f"#   {i}. {c['candidate']} ({c['score']:g}: {'; '.join(c['evidence']) or 'none'})"
            )
    sure = robot.detail.get("confidence")
    note = f"   # guess ({sure} confidence): check it" if sure else ""
    if robot.chosen is None:
        lines.append('# robot_topic = "/..."   # or robot_frame = "base_link"')
    elif robot.detail.get("kind") == "frame":
        lines.append(f"robot_frame = {_q(robot.chosen.removeprefix('tf frame '))}{note}")
        if d.world:
            lines.append(f"world_frame = {_q(d.world)}")
    else:
        lines.append(f"robot_topic = {_q(robot.chosen)}{note}")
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
        odd = {k: guess_label(k) for k in trans if k.strip().lower() not in ACTIONS}
        if odd:
            lines += [
                "",
                "# The labels are the actions as they are; to rename or merge some, uncomment:",
                "# [actions]   # label = action (guesses of the paper's left / straight / right)",
            ]
            for lab, guess in odd.items():
                lines.append(f"# {_key(lab.strip().lower())} = {_q(guess or lab.strip().lower())}")
    return "\n".join(lines) + "\n"


def _object_table(topics: list[str]) -> list[str]:
    return [f"{_key(name)} = {_q(t)}" for name, t in _object_names(topics).items()]


def _object_names(topics: list[str]) -> dict[str, str]:
    """``{object name: topic}``, each name from its topic (the whole topic where two
    would share a name or the name would be a bare ``pose``)."""
    out: dict[str, str] = {}
    for t in topics:
        name = _name_from_topic(t)
        if name in out or name in POSE_LEAVES:
            name = t.strip("/").replace("/", "_")
        out[name] = t
    return out
