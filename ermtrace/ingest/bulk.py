"""Fixed-layout ROS messages decoded in bulk from their raw bytes with numpy.

A :class:`~ermtrace.ingest.readers.base.RawBatch` holds the messages of one topic in one
byte buffer. Every field is read for all of them at once: a read position per message
(an array), bytes gathered at those positions and viewed as the field's type. Strings
(``frame_id``, ``child_frame_id``) have a length per message, so the fields behind them
sit at different offsets in different messages; the positions simply advance by each
message's own length. A string's value is decoded once per distinct value.

Both serialisations are handled:

- ROS 2 CDR: a 4-byte encapsulation header (representation ``00 00`` big endian or
  ``00 01`` little endian, per message), primitives aligned to their size relative to
  the end of that header, strings counted with their terminating NUL.
- ROS 1: little endian, packed, a ``Header`` with ``seq``, strings without NUL.

The numbers are the library decoders' bit for bit (the same bytes read as the same
IEEE types; yaw from the same ``math.atan2``). Anything outside the layouts (another
type, an encapsulation other than plain CDR, a string without its terminator or not
UTF-8, a length that does not match, a first message the library reads differently)
returns ``None``, and the caller decodes the batch with the library instead, which
also gives the library's own error for a broken message.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np

from ermtrace.ingest import messages as m
from ermtrace.ingest.readers.base import RawBatch

NS = 1_000_000_000


class NotBulk(Exception):
    """The batch does not fit the layout; decode it with the library."""


class _Cursor:
    """One read position per message, advanced field by field as arrays."""

    def __init__(
        self,
        data: np.ndarray,
        starts: np.ndarray,
        ends: np.ndarray,
        cdr: bool,
        big: bool,
        signed_sec: bool,
    ) -> None:
        self.data = data
        self.cdr = cdr
        self.origin = starts + 4 if cdr else starts  # CDR aligns relative to the end of the header
        self.pos = self.origin.copy()
        self.end = ends
        self.order = ">" if big else "<"
        self.signed_sec = signed_sec or cdr

    def __len__(self) -> int:
        return len(self.pos)

    def take(self, rows: np.ndarray) -> _Cursor:
        sub = object.__new__(_Cursor)
        sub.data, sub.cdr, sub.order, sub.signed_sec = (
            self.data,
            self.cdr,
            self.order,
            self.signed_sec,
        )
        sub.origin, sub.pos, sub.end = self.origin[rows], self.pos[rows], self.end[rows]
        return sub

    def _align(self, size: int) -> None:
        if self.cdr:
            self.pos = self.pos + (-(self.pos - self.origin)) % size

    def _gather(self, size: int) -> np.ndarray:
        if len(self.pos) and (self.pos + size > self.end).any():
            raise NotBulk("message shorter than its layout")
        out = self.data[self.pos[:, None] + np.arange(size)]
        self.pos = self.pos + size
        return out

    def u32(self) -> np.ndarray:
        self._align(4)
        return self._gather(4).view(self.order + "u4")[:, 0].astype(np.int64)

    def i32(self) -> np.ndarray:
        self._align(4)
        return self._gather(4).view(self.order + "i4")[:, 0].astype(np.int64)

    def u8(self) -> np.ndarray:
        return self._gather(1)[:, 0]

    def f64(self, k: int) -> np.ndarray:
        """``k`` consecutive float64 per message, as an ``(n, k)`` array."""
        self._align(8)
        return self._gather(8 * k).view(self.order + "f8").astype(np.float64)

    def skip_f64(self, k: int) -> None:
        self._align(8)
        self.pos = self.pos + 8 * k
        if len(self.pos) and (self.pos > self.end).any():
            raise NotBulk("message shorter than its layout")

    def stamp(self) -> np.ndarray:
        """A ``time`` as integer nanoseconds (``sec * 1e9 + nanosec``, as the decoders give it)."""
        sec = self.i32() if self.signed_sec else self.u32()
        return sec * NS + self.u32()

    def string(self, check: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """``(first byte, length)`` of each message's string, without its NUL; ``check``: its
        text must decode (as the decoders require) even where its value is not needed."""
        n = self.u32()
        start = self.pos
        if len(start) and (start + n > self.end).any():
            raise NotBulk("string runs past the message")
        if self.cdr:
            if len(n) and ((n < 1).any() or self.data[start + n - 1].any()):
                raise NotBulk("CDR string without its terminator")
            chars = n - 1
        else:
            chars = n
        self.pos = start + n
        if check:
            strings(self.data, start, chars)
        return start, chars

    def finish(self) -> None:
        """The decoders accept at most 3 bytes of CDR padding after the last field, none in ROS 1."""
        rest = self.end - self.pos
        if len(rest) and ((rest > 3).any() if self.cdr else (rest != 0).any()):
            raise NotBulk("message longer than its layout")


def strings(data: np.ndarray, start: np.ndarray, chars: np.ndarray) -> tuple[np.ndarray, list[str]]:
    """Codes into a list of distinct values, each decoded once (UTF-8, as the decoders)."""
    n = len(start)
    if n == 0:
        return np.zeros(0, dtype=np.int64), []
    width = int(chars.max())
    if width == 0:
        return np.zeros(n, dtype=np.int64), [""]
    cols = np.arange(width)
    block = data[np.minimum(start[:, None] + cols, len(data) - 1)]
    block[cols >= chars[:, None]] = 0
    key = np.concatenate([chars.astype("<u4").view(np.uint8).reshape(n, 4), block], axis=1)
    if (key == key[0]).all():
        codes, rows = np.zeros(n, dtype=np.int64), key[:1]
    else:
        voids = np.ascontiguousarray(key).view(np.dtype((np.void, key.shape[1]))).ravel()
        _, first, codes = np.unique(voids, return_index=True, return_inverse=True)
        rows = key[first]
    values = []
    for row in rows:
        length = int(row[:4].view("<u4")[0])
        try:
            values.append(row[4 : 4 + length].tobytes().decode("utf-8"))
        except UnicodeDecodeError:
            raise NotBulk("string is not UTF-8") from None
    return codes.astype(np.int64).ravel(), values


def yaw_and_norm(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Heading and quaternion length from ``(n, 4)`` ``x, y, z, w``, with exactly the operations
    of :func:`ermtrace.ingest.messages.yaw_from_quaternion` (numpy's own ``arctan2`` may differ
    from libm's by an ulp, so the libm one is mapped over the arrays)."""
    x, y, z, w = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    with np.errstate(all="ignore"):  # inf/NaN as in Python floats; the trace drops such poses
        num = 2.0 * (w * z + x * y)
        den = w * w + x * x - y * y - z * z
        norm = np.sqrt(x * x + y * y + z * z + w * w)
    yaw = np.fromiter(map(math.atan2, num.tolist(), den.tolist()), dtype=np.float64, count=len(q))
    return yaw, norm


