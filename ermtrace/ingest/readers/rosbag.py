"""ROS 1 ``.bag`` files and ROS 2 bag directories (sqlite3 or MCAP storage) via
``rosbags.highlevel.AnyReader``; only the connections that are mapped are read.

:meth:`RosbagSource.batches` collects the raw bytes rosbags reads (in its time order)
per connection for :mod:`ermtrace.ingest.bulk`; :meth:`RosbagSource.messages` has
rosbags deserialize each message.

A ROS 2 recording whose ``metadata.yaml`` was never written (the recorder was killed) is
read from its ``.db3`` files alone, as ``ros2 bag reindex`` would rebuild it: a bare
``.db3``, or a folder of a split bag's ``<name>_0.db3 ... <name>_N.db3``. Message types
are rosbags' standard ones overlaid with each bag's own definitions (the sqlite3 storage
keeps them in ``message_definitions`` from schema version 4, ROS 2 Iron); a definition
rosbags cannot parse leaves only its topics unreadable, with a warning.
"""

from __future__ import annotations

import functools
import re
import sqlite3
from collections.abc import Collection, Iterator
from pathlib import Path
from typing import Any
from urllib.parse import quote

import numpy as np
import pandas as pd
from rosbags.highlevel import AnyReader
from rosbags.interfaces import MessageDefinitionFormat
from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore

from ermtrace.errors import InputError, describe, printable
from ermtrace.ingest.mapping import METADATA_TOPIC
from ermtrace.ingest.readers.base import (
    RawBatch,
    TopicInfo,
    pack,
    sidecar_metadata,
    sidecar_test_set,
)
from ermtrace.ingest.readers.known_types import ros2_store
from ermtrace.ingest.warning import IngestWarning, WarningKind
from ermtrace.parsing import MAX_TEXT_BYTES, loads_json

_BATCH = 65536  # messages per batch (bounds what is held undecoded)
UNPARSED = "unparsed"
"""The encoding :meth:`RosbagSource.topics` gives a topic whose type could not be parsed:
it is listed (inspect shows it) but never decoded, and reading it is an error."""
_SQLITE_MAGIC = b"SQLite format 3\x00"
_SPLIT_INDEX = re.compile(r"_(\d+)$")


class RosbagSource:
    """A :class:`~ermtrace.ingest.readers.base.MessageSource` over a ROS 1 or ROS 2 bag."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.warnings: list[IngestWarning] = []
        files, self._bag, self.format = _bag_files(self.path)
        default = ros2_store() if self.format == "ros2bag" else get_typestore(Stores.ROS1_NOETIC)
        try:
            self._reader = _TolerantReader(files, default_typestore=default)
            self._reader.open()
        except Exception as exc:
            raise self._fail(exc) from None
        self._custom: dict[str, Any] | None = None
        if self._bag is None:
            self._custom = _database_custom_data(files)
            self.warnings.append(
                IngestWarning(
                    WarningKind.MISSING_METADATA,
                    None,
                    _missing_metadata_warning(files, self._custom),
                )
            )
        self._unparsed = {
            c.topic: (c.msgtype, self._reader.unparsed[c.msgtype])
            for c in self._reader.connections
            if c.msgtype in self._reader.unparsed
        }
        for topic, (msgtype, why) in sorted(self._unparsed.items()):
            self.warnings.append(
                IngestWarning(
                    WarningKind.UNREADABLE_TOPIC,
                    topic,
                    f"topic {topic} skipped: its type {msgtype} cannot be parsed ({why})",
                )
            )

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
            if c.topic in self._unparsed:
                enc = UNPARSED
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
        if unparsed := sorted(wanted & self._unparsed.keys()):
            raise InputError(
                self.path,
                "; ".join(
                    f"topic {t}: its type {self._unparsed[t][0]} cannot be parsed "
                    f"({self._unparsed[t][1]})"
                    for t in unparsed
                ),
            )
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
            asked = {id(c) for c in conns}
            for conn, timestamp, raw in self._reader.messages(connections=conns):
                if id(conn) not in asked:
                    raise self._not_asked(conn, conns)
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

    def _not_asked(self, conn: Any, asked: list[Any]) -> InputError:
        """rosbags names a message's connection by the message's own header: a ROS 1
        index entry that points at another connection's message yields a topic that was
        not asked for (the index is damaged)."""
        return InputError(
            self.path,
            f"the bag's index points at a message of topic {printable(conn.topic)} where "
            f"it lists one of the {len(asked)} topic(s) read (a damaged index)",
        )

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
            asked = {id(c) for c in conns}
            for conn, timestamp, raw in self._reader.messages(connections=conns):
                if id(conn) not in asked:
                    raise self._not_asked(conn, conns)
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
            custom = (
                self._custom if self._custom is not None else _custom_data(self._reader.readers[0])
            )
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
        return sidecar_metadata(self._bag or self.path)

    def test_set(self) -> pd.DataFrame | None:
        found = sidecar_test_set(self._bag or self.path)
        if found is None and self._bag is None and self.path.is_file():
            # a bare .db3 left in its bag directory: that directory's test set
            grid = self.path.parent / "testgrid.parquet"
            found = sidecar_test_set(self.path.parent) if grid.is_file() else None
        return found


def _custom_data(reader: Any) -> dict[str, Any]:
    """The ``custom_data`` of a ROS 2 bag's metadata.yaml: rosbags 0.11 keeps it on the
    storage's metadata (``.custom``), rosbags 0.10 on the reader (``.custom_data``)."""
    storage = getattr(reader, "storage", None)
    custom = getattr(getattr(storage, "metadata", None), "custom", None)
    if custom is None:
        custom = getattr(reader, "custom_data", None)
    return custom if isinstance(custom, dict) else {}


