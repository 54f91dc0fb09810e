"""The read/decode stage: the planned topics' messages, decoded into samples by role.

:func:`read_messages` asks the reader for the mapped topics only (batches of undecoded
messages, in file order) and puts each batch where its role says: pose samples per
object, tf edges, action labels, velocity commands, bumper states. :func:`_decode` is
the one place that chooses how a batch is decoded: in bulk where
:mod:`ermtrace.ingest.bulk` reads its layout, else message by message through the
library decoder (:mod:`ermtrace.ingest.messages`), with the same numbers either way
(``docs/ingest.md``, "Decoding speed").
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ermtrace.errors import InputError
from ermtrace.ingest import bulk, tf
from ermtrace.ingest import messages as m
from ermtrace.ingest.mapping import ROBOT
from ermtrace.ingest.readers.base import MessageSource, RawBatch
from ermtrace.ingest.samples import Samples
from ermtrace.ingest.topics import TopicPlan, element_name

Timed = dict[str, list[tuple[int, int, Any]]]
"""``{"action" | "cmd_vel" | "bumper": [(log time, read order, value), ...]}``."""


@dataclass
class Messages:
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
    elements: dict[str, dict[str, int]]
    """``{array topic: {raw object name: samples}}``: the bodies many-bodies topics held."""


@dataclass
class _Elements:
    """Names the bodies of many-bodies topics and counts what each topic held; a body
    named like the robot is counted but not kept (the trace reports it)."""

    plan: TopicPlan
    seen: dict[str, dict[str, int]]

    def body(self, topic: str, msgtype: str, element: str, samples: int = 1) -> str | None:
        name = element_name(self.plan, topic, msgtype, element)
        counts = self.seen.setdefault(topic, {})
        counts[name] = counts.get(name, 0) + samples
        return None if name == ROBOT else name


@dataclass
class _Stores:
    """Where one read puts what it decodes, and how: the pose samples per body, the
    timed values per role, the many-bodies names, the time source, the field of the
    action and bumper values, and the log (for errors). One per :func:`read_messages`."""

    poses: dict[str, Samples]
    timed: Timed
    elements: _Elements
    use_header: bool
    fields: dict[str, str]
    path: Path


def read_messages(
    source: MessageSource,
    plan: TopicPlan,
    use_header: bool,
    fields: dict[str, str] | None = None,
) -> Messages:
    """Decode the planned topics of ``source`` (``use_header``: pose times from header
    stamps, else recording times; ``fields``: the field holding the value of the
    ``"action"`` and ``"bumper"`` roles, ``data`` unless given)."""
    fields = {"action": "data", "bumper": "data", **(fields or {})}
    role = _roles(plan)
    static_topics = {t for t in plan.tf_topics if tf.is_static_topic(t)}
    names = {**plan.object_topics, **({plan.robot_topic: ROBOT} if plan.robot_topic else {})}
    poses: dict[str, Samples] = defaultdict(Samples)
    tf_edges: dict[tuple[str, str], Samples] = defaultdict(Samples)
    tf_static_edges: dict[tuple[str, str], Samples] = defaultdict(Samples)
    # batches come in file order; (log time, read order) keys restore the time order
    timed: Timed = {"action": [], "cmd_vel": [], "bumper": []}
    elements = _Elements(plan, {})
    stores = _Stores(poses, timed, elements, use_header, fields, source.path)
    for batch in source.batches(set(role)):
        edges = tf_static_edges if batch.topic in static_topics else tf_edges
        _decode(batch, role[batch.topic], names.get(batch.topic), edges, stores)
    for rows in (*poses.values(), *tf_edges.values(), *tf_static_edges.values()):
        rows.sort()
    for items in timed.values():
        items.sort(key=lambda r: (r[0], r[1]))
    return Messages(
        poses,
        tf_edges,
        tf_static_edges,
        [(t, v) for t, _, v in timed["action"]],
        [v for _, _, v in timed["cmd_vel"]],
        [v for _, _, v in timed["bumper"]],
        elements.seen,
    )


def _roles(plan: TopicPlan) -> dict[str, str]:
    """``{topic: "pose" | "tf" | "action" | "cmd_vel" | "bumper"}``: one dict lookup per
    batch decides what it is."""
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


def _decode(
    batch: RawBatch,
    kind: str,
    name: str | None,
    edges: dict[tuple[str, str], Samples],
    stores: _Stores,
) -> None:
    """One batch into the store of its role ``kind``: in bulk when
    :mod:`ermtrace.ingest.bulk` reads its layout, else message by message through the
    library decoder (what bulk declines: another type or encoding, a batch that does
    not fit the layout, a value in another field than ``data``; see the bulk module)."""
    use_header = stores.use_header
    if kind == "pose":
        done = _bulk_poses(batch, stores.poses, name or "", use_header, stores.elements)
    elif kind == "tf":
        done = _bulk_tf(batch, edges, use_header)
    elif stores.fields.get(kind, "data") == "data":
        done = _bulk_timed(batch, kind, stores.timed[kind], use_header)
    else:
        done = False
    if not done:
        _library(batch, kind, name, edges, stores)


# ---------------------------------------------------------------- bulk


def _bulk_poses(
    batch: RawBatch, poses: dict[str, Samples], name: str, use_header: bool, elements: _Elements
) -> bool:
    """One body's samples, or an array's, each element index into the body it names."""
    p = bulk.poses(batch)
    multi = m.is_multi_pose_type(batch.msgtype)
    if p is None or (multi and p.element is None):
        return False
    log, order = batch.log_ns, batch.order
    t = p.times(log, use_header)
    if p.element is None:
        poses[name].add_arrays(t, log[p.msg], order[p.msg], p.x, p.y, p.yaw, p.norm)
        return True
    for k in np.unique(p.element).tolist():
        sel = p.element == k
        body = elements.body(batch.topic, batch.msgtype, str(k), int(sel.sum()))
        if body is None:
            continue
        msg = p.msg[sel]
        poses[body].add_arrays(
            t[sel], log[msg], order[msg], p.x[sel], p.y[sel], p.yaw[sel], p.norm[sel]
        )
    return True


def _bulk_tf(batch: RawBatch, edges: dict[tuple[str, str], Samples], use_header: bool) -> bool:
    """Transforms, grouped by edge ``(child frame, parent frame)`` (leading slashes dropped;
    every edge is kept: the tf stage resolves chains afterwards)."""
    p = bulk.poses(batch)
    if p is None or p.frames is None or p.child is None or p.parent is None:
        return False
    frames = [f.lstrip("/") for f in p.frames]
    keys: dict[tuple[str, str], int] = {}
    pair_key: dict[tuple[int, int], int] = {}
    code = np.empty(len(p.msg), dtype=np.int64)
    for i, (c, q) in enumerate(zip(p.child.tolist(), p.parent.tolist(), strict=True)):
        k = pair_key.get((c, q))
        if k is None:
            k = pair_key[(c, q)] = keys.setdefault((frames[c], frames[q]), len(keys))
        code[i] = k
    log, order = batch.log_ns, batch.order
    t = p.times(log, use_header)
    for key, k in keys.items():
        sel = code == k
        msg = p.msg[sel]
        edges[key].add_arrays(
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


# ---------------------------------------------------------------- library


def _library(
    batch: RawBatch,
    kind: str,
    name: str | None,
    edges: dict[tuple[str, str], Samples],
    stores: _Stores,
) -> None:
    """A batch message by message through the library decoder."""
    poses, timed, elements = stores.poses, stores.timed, stores.elements
    use_header, fields, path = stores.use_header, stores.fields, stores.path
    topic, msgtype = batch.topic, batch.msgtype
    multi = m.is_multi_pose_type(msgtype)
    for log_ns, order, msg in zip(
        batch.log_ns.tolist(), batch.order.tolist(), batch.decoded(), strict=True
    ):
        try:
            if kind == "pose" and multi:
                for s in m.pose_samples(msg, msgtype, log_ns, use_header):
                    body = elements.body(topic, msgtype, s.frame or "")
                    if body is not None:
                        poses[body].add(s, log_ns, order)
            elif kind == "pose":
                rows = poses[name or ""]
                for s in m.pose_samples(msg, msgtype, log_ns, use_header):
                    rows.add(s, log_ns, order)
            elif kind == "tf":
                for s in m.pose_samples(msg, msgtype, log_ns, use_header):
                    edges[((s.frame or "").lstrip("/"), (s.parent or "").lstrip("/"))].add(
                        s, log_ns, order
                    )
            elif kind == "action":
                timed[kind].append((log_ns, order, m.string_data(msg, fields["action"])))
            elif kind == "cmd_vel":
                timed[kind].append(
                    (log_ns, order, m.twist_sample(msg, msgtype, log_ns, use_header))
                )
            else:
                timed[kind].append((log_ns, order, (log_ns, m.bool_data(msg, fields["bumper"]))))
        except (AttributeError, TypeError, ValueError) as exc:
            hint = f"; {kind}_field names the field to read" if kind in fields else ""
            raise InputError(
                path, f"topic {topic}: message does not fit type {msgtype} ({exc}{hint})"
            ) from None
