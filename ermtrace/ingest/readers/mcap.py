"""MCAP files with ``cdr`` (ROS 2), ``ros1``, ``protobuf`` or ``json`` message encodings.

Messages are filtered by topic before decoding, so image or point-cloud channels cost
only the bytes the chunk reader skips over. :meth:`McapSource.batches` hands the mapped
topics' messages over undecoded, chunk by chunk in file order (one decompressed chunk
in memory at a time, no time-ordered merge), for :mod:`ermtrace.ingest.bulk`;
:meth:`McapSource.messages` decodes one message at a time with the libraries.

A file cut short (a recorder that crashed, a copy that stopped) has no footer or
summary. It is read front to back up to the last complete record and a warning says
where it ends; a damaged record (CRC mismatch, impossible length) is still an error.

Record headers are untrusted: before any chunk is read, each chunk the summary indexes
is checked against its index and the file's size (its record length, compressed and
uncompressed sizes), and no chunk may claim more than :data:`MAX_CHUNK_BYTES`
uncompressed, so a damaged size field is an error naming the chunk, never an allocation
of what it claims.
"""

from __future__ import annotations

import contextlib
import heapq
import io
import json
import os
import struct
import zlib
from collections import defaultdict
from collections.abc import Callable, Collection, Iterator
from pathlib import Path
from types import SimpleNamespace
from typing import IO, Any

import numpy as np
import pandas as pd
from mcap.data_stream import ReadDataStream
from mcap.decoder import DecoderFactory
from mcap.exceptions import McapError, UnsupportedCompressionError
from mcap.reader import McapReader, make_reader
from mcap.records import Attachment, Channel, Chunk, ChunkIndex, Message, Metadata, Schema
from mcap.stream_reader import CRCValidationError
from mcap_protobuf.decoder import DecoderFactory as ProtobufDecoderFactory
from mcap_ros1.decoder import DecoderFactory as Ros1DecoderFactory
from mcap_ros2.decoder import DecoderFactory as Ros2DecoderFactory

from ermtrace.errors import InputError, describe
from ermtrace.ingest.readers.base import (
    RawBatch,
    TopicInfo,
    pack,
    parse_json_values,
    read_table_bytes,
)
from ermtrace.ingest.warning import IngestWarning, WarningKind

ENCODINGS = ("cdr", "ros1", "protobuf", "json")
_RECORD = struct.Struct("<BQ")  # opcode, length
_MESSAGE = struct.Struct("<HIQ")  # channel id, sequence, log time
_MESSAGE_DATA = 9 + 2 + 4 + 8 + 8  # record header, channel, sequence, log and publish time
_OPCODE_MESSAGE = 0x05
_OPCODE_MESSAGE_INDEX = 0x07
_STREAM_BATCH = 65536  # messages per batch when reading without chunk indexes
_OPCODE_CHUNK = 0x06
_OPCODE_FOOTER = 0x02
_OPCODE_DATA_END = 0x0F
_OPCODE_METADATA = 0x0C
_OPCODE_ATTACHMENT = 0x09
_MAGIC = b"\x89MCAP0\r\n"
_FAILURES = {
    "EndOfFile": "a record ends before its fields do",
    "MemoryError": "a record claims more memory than there is",
}
_STREAM_PARSERS: dict[int, Callable[[ReadDataStream, int], Any]] = {
    0x03: lambda stream, _: Schema.read(stream),
    0x04: lambda stream, _: Channel.read(stream),
    0x05: Message.read,
    _OPCODE_CHUNK: lambda stream, _: Chunk.read(stream),
    _OPCODE_METADATA: lambda stream, _: Metadata.read(stream),
    _OPCODE_ATTACHMENT: lambda stream, _: Attachment.read(stream),
}
_CHUNK_OPCODES = (0x03, 0x04, _OPCODE_MESSAGE)  # schema, channel, message
_CHUNK_HEAD = struct.Struct("<BQQQQII")  # opcode, length, start, end, uncompressed, crc, len
_NEVER = 1 << 64  # after every uint64 log time
MAX_CHUNK_BYTES = 1 << 30
"""Largest uncompressed chunk read (1 GiB; recorders write chunks of a few MiB)."""


class JsonDecoderFactory(DecoderFactory):
    """``json`` messages → nested namespaces (attribute access, like the ROS decoders),
    whatever the schema (a ``jsonschema`` of Foxglove's or the writer's own, or none):
    the schema is not needed to read JSON."""

    def decoder_for(self, message_encoding: str, schema: Schema | None) -> Any:
        if message_encoding != "json":
            return None

        def decode(data: bytes) -> Any:
            try:
                return json.loads(data, object_hook=lambda d: SimpleNamespace(**d))
            except RecursionError:
                raise ValueError("json message nests too deep") from None

        return decode


