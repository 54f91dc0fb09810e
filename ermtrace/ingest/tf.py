"""The tf tree: edges ``parent -> child`` from ``/tf`` and ``/tf_static``, resolved to
poses in the world frame.

A body's pose in the world is the composition of the edges on its path from the world
frame down to it (``map -> odom -> base_link``). Composition is planar: each edge is
taken as ``(x, y, yaw)``, which is exact when the tree's rotations are about +z, as
in a planar arena. An edge published on a static topic (``/tf_static``, latched, from
``static_transform_publisher``) holds for all time: it never ages, whatever its stamp.
A body is static when every edge of its path is.

As a stage of ingest (``docs/ingest.md``, "tf"): :func:`tree_of` builds the tree from the
edges the read/decode stage gathered, and :func:`add_world_bodies` adds the world poses
of the mapped frames to the pose samples, before the clean stage.
"""

from __future__ import annotations

import fnmatch
from collections import defaultdict
from dataclasses import dataclass, field

import numpy as np

from ermtrace.geometry import canonical_yaw, wrap_radians
from ermtrace.ingest.mapping import ROBOT, LogMapping
from ermtrace.ingest.samples import NS, Samples
from ermtrace.ingest.sampling import poses_at
from ermtrace.ingest.warning import IngestWarning, WarningKind


def strip(frame: str) -> str:
    return frame.lstrip("/")


def is_static_topic(topic: str) -> bool:
    """``/tf_static`` and namespaced variants (``/robot1/tf_static``)."""
    return topic.rstrip("/").endswith("tf_static")


@dataclass
class Edge:
    """Samples of one ``parent -> child`` transform (log order; sorted by :meth:`arrays`)."""

    parent: str
    child: str
    static: bool = False
    t: list[int] = field(default_factory=list)
    log: list[int] = field(default_factory=list)
    x: list[float] = field(default_factory=list)
    y: list[float] = field(default_factory=list)
    yaw: list[float] = field(default_factory=list)
    norm: list[float] = field(default_factory=list)

    def add(self, t: int, log: int, x: float, y: float, yaw: float, norm: float) -> None:
        self.t.append(t)
        self.log.append(log)
        self.x.append(x)
        self.y.append(y)
        self.yaw.append(yaw)
        self.norm.append(norm)

    def __len__(self) -> int:
        return len(self.t)

    def arrays(self) -> tuple[np.ndarray, ...]:
        """``(t, log, x, y, yaw, norm)`` sorted by time (recording time for a static edge,
        whose stamps carry no meaning), the last sample kept for a repeated time."""
        t = np.asarray(self.log if self.static else self.t, dtype=np.int64)
        cols = [np.asarray(c, dtype=float) for c in (self.x, self.y, self.yaw, self.norm)]
        log = np.asarray(self.log, dtype=np.int64)
        order = np.argsort(t, kind="stable")
        t, log, cols = t[order], log[order], [c[order] for c in cols]
        if len(t) > 1:
            last = np.append(t[1:] != t[:-1], True)
            t, log, cols = t[last], log[last], [c[last] for c in cols]
        return (t, log, *cols)


class Tree:
    """All edges seen, keyed by child frame (a child has one parent in tf)."""

    def __init__(self) -> None:
        self.edges: dict[tuple[str, str], Edge] = {}
        self.warnings: list[IngestWarning] = []

    def add(
        self,
        parent: str,
        child: str,
        static: bool,
        t: int,
        log: int,
        x: float,
        y: float,
        yaw: float,
        norm: float,
    ) -> None:
        key = (strip(parent), strip(child))
        e = self.edges.get(key)
        if e is None:
            e = self.edges[key] = Edge(key[0], key[1], static)
        e.static = e.static or static
        e.add(t, log, x, y, yaw, norm)

    def add_arrays(
        self,
        parent: str,
        child: str,
        static: bool,
        t: np.ndarray,
        log: np.ndarray,
        x: np.ndarray,
        y: np.ndarray,
        yaw: np.ndarray,
        norm: np.ndarray,
    ) -> None:
        """Many samples of one edge at once (in the order they were read)."""
        key = (strip(parent), strip(child))
        e = self.edges.get(key)
        if e is None:
            e = self.edges[key] = Edge(key[0], key[1], static)
        e.static = e.static or static
        for col, a in ((e.t, t), (e.log, log), (e.x, x), (e.y, y), (e.yaw, yaw), (e.norm, norm)):
            col.extend(a.tolist())

    def parents(self) -> dict[str, Edge]:
        """child -> its edge; a child published under several parents keeps the busiest."""
        by_child: dict[str, list[Edge]] = defaultdict(list)
        for e in self.edges.values():
            by_child[e.child].append(e)
        out = {}
        for child, es in by_child.items():
            es.sort(key=lambda e: (-len(e), e.parent))
            if len(es) > 1:
                self.warnings.append(
                    IngestWarning(
                        WarningKind.UNUSED_TOPIC,
                        "tf",
                        f"tf: frame {child!r} has several parents ({', '.join(e.parent for e in es)}); "
                        f"{es[0].parent!r} (most samples) used",
                    )
                )
            out[child] = es[0]
        return out

    def frames(self) -> list[str]:
        return sorted({f for k in self.edges for f in k})

    def path(self, frame: str, parents: dict[str, Edge]) -> list[Edge]:
        """Edges from the root down to ``frame`` (empty if ``frame`` is a root)."""
        out: list[Edge] = []
        seen = {frame}
        while frame in parents:
            e = parents[frame]
            out.append(e)
            frame = e.parent
            if frame in seen:  # a cycle: tf forbids it; stop rather than loop
                break
            seen.add(frame)
        return out[::-1]

    def root(self, frame: str, parents: dict[str, Edge]) -> str:
        p = self.path(frame, parents)
        return p[0].parent if p else frame


