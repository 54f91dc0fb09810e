"""Robot runs written with the Foxglove SDK (``foxglove-sdk``), the way a non-ROS robot
stack writes MCAP: Foxglove's protobuf schemas for the poses and JSON channels with the
writer's own schemas for the actions and the bumper. A second writer, ``mcap``'s Writer
with ``mcap-protobuf-support`` and ``foxglove-schemas-protobuf``, writes the same run.

Each body follows :class:`~tests.ingest.synth.Synth`'s analytic trajectory, so the
expected observations come from the trajectories, not from ermtrace."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import foxglove
from foxglove.channels import (
    FrameTransformsChannel,
    PoseInFrameChannel,
    PosesInFrameChannel,
    SceneUpdateChannel,
)
from foxglove.messages import (
    ArrowPrimitive,
    CubePrimitive,
    FrameTransform,
    FrameTransforms,
    Pose,
    PoseInFrame,
    PosesInFrame,
    Quaternion,
    SceneEntity,
    SceneUpdate,
    Timestamp,
    Vector3,
)

from .synth import NS, OBJECTS, Synth, quat

VARIANTS = ("tf", "pose", "poses", "scene")
"""How the bodies are carried: ``tf`` FrameTransforms on /tf (the robot ``base_link``,
box_a once on /tf_static), ``pose`` one PoseInFrame topic per body, ``poses`` the robot's
PoseInFrame and the objects in one PosesInFrame (in :data:`POSES_ORDER`), ``scene`` the
robot's PoseInFrame and one SceneUpdate entity per object (id = its name)."""
POSES_ORDER = ("rover", "box_a", "ball")
ACTION_SCHEMA = {"type": "object", "properties": {"label": {"type": "string"}}}
BUMPER_SCHEMA = {"type": "object", "properties": {"pressed": {"type": "boolean"}}}
BUMPER_AT = (2 * NS + NS // 2, 5 * NS + NS // 4)
"""When the bumper reads pressed (one message each; it reads released every 0.5 s)."""


def stamp(t_ns: int) -> Timestamp:
    return Timestamp(sec=t_ns // NS, nsec=t_ns % NS)


def fg_pose(x: float, y: float, yaw: float) -> Pose:
    qx, qy, qz, qw = quat(yaw)
    return Pose(position=Vector3(x=x, y=y, z=0.0), orientation=Quaternion(x=qx, y=qy, z=qz, w=qw))


def transform(t_ns: int, child: str, x: float, y: float, yaw: float) -> FrameTransform:
    qx, qy, qz, qw = quat(yaw)
    return FrameTransform(
        timestamp=stamp(t_ns),
        parent_frame_id="world",
        child_frame_id=child,
        translation=Vector3(x=x, y=y, z=0.0),
        rotation=Quaternion(x=qx, y=qy, z=qz, w=qw),
    )


def entity(t_ns: int, name: str, x: float, y: float, yaw: float) -> SceneEntity:
    """An object drawn as a cube at its pose (and an arrow beside it, which is not the
    entity's pose: the first primitive's, cubes first, is)."""
    return SceneEntity(
        timestamp=stamp(t_ns),
        frame_id="world",
        id=name,
        cubes=[CubePrimitive(pose=fg_pose(x, y, yaw), size=Vector3(x=0.3, y=0.3, z=0.3))],
        arrows=[ArrowPrimitive(pose=fg_pose(x + 5.0, y, 0.0))],
    )


def write_foxglove_mcap(s: Synth, path: Path, variant: str, bumper: bool = True) -> None:
    """A run written with ``foxglove.open_mcap``: poses as ``variant`` says, actions as
    ``{"label": ...}`` on /planner/action (JSON, the writer's own schema), the bumper as
    ``{"pressed": ...}`` on /safety/contact."""
    ctx = foxglove.Context()
    writer = foxglove.open_mcap(path, allow_overwrite=True, context=ctx)
    action = foxglove.Channel("/planner/action", schema=ACTION_SCHEMA, context=ctx)
    contact = foxglove.Channel("/safety/contact", schema=BUMPER_SCHEMA, context=ctx)
    poses: dict[str, Any] = {}
    if variant == "tf":
        tf = FrameTransformsChannel("/tf", context=ctx)
        tf_static = FrameTransformsChannel("/tf_static", context=ctx)
        tf_static.log(FrameTransforms(transforms=[transform(0, "box_a", *s.pose("box_a", 0))]))
    else:
        poses["robot"] = PoseInFrameChannel("/learner/pose", context=ctx)
    if variant == "pose":
        for name in OBJECTS:
            poses[name] = PoseInFrameChannel(f"/tracked/{name}/pose", context=ctx)
    many: Any = None
    if variant == "poses":
        many = PosesInFrameChannel("/tracked", context=ctx)
    elif variant == "scene":
        many = SceneUpdateChannel("/scene", context=ctx)
    starts = dict(s.actions)
    for t in s.sample_ns.tolist():
        if variant == "tf":
            frames = {"base_link": "robot", "ball": "ball", "rover": "rover"}
            trs = [transform(t, f, *s.pose(body, t)) for f, body in frames.items()]
            tf.log(FrameTransforms(transforms=trs), log_time=t)
        for body, ch in poses.items():
            ch.log(
                PoseInFrame(timestamp=stamp(t), frame_id="world", pose=fg_pose(*s.pose(body, t))),
                log_time=t,
            )
        if variant == "poses":
            msg = PosesInFrame(
                timestamp=stamp(t),
                frame_id="world",
                poses=[fg_pose(*s.pose(n, t)) for n in POSES_ORDER],
            )
            many.log(msg, log_time=t)
        elif variant == "scene":
            ents = [entity(t, n, *s.pose(n, t)) for n in OBJECTS]
            many.log(SceneUpdate(entities=ents), log_time=t)
        if t in starts:
            action.log({"label": starts[t]}, log_time=t)
    if bumper:
        for t in sorted({*range(0, s.seconds * NS, NS // 2), *BUMPER_AT}):
            contact.log({"pressed": t in BUMPER_AT}, log_time=t)
    writer.close()


def write_protobuf_mcap(s: Synth, path: Path) -> None:
    """The ``pose`` variant written with ``mcap``'s Writer, the schemas registered by
    ``mcap-protobuf-support`` from ``foxglove-schemas-protobuf``'s classes, and the actions
    as JSON ``{"data": ...}`` on a channel with no schema at all."""
    from foxglove_schemas_protobuf.PoseInFrame_pb2 import PoseInFrame as PbPoseInFrame
    from mcap.writer import Writer
    from mcap_protobuf.schema import register_schema

    with path.open("wb") as f:
        w = Writer(f)
        w.start()
        sid = register_schema(w, PbPoseInFrame)
        chans = {
            body: w.register_channel(
                "/learner/pose" if body == "robot" else f"/tracked/{body}/pose", "protobuf", sid
            )
            for body in ("robot", *OBJECTS)
        }
        action = w.register_channel("/planner/action", "json", 0)
        starts = dict(s.actions)
        for t in s.sample_ns.tolist():
            for body, ch in chans.items():
                x, y, yaw = s.pose(body, t)
                msg = PbPoseInFrame(frame_id="world")
                msg.timestamp.FromNanoseconds(t)
                msg.pose.position.x, msg.pose.position.y = x, y
                o = msg.pose.orientation
                o.x, o.y, o.z, o.w = quat(yaw)
                w.add_message(ch, log_time=t, data=msg.SerializeToString(), publish_time=t)
            if t in starts:
                data = json.dumps({"data": starts[t]}).encode()
                w.add_message(action, log_time=t, data=data, publish_time=t)
        w.finish()
