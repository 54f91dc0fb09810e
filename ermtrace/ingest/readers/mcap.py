"""MCAP files with ``cdr`` (ROS 2), ``ros1`` or ``json`` message encodings.

Messages are filtered by topic before decoding (``iter_messages(topics=...)``), so
image or point-cloud channels cost only the bytes the chunk reader skips over.

A file cut short (a recorder that crashed, a copy that stopped) has no footer or
summary. It is read front to back up to the last complete record and a warning says
where it ends; a damaged record (CRC mismatch, impossible length) is still an error.
"""

from __future__ import annotations

import json
import struct
from collections.abc import Collection, Iterator
from pathlib import Path
from types import SimpleNamespace
from typing import IO, Any

import pandas as pd
from mcap.decoder import DecoderFactory
from mcap.exceptions import EndOfFile, McapError
from mcap.reader import McapReader, make_reader
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader
from mcap_ros1.decoder import DecoderFactory as Ros1DecoderFactory
from mcap_ros2.decoder import DecoderFactory as Ros2DecoderFactory

from ermtrace.errors import InputError
from ermtrace.ingest.readers.base import TopicInfo, parse_json_values, read_table_bytes

ENCODINGS = ("cdr", "ros1", "json")


class JsonDecoderFactory(DecoderFactory):
    """``json`` messages → nested namespaces (attribute access, like the ROS decoders)."""

    def decoder_for(self, message_encoding: str, schema: Schema | None) -> Any:
        if message_encoding != "json":
            return None

        def decode(data: bytes) -> Any:
            return json.loads(data, object_hook=lambda d: SimpleNamespace(**d))

        return decode


