"""Message definitions that ermtrace reads but rosbags' standard typestores lack.

A ROS 1 bag and an MCAP file carry the definition of every type they hold; a ROS 2 bag
written before the sqlite3 storage kept ``message_definitions`` (rosbag2 before Iron)
does not, so its types come from rosbags' standard ROS 2 Humble store, which has no
``turtlesim`` and no ``vision_msgs``. These definitions are registered into that store
(:func:`ros2_store`); a bag that carries its own definition still overlays it.
"""

from __future__ import annotations

from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

ROS2_DEFINITIONS: dict[str, str] = {
    # turtlesim (ROS 2 Humble; ROS 1 ``turtlesim/Pose`` has the same fields)
    "turtlesim/msg/Pose": (
        "float32 x\nfloat32 y\nfloat32 theta\n\nfloat32 linear_velocity\nfloat32 angular_velocity\n"
    ),
    # vision_msgs 4 (ROS 2 Humble)
    "vision_msgs/msg/ObjectHypothesis": "string class_id\nfloat64 score\n",
    "vision_msgs/msg/ObjectHypothesisWithPose": (
        "vision_msgs/ObjectHypothesis hypothesis\ngeometry_msgs/PoseWithCovariance pose\n"
    ),
    "vision_msgs/msg/BoundingBox3D": "geometry_msgs/Pose center\ngeometry_msgs/Vector3 size\n",
    "vision_msgs/msg/Detection3D": (
        "std_msgs/Header header\nvision_msgs/ObjectHypothesisWithPose[] results\n"
        "vision_msgs/BoundingBox3D bbox\nstring id\n"
    ),
    "vision_msgs/msg/Detection3DArray": (
        "std_msgs/Header header\nvision_msgs/Detection3D[] detections\n"
    ),
}


def ros2_store() -> Typestore:
    """rosbags' ROS 2 Humble types with :data:`ROS2_DEFINITIONS` added."""
    store = get_typestore(Stores.ROS2_HUMBLE)
    for name, text in ROS2_DEFINITIONS.items():
        store.register(get_types_from_msg(text, name))
    return store
