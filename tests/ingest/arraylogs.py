"""Logs of turtlesim and of many objects on one topic (PoseArray, MarkerArray,
Detection3DArray), written with other projects' writers (rosbags' ROS 1 and ROS 2
Writers, ``mcap`` with ``mcap-ros2-support``) from :class:`~tests.ingest.synth.Synth`'s
analytic trajectories, and the observations those trajectories give, computed here
independently of ermtrace. Each type's definition is the test's own text (rosbags'
standard stores have no turtlesim, vision_msgs or ROS 1 ``tf/tfMessage``)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from mcap_ros2.writer import Writer as Ros2McapWriter
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import Writer as Writer2
from rosbags.typesys import get_types_from_msg

from .synth import NS, Msgs, Synth, observation

TURTLE_POSE = (
    "float32 x\nfloat32 y\nfloat32 theta\n\nfloat32 linear_velocity\nfloat32 angular_velocity\n"
)
VISION_ROS2 = {
    "vision_msgs/msg/ObjectHypothesis": "string class_id\nfloat64 score\n",
    "vision_msgs/msg/ObjectHypothesisWithPose": (
        "vision_msgs/ObjectHypothesis hypothesis\ngeometry_msgs/PoseWithCovariance pose\n"
    ),
    "vision_msgs/msg/BoundingBox3D": "geometry_msgs/Pose center\ngeometry_msgs/Vector3 size\n",
    "vision_msgs/msg/Detection3D": (
        "std_msgs/Header header\nvision_msgs/ObjectHypothesisWithPose[] results\n"
        "vision_msgs/BoundingBox3D bbox\nstring id\n"
    ),
    "vision_msgs/msg/Detection3DArray": "std_msgs/Header header\nvision_msgs/Detection3D[] detections\n",
}
VISION_ROS1 = {  # ROS 1 vision_msgs with the tracking fields (noetic releases)
    "vision_msgs/msg/ObjectHypothesisWithPose": (
        "int64 id\nfloat64 score\ngeometry_msgs/PoseWithCovariance pose\n"
    ),
    "vision_msgs/msg/BoundingBox3D": "geometry_msgs/Pose center\ngeometry_msgs/Vector3 size\n",
    "vision_msgs/msg/Detection3D": (
        "Header header\nvision_msgs/ObjectHypothesisWithPose[] results\n"
        "vision_msgs/BoundingBox3D bbox\nsensor_msgs/PointCloud2 source_cloud\n"
        "bool is_tracking\nstring tracking_id\n"
    ),
    "vision_msgs/msg/Detection3DArray": "Header header\nvision_msgs/Detection3D[] detections\n",
}


def f32(v: float) -> float:
    return float(np.float32(v))


def expected(
    s: Synth,
    objects: dict[str, str],
    robot: str = "robot",
    round32: bool = False,
    missing: Callable[[str, int], bool] = lambda name, step: False,
) -> pd.DataFrame:
    """Observations from the trajectories: ``objects`` maps each name in the log to the
    Synth body it follows; ``round32``: poses as float32 carry them (turtlesim);
    ``missing(name, step)``: the object has no sample near that step (a gap)."""

    def pose(body: str, t: int) -> tuple[float, float, float]:
        p = s.pose(body, t)
        return tuple(f32(v) for v in p) if round32 else p  # type: ignore[return-value]

    rows = []
    for step, (t_ns, action) in enumerate(s.actions):
        robot_pose = pose(robot, t_ns)
        for name in sorted(objects):
            if missing(name, step):
                continue
            rows.append(observation(step, name, robot_pose, pose(objects[name], t_ns), action))
    return pd.DataFrame(rows)


def assert_observations(result: Any, want: pd.DataFrame) -> None:
    got = result.observations
    assert got["step"].tolist() == want["step"].tolist()
    assert got["object"].tolist() == want["object"].tolist()
    np.testing.assert_allclose(got["dist"], want["dist"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(got["ang"], want["ang"], rtol=0, atol=1e-7)
    assert got["action"].tolist() == want["action"].tolist()


class ArrayMsgs(Msgs):
    """:class:`Msgs` with turtlesim, tf/tfMessage (ROS 1), visualization_msgs and
    vision_msgs builders."""

    def __init__(self, ros1: bool) -> None:
        super().__init__(ros1)
        self.store.register(get_types_from_msg(TURTLE_POSE, "turtlesim/msg/Pose"))
        if ros1:
            self.store.register(
                get_types_from_msg(
                    "geometry_msgs/TransformStamped[] transforms\n", "tf/msg/tfMessage"
                )
            )
        for name, text in (VISION_ROS1 if ros1 else VISION_ROS2).items():
            self.store.register(get_types_from_msg(text, name))

    def turtle(self, x: float, y: float, theta: float) -> Any:
        return self.T["turtlesim/msg/Pose"](
            x=x, y=y, theta=theta, linear_velocity=0.2, angular_velocity=0.0
        )

    def tf_message(self, transforms: list[Any]) -> Any:
        return self.T["tf/msg/tfMessage" if self.ros1 else "tf2_msgs/msg/TFMessage"](
            transforms=transforms
        )

    def pose_array(self, t_ns: int, poses: list[tuple[float, float, float]]) -> Any:
        return self.T["geometry_msgs/msg/PoseArray"](
            header=self.header(t_ns, "mocap"), poses=[self.pose(*p) for p in poses]
        )

    def marker(
        self, t_ns: int, ns: str, mid: int, pose: tuple[float, float, float], action: int = 0
    ) -> Any:
        T = self.T
        v = T["geometry_msgs/msg/Vector3"](x=0.1, y=0.1, z=0.1)
        color = T["std_msgs/msg/ColorRGBA"](r=1.0, g=0.0, b=0.0, a=1.0)
        fields: dict[str, Any] = dict(
            header=self.header(t_ns, "map"),
            ns=ns,
            id=mid,
            type=1,
            action=action,
            pose=self.pose(*pose),
            scale=v,
            color=color,
            lifetime=T["builtin_interfaces/msg/Duration"](sec=0, nanosec=0),
            frame_locked=False,
            points=[],
            colors=[],
            text="",
            mesh_resource="",
            mesh_use_embedded_materials=False,
        )
        have = T["visualization_msgs/msg/Marker"].__dataclass_fields__
        if "texture_resource" in have:  # ROS 2 Iron and later
            fields.update(
                texture_resource="",
                texture=T["sensor_msgs/msg/CompressedImage"](
                    header=self.header(0), format="", data=np.zeros(0, np.uint8)
                ),
                uv_coordinates=[],
                mesh_file=T["visualization_msgs/msg/MeshFile"](
                    filename="", data=np.zeros(0, np.uint8)
                ),
            )
        return T["visualization_msgs/msg/Marker"](**{k: v for k, v in fields.items() if k in have})

    def marker_array(self, markers: list[Any]) -> Any:
        return self.T["visualization_msgs/msg/MarkerArray"](markers=markers)

    def detection(self, t_ns: int, ident: str, pose: tuple[float, float, float]) -> Any:
        T = self.T
        pwc = T["geometry_msgs/msg/PoseWithCovariance"](
            pose=self.pose(*pose), covariance=np.zeros(36)
        )
        size = T["geometry_msgs/msg/Vector3"](x=0.3, y=0.3, z=0.3)
        bbox = T["vision_msgs/msg/BoundingBox3D"](center=self.pose(*pose), size=size)
        if self.ros1:  # the id is the first hypothesis' (int64); tracking_id left empty
            hyp = T["vision_msgs/msg/ObjectHypothesisWithPose"](id=int(ident), score=0.9, pose=pwc)
            cloud = T["sensor_msgs/msg/PointCloud2"](
                header=self.header(t_ns, "lidar"),
                height=0,
                width=0,
                fields=[],
                is_bigendian=False,
                point_step=0,
                row_step=0,
                data=np.zeros(0, np.uint8),
                is_dense=True,
            )
            return T["vision_msgs/msg/Detection3D"](
                header=self.header(t_ns, "map"),
                results=[hyp],
                bbox=bbox,
                source_cloud=cloud,
                is_tracking=False,
                tracking_id="",
            )
        hyp = T["vision_msgs/msg/ObjectHypothesisWithPose"](
            hypothesis=T["vision_msgs/msg/ObjectHypothesis"](class_id="thing", score=0.9), pose=pwc
        )
        return T["vision_msgs/msg/Detection3D"](
            header=self.header(t_ns, "map"), results=[hyp], bbox=bbox, id=ident
        )

    def detection_array(self, t_ns: int, detections: list[Any]) -> Any:
        return self.T["vision_msgs/msg/Detection3DArray"](
            header=self.header(t_ns, "map"), detections=detections
        )


Event = tuple[int, str, str, Any]
"""``(log time, topic, type, message)``."""


def action_events(m: Msgs, s: Synth, topic: str = "/planner/action") -> list[Event]:
    return [(t, topic, "std_msgs/msg/String", m.string(a)) for t, a in s.actions]


def write_ros1(path: Path, m: ArrayMsgs, events: list[Event]) -> None:
    with Writer1(path) as w:
        _write_bag(w, m, events)


def write_ros2(path: Path, m: ArrayMsgs, events: list[Event]) -> None:
    with Writer2(path, version=9) as w:
        _write_bag(w, m, events)


def _write_bag(w: Any, m: ArrayMsgs, events: list[Event]) -> None:
    """The events in time order through an open rosbags writer, a connection a topic."""
    conns: dict[str, Any] = {}
    for t, topic, typ, msg in sorted(events, key=lambda e: e[0]):
        if topic not in conns:
            conns[topic] = w.add_connection(topic, typ, typestore=m.store)
        w.write(conns[topic], t, m.ser(msg, typ))


def write_mcap_ros2(path: Path, m: ArrayMsgs, events: list[Event]) -> None:
    """With ``mcap-ros2-support``'s writer: its own serialiser, from the schema text."""
    events = sorted(events, key=lambda e: e[0])
    with path.open("wb") as f:
        w = Ros2McapWriter(f)
        schemas: dict[str, Any] = {}
        for t, topic, typ, msg in events:
            if typ not in schemas:
                text, _ = m.store.generate_msgdef(typ, ros_version=2)
                schemas[typ] = w.register_msgdef(typ, text)
            w.write_message(topic, schemas[typ], _plain(msg), log_time=t, publish_time=t)
        w.finish()


