"""A SimRun as the time-ordered message stream every log format carries.

Topics follow docs/ingest.md ("simgen's files"): ``/robot/pose`` and ``/objects/<name>/pose``
(PoseStamped in frame ``world``), ``/robot/action`` (String, at each action start),
``/robot/bumper`` (Bool), ``/robot/cmd_vel`` (Twist).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, NamedTuple, Protocol

import numpy as np
import pandas as pd

from ermtrace import files

ROBOT = "robot"
FRAME = "world"
ACTION_TOPIC = "/robot/action"
BUMPER_TOPIC = "/robot/bumper"
CMD_VEL_TOPIC = "/robot/cmd_vel"
METADATA_TOPIC = "/simgen/metadata"


class RunLike(Protocol):
    """The parts of ``simgen.run.SimRun`` a writer reads."""

    poses: pd.DataFrame
    actions: pd.DataFrame
    cmd_vel: pd.DataFrame
    bumper: pd.DataFrame
    metadata: dict[str, Any]
    testgrid: pd.DataFrame | None


class Event(NamedTuple):
    """One message: ``kind`` is ``pose``, ``action``, ``bumper`` or ``cmd_vel``."""

    t_ns: int
    topic: str
    kind: str
    values: tuple[Any, ...]


def pose_topic(name: str) -> str:
    return "/robot/pose" if name == ROBOT else f"/objects/{name}/pose"


def to_ns(t: np.ndarray | pd.Series) -> np.ndarray:
    """Seconds → integer nanoseconds (the same rounding every reader inverts)."""
    return np.round(np.asarray(t, dtype=float) * 1e9).astype(np.int64)


def start_ns(run: RunLike) -> int:
    """Wall-clock stamp of simulated time 0 (``metadata['start_time_ns']``; 0 if absent)."""
    return int(run.metadata.get("start_time_ns", 0) or 0)


def events(run: RunLike) -> Iterator[Event]:
    """All messages of ``run`` in time order (poses before an action at the same instant),
    stamped from the run's start time."""
    rows: list[Event] = []
    off = start_ns(run)
    p = run.poses
    for tn, name, x, y, yaw in zip(
        to_ns(p["t"]) + off,
        p["object"].astype(str),
        p["x"].to_numpy(float),
        p["y"].to_numpy(float),
        p["yaw"].to_numpy(float),
        strict=True,
    ):
        rows.append(Event(int(tn), pose_topic(name), "pose", (float(x), float(y), float(yaw))))
    a = run.actions
    for tn, act in zip(to_ns(a["t"]) + off, a["action"].astype(str), strict=True):
        rows.append(Event(int(tn), ACTION_TOPIC, "action", (act,)))
    b = run.bumper
    for tn, active in zip(to_ns(b["t"]) + off, b["active"].to_numpy(bool), strict=True):
        rows.append(Event(int(tn), BUMPER_TOPIC, "bumper", (bool(active),)))
    c = run.cmd_vel
    for tn, lin, ang in zip(
        to_ns(c["t"]) + off, c["linear"].to_numpy(float), c["angular"].to_numpy(float), strict=True
    ):
        rows.append(Event(int(tn), CMD_VEL_TOPIC, "cmd_vel", (float(lin), float(ang))))
    order = {"pose": 0, "action": 1, "bumper": 2, "cmd_vel": 3}
    rows.sort(key=lambda e: (e.t_ns, order[e.kind]))
    yield from rows


def topics(run: RunLike) -> list[tuple[str, str]]:
    """``(topic, kind)`` of every topic the run publishes, robot first."""
    names = list(dict.fromkeys(run.poses["object"].astype(str)))
    names.sort(key=lambda n: (n != ROBOT, n))
    out = [(pose_topic(n), "pose") for n in names]
    out += [(ACTION_TOPIC, "action"), (BUMPER_TOPIC, "bumper"), (CMD_VEL_TOPIC, "cmd_vel")]
    return out


def quaternion(yaw: float) -> tuple[float, float, float, float]:
    """``(x, y, z, w)`` of a rotation by ``yaw`` about +z."""
    return 0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0)


def metadata_json(run: RunLike) -> str:
    return json.dumps(run.metadata, sort_keys=True, default=json_default)


def json_default(o: Any) -> Any:
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def testgrid_parquet_bytes(run: RunLike) -> bytes | None:
    if run.testgrid is None:
        return None
    import io

    buf = io.BytesIO()
    run.testgrid.to_parquet(buf, index=False)
    return buf.getvalue()


def sidecar(path: Path, suffix: str) -> Path:
    """``run.bag`` → ``run<suffix>`` next to it (``.testgrid.parquet``, ``.meta.json``)."""
    return path.with_name(path.name.split(".")[0] + suffix)


@contextmanager
def atomic_path(target: Path) -> Iterator[Path]:
    """A temporary path ending in ``target``'s name (writers such as rosbags derive
    names from it; a ROS 2 bag is a folder), renamed onto ``target`` only if the block
    succeeds (:mod:`ermtrace.files`); missing parent folders are created."""
    with files.atomic_path(target, parents=True, keep_name=True, replace_dir=True) as tmp:
        yield tmp


def write_sidecars(run: RunLike, path: Path, metadata: bool) -> None:
    """Test set (and metadata when the format cannot hold it) next to ``path``, atomically."""
    grid = testgrid_parquet_bytes(run)
    if grid is not None:
        with atomic_path(sidecar(path, ".testgrid.parquet")) as tmp:
            tmp.write_bytes(grid)
    if metadata:
        with atomic_path(sidecar(path, ".meta.json")) as tmp:
            tmp.write_text(metadata_json(run), encoding="utf-8")


Writer = Callable[[RunLike, Path], None]
