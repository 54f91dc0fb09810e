"""ROS 1 ``.bag`` files and ROS 2 bag directories (sqlite3 or MCAP storage) via
``rosbags.highlevel.AnyReader``; only the connections that are mapped are read.

:meth:`RosbagSource.batches` collects the raw bytes rosbags reads (in its time order)
per connection for :mod:`ermtrace.ingest.bulk`; :meth:`RosbagSource.messages` has
rosbags deserialize each message.
"""

from __future__ import annotations

import functools
from collections.abc import Collection, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from ermtrace.errors import InputError, describe
from ermtrace.ingest.mapping import METADATA_TOPIC
from ermtrace.ingest.readers.base import (
    RawBatch,
    TopicInfo,
    pack,
    sidecar_metadata,
    sidecar_test_set,
)
from ermtrace.ingest.warning import IngestWarning
from ermtrace.parsing import loads_json

_BATCH = 65536  # messages per batch (bounds what is held undecoded)


class RosbagSource:
    """A :class:`~ermtrace.ingest.readers.base.MessageSource` over a ROS 1 or ROS 2 bag."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.format = "ros2bag" if self.path.is_dir() else "ros1bag"
        self.warnings: list[IngestWarning] = []
        default = get_typestore(
            Stores.ROS2_HUMBLE if self.format == "ros2bag" else Stores.ROS1_NOETIC
        )
        try:
            self._reader = AnyReader([self.path], default_typestore=default)
            self._reader.open()
        except Exception as exc:
            raise self._fail(exc) from None

    def _fail(self, exc: Exception) -> InputError:
        kind = "ROS 2 bag" if self.format == "ros2bag" else "ROS 1 bag"
        return InputError(self.path, f"corrupt or unreadable {kind} ({describe(exc)})")

    def close(self) -> None:
        self._reader.close()

    def __enter__(self) -> RosbagSource:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def topics(self) -> list[TopicInfo]:
        merged: dict[tuple[str, str], list[Any]] = {}
        for c in self._reader.connections:
            enc = getattr(c.ext, "serialization_format", "ros1")
            entry = merged.setdefault((c.topic, c.msgtype), [c.topic, c.msgtype, 0, enc])
            entry[2] += c.msgcount
        return [TopicInfo(*v) for v in merged.values()]

    def time_span(self) -> tuple[int, int] | None:
        if not any(c.msgcount for c in self._reader.connections):
            return None
        return self._reader.start_time, self._reader.end_time - 1

    def message_times(self) -> dict[str, tuple[int, int]]:
        """First and last recording time (ns) of each topic: from a ROS 1 bag's index,
        else one pass over the raw messages (nothing is deserialised)."""
        out: dict[str, tuple[int, int]] = {}

        def note(topic: str, lo: int, hi: int) -> None:
            old = out.get(topic)
            out[topic] = (lo, hi) if old is None else (min(old[0], lo), max(old[1], hi))

        try:
            for r in self._reader.readers:
                indexes = getattr(r, "indexes", None)
                if isinstance(indexes, dict):
                    for c in r.connections:
                        times = [i.time for i in indexes.get(c.id, [])]
                        if times:
                            note(c.topic, min(times), max(times))
                    continue
                for conn, timestamp, _ in r.messages(connections=r.connections):
                    note(conn.topic, timestamp, timestamp)
        except Exception as exc:
            raise self._fail(exc) from None
        return out

    def _connections(self, topics: Collection[str]) -> list[Any]:
        wanted = set(topics)
        conns = [c for c in self._reader.connections if c.topic in wanted]
        for c in conns:
            enc = getattr(c.ext, "serialization_format", "ros1")
            if enc not in ("cdr", "ros1"):
                raise InputError(
                    self.path, f"topic {c.topic} has serialization format {enc!r}; readable: cdr"
                )
        return conns

    def batches(self, topics: Collection[str]) -> Iterator[RawBatch]:
        conns = self._connections(topics)
        if not conns:
            return
        pending: dict[int, tuple[Any, list[int], list[int], list[bytes]]] = {}

        def flush(key: int) -> RawBatch:
            conn, logs, ranks, payloads = pending.pop(key)
            data, starts, ends = pack(payloads)
            enc = getattr(conn.ext, "serialization_format", "ros1")
            return RawBatch(
                conn.topic,
                conn.msgtype,
                enc,
                np.array(logs, dtype=np.int64),
                np.array(ranks, dtype=np.int64),
                data,
                starts,
                ends,
                functools.partial(self._deserialize, msgtype=conn.msgtype),
                ros1_signed_sec=True,
            )

        seen = 0  # read order, which is rosbags' time order
        try:
            for conn, timestamp, raw in self._reader.messages(connections=conns):
                entry = pending.get(id(conn))
                if entry is None:
                    entry = pending[id(conn)] = (conn, [], [], [])
                entry[1].append(timestamp)
                entry[2].append(seen)
                entry[3].append(raw)
                seen += 1
                if len(entry[1]) >= _BATCH:
                    yield flush(id(conn))
            for key in list(pending):
                yield flush(key)
        except InputError:
            raise
        except Exception as exc:
            raise self._fail(exc) from None

    def _deserialize(self, raw: bytes, msgtype: str) -> Any:
        try:
            return self._reader.deserialize(raw, msgtype)
        except Exception as exc:
            raise self._fail(exc) from None

    def messages(self, topics: Collection[str]) -> Iterator[tuple[str, str, int, Any]]:
        try:
            conns = self._connections(topics)  # a damaged index can lack a listed topic
        except (KeyError, ValueError) as exc:
            raise self._fail(exc) from None
        if not conns:
            return
        try:
            for conn, timestamp, raw in self._reader.messages(connections=conns):
                yield (
                    conn.topic,
                    conn.msgtype,
                    timestamp,
                    self._reader.deserialize(raw, conn.msgtype),
                )
        except InputError:
            raise
        except Exception as exc:
            raise self._fail(exc) from None

    def metadata(self) -> dict[str, Any]:
        """ROS 2 ``custom_data`` (JSON under ``simgen``), else a ``/simgen/metadata`` String
        topic, else a ``<bag>.meta.json`` sidecar."""
        if self.format == "ros2bag":
            custom = _custom_data(self._reader.readers[0])
            if "simgen" in custom:
                data = loads_json(custom["simgen"], self.path, "custom_data 'simgen'")
                if isinstance(data, dict):
                    return data
        if any(t.topic == METADATA_TOPIC for t in self.topics()):
            last: Any = None
            for _, _, _, msg in self.messages([METADATA_TOPIC]):
                last = msg
            if last is not None:
                text = getattr(last, "data", None)
                if not isinstance(text, str):
                    raise InputError(self.path, f"{METADATA_TOPIC} does not hold a JSON string")
                data = loads_json(text, self.path, METADATA_TOPIC)
                if isinstance(data, dict):
                    return data
        return sidecar_metadata(self.path)

    def test_set(self) -> pd.DataFrame | None:
        return sidecar_test_set(self.path)


def _custom_data(reader: Any) -> dict[str, Any]:
    """The ``custom_data`` of a ROS 2 bag's metadata.yaml: rosbags 0.11 keeps it on the
    storage's metadata (``.custom``), rosbags 0.10 on the reader (``.custom_data``)."""
    storage = getattr(reader, "storage", None)
    custom = getattr(getattr(storage, "metadata", None), "custom", None)
    if custom is None:
        custom = getattr(reader, "custom_data", None)
    return custom if isinstance(custom, dict) else {}