def _plain(msg: Any) -> Any:
    """A rosbags dataclass as the nested dicts ``mcap-ros2-support`` serialises."""
    if hasattr(msg, "__dataclass_fields__"):
        return {k: _plain(getattr(msg, k)) for k in msg.__dataclass_fields__ if k != "__msgtype__"}
    if isinstance(msg, list):
        return [_plain(v) for v in msg]
    if isinstance(msg, np.ndarray):
        return msg.tolist() if msg.dtype != np.uint8 else msg.tobytes()
    return msg


# ---------------------------------------------------------------- the logs


def turtlesim_events(m: ArrayMsgs, s: Synth, tf: bool) -> list[Event]:
    """Two turtles: turtle1 follows the robot, turtle2 the ``ball``; each on
    ``/turtleN/pose`` (turtlesim/Pose at the recording time) and, with ``tf``, as
    frames ``turtle1`` / ``turtle2`` under ``world`` on /tf (turtle_tf style)."""
    bodies = {"turtle1": "robot", "turtle2": "ball"}
    events: list[Event] = []
    for t in s.sample_ns.tolist():
        trs = []
        for turtle, body in bodies.items():
            x, y, yaw = s.pose(body, t)
            events.append((t, f"/{turtle}/pose", "turtlesim/msg/Pose", m.turtle(x, y, yaw)))
            trs.append(m.transform(t, turtle, x, y, yaw))
        if tf:
            typ = "tf/msg/tfMessage" if m.ros1 else "tf2_msgs/msg/TFMessage"
            events.append((t, "/tf", typ, m.tf_message(trs)))
    for t, lin, ang in s.cmd_vel():
        events.append((t, "/turtle1/cmd_vel", "geometry_msgs/msg/Twist", m.twist(lin, ang)))
    return events


