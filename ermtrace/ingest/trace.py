"""The canonical trace: planar poses per object and the robot's action starts.

:func:`trace_from_source` runs the stages of a message log in order, each in its own
module: the plan (which topic plays which role, :mod:`ermtrace.ingest.topics`), the
read/decode stage (:mod:`ermtrace.ingest.decode`), tf (:mod:`ermtrace.ingest.tf`), the
clean stage (:mod:`ermtrace.ingest.clean`) and the actions stage
(:mod:`ermtrace.ingest.actions`); what the mapping got wrong that only the messages
show is raised at the end, every problem together. Tables in the poses shape give a
:class:`Trace` too (:mod:`ermtrace.ingest.readers.tabular`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import pandas as pd

from ermtrace.ingest import tf
from ermtrace.ingest.actions import actions_of, mark_interrupted
from ermtrace.ingest.clean import poses_frame
from ermtrace.ingest.cmdvel import Segmentation
from ermtrace.ingest.decode import read_messages
from ermtrace.ingest.mapping import ROBOT, LogMapping, MappingError
from ermtrace.ingest.readers.base import MessageSource, TopicInfo
from ermtrace.ingest.topics import TopicPlan, element_problems, is_glob, resolve
from ermtrace.ingest.warning import IngestWarning


@dataclass
class Trace:
    """Poses and actions of one run, plus what the log said about itself.

    ``poses``: ``t`` (s), ``object``, ``x``, ``y`` (m), ``yaw`` (rad), ``t_ns`` (int);
    ``actions``: ``t``, ``step``, ``action``, ``interrupted``, ``t_ns``;
    ``static_objects``: bodies from static transforms, whose pose never ages.
    """

    poses: pd.DataFrame
    actions: pd.DataFrame
    metadata: dict[str, Any] = field(default_factory=dict)
    behaviours: dict[str, str] | None = None
    test_set: pd.DataFrame | None = None
    topics: list[TopicInfo] = field(default_factory=list)
    resolved: dict[str, Any] = field(default_factory=dict)
    warnings: list[IngestWarning] = field(default_factory=list)
    expected_objects: list[str] = field(default_factory=list)
    static_objects: set[str] = field(default_factory=set)


def trace_from_source(source: MessageSource, mapping: LogMapping) -> Trace:
    """Read the mapped topics of ``source`` into a clean :class:`Trace`."""
    path = source.path
    topics = source.topics()
    plan = resolve(mapping, topics, path)
    msgs = read_messages(
        source,
        plan,
        mapping.stamp == "header",
        {"action": mapping.action_field, "bumper": mapping.bumper_field},
    )
    tree = tf.tree_of(msgs.tf_edges, msgs.tf_static_edges)
    topic_bodies = {mapping.display_name(n) for n in msgs.poses}  # before tf adds its own
    warnings = list(plan.warnings)
    frames = tf.add_world_bodies(tree, mapping, msgs.poses, warnings) if plan.tf_topics else None
    static = frames.static if frames is not None else set()
    poses = poses_frame(msgs.poses, mapping, path, warnings, static)
    # what the mapping got wrong that only the messages show, reported together
    problems = element_problems(plan, msgs.elements)
    if ROBOT not in set(poses["object"].unique()):
        problems.append(_no_robot_pose(plan, mapping, tree, frames))
    actions, seg = actions_of(plan, mapping, msgs.actions, msgs.twists, path, warnings, problems)
    if problems:
        raise MappingError(path, problems)
    actions = mark_interrupted(actions, msgs.bumper)
    return Trace(
        poses=poses,
        actions=actions,
        topics=topics,
        resolved=_resolved(plan, mapping, seg, frames, poses, msgs.elements, topic_bodies),
        warnings=warnings,
        expected_objects=_expected_objects(plan, mapping),
        static_objects=static,
    )


def _no_robot_pose(
    plan: TopicPlan, mapping: LogMapping, tree: tf.Tree, frames: tf.TfBodies | None
) -> str:
    if plan.robot_topic:
        return f"the robot ({plan.robot_topic}) has no valid pose in the log"
    world = frames.world if frames is not None else None
    return tf.no_robot_frame(mapping.robot_frame or "", tree, world)


def _expected_objects(plan: TopicPlan, mapping: LogMapping) -> list[str]:
    """The bodies the mapping asks for by name (globs excepted; an array topic's
    elements only where ``array_names`` names them), robot first."""
    expected = [ROBOT]
    for topic, name in plan.object_topics.items():
        expected += plan.element_names.get(topic, ()) if topic in plan.array_topics else [name]
    if mapping.object_frames:
        expected += [f.lstrip("/") for f in mapping.object_frames if not is_glob(f)]
    return list(dict.fromkeys(mapping.display_name(e) for e in expected))


def _resolved(
    plan: TopicPlan,
    mapping: LogMapping,
    seg: Segmentation | None,
    frames: tf.TfBodies | None,
    poses: pd.DataFrame,
    elements: dict[str, dict[str, int]],
    topic_bodies: set[str],
) -> dict[str, Any]:
    """What the mapping resolved to, as reports and ``ermtrace inspect`` show it (an array
    topic once per body it held; ``topic_bodies``: the bodies pose topics carried, not
    tf)."""
    objects: dict[str, str] = {}
    for topic, name in plan.object_topics.items():
        if topic not in plan.array_topics:
            objects[mapping.display_name(name)] = topic
            continue
        bodies = [*plan.element_names.get(topic, ()), *elements.get(topic, {})]
        for body in dict.fromkeys(bodies):
            if body != ROBOT:
                objects[mapping.display_name(body)] = topic
    resolved: dict[str, Any] = {
        "robot": plan.robot_topic
        or f"tf frame {mapping.robot_frame} on {', '.join(plan.tf_topics)}",
        "objects": objects,
        "tf_topics": plan.tf_topics,
        "actions": plan.action_topic
        or f"{plan.cmd_vel_topic} (dead band {mapping.dead_band} rad/s)",
        "bumper": plan.bumper_topic,
    }
    if mapping.actions:
        resolved["action_labels"] = ", ".join(f"{k} -> {v}" for k, v in mapping.actions.items())
    if seg is not None:
        resolved["cmd_vel"] = {
            "command_period_s": seg.command_period_s,
            "runs": len(seg.runs),
            "steps": len(seg.starts_ns),
            "step_period_s": mapping.step_period,
            "ambiguous_runs": seg.ambiguous,
            "merged_steps": seg.merged,
            "suggested_step_period_s": seg.suggested_period_s,
        }
    if frames is not None:
        resolved["world_frame"] = frames.world
        resolved["tf_objects"] = sorted(
            set(poses["object"].unique()) - {ROBOT} - set(resolved["objects"]) - topic_bodies
        )
        resolved["tf_chains"] = {
            (k if k == ROBOT else mapping.display_name(k)): v
            for k, v in frames.chains.items()
            if v.count("->") > 1
        }
        resolved["static"] = sorted(frames.static)
    return resolved
