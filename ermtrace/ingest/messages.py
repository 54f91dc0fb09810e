"""Decoded ROS messages → plain numbers.

Works on whatever the decoders hand back: rosbags dataclasses, mcap-ros2 / mcap-ros1
dynamic objects, protobuf messages (mcap-protobuf-support), or JSON decoded to
namespaces; they all expose fields as attributes. ROS 1 (``geometry_msgs/PoseStamped``)
and ROS 2 (``geometry_msgs/msg/PoseStamped``) type names are both accepted, and
Foxglove's schemas (``foxglove.FrameTransforms``, ...) in protobuf or JSON, whose field
names are the same in both encodings (only the time differs: protobuf
``google.protobuf.Timestamp`` ``seconds/nanos``, JSON ``sec/nsec``).
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import Any, NamedTuple


class PoseSample(NamedTuple):
    """One planar pose at ``t`` (integer nanoseconds); ``frame`` is the tf child frame."""

    frame: str | None
    t: int
    x: float
    y: float
    yaw: float
    quat_norm: float
    parent: str | None = None


@lru_cache(maxsize=256)
def normalise_type(msgtype: str) -> str:
    """``pkg/msg/Name`` and ``pkg/Name`` → ``pkg/Name``."""
    return msgtype.replace("/msg/", "/")


# Where the pose lives inside each carrier, and whether it has a header.
_POSE_PATHS: dict[str, tuple[tuple[str, ...], bool]] = {
    "geometry_msgs/PoseStamped": (("pose",), True),
    "geometry_msgs/PoseWithCovarianceStamped": (("pose", "pose"), True),
    "nav_msgs/Odometry": (("pose", "pose"), True),
    "geometry_msgs/Pose": ((), False),
    "geometry_msgs/PoseWithCovariance": (("pose",), False),
}
_TF_TYPES = {"tf2_msgs/TFMessage", "tf/tfMessage"}
_TRANSFORM_TYPES = {"geometry_msgs/TransformStamped"}
_POSE2D_TYPES = {"geometry_msgs/Pose2D", "turtlesim/Pose"}  # x, y, theta; no header

POSE_TYPES = frozenset(_POSE_PATHS) | _TF_TYPES | _TRANSFORM_TYPES | _POSE2D_TYPES
TF_TYPES = frozenset(_TF_TYPES)
TF_CARRIERS = frozenset(_TF_TYPES | _TRANSFORM_TYPES)  # may sit on a tf topic
TOPIC_POSE_TYPES = (
    POSE_TYPES - TF_TYPES
)  # one body per topic (TransformStamped: vicon_bridge style)
INDEXED_POSE_TYPES: frozenset[str] = frozenset(
    {
        "geometry_msgs/PoseArray",
    }
)
"""Types carrying several bodies without ids (an array of poses): :func:`pose_samples`
gives one sample per element, its ``frame`` the element's index, and the body is named
``<the topic's object name>/<index>`` (:func:`element_object`)."""
ID_POSE_TYPES: frozenset[str] = frozenset(
    {
        "visualization_msgs/MarkerArray",
        "vision_msgs/Detection3DArray",
    }
)
"""Types carrying several bodies with ids (markers, entities, detections): one sample per
element, its ``frame`` the element's id, which names the body."""
OBJECT_POSE_TYPES = TOPIC_POSE_TYPES | INDEXED_POSE_TYPES | ID_POSE_TYPES
"""What an object topic may carry: one body a message, or many (the two tables above)."""
STRING_TYPES = frozenset({"std_msgs/String"})
BOOL_TYPES = frozenset({"std_msgs/Bool"})
TWIST_TYPES = frozenset({"geometry_msgs/Twist", "geometry_msgs/TwistStamped"})