@dataclass
class Body:
    """One body's world poses: sorted times (ns), x, y, yaw, quaternion norms."""

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray
    norm: np.ndarray
    static: bool
    chain: list[str]


def compose(path: list[Edge], max_age_ns: int) -> Body:
    """The pose of the path's last child in the frame of its first parent.

    Sampled at the times of the busiest moving edge; the other moving edges are
    interpolated there (samples with an edge farther than ``max_age`` away are
    dropped, as a gap would be) and static edges hold their last value.
    """
    arrays = [e.arrays() for e in path]
    chain = [path[0].parent, *(e.child for e in path)]
    moving = [i for i, e in enumerate(path) if not e.static]
    if len(path) == 1:
        t, _, x, y, yaw, norm = arrays[0]
        return Body(t, x, y, yaw, norm, path[0].static, chain)
    if moving:
        base = max(moving, key=lambda i: len(arrays[i][0]))
        at = arrays[base][0]
    else:
        at = np.array([max(int(a[0][-1]) for a in arrays)], dtype=np.int64)
    ok = np.ones(len(at), dtype=bool)
    x = np.zeros(len(at))
    y = np.zeros(len(at))
    yaw = np.zeros(len(at))
    worst = np.ones(len(at))
    for e, (t, _, ex, ey, eyaw, enorm) in zip(path, arrays, strict=True):
        if e.static:
            i = np.clip(np.searchsorted(t, at, side="right") - 1, 0, len(t) - 1)
            cx, cy, cyaw, cn = ex[i], ey[i], eyaw[i], enorm[i]
        else:
            cx, cy, cyaw, cn, cok = _interp(t, ex, ey, eyaw, enorm, at, max_age_ns)
            ok &= cok
        c, s = np.cos(yaw), np.sin(yaw)
        x, y = x + c * cx - s * cy, y + s * cx + c * cy
        yaw = yaw + cyaw
        worst = np.where(np.abs(cn - 1) > np.abs(worst - 1), cn, worst)
    return Body(at[ok], x[ok], y[ok], canonical_yaw(yaw[ok]), worst[ok], not moving, chain)


def _interp(
    t: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    yaw: np.ndarray,
    norm: np.ndarray,
    at: np.ndarray,
    max_age_ns: int,
) -> tuple[np.ndarray, ...]:
    ox, oy, oyaw, ok = poses_at(t, x, y, yaw, at, max_age_ns)
    i = np.clip(np.searchsorted(t, at), 0, len(t) - 1)
    return ox, oy, wrap_radians(np.where(ok, oyaw, 0.0)), norm[i], ok


def frame_matches(patterns: tuple[str, ...], frame: str) -> bool:
    return any(fnmatch.fnmatchcase(strip(frame), strip(p)) for p in patterns)


@dataclass
class Resolved:
    """What the tree gives the trace: bodies by name, the world frame, warnings."""

    bodies: dict[str, Body]
    world: str | None
    warnings: list[IngestWarning]
    chains: dict[str, str]