class McapSource:
    """A :class:`~ermtrace.ingest.readers.base.MessageSource` over one MCAP file."""

    format = "mcap"

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._file: IO[bytes] = self.path.open("rb")
        self._factories: list[DecoderFactory] = [Ros2DecoderFactory(), Ros1DecoderFactory(), JsonDecoderFactory()]
        # CRCs catch corrupted chunks that would otherwise decode to wrong numbers.
        self._reader: McapReader = make_reader(
            self._file,
            validate_crcs=True,
            decoder_factories=self._factories,
        )
        self._topics: list[TopicInfo] | None = None
        self._span: tuple[int, int] | None = None
        self._truncated = False
        self._end_error: Exception | None = None
        self.warnings: list[str] = []

    def close(self) -> None:
        self._file.close()

    def __enter__(self) -> McapSource:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _fail(self, exc: Exception) -> InputError:
        return InputError(self.path, f"corrupt or truncated MCAP ({type(exc).__name__}: {exc})")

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
        if summary is None or summary.statistics is None:
            self._topics = self._scan_topics()
            return self._topics
        counts = summary.statistics.channel_message_counts
        out = []
        for cid, ch in sorted(summary.channels.items()):
            schema = summary.schemas.get(ch.schema_id)
            out.append(
                TopicInfo(ch.topic, schema.name if schema else "", counts.get(cid, 0), ch.message_encoding)
            )
        st = summary.statistics
        if st.message_count:
            self._span = (st.message_start_time, st.message_end_time)
        self._topics = out
        return out

    def _records(self) -> Iterator[tuple[Schema | None, Channel, Message]]:
        """Messages front to back with a stream reader (no summary needed). Stops quietly
        at the end of a truncated file; a damaged record raises."""
        schemas: dict[int, Schema] = {}
        channels: dict[int, Channel] = {}
        self._file.seek(0)
        reader = StreamReader(self._file, validate_crcs=True)
        try:
            for rec in reader.records:
                if isinstance(rec, Schema):
                    schemas[rec.id] = rec
                elif isinstance(rec, Channel):
                    channels[rec.id] = rec
                elif isinstance(rec, Message):
                    ch = channels.get(rec.channel_id)
                    if ch is None:
                        raise McapError(f"message on unknown channel {rec.channel_id}")
                    yield schemas.get(ch.schema_id), ch, rec
        except (EndOfFile, struct.error):  # a record cut short
            if not self._truncated:
                raise
        except McapError as exc:
            if not (self._truncated and _looks_cut(exc)):
                raise

    def _scan_topics(self) -> list[TopicInfo]:
        """Files without a summary section: one pass over the records, nothing decoded."""
        found: dict[int, list[Any]] = {}
        lo, hi = None, None
        try:
            for schema, channel, message in self._records():
                entry = found.get(channel.id)
                if entry is None:
                    found[channel.id] = [channel.topic, schema.name if schema else "", 0, channel.message_encoding]
                    entry = found[channel.id]
                entry[2] += 1
                lo = message.log_time if lo is None else min(lo, message.log_time)
                hi = message.log_time if hi is None else max(hi, message.log_time)
        except Exception as exc:
            raise self._fail(exc) from None
        if self._truncated:
            if not found:
                raise InputError(self.path, f"truncated MCAP with no complete message ({self._end_error})")
            self.warnings.append(
                f"MCAP is truncated (no footer); read up to the last complete chunk, "
                f"{sum(v[2] for v in found.values())} messages to t={hi / 1e9:.3f} s"
            )
        if lo is not None and hi is not None:
            self._span = (lo, hi)
        return [TopicInfo(*v) for _, v in sorted(found.items())]

    def time_span(self) -> tuple[int, int] | None:
        self.topics()
        return self._span

    def messages(self, topics: Collection[str]) -> Iterator[tuple[str, str, int, Any]]:
        wanted = set(topics)
        for info in self.topics():
            if info.topic in wanted and info.encoding not in ENCODINGS:
                raise InputError(
                    self.path,
                    f"topic {info.topic} has message encoding {info.encoding!r}; "
                    f"readable encodings are {', '.join(ENCODINGS)}",
                )
        if not wanted:
            return
        if self._truncated:
            yield from self._decode_stream(wanted)
            return
        try:
            for schema, channel, message, decoded in self._reader.iter_decoded_messages(
                topics=sorted(wanted), log_time_order=True
            ):
                yield channel.topic, schema.name if schema else "", message.log_time, decoded
        except InputError:
            raise
        except Exception as exc:
            raise self._fail(exc) from None

    def _decode_stream(self, wanted: set[str]) -> Iterator[tuple[str, str, int, Any]]:
        decoders: dict[int, Any] = {}
        try:
            for schema, channel, message in self._records():
                if channel.topic not in wanted:
                    continue
                dec = decoders.get(channel.id)
                if dec is None:
                    for factory in self._factories:
                        dec = factory.decoder_for(channel.message_encoding, schema)
                        if dec is not None:
                            break
                    if dec is None:
                        raise InputError(self.path, f"no decoder for topic {channel.topic}")
                    decoders[channel.id] = dec
                yield channel.topic, schema.name if schema else "", message.log_time, dec(message.data)
        except InputError:
            raise
        except Exception as exc:
            raise self._fail(exc) from None

    def metadata(self) -> dict[str, Any]:
        """Metadata records. simgen's ``simgen`` record holds the whole metadata as JSON
        under ``json`` and its ``behaviours`` record the labels; a lone record of another
        writer is returned flattened, several are kept under ``records``."""
        raw: dict[str, dict[str, str]] = {}
        self.topics()
        if self._truncated:
            return {}  # metadata records sit after the data, and are gone with the end
        try:
            for rec in self._reader.iter_metadata():
                raw[rec.name] = dict(rec.metadata)
        except Exception as exc:
            raise self._fail(exc) from None
        if "simgen" in raw:
            rec = parse_json_values(raw.pop("simgen"))
            meta = dict(rec["json"]) if isinstance(rec.get("json"), dict) else rec
            if "behaviours" in raw and not isinstance(meta.get("behaviours"), dict):
                meta["behaviours"] = raw.pop("behaviours")
            if raw:
                meta["records"] = raw
            return meta
        if len(raw) == 1:
            return parse_json_values(next(iter(raw.values())))
        return {"records": raw} if raw else {}

    def test_set(self) -> pd.DataFrame | None:
        self.topics()
        if self._truncated:
            return None
        try:
            attachments = list(self._reader.iter_attachments())
        except Exception as exc:
            raise self._fail(exc) from None
        for att in attachments:
            name = att.name.lower()
            if "testgrid" in name or "test_set" in name or "testset" in name:
                return read_table_bytes(self.path, att.name, bytes(att.data))
        return None


def _looks_cut(exc: McapError) -> bool:
    """A record length running past the end of a cut file reads as a huge length."""
    return type(exc).__name__ == "RecordLengthLimitExceeded"