# ---------------------------------------------------------------- results


@dataclass
class Poses:
    """Planar poses decoded from a batch: sample ``i`` comes from message ``msg[i]``.

    ``stamp_ns`` is the header stamp (``None`` for carriers without a header). For
    transforms, ``child`` and ``parent`` are codes into ``frames`` (``child_frame_id`` and
    ``header.frame_id`` as decoded, slashes kept). For an array of poses, ``element`` is
    each sample's index in its message.
    """

    msg: np.ndarray
    stamp_ns: np.ndarray | None
    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray
    norm: np.ndarray
    child: np.ndarray | None = None
    parent: np.ndarray | None = None
    frames: list[str] | None = None
    element: np.ndarray | None = None

    def times(self, log_ns: np.ndarray, use_header: bool) -> np.ndarray:
        """Each sample's time, as :mod:`ermtrace.ingest.messages` picks it."""
        if self.stamp_ns is not None and use_header:
            return self.stamp_ns
        return log_ns[self.msg]


def _header(c: _Cursor, check: bool = True) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray]]:
    if not c.cdr:
        c.u32()  # seq
    stamp = c.stamp()
    return stamp, c.string(check)


def _planar(msg: np.ndarray, stamp: np.ndarray | None, pos: np.ndarray, quat: np.ndarray) -> Poses:
    yaw, norm = yaw_and_norm(quat)
    return Poses(msg, stamp, pos[:, 0].copy(), pos[:, 1].copy(), yaw, norm)


def _pose_after(c: _Cursor, stamp: np.ndarray | None, tail_f64: int) -> Poses:
    pose = c.f64(7)
    if tail_f64:
        c.skip_f64(tail_f64)
    c.finish()
    return _planar(np.arange(len(c)), stamp, pose[:, :3], pose[:, 3:])