# Foxglove's schemas (protobuf or JSON): FrameTransform(s) are tf (in the tree, static on
# a ``tf_static`` topic as ROS's), PoseInFrame one body, PosesInFrame one body per element
# (by index), SceneUpdate one body per entity (by id). Times: each message's ``timestamp``,
# read as ROS's header stamps (the mapping's ``stamp``).
_FOXGLOVE_TF_TYPES = {"foxglove.FrameTransform", "foxglove.FrameTransforms"}
_FOXGLOVE_POSE_TYPES = {"foxglove.PoseInFrame"}
_FOXGLOVE_INDEXED_TYPES = {"foxglove.PosesInFrame"}
_FOXGLOVE_ID_TYPES = {"foxglove.SceneUpdate"}
INDEXED_POSE_TYPES = INDEXED_POSE_TYPES | _FOXGLOVE_INDEXED_TYPES
ID_POSE_TYPES = ID_POSE_TYPES | _FOXGLOVE_ID_TYPES
TF_TYPES = TF_TYPES | _FOXGLOVE_TF_TYPES
TF_CARRIERS = TF_CARRIERS | _FOXGLOVE_TF_TYPES
TOPIC_POSE_TYPES = TOPIC_POSE_TYPES | _FOXGLOVE_POSE_TYPES
OBJECT_POSE_TYPES = TOPIC_POSE_TYPES | INDEXED_POSE_TYPES | ID_POSE_TYPES
POSE_TYPES = POSE_TYPES | TF_TYPES | OBJECT_POSE_TYPES
SCENE_PRIMITIVES = (
    "cubes",
    "spheres",
    "cylinders",
    "arrows",
    "models",
    "texts",
    "triangles",
    "lines",
)
"""The SceneEntity fields whose first element's pose is the entity's pose (see
:func:`_scene_samples`)."""
FIELD_ENCODINGS = frozenset({"json", "protobuf"})
"""Self-describing encodings: any schema may carry the actions or the bumper in the field
the mapping names (``action_field``, ``bumper_field``), whatever the schema's name."""


def is_pose_type(msgtype: str) -> bool:
    return normalise_type(msgtype) in POSE_TYPES


def is_multi_pose_type(msgtype: str) -> bool:
    """Does one message of this type carry several bodies (many objects on one topic)?"""
    kind = normalise_type(msgtype)
    return kind in INDEXED_POSE_TYPES or kind in ID_POSE_TYPES


def is_object_pose_type(msgtype: str) -> bool:
    """May a topic of this type carry objects (one body a message or several)?"""
    return normalise_type(msgtype) in OBJECT_POSE_TYPES


def element_object(topic_object: str, msgtype: str, element: str) -> str:
    """The object one element of a many-bodies message is: ``topic_object/index`` for an
    array without ids, the element's own id otherwise."""
    if normalise_type(msgtype) in INDEXED_POSE_TYPES:
        return f"{topic_object}/{element}"
    return element


def stamp_ns(stamp: Any) -> int | None:
    """A ROS time (``sec/nanosec``, ROS 1 ``secs/nsecs``, Foxglove ``sec/nsec``) in nanoseconds.

    Integer nanoseconds keep header stamps and recording times exactly comparable.
    """
    if stamp is None:
        return None
    try:  # ROS 2 / rosbags field names: the common case, kept fast
        return _in_range(int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec))
    except AttributeError:
        pass
    sec = _first(stamp, ("sec", "secs", "seconds"))  # seconds/nanos: google.protobuf.Timestamp
    nsec = _first(stamp, ("nanosec", "nsecs", "nsec", "nanos"))
    if sec is None:
        to_nsec = getattr(stamp, "to_nsec", None)
        return _in_range(int(to_nsec())) if callable(to_nsec) else None
    return _in_range(int(sec) * 1_000_000_000 + int(nsec or 0))


def _in_range(t: int) -> int:
    """``t`` if it fits int64 nanoseconds (about +-292 years around 1970), else ValueError.

    Text-encoded messages (json MCAP) can carry any number as a stamp; past int64 it
    would overflow every array the trace keeps.
    """
    if not -(1 << 63) <= t < (1 << 63):
        raise ValueError(
            f"stamp {t / 1e9:.3g} s is outside the representable range (int64 nanoseconds)"
        )
    return t


def _first(obj: Any, names: tuple[str, ...]) -> Any:
    for n in names:
        v = getattr(obj, n, None)
        if v is not None:
            return v
    return None


def yaw_from_quaternion(x: float, y: float, z: float, w: float) -> float:
    """Heading about +z (REP-103); the formula is invariant to the quaternion's scale."""
    return math.atan2(2.0 * (w * z + x * y), w * w + x * x - y * y - z * z)


def _time(msg: Any, has_header: bool, log_t: int, use_header: bool) -> int:
    if has_header and use_header:
        header = getattr(msg, "header", None)
        t = stamp_ns(getattr(header, "stamp", None)) if header is not None else None
        if t is not None:  # zero stamps ("not set") are handled per topic by the trace
            return t
    return log_t


def _from_pose(frame: str | None, t: int, pose: Any) -> PoseSample:
    p, q = pose.position, pose.orientation
    qx, qy, qz, qw = float(q.x), float(q.y), float(q.z), float(q.w)
    norm = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
    return PoseSample(frame, t, float(p.x), float(p.y), yaw_from_quaternion(qx, qy, qz, qw), norm)


