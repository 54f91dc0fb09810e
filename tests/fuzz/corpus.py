"""A corpus of damaged and hostile inputs, generated from valid logs.

Every case is a small folder under the corpus root holding one log (and, where the
case is about them, its sidecars, a mapping file, a behaviours file or a test set)
plus the extra command-line arguments that point at them. The corpus is built from
whatever valid logs it is given (the shipped ``sample_logs/`` and a fresh simgen run),
so it follows the formats as they evolve. Deterministic: every random choice comes
from ``random.Random(seed)``.

Kinds of damage, per input kind:

- binary logs (MCAP, ROS 1 bag, ROS 2 bag files, Parquet): truncation at record
  boundaries (MCAP and ROS 1 records are walked) and inside records, byte flips,
  zeroed ranges, absurd record lengths and chunk sizes, wrong extensions;
- text logs (CSV): truncation at and inside rows, broken and missing columns,
  non-finite and extreme values, hostile object names (``robot``, control
  characters, ANSI escapes, non-ASCII first rows), header-only and one-row tables;
- sidecars and metadata (``.meta.json``, ROS 2 ``metadata.yaml``, Parquet key-value
  metadata): wrong types, deep nesting, paths that leave the log's folder;
- mapping, behaviours and test-set files: malformed TOML/JSON/CSV, deep nesting,
  non-finite numbers, huge values, unknown keys, renames onto the robot;
- special files: named pipes, directories, symlink loops, missing files, file
  names with newlines and escape sequences;
- scale: many objects in a pose table and in an observations table.
"""

from __future__ import annotations

import io
import itertools
import json
import os
import random
import shutil
import stat
import struct
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

MCAP_MAGIC = b"\x89MCAP0\r\n"
ROS1_MAGIC = b"#ROSBAG V2.0\n"


@dataclass(frozen=True)
class Case:
    """One corpus entry: the log to read and the extra arguments every command gets."""

    name: str
    kind: str
    """The input kind damaged: ``mcap``, ``ros1bag``, ``ros2bag``, ``csv``, ``parquet``,
    ``sidecar``, ``mapping``, ``behaviours``, ``testset``, ``special``, ``scale``."""
    log: Path
    args: tuple[str, ...] = ()
    files: tuple[Path, ...] = field(default=())
    """Every input file of the case (log, sidecars, option files), for the
    "inputs are never modified" check."""
    expect_warning: bool = False
    """Data was lost (a cut-short file): a run that succeeds must say so on the console."""
    commands: tuple[str, ...] = ("inspect", "analyze", "convert")
    """The commands that take ``args`` (``--test`` is analyze's, ``--behaviours`` is not)."""


@dataclass(frozen=True)
class Sources:
    """The valid logs the corpus is made from (any may be None if absent)."""

    mcap_cdr: Path
    mcap_json: Path | None = None
    ros1bag: Path | None = None
    ros2bag_sqlite: Path | None = None
    ros2bag_mcap: Path | None = None
    csv: Path | None = None
    parquet: Path | None = None

    @classmethod
    def from_folder(cls, folder: Path) -> Sources:
        """The shipped sample logs (``sample_logs/``)."""
        folder = folder.resolve()

        def opt(name: str) -> Path | None:
            p = folder / name
            return p if p.exists() else None

        return cls(
            mcap_cdr=folder / "4b4r-cdr.mcap",
            mcap_json=opt("4b4r-json.mcap"),
            ros1bag=opt("4b4r.bag"),
            ros2bag_sqlite=opt("4b4r-ros2-sqlite3"),
            ros2bag_mcap=opt("4b4r-ros2-mcap"),
            csv=opt("4b4r-csv.csv"),
            parquet=opt("4b4r-parquet.parquet"),
        )


# ---------------------------------------------------------------------------
# record walkers


def mcap_record_offsets(data: bytes) -> list[int]:
    """Byte offsets where each top-level MCAP record starts (and the end offset)."""
    offsets: list[int] = []
    pos = len(MCAP_MAGIC)
    while pos + 9 <= len(data):
        offsets.append(pos)
        (length,) = struct.unpack_from("<Q", data, pos + 1)
        nxt = pos + 9 + length
        if nxt > len(data) or data[pos] == 0x02:  # footer: the magic follows
            offsets.append(min(nxt, len(data)))
            break
        pos = nxt
    return offsets


def ros1_record_offsets(data: bytes) -> list[int]:
    """Byte offsets where each ROS 1 bag record starts (and the end offset)."""
    offsets: list[int] = []
    pos = len(ROS1_MAGIC)
    while pos + 4 <= len(data):
        offsets.append(pos)
        (hlen,) = struct.unpack_from("<I", data, pos)
        dpos = pos + 4 + hlen
        if dpos + 4 > len(data):
            break
        (dlen,) = struct.unpack_from("<I", data, dpos)
        pos = dpos + 4 + dlen
    offsets.append(min(pos, len(data)))
    return offsets


def ros1_index_swapped(data: bytes) -> bytes:
    """The bag with its first chunk's first two index records' first offsets swapped:
    each points at the other connection's message."""
    buf = bytearray(data)
    firsts: list[int] = []
    for pos in ros1_record_offsets(data)[:-1]:
        (hlen,) = struct.unpack_from("<I", data, pos)
        header, i = {}, pos + 4
        while i < pos + 4 + hlen:
            (n,) = struct.unpack_from("<I", data, i)
            key, value = data[i + 4 : i + 4 + n].split(b"=", 1)
            header[key] = value
            i += 4 + n
        if header.get(b"op") == b"\x04":  # index data: (sec, nsec, offset) entries
            firsts.append(pos + 4 + hlen + 4 + 8)
        elif firsts:
            break
    a, b = firsts[0], firsts[1]
    (oa,), (ob,) = struct.unpack_from("<I", data, a), struct.unpack_from("<I", data, b)
    struct.pack_into("<I", buf, a, ob)
    struct.pack_into("<I", buf, b, oa)
    return bytes(buf)