def _pose_stamped(c: _Cursor) -> Poses:
    stamp, _ = _header(c)
    return _pose_after(c, stamp, 0)


def _pose_cov_stamped(c: _Cursor) -> Poses:
    stamp, _ = _header(c)
    return _pose_after(c, stamp, 36)


def _odometry(c: _Cursor) -> Poses:
    stamp, _ = _header(c)
    c.string()  # child_frame_id
    return _pose_after(c, stamp, 36 + 6 + 36)  # covariance, twist, its covariance


def _pose(c: _Cursor) -> Poses:
    return _pose_after(c, None, 0)


def _pose_cov(c: _Cursor) -> Poses:
    return _pose_after(c, None, 36)


def _pose2d(c: _Cursor) -> Poses:
    v = c.f64(3)
    c.finish()
    n = len(c)
    return Poses(np.arange(n), None, v[:, 0].copy(), v[:, 1].copy(), v[:, 2].copy(), np.ones(n))


def _pose_array(c: _Cursor) -> Poses:
    """``geometry_msgs/PoseArray``: a header, then ``count`` poses of 7 float64 each,
    contiguous (56 bytes keep every one 8-aligned), so each pose's position is
    computed, not walked."""
    stamp, _ = _header(c)
    count = c.u32()
    if c.cdr:  # the first float64 is aligned; an empty sequence has no padding
        aligned = c.pos + (-(c.pos - c.origin)) % 8
        c.pos = np.where(count > 0, aligned, c.pos)
    if len(count) and (c.pos + 56 * count > c.end).any():
        raise NotBulk("message shorter than its layout")
    msg = np.repeat(np.arange(len(c)), count)
    first = np.cumsum(count) - count
    element = np.arange(len(msg)) - first[msg]
    at = c.pos[msg] + 56 * element
    v = c.data[at[:, None] + np.arange(56)].view(c.order + "f8").astype(np.float64)
    c.pos = c.pos + 56 * count
    c.finish()
    out = _planar(msg, stamp[msg], v[:, :3], v[:, 3:])
    out.element = element
    return out


def _transform(c: _Cursor) -> tuple[np.ndarray, tuple, tuple, np.ndarray]:
    stamp, parent = _header(c, check=False)  # both frames are decoded by _transforms
    child = c.string(check=False)
    v = c.f64(7)
    return stamp, parent, child, v


def _transforms(c: _Cursor, msg: np.ndarray, parts: list[tuple]) -> Poses:
    stamp = np.concatenate([p[0] for p in parts])
    spans = [np.concatenate([p[k][i] for p in parts]) for k in (1, 2) for i in (0, 1)]
    v = np.concatenate([p[3] for p in parts])
    codes, frames = strings(c.data, np.concatenate(spans[0::2]), np.concatenate(spans[1::2]))
    n = len(stamp)
    out = _planar(msg, stamp, v[:, :3], v[:, 3:])
    out.parent, out.child, out.frames = codes[:n], codes[n:], frames
    return out


def _transform_stamped(c: _Cursor) -> Poses:
    part = _transform(c)
    c.finish()
    return _transforms(c, np.arange(len(c)), [part])


def _tf_message(c: _Cursor) -> Poses:
    count = c.u32()
    rows = np.arange(len(c))
    msgs, parts = [], []
    for k in range(int(count.max()) if len(count) else 0):
        active = rows[count > k]
        sub = c.take(active)
        parts.append(_transform(sub))
        c.pos[active] = sub.pos
        msgs.append(active)
    c.finish()
    if not parts:
        empty = np.zeros(0)
        return Poses(
            np.zeros(0, np.int64),
            np.zeros(0, np.int64),
            empty,
            empty.copy(),
            empty.copy(),
            empty.copy(),
            child=np.zeros(0, np.int64),
            parent=np.zeros(0, np.int64),
            frames=[],
        )
    msg = np.concatenate(msgs)
    out = _transforms(c, msg, parts)
    return _reorder(
        out, np.argsort(msg, kind="stable")
    )  # message by message, as decoded one at a time


def _reorder(p: Poses, order: np.ndarray) -> Poses:
    def pick(a: np.ndarray | None) -> np.ndarray | None:
        return None if a is None else a[order]

    return Poses(
        p.msg[order],
        pick(p.stamp_ns),
        p.x[order],
        p.y[order],
        p.yaw[order],
        p.norm[order],
        pick(p.child),
        pick(p.parent),
        p.frames,
        pick(p.element),
    )


