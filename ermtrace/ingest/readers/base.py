"""What a message-log reader offers the trace builder: topics, filtered decoded messages,
metadata and an optional test set."""

from __future__ import annotations

import io
from collections.abc import Callable, Collection, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import pandas as pd

from ermtrace.errors import InputError
from ermtrace.files import read_csv
from ermtrace.ingest.warning import IngestWarning
from ermtrace.parsing import MAX_TEXT_BYTES, loads_json, read_text


@dataclass(frozen=True)
class TopicInfo:
    """One topic (channel/connection) of a log, as its index describes it."""

    topic: str
    msgtype: str
    count: int
    encoding: str


@dataclass
class RawBatch:
    """Undecoded messages of one topic, as the container stores them.

    Message ``i`` is ``data[starts[i]:ends[i]]``, recorded at ``log_ns[i]``. ``order``
    ranks messages across all batches of one read: sorting by ``(log_ns, order)``
    gives the log-time order (ties in file order) that :meth:`MessageSource.messages`
    delivers, so a reader may hand batches over in file order without a merge.
    ``decode`` is the library's decoder for one message (the fallback and reference of
    :mod:`ermtrace.ingest.bulk`); ``ros1_signed_sec`` says whether that decoder reads a
    ROS 1 ``time``'s seconds as signed (rosbags) or unsigned (genpy).
    """

    topic: str
    msgtype: str
    encoding: str
    log_ns: np.ndarray
    order: np.ndarray
    data: np.ndarray
    starts: np.ndarray
    ends: np.ndarray
    decode: Callable[[bytes], Any]
    ros1_signed_sec: bool = False

    def __len__(self) -> int:
        return len(self.log_ns)

    def raw(self, i: int) -> bytes:
        return self.data[int(self.starts[i]) : int(self.ends[i])].tobytes()

    def decoded(self) -> Iterator[Any]:
        """Each message through the library decoder, in batch order."""
        for i in range(len(self)):
            yield self.decode(self.raw(i))


def pack(payloads: list[bytes]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Messages as one buffer with start and end offsets."""
    lengths = np.fromiter((len(p) for p in payloads), dtype=np.int64, count=len(payloads))
    ends = np.cumsum(lengths)
    data = np.frombuffer(b"".join(payloads), dtype=np.uint8)
    return data, ends - lengths, ends


class MessageSource(Protocol):
    """A log of timestamped messages on named topics."""

    path: Path
    format: str
    warnings: list[IngestWarning]  # problems of the container itself (e.g. a truncated file)

    def topics(self) -> list[TopicInfo]:
        """Every topic, without decoding any message."""
        ...

    def messages(self, topics: Collection[str]) -> Iterator[tuple[str, str, int, Any]]:
        """``(topic, msgtype, log_time_ns, decoded)`` for the named topics only, in log-time
        order; messages on other topics are never decoded."""
        ...

    def batches(self, topics: Collection[str]) -> Iterator[RawBatch]:
        """The named topics' messages undecoded, in batches of one topic, in file order
        (not merged by time: see :class:`RawBatch` ``order``)."""
        ...

    def metadata(self) -> dict[str, Any]:
        """The log's own metadata (``{}`` when it has none)."""
        ...

    def test_set(self) -> pd.DataFrame | None:
        """A test set shipped with the log, if any."""
        ...

    def time_span(self) -> tuple[int, int] | None:
        """First and last recording time (ns) over all topics, if the index knows it."""
        ...

    def message_times(self) -> dict[str, tuple[int, int]]:
        """First and last recording time (ns) of each topic (no message decoded)."""
        ...


def parse_json_values(data: dict[str, str], source: Path | None = None) -> dict[str, Any]:
    """Metadata values are strings; those that hold JSON are decoded (with the limits
    of :mod:`ermtrace.parsing`: too deep or too large is bad input, not a crash)."""
    out: dict[str, Any] = {}
    for k, v in data.items():
        try:
            out[k] = loads_json(v, source, f"metadata value {k!r}")
        except InputError as exc:
            if "not valid JSON" not in exc.message:
                raise
            out[k] = v
    return out


def read_table_bytes(path: Path, name: str, data: bytes) -> pd.DataFrame:
    """A test-set attachment (Parquet, CSV or JSON records) as a DataFrame."""
    try:
        if data[:4] == b"PAR1":
            return pd.read_parquet(io.BytesIO(data))
        if name.endswith(".json"):
            return pd.DataFrame(loads_json(data, path, f"test set attachment {name!r}"))
        return read_csv(io.BytesIO(data))
    except InputError:
        raise
    except Exception as exc:  # any parse failure of an embedded table is bad input
        raise InputError(path, f"test set attachment {name!r} is unreadable: {exc}") from None


def sidecar_test_set(path: Path) -> pd.DataFrame | None:
    """``<log>.testgrid.parquet`` next to a file, or ``testgrid.parquet`` inside a bag dir."""
    candidates = [path / "testgrid.parquet"] if path.is_dir() else []
    candidates.append(path.with_name(path.name.split(".")[0] + ".testgrid.parquet"))
    for c in candidates:
        if c.is_file():
            return read_table_bytes(c, c.name, c.read_bytes())
    return None


TEST_SET_COLUMNS = ("dist", "ang", "action", "label")


def test_set_problem(table: pd.DataFrame) -> str | None:
    """Why a log's own test set (a testgrid sidecar or attachment) cannot be used for
    evaluation, or None: the checks ``ermtrace.evaluation.check_test_table`` makes when
    analyze uses it, made where it is read so inspect and convert can say so too."""
    missing = [c for c in TEST_SET_COLUMNS if c not in table.columns]
    if missing:
        return f"it lacks column(s) {', '.join(missing)}"
    if table.empty:
        return "it is empty"
    bad = sorted(set(table["label"].astype(str)) - {"+", "-"})
    if bad:
        return f"its labels must be '+' or '-', found {bad[:5]}"
    for col in ("dist", "ang"):
        values = pd.to_numeric(table[col], errors="coerce").to_numpy(dtype=float)
        if not np.isfinite(values).all():
            return f"its column {col!r} has missing or non-finite values"
    if table["action"].isna().any() or (table["action"].astype(str).str.strip() == "").any():
        return "its column 'action' has empty values"
    return None


def sidecar_metadata(path: Path) -> dict[str, Any]:
    """``<log>.meta.json`` next to a file (for formats without a metadata record)."""
    c = path.with_name(path.name.split(".")[0] + ".meta.json")
    if not c.is_file():
        return {}
    data = loads_json(read_text(c, "metadata sidecar", MAX_TEXT_BYTES), c, "metadata sidecar")
    if not isinstance(data, dict):
        raise InputError(c, "metadata sidecar must hold a JSON object")
    return data