def _from_transform(ts: Any, log_t: int, use_header: bool) -> PoseSample:
    tr = ts.transform
    p, q = tr.translation, tr.rotation
    qx, qy, qz, qw = float(q.x), float(q.y), float(q.z), float(q.w)
    norm = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
    t = _time(ts, True, log_t, use_header)
    return PoseSample(
        str(ts.child_frame_id),
        t,
        float(p.x),
        float(p.y),
        yaw_from_quaternion(qx, qy, qz, qw),
        norm,
        _strip_slash(str(ts.header.frame_id)),
    )


def pose_samples(
    msg: Any, msgtype: str, log_t: int, use_header: bool = True, parent: str | None = None
) -> list[PoseSample]:
    """Planar poses carried by ``msg`` (several for a TFMessage).

    ``parent``: keep only transforms whose ``header.frame_id`` equals it (tf only).
    """
    kind = normalise_type(msgtype)
    if kind in _POSE_PATHS:
        path, has_header = _POSE_PATHS[kind]
        pose = msg
        for name in path:
            pose = getattr(pose, name)
        return [_from_pose(None, _time(msg, has_header, log_t, use_header), pose)]
    if kind in _POSE2D_TYPES:
        return [PoseSample(None, log_t, float(msg.x), float(msg.y), float(msg.theta), 1.0)]
    if kind in _ARRAYS:
        return _ARRAYS[kind](msg, log_t, use_header)
    if kind in _TRANSFORM_TYPES:
        items = [msg]
    elif kind in _TF_TYPES:
        items = list(msg.transforms)
    elif (
        kind in _FOXGLOVE_TF_TYPES
        or kind in _FOXGLOVE_POSE_TYPES
        or kind in _FOXGLOVE_INDEXED_TYPES
        or kind in _FOXGLOVE_ID_TYPES
    ):
        return _foxglove_samples(msg, kind, log_t, use_header, parent)
    else:
        raise TypeError(f"{msgtype} is not a pose carrier")
    out = []
    for ts in items:
        if parent is not None and _strip_slash(str(ts.header.frame_id)) != _strip_slash(parent):
            continue
        out.append(_from_transform(ts, log_t, use_header))
    return out


def _stamped(obj: Any, log_t: int, use_header: bool) -> int:
    """A Foxglove message's ``timestamp`` (as a ROS header stamp), else ``log_t``."""
    if use_header:
        t = stamp_ns(getattr(obj, "timestamp", None))
        if t is not None:
            return t
    return log_t


def _foxglove_samples(
    msg: Any, kind: str, log_t: int, use_header: bool, parent: str | None
) -> list[PoseSample]:
    """Poses of Foxglove's schemas (protobuf messages or JSON namespaces alike)."""
    if kind in _FOXGLOVE_POSE_TYPES:
        return [_from_pose(None, _stamped(msg, log_t, use_header), msg.pose)]
    if kind in _FOXGLOVE_INDEXED_TYPES:
        t = _stamped(msg, log_t, use_header)
        return [_from_pose(str(i), t, p) for i, p in enumerate(msg.poses)]
    if kind in _FOXGLOVE_ID_TYPES:
        return _scene_samples(msg, log_t, use_header)
    items = list(msg.transforms) if kind == "foxglove.FrameTransforms" else [msg]
    out = []
    for tr in items:
        frame_parent = _strip_slash(str(tr.parent_frame_id))
        if parent is not None and frame_parent != _strip_slash(parent):
            continue
        p, q = tr.translation, tr.rotation
        qx, qy, qz, qw = float(q.x), float(q.y), float(q.z), float(q.w)
        norm = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
        out.append(
            PoseSample(
                str(tr.child_frame_id),
                _stamped(tr, log_t, use_header),
                float(p.x),
                float(p.y),
                yaw_from_quaternion(qx, qy, qz, qw),
                norm,
                frame_parent,
            )
        )
    return out


def _scene_samples(msg: Any, log_t: int, use_header: bool) -> list[PoseSample]:
    """One sample per SceneEntity, ``frame`` its ``id``: the pose of its first primitive
    (in :data:`SCENE_PRIMITIVES` order) in the entity's frame. A SceneEntity has no pose
    of its own (its ``frame_id`` places it; the primitives are posed in that frame), and a
    tracked object is drawn as one primitive at the object (a box as a cube), so the
    first primitive's pose is the object's. An entity without a primitive carries no
    pose (a gap, as a missing message)."""
    out = []
    for entity in msg.entities:
        for name in SCENE_PRIMITIVES:
            prims: Any = getattr(entity, name, None) or ()
            if len(prims):
                out.append(
                    _from_pose(str(entity.id), _stamped(entity, log_t, use_header), prims[0].pose)
                )
                break
    return out


