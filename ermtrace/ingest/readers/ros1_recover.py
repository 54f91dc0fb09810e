"""ROS 1 bags cut short (a recorder that crashed, a copy that stopped): read chunk by
chunk up to the last complete one, without the index a complete bag ends with.

A ROS 1 bag (format 2.0) is a sequence of records ``header_len, header, data_len,
data``; a header is a list of ``len, name=value`` fields whose ``op`` says what the
record is. Messages and their connections sit inside *chunk* records (op 0x05,
compressed ``none``, ``bz2`` or ``lz4``); the index (connection and chunk-info records)
is written at the end, so a bag cut short has none and the normal reader refuses it.
This reader walks the chunks instead and stops at the first incomplete record, as
``rosbag reindex`` would, and registers each connection's message types from the
definition the bag carries.
"""

from __future__ import annotations

import bz2
import functools
import mmap
import struct
from collections.abc import Collection, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from ermtrace.errors import InputError, describe
from ermtrace.ingest.readers.base import (
    RawBatch,
    TopicInfo,
    pack,
    sidecar_metadata,
    sidecar_test_set,
)
from ermtrace.ingest.warning import IngestWarning, WarningKind

MAGIC = b"#ROSBAG V2.0\n"
UNPARSED = "unparsed"
"""The encoding a topic whose definition cannot be trusted is listed with (as in
:mod:`ermtrace.ingest.readers.rosbag`): no reader decodes it."""
OP_MSG, OP_BAG, OP_CHUNK, OP_CONN = 0x02, 0x03, 0x05, 0x07


def _fields(buf: bytes) -> dict[str, bytes]:
    out: dict[str, bytes] = {}
    i = 0
    while i + 4 <= len(buf):
        (n,) = struct.unpack_from("<I", buf, i)
        i += 4
        if i + n > len(buf):
            raise ValueError("header field runs past its header")
        name, sep, value = buf[i : i + n].partition(b"=")
        if not sep:
            raise ValueError("header field without '='")
        out[name.decode("ascii", "replace")] = value
        i += n
    return out


def _records(buf: Any, pos: int = 0) -> Iterator[tuple[dict[str, bytes], int, int]]:
    """``(header, data start, data end)`` of each complete record from ``pos``; stops
    quietly at a record cut short."""
    while pos + 4 <= len(buf):
        (hlen,) = struct.unpack_from("<I", buf, pos)
        if pos + 4 + hlen + 4 > len(buf):
            return
        header = _fields(bytes(buf[pos + 4 : pos + 4 + hlen]))
        (dlen,) = struct.unpack_from("<I", buf, pos + 4 + hlen)
        start = pos + 8 + hlen
        if start + dlen > len(buf):
            return
        yield header, start, start + dlen
        pos = start + dlen


MAX_CHUNK_BYTES = 1 << 30
"""Largest uncompressed chunk read (recorders write chunks of a few hundred KiB)."""


def _decompress(kind: str, data: bytes, size: int) -> bytes:
    """A chunk's records: exactly the ``size`` bytes its header claims (at most
    :data:`MAX_CHUNK_BYTES`), or ValueError; never more output than claimed."""
    if size > MAX_CHUNK_BYTES:
        raise ValueError(
            f"a chunk claims {size:,} bytes uncompressed (at most {MAX_CHUNK_BYTES:,})"
        )
    if kind == "none":
        out = bytes(data)
    elif kind == "bz2":
        try:
            out = bz2.BZ2Decompressor().decompress(data, max_length=size)
        except OSError as exc:
            raise ValueError(f"a bz2 chunk does not decompress ({exc})") from None
    elif kind == "lz4":
        import lz4.frame  # rosbags depends on lz4

        try:
            framed = lz4.frame.get_frame_info(data).get("content_size", 0)
            if framed not in (0, size):
                raise ValueError(
                    f"an lz4 chunk's frame claims {framed:,} bytes, its header {size:,}"
                )
            out = lz4.frame.decompress(data)
        except RuntimeError as exc:
            raise ValueError(f"an lz4 chunk does not decompress ({exc})") from None
    else:
        raise ValueError(f"unknown chunk compression {kind!r}")
    if len(out) != size:
        raise ValueError(f"a chunk claims {size:,} bytes uncompressed and holds {len(out):,}")
    return out