class McapSource:
    """A :class:`~ermtrace.ingest.readers.base.MessageSource` over one MCAP file."""

    format = "mcap"

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._file: IO[bytes] = _BoundedReads(self.path.open("rb"))  # type: ignore[assignment]
        self._factories: list[DecoderFactory] = [
            Ros2DecoderFactory(),
            Ros1DecoderFactory(),
            ProtobufDecoderFactory(),  # Foxglove's schemas, or any other protobuf schema
            JsonDecoderFactory(),
        ]
        self._decoders: dict[tuple[Any, ...], Callable[[bytes], Any]] = {}
        # CRCs catch corrupted chunks that would otherwise decode to wrong numbers.
        self._reader: McapReader = make_reader(
            self._file,
            validate_crcs=True,
            decoder_factories=self._factories,
        )
        self._topics: list[TopicInfo] | None = None
        self._span: tuple[int, int] | None = None
        self._size = os.fstat(self._file.fileno()).st_size
        self._truncated = False
        self._end_error: Exception | None = None
        self._cut_at: int | None = None
        self._walked_metadata: list[Metadata] = []
        self._walked_attachments: list[Attachment] = []
        # the summary, when it lists every channel and schema (else None: file order)
        self._summary: Any = None
        # chunk indexes cover every chunk: the seeking, indexed read is possible
        self._seekable = False
        self._side: tuple[list[Metadata], list[Attachment]] | None = None
        self.warnings: list[IngestWarning] = []

    def close(self) -> None:
        self._file.close()

    def __enter__(self) -> McapSource:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _end_problem(self) -> str:
        """Why the summary could not be used: the file ends early, or its end is damaged."""
        self._file.seek(max(0, self._size - len(_MAGIC)))
        if self._size > 2 * len(_MAGIC) and self._file.read(len(_MAGIC)) == _MAGIC:
            return f"summary is damaged ({type(self._end_error).__name__}: {self._end_error})"
        return "is cut short (no footer)"

    def _fail(self, exc: Exception) -> InputError:
        what = _FAILURES.get(type(exc).__name__) if not str(exc).strip() else None
        detail = f"{type(exc).__name__}: {what}" if what else describe(exc)
        return InputError(self.path, f"corrupt or truncated MCAP ({detail})")

    def topics(self) -> list[TopicInfo]:
        if self._topics is not None:
            return self._topics
        try:
            summary = self._reader.get_summary()
        except Exception as exc:
            # no readable footer: a truncated file (or a damaged end); read it as a stream
            summary = None
            self._truncated = True
            self._end_error = exc
        if summary is not None and not _lists_everything(summary):
            summary = None  # a valid layout: read in file order, with no warning
        self._summary = summary
        if summary is None:
            self._topics = self._scan_topics()
            return self._topics
        st = summary.statistics
        assert st is not None  # _lists_everything checked it
        self._seekable = (
            bool(summary.chunk_indexes) and len(summary.chunk_indexes) == st.chunk_count
        )
        self._check_header()
        self._check_chunk_headers(summary.chunk_indexes)
        counts = st.channel_message_counts
        out = []
        for cid, ch in sorted(summary.channels.items()):
            schema = summary.schemas.get(ch.schema_id)
            out.append(
                TopicInfo(
                    ch.topic, schema.name if schema else "", counts.get(cid, 0), ch.message_encoding
                )
            )
        if st.message_count:
            self._span = (st.message_start_time, st.message_end_time)
        self._topics = out
        return out

    def _check_header(self) -> None:
        """The header record (read only by a front-to-back walk) has a length that fits."""
        self._file.seek(len(_MAGIC))
        head = self._file.read(_RECORD.size)
        opcode, length = _RECORD.unpack(head) if len(head) == _RECORD.size else (None, 0)
        if opcode != 0x01 or length > self._size - len(_MAGIC) - _RECORD.size:
            raise InputError(
                self.path,
                f"damaged MCAP header record: opcode {opcode}, length {length:,} "
                f"in a file of {self._size:,} bytes (record at byte {len(_MAGIC)})",
            )

    def _check_chunk_headers(self, indexes: list[ChunkIndex]) -> None:
        """Each indexed chunk's record header agrees with its index and fits in the file."""
        size = self._size
        for ci in indexes:
            where = f"chunk at byte {ci.chunk_start_offset:,}"
            if ci.chunk_start_offset < 0 or ci.chunk_start_offset + ci.chunk_length > size:
                raise InputError(
                    self.path,
                    f"damaged MCAP summary: the chunk index points past the end of the "
                    f"file ({ci.chunk_length:,} bytes at byte {ci.chunk_start_offset:,}, "
                    f"file of {size:,})",
                )
            self._file.seek(ci.chunk_start_offset)
            head = self._file.read(_CHUNK_HEAD.size)
            if len(head) < _CHUNK_HEAD.size:
                raise InputError(self.path, f"damaged MCAP: {where} is cut short")
            opcode, length, _, _, uncompressed, _, name_len = _CHUNK_HEAD.unpack(head)
            rest = self._file.read(min(name_len, 64) + 8)
            compressed = (
                struct.unpack_from("<Q", rest, name_len)[0] if len(rest) == name_len + 8 else None
            )
            problem = None
            if opcode != _OPCODE_CHUNK:
                problem = f"the chunk index points at a record of opcode {opcode:#04x}"
            elif length != ci.chunk_length - 9:
                problem = (
                    f"the record claims a length of {length:,} bytes, "
                    f"its index {ci.chunk_length - 9:,}"
                )
            elif uncompressed != ci.uncompressed_size:
                problem = (
                    f"it claims {uncompressed:,} bytes uncompressed, "
                    f"its index {ci.uncompressed_size:,}"
                )
            elif uncompressed > MAX_CHUNK_BYTES:
                problem = (
                    f"it claims {uncompressed:,} bytes uncompressed "
                    f"(at most {MAX_CHUNK_BYTES:,} are read)"
                )
            elif compressed is None:
                problem = f"its compression name claims {name_len:,} bytes"
            elif compressed != ci.compressed_size:
                problem = (
                    f"it claims {compressed:,} bytes of compressed records, "
                    f"its index {ci.compressed_size:,}"
                )
            if problem is not None:
                raise InputError(self.path, f"damaged MCAP chunk: {problem} ({where})")

    def _records(self) -> Iterator[tuple[Schema | None, Channel, Message]]:
        """Messages front to back without the summary. Stops quietly where a cut-short
        file ends (recording where in :attr:`_cut_at`); a damaged record raises."""
        schemas: dict[int, Schema] = {}
        channels: dict[int, Channel] = {}
        for rec in self._stream_records():
            if isinstance(rec, Schema):
                schemas[rec.id] = rec
            elif isinstance(rec, Channel):
                channels[rec.id] = rec
            elif isinstance(rec, Message):
                ch = channels.get(rec.channel_id)
                if ch is None:
                    raise McapError(f"message on unknown channel {rec.channel_id}")
                yield schemas.get(ch.schema_id), ch, rec

    def _stream_records(self, open_chunks: bool = True) -> Iterator[Schema | Channel | Message]:
        """The data section's schema, channel and message records (metadata and
        attachments are kept aside for :meth:`metadata` and :meth:`test_set`; chunks opened with
        :func:`chunk_records`' limits), each record parsed inside the length it claims,
        so a damaged field inside a record reads short instead of running on; the data
        section's CRC is checked at its end (``open_chunks=False``: chunks are skipped
        unopened, for the metadata and attachments alone). A record running past the end of the file
        ends the walk when the file has no readable footer (``_truncated``), and is an
        error otherwise."""
        f, size = self._file, self._size
        f.seek(0)
        crc = zlib.crc32(f.read(len(_MAGIC)))
        pos = len(_MAGIC)
        self._cut_at = None
        self._walked_metadata, self._walked_attachments = [], []
        while True:
            head = f.read(_RECORD.size)
            opcode, length = _RECORD.unpack(head) if len(head) == _RECORD.size else (None, 0)
            if opcode is None or length > size - pos - _RECORD.size:
                if self._truncated:
                    self._cut_at = pos
                    return
                raise McapError(
                    f"the record at byte {pos:,} claims {length:,} bytes, past the end of "
                    f"the file ({size:,} bytes)"
                )
            body = f.read(length)
            if opcode == _OPCODE_DATA_END:
                (expected,) = struct.unpack_from("<I", body) if length >= 4 else (0,)
                if expected and expected != crc:
                    raise McapError(
                        f"data section CRC mismatch (expected {expected:#010x}, "
                        f"calculated {crc:#010x})"
                    )
                return
            if opcode == _OPCODE_FOOTER:
                return
            crc = zlib.crc32(body, zlib.crc32(head, crc))
            parse = _STREAM_PARSERS.get(opcode)
            if parse is not None:
                stream = ReadDataStream(io.BytesIO(body))
                if opcode == _OPCODE_CHUNK:
                    if open_chunks:
                        yield from _chunk_contents(Chunk.read(stream))
                elif opcode == _OPCODE_METADATA:
                    self._walked_metadata.append(Metadata.read(stream))
                elif opcode == _OPCODE_ATTACHMENT:
                    self._walked_attachments.append(Attachment.read(stream))
                else:
                    yield parse(stream, length)
            pos += _RECORD.size + length

    def _scan_topics(self) -> list[TopicInfo]:
        """Files without a summary section: one pass over the records, nothing decoded."""
        found: dict[int, list[Any]] = {}
        lo, hi = None, None
        try:
            for schema, channel, message in self._records():
                entry = found.get(channel.id)
                if entry is None:
                    found[channel.id] = [
                        channel.topic,
                        schema.name if schema else "",
                        0,
                        channel.message_encoding,
                    ]
                    entry = found[channel.id]
                entry[2] += 1
                lo = message.log_time if lo is None else min(lo, message.log_time)
                hi = message.log_time if hi is None else max(hi, message.log_time)
        except Exception as exc:
            raise self._fail(exc) from None
        if self._truncated:
            if not found:
                raise InputError(
                    self.path,
                    f"MCAP {self._end_problem()}, and no complete message before byte "
                    f"{self._cut_at or 0:,}",
                )
            read = (
                "the whole data section"
                if self._cut_at is None
                else f"up to byte {self._cut_at:,} of {self._size:,}"
            )
            self.warnings.append(
                IngestWarning(
                    WarningKind.TRUNCATED,
                    None,
                    f"MCAP {self._end_problem()}: read front to back {read}, "
                    f"{sum(v[2] for v in found.values())} messages to t={(hi or 0) / 1e9:.3f} s",
                )
            )
        if lo is not None and hi is not None:
            self._span = (lo, hi)
        return [TopicInfo(*v) for _, v in sorted(found.items())]

    def time_span(self) -> tuple[int, int] | None:
        self.topics()
        return self._span

    def message_times(self) -> dict[str, tuple[int, int]]:
        """First and last log time (ns) of each topic, from one pass over the records
        (message payloads are not decoded)."""
        out: dict[str, tuple[int, int]] = {}
        self.topics()
        try:
            for _, channel, message in self._records():
                old = out.get(channel.topic)
                t = message.log_time
                out[channel.topic] = (t, t) if old is None else (min(old[0], t), max(old[1], t))
        except Exception as exc:
            raise self._fail(exc) from None
        return out

    def _check_encodings(self, wanted: set[str]) -> None:
        for info in self.topics():
            if info.topic in wanted and info.encoding not in ENCODINGS:
                raise InputError(
                    self.path,
                    f"topic {info.topic} has message encoding {info.encoding!r}; "
                    f"readable encodings are {', '.join(ENCODINGS)}",
                )

    def _decoder(self, schema: Schema | None, channel: Channel) -> Callable[[bytes], Any]:
        """One library decoder per distinct schema text: writers that repeat the same schema
        under one id per channel would otherwise pay its code generation (genpy: ~70 ms) each time."""
        key = (
            channel.message_encoding,
            None if schema is None else (schema.name, schema.encoding, bytes(schema.data)),
        )
        dec = self._decoders.get(key)
        if dec is not None:
            return dec
        for factory in self._factories:
            try:
                # mcap_ros2's vendored rosidl parser prints "Error with: <pkg> <msg> <line>"
                # to stderr before it raises: the error line below says it, once
                with (
                    contextlib.redirect_stderr(io.StringIO()),
                    contextlib.redirect_stdout(io.StringIO()),
                ):
                    dec = factory.decoder_for(channel.message_encoding, schema)
            except Exception as exc:  # a damaged schema text: the libraries raise their own
                name = schema.name if schema is not None else "?"
                raise InputError(
                    self.path,
                    f"topic {channel.topic}: its schema {name} cannot be read ({describe(exc)})",
                ) from None
            if dec is not None:
                self._decoders[key] = dec
                return dec
        how = schema.encoding if schema is not None and schema.encoding else "no schema"
        raise InputError(
            self.path,
            f"no decoder for topic {channel.topic}: message encoding "
            f"{channel.message_encoding!r} with schema encoding {how!r}",
        )

    def _lazy_decoder(self, schema: Schema | None, channel: Channel) -> Callable[[bytes], Any]:
        """The library decoder, built on first use (bulk-decoded topics rarely need it); a
        message it cannot read is a corrupt file."""
        made: list[Callable[[bytes], Any]] = []

        def decode(data: bytes) -> Any:
            if not made:
                made.append(self._decoder(schema, channel))
            try:
                return made[0](data)
            except Exception as exc:
                raise self._fail(exc) from None

        return decode

    def batches(self, topics: Collection[str]) -> Iterator[RawBatch]:
        wanted = set(topics)
        self._check_encodings(wanted)
        if not wanted:
            return
        try:
            if not self._seekable:
                yield from self._stream_batches(wanted)
                return
            yield from self._chunk_batches(self._summary, wanted)
        except InputError:
            raise
        except Exception as exc:
            raise self._fail(exc) from None

    def _chunk_batches(
        self, summary: Any, wanted: set[str], horizon: list[int] | None = None
    ) -> Iterator[RawBatch]:
        """Chunks in file order, each decompressed once and scanned for the wanted channels.

        ``horizon``, if given, is set before each chunk's batches to ``[chunk number, the
        earliest start time of the chunks after it]``: no later batch holds an earlier
        message, which lets :meth:`messages` merge as it goes."""
        channels = {cid: ch for cid, ch in summary.channels.items() if ch.topic in wanted}
        decoders = {
            cid: self._lazy_decoder(summary.schemas.get(ch.schema_id), ch)
            for cid, ch in channels.items()
        }
        chunks = [
            ci
            for ci in summary.chunk_indexes
            if not ci.message_index_offsets
            or not channels.keys().isdisjoint(ci.message_index_offsets)
        ]
        chunks.sort(key=lambda c: c.chunk_start_offset)
        later = [_NEVER] * (len(chunks) + 1)  # earliest start of the chunks after each
        for k in range(len(chunks) - 1, -1, -1):
            later[k] = min(later[k + 1], chunks[k].message_start_time)
        base = 0  # file order: position in the concatenation of the chunks read
        for k, ci in enumerate(chunks):
            if horizon is not None:
                horizon[:] = [k, later[k + 1]]
            data = self._chunk_data(ci)
            view = np.frombuffer(data, dtype=np.uint8)
            found: dict[int, tuple[Any, Any, Any]] | None = self._indexed_messages(
                ci, view, channels.keys()
            )
            if found is None:
                found = _scan_messages(data, channels.keys())
            for cid, (logs, starts, ends) in found.items():
                ch = channels[cid]
                schema = summary.schemas.get(ch.schema_id)
                first = np.asarray(starts, dtype=np.int64)
                yield RawBatch(
                    ch.topic,
                    schema.name if schema else "",
                    ch.message_encoding,
                    np.asarray(logs, dtype=np.int64),
                    base + first,
                    view,
                    first,
                    np.asarray(ends, dtype=np.int64),
                    decoders[cid],
                )
            base += len(data)

    def _indexed_messages(
        self, ci: ChunkIndex, data: np.ndarray, wanted: Collection[int]
    ) -> dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] | None:
        """The chunk's message records located through its message indexes, all at once.

        Every index entry (of every channel) must point at a message record of that channel
        and time, and the records between them must hold no other message, so a wrong or
        incomplete index is noticed: ``None`` then, and the chunk is scanned record by record.
        """
        if not ci.message_index_offsets or not ci.message_index_length:
            return None
        self._file.seek(ci.chunk_start_offset + ci.chunk_length, io.SEEK_SET)
        raw = self._file.read(ci.message_index_length)
        per_channel: list[tuple[int, np.ndarray]] = []
        pos = 0
        try:
            while pos < len(raw):
                opcode, length = _RECORD.unpack_from(raw, pos)
                if opcode == _OPCODE_MESSAGE_INDEX:
                    (cid,) = struct.unpack_from("<H", raw, pos + 9)
                    (nbytes,) = struct.unpack_from("<I", raw, pos + 11)
                    if nbytes % 16 or 15 + nbytes > 9 + length:
                        return None
                    entries = np.frombuffer(
                        raw, dtype="<u8", count=nbytes // 8, offset=pos + 15
                    ).reshape(-1, 2)
                    per_channel.append((cid, entries))
                pos += 9 + length
        except (struct.error, ValueError):
            return None
        if not per_channel:
            return None
        cids = np.concatenate([np.full(len(e), c, dtype=np.int64) for c, e in per_channel])
        times = np.concatenate([e[:, 0] for _, e in per_channel]).astype(np.int64)
        offs = np.concatenate([e[:, 1] for _, e in per_channel]).astype(np.int64)
        size = len(data)
        if len(offs) == 0 or offs.min() < 0 or offs.max() + _MESSAGE_DATA > size:
            return None
        by_pos = np.argsort(offs, kind="stable")
        cids, times, offs = cids[by_pos], times[by_pos], offs[by_pos]
        head = data[offs[:, None] + np.arange(_MESSAGE_DATA - 8)]  # opcode .. log time
        lengths = head[:, 1:9].copy().view("<u8")[:, 0].astype(np.int64)
        ends = offs + 9 + lengths
        if (
            (head[:, 0] != _OPCODE_MESSAGE).any()
            or (lengths < _MESSAGE_DATA - 9).any()
            or (ends > size).any()
            or (head[:, 9:11].copy().view("<u2")[:, 0] != cids).any()
            or (head[:, 15:23].copy().view("<u8")[:, 0].astype(np.int64) != times).any()
            or (ends[:-1] > offs[1:]).any()
        ):
            return None
        # what lies between indexed messages (schemas, channels) must not be a message
        gap_from = np.concatenate([[0], ends])
        gap_to = np.concatenate([offs, [size]])
        for a, b in zip(
            gap_from[gap_from < gap_to].tolist(), gap_to[gap_from < gap_to].tolist(), strict=True
        ):
            try:
                if _scan_messages(bytes(data[a:b]), None):
                    return None
            except (McapError, struct.error):
                return None
        out = {}
        for cid in set(wanted) & set(np.unique(cids).tolist()):
            sel = cids == cid
            out[cid] = (times[sel], offs[sel] + _MESSAGE_DATA, ends[sel])
        return out

    def _chunk_data(self, ci: ChunkIndex) -> bytes:
        """A chunk's records, decompressed and CRC-checked as the library does."""
        self._file.seek(ci.chunk_start_offset + 1 + 8, io.SEEK_SET)
        return chunk_records(Chunk.read(ReadDataStream(self._file)))

    def _stream_batches(self, wanted: set[str]) -> Iterator[RawBatch]:
        """Files without chunk indexes (or cut short): the stream reader's records, in batches."""
        pending: dict[int, tuple[Schema | None, Channel, list[int], list[int], list[bytes]]] = {}
        decoders: dict[int, Callable[[bytes], Any]] = {}

        def flush(cid: int) -> RawBatch:
            schema, ch, logs, ranks, payloads = pending.pop(cid)
            data, starts, ends = pack(payloads)
            return RawBatch(
                ch.topic,
                schema.name if schema else "",
                ch.message_encoding,
                np.array(logs, dtype=np.int64),
                np.array(ranks, dtype=np.int64),
                data,
                starts,
                ends,
                decoders[cid],
            )

        for rank, (schema, channel, message) in enumerate(self._records()):
            if channel.topic not in wanted:
                continue
            entry = pending.get(channel.id)
            if entry is None:
                if channel.id not in decoders:
                    decoders[channel.id] = self._lazy_decoder(schema, channel)
                entry = pending[channel.id] = (schema, channel, [], [], [])
            entry[2].append(message.log_time)
            entry[3].append(rank)
            entry[4].append(message.data)
            if len(entry[2]) >= _STREAM_BATCH:
                yield flush(channel.id)
        for cid in list(pending):
            yield flush(cid)

    def messages(self, topics: Collection[str]) -> Iterator[tuple[str, str, int, Any]]:
        """The wanted messages as :meth:`batches` reads them (so both agree on every
        layout), in the order of (log time, position in the file), which is the order of
        the library's time-ordered merge of indexed chunks and of its linear reader; each
        decoded by the library as it is yielded. Indexed chunks are merged as they are
        read (what is held is the messages no later chunk can precede); a file-order read
        is sorted at its end, as the library's linear reader does."""
        wanted = set(topics)
        self._check_encodings(wanted)
        if not wanted:
            return
        pending: list[tuple[int, int, str, str, Callable[[bytes], Any], bytes]] = []
        horizon: list[int] = [-1, _NEVER]
        chunk, bound = -1, -1
        try:
            batches = (
                self._chunk_batches(self._summary, wanted, horizon)
                if self._seekable
                else self._stream_batches(wanted)
            )
            for batch in batches:
                if horizon[0] != chunk:  # the previous chunk is complete
                    yield from _pop_until(pending, bound)
                    chunk, bound = horizon[0], horizon[1]
                for i in range(len(batch)):
                    heapq.heappush(
                        pending,
                        (
                            int(batch.log_ns[i]),
                            int(batch.order[i]),
                            batch.topic,
                            batch.msgtype,
                            batch.decode,
                            batch.raw(i),
                        ),
                    )
        except InputError:
            raise
        except Exception as exc:
            raise self._fail(exc) from None
        yield from _pop_until(pending, _NEVER)

    def _side_records(self) -> tuple[list[Metadata], list[Attachment]]:
        """Metadata and attachment records: through the summary's indexes when they cover
        every record the statistics count, else those a front-to-back walk meets (before the
        cut, in a file cut short). Indexes are optional, so a summary may list none."""
        summary = self._summary
        if summary is None:  # topics() walked the whole file (or up to its cut)
            return self._walked_metadata, self._walked_attachments
        if self._side is None:
            st = summary.statistics
            if st.metadata_count <= len(summary.metadata_indexes) and (
                st.attachment_count <= len(summary.attachment_indexes)
            ):
                self._side = (
                    list(self._reader.iter_metadata()),
                    list(self._reader.iter_attachments()),
                )
            else:
                for _ in self._stream_records(open_chunks=False):
                    pass
                self._side = self._walked_metadata, self._walked_attachments
        return self._side

    def metadata(self) -> dict[str, Any]:
        """Metadata records (of a file without a usable summary: those before the cut). simgen's ``simgen`` record holds the whole metadata as JSON
        under ``json`` and its ``behaviours`` record the labels; a lone record of another
        writer is returned flattened, several are kept under ``records``."""
        raw: dict[str, dict[str, str]] = {}
        self.topics()
        try:
            for rec in self._side_records()[0]:
                raw[rec.name] = dict(rec.metadata)
        except Exception as exc:
            raise self._fail(exc) from None
        if "simgen" in raw:
            values = parse_json_values(raw.pop("simgen"), self.path)
            meta = dict(values["json"]) if isinstance(values.get("json"), dict) else values
            if "behaviours" in raw and not isinstance(meta.get("behaviours"), dict):
                meta["behaviours"] = raw.pop("behaviours")
            if raw:
                meta["records"] = raw
            return meta
        if len(raw) == 1:
            return parse_json_values(next(iter(raw.values())), self.path)
        return {"records": raw} if raw else {}

    def test_set(self) -> pd.DataFrame | None:
        self.topics()
        try:
            attachments = self._side_records()[1]
        except Exception as exc:
            raise self._fail(exc) from None
        for att in attachments:
            name = att.name.lower()
            if "testgrid" in name or "test_set" in name or "testset" in name:
                return read_table_bytes(self.path, att.name, bytes(att.data))
        return None


