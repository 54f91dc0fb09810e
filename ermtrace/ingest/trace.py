"""The canonical trace: planar poses per object and the robot's action starts.

Readers of message logs hand a :class:`~ermtrace.ingest.readers.base.MessageSource`
to :func:`trace_from_source`, which resolves the mapping against the log's topics
(:mod:`ermtrace.ingest.topics`), decodes only the mapped topics, and cleans what it gets (documented in
``docs/ingest.md``): non-finite poses dropped, quaternions renormalised (zero ones
dropped), samples sorted when time goes backwards, duplicate stamps collapsed to the
last one; each with a warning.
"""

from __future__ import annotations

import re
from array import array
from collections import Counter, defaultdict
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ermtrace.errors import InputError
from ermtrace.geometry import canonical_yaw
from ermtrace.ingest import bulk, tf
from ermtrace.ingest import messages as m
from ermtrace.ingest.cmdvel import Segmentation, segment
from ermtrace.ingest.cmdvel import (
    discretise as discretise,  # re-exported for callers of the old home
)
from ermtrace.ingest.mapping import ACTIONS, ROBOT, Mapping, MappingError
from ermtrace.ingest.readers.base import MessageSource, RawBatch, TopicInfo
from ermtrace.ingest.topics import TopicPlan, is_glob, resolve

QUAT_TOLERANCE = 1e-3
NS = 1_000_000_000


@dataclass
class Trace:
    """Poses and actions of one run, plus what the log said about itself.

    ``poses``: ``t`` (s), ``object``, ``x``, ``y`` (m), ``yaw`` (rad), ``t_ns`` (int);
    ``actions``: ``t``, ``step``, ``action``, ``interrupted``, ``t_ns``;
    ``static_objects``: bodies from static transforms, whose pose never ages.
    """

    poses: pd.DataFrame
    actions: pd.DataFrame
    metadata: dict[str, Any] = field(default_factory=dict)
    behaviours: dict[str, str] | None = None
    test_set: pd.DataFrame | None = None
    topics: list[TopicInfo] = field(default_factory=list)
    resolved: dict[str, Any] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    expected_objects: list[str] = field(default_factory=list)
    static_objects: set[str] = field(default_factory=set)


# ---------------------------------------------------------------- samples


class Samples:
    """One body's pose samples as typed columns (8 bytes a value, not a Python tuple),
    so what ingest holds is close to the size of the canonical trace itself.

    ``log`` and ``order`` (the reader's rank of the message) put samples read batch by
    batch back into log-time order with :meth:`sort`."""

    __slots__ = ("log", "norm", "order", "t", "x", "y", "yaw")

    def __init__(self) -> None:
        self.t, self.log, self.order = array("q"), array("q"), array("q")
        self.x, self.y, self.yaw, self.norm = array("d"), array("d"), array("d"), array("d")

    def add(self, s: m.PoseSample, log_ns: int, order: int = 0) -> None:
        self.t.append(s.t)
        self.log.append(log_ns)
        self.order.append(order)
        self.x.append(s.x)
        self.y.append(s.y)
        self.yaw.append(s.yaw)
        self.norm.append(s.quat_norm)

    def add_arrays(
        self,
        t: np.ndarray,
        log: np.ndarray,
        order: np.ndarray,
        x: np.ndarray,
        y: np.ndarray,
        yaw: np.ndarray,
        norm: np.ndarray,
    ) -> None:
        """Many samples at once (bulk-decoded)."""
        for name, a in (
            ("t", t),
            ("log", log),
            ("order", order),
            ("x", x),
            ("y", y),
            ("yaw", yaw),
            ("norm", norm),
        ):
            col = getattr(self, name)
            col.frombytes(
                np.ascontiguousarray(
                    a, dtype=np.int64 if col.typecode == "q" else np.float64
                ).tobytes()
            )

    def extend(self, other: Samples) -> None:
        for name in self.__slots__:
            getattr(self, name).extend(getattr(other, name))

    def sort(self) -> None:
        """Stable sort by (recording time, read order): the order a time-ordered merge of
        the log's messages would have delivered them in."""
        log, order = self.column("log"), self.column("order")
        if (
            len(log) < 2
            or ((np.diff(log) > 0) | ((np.diff(log) == 0) & (np.diff(order) >= 0))).all()
        ):
            return
        idx = np.argsort(order, kind="stable")
        idx = idx[np.argsort(log[idx], kind="stable")]
        for name in self.__slots__:
            col = getattr(self, name)
            setattr(self, name, array(col.typecode, self.column(name)[idx].tobytes()))

    def __len__(self) -> int:
        return len(self.t)

    def column(self, name: str) -> np.ndarray:
        a = getattr(self, name)
        dtype = np.int64 if a.typecode == "q" else np.float64
        return np.frombuffer(a, dtype=dtype).copy() if len(a) else np.empty(0, dtype)