def ros1_redefined(src: Path, dst: Path, msgtype: str, msgdef: str, md5sum: str | None) -> None:
    """A copy of the bag (written anew, in 64 KiB chunks) whose ``msgtype`` connections
    carry ``msgdef`` and ``md5sum`` (None: the bag's own) instead of their definition."""
    from rosbags.rosbag1 import Reader, Writer

    writer = Writer(dst)
    writer.chunk_threshold = 64 * 1024
    with Reader(src) as reader, writer:
        conns = {}
        for c in reader.connections:
            mine = c.msgtype == msgtype
            conns[c.id] = writer.add_connection(
                c.topic,
                c.msgtype,
                msgdef=(msgdef or c.msgdef.data) if mine else c.msgdef.data,
                md5sum=(md5sum or c.digest) if mine else c.digest,
                callerid=c.ext.callerid,
                latching=c.ext.latching,
            )
        for c, t, raw in reader.messages():
            writer.write(conns[c.id], t, raw)


def mcap_schema_edited(src: Path, dst: Path, edit: Callable[[str, bytes], bytes]) -> None:
    """A copy of the MCAP (written anew) whose schema texts went through ``edit(name, text)``;
    attachments are not copied."""
    _mcap_rewritten(src, dst, edit, None)


def unusable_test_sets(grid: pd.DataFrame) -> dict[str, pd.DataFrame]:
    """A log's own test set made unusable each way issue 21 found: no label column,
    labels other than +/-, no rows, NaN distances."""
    return {
        "no-label": grid.drop(columns=["label"]),
        "labels-xy": grid.assign(label=["x", "y"] * (len(grid) // 2) + ["x"] * (len(grid) % 2)),
        "empty": grid.iloc[:0],
        "nan-dist": grid.assign(dist=[float("nan"), *grid["dist"].iloc[1:]]),
    }


def mcap_attachment_replaced(src: Path, dst: Path, name: str, data: bytes) -> None:
    """A copy of the MCAP whose attachment ``name`` holds ``data`` instead."""
    _mcap_rewritten(
        src, dst, lambda _, text: text, lambda rec: data if rec.name == name else rec.data
    )


def _mcap_rewritten(
    src: Path,
    dst: Path,
    schema: Callable[[str, bytes], bytes],
    attachment: Callable[[Any], bytes] | None,
) -> None:
    """The MCAP written anew with ``schema(name, text)`` as each schema's text and, unless
    ``attachment`` is None (attachments dropped), ``attachment(record)`` as each body."""
    from mcap.reader import make_reader
    from mcap.writer import Writer

    with src.open("rb") as fin, dst.open("wb") as fout:
        reader = make_reader(fin)
        summary = reader.get_summary()
        assert summary is not None
        w = Writer(fout)
        w.start(profile=reader.get_header().profile, library="ermtrace-fuzz")
        sids = {
            sid: w.register_schema(sc.name, sc.encoding, schema(sc.name, sc.data))
            for sid, sc in summary.schemas.items()
        }
        cids = {
            cid: w.register_channel(
                c.topic, c.message_encoding, sids.get(c.schema_id, 0), dict(c.metadata)
            )
            for cid, c in summary.channels.items()
        }
        for _, channel, message in reader.iter_messages():
            w.add_message(
                cids[channel.id],
                message.log_time,
                message.data,
                message.publish_time,
                message.sequence,
            )
        if attachment is not None:
            for rec in reader.iter_attachments():
                w.add_attachment(
                    rec.create_time, rec.log_time, rec.name, rec.media_type, attachment(rec)
                )
        for rec in reader.iter_metadata():
            w.add_metadata(rec.name, dict(rec.metadata))
        w.finish()


def _spread(items: list[int], k: int) -> list[int]:
    """At most ``k`` items, evenly spread, first and last kept."""
    if len(items) <= k:
        return items
    step = (len(items) - 1) / (k - 1)
    return sorted({items[round(i * step)] for i in range(k)})


# ---------------------------------------------------------------------------
# the builder


class CorpusBuilder:
    """Writes the cases into ``root``; ``quick`` keeps a few per kind."""

    def __init__(
        self, root: Path, sources: Sources, seed: int = 0, quick: bool = False, prefix: str = ""
    ) -> None:
        self.root = root
        self.prefix = prefix
        self.sources = sources
        self.rng = random.Random(seed)
        self.quick = quick
        self.cases: list[Case] = []
        self._names: set[str] = set()

    # helpers
    def _dir(self, name: str) -> Path:
        name = self.prefix + name
        if name in self._names:
            raise ValueError(f"duplicate case name {name}")
        self._names.add(name)
        d = self.root / name
        d.mkdir(parents=True)
        return d

    def _n(self, full: int, quick: int) -> int:
        return quick if self.quick else full

    def add(
        self,
        name: str,
        kind: str,
        log: Path,
        args: tuple[str, ...] = (),
        extra: tuple[Path, ...] = (),
        expect_warning: bool = False,
        commands: tuple[str, ...] = ("inspect", "analyze", "convert"),
    ) -> None:
        self.cases.append(
            Case(self.prefix + name, kind, log, args, (log, *extra), expect_warning, commands)
        )

    def bytes_case(
        self, name: str, kind: str, data: bytes, filename: str, lost: bool = False
    ) -> None:
        d = self._dir(name)
        p = d / filename
        p.write_bytes(data)
        self.add(name, kind, p, expect_warning=lost)

    # binary logs
    def damaged_binary(self, tag: str, kind: str, src: Path, offsets: list[int]) -> None:
        data = src.read_bytes()
        ext = src.suffix
        for off in _spread(offsets, self._n(40, 4)):
            self.bytes_case(
                f"{tag}-cut-at-record-{off}", kind, data[:off], f"log{ext}", lost=off < len(data)
            )
        inside = [
            o + 1 + self.rng.randrange(max(1, b - o - 1))
            for o, b in itertools.pairwise(offsets)
            if b - o > 2
        ]
        for off in _spread(sorted(set(inside)), self._n(15, 2)):
            self.bytes_case(f"{tag}-cut-inside-{off}", kind, data[:off], f"log{ext}", lost=True)
        self.bytes_case(f"{tag}-one-byte-short", kind, data[:-1], f"log{ext}", lost=True)
        self.bytes_case(f"{tag}-magic-only", kind, data[:16], f"log{ext}")
        for k in range(self._n(12, 2)):
            buf = bytearray(data)
            pos = self.rng.randrange(len(buf))
            buf[pos] ^= 1 << self.rng.randrange(8)
            self.bytes_case(f"{tag}-flip-{k}-at-{pos}", kind, bytes(buf), f"log{ext}")
        for k in range(self._n(6, 1)):
            buf = bytearray(data)
            pos = self.rng.randrange(len(buf) // 2)
            size = self.rng.choice([64, 2048, 16384])
            buf[pos : pos + size] = bytes(min(size, len(buf) - pos))
            self.bytes_case(f"{tag}-zeroed-{k}-at-{pos}", kind, bytes(buf), f"log{ext}")

    def mcap_specific(self, src: Path) -> None:
        data = src.read_bytes()
        offsets = mcap_record_offsets(data)
        self.damaged_binary("mcap", "mcap", src, offsets)
        # absurd lengths: a record claiming 2^63-1 bytes, a chunk claiming 1 TiB uncompressed
        for off in offsets[:-1]:
            if data[off] == 0x06:  # chunk
                buf = bytearray(data)
                struct.pack_into("<Q", buf, off + 9 + 16, 1 << 40)
                self.bytes_case("mcap-chunk-claims-1tib", "mcap", bytes(buf), "log.mcap")
                buf = bytearray(data)
                struct.pack_into("<Q", buf, off + 1, (1 << 63) - 1)
                self.bytes_case("mcap-record-length-2^63", "mcap", bytes(buf), "log.mcap")
                break
        self.bytes_case("mcap-named-bag", "mcap", data, "log.bag")
        self.bytes_case("mcap-named-csv", "mcap", data, "log.csv")
        self.bytes_case("mcap-no-extension", "mcap", data, "log")

    def rewritten_mcap(
        self,
        name: str,
        src: Path,
        edit: Callable[[str, bytes], bytes] | None = None,
        extra_channels: int = 0,
        metadata: dict[str, str] | None = None,
        extra_topic: str = "/extra/obj{k}/pose",
    ) -> None:
        """A copy of ``src`` written anew by the mcap library, with messages edited."""
        from mcap.reader import make_reader
        from mcap.writer import Writer

        d = self._dir(name)
        p = d / "log.mcap"
        with src.open("rb") as fin, p.open("wb") as fout:
            reader = make_reader(fin)
            summary = reader.get_summary()
            w = Writer(fout)
            w.start(profile=reader.get_header().profile, library="ermtrace-fuzz")
            schema_ids = {
                sid: w.register_schema(s.name, s.encoding, s.data)
                for sid, s in summary.schemas.items()
            }
            chan_ids = {
                cid: w.register_channel(
                    c.topic, c.message_encoding, schema_ids.get(c.schema_id, 0), dict(c.metadata)
                )
                for cid, c in summary.channels.items()
            }
            last = 0
            first_pose = None
            for schema, channel, message in reader.iter_messages():
                data = message.data if edit is None else edit(channel.topic, message.data)
                w.add_message(
                    chan_ids[channel.id],
                    message.log_time,
                    data,
                    message.publish_time,
                    message.sequence,
                )
                last = max(last, message.log_time)
                if first_pose is None and "pose" in channel.topic:
                    first_pose = (schema, channel, message)
            if extra_channels and first_pose is not None:
                schema, channel, message = first_pose
                for k in range(extra_channels):
                    cid = w.register_channel(
                        extra_topic.format(k=k),
                        channel.message_encoding,
                        schema_ids.get(channel.schema_id, 0),
                    )
                    w.add_message(cid, message.log_time, message.data, message.publish_time)
            for rec in reader.iter_attachments():
                w.add_attachment(rec.create_time, rec.log_time, rec.name, rec.media_type, rec.data)
            for rec in reader.iter_metadata():
                w.add_metadata(rec.name, dict(rec.metadata) if metadata is None else metadata)
            w.finish()
        self.add(name, "mcap", p)

    def json_mcap_specific(self, src: Path) -> None:
        data = src.read_bytes()
        offsets = mcap_record_offsets(data)
        self.damaged_binary("mcap-json", "mcap", src, _spread(offsets, self._n(15, 2)))

        def stamp(value: float | int) -> Callable[[str, bytes], bytes]:
            def edit(topic: str, raw: bytes) -> bytes:
                try:
                    msg = json.loads(raw)
                except ValueError:
                    return raw
                header = msg.get("header") if isinstance(msg, dict) else None
                if isinstance(header, dict) and isinstance(header.get("stamp"), dict):
                    header["stamp"]["sec"] = value
                return json.dumps(msg).encode()

            return edit

        stamps = {
            "1e30": 1e30,
            "neg-1e30": -1e30,
            "past-int64": 2**63,
            "nan": float("nan"),
            "text": "noon",
        }
        for label, value in stamps.items():
            if self.quick and label not in ("1e30", "past-int64"):
                continue
            self.rewritten_mcap(f"mcap-json-stamp-{label}", src, edit=stamp(value))  # type: ignore[arg-type]

        def garble(topic: str, raw: bytes) -> bytes:
            return raw[: len(raw) // 2] if "pose" in topic else raw

        self.rewritten_mcap("mcap-json-half-messages", src, edit=garble)
        self.rewritten_mcap(
            "mcap-json-metadata-deep", src, metadata={"simgen": "[" * 100_000 + "]" * 100_000}
        )
        self.rewritten_mcap("mcap-json-metadata-list", src, metadata={"simgen": "[1, 2]"})
        if not self.quick:
            self.rewritten_mcap("mcap-json-1000-extra-channels", src, extra_channels=1000)

    def ros1_specific(self, src: Path) -> None:
        data = src.read_bytes()
        self.damaged_binary("bag", "ros1bag", src, ros1_record_offsets(data))
        self.bytes_case("bag-named-mcap", "ros1bag", data, "log.mcap")
        self.bytes_case("bag-no-extension", "ros1bag", data, "log")
        buf = bytearray(data)
        mid = len(buf) // 2
        buf[mid : mid + 2048] = bytes(2048)
        self.bytes_case("bag-2kib-zeroed-middle", "ros1bag", bytes(buf), "log.bag")

    def ros2_specific(self, tag: str, src: Path) -> None:
        files = sorted(p for p in src.iterdir() if p.is_file())
        storage = next(p for p in files if p.suffix in (".db3", ".mcap"))
        meta = (src / "metadata.yaml").read_text()

        def copy_bag(name: str) -> Path:
            d = self._dir(name) / src.name
            shutil.copytree(src, d)
            return d

        data = storage.read_bytes()
        cuts = [len(data) // 8 * k for k in range(1, 8)]
        for off in _spread(cuts, self._n(7, 2)):
            d = copy_bag(f"{tag}-storage-cut-{off}")
            (d / storage.name).write_bytes(data[:off])
            self.add(d.parent.name, "ros2bag", d)
        for k in range(self._n(6, 1)):
            d = copy_bag(f"{tag}-storage-flip-{k}")
            buf = bytearray(data)
            pos = self.rng.randrange(len(buf))
            buf[pos] ^= 0xFF
            (d / storage.name).write_bytes(bytes(buf))
            self.add(d.parent.name, "ros2bag", d)
        broken_meta = {
            "empty": "",
            "not-yaml": "{{{ not: [yaml",
            "list": "- 1\n- 2\n",
            "version-99": meta.replace("version:", "version: 99 #", 1),
            "no-files": "\n".join(line for line in meta.splitlines() if storage.name not in line),
            "deep": "a: " + "[" * 5000 + "]" * 5000 + "\n",
            "binary": "\x00\x01\x02\xff",
            "other-storage": meta.replace(storage.name, "missing" + storage.suffix),
        }
        for label, text in broken_meta.items():
            if self.quick and label not in ("empty", "deep", "no-files"):
                continue
            d = copy_bag(f"{tag}-metadata-{label}")
            (d / "metadata.yaml").write_bytes(text.encode("utf-8", "surrogateescape"))
            self.add(d.parent.name, "ros2bag", d)
        d = copy_bag(f"{tag}-storage-missing")
        (d / storage.name).unlink()
        self.add(d.parent.name, "ros2bag", d)
        if hasattr(os, "mkfifo"):
            d = copy_bag(f"{tag}-storage-is-fifo")
            (d / storage.name).unlink()
            os.mkfifo(d / storage.name)
            self.add(d.parent.name, "special", d)

    # tables
    def csv_specific(self, src: Path) -> None:
        text = src.read_text()
        lines = text.splitlines(keepends=True)
        header, rows = lines[0], lines[1:]
        meta = src.with_name(src.stem + ".meta.json")
        grid = src.with_name(src.stem + ".testgrid.parquet")

        def csv_case(
            name: str,
            body: str,
            kind: str = "csv",
            sidecar: str | None = None,
            filename: str = "log.csv",
            lost: bool = False,
        ) -> Path:
            d = self._dir(name)
            p = d / filename
            p.write_text(body, encoding="utf-8")
            extra: list[Path] = []
            if meta.exists() and sidecar != "none":
                m = d / (Path(filename).stem + ".meta.json")
                m.write_text(sidecar if sidecar is not None else meta.read_text())
                extra.append(m)
            if grid.exists():
                g = d / (Path(filename).stem + ".testgrid.parquet")
                shutil.copy(grid, g)
                extra.append(g)
            self.add(name, kind, p, (), tuple(extra), expect_warning=lost)
            return p

        n = len(rows)
        for frac in [0.0, 0.01, 0.25, 0.5, 0.75, 0.99][: self._n(6, 2)]:
            k = int(n * frac)
            csv_case(f"csv-cut-rows-{k}", header + "".join(rows[:k]), lost=True)
        for frac in [0.3, 0.6][: self._n(2, 1)]:
            k = int(n * frac)
            cut = rows[k][: len(rows[k]) // 2]
            csv_case(f"csv-cut-mid-row-{k}", header + "".join(rows[:k]) + cut, lost=True)
        csv_case("csv-header-only", header)
        csv_case("csv-one-row", header + rows[0])
        csv_case("csv-empty", "")
        cols = header.strip().split(",")
        for i, col in enumerate(cols):
            if self.quick and col not in ("x", "action"):
                continue
            keep = [j for j in range(len(cols)) if j != i]
            body = (
                ",".join(cols[j] for j in keep)
                + "\n"
                + "".join(",".join(r.rstrip("\n").split(",")[j] for j in keep) + "\n" for r in rows)
            )
            csv_case(f"csv-no-column-{col}", body)
        bad_values = {
            "nan": "nan",
            "inf": "inf",
            "neg-inf": "-inf",
            "huge": "1e308",
            "text": "abc",
            "empty": "",
            "overflow": "1e400",
        }
        for col in ("t", "x", "y", "yaw"):
            if col not in cols:
                continue
            ci = cols.index(col)
            for label, value in bad_values.items():
                if self.quick and label not in ("nan", "text"):
                    continue
                picked = set(self.rng.sample(range(n), min(48, n)))
                body = header + "".join(
                    (
                        ",".join(
                            value if j == ci else f for j, f in enumerate(r.rstrip("\n").split(","))
                        )
                        + "\n"
                    )
                    if k in picked
                    else r
                    for k, r in enumerate(rows)
                )
                csv_case(f"csv-{col}-{label}", body)
        if "t" in cols:
            ci = cols.index("t")
            for label, value in {
                "1e30": "1e30",
                "neg-1e30": "-1e30",
                "past-int64-ns": "9.3e9",
                "negative": "-5",
            }.items():
                if self.quick and label != "1e30":
                    continue
                body = (
                    header
                    + "".join(
                        ",".join(
                            value if j == ci else f for j, f in enumerate(r.rstrip("\n").split(","))
                        )
                        + "\n"
                        for r in rows[:50]
                    )
                    + "".join(rows[50:])
                )
                csv_case(f"csv-stamps-{label}", body)
        if "object" in cols:
            oi = cols.index("object")
            first_box = next(r.split(",")[oi] for r in rows if r.split(",")[oi] != "robot")
            names = {
                "robot-twice": "robot",
                "ansi": "\x1b[31mred\x1b[0m",
                "newline": '"line\nbreak"',
                "nul": "nul\x00name",
                "non-ascii": "kiste_ä_箱",
                "long": "x" * 100_000,
                "empty": "",
            }
            for label, new in names.items():
                if self.quick and label not in ("robot-twice", "ansi", "non-ascii"):
                    continue
                body = header + "".join(
                    ",".join(
                        new if (j == oi and f == first_box) else f
                        for j, f in enumerate(r.rstrip("\n").split(","))
                    )
                    + "\n"
                    for r in rows
                )
                csv_case(f"csv-object-{label}", body)
        csv_case("csv-semicolons", text.replace(",", ";"))
        csv_case(
            "csv-latin1",
            header + "".join(rows[:200]).replace("box1", "caf\xe9"),
            filename="log.csv",
        )
        d = self._dir("csv-latin1-bytes")
        p = d / "log.csv"
        p.write_bytes((header + "".join(rows[:200])).replace("box1", "caf\xe9").encode("latin-1"))
        self.add("csv-latin1-bytes", "csv", p)
        # sidecars
        if meta.exists():
            sidecars = {
                "list": "[1, 2, 3]",
                "number": "42",
                "deep": "[" * 100_000 + "]" * 100_000,
                "not-json": "{not json",
                "behaviours-list": json.dumps({"behaviours": [1, 2]}),
                "behaviours-nested": json.dumps({"behaviours": {"box1": {"a": 1}}}),
                "actions-huge": json.dumps({"actions": 10**30}),
                "empty": "",
            }
            for label, body in sidecars.items():
                if self.quick and label not in ("deep", "list"):
                    continue
                csv_case(f"sidecar-meta-{label}", text, kind="sidecar", sidecar=body)

    def parquet_specific(self, src: Path) -> None:
        table = pq.read_table(src)
        siblings = sorted(src.parent.glob(src.stem + ".*.parquet"))
        meta = dict(table.schema.metadata or {})

        def pq_case(
            name: str, tbl: pa.Table, kind: str = "parquet", with_siblings: bool = True
        ) -> Path:
            d = self._dir(name)
            p = d / "log.parquet"
            pq.write_table(tbl, p)
            extra = []
            if with_siblings:
                for s in siblings:
                    t = d / ("log" + s.name[len(src.stem) :])
                    shutil.copy(s, t)
                    extra.append(t)
            self.add(name, kind, p, (), tuple(extra))
            return p

        for key in list(meta):
            for label, value in {
                "list": b"[1, 2]",
                "number": b"7",
                "deep": b"[" * 50_000 + b"]" * 50_000,
                "garbage": b"\xff\xfe",
            }.items():
                if self.quick and label not in ("list", "deep"):
                    continue
                pq_case(
                    f"parquet-meta-{key.decode(errors='replace')}-{label}",
                    table.replace_schema_metadata({**meta, key: value}),
                    "sidecar",
                )
            try:
                parsed = json.loads(meta[key])
            except (ValueError, UnicodeDecodeError):
                parsed = None
            if isinstance(parsed, dict):
                for label, target in {
                    "dotdot": "../x/poses.parquet",
                    "absolute": "/etc/passwd",
                    "missing": "nope.parquet",
                }.items():
                    changed = {
                        k: (target if isinstance(v, str) and v.endswith(".parquet") else v)
                        for k, v in parsed.items()
                    }
                    for k, v in parsed.items():
                        if isinstance(v, dict):
                            changed[k] = {
                                kk: (
                                    target
                                    if isinstance(vv, str) and vv.endswith(".parquet")
                                    else vv
                                )
                                for kk, vv in v.items()
                            }
                    if changed != parsed:
                        pq_case(
                            f"parquet-meta-path-{label}",
                            table.replace_schema_metadata(
                                {**meta, key: json.dumps(changed).encode()}
                            ),
                            "sidecar",
                        )
        for col in table.column_names:
            if self.quick and col not in ("dist", "object"):
                continue
            pq_case(f"parquet-no-column-{col}", table.drop([col]))
        for col in ("dist", "ang"):
            if col in table.column_names:
                values = table.column(col).to_pylist()
                for label, v in {"nan": float("nan"), "inf": float("inf"), "huge": 1e308}.items():
                    bad = [v if i % 7 == 0 else x for i, x in enumerate(values)]
                    pq_case(
                        f"parquet-{col}-{label}",
                        table.set_column(
                            table.column_names.index(col), col, pa.array(bad, pa.float64())
                        ),
                    )
                pq_case(
                    f"parquet-{col}-as-text",
                    table.set_column(
                        table.column_names.index(col), col, pa.array([str(x) for x in values])
                    ),
                )
        if "object" in table.column_names:
            objs = table.column("object").to_pylist()
            first = next(o for o in objs if o != "robot")
            pq_case(
                "parquet-object-robot",
                table.set_column(
                    table.column_names.index("object"),
                    "object",
                    pa.array(["robot" if o == first else o for o in objs]),
                ),
            )
        pq_case("parquet-no-rows", table.slice(0, 0))
        pq_case("parquet-one-row", table.slice(0, 1))
        pq_case("parquet-no-siblings", table, with_siblings=False)
        for s in siblings[: self._n(len(siblings), 1)]:
            d = self._dir(f"parquet-sibling-{s.name[len(src.stem) + 1 :]}-empty-columns")
            p = d / "log.parquet"
            pq.write_table(table, p)
            extra = []
            for other in siblings:
                t = d / ("log" + other.name[len(src.stem) :])
                if other == s:
                    pq.write_table(pa.table({"unrelated": [1, 2, 3]}), t)
                else:
                    shutil.copy(other, t)
                extra.append(t)
            self.add(d.name, "sidecar", p, (), tuple(extra))
        data = src.read_bytes()
        for off in _spread([len(data) // 10 * k for k in range(1, 10)], self._n(5, 2)):
            self.bytes_case(f"parquet-cut-{off}", "parquet", data[:off], "log.parquet")
        for k in range(self._n(6, 1)):
            buf = bytearray(data)
            pos = self.rng.randrange(4, len(buf) - 4)
            buf[pos] ^= 0xFF
            self.bytes_case(f"parquet-flip-{k}-at-{pos}", "parquet", bytes(buf), "log.parquet")

    # option files (with a valid log)
    def option_files(self, log: Path) -> None:
        def with_file(name: str, kind: str, option: str, filename: str, body: bytes | str) -> None:
            d = self._dir(name)
            f = d / filename
            f.write_bytes(
                body if isinstance(body, bytes) else body.encode("utf-8", "surrogateescape")
            )
            commands = (
                ("inspect", "convert")
                if option == "--behaviours"
                else ("inspect", "analyze", "convert")
            )
            self.add(name, kind, log, (option, str(f)), (f,), commands=commands)

        mappings = {
            "deep": "a = " + "[" * 100_000 + "]" * 100_000,
            "deep-tables": "".join(f"[{'.'.join(['t'] * k)}]\n" for k in range(1, 2000)),
            "max-age-inf": "max_age = inf",
            "max-age-nan": "max_age = nan",
            "max-age-1e300": "max_age = 1e300",
            "max-age-negative": "max_age = -1",
            "max-age-text": 'max_age = "soon"',
            "step-period-inf": 'cmd_vel_topic = "/robot/cmd_vel"\nstep_period = inf',
            "step-period-zero": 'cmd_vel_topic = "/robot/cmd_vel"\nstep_period = 0',
            "step-period-1e-300": 'cmd_vel_topic = "/robot/cmd_vel"\nstep_period = 1e-300',
            "dead-band-nan": 'cmd_vel_topic = "/robot/cmd_vel"\ndead_band = nan',
            "huge-value": 'robot_topic = "' + "x" * 10_000_000 + '"',
            "unknown-key": "no_such_key = 1\nalso_not = 2",
            "wrong-types": 'robot_topic = 5\nobjects = "not a list"\nmax_age = [1]',
            "rename-onto-robot": '[renames]\nbox1 = "robot"',
            "rename-collision": '[renames]\nbox1 = "box2"',
            "bad-glob": 'objects = ["/[unclosed"]',
            "malformed": "robot_topic = ",
            "binary": b"\x00\xff\xfe garbage",
            "not-utf8": b'robot_topic = "\xff\xfe"',
            "empty": "",
            "stamp-bogus": 'stamp = "sundial"',
        }
        for label, body in mappings.items():
            if self.quick and label not in (
                "deep",
                "max-age-inf",
                "huge-value",
                "rename-onto-robot",
                "wrong-types",
                "step-period-1e-300",
            ):
                continue
            with_file(f"mapping-{label}", "mapping", "--map", "map.toml", body)
        behaviours = {
            ("json-deep", "b.json"): "[" * 100_000 + "]" * 100_000,
            ("json-list", "b.json"): "[1, 2]",
            ("json-nested", "b.json"): json.dumps({"box1": {"x": 1}}),
            ("toml-deep", "b.toml"): "a = " + "[" * 100_000 + "]" * 100_000,
            ("toml-numbers", "b.toml"): "box1 = 5",
            ("csv-no-columns", "b.csv"): "just,noise\n1,2\n",
            ("csv-unknown-objects", "b.csv"): "object,behaviour\nghost1,static\nghost2,moving\n",
            ("csv-robot", "b.csv"): "object,behaviour\nrobot,static\n",
            ("unknown-extension", "b.xml"): "<b/>",
            ("empty", "b.json"): "",
        }
        for (label, filename), body in behaviours.items():
            if self.quick and label not in ("json-deep", "csv-unknown-objects"):
                continue
            with_file(f"behaviours-{label}", "behaviours", "--behaviours", filename, body)

    def test_sets(self, log: Path, grid: Path | None) -> None:
        def with_test(name: str, filename: str, writer: Callable[[Path], None]) -> None:
            d = self._dir(name)
            f = d / filename
            writer(f)
            self.add(name, "testset", log, ("--test", str(f)), (f,), commands=("analyze",))

        def csv_text(text: str) -> Callable[[Path], None]:
            return lambda f: f.write_text(text)

        with_test("testset-no-label", "t.csv", csv_text("dist,ang,action\n1.0,10,left\n"))
        with_test(
            "testset-labels-xy",
            "t.csv",
            csv_text("dist,ang,action,label\n1.0,10,left,x\n0.5,-20,right,y\n"),
        )
        with_test("testset-empty", "t.csv", csv_text("dist,ang,action,label\n"))
        with_test(
            "testset-nan-dist",
            "t.csv",
            csv_text("dist,ang,action,label\nnan,10,left,+\n1.0,5,right,-\n"),
        )
        with_test("testset-bad-action", "t.csv", csv_text("dist,ang,action,label\n1.0,10,jump,+\n"))
        with_test("testset-missing-file", "t.csv", lambda f: None)
        if grid is not None and not self.quick:
            t = pq.read_table(grid)
            with_test(
                "testset-parquet-no-label",
                "t.parquet",
                lambda f: pq.write_table(t.drop(["label"]), f),
            )
            with_test(
                "testset-parquet-flip",
                "t.parquet",
                lambda f: f.write_bytes(grid.read_bytes()[:-20] + bytes(20)),
            )

    def special(self, log: Path) -> None:
        d = self._dir("special-fifo")
        if hasattr(os, "mkfifo"):
            os.mkfifo(d / "log.mcap")
            self.add("special-fifo", "special", d / "log.mcap")
        d = self._dir("special-missing")
        self.add("special-missing", "special", d / "nothing.mcap")
        d = self._dir("special-empty-dir")
        self.add("special-empty-dir", "special", d)
        d = self._dir("special-empty-file")
        (d / "log.mcap").write_bytes(b"")
        self.add("special-empty-file", "special", d / "log.mcap")
        d = self._dir("special-symlink-loop")
        (d / "a.mcap").symlink_to(d / "b.mcap")
        (d / "b.mcap").symlink_to(d / "a.mcap")
        self.add("special-symlink-loop", "special", d / "a.mcap")
        d = self._dir("special-dev-zero")
        (d / "log.mcap").symlink_to("/dev/zero")
        self.add("special-dev-zero", "special", d / "log.mcap")
        d = self._dir("special-random-bytes")
        (d / "log.mcap").write_bytes(self.rng.randbytes(4096))
        self.add("special-random-bytes", "special", d / "log.mcap")
        for label, fname in {
            "newline": "bad\nname.mcap",
            "ansi": "\x1b[31mred\x1b[0m.mcap",
            "non-ascii": "läuft_日本.mcap",
        }.items():
            d = self._dir(f"special-name-{label}")
            p = d / fname
            shutil.copy(log, p)
            self.add(f"special-name-{label}", "special", p)
        d = self._dir("special-unreadable-mode")
        p = d / "log.mcap"
        shutil.copy(log, p)
        p.chmod(0)
        self.add("special-unreadable-mode", "special", p)

    def scale(self) -> None:
        """Many objects: poses and observations tables (slow inputs, not broken ones)."""
        steps = 12
        for label, n_obj in {"300": 300, "2000": 2000}.items():
            if self.quick and label != "300":
                continue
            d = self._dir(f"scale-observations-{label}-objects")
            p = d / "log.csv"
            rng = random.Random(n_obj)
            lines = ["step,object,dist,ang,action"]
            acts = [rng.choice(["left", "straight", "right"]) for _ in range(steps)]
            for t in range(steps):
                for k in range(n_obj):
                    lines.append(
                        f"{t},obj{k},{rng.uniform(0.1, 2):.4f},{rng.uniform(-179, 179):.3f},{acts[t]}"
                    )
            p.write_text("\n".join(lines) + "\n")
            self.add(d.name, "scale", p)
        if not self.quick:
            d = self._dir("scale-poses-100000-objects")
            p = d / "log.csv"
            lines = [
                "t,object,x,y,yaw,action,interrupted",
                "0,robot,0,0,0,left,False",
                "1,robot,0.1,0,0,left,False",
            ]
            lines += [
                f"0.5,o{k},{(k % 1000) / 600:.4f},{(k // 1000) / 60:.4f},0,,"
                for k in range(100_000)
            ]
            p.write_text("\n".join(lines) + "\n")
            self.add(d.name, "scale", p)

    def regressions(self) -> None:
        """Issue 21's damaged inputs, each once a traceback, hang, silent exit or
        multi-line error (named ``regress-...``; ``make test`` runs them all)."""
        s = self.sources
        if s.parquet is not None:
            d = self._dir("regress-parquet-simgen-poses-no-yaw")
            for f in sorted(s.parquet.parent.glob(s.parquet.stem + ".*")):
                shutil.copy(f, d / f.name)
            poses = d / f"{s.parquet.stem}.poses.parquet"
            pq.write_table(pq.read_table(poses).drop(["yaw"]), poses)
            files = tuple(sorted(p for p in d.iterdir() if p.name != s.parquet.name))
            self.add(d.name, "parquet", d / s.parquet.name, (), files)
        if s.csv is not None:
            lines = s.csv.read_text().splitlines()
            header = lines[0].split(",")
            body = [lines[0]]
            for line in lines[1:]:
                row = line.split(",")
                if row[header.index("action")] == "":
                    row[header.index("interrupted")] = "maybe"
                body.append(",".join(row))
            d = self._dir("regress-csv-interrupted-maybe")
            (d / "log.csv").write_text("\n".join(body) + "\n")
            self.add(d.name, "csv", d / "log.csv")
        if s.ros1bag is not None:
            self.bytes_case(
                "regress-bag-index-points-at-another-connection",
                "ros1bag",
                ros1_index_swapped(s.ros1bag.read_bytes()),
                "log.bag",
            )
            pose = "geometry_msgs/msg/PoseStamped"
            for label, msgdef, md5 in (
                ("garbage", "garbage ### not a definition\n", None),
                ("other-layout", "float64 x\nfloat64 y\n", None),
                ("wrong-md5", "", "0123456789abcdef0123456789abcdef"),
            ):
                d = self._dir(f"regress-bag-posestamped-definition-{label}")
                full = d / "full.bag"
                ros1_redefined(s.ros1bag, full, pose, msgdef, md5)
                self.add(d.name, "ros1bag", full)
                # cut short: read by the recovery reader, which checks the definition too
                cut = self._dir(f"regress-bag-cut-posestamped-definition-{label}") / "log.bag"
                data = full.read_bytes()
                cut.write_bytes(data[: len(data) * 2 // 3])
                self.add(cut.parent.name, "ros1bag", cut, expect_warning=True)
        # a schema line without a field name: mcap_ros2's parser printed "Error with: ..."
        d = self._dir("regress-mcap-schema-field-without-name")
        mcap_schema_edited(
            s.mcap_cdr,
            d / "log.mcap",
            lambda name, text: text.replace(b"float64 x", b"float64_x", 1),
        )
        self.add(d.name, "mcap", d / "log.mcap")
        # a log's own test set that cannot be used: a warning (inspect, convert), an
        # error in analyze, which evaluates on it
        if s.csv is not None:
            grid_path = s.csv.with_name(s.csv.stem + ".testgrid.parquet")
            meta = s.csv.with_name(s.csv.stem + ".meta.json")
            if grid_path.exists():
                for label, bad in unusable_test_sets(pd.read_parquet(grid_path)).items():
                    d = self._dir(f"regress-testgrid-sidecar-{label}")
                    shutil.copy(s.csv, d / "log.csv")
                    extra = [d / "log.testgrid.parquet"]
                    bad.to_parquet(extra[0])
                    if meta.exists():
                        shutil.copy(meta, d / "log.meta.json")
                        extra.append(d / "log.meta.json")
                    self.add(d.name, "testset", d / "log.csv", (), tuple(extra), True)
        grid = _attachment(s.mcap_cdr, "testgrid.parquet")
        if grid is not None:
            for label, bad in unusable_test_sets(pd.read_parquet(io.BytesIO(grid))).items():
                if self.quick and label != "no-label":
                    continue
                d = self._dir(f"regress-testgrid-attachment-{label}")
                buf = io.BytesIO()
                bad.to_parquet(buf)
                mcap_attachment_replaced(
                    s.mcap_cdr, d / "log.mcap", "testgrid.parquet", buf.getvalue()
                )
                self.add(d.name, "testset", d / "log.mcap", expect_warning=True)
        if s.mcap_json is not None and not self.quick:
            # 1,000 more objects of one message each: ERM recorded every pair of them
            self.rewritten_mcap(
                "regress-mcap-1000-extra-object-channels",
                s.mcap_json,
                extra_channels=1000,
                extra_topic="/objects/extra{k}/pose",
            )
        d = self._dir("regress-observations-100000-objects")
        rng = random.Random(100_000)
        rows = ["step,object,dist,ang,action"]
        rows += [
            f"{k % 12},o{k},{rng.uniform(0.1, 2):.4f},{rng.uniform(-179, 179):.3f},left"
            for k in range(100_000)
        ]
        (d / "log.csv").write_text("\n".join(rows) + "\n")
        self.add(d.name, "scale", d / "log.csv")

    def build_damage_only(self) -> list[Case]:
        """Only the damaged-log cases (for a second source, e.g. a fresh simgen run)."""
        s = self.sources
        self.mcap_specific(s.mcap_cdr)
        if s.ros1bag is not None:
            self.ros1_specific(s.ros1bag)
        if s.csv is not None:
            self.csv_specific(s.csv)
        return self.cases

    def build(self) -> list[Case]:
        s = self.sources
        self.mcap_specific(s.mcap_cdr)
        if s.mcap_json is not None:
            self.json_mcap_specific(s.mcap_json)
        if s.ros1bag is not None:
            self.ros1_specific(s.ros1bag)
        if s.ros2bag_sqlite is not None:
            self.ros2_specific("ros2-sqlite", s.ros2bag_sqlite)
        if s.ros2bag_mcap is not None:
            self.ros2_specific("ros2-mcap", s.ros2bag_mcap)
        if s.csv is not None:
            self.csv_specific(s.csv)
        if s.parquet is not None:
            self.parquet_specific(s.parquet)
        self.option_files(s.mcap_cdr)
        grid = s.ros1bag.with_name(s.ros1bag.stem + ".testgrid.parquet") if s.ros1bag else None
        self.test_sets(s.mcap_cdr, grid if grid is not None and grid.exists() else None)
        self.special(s.mcap_cdr)
        self.scale()
        self.regressions()
        return self.cases


def _attachment(path: Path, name: str) -> bytes | None:
    from mcap.reader import make_reader

    with path.open("rb") as f:
        for rec in make_reader(f).iter_attachments():
            if rec.name == name:
                return bytes(rec.data)
    return None


def build_corpus(
    root: Path, sources: Sources, seed: int = 0, quick: bool = False, fresh: Sources | None = None
) -> list[Case]:
    """Write the corpus into ``root`` (created, must not exist) and return its cases.

    ``fresh``: a second set of logs (a new simgen run) whose damaged copies are added
    under names starting ``fresh-``.
    """
    root.mkdir(parents=True)
    cases = CorpusBuilder(root, sources, seed, quick).build()
    if fresh is not None:
        cases += CorpusBuilder(root, fresh, seed + 1, quick, prefix="fresh-").build_damage_only()
    return cases


def fresh_sources(folder: Path, seed: int = 11) -> Sources:
    """A new simgen run (2B, 12 actions) as MCAP, ROS 1 bag and CSV in ``folder``."""
    import subprocess
    import sys

    folder.mkdir(parents=True, exist_ok=True)
    paths = {
        "mcap": folder / "fresh.mcap",
        "bag": folder / "fresh.bag",
        "csv": folder / "fresh.csv",
    }
    for path in paths.values():
        subprocess.run(
            [
                sys.executable,
                "-c",
                "from simgen.cli import main; main()",
                "--scenario",
                "2B",
                "--actions",
                "12",
                "--seed",
                str(seed),
                "-o",
                str(path),
            ],
            check=True,
            capture_output=True,
        )
    return Sources(mcap_cdr=paths["mcap"], ros1bag=paths["bag"], csv=paths["csv"])


def snapshot(paths: tuple[Path, ...]) -> dict[str, tuple[int, int, bytes]]:
    """Size, mode and content digest of each input (special files by mode only)."""
    import hashlib

    out: dict[str, tuple[int, int, bytes]] = {}
    for p in paths:
        for f in _walk(p):
            try:
                st = f.lstat()
            except OSError:
                continue
            if stat.S_ISREG(st.st_mode):
                out[str(f)] = (st.st_size, st.st_mode, hashlib.sha256(f.read_bytes()).digest())
            else:
                out[str(f)] = (0, st.st_mode, b"")
    return out


def _walk(p: Path) -> Iterator[Path]:
    if p.is_dir() and not p.is_symlink():
        yield from sorted(p.rglob("*"))
    else:
        yield p
