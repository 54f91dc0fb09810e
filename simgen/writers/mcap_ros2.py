"""MCAP with ROS 2 messages (cdr encoding, schemas, zstd chunks, indexes and summary).

Topics and types as in docs/ingest.md ("simgen's files"): `/robot/pose` and `/objects/<name>/pose`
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
import struct
from pathlib import Path
from typing import Any

import numpy as np
from mcap.well_known import MessageEncoding, SchemaEncoding
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter

from ermtrace.files import atomic_paths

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
        + _SEP
        + _HEADER
        + _SEP
        + _TIME
        + _SEP
        + "MSG: geometry_msgs/Pose\ngeometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n"
        + _SEP
        + "MSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z\n"
        + _SEP
        + "MSG: geometry_msgs/Quaternion\nfloat64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n"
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


# CDR (little endian) layouts of the messages, after the 4-byte encapsulation header
# 00 01 00 00. Encoding whole columns at once keeps writing far cheaper than the
# simulation; tests check the bytes against mcap_ros2's own encoder.
_CDR_LE = 0x100  # bytes 00 01 00 00 read as a little-endian uint32
_POSE = np.dtype(
    [
        ("enc", "<u4"),
        ("sec", "<i4"),
        ("nanosec", "<u4"),
        ("frame_len", "<u4"),
        ("frame", "S6"),
        ("pad", "V6"),
        ("position", "<f8", (3,)),
        ("orientation", "<f8", (4,)),
    ]
)
_TWIST = np.dtype([("enc", "<u4"), ("linear", "<f8", (3,)), ("angular", "<f8", (3,))])
_BOOL = np.dtype([("enc", "<u4"), ("data", "u1")])


def encode_poses(ns: np.ndarray, x: np.ndarray, y: np.ndarray, yaw: np.ndarray) -> list[bytes]:
    """geometry_msgs/msg/PoseStamped in frame `world`, one CDR message per row."""
    arr = np.zeros(len(ns), dtype=_POSE)
    arr["enc"] = _CDR_LE
    arr["sec"] = ns // 1_000_000_000
    arr["nanosec"] = ns % 1_000_000_000
    arr["frame_len"] = len(FRAME) + 1
    arr["frame"] = FRAME.encode()
    arr["position"][:, 0] = x
    arr["position"][:, 1] = y
    arr["orientation"][:, 2] = np.sin(yaw / 2)
    arr["orientation"][:, 3] = np.cos(yaw / 2)
    return _split(arr)


def encode_twists(linear: np.ndarray, angular: np.ndarray) -> list[bytes]:
    """geometry_msgs/msg/Twist with linear.x and angular.z set."""
    arr = np.zeros(len(linear), dtype=_TWIST)
    arr["enc"] = _CDR_LE
    arr["linear"][:, 0] = linear
    arr["angular"][:, 2] = angular
    return _split(arr)


def encode_bools(values: np.ndarray) -> list[bytes]:
    """std_msgs/msg/Bool."""
    arr = np.zeros(len(values), dtype=_BOOL)
    arr["enc"] = _CDR_LE
    arr["data"] = np.asarray(values, dtype=bool)
    return _split(arr)


def encode_string(text: str) -> bytes:
    """std_msgs/msg/String."""
    data = text.encode("utf-8")
    return struct.pack("<II", _CDR_LE, len(data) + 1) + data + b"\0"


def _split(arr: np.ndarray) -> list[bytes]:
    buf = arr.tobytes()
    size = arr.dtype.itemsize
    return [buf[i : i + size] for i in range(0, len(buf), size)]


def write(run: Any, path: Path) -> None:
    """Write `run` (a SimRun) to `path` as a ROS 2 MCAP file, atomically."""
    path = Path(path)
    p, a, b, c = run.poses, run.actions, run.bumper, run.cmd_vel
    off = int(run.metadata.get("start_time_ns", 0) or 0)  # stamps from the run's start time
    pose_ns = to_ns(p["t"]) + off
    names = p["object"].astype(str).to_numpy()
    topics = [pose_topic(n) for n in dict.fromkeys(names.tolist())]
    topics += [ACTION_TOPIC, BUMPER_TOPIC, CMD_VEL_TOPIC]
    # Every message as (time, kind, row) so that same-time messages come in a fixed
    # order: poses (in body order, robot first), action, bumper, cmd_vel.
    parts = [
        (
            pose_ns,
            [pose_topic(n) for n in names],
            encode_poses(
                pose_ns, p["x"].to_numpy(float), p["y"].to_numpy(float), p["yaw"].to_numpy(float)
            ),
        ),
        (
            to_ns(a["t"]) + off,
            [ACTION_TOPIC] * len(a),
            [encode_string(s) for s in a["action"].astype(str)],
        ),
        (to_ns(b["t"]) + off, [BUMPER_TOPIC] * len(b), encode_bools(b["active"].to_numpy(bool))),
        (
            to_ns(c["t"]) + off,
            [CMD_VEL_TOPIC] * len(c),
            encode_twists(c["linear"].to_numpy(float), c["angular"].to_numpy(float)),
        ),
    ]
    times = np.concatenate([pt[0] for pt in parts])
    kinds = np.concatenate([np.full(len(pt[0]), k) for k, pt in enumerate(parts)])
    rows = np.concatenate([np.arange(len(pt[0])) for pt in parts])
    order = np.lexsort((rows, kinds, times))
    topic_of = [t for pt in parts for t in pt[1]]
    data_of = [d for pt in parts for d in pt[2]]
    schema_of = {t: "geometry_msgs/msg/PoseStamped" for t in topics if t.endswith("/pose")}
    schema_of |= {
        ACTION_TOPIC: "std_msgs/msg/String",
        BUMPER_TOPIC: "std_msgs/msg/Bool",
        CMD_VEL_TOPIC: "geometry_msgs/msg/Twist",
    }
    md = run.metadata
    with atomic_paths(path) as (tmp,), open(tmp, "wb") as fh:
        writer = McapWriter(fh, compression=CompressionType.ZSTD)
        writer.start(profile="ros2", library=f"simgen {md.get('simgen_version', '')}".strip())
        schema_ids = {
            name: writer.register_schema(name, SchemaEncoding.ROS2, text.encode())
            for name, text in MSGDEFS.items()
        }
        channel_ids = {
            t: writer.register_channel(t, MessageEncoding.CDR, schema_ids[schema_of[t]])
            for t in topics
        }
        seq = dict.fromkeys(topics, 0)
        for i in order.tolist():
            topic = topic_of[i]
            ns = int(times[i])
            writer.add_message(
                channel_ids[topic],
                log_time=ns,
                data=data_of[i],
                publish_time=ns,
                sequence=seq[topic],
            )
            seq[topic] += 1
        writer.add_metadata(
            "simgen",
            {
                "scenario": str(md.get("scenario")),
                "seed": str(md.get("seed")),
                "simgen_version": str(md.get("simgen_version")),
                "actions": str(md.get("actions")),
                "pose_rate_hz": str(md.get("pose_rate_hz")),
                "json": metadata_json(md),
            },
        )
        writer.add_metadata(
            "behaviours", {str(k): str(v) for k, v in md.get("behaviours", {}).items()}
        )
        if run.testgrid is not None:
            writer.add_attachment(
                0, 0, TESTGRID_ATTACHMENT, PARQUET_MEDIA_TYPE, parquet_bytes(run.testgrid)
            )
        writer.finish()