_POSE_LAYOUTS: dict[str, Callable[[_Cursor], Poses]] = {
    "geometry_msgs/PoseStamped": _pose_stamped,
    "geometry_msgs/PoseWithCovarianceStamped": _pose_cov_stamped,
    "nav_msgs/Odometry": _odometry,
    "geometry_msgs/Pose": _pose,
    "geometry_msgs/PoseWithCovariance": _pose_cov,
    "geometry_msgs/Pose2D": _pose2d,
    "geometry_msgs/TransformStamped": _transform_stamped,
    "tf2_msgs/TFMessage": _tf_message,
    "tf/tfMessage": _tf_message,
    "geometry_msgs/PoseArray": _pose_array,
}

BULK_POSE_TYPES = frozenset(_POSE_LAYOUTS)


def _groups(batch: RawBatch) -> list[tuple[np.ndarray, bool]]:
    """Rows of each byte order: CDR says it per message, ROS 1 is little endian."""
    n = len(batch)
    if batch.encoding == "ros1":
        return [(np.arange(n), False)]
    if n and ((batch.ends - batch.starts < 4).any() or batch.data[batch.starts].any()):
        raise NotBulk("not a plain CDR encapsulation")
    kind = batch.data[batch.starts + 1] if n else np.zeros(0, np.uint8)
    if ((kind != 0) & (kind != 1)).any():
        raise NotBulk("CDR encapsulation other than plain CDR (XCDR2, parameter lists)")
    little = kind == 1
    if little.all():
        return [(np.arange(n), False)]
    return [
        (rows, big)
        for rows, big in ((np.flatnonzero(little), False), (np.flatnonzero(~little), True))
        if len(rows)
    ]


def _cursors(batch: RawBatch) -> Iterator[tuple[np.ndarray, _Cursor]]:
    """Each byte-order group's rows, with a cursor at the start of their messages."""
    for rows, big in _groups(batch):
        yield (
            rows,
            _Cursor(
                batch.data,
                batch.starts[rows],
                batch.ends[rows],
                batch.encoding == "cdr",
                big,
                batch.ros1_signed_sec,
            ),
        )


def _decode(batch: RawBatch, layout: Callable[[_Cursor], Poses]) -> Poses:
    parts = []
    for rows, c in _cursors(batch):
        p = layout(c)
        p.msg = rows[p.msg]
        parts.append(p)
    if len(parts) == 1:
        return parts[0]
    return _merge(parts)


def _merge(parts: list[Poses]) -> Poses:
    """Byte-order groups back into message order; frame codes onto one table."""
    frames: list[str] = []
    index: dict[str, int] = {}
    for p in parts:
        if p.frames is not None:
            remap = np.array([index.setdefault(f, len(index)) for f in p.frames], dtype=np.int64)
            if len(remap):
                p.child, p.parent = remap[p.child], remap[p.parent]
    frames = list(index)

    def cat(name: str) -> np.ndarray:
        return np.concatenate([getattr(p, name) for p in parts])

    def cat_optional(name: str) -> np.ndarray | None:
        return None if getattr(parts[0], name) is None else cat(name)

    merged = Poses(
        cat("msg"),
        cat_optional("stamp_ns"),
        cat("x"),
        cat("y"),
        cat("yaw"),
        cat("norm"),
        cat_optional("child"),
        cat_optional("parent"),
        frames if parts[0].frames is not None else None,
        cat_optional("element"),
    )
    return _reorder(merged, np.argsort(merged.msg, kind="stable"))


def poses(batch: RawBatch) -> Poses | None:
    """The pose samples of a batch of pose carriers, or ``None`` when the batch must go
    through the library decoder (see the module docstring)."""
    layout = _POSE_LAYOUTS.get(m.normalise_type(batch.msgtype))
    if layout is None or batch.encoding not in ("cdr", "ros1"):
        return None
    try:
        out = _decode(batch, layout)
    except NotBulk:
        return None
    if len(batch) and not _agrees(batch, out):
        return None
    return out