class _TolerantReader(AnyReader):
    """``AnyReader`` whose typestore is rosbags' standard types (the default typestore)
    overlaid with the bag's own definitions, one type at a time.

    rosbags' own reader uses the bag's definitions alone when it has any (a type the bag
    does not define is then unknown, though standard) and refuses the whole bag when one
    definition does not parse (ROS 2 service-event types, whose ``.srv`` text it cannot
    read). Here a definition that does not parse, does not define its type or disagrees
    with its hash is noted in :attr:`unparsed` (type -> why), and only its topics are
    unreadable.
    """

    unparsed: dict[str, str]

    def _open(self) -> None:
        assert self.stack is not None
        for reader in self.readers:
            self.stack.enter_context(reader)
        connections = [c for r in self.readers for c in r.connections]
        typs: dict[str, Any] = (
            dict(self.default_typestore.fielddefs) if self.default_typestore else {}
        )
        unparsed: dict[str, str] = {}
        digests: dict[str, str] = {}
        parsed: set[str] = set()
        for c in connections:
            if c.msgdef.format == MessageDefinitionFormat.NONE or c.msgtype in parsed | set(
                unparsed
            ):
                continue
            try:
                found = _definition_types(c.msgdef.format, c.msgdef.data, c.msgtype)
            except Exception as exc:  # rosbags' parsers raise several kinds
                unparsed[c.msgtype] = describe(exc)
                continue
            if c.msgtype not in found:
                unparsed[c.msgtype] = (
                    f"its definition defines {', '.join(sorted(found)) or 'nothing'}"
                )
                continue
            parsed.add(c.msgtype)
            typs.update(found)
            if c.digest:
                digests[c.msgtype] = c.digest
        store = get_typestore(Stores.EMPTY)
        store.register(typs)
        is2 = self.is2
        for msgtype, digest in digests.items():
            try:
                have = store.hash_rihs01(msgtype) if is2 else store.generate_msgdef(msgtype)[1]
            except Exception as exc:
                unparsed[msgtype] = describe(exc)
                continue
            if have != digest:
                unparsed[msgtype] = f"its definition hashes to {have}, the bag says {digest}"
        self.connections = connections
        self.typestore = store
        self.unparsed = unparsed