# ---------------------------------------------------------------- reading


def trace_from_source(source: MessageSource, mapping: Mapping) -> Trace:
    """Read the mapped topics of ``source`` into a clean :class:`Trace`."""
    path = source.path
    topics = source.topics()
    plan = resolve(mapping, topics, path)
    msgs = _read_messages(source, plan, mapping.stamp == "header")
    tree = _tf_tree(msgs)
    warnings = list(plan.warnings)
    frames = _tf_bodies(tree, mapping, msgs.poses, warnings) if plan.tf_topics else None
    static = frames.static if frames is not None else set()
    poses = poses_frame(msgs.poses, mapping, path, warnings, static)
    problems = []  # what the mapping got wrong that only the messages show, reported together
    if ROBOT not in set(poses["object"].unique()):
        problems.append(_no_robot_pose(plan, mapping, tree, frames))
    actions, seg = _actions(plan, mapping, msgs, path, warnings, problems)
    if problems:
        raise MappingError(path, problems)
    actions = mark_interrupted(actions, msgs.bumper)
    return Trace(
        poses=poses,
        actions=actions,
        topics=topics,
        resolved=_resolved(plan, mapping, seg, frames, poses),
        warnings=warnings,
        expected_objects=_expected_objects(plan, mapping),
        static_objects=static,
    )


@dataclass
class _Messages:
    """What the mapped topics hold, each in log-time order: pose samples per raw object
    name, tf edges ``(child frame, parent frame)`` (static topics apart), action labels
    ``(t_ns, label)``, velocity commands ``(t_ns, linear, angular)`` and bumper states
    ``(t_ns, pressed)``."""

    poses: dict[str, Samples]
    tf_edges: dict[tuple[str, str], Samples]
    tf_static_edges: dict[tuple[str, str], Samples]
    actions: list[tuple[int, str]]
    twists: list[tuple[int, float, float]]
    bumper: list[tuple[int, bool]]


def _roles(plan: TopicPlan) -> dict[str, str]:
    """``{topic: "pose" | "tf" | "action" | "cmd_vel" | "bumper"}``: one dict lookup per
    message decides what it is."""
    role: dict[str, str] = {t: "pose" for t in plan.object_topics}
    role.update({t: "tf" for t in plan.tf_topics})
    for r, t in (
        ("pose", plan.robot_topic),
        ("action", plan.action_topic),
        ("cmd_vel", plan.cmd_vel_topic),
        ("bumper", plan.bumper_topic),
    ):
        if t:
            role[t] = r
    return role


def _tf_body_name(frame: str) -> str | None:
    return frame.lstrip("/")  # every edge is kept: the tree resolves chains afterwards