class RecoveredRos1Bag:
    """The complete chunks of a cut-short ROS 1 bag, as a message source."""

    format = "ros1bag"

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self.warnings: list[IngestWarning] = []
        self.store = get_typestore(Stores.ROS1_NOETIC)
        self._types: dict[str, Any] = dict(self.store.fielddefs)  # the bag's own win
        self.unparsed: dict[str, tuple[str, str]] = {}  # topic -> (type, why)
        self._parsed: dict[tuple[str, str], tuple[dict[str, Any] | str, str]] = {}
        self.conns: dict[int, tuple[str, str]] = {}  # id -> (topic, type)
        self.index: list[tuple[int, int]] = []  # (time_ns, conn) of every message, in file order
        self.chunks: list[
            tuple[int, int, str, int]
        ] = []  # (data start, data end, compression, size)
        self._file = self.path.open("rb")
        try:
            self._map = mmap.mmap(self._file.fileno(), 0, access=mmap.ACCESS_READ)
        except (OSError, ValueError) as exc:
            self._file.close()
            raise InputError(path, f"cannot read ROS 1 bag ({exc})") from None
        if self._map[: len(MAGIC)] != MAGIC:
            raise InputError(path, "not a ROS 1 bag (V2.0)")
        try:
            for header, start, stop in _records(self._map, len(MAGIC)):
                op = header.get("op", b"\x00")[0]
                if op == OP_CHUNK:
                    size = struct.unpack("<I", header["size"])[0]
                    chunk = (start, stop, header["compression"].decode(), size)
                    for h, body in self._chunk_records(chunk):
                        self._note(h, body)
                    self.chunks.append(chunk)
                elif op == OP_CONN:
                    self._connection(header, self._map[start:stop])
        except (ValueError, KeyError, struct.error, OSError, EOFError) as exc:
            self.close()
            raise InputError(path, f"corrupt ROS 1 bag ({describe(exc)})") from None
        if not self.index:
            self.close()
            raise InputError(
                path, "ROS 1 bag cut short before its first complete chunk: no message can be read"
            )
        self.store = get_typestore(Stores.EMPTY)
        self.store.register(self._types)
        for topic, (typ, why) in sorted(self.unparsed.items()):
            self.warnings.append(
                IngestWarning(
                    WarningKind.UNREADABLE_TOPIC,
                    topic,
                    f"topic {topic} skipped: its type {typ} cannot be parsed ({why})",
                )
            )
        last = max(t for t, _ in self.index) / 1e9
        self.warnings.append(
            IngestWarning(
                WarningKind.TRUNCATED,
                None,
                f"ROS 1 bag is cut short (no index): read up to its last complete chunk, {len(self.chunks)} chunks, "
                f"{len(self.index)} messages to t={last:.3f} s (`rosbag reindex` rebuilds the index)",
            )
        )

    def _chunk_records(
        self, chunk: tuple[int, int, str, int]
    ) -> Iterator[tuple[dict[str, bytes], bytes]]:
        start, stop, kind, size = chunk
        inner = _decompress(kind, self._map[start:stop], size)
        for header, a, b in _records(inner):
            yield header, inner[a:b]

    def _note(self, header: dict[str, bytes], body: bytes) -> None:
        op = header.get("op", b"\x00")[0]
        if op == OP_CONN:
            self._connection(header, body)
        elif op == OP_MSG:
            self.index.append((_time(header), struct.unpack("<I", header["conn"])[0]))

    def _connection(self, header: dict[str, bytes], body: bytes) -> None:
        cid = struct.unpack("<I", header["conn"])[0]
        if cid in self.conns:
            return
        info = _fields(body)
        topic = header.get("topic", info.get("topic", b"")).decode()
        raw_type = info["type"].decode()
        typ = (
            raw_type if "/msg/" in raw_type else raw_type.replace("/", "/msg/", 1)
        )  # rosbags' spelling
        self.conns[cid] = (topic, typ)
        msgdef = info.get("message_definition", b"").decode("utf-8", "replace")
        md5 = info.get("md5sum", b"").decode("ascii", "replace")
        if not msgdef:
            return  # no definition: the standard type of that name, if there is one
        # the bag's definition, checked against its md5sum, decides the layout (the bulk
        # decoder and the library alike), never the standard type of the same name
        key = (typ, msgdef)
        if key not in self._parsed:  # topics of one type share one definition: parse once
            self._parsed[key] = self._parse(typ, msgdef)
        found, have = self._parsed[key]
        if isinstance(found, str):
            self.unparsed[topic] = (typ, found)
            return
        if md5 and have != md5:
            self.unparsed[topic] = (typ, f"its definition hashes to {have}, the bag says {md5}")
            return
        self._types.update(found)

    def _parse(self, typ: str, msgdef: str) -> tuple[dict[str, Any] | str, str]:
        """The types a definition defines and its md5sum, or why it cannot be read."""
        try:
            found = dict(get_types_from_msg(msgdef, typ))
            if typ not in found:
                return f"its definition defines {', '.join(sorted(found)) or 'nothing'}", ""
            store = get_typestore(Stores.EMPTY)
            store.register({**self._types, **found})
            return found, store.generate_msgdef(typ)[1]
        except Exception as exc:  # rosbags' parsers raise several kinds
            return describe(exc), ""

    def close(self) -> None:
        if getattr(self, "_map", None) is not None:
            self._map.close()  # idempotent: a second close() is a no-op
        self._file.close()

    def __enter__(self) -> RecoveredRos1Bag:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def topics(self) -> list[TopicInfo]:
        counts: dict[int, int] = {}
        for _, cid in self.index:
            counts[cid] = counts.get(cid, 0) + 1
        merged: dict[tuple[str, str], list[Any]] = {}
        for cid, (topic, typ) in sorted(self.conns.items()):
            enc = UNPARSED if topic in self.unparsed else "ros1"
            e = merged.setdefault((topic, typ), [topic, typ, 0, enc])
            e[2] += counts.get(cid, 0)
        return [TopicInfo(*v) for v in merged.values()]

    def time_span(self) -> tuple[int, int] | None:
        times = [t for t, _ in self.index]
        return (min(times), max(times)) if times else None

    def message_times(self) -> dict[str, tuple[int, int]]:
        out: dict[str, tuple[int, int]] = {}
        for t, cid in self.index:
            topic = self.conns[cid][0]
            lo, hi = out.get(topic, (t, t))
            out[topic] = (min(lo, t), max(hi, t))
        return out

    def _picked(self, topics: Collection[str]) -> list[tuple[int, int, int, bytes]]:
        """``(time, read rank, conn, raw)`` of the wanted messages of the complete chunks."""
        if unparsed := sorted(set(topics) & self.unparsed.keys()):
            raise InputError(
                self.path,
                "; ".join(
                    f"topic {t}: its type {self.unparsed[t][0]} cannot be parsed "
                    f"({self.unparsed[t][1]})"
                    for t in unparsed
                ),
            )
        wanted = {cid for cid, (topic, _) in self.conns.items() if topic in set(topics)}
        picked: list[tuple[int, int, int, bytes]] = []
        if not wanted:
            return picked
        rank = 0
        try:
            for chunk in self.chunks:
                for header, body in self._chunk_records(chunk):
                    if header.get("op", b"\x00")[0] == OP_MSG:
                        cid = struct.unpack("<I", header["conn"])[0]
                        if cid in wanted:
                            picked.append((_time(header), rank, cid, body))
                        rank += 1
        except (ValueError, KeyError, struct.error, OSError, EOFError) as exc:
            raise InputError(self.path, f"corrupt ROS 1 bag ({describe(exc)})") from None
        return picked

    def _decode(self, raw: bytes, topic: str, typ: str) -> Any:
        try:
            return self.store.deserialize_ros1(raw, typ)
        except Exception as exc:  # a type rosbags could not register, or a damaged message
            raise InputError(
                self.path, f"topic {topic}: cannot decode {typ} ({describe(exc)})"
            ) from None

    def messages(self, topics: Collection[str]) -> Iterator[tuple[str, str, int, Any]]:
        """The wanted messages of the complete chunks, in recording-time order."""
        for t, _, cid, raw in sorted(self._picked(topics), key=lambda r: (r[0], r[1])):
            topic, typ = self.conns[cid]
            yield topic, typ, t, self._decode(raw, topic, typ)

    def batches(self, topics: Collection[str]) -> Iterator[RawBatch]:
        """One undecoded batch per wanted connection, in file order."""
        by_conn: dict[int, list[tuple[int, int, bytes]]] = {}
        for t, rank, cid, raw in self._picked(topics):
            by_conn.setdefault(cid, []).append((t, rank, raw))
        for cid, rows in by_conn.items():
            topic, typ = self.conns[cid]
            data, starts, ends = pack([r[2] for r in rows])
            yield RawBatch(
                topic,
                typ,
                "ros1",
                np.array([r[0] for r in rows], dtype=np.int64),
                np.array([r[1] for r in rows], dtype=np.int64),
                data,
                starts,
                ends,
                functools.partial(self._decode, topic=topic, typ=typ),
                ros1_signed_sec=True,
            )

    def metadata(self) -> dict[str, Any]:
        """A ``<bag>.meta.json`` sidecar (the ``/simgen/metadata`` topic is read like any other)."""
        return sidecar_metadata(self.path)

    def test_set(self) -> pd.DataFrame | None:
        return sidecar_test_set(self.path)


def _time(header: dict[str, bytes]) -> int:
    sec, nsec = struct.unpack("<II", header["time"])
    return sec * 1_000_000_000 + nsec
