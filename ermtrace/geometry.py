"""Planar geometry shared by simgen and ingest: one definition of `dist`/`ang`.

Both simgen (which writes the Parquet sample's observations itself) and ingest
(which derives them from a log's pose stream) call these functions, so the same
poses give bit-identical observations whichever way they travel.

Headings are *canonical yaws*: radians in (-π, π] rounded to a multiple of
:data:`YAW_RESOLUTION` (2⁻⁴⁰ rad, about 1e-12 rad). The rounding is what makes the
formats agree: a yaw written as a quaternion (MCAP, ROS bags) comes back through
``atan2`` up to a few ulps (~1e-16 rad) off, and no floating-point yaw is a fixed
point of that round trip in general; rounded to a grid 1000 times coarser than
that error, a canonical yaw is recovered exactly from any format.
"""

from __future__ import annotations

import math

import numpy as np

#: Grid of canonical yaws (radians); a power of two, so rounding to it is exact.
YAW_RESOLUTION = 2.0**-40
_YAW_MAX = np.floor(np.pi / YAW_RESOLUTION) * YAW_RESOLUTION  # largest grid yaw <= π


def wrap_radians(a: np.ndarray) -> np.ndarray:
    """Radians → (-π, π]."""
    w = np.mod(np.asarray(a, dtype=float) + np.pi, 2 * np.pi) - np.pi
    return np.where(w <= -np.pi, np.pi, w)


def wrap_degrees(a: np.ndarray) -> np.ndarray:
    """Degrees → (-180, 180]."""
    w = np.mod(np.asarray(a, dtype=float) + 180.0, 360.0) - 180.0
    return np.where(w <= -180.0, 180.0, w)


def canonical_yaw(yaw: np.ndarray) -> np.ndarray:
    """``yaw`` (radians, any range) wrapped and rounded to the canonical grid.

    Idempotent, and exact for a canonical yaw that went through a quaternion and back.
    """
    q = np.round(wrap_radians(yaw) / YAW_RESOLUTION) * YAW_RESOLUTION
    return np.clip(q, -_YAW_MAX, _YAW_MAX)


def dist_ang(
    robot_x: np.ndarray | float,
    robot_y: np.ndarray | float,
    robot_yaw: np.ndarray | float,
    obj_x: np.ndarray | float,
    obj_y: np.ndarray | float,
) -> tuple[np.ndarray, np.ndarray]:
    """Distance (m, centre to centre) and REP-103 bearing of objects seen from the robot.

    The bearing is degrees in (-180, 180], counter-clockwise positive (an object on
    the robot's left has a positive angle). Broadcasts.
    """
    dx = np.asarray(obj_x, dtype=float) - robot_x
    dy = np.asarray(obj_y, dtype=float) - robot_y
    dist = np.hypot(dx, dy)
    ang = wrap_degrees(np.degrees(wrap_radians(atan2(dy, dx) - robot_yaw)))
    return dist, ang


def atan2(y: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``arctan2`` from the C library (``math.atan2``), element by element.

    numpy's own ``arctan2`` can differ from it in the last bit depending on the CPU
    (the shipped Parquet sample, once written on another machine, differed from
    ingest's angles here in 16 of 248), so observations written by simgen on one
    machine and derived by ingest on another would not be bit-identical; ingest's
    yaws come from ``math.atan2`` for the same reason.
    """
    y, x = np.broadcast_arrays(np.asarray(y, dtype=float), np.asarray(x, dtype=float))
    flat = map(math.atan2, y.ravel().tolist(), x.ravel().tolist())
    return np.fromiter(flat, dtype=np.float64, count=y.size).reshape(y.shape)


def distance_label(dist_now: np.ndarray, dist_next: np.ndarray) -> np.ndarray:
    """The robot domain's class: ``"+"`` when the distance to the object grew or stayed
    (``dist[t+1] >= dist[t]``), ``"-"`` when it shrank (object array).

    The one definition, used for the learning sets (``ermtrace.learningsets``) and
    for simgen's dense test set, so both label an example the same way.
    """
    return np.where(np.asarray(dist_next) >= np.asarray(dist_now), "+", "-").astype(object)