def _definition_types(fmt: Any, text: str, msgtype: str) -> dict[str, Any]:
    """The types one connection's definition (``.msg`` with its dependencies, or IDL)
    defines, as rosbags' ``AnyReader`` parses them."""
    if fmt == MessageDefinitionFormat.MSG:
        return dict(get_types_from_msg(text, msgtype))
    sep = "=" * 80 + "\n"
    if not text.startswith(f"{sep}IDL: "):
        return dict(get_types_from_idl(text))
    out: dict[str, Any] = {}
    for part in text.split(sep)[1:]:
        header, idl = part.split("\n", 1)
        if not header.startswith("IDL: "):
            raise ValueError(f"IDL section without its 'IDL:' header ({header[:40]!r})")
        out.update(get_types_from_idl(idl))
    return out


def _bag_files(path: Path) -> tuple[list[Path], Path | None, str]:
    """What rosbags opens for ``path``, the bag it belongs to (``None``: a ROS 2 recording
    without its metadata.yaml) and its format.

    A ROS 2 bag directory or a ``.db3`` inside one is the directory; a ``.db3`` alone, or a
    folder of ``.db3`` files without metadata.yaml (a split bag, ordered by the ``_N``
    that ends each name), is read file by file; anything else is a ROS 1 bag.
    """
    if path.is_dir():
        if (path / "metadata.yaml").is_file():
            return [path], path, "ros2bag"
        files = sorted((p for p in path.iterdir() if p.suffix == ".db3"), key=_split_order)
        if not files:
            raise InputError(path, "directory is not a ROS 2 bag (no metadata.yaml, no .db3 file)")
        return files, None, "ros2bag"
    try:
        with path.open("rb") as f:
            sqlite = f.read(len(_SQLITE_MAGIC)) == _SQLITE_MAGIC
    except OSError as exc:
        raise InputError(path, f"cannot read: {exc.strerror or exc}") from None
    if not sqlite:
        return [path], path, "ros1bag"
    if (path.parent / "metadata.yaml").is_file():
        return [path.parent], path.parent, "ros2bag"
    if path.suffix != ".db3":  # rosbags picks the storage by the name's suffix
        raise InputError(
            path, "SQLite file not named .db3 and without its ROS 2 bag directory (metadata.yaml)"
        )
    return [path], None, "ros2bag"


def _split_order(p: Path) -> tuple[str, int, str]:
    m = _SPLIT_INDEX.search(p.stem)
    return (p.stem[: m.start()], int(m.group(1)), p.name) if m else (p.stem, -1, p.name)


def _database_custom_data(files: list[Path]) -> dict[str, Any] | None:
    """The ``custom_data`` of the bag's metadata as the recorder stored it in the database
    on closing (rosbag2 from Iron, and rosbags, keep a copy in a ``metadata`` table);
    ``None`` when no file has it (a recorder killed before closing)."""
    from ruamel.yaml import YAML  # rosbags' own YAML library

    for db in reversed(files):  # the last file is closed last
        try:
            con = sqlite3.connect(f"file:{quote(str(db))}?immutable=1", uri=True)
            try:
                row = con.execute(
                    "SELECT metadata FROM metadata ORDER BY id DESC LIMIT 1"
                ).fetchone()
            finally:
                con.close()
            if row is None or not isinstance(row[0], str) or len(row[0]) > MAX_TEXT_BYTES:
                continue
            info = YAML(typ="safe").load(row[0])
        except Exception:  # no such table (schema < 3), or not YAML: no copy to use
            continue
        if isinstance(info, dict) and "rosbag2_bagfile_information" in info:
            info = info["rosbag2_bagfile_information"]
        custom = info.get("custom_data") if isinstance(info, dict) else None
        if isinstance(custom, dict):
            return {str(k): v for k, v in custom.items()}
    return None


def _missing_metadata_warning(files: list[Path], custom: dict[str, Any] | None) -> str:
    names = ", ".join(f.name for f in files)
    kept = (
        "its custom data read from the database's own copy"
        if custom is not None
        else "its custom data (e.g. simgen's metadata) lost"
    )
    wal = [f.name + "-wal" for f in files if f.with_name(f.name + "-wal").is_file()]
    unread = f"; not read: {', '.join(wal)} (sqlite write-ahead log)" if wal else ""
    return (
        f"ROS 2 bag metadata.yaml is missing (the recorder was stopped before writing it): "
        f"read from {names} alone, {kept}{unread}; `ros2 bag reindex` rebuilds it"
    )
