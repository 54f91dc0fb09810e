"""Which topic of a log plays which role: the mapping matched against the log's topics.

:func:`plan_topics` collects every problem (an explicitly named topic that is missing or
of the wrong type, a glob that matches nothing, two topics naming one object, ...) instead
of stopping at the first; :func:`resolve` raises them together as one error. Object names
come from the topics themselves (:func:`glob_name`, ``/mocap/box1/pose`` → ``box1``).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

from ermtrace.ingest import messages as m
from ermtrace.ingest.mapping import (
    DEFAULT_ACTION_TOPIC,
    DEFAULT_BUMPER_TOPIC,
    DEFAULT_CMD_VEL_TOPIC,
    DEFAULT_OBJECTS,
    DEFAULT_ROBOT_TOPIC,
    DEFAULT_TF_TOPICS,
    METADATA_TOPIC,
    ROBOT,
    LogMapping,
    MappingError,
)
from ermtrace.ingest.readers.base import TopicInfo
from ermtrace.ingest.warning import IngestWarning, WarningKind

POSE_LEAVES = ("pose", "pose2d", "odom", "odometry", "ground_truth")

# ---------------------------------------------------------------- object names from topics


def _glob_regex(pattern: str) -> re.Pattern[str]:
    """``*`` matches within one topic segment, ``**`` across segments."""
    out = []
    i = 0
    while i < len(pattern):
        if pattern.startswith("**", i):
            out.append("(.+)")
            i += 2
        elif pattern[i] == "*":
            out.append("([^/]*)")
            i += 1
        elif pattern[i] == "?":
            out.append("([^/])")
            i += 1
        else:
            out.append(re.escape(pattern[i]))
            i += 1
    return re.compile("".join(out) + r"\Z")


def glob_name(pattern: str, topic: str) -> str | None:
    """The object a glob names in ``topic``: the whole topic segments its wildcards touch
    (``/mocap/crate_*/pose`` → ``crate_a``), a repeated segment once
    (``/vicon/*/*`` on ``/vicon/crate_a/crate_a`` → ``crate_a``), a trailing ``pose`` /
    ``odom`` / ... dropped when other segments remain. ``None`` if it does not match."""
    mt = _glob_regex(pattern).match(topic)
    if mt is None:
        return None
    # the segments (between '/') that any wildcard's match overlaps, whole
    segs, pos = [], 0
    for seg in topic.split("/"):
        segs.append((pos, pos + len(seg), seg))
        pos += len(seg) + 1
    spans = [mt.span(g) for g in range(1, (mt.lastindex or 0) + 1)]
    touched = [
        i
        for i, (lo, hi, seg) in enumerate(segs)
        if seg and any(_touches(gs, ge, lo, hi) for gs, ge in spans)
    ]
    picked = [segs[i][2] for i in touched]
    names: list[str] = []
    for seg in picked:
        if not names or names[-1] != seg:
            names.append(seg)
    if len(names) > 1 and names[-1] in POSE_LEAVES:
        names.pop()
    return "/".join(names) if names else _name_from_topic(topic)


def _touches(gs: int, ge: int, lo: int, hi: int) -> bool:
    """Does a match ``[gs, ge)`` (possibly empty) fall in the segment ``[lo, hi)``?"""
    return gs < hi and ge > lo if ge > gs else lo <= gs <= hi


def _name_from_topic(topic: str) -> str:
    """Object name for a literal topic: ``/mocap/box1/pose`` → ``box1``, ``/box1`` → ``box1``."""
    parts = [p for p in topic.split("/") if p]
    if len(parts) >= 2 and parts[-1] in POSE_LEAVES:
        return parts[-2]
    return parts[-1] if parts else topic


def is_glob(s: str) -> bool:
    """Does a topic or frame name of the mapping contain wildcards?"""
    return any(ch in s for ch in "*?[")


# ---------------------------------------------------------------- the plan


@dataclass
class TopicPlan:
    """The topic of each role (``None``: the log or the mapping gives none), the
    ``object_topics`` as ``{topic: raw object name}`` (for a topic of many bodies, the
    name its elements are named under), ``element_names`` the mapping's names for the
    elements of array topics (``array_names``), and what matching found."""

    robot_topic: str | None = None
    object_topics: dict[str, str] = field(default_factory=dict)
    element_names: dict[str, tuple[str, ...]] = field(default_factory=dict)
    array_topics: set[str] = field(default_factory=set)
    tf_topics: list[str] = field(default_factory=list)
    action_topic: str | None = None
    cmd_vel_topic: str | None = None
    bumper_topic: str | None = None
    warnings: list[IngestWarning] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)


class _LogTopics:
    """The log's topics by name; :meth:`need` checks one the mapping names and records
    in ``problems`` why it cannot serve."""

    def __init__(self, topics: list[TopicInfo], problems: list[str]) -> None:
        self.topics = topics
        self.by_topic = {t.topic: t for t in topics}
        self.problems = problems

    def __contains__(self, topic: str) -> bool:
        return topic in self.by_topic

    def typed(self, kinds: frozenset[str]) -> list[TopicInfo]:
        return _typed(self.topics, kinds)

    def has_type(self, topic: str, kinds: frozenset[str]) -> bool:
        return topic in self.by_topic and m.normalise_type(self.by_topic[topic].msgtype) in kinds

    def need(self, topic: str, role: str, kinds: frozenset[str] | None) -> str | None:
        """``topic`` when the log has it with one of the message types ``kinds``, else None
        and a problem saying why (with the candidates the log does have)."""
        if topic not in self.by_topic:
            cands = self.typed(kinds) if kinds else self.topics
            self.problems.append(
                f"{role} topic {topic} is not in the log ({_topic_list(cands, _kind_name(kinds))})"
            )
            return None
        msgtype = self.by_topic[topic].msgtype
        if kinds is not None and not msgtype:
            self.problems.append(
                f"{role} topic {topic} has no schema, so its message type is unknown"
            )
            return None
        if kinds is not None and m.normalise_type(msgtype) not in kinds:
            self.problems.append(
                f"{role} topic {topic} has type {msgtype}, expected one of {', '.join(sorted(kinds))}"
            )
            return None
        return topic


def plan_topics(mapping: LogMapping, topics: list[TopicInfo]) -> TopicPlan:
    """Match the mapping against the log's topics, collecting every problem in
    ``problems`` instead of stopping at the first."""
    plan = TopicPlan(problems=list(mapping.problems))
    log = _LogTopics(topics, plan.problems)
    if mapping.uses_tf:
        plan.tf_topics = _tf_topics(mapping, log)
    if mapping.robot_frame is None:
        plan.robot_topic = _robot_topic(mapping, log)
    plan.object_topics = _object_topics(mapping, log, plan)
    plan.array_topics = {
        t for t in plan.object_topics if t in log and m.is_multi_pose_type(log.by_topic[t].msgtype)
    }
    plan.element_names = _element_names(mapping, log, plan)
    _check_object_names(plan, log)
    _plan_actions(plan, mapping, log)
    _plan_bumper(plan, mapping, log)
    return plan


def resolve(mapping: LogMapping, topics: list[TopicInfo], path: Path) -> TopicPlan:
    """:func:`plan_topics`, raising one :class:`InputError` that lists every problem."""
    plan = plan_topics(mapping, topics)
    if plan.problems:
        raise MappingError(path, plan.problems)
    return plan


def _tf_topics(mapping: LogMapping, log: _LogTopics) -> list[str]:
    """The tf topics to read: the mapping's (each must be a tf carrier) or the defaults the
    log has."""
    found = [t for t in (mapping.tf_topics or DEFAULT_TF_TOPICS) if t in log]
    for t in mapping.tf_topics or ():
        log.need(t, "tf", m.TF_CARRIERS)
    if not found and not mapping.tf_topics:
        log.problems.append(
            f"frames were mapped but the log has no tf topic ({_topic_list(log.topics)})"
        )
    return found


def _robot_topic(mapping: LogMapping, log: _LogTopics) -> str | None:
    """The robot's pose topic: the mapping's, else the default one (a robot tracked by a
    tf frame has none)."""
    if mapping.robot_topic is not None:
        return log.need(mapping.robot_topic, "robot pose", m.TOPIC_POSE_TYPES)
    if DEFAULT_ROBOT_TOPIC in log:
        return log.need(DEFAULT_ROBOT_TOPIC, "robot pose", m.TOPIC_POSE_TYPES)
    tf_carriers = log.typed(m.TF_TYPES)
    hint = (
        f"; tf topics {', '.join(t.topic for t in tf_carriers)} carry frames (ermtrace inspect lists them)"
        if tf_carriers
        else ""
    )
    log.problems.append(
        f"no robot pose: {DEFAULT_ROBOT_TOPIC} is not in the log; name it with --robot-topic "
        f"or --robot-frame ({_topic_list(log.typed(m.TOPIC_POSE_TYPES), 'pose topics')}){hint}"
    )
    return None


def _object_topics(mapping: LogMapping, log: _LogTopics, plan: TopicPlan) -> dict[str, str]:
    """``{topic: raw object name}`` for the mapping's objects: a table ``name = topic``,
    or topics and globs (the default globs when neither objects nor frames are mapped)."""
    objects = mapping.objects
    if objects is None and not mapping.uses_tf:
        objects = DEFAULT_OBJECTS
    found: dict[str, str] = {}
    if isinstance(objects, dict):
        for name, topic in objects.items():
            got = log.need(topic, f"object {name!r} pose", m.OBJECT_POSE_TYPES)
            if got:
                found[got] = name
        return found
    for pattern in objects or ():
        if not is_glob(pattern):
            got = log.need(pattern, "object pose", m.OBJECT_POSE_TYPES)
            if got:
                found[got] = _name_from_topic(pattern)
            continue
        hits = _glob_objects(pattern, log.topics, plan)
        found.update(hits)
        if not hits and (mapping.objects is not None or not mapping.uses_tf):
            log.problems.append(
                f"no pose topic matches the object pattern {pattern} "
                f"({_topic_list(log.typed(m.OBJECT_POSE_TYPES), 'pose topics')})"
            )
    return found


def _glob_objects(pattern: str, topics: list[TopicInfo], plan: TopicPlan) -> dict[str, str]:
    """The pose topics (one body a message or many; not the robot's, not tf) that
    ``pattern`` matches, with the object name each gives."""
    hits: dict[str, str] = {}
    for t in topics:
        name = glob_name(pattern, t.topic)
        if name is None or t.topic == plan.robot_topic or not m.is_object_pose_type(t.msgtype):
            continue
        if m.normalise_type(t.msgtype) in m.TF_TYPES or t.topic in plan.tf_topics:
            continue
        hits[t.topic] = name
    return hits


def _element_names(
    mapping: LogMapping, log: _LogTopics, plan: TopicPlan
) -> dict[str, tuple[str, ...]]:
    """The mapping's ``array_names`` for the planned array topics; a topic that is not a
    mapped object topic of an array type without ids is a problem."""
    out: dict[str, tuple[str, ...]] = {}
    for topic, names in mapping.array_names.items():
        if topic not in plan.object_topics:
            log.problems.append(
                f"array_names names {topic}, which is not an object topic of the mapping "
                f"({_topic_list(log.typed(m.INDEXED_POSE_TYPES), 'array topics')})"
            )
        elif not log.has_type(topic, m.INDEXED_POSE_TYPES):
            log.problems.append(
                f"array_names names {topic}, of type {log.by_topic[topic].msgtype}: only arrays "
                f"without ids ({', '.join(sorted(m.INDEXED_POSE_TYPES))}) take names; "
                "the others are named by their ids"
            )
        elif "" in names or len(set(names)) != len(names):
            log.problems.append(f"array_names {topic}: names must be distinct and not empty")
        else:
            out[topic] = names
    return out


def element_name(plan: TopicPlan, topic: str, msgtype: str, element: str) -> str:
    """The raw object name of one element of a many-bodies topic: the mapping's name for
    its index (``array_names``), else :func:`~ermtrace.ingest.messages.element_object`."""
    names = plan.element_names.get(topic)
    if names is not None and element.isdigit() and int(element) < len(names):
        return names[int(element)]
    return m.element_object(plan.object_topics.get(topic, ""), msgtype, element)


def _check_object_names(plan: TopicPlan, log: _LogTopics) -> None:
    """An object may not take the robot's name, nor two topics (or named array elements)
    one name. A topic of many bodies names none itself: its elements are checked when
    they are read (:func:`element_problems`), except those ``array_names`` names."""
    by_name: dict[str, str] = {}
    problems = plan.problems
    named: list[tuple[str, str]] = []
    for topic, name in plan.object_topics.items():
        if topic in plan.array_topics:
            named += [(topic, n) for n in plan.element_names.get(topic, ())]
        else:
            named.append((topic, name))
    for topic, name in named:
        if name == ROBOT:
            problems.append(
                f"object topic {topic} is named {ROBOT!r}, the learner's name; rename it"
            )
        elif name in by_name and by_name[name] != topic:
            problems.append(
                f"topics {by_name[name]} and {topic} both name object {name!r}; list them as a table name = topic"
            )
        by_name[name] = topic


def element_problems(plan: TopicPlan, elements: dict[str, dict[str, int]]) -> list[str]:
    """What the bodies read from many-bodies topics (``{topic: {object: samples}}``) get
    wrong as names: the robot's name, or a name that another topic (or another array)
    gives too. Checked after reading, since only the messages hold the ids."""
    owner: dict[str, str] = {}
    for topic, name in plan.object_topics.items():
        if topic not in plan.array_topics:
            owner[name] = topic
    problems = []
    for topic, names in elements.items():
        for name in names:
            if name == ROBOT:
                problems.append(
                    f"object {name!r} of {topic} takes the learner's name {ROBOT!r}; "
                    "it cannot be read as an object"
                )
            elif name in owner and owner[name] != topic:
                problems.append(
                    f"object {name!r} is named by both {owner[name]} and {topic}; "
                    "map only one of them"
                )
            else:
                owner[name] = topic
    return problems


def _plan_actions(plan: TopicPlan, mapping: LogMapping, log: _LogTopics) -> None:
    """Action labels (String) or velocity commands (Twist): the mapping's choice, else
    the default action topic, else the default cmd_vel topic."""
    if mapping.action_topic is not None:
        kinds = _field_kinds(log, mapping.action_topic, mapping.action_field, m.STRING_TYPES)
        plan.action_topic = log.need(mapping.action_topic, "action", kinds)
    elif mapping.cmd_vel_topic is not None:
        plan.cmd_vel_topic = log.need(mapping.cmd_vel_topic, "cmd_vel", m.TWIST_TYPES)
    elif DEFAULT_ACTION_TOPIC in log:
        kinds = _field_kinds(log, DEFAULT_ACTION_TOPIC, mapping.action_field, m.STRING_TYPES)
        plan.action_topic = log.need(DEFAULT_ACTION_TOPIC, "action", kinds)
    elif DEFAULT_CMD_VEL_TOPIC in log:
        plan.cmd_vel_topic = log.need(DEFAULT_CMD_VEL_TOPIC, "cmd_vel", m.TWIST_TYPES)
        plan.warnings.append(
            IngestWarning(
                WarningKind.MISSING_TOPIC,
                DEFAULT_ACTION_TOPIC,
                f"no {DEFAULT_ACTION_TOPIC}: actions discretised from {DEFAULT_CMD_VEL_TOPIC}",
            )
        )
    else:
        strings, twists = log.typed(m.STRING_TYPES), log.typed(m.TWIST_TYPES)
        cands = [t.topic for t in strings if t.topic != METADATA_TOPIC] + [t.topic for t in twists]
        plan.problems.append(
            f"no actions: neither {DEFAULT_ACTION_TOPIC} nor {DEFAULT_CMD_VEL_TOPIC} is in the log; "
            "name one with --action-topic (String labels) or --cmd-vel-topic (Twist) "
            f"(candidates: {', '.join(cands) if cands else 'none: the log has no String or Twist topic'})"
        )


def _plan_bumper(plan: TopicPlan, mapping: LogMapping, log: _LogTopics) -> None:
    """The bumper (Bool) is optional: a missing one is a warning, never a problem, except
    when the mapping names a topic of another type."""
    bools = [t.topic for t in log.typed(m.BOOL_TYPES)]
    if mapping.bumper_topic is not None:
        if mapping.bumper_topic not in log:
            plan.warnings.append(
                IngestWarning(
                    WarningKind.MISSING_TOPIC,
                    mapping.bumper_topic,
                    f"bumper topic {mapping.bumper_topic} is not in the log: no step is marked interrupted "
                    f"({'Bool topics: ' + ', '.join(bools) if bools else 'the log has no Bool topic'})",
                )
            )
        else:
            kinds = _field_kinds(log, mapping.bumper_topic, mapping.bumper_field, m.BOOL_TYPES)
            plan.bumper_topic = log.need(mapping.bumper_topic, "bumper", kinds)
    elif log.has_type(DEFAULT_BUMPER_TOPIC, m.BOOL_TYPES):
        plan.bumper_topic = DEFAULT_BUMPER_TOPIC
    elif bools:
        plan.warnings.append(
            IngestWarning(
                WarningKind.UNUSED_TOPIC,
                DEFAULT_BUMPER_TOPIC,
                f"no bumper: {DEFAULT_BUMPER_TOPIC} is not in the log, so no step is marked interrupted; "
                f"Bool topics that could be one: {', '.join(bools)} (set bumper_topic)",
            )
        )


def _field_kinds(
    log: _LogTopics, topic: str, field_name: str, kinds: frozenset[str]
) -> frozenset[str] | None:
    """The types an action or bumper ``topic`` may have: any (``None``) when the mapping
    names another field than ``data`` (``action_field``, ``bumper_field``) or the channel
    is self-describing (json, protobuf: its schema's name says nothing), else ``kinds``."""
    info = log.by_topic.get(topic)
    if field_name != "data" or (info is not None and info.encoding in m.FIELD_ENCODINGS):
        return None
    return kinds


# ---------------------------------------------------------------- messages


def _typed(topics: list[TopicInfo], kinds: frozenset[str]) -> list[TopicInfo]:
    return [t for t in topics if t.msgtype and m.normalise_type(t.msgtype) in kinds]


def _kind_name(kinds: frozenset[str] | None) -> str:
    if kinds is None:
        return "topics"
    if kinds <= m.STRING_TYPES:
        return "String topics"
    if kinds <= m.TWIST_TYPES:
        return "Twist topics"
    if kinds <= m.BOOL_TYPES:
        return "Bool topics"
    if kinds <= m.TF_CARRIERS:
        return "tf topics"
    return "pose topics"


def _topic_list(topics: list[TopicInfo], what: str = "topics", limit: int = 12) -> str:
    names = [t.topic for t in topics]
    if not names:
        return f"it has no {what}"
    more = f", ... {len(names) - limit} more" if len(names) > limit else ""
    return f"{what}: " + ", ".join(names[:limit]) + more
