"""Logs where nothing names the robot, written with rosbags' and mcap's own writers: a
robot driven by its commands (a unicycle integrated exactly over each action), beside
static bodies and bodies that move on their own.

- ``write_husky_bag``: a Husky/Jackal-style ROS 2 bag: one ``nav_msgs/Odometry`` on
  ``/odometry/filtered``, ``/cmd_vel``, ``/imu/data``, ``/gps/fix`` and mocap objects;
- ``write_tf_lab_mcap``: everything on tf, the robot a mocap frame ``turtlebot`` under
  ``world``, a static frame and a frame moving uncommanded, labels on a String topic;
- ``write_pose_topics_bag``: a ROS 1 bag of PoseStamped topics with labels, the names
  chosen by the caller (a misleading ``robot_arm_base``, a lab name for the robot).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import Writer as Writer2

from .lablogs import _mcap
from .synth import NS, Msgs

V = {"left": 0.2, "straight": 0.4, "right": 0.2}
W = {"left": 0.6, "straight": 0.0, "right": -0.6}
T0 = 1_700_000_000 * NS  # epoch-stamped, as a recorder writes


@dataclass
class DrivenRun:
    """``n_actions`` random actions of one second each; the robot drives each with
    ``V``/``W`` from the action's start (``robot(t)`` is exact)."""

    seed: int = 0
    n_actions: int = 30
    labels: list[str] = field(init=False)
    starts: list[int] = field(init=False)
    at_start: list[tuple[float, float, float]] = field(init=False)

    def __post_init__(self) -> None:
        rng = np.random.default_rng(self.seed)
        self.labels = [
            ["left", "straight", "right"][int(rng.integers(3))] for _ in range(self.n_actions)
        ]
        self.starts = [T0 + k * NS for k in range(self.n_actions)]
        pose = (0.0, 0.0, 0.0)
        self.at_start = []
        for a in self.labels:
            self.at_start.append(pose)
            pose = _drive(pose, V[a], W[a], 1.0)

    @property
    def end(self) -> int:
        return self.starts[-1] + NS

    def robot(self, t_ns: int) -> tuple[float, float, float]:
        k = min(max((t_ns - T0) // NS, 0), self.n_actions - 1)
        a = self.labels[k]
        dt = min(max((t_ns - self.starts[k]) / NS, 0.0), 1.0)
        x, y, yaw = _drive(self.at_start[k], V[a], W[a], dt)
        return x, y, math.remainder(yaw, 2 * math.pi)

    def commands(self) -> list[tuple[int, float, float]]:
        """10 Hz Twist commands: each action's V and W for its second."""
        return [
            (s + k * NS // 10, V[a], W[a])
            for s, a in zip(self.starts, self.labels, strict=True)
            for k in range(10)
        ]

    def pose_times(self, rate: int = 30) -> list[int]:
        return [T0 + k * NS // rate for k in range(self.n_actions * rate + 1)]


def _drive(
    pose: tuple[float, float, float], v: float, w: float, dt: float
) -> tuple[float, float, float]:
    x, y, yaw = pose
    if w == 0.0:
        return x + v * dt * math.cos(yaw), y + v * dt * math.sin(yaw), yaw
    return (
        x + v / w * (math.sin(yaw + w * dt) - math.sin(yaw)),
        y - v / w * (math.cos(yaw + w * dt) - math.cos(yaw)),
        yaw + w * dt,
    )


def wanderer(t_ns: int) -> tuple[float, float, float]:
    """A body moving on its own (a circle with a wobbling heading), not with the commands."""
    t = (t_ns - T0) / NS
    return (
        2.0 + 0.6 * math.cos(0.4 * t),
        -1.0 + 0.6 * math.sin(0.4 * t),
        math.remainder(0.4 * t + math.pi / 2 + 0.5 * math.sin(1.3 * t), 2 * math.pi),
    )


CRATE = (1.5, 0.8, 0.3)


def _imu(m: Msgs, t: int) -> Any:
    v = m.T["geometry_msgs/msg/Vector3"]
    z = v(x=0.0, y=0.0, z=0.0)
    return m.T["sensor_msgs/msg/Imu"](
        header=m.header(t, "imu_link"),
        orientation=m.T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
        orientation_covariance=np.zeros(9),
        angular_velocity=z,
        angular_velocity_covariance=np.zeros(9),
        linear_acceleration=v(x=0.0, y=0.0, z=9.81),
        linear_acceleration_covariance=np.zeros(9),
    )


def _fix(m: Msgs, t: int) -> Any:
    status = m.T["sensor_msgs/msg/NavSatStatus"](status=0, service=1)
    return m.T["sensor_msgs/msg/NavSatFix"](
        header=m.header(t, "gps"),
        status=status,
        latitude=43.0 + (t - T0) * 1e-15,
        longitude=-80.0,
        altitude=300.0,
        position_covariance=np.zeros(9),
        position_covariance_type=0,
    )


def write_ros2_events(path: Path, m: Msgs, events: list[tuple[int, str, str, Any]]) -> None:
    """A ROS 2 bag of ``(time, topic, type, message)`` events, written in time order."""
    events.sort(key=lambda e: e[0])
    with Writer2(path, version=9) as w:
        conns: dict[str, Any] = {}
        for _, topic, typ, _ in events:
            if topic not in conns:
                conns[topic] = w.add_connection(topic, typ, typestore=m.store)
        for t, topic, typ, msg in events:
            w.write(conns[topic], t, m.ser(msg, typ))


def write_husky_bag(run: DrivenRun, path: Path, driven: bool = True) -> None:
    """ROS 2 bag (sqlite3): the robot's ``nav_msgs/Odometry`` on /odometry/filtered (30
    Hz), Twist on /cmd_vel (10 Hz), sensor_msgs Imu on /imu/data, NavSatFix on /gps/fix,
    a static crate on /mocap/crate/pose and a ball wandering on /mocap/ball/pose
    (PoseStamped). ``driven=False``: the odometry wanders too (nothing follows)."""
    m = Msgs(ros1=False)
    events: list[tuple[int, str, str, Any]] = []
    for t in run.pose_times():
        pose = run.robot(t) if driven else wanderer(t + 7 * NS)
        events.append((t, "/odometry/filtered", "nav_msgs/msg/Odometry", m.odom(t, *pose)))
        events.append((t, "/imu/data", "sensor_msgs/msg/Imu", _imu(m, t)))
        events.append(
            (t, "/mocap/crate/pose", "geometry_msgs/msg/PoseStamped", m.pose_stamped(t, *CRATE))
        )
        events.append(
            (
                t,
                "/mocap/ball/pose",
                "geometry_msgs/msg/PoseStamped",
                m.pose_stamped(t, *wanderer(t)),
            )
        )
        if (t - T0) % (NS // 5) == 0:
            events.append((t, "/gps/fix", "sensor_msgs/msg/NavSatFix", _fix(m, t)))
    for t, v, w in run.commands():
        events.append((t, "/cmd_vel", "geometry_msgs/msg/Twist", m.twist(v, w)))
    write_ros2_events(path, m, events)


def write_tf_lab_mcap(run: DrivenRun, path: Path, robot_frame: str = "turtlebot") -> None:
    """MCAP (cdr): /tf with ``world -> <robot_frame>`` driven by the labels, ``world ->
    cart`` wandering, ``world -> shelf`` republished at one pose; ``world -> table`` on
    /tf_static; ``<robot_frame> -> laser`` fixed on /tf_static; labels on /planner/action."""
    m = Msgs(ros1=False)
    tfm = "tf2_msgs/msg/TFMessage"
    events: list[tuple[int, str, str, Any]] = []

    def tr(t: int, parent: str, child: str, pose: tuple[float, float, float]) -> Any:
        x = m.transform(t, child, *pose)
        x.header.frame_id = parent
        return x

    events.append(
        (
            T0,
            "/tf_static",
            tfm,
            m.tf(
                [
                    tr(T0, "world", "table", (0.5, 2.0, 0.0)),
                    tr(T0, robot_frame, "laser", (0.1, 0.0, 0.0)),
                ]
            ),
        )
    )
    for t in run.pose_times():
        trs = [
            tr(t, "world", robot_frame, run.robot(t)),
            tr(t, "world", "cart", wanderer(t)),
            tr(t, "world", "shelf", (-1.0, 1.0, 1.0)),
        ]
        events.append((t, "/tf", tfm, m.tf(trs)))
    for t, a in zip(run.starts, run.labels, strict=True):
        events.append((t, "/planner/action", "std_msgs/msg/String", m.string(a)))
    _mcap(path, m, events)


def write_pose_topics_bag(run: DrivenRun, path: Path, bodies: dict[str, str]) -> None:
    """ROS 1 bag: PoseStamped at 30 Hz on each topic of ``bodies`` (topic -> ``driven``,
    ``wander`` or ``static``), the labels on /decision (String)."""
    m = Msgs(ros1=True)
    typ = "geometry_msgs/msg/PoseStamped"
    with Writer1(path) as w:
        conns = {topic: w.add_connection(topic, typ, typestore=m.store) for topic in bodies}
        act = w.add_connection("/decision", "std_msgs/msg/String", typestore=m.store)
        starts = dict(zip(run.starts, run.labels, strict=True))
        for t in run.pose_times():
            for topic, how in bodies.items():
                pose = (
                    run.robot(t) if how == "driven" else wanderer(t) if how == "wander" else CRATE
                )
                w.write(conns[topic], t, m.ser(m.pose_stamped(t, *pose), typ))
            if t in starts:
                w.write(act, t, m.ser(m.string(starts[t]), "std_msgs/msg/String"))
