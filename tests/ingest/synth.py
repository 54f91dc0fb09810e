"""Small synthetic runs for ingest tests: analytic trajectories sampled at 30 Hz, an
action every second (action starts fall on pose samples, so the expected observations
are exact), and writers that use rosbags' and mcap's own APIs with non-simgen names."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from mcap.writer import Writer as McapWriter
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Writer2
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

NS = 1_000_000_000
RATE = 30
SECONDS = 8
ACTION_CMD = {"left": 0.6, "straight": 0.0, "right": -0.6}


def robot_pose(t: float) -> tuple[float, float, float]:
    return (
        0.5 * math.cos(0.3 * t),
        0.5 * math.sin(0.3 * t),
        math.remainder(0.3 * t + math.pi / 2 + 0.2 * math.sin(t), 2 * math.pi),
    )


OBJECTS = {
    "box_a": lambda t: (1.0, 0.2, 0.0),
    "ball": lambda t: (-0.8 + 0.1 * t, 0.3 * math.sin(t), math.remainder(2.0 * t, 2 * math.pi)),
    "rover": lambda t: (
        0.2 * math.cos(t),
        -0.9 + 0.05 * t,
        math.remainder(-1.0 * t + 3.0, 2 * math.pi),
    ),
}


def observation(
    step: int,
    name: str,
    robot: tuple[float, float, float],
    obj: tuple[float, float, float],
    action: str,
) -> dict[str, Any]:
    """One row of the observations table, computed here from the poses with the math
    module (independently of ermtrace.geometry): dist, and ang in (-180, 180]."""
    (rx, ry, ryaw), (ox, oy, _) = robot, obj
    ang = math.degrees(math.atan2(oy - ry, ox - rx) - ryaw)
    ang = (ang + 180.0) % 360.0 - 180.0
    return {
        "step": step,
        "object": name,
        "dist": math.hypot(ox - rx, oy - ry),
        "ang": ang if ang != -180.0 else 180.0,
        "action": action,
    }


@dataclass
class Synth:
    """A run as plain data: sample times (ns), poses per body, action starts."""

    seed: int = 0
    seconds: int = SECONDS
    sample_ns: np.ndarray = field(init=False)
    actions: list[tuple[int, str]] = field(init=False)

    def __post_init__(self) -> None:
        rng = np.random.default_rng(self.seed)
        # 1/30 s is not a whole number of ns; k * NS // RATE keeps whole seconds exact
        self.sample_ns = np.array(
            [k * NS // RATE for k in range(self.seconds * RATE + 1)], dtype=np.int64
        )
        names = ["left", "straight", "right"]
        self.actions = [(s * NS, names[int(rng.integers(3))]) for s in range(self.seconds)]

    def pose(self, name: str, t_ns: int) -> tuple[float, float, float]:
        t = t_ns / NS
        return robot_pose(t) if name == "robot" else OBJECTS[name](t)

    def expected(self) -> pd.DataFrame:
        """Observations computed straight from the analytic trajectories."""
        rows = []
        for step, (t_ns, action) in enumerate(self.actions):
            robot = self.pose("robot", t_ns)
            for name in sorted(OBJECTS):
                rows.append(observation(step, name, robot, self.pose(name, t_ns), action))
        return pd.DataFrame(rows)

    def cmd_vel(self) -> list[tuple[int, float, float]]:
        """10 Hz commands: each action's angular velocity for its whole second."""
        out = []
        for t_ns, action in self.actions:
            for k in range(10):
                out.append((t_ns + k * NS // 10, 0.2, ACTION_CMD[action]))
        return out


def quat(yaw: float) -> tuple[float, float, float, float]:
    return 0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)


class Msgs:
    """rosbags message builders for one typestore (ROS 1 or ROS 2)."""

    def __init__(self, ros1: bool) -> None:
        self.store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
        if ros1:  # rosbags' noetic store has no tf2_msgs; register its one-line definition
            self.store.register(
                get_types_from_msg(
                    "geometry_msgs/TransformStamped[] transforms\n", "tf2_msgs/msg/TFMessage"
                )
            )
        self.ros1 = ros1
        self.T = self.store.types

    def ser(self, msg: Any, typ: str) -> bytes:
        return bytes(
            self.store.serialize_ros1(msg, typ) if self.ros1 else self.store.serialize_cdr(msg, typ)
        )

    def header(self, t_ns: int, frame: str = "map") -> Any:
        stamp = self.T["builtin_interfaces/msg/Time"](sec=t_ns // NS, nanosec=t_ns % NS)
        H = self.T["std_msgs/msg/Header"]
        return (
            H(seq=0, stamp=stamp, frame_id=frame) if self.ros1 else H(stamp=stamp, frame_id=frame)
        )

    def pose(self, x: float, y: float, yaw: float, scale: float = 1.0) -> Any:
        qx, qy, qz, qw = (scale * q for q in quat(yaw))
        return self.T["geometry_msgs/msg/Pose"](
            position=self.T["geometry_msgs/msg/Point"](x=x, y=y, z=0.0),
            orientation=self.T["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw),
        )

    def pose_stamped(self, t_ns: int, x: float, y: float, yaw: float, scale: float = 1.0) -> Any:
        return self.T["geometry_msgs/msg/PoseStamped"](
            header=self.header(t_ns), pose=self.pose(x, y, yaw, scale)
        )

    def pose_cov(self, t_ns: int, x: float, y: float, yaw: float) -> Any:
        pwc = self.T["geometry_msgs/msg/PoseWithCovariance"](
            pose=self.pose(x, y, yaw), covariance=np.zeros(36)
        )
        return self.T["geometry_msgs/msg/PoseWithCovarianceStamped"](
            header=self.header(t_ns), pose=pwc
        )

    def odom(self, t_ns: int, x: float, y: float, yaw: float) -> Any:
        pwc = self.T["geometry_msgs/msg/PoseWithCovariance"](
            pose=self.pose(x, y, yaw), covariance=np.zeros(36)
        )
        v = self.T["geometry_msgs/msg/Vector3"]
        twc = self.T["geometry_msgs/msg/TwistWithCovariance"](
            twist=self.T["geometry_msgs/msg/Twist"](
                linear=v(x=0.0, y=0.0, z=0.0), angular=v(x=0.0, y=0.0, z=0.0)
            ),
            covariance=np.zeros(36),
        )
        return self.T["nav_msgs/msg/Odometry"](
            header=self.header(t_ns, "odom"), child_frame_id="base", pose=pwc, twist=twc
        )

    def transform(self, t_ns: int, child: str, x: float, y: float, yaw: float) -> Any:
        qx, qy, qz, qw = quat(yaw)
        tr = self.T["geometry_msgs/msg/Transform"](
            translation=self.T["geometry_msgs/msg/Vector3"](x=x, y=y, z=0.0),
            rotation=self.T["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw),
        )
        return self.T["geometry_msgs/msg/TransformStamped"](
            header=self.header(t_ns, "world"), child_frame_id=child, transform=tr
        )

    def tf(self, transforms: list[Any]) -> Any:
        return self.T["tf2_msgs/msg/TFMessage"](transforms=transforms)

    def pose2d(self, x: float, y: float, yaw: float) -> Any:
        return self.T["geometry_msgs/msg/Pose2D"](x=x, y=y, theta=yaw)

    def string(self, s: str) -> Any:
        return self.T["std_msgs/msg/String"](data=s)

    def twist(self, lin: float, ang: float) -> Any:
        v = self.T["geometry_msgs/msg/Vector3"]
        return self.T["geometry_msgs/msg/Twist"](
            linear=v(x=lin, y=0.0, z=0.0), angular=v(x=0.0, y=0.0, z=ang)
        )

    def image(self, t_ns: int, side: int) -> Any:
        return self.T["sensor_msgs/msg/Image"](
            header=self.header(t_ns, "camera"),
            height=side,
            width=side,
            encoding="mono8",
            is_bigendian=0,
            step=side,
            data=np.zeros(side * side, dtype=np.uint8),
        )


def write_ros2_odom_bag(
    s: Synth, path: Path, storage: str = "sqlite3", image_side: int = 64
) -> None:
    """ROS 2 bag: robot PoseWithCovarianceStamped on /amcl_pose, objects Odometry on
    /tracker/<name>/odom, actions from /cmd_vel (Twist), a camera Image topic."""
    m = Msgs(ros1=False)
    plugin = StoragePlugin.SQLITE3 if storage == "sqlite3" else StoragePlugin.MCAP
    events: list[tuple[int, str, str, Any]] = []
    for t in s.sample_ns.tolist():
        events.append(
            (
                t,
                "/amcl_pose",
                "geometry_msgs/msg/PoseWithCovarianceStamped",
                m.pose_cov(t, *s.pose("robot", t)),
            )
        )
        for name in OBJECTS:
            events.append(
                (t, f"/tracker/{name}/odom", "nav_msgs/msg/Odometry", m.odom(t, *s.pose(name, t)))
            )
        if image_side and t % (NS // 10) < NS // RATE:
            events.append((t, "/camera/image_raw", "sensor_msgs/msg/Image", m.image(t, image_side)))
    for t, lin, ang in s.cmd_vel():
        events.append((t, "/cmd_vel", "geometry_msgs/msg/Twist", m.twist(lin, ang)))
    events.sort(key=lambda e: e[0])
    with Writer2(path, version=9, storage_plugin=plugin) as w:
        conns = {}
        for _, topic, typ, _ in events:
            if topic not in conns:
                conns[topic] = w.add_connection(topic, typ, typestore=m.store)
        for t, topic, typ, msg in events:
            w.write(conns[topic], t, m.ser(msg, typ))


def write_ros1_tf_bag(
    s: Synth, path: Path, image_side: int = 64, chunk_bytes: int | None = None
) -> None:
    """ROS 1 bag: every body on /tf (TFMessage, parent ``world``, child frames base_link,
    box_a, ...) plus a sensor frame ``laser`` under base_link, actions on
    /teleop/action (String), a camera Image topic."""
    m = Msgs(ros1=True)
    names = {"robot": "base_link", **{n: n for n in OBJECTS}}
    w1 = Writer1(path)
    if chunk_bytes is not None:  # several chunks, as a long recording has
        w1.chunk_threshold = chunk_bytes
    with w1 as w:
        tf = w.add_connection("/tf", "tf2_msgs/msg/TFMessage", typestore=m.store)
        act = w.add_connection("/teleop/action", "std_msgs/msg/String", typestore=m.store)
        img = (
            w.add_connection("/camera/image_raw", "sensor_msgs/msg/Image", typestore=m.store)
            if image_side
            else None
        )
        starts = dict(s.actions)
        for t in s.sample_ns.tolist():
            trs = [m.transform(t, frame, *s.pose(body, t)) for body, frame in names.items()]
            laser = m.transform(t, "laser", 0.1, 0.0, 0.0)
            laser.header.frame_id = "base_link"
            trs.append(laser)
            w.write(tf, t, m.ser(m.tf(trs), "tf2_msgs/msg/TFMessage"))
            if t in starts:
                w.write(act, t, m.ser(m.string(starts[t]), "std_msgs/msg/String"))
            if img is not None and t % (NS // 10) < NS // RATE:
                w.write(img, t, m.ser(m.image(t, image_side), "sensor_msgs/msg/Image"))


def write_mcap_raw(s: Synth, path: Path, encoding: str, image_side: int = 0) -> None:
    """MCAP written with ``mcap.writer`` and rosbags' serialisers: ``ros1`` encoding uses
    Pose2D for the objects (log time) and PoseStamped for the robot; ``cdr`` uses
    TransformStamped per body on /mocap/<name>."""
    ros1 = encoding == "ros1"
    m = Msgs(ros1=ros1)
    with path.open("wb") as f:
        w = McapWriter(f)
        w.start()
        schema_ids: dict[str, int] = {}
        chans: dict[str, int] = {}

        def chan(topic: str, typ: str) -> int:
            if typ not in schema_ids:
                text, _ = m.store.generate_msgdef(typ, ros_version=1 if ros1 else 2)
                name = typ.replace("/msg/", "/") if ros1 else typ
                schema_ids[typ] = w.register_schema(
                    name, "ros1msg" if ros1 else "ros2msg", text.encode()
                )
            if topic not in chans:
                chans[topic] = w.register_channel(topic, encoding, schema_ids[typ])
            return chans[topic]

        def put(topic: str, typ: str, t: int, msg: Any) -> None:
            w.add_message(chan(topic, typ), log_time=t, data=m.ser(msg, typ), publish_time=t)

        starts = dict(s.actions)
        for t in s.sample_ns.tolist():
            if ros1:
                put(
                    "/robot_pose",
                    "geometry_msgs/msg/PoseStamped",
                    t,
                    m.pose_stamped(t, *s.pose("robot", t)),
                )
                for name in OBJECTS:
                    put(
                        f"/objects2d/{name}",
                        "geometry_msgs/msg/Pose2D",
                        t,
                        m.pose2d(*s.pose(name, t)),
                    )
            else:
                for body in ("robot", *OBJECTS):
                    put(
                        f"/mocap/{body}",
                        "geometry_msgs/msg/TransformStamped",
                        t,
                        m.transform(t, body, *s.pose(body, t)),
                    )
            if t in starts:
                put("/decision", "std_msgs/msg/String", t, m.string(starts[t]))
            if image_side and t % (NS // 10) < NS // RATE:
                put("/camera/image_raw", "sensor_msgs/msg/Image", t, m.image(t, image_side))
        w.finish()


def write_pose_mcap(
    path: Path,
    poses: dict[str, list[tuple[int, float, float, float, float]]],
    actions: list[tuple[int, str]],
    encoding: str = "cdr",
    log_order: bool = False,
    foreign_channel: bool = False,
    **writer_options: Any,
) -> None:
    """A simgen-named MCAP (cdr) from explicit samples ``(t_ns, x, y, yaw, quat_scale)``
    per body. ``log_order``: recording times follow the list order whatever the stamps
    say (so header stamps can go backwards). ``encoding`` other than cdr labels the pose
    channels with it; ``foreign_channel`` adds an unmapped protobuf topic;
    ``writer_options`` go to ``mcap.writer.Writer`` (no chunks, no statistics, ...)."""
    m = Msgs(ros1=False)
    with path.open("wb") as f:
        w = McapWriter(f, **writer_options)
        w.start()
        sid = {}
        for typ in ("geometry_msgs/msg/PoseStamped", "std_msgs/msg/String"):
            text, _ = m.store.generate_msgdef(typ, ros_version=2)
            sid[typ] = w.register_schema(typ, "ros2msg", text.encode())
        events: list[tuple[int, int, bytes]] = []
        for body, samples in poses.items():
            topic = "/robot/pose" if body == "robot" else f"/objects/{body}/pose"
            ch = w.register_channel(topic, encoding, sid["geometry_msgs/msg/PoseStamped"])
            for i, (t, x, y, yaw, scale) in enumerate(samples):
                msg = m.pose_stamped(t, x, y, yaw, scale)
                log = i * NS // RATE if log_order else t
                events.append((log, ch, m.ser(msg, "geometry_msgs/msg/PoseStamped")))
        ch = w.register_channel("/robot/action", "cdr", sid["std_msgs/msg/String"])
        for t, a in actions:
            events.append((t, ch, m.ser(m.string(a), "std_msgs/msg/String")))
        events.sort(key=lambda e: e[0])  # recorded in time order, as a recorder would
        for log, ch, data in events:
            w.add_message(ch, log_time=log, data=data, publish_time=log)
        if foreign_channel:
            pb = w.register_schema("foo.Bar", "protobuf", b"\x00")
            ch = w.register_channel("/weird", "protobuf", pb)
            w.add_message(ch, log_time=0, data=b"\x01\x02", publish_time=0)
        w.finish()


def synth_samples(
    s: Synth, bodies: tuple[str, ...] = ("robot", *OBJECTS)
) -> dict[str, list[tuple[int, float, float, float, float]]]:
    return {b: [(t, *s.pose(b, t), 1.0) for t in s.sample_ns.tolist()] for b in bodies}
