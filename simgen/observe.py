"""What the overhead camera reports: distance and angle from the learner to each object.

`dist` is metres between centres; `ang` is the bearing of the object relative to the
robot's heading, degrees in (-180, 180], counter-clockwise positive (REP-103: an
object on the robot's left has positive `ang`). The label of an example is "+" when
the distance grows or stays (`dist[t+1] >= dist[t]`), "-" when it shrinks.
"""

from __future__ import annotations

import numpy as np


def wrap_degrees(a: np.ndarray) -> np.ndarray:
    """Wrap degrees to (-180, 180]."""
    w = np.mod(np.asarray(a, dtype=float) + 180.0, 360.0) - 180.0
    return np.where(w == -180.0, 180.0, w)


def dist_ang(
    robot_x: np.ndarray,
    robot_y: np.ndarray,
    robot_yaw: np.ndarray,
    obj_x: np.ndarray,
    obj_y: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Distance (m) and REP-103 bearing (deg) of objects seen from the robot; broadcasts."""
    dx = np.asarray(obj_x) - robot_x
    dy = np.asarray(obj_y) - robot_y
    dist = np.hypot(dx, dy)
    ang = wrap_degrees(np.degrees(np.arctan2(dy, dx) - robot_yaw))
    return dist, ang


def label(dist_now: np.ndarray, dist_next: np.ndarray) -> np.ndarray:
    """"+" when the distance increased or stayed, "-" when it decreased (object array)."""
    return np.where(np.asarray(dist_next) >= np.asarray(dist_now), "+", "-").astype(object)


def three_rule_model(ang: np.ndarray) -> np.ndarray:
    """The paper's approximate model: "-" when -90 <= ang <= 90, else "+"."""
    a = np.asarray(ang, dtype=float)
    return np.where(np.abs(a) <= 90.0, "-", "+").astype(object)