def _read_messages(source: MessageSource, plan: TopicPlan, use_header: bool) -> _Messages:
    """Decode the planned topics, in bulk where :mod:`ermtrace.ingest.bulk` can."""
    role = _roles(plan)
    static_topics = {t for t in plan.tf_topics if tf.is_static_topic(t)}
    names = {**plan.object_topics, **({plan.robot_topic: ROBOT} if plan.robot_topic else {})}
    raw: dict[str, Samples] = defaultdict(Samples)
    tf_raw: dict[tuple[str, str], Samples] = defaultdict(Samples)
    tf_static_raw: dict[tuple[str, str], Samples] = defaultdict(Samples)
    # batches come in file order; (log time, read order) keys restore the time order
    timed: dict[str, list[tuple[int, int, Any]]] = {"action": [], "cmd_vel": [], "bumper": []}
    for batch in source.batches(set(role)):
        kind, name = role[batch.topic], names.get(batch.topic)
        edges = tf_static_raw if batch.topic in static_topics else tf_raw
        if not _bulk_batch(batch, kind, name, raw, edges, timed, use_header, None, _tf_body_name):
            _decode_batch(batch, kind, name, raw, edges, timed, use_header, source.path)
    for rows in (*raw.values(), *tf_raw.values(), *tf_static_raw.values()):
        rows.sort()
    for items in timed.values():
        items.sort(key=lambda r: (r[0], r[1]))
    return _Messages(
        raw,
        tf_raw,
        tf_static_raw,
        [(t, v) for t, _, v in timed["action"]],
        [v for _, _, v in timed["cmd_vel"]],
        [v for _, _, v in timed["bumper"]],
    )


def _decode_batch(
    batch: RawBatch,
    kind: str,
    name: str | None,
    raw: dict[str, Samples],
    edges: dict[tuple[str, str], Samples],
    timed: dict[str, list[tuple[int, int, Any]]],
    use_header: bool,
    path: Path,
) -> None:
    """A batch message by message through the library decoder (what bulk cannot read)."""
    topic, msgtype = batch.topic, batch.msgtype
    for log_ns, order, msg in zip(
        batch.log_ns.tolist(), batch.order.tolist(), batch.decoded(), strict=True
    ):
        try:
            if kind == "pose":
                rows = raw[name or ""]
                for s in m.pose_samples(msg, msgtype, log_ns, use_header):
                    rows.add(s, log_ns, order)
            elif kind == "tf":
                for s in m.pose_samples(msg, msgtype, log_ns, use_header):
                    edges[((s.frame or "").lstrip("/"), (s.parent or "").lstrip("/"))].add(
                        s, log_ns, order
                    )
            elif kind == "action":
                timed[kind].append((log_ns, order, m.string_data(msg)))
            elif kind == "cmd_vel":
                timed[kind].append(
                    (log_ns, order, m.twist_sample(msg, msgtype, log_ns, use_header))
                )
            else:
                timed[kind].append((log_ns, order, (log_ns, m.bool_data(msg))))
        except (AttributeError, TypeError, ValueError) as exc:
            raise InputError(
                path, f"topic {topic}: message does not fit type {msgtype} ({exc})"
            ) from None


def _tf_tree(msgs: _Messages) -> tf.Tree:
    """Every tf edge read, as the tree :func:`ermtrace.ingest.tf.resolve_tree` composes."""
    tree = tf.Tree()
    for store, is_static in ((msgs.tf_edges, False), (msgs.tf_static_edges, True)):
        for (child, parent), rows in store.items():
            tree.add_arrays(
                parent,
                child,
                is_static,
                *(rows.column(c) for c in ("t", "log", "x", "y", "yaw", "norm")),
            )
    return tree


@dataclass
class _TfBodies:
    """What the tf tree gave: its world frame, each body's chain of frames, and the
    display names of the bodies whose poses come from static transforms."""

    world: str | None
    chains: dict[str, str]
    static: set[str]