def _pop_until(
    pending: list[tuple[int, int, str, str, Callable[[bytes], Any], bytes]], bound: int
) -> Iterator[tuple[str, str, int, Any]]:
    """Decoded messages off the heap, in (log time, position) order, while their log time is
    at most ``bound`` (later chunks start no earlier, and lie after them in the file)."""
    while pending and pending[0][0] <= bound:
        log_time, _, topic, msgtype, decode, data = heapq.heappop(pending)
        yield topic, msgtype, log_time, decode(data)


def _lists_everything(summary: Any) -> bool:
    """The summary section describes the file: it has statistics and repeats every channel
    the statistics count and every schema those channels name. Repeating them is optional
    in the MCAP specification; without them the seeking reader cannot map a message to
    its channel (the library raises ``KeyError``), so the file is read in file order."""
    st = summary.statistics
    if st is None or len(summary.channels) < st.channel_count:
        return False
    if len(summary.schemas) < st.schema_count:
        return False
    if any(cid not in summary.channels for cid in st.channel_message_counts):
        return False
    return all(
        ch.schema_id == 0 or ch.schema_id in summary.schemas for ch in summary.channels.values()
    )


def chunk_records(chunk: Chunk) -> bytes:
    """A chunk's records decompressed (at most :data:`MAX_CHUNK_BYTES`, exactly the size
    its header claims) and CRC-checked."""
    if chunk.uncompressed_size > MAX_CHUNK_BYTES:
        raise McapError(
            f"a chunk claims {chunk.uncompressed_size:,} bytes uncompressed "
            f"(at most {MAX_CHUNK_BYTES:,} are read)"
        )
    if chunk.compression == "zstd":
        import zstandard

        try:
            framed = zstandard.frame_content_size(chunk.data)
            if framed not in (-1, chunk.uncompressed_size):  # -1: the frame does not say
                raise McapError(
                    f"a zstd chunk's frame claims {framed:,} bytes, "
                    f"its header {chunk.uncompressed_size:,}"
                )
            data = zstandard.decompress(chunk.data, max_output_size=chunk.uncompressed_size)
        except zstandard.ZstdError as exc:
            raise McapError(f"a zstd chunk does not decompress: {exc}") from None
    elif chunk.compression == "lz4":
        import lz4.frame

        try:
            framed = lz4.frame.get_frame_info(chunk.data).get("content_size", 0)
            if framed not in (0, chunk.uncompressed_size):  # 0: the frame does not say
                raise McapError(
                    f"an lz4 chunk's frame claims {framed:,} bytes, "
                    f"its header {chunk.uncompressed_size:,}"
                )
            data = lz4.frame.decompress(chunk.data)
        except RuntimeError as exc:
            raise McapError(f"an lz4 chunk does not decompress: {exc}") from None
    elif chunk.compression == "":
        data = chunk.data
    else:
        raise UnsupportedCompressionError(chunk.compression)
    if len(data) != chunk.uncompressed_size:
        raise McapError(
            f"a chunk claims {chunk.uncompressed_size:,} bytes uncompressed and holds {len(data):,}"
        )
    if chunk.uncompressed_crc != 0 and zlib.crc32(data) != chunk.uncompressed_crc:
        raise CRCValidationError(
            expected=chunk.uncompressed_crc, actual=zlib.crc32(data), record=chunk
        )
    return data