def _agrees(batch: RawBatch, p: Poses) -> bool:
    """The first message as the library decodes it: a log whose type has a standard name but
    another layout is caught here, not turned into wrong numbers."""
    try:
        ref = m.pose_samples(batch.decode(batch.raw(0)), batch.msgtype, int(batch.log_ns[0]))
    except Exception:  # the library cannot read it either: let it raise in the fallback
        return False
    mine = np.flatnonzero(p.msg == 0)
    if len(mine) != len(ref):
        return False
    t = p.times(batch.log_ns, True)
    for i, s in zip(mine, ref, strict=True):
        if int(t[i]) != s.t or not same_bits((p.x[i], p.y[i]), (s.x, s.y)):
            return False
        if not same_value((p.yaw[i], p.norm[i]), (s.yaw, s.quat_norm)):
            return False
        if p.element is not None and str(int(p.element[i])) != s.frame:
            return False
        if (
            p.frames is not None
            and p.child is not None
            and p.parent is not None
            and (p.frames[p.child[i]] != s.frame or p.frames[p.parent[i]].lstrip("/") != s.parent)
        ):
            return False
    return True


def same_bits(a: tuple[float, ...], b: tuple[float, ...]) -> bool:
    """Decoded fields: the same IEEE bits (NaN payloads included)."""
    return np.array(a, dtype=np.float64).tobytes() == np.array(b, dtype=np.float64).tobytes()


def same_value(a: tuple[float, ...], b: tuple[float, ...]) -> bool:
    """Computed values (yaw, norm): equal bits, or both NaN (the sign of a NaN made by
    arithmetic on NaN/inf depends on operand order; the trace drops such poses)."""
    return all(
        same_bits((x,), (y,)) or (math.isnan(x) and math.isnan(y))
        for x, y in zip(a, b, strict=True)
    )


# ---------------------------------------------------------------- actions, bumper, cmd_vel


def texts(batch: RawBatch) -> list[str] | None:
    """``std_msgs/String`` data, or ``None`` (library fallback)."""
    if m.normalise_type(batch.msgtype) not in m.STRING_TYPES or batch.encoding not in (
        "cdr",
        "ros1",
    ):
        return None
    try:
        out: list[str] = [""] * len(batch)
        for rows, c in _cursors(batch):
            codes, values = strings(batch.data, *c.string())
            c.finish()
            for r, code in zip(rows.tolist(), codes.tolist(), strict=True):
                out[r] = values[code]
    except NotBulk:
        return None
    if len(batch) and _safe_decode(batch, lambda msg: m.string_data(msg) != out[0]):
        return None
    return out


def flags(batch: RawBatch) -> np.ndarray | None:
    """``std_msgs/Bool`` data as a bool array, or ``None`` (library fallback)."""
    if m.normalise_type(batch.msgtype) not in m.BOOL_TYPES or batch.encoding not in ("cdr", "ros1"):
        return None
    out = np.zeros(len(batch), dtype=bool)
    try:
        for rows, c in _cursors(batch):
            out[rows] = c.u8() != 0
            c.finish()
    except NotBulk:
        return None
    if len(batch) and _safe_decode(batch, lambda msg: m.bool_data(msg) != bool(out[0])):
        return None
    return out


def twists(batch: RawBatch, use_header: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """``(t_ns, linear.x, angular.z)`` of Twist / TwistStamped, or ``None`` (library fallback)."""
    kind = m.normalise_type(batch.msgtype)
    if kind not in m.TWIST_TYPES or batch.encoding not in ("cdr", "ros1"):
        return None
    n = len(batch)
    t, lin, ang = batch.log_ns.copy(), np.zeros(n), np.zeros(n)
    try:
        for rows, c in _cursors(batch):
            if kind == "geometry_msgs/TwistStamped":
                stamp, _ = _header(c)
                if use_header:
                    t[rows] = stamp
            v = c.f64(6)
            c.finish()
            lin[rows], ang[rows] = v[:, 0], v[:, 5]
    except NotBulk:
        return None
    if n:
        first = (int(t[0]), float(lin[0]), float(ang[0]))
        if _safe_decode(
            batch,
            lambda msg: (
                _bits(m.twist_sample(msg, batch.msgtype, int(batch.log_ns[0]), use_header))
                != _bits(first)
            ),
        ):
            return None
    return t, lin, ang


def _bits(sample: tuple[int, float, float]) -> tuple[int, bytes]:
    return sample[0], np.array(sample[1:], dtype=np.float64).tobytes()


def _safe_decode(batch: RawBatch, differs: Callable[[object], bool]) -> bool:
    """True when the library reads the first message differently, or not at all."""
    try:
        return bool(differs(batch.decode(batch.raw(0))))
    except Exception:
        return True