def pose_array_events(m: ArrayMsgs, s: Synth, bodies: list[str]) -> list[Event]:
    """The robot on /mocap/robot (PoseStamped) and ``bodies`` in that order as the
    elements of /mocap/poses (PoseArray)."""
    events: list[Event] = action_events(m, s)
    for t in s.sample_ns.tolist():
        events.append(
            (
                t,
                "/mocap/robot",
                "geometry_msgs/msg/PoseStamped",
                m.pose_stamped(t, *s.pose("robot", t)),
            )
        )
        arr = m.pose_array(t, [s.pose(b, t) for b in bodies])
        events.append((t, "/mocap/poses", "geometry_msgs/msg/PoseArray", arr))
    return events


GONE_NS = (5 * NS // 2, 5 * NS)
"""When the MarkerArray log's ``ball`` marker is left out (its steps 3 and 4 are gaps)."""


def marker_events(m: ArrayMsgs, s: Synth) -> list[Event]:
    """/markers (MarkerArray): ``objects/0`` is box_a, ``objects/1`` ball (absent over
    :data:`GONE_NS`), ``rover`` has an empty namespace and id 7; a DELETE marker of
    ``objects/1`` opens the gap; the robot on /robot_pose."""
    events: list[Event] = action_events(m, s)
    for t in s.sample_ns.tolist():
        events.append(
            (
                t,
                "/robot_pose",
                "geometry_msgs/msg/PoseStamped",
                m.pose_stamped(t, *s.pose("robot", t)),
            )
        )
        marks = [m.marker(t, "objects", 0, s.pose("box_a", t))]
        if GONE_NS[0] <= t < GONE_NS[1]:
            if t == GONE_NS[0]:
                marks.append(m.marker(t, "objects", 1, s.pose("ball", t), action=2))
        else:
            marks.append(m.marker(t, "objects", 1, s.pose("ball", t)))
        marks.append(m.marker(t, "", 7, s.pose("rover", t)))
        events.append((t, "/markers", "visualization_msgs/msg/MarkerArray", m.marker_array(marks)))
    return events


def detection_events(m: ArrayMsgs, s: Synth, ids: dict[str, str]) -> list[Event]:
    """/detections (Detection3DArray): one detection per Synth body in ``ids``
    (``{id: body}``), the robot on /robot_pose."""
    events: list[Event] = action_events(m, s)
    for t in s.sample_ns.tolist():
        events.append(
            (
                t,
                "/robot_pose",
                "geometry_msgs/msg/PoseStamped",
                m.pose_stamped(t, *s.pose("robot", t)),
            )
        )
        dets = [m.detection(t, ident, s.pose(body, t)) for ident, body in ids.items()]
        events.append(
            (t, "/detections", "vision_msgs/msg/Detection3DArray", m.detection_array(t, dets))
        )
    return events