def resolve_tree(
    tree: Tree,
    robot_frame: str | None,
    object_frames: tuple[str, ...] | None,
    world_frame: str | None,
    max_age_ns: int,
    robot_name: str = "robot",
) -> Resolved:
    """World poses of the robot frame and of the object frames.

    The world is ``world_frame``, else the root of the robot frame's tree, else the
    most common parent. Without ``object_frames`` the objects are the world's direct
    children other than the robot and the frames between it and the world (``odom``);
    with them, every matching frame connected to the world, through any chain. A frame
    that does not reach the world is ignored, with a warning.
    """
    warnings: list[IngestWarning] = []
    parents = tree.parents()
    warnings += tree.warnings
    if not parents:
        return Resolved({}, world_frame, warnings, {})
    robot = strip(robot_frame) if robot_frame is not None else None
    if world_frame is not None:
        world = strip(world_frame)
    elif robot is not None and robot in parents:
        world = tree.root(robot, parents)
    else:
        counts: dict[str, int] = defaultdict(int)
        for e in parents.values():
            counts[e.parent] += len(e)
        world = max(sorted(counts), key=lambda p: counts[p])
    bodies: dict[str, Body] = {}
    chains: dict[str, str] = {}

    def to_world(frame: str) -> list[Edge] | None:
        p = tree.path(frame, parents)
        for i, e in enumerate(p):
            if e.parent == world:
                return p[i:]
        return None

    between: set[str] = set()
    if robot is not None and robot in parents:
        p = to_world(robot)
        if p:
            bodies[robot_name] = compose(p, max_age_ns)
            chains[robot_name] = " -> ".join(bodies[robot_name].chain)
            between = {e.parent for e in p}
    ignored = []
    for child in sorted(parents):
        if child in (robot, world) or child in between:
            continue
        if object_frames is None:
            if parents[child].parent != world:
                ignored.append(child)
                continue
        elif not frame_matches(object_frames, child):
            continue
        p = to_world(child)
        if p is None:
            ignored.append(child)
            continue
        bodies[child] = compose(p, max_age_ns)
        chains[child] = " -> ".join(bodies[child].chain)
    if ignored:
        more = f", ... {len(ignored) - 8} more" if len(ignored) > 8 else ""
        how = "not relative to" if object_frames is None else "not connected to"
        warnings.append(
            IngestWarning(
                WarningKind.UNUSED_TOPIC,
                "tf",
                f"tf: frames {how} {world!r} ignored: {', '.join(ignored[:8])}{more}",
            )
        )
    return Resolved(bodies, world, warnings, chains)


# ---------------------------------------------------------------- the tf stage


def tree_of(
    edges: dict[tuple[str, str], Samples], static_edges: dict[tuple[str, str], Samples]
) -> Tree:
    """Every tf edge read (``(child, parent) -> samples``), as the tree
    :func:`resolve_tree` composes."""
    tree = Tree()
    for store, is_static in ((edges, False), (static_edges, True)):
        for (child, parent), rows in store.items():
            tree.add_arrays(
                parent,
                child,
                is_static,
                *(rows.column(c) for c in ("t", "log", "x", "y", "yaw", "norm")),
            )
    return tree


@dataclass
class TfBodies:
    """What the tf tree gave: its world frame, each body's chain of frames, and the
    display names of the bodies whose poses come from static transforms."""

    world: str | None
    chains: dict[str, str]
    static: set[str]


def add_world_bodies(
    tree: Tree, mapping: LogMapping, poses: dict[str, Samples], warnings: list[IngestWarning]
) -> TfBodies:
    """Compose the mapped frames into world poses and add them to ``poses`` (raw name ->
    samples), as if a topic had carried them."""
    frames = resolve_tree(
        tree,
        mapping.robot_frame,
        mapping.object_frames,
        mapping.world_frame,
        round(mapping.max_age * NS),
        ROBOT,
    )
    warnings += frames.warnings
    static: set[str] = set()
    for name, body in frames.bodies.items():
        poses[name].extend(_samples_of(body))
        if body.static:
            static.add(mapping.display_name(name) if name != ROBOT else ROBOT)
    return TfBodies(frames.world, frames.chains, static)


def _samples_of(body: Body) -> Samples:
    """A resolved body as samples (its composed times serve as recording times)."""
    out = Samples()
    out.add_arrays(
        body.t, body.t, np.arange(len(body.t), dtype=np.int64), body.x, body.y, body.yaw, body.norm
    )
    return out


def no_robot_frame(frame: str, tree: Tree, world: str | None) -> str:
    """Why a tf robot frame gave no pose, with the frames the log does have."""
    edges = sorted(tree.edges)
    listing = ", ".join(f"{p} -> {c}" for p, c in edges[:16]) + (
        f", ... {len(edges) - 16} more" if len(edges) > 16 else ""
    )
    children = {c for _, c in edges}
    if frame.lstrip("/") in children:
        why = f"tf frame {frame} is not connected to the world frame {world!r}"
    else:
        why = f"tf frame {frame} is not in the log"
    return f"the robot ({why}) has no valid pose; tf frames: {listing or 'none'}"