def _tf_bodies(
    tree: tf.Tree, mapping: Mapping, raw: dict[str, Samples], warnings: list[str]
) -> _TfBodies:
    """Compose the mapped frames into world poses and add them to ``raw``."""
    frames = tf.resolve_tree(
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
        raw[name].extend(_samples_of(body))
        if body.static:
            static.add(mapping.display_name(name) if name != ROBOT else ROBOT)
    return _TfBodies(frames.world, frames.chains, static)


def _no_robot_pose(
    plan: TopicPlan, mapping: Mapping, tree: tf.Tree, frames: _TfBodies | None
) -> str:
    if plan.robot_topic:
        return f"the robot ({plan.robot_topic}) has no valid pose in the log"
    world = frames.world if frames is not None else None
    return _no_robot_frame(mapping.robot_frame or "", tree, world)


def _actions(
    plan: TopicPlan,
    mapping: Mapping,
    msgs: _Messages,
    path: Path,
    warnings: list[str],
    problems: list[str],
) -> tuple[pd.DataFrame, Segmentation | None]:
    """The action steps, from labels or from velocity commands (then with their
    segmentation); a label problem joins ``problems``."""
    if not plan.action_topic:
        seg = segment(msgs.twists, mapping)
        warnings += seg.warnings
        return _actions_frame(seg.starts_ns, seg.labels), seg
    try:
        actions = actions_from_labels(
            msgs.actions, path, warnings, source=plan.action_topic, mapping=mapping
        )
    except InputError as exc:
        problems.append(exc.message)
        actions = _empty_actions()
    return actions, None


def _expected_objects(plan: TopicPlan, mapping: Mapping) -> list[str]:
    """The bodies the mapping asks for by name (globs excepted), robot first."""
    expected = [ROBOT, *plan.object_topics.values()]
    if mapping.object_frames:
        expected += [f.lstrip("/") for f in mapping.object_frames if not is_glob(f)]
    return list(dict.fromkeys(mapping.display_name(e) for e in expected))


def _resolved(
    plan: TopicPlan,
    mapping: Mapping,
    seg: Segmentation | None,
    frames: _TfBodies | None,
    poses: pd.DataFrame,
) -> dict[str, Any]:
    """What the mapping resolved to, as reports and ``ermtrace inspect`` show it."""
    resolved: dict[str, Any] = {
        "robot": plan.robot_topic
        or f"tf frame {mapping.robot_frame} on {', '.join(plan.tf_topics)}",
        "objects": {mapping.display_name(v): k for k, v in plan.object_topics.items()},
        "tf_topics": plan.tf_topics,
        "actions": plan.action_topic
        or f"{plan.cmd_vel_topic} (dead band {mapping.dead_band} rad/s)",
        "bumper": plan.bumper_topic,
    }
    if mapping.actions:
        resolved["action_labels"] = ", ".join(f"{k} -> {v}" for k, v in mapping.actions.items())
    if seg is not None:
        resolved["cmd_vel"] = {
            "command_period_s": seg.command_period_s,
            "runs": len(seg.runs),
            "steps": len(seg.starts_ns),
            "step_period_s": mapping.step_period,
            "ambiguous_runs": seg.ambiguous,
            "merged_steps": seg.merged,
            "suggested_step_period_s": seg.suggested_period_s,
        }
    if frames is not None:
        resolved["world_frame"] = frames.world
        resolved["tf_objects"] = sorted(
            set(poses["object"].unique()) - {ROBOT} - set(resolved["objects"])
        )
        resolved["tf_chains"] = {
            (k if k == ROBOT else mapping.display_name(k)): v
            for k, v in frames.chains.items()
            if v.count("->") > 1
        }
        resolved["static"] = sorted(frames.static)
    return resolved


def _bulk_batch(
    batch: RawBatch,
    kind: str,
    name: str | None,
    raw: dict[str, Samples],
    tf_raw: dict[tuple[str, str], Samples],
    timed: dict[str, list[tuple[int, int, Any]]],
    use_header: bool,
    tf_parent: str | None,
    tf_name: Callable[[str], str | None],
) -> bool:
    """Take a batch through :mod:`ermtrace.ingest.bulk`; False when it must be decoded
    message by message instead (same results, see the bulk module)."""
    if kind == "pose":
        return _bulk_poses(batch, raw, name or "", use_header)
    if kind == "tf":
        return _bulk_tf(batch, tf_raw, use_header, tf_parent, tf_name)
    return _bulk_timed(batch, kind, timed[kind], use_header)


def _bulk_poses(batch: RawBatch, raw: dict[str, Samples], name: str, use_header: bool) -> bool:
    p = bulk.poses(batch)
    if p is None:
        return False
    log, order = batch.log_ns, batch.order
    raw[name].add_arrays(
        p.times(log, use_header), log[p.msg], order[p.msg], p.x, p.y, p.yaw, p.norm
    )
    return True


def _bulk_tf(
    batch: RawBatch,
    tf_raw: dict[tuple[str, str], Samples],
    use_header: bool,
    tf_parent: str | None,
    tf_name: Callable[[str], str | None],
) -> bool:
    """Transforms, grouped by edge ``(body, parent frame)``; with ``tf_parent`` only the
    edges from that frame."""
    p = bulk.poses(batch)
    if p is None or p.frames is None or p.child is None or p.parent is None:
        return False
    parents = [f.lstrip("/") for f in p.frames]
    want = None if tf_parent is None else tf_parent.lstrip("/")
    keys: dict[tuple[str, str], int] = {}
    pair_key: dict[tuple[int, int], int] = {}
    code = np.empty(len(p.msg), dtype=np.int64)
    for i, (c, q) in enumerate(zip(p.child.tolist(), p.parent.tolist(), strict=True)):
        k = pair_key.get((c, q))
        if k is None:
            body = tf_name(p.frames[c]) if want is None or parents[q] == want else None
            k = -1 if body is None else keys.setdefault((body, parents[q]), len(keys))
            pair_key[(c, q)] = k
        code[i] = k
    log, order = batch.log_ns, batch.order
    t = p.times(log, use_header)
    for key, k in keys.items():
        sel = code == k
        msg = p.msg[sel]
        tf_raw[key].add_arrays(
            t[sel], log[msg], order[msg], p.x[sel], p.y[sel], p.yaw[sel], p.norm[sel]
        )
    return True


def _bulk_timed(
    batch: RawBatch, kind: str, out: list[tuple[int, int, Any]], use_header: bool
) -> bool:
    """Action labels, velocity commands or bumper states as ``(log, order, value)``."""
    log, order = batch.log_ns.tolist(), batch.order.tolist()
    if kind == "action":
        labels = bulk.texts(batch)
        if labels is None:
            return False
        out.extend(zip(log, order, labels, strict=True))
        return True
    if kind == "cmd_vel":
        tw = bulk.twists(batch, use_header)
        if tw is None:
            return False
        out.extend(zip(log, order, zip(*(a.tolist() for a in tw), strict=True), strict=True))
        return True
    values = bulk.flags(batch)
    if values is None:
        return False
    out.extend(zip(log, order, zip(log, values.tolist(), strict=True), strict=True))
    return True


def _samples_of(body: tf.Body) -> Samples:
    """A resolved tf body as samples (its composed times serve as recording times)."""
    out = Samples()
    out.add_arrays(
        body.t, body.t, np.arange(len(body.t), dtype=np.int64), body.x, body.y, body.yaw, body.norm
    )
    return out


def _no_robot_frame(frame: str, tree: tf.Tree, world: str | None) -> str:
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


# ---------------------------------------------------------------- cleaning


def poses_frame(
    raw: dict[str, Samples],
    mapping: Mapping,
    path: Path,
    warnings: list[str],
    static: set[str] | None = None,
) -> pd.DataFrame:
    """Per-object samples (stamp, x, y, yaw, quaternion norm, recording time) → the canonical pose
    table, cleaned, with renames applied. A body whose header stamps are all zero (a
    driver that never sets them) is timed by the recording time instead."""
    frames = []
    seen_names: dict[str, str] = {}
    for raw_name, rows in raw.items():
        name = ROBOT if raw_name == ROBOT else mapping.display_name(raw_name)
        if name in seen_names and seen_names[name] != raw_name:
            raise InputError(
                path, f"objects {seen_names[name]!r} and {raw_name!r} both map to {name!r}"
            )
        seen_names[name] = raw_name
        t_ns, log_ns = rows.column("t"), rows.column("log")
        if len(t_ns) and not t_ns.any() and log_ns.any() and name not in (static or ()):
            warnings.append(f"{name}: header stamps are all zero; recording times used")
            t_ns = log_ns
        frames.append(
            clean_samples(
                name,
                t_ns,
                rows.column("x"),
                rows.column("y"),
                rows.column("yaw"),
                rows.column("norm"),
                warnings,
            )
        )
    if not frames:
        return empty_poses()
    return pd.concat(frames, ignore_index=True)


def empty_poses() -> pd.DataFrame:
    return pd.DataFrame(
        {
            "t": pd.Series(dtype=float),
            "object": pd.Series(dtype=str),
            "x": pd.Series(dtype=float),
            "y": pd.Series(dtype=float),
            "yaw": pd.Series(dtype=float),
            "t_ns": pd.Series(dtype=np.int64),
        }
    )


def clean_samples(
    name: str,
    t_ns: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    yaw: np.ndarray,
    quat_norm: np.ndarray,
    warnings: list[str],
) -> pd.DataFrame:
    """Drop non-finite and zero-quaternion samples, sort, collapse duplicate stamps."""
    ok = np.isfinite(x) & np.isfinite(y) & np.isfinite(yaw) & np.isfinite(quat_norm)
    if (~ok).any():
        warnings.append(f"{name}: {int((~ok).sum())} pose(s) with NaN/inf values dropped")
    zero = ok & (quat_norm < 1e-9)
    if zero.any():
        warnings.append(f"{name}: {int(zero.sum())} pose(s) with a zero quaternion dropped")
    ok &= ~zero
    off = ok & (np.abs(quat_norm - 1.0) > QUAT_TOLERANCE)
    if off.any():
        warnings.append(
            f"{name}: {int(off.sum())} quaternion(s) not unit length (norm up to "
            f"{float(np.max(np.abs(quat_norm[off] - 1.0))) + 1:.3g}); yaw taken from the normalised rotation"
        )
    t_ns, x, y, yaw = t_ns[ok], x[ok], y[ok], yaw[ok]
    if len(t_ns) > 1 and (np.diff(t_ns) < 0).any():
        n_back = int((np.diff(t_ns) < 0).sum())
        warnings.append(f"{name}: time goes backwards {n_back} time(s); samples sorted by time")
    order = np.argsort(t_ns, kind="stable")
    t_ns, x, y, yaw = t_ns[order], x[order], y[order], yaw[order]
    if len(t_ns) > 1:
        # keep the last sample received for each stamp
        last = np.append(t_ns[1:] != t_ns[:-1], True)
        n_dup = int((~last).sum())
        if n_dup:
            warnings.append(f"{name}: {n_dup} duplicate timestamp(s); the last sample of each kept")
            t_ns, x, y, yaw = t_ns[last], x[last], y[last], yaw[last]
    return pd.DataFrame(
        {
            "t": t_ns / NS,
            "object": pd.Series([name] * len(t_ns), dtype=str),
            "x": x,
            "y": y,
            "yaw": canonical_yaw(yaw),
            "t_ns": t_ns,
        }
    )


def _empty_actions() -> pd.DataFrame:
    return pd.DataFrame(
        {
            "t": pd.Series(dtype=float),
            "step": pd.Series(dtype=np.int64),
            "action": pd.Series(dtype=str),
            "interrupted": pd.Series(dtype=bool),
            "t_ns": pd.Series(dtype=np.int64),
        }
    )


def actions_from_labels(
    msgs: list[tuple[int, str]],
    path: Path,
    warnings: list[str],
    source: str = "actions",
    mapping: Mapping | None = None,
) -> pd.DataFrame:
    """Action labels at their start times → numbered steps (sorted, duplicates collapsed).

    Labels are translated by ``mapping.actions``; any label that is neither mapped nor
    one of left / straight / right is an error naming every such label seen.
    """
    if not msgs:
        return _empty_actions()
    mapping = mapping or Mapping()
    labels = [mapping.action_label(a) for _, a in msgs]
    unknown = Counter(
        a.strip().lower() for (_, a), lab in zip(msgs, labels, strict=True) if lab is None
    )
    if unknown:
        seen = ", ".join(
            f"{k!r} ({n}x)" for k, n in sorted(unknown.items(), key=lambda kv: (-kv[1], kv[0]))
        )
        example = next(iter(sorted(unknown)))
        raise InputError(
            path,
            f"{source}: action labels not mapped to {' / '.join(ACTIONS)}: {seen}; "
            f'translate them in the mapping file, e.g. [actions] {_toml_key(example)} = "straight"',
        )
    unused = sorted(set(mapping.actions) - {a.strip().lower() for _, a in msgs})
    if unused:
        warnings.append(f"[actions] labels never seen on {source}: {', '.join(unused)}")
    t_ns = np.array([t for t, _ in msgs], dtype=np.int64)
    if len(t_ns) > 1 and (np.diff(t_ns) < 0).any():
        warnings.append(
            f"{source}: time goes backwards {int((np.diff(t_ns) < 0).sum())} time(s); actions sorted by time"
        )
    order = np.argsort(t_ns, kind="stable")
    t_ns = t_ns[order]
    lab = np.array(labels, dtype=object)[order]
    if len(t_ns) > 1:
        last = np.append(t_ns[1:] != t_ns[:-1], True)
        if (~last).any():
            warnings.append(
                f"{source}: {int((~last).sum())} action(s) share a start time with a later one; the last kept"
            )
            t_ns, lab = t_ns[last], lab[last]
    return _actions_frame(t_ns, lab)


def _toml_key(label: str) -> str:
    """A label as a TOML key (bare when it can be, quoted otherwise)."""
    return (
        label
        if re.fullmatch(r"[A-Za-z0-9_-]+", label)
        else '"' + label.replace("\\", "\\\\").replace('"', '\\"') + '"'
    )


def _actions_frame(t_ns: np.ndarray, labels: np.ndarray) -> pd.DataFrame:
    return pd.DataFrame(
        {
            "t": t_ns / NS,
            "step": np.arange(len(t_ns), dtype=np.int64),
            "action": pd.Series(list(labels), dtype=str),
            "interrupted": np.zeros(len(t_ns), dtype=bool),
            "t_ns": np.asarray(t_ns, dtype=np.int64),
        }
    )


def actions_from_cmd_vel(
    twists: list[tuple[int, float, float]], mapping: Mapping, warnings: list[str]
) -> pd.DataFrame:
    """Steps from velocity commands (:mod:`ermtrace.ingest.cmdvel`); its warnings are appended."""
    seg = segment(twists, mapping)
    warnings += seg.warnings
    return _actions_frame(seg.starts_ns, seg.labels)


def mark_interrupted(actions: pd.DataFrame, bumper: list[tuple[int, bool]]) -> pd.DataFrame:
    """A step is interrupted when a bumper message stamped during it, ``[start, next
    start)``, is true (the last step runs to the end of the stream).

    The bumper is read as a sampled state, as simgen and periodic publishers write it;
    a true state carried over from before a start does not count, since an action
    starts only once the previous manoeuvre is over.
    """
    if actions.empty or not bumper:
        return actions
    b = sorted(bumper)
    bt = np.array([x[0] for x in b], dtype=np.int64)
    bv = np.array([x[1] for x in b], dtype=bool)
    starts = actions["t_ns"].to_numpy()
    ends = np.append(starts[1:], np.iinfo(np.int64).max)
    cum = np.concatenate([[0], np.cumsum(bv)])
    lo = np.searchsorted(bt, starts, side="left")
    hi = np.searchsorted(bt, ends, side="left")
    out = actions.copy()
    out["interrupted"] = (cum[hi] - cum[lo]) > 0
    return out