def _chunk_contents(chunk: Chunk) -> list[Any]:
    """The schema, channel and message records inside a chunk, decompressed with
    :func:`chunk_records`' limits (the library would allocate whatever size a damaged
    chunk header claims), each parsed inside the length it claims: the specification lets
    a record carry padding after its fields, which the library's chunk reader would read
    as the next record."""
    data = chunk_records(chunk)
    out: list[Any] = []
    pos, size = 0, len(data)
    while pos < size:
        if pos + _RECORD.size > size:
            raise McapError(f"record at {pos} of a chunk is cut short")
        opcode, length = _RECORD.unpack_from(data, pos)
        end = pos + _RECORD.size + length
        if end > size:
            raise McapError(f"record at {pos} of a chunk runs past its end")
        parse = _STREAM_PARSERS.get(opcode) if opcode in _CHUNK_OPCODES else None
        if parse is not None:
            out.append(parse(ReadDataStream(io.BytesIO(data[pos + _RECORD.size : end])), length))
        pos = end
    return out


def _scan_messages(
    data: bytes, channels: Collection[int] | None
) -> dict[int, tuple[list[int], list[int], list[int]]]:
    """``channel -> (log times, data starts, data ends)`` of the message records in a chunk
    (of every channel if ``channels`` is None)."""
    found: dict[int, tuple[list[int], list[int], list[int]]] = defaultdict(lambda: ([], [], []))
    record, message = _RECORD.unpack_from, _MESSAGE.unpack_from
    wanted = _Everything() if channels is None else set(channels)
    pos, size = 0, len(data)
    while pos < size:
        opcode, length = record(data, pos)
        end = pos + 9 + length
        if end > size:
            raise McapError(f"record at {pos} of a chunk runs past its end")
        if opcode == _OPCODE_MESSAGE:
            if length < _MESSAGE_DATA - 9:
                raise McapError(f"message record at {pos} of a chunk is too short")
            cid, _, log_time = message(data, pos + 9)
            if cid in wanted:
                logs, starts, ends = found[cid]
                logs.append(log_time)
                starts.append(pos + _MESSAGE_DATA)
                ends.append(end)
        pos = end
    return found


class _BoundedReads:
    """A binary file whose ``read(n)`` never asks for more than the file holds.

    The mcap library reads ``n`` bytes for whatever length a record field claims, and
    Python allocates ``n`` bytes before reading: a damaged length of 2**40 would be a
    1 TiB allocation (MemoryError at best). Capped at the file's size, a damaged
    length reads short, and the short record is then reported as damaged.
    """

    def __init__(self, file: IO[bytes]) -> None:
        self._f = file
        self._size = os.fstat(file.fileno()).st_size

    def read(self, n: int | None = -1) -> bytes:
        if n is None or n < 0 or n > self._size:
            n = self._size
        return self._f.read(n)

    def seek(self, offset: int, whence: int = io.SEEK_SET) -> int:
        return self._f.seek(offset, whence)

    def tell(self) -> int:
        return self._f.tell()

    def seekable(self) -> bool:
        return True

    def readable(self) -> bool:
        return True

    def fileno(self) -> int:
        return self._f.fileno()

    def close(self) -> None:
        self._f.close()


class _Everything:
    def __contains__(self, item: object) -> bool:
        return True
