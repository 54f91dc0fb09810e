"""MCAP with ROS 2 messages (cdr encoding, schemas, zstd chunks, indexes and summary).

Topics and types as in spec/logs.md: `/robot/pose` and `/objects/<name>/pose`
(geometry_msgs/msg/PoseStamped, frame `world`), `/robot/cmd_vel`
(geometry_msgs/msg/Twist), `/robot/action` (std_msgs/msg/String, at every action
start), `/robot/bumper` (std_msgs/msg/Bool, true while the avoidance manoeuvre runs).
Log times are simulated time in nanoseconds from 0. Metadata records `simgen`
(summary keys and the whole metadata as `json`) and `behaviours` ({object: class});
the dense test set is the attachment `testgrid.parquet`.
"""

from __future__ import annotations

import io
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
from mcap_ros2.writer import Writer as Ros2Writer

from simgen.writers._atomic import atomic_files

FRAME = "world"
ACTION_TOPIC = "/robot/action"
BUMPER_TOPIC = "/robot/bumper"
CMD_VEL_TOPIC = "/robot/cmd_vel"
TESTGRID_ATTACHMENT = "testgrid.parquet"
PARQUET_MEDIA_TYPE = "application/vnd.apache.parquet"

_SEP = "=" * 80 + "\n"
_TIME = "MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n"
_HEADER = "MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n"
_VECTOR3 = "MSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n"
MSGDEFS = {
    "geometry_msgs/msg/PoseStamped": (
        "std_msgs/Header header\ngeometry_msgs/Pose pose\n"
        + _SEP + _HEADER + _SEP + _TIME + _SEP
        + "MSG: geometry_msgs/Pose\ngeometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n"
        + _SEP + "MSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z\n"
        + _SEP + "MSG: geometry_msgs/Quaternion\nfloat64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n"
    ),
    "geometry_msgs/msg/Twist": "Vector3  linear\nVector3  angular\n" + _SEP + _VECTOR3,
    "std_msgs/msg/String": "string data\n",
    "std_msgs/msg/Bool": "bool data\n",
}


def pose_topic(name: str) -> str:
    """`/robot/pose` for the learner, `/objects/<name>/pose` for everything else."""
    return "/robot/pose" if name == "robot" else f"/objects/{name}/pose"


def to_ns(t: Any) -> np.ndarray:
    """Seconds -> integer nanoseconds (rounded, so readers can invert exactly)."""
    return np.round(np.asarray(t, dtype=float) * 1e9).astype(np.int64)


def json_default(o: Any) -> Any:
    """JSON for numpy scalars and arrays in metadata."""
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def metadata_json(metadata: dict[str, Any]) -> str:
    return json.dumps(metadata, sort_keys=True, default=json_default)


def parquet_bytes(df: Any) -> bytes:
    buf = io.BytesIO()
    df.to_parquet(buf, index=False)
    return buf.getvalue()


def _stamp(ns: int) -> dict[str, int]:
    return {"sec": int(ns // 1_000_000_000), "nanosec": int(ns % 1_000_000_000)}


def write(run: Any, path: Path) -> None:
    """Write `run` (a SimRun) to `path` as a ROS 2 MCAP file, atomically."""
    path = Path(path)
    with atomic_files(path) as (tmp,), open(tmp, "wb") as fh:
        writer = Ros2Writer(fh)
        schemas = {name: writer.register_msgdef(name, text) for name, text in MSGDEFS.items()}
        events: list[tuple[int, int, str, str, dict[str, Any]]] = []
        p = run.poses
        pose_ns = to_ns(p["t"])
        names = p["object"].astype(str).to_numpy()
        xs, ys, yaws = (p[c].to_numpy(float) for c in ("x", "y", "yaw"))
        for ns, name, x, y, yaw in zip(pose_ns.tolist(), names, xs.tolist(), ys.tolist(), yaws.tolist(), strict=True):
            msg = {
                "header": {"stamp": _stamp(ns), "frame_id": FRAME},
                "pose": {
                    "position": {"x": x, "y": y, "z": 0.0},
                    "orientation": {"x": 0.0, "y": 0.0, "z": math.sin(yaw / 2), "w": math.cos(yaw / 2)},
                },
            }
            events.append((ns, 0, pose_topic(name), "geometry_msgs/msg/PoseStamped", msg))
        a = run.actions
        for ns, act in zip(to_ns(a["t"]).tolist(), a["action"].astype(str), strict=True):
            events.append((ns, 1, ACTION_TOPIC, "std_msgs/msg/String", {"data": act}))
        b = run.bumper
        for ns, active in zip(to_ns(b["t"]).tolist(), b["active"].to_numpy(bool).tolist(), strict=True):
            events.append((ns, 2, BUMPER_TOPIC, "std_msgs/msg/Bool", {"data": active}))
        c = run.cmd_vel
        for ns, lin, ang in zip(to_ns(c["t"]).tolist(), c["linear"].to_numpy(float).tolist(),
                                c["angular"].to_numpy(float).tolist(), strict=True):
            msg = {"linear": {"x": lin, "y": 0.0, "z": 0.0}, "angular": {"x": 0.0, "y": 0.0, "z": ang}}
            events.append((ns, 3, CMD_VEL_TOPIC, "geometry_msgs/msg/Twist", msg))
        # Stable sort: same-time poses keep the body order (robot first).
        events.sort(key=lambda e: (e[0], e[1]))
        seq: dict[str, int] = {}
        for ns, _, topic, schema, msg in events:
            n = seq.get(topic, 0)
            seq[topic] = n + 1
            writer.write_message(topic, schemas[schema], msg, log_time=ns, publish_time=ns, sequence=n)
        md = run.metadata
        writer.add_metadata("simgen", {
            "scenario": str(md.get("scenario")),
            "seed": str(md.get("seed")),
            "simgen_version": str(md.get("simgen_version")),
            "actions": str(md.get("actions")),
            "pose_rate_hz": str(md.get("pose_rate_hz")),
            "json": metadata_json(md),
        })
        writer.add_metadata("behaviours", {str(k): str(v) for k, v in md.get("behaviours", {}).items()})
        if run.testgrid is not None:
            writer.add_attachment(0, 0, TESTGRID_ATTACHMENT, PARQUET_MEDIA_TYPE, parquet_bytes(run.testgrid))
        writer.finish()