# ---------------------------------------------------------------- many bodies a message

MARKER_DELETE = 2
MARKER_DELETEALL = 3
"""``visualization_msgs/Marker`` actions that remove markers (ROS 1 and 2 alike)."""


def _pose_array(msg: Any, log_t: int, use_header: bool) -> list[PoseSample]:
    """``geometry_msgs/PoseArray``: element ``i`` is the body of index ``i``, at the
    array's header stamp."""
    t = _time(msg, True, log_t, use_header)
    return [_from_pose(str(i), t, pose) for i, pose in enumerate(msg.poses)]


def marker_id(marker: Any) -> str:
    """``ns/id``, or ``id`` when the namespace is empty."""
    ns = str(marker.ns)
    return f"{ns}/{int(marker.id)}" if ns else str(int(marker.id))


def _marker_array(msg: Any, log_t: int, use_header: bool) -> list[PoseSample]:
    """``visualization_msgs/MarkerArray``: one body per marker id (``ns/id``), at the
    marker's header stamp. A DELETE or DELETEALL marker gives no sample: the body is
    absent from then, so its later steps are gaps once ``max_age`` has passed."""
    out = []
    for mk in msg.markers:
        if int(mk.action) in (MARKER_DELETE, MARKER_DELETEALL):
            continue
        out.append(_from_pose(marker_id(mk), _time(mk, True, log_t, use_header), mk.pose))
    return out


def detection_id(det: Any) -> str | None:
    """A ``vision_msgs/Detection3D``'s identity: its ``id`` (ROS 2, vision_msgs 3 and
    later), else its ``tracking_id`` (vision_msgs 2, ROS 1 releases that have one), else
    its first hypothesis' id (ROS 1 ``results[0].id``; ROS 2 ``results[0].hypothesis.class_id``).
    ``None`` when it has none of them."""
    for name in ("id", "tracking_id"):
        v = getattr(det, name, None)
        if isinstance(v, str) and v:
            return v
    results = list(getattr(det, "results", None) or ())
    if not results:
        return None
    first = results[0]
    hyp = getattr(first, "hypothesis", None)
    v = getattr(hyp, "class_id", None) if hyp is not None else getattr(first, "id", None)
    return None if v is None or v == "" else str(v)


def _detection_array(msg: Any, log_t: int, use_header: bool) -> list[PoseSample]:
    """``vision_msgs/Detection3DArray``: one body per detection id, at the centre of its
    bounding box, stamped by the detection's header (the array's when that is zero).
    A detection without an id gives no sample."""
    t_array = _time(msg, True, log_t, use_header)
    out = []
    for det in msg.detections:
        name = detection_id(det)
        if name is None:
            continue
        t = t_array
        if use_header:
            own = stamp_ns(getattr(getattr(det, "header", None), "stamp", None))
            t = own if own else t_array
        out.append(_from_pose(name, t, det.bbox.center))
    return out


_ARRAYS = {
    "geometry_msgs/PoseArray": _pose_array,
    "visualization_msgs/MarkerArray": _marker_array,
    "vision_msgs/Detection3DArray": _detection_array,
}


def _strip_slash(frame: str) -> str:
    return frame.lstrip("/")


def field_value(msg: Any, field: str) -> Any:
    """The field ``field`` of ``msg`` (``a.b`` for a nested one)."""
    value = msg
    for name in field.split("."):
        try:
            value = getattr(value, name)
        except AttributeError:
            raise AttributeError(f"no field {field!r} in the message") from None
    return value


def string_data(msg: Any, field: str = "data") -> str:
    """The action label: std_msgs/String's ``data``, or the mapping's ``action_field``."""
    return str(field_value(msg, field))


def bool_data(msg: Any, field: str = "data") -> bool:
    """The bumper state: std_msgs/Bool's ``data``, or the mapping's ``bumper_field``
    (a boolean, or a number 0/1; a text "false" is not taken as true)."""
    value = field_value(msg, field)
    if isinstance(value, str) or value not in (True, False):
        raise ValueError(f"field {field!r} is {value!r}, not a boolean")
    return bool(value)


def twist_sample(
    msg: Any, msgtype: str, log_t: int, use_header: bool = True
) -> tuple[int, float, float]:
    """``(t, linear.x, angular.z)`` from Twist or TwistStamped."""
    if normalise_type(msgtype) == "geometry_msgs/TwistStamped":
        return (
            _time(msg, True, log_t, use_header),
            float(msg.twist.linear.x),
            float(msg.twist.angular.z),
        )
    return log_t, float(msg.linear.x), float(msg.angular.z)
