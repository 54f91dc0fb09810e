"""Every MCAP layout the specification allows, written with the ``mcap`` library's own
Writer over its option matrix: chunked or not, compression none/lz4/zstd, each index type
(chunk, message, metadata, attachment) on and off, channels and schemas repeated in the
summary or not, statistics and summary offsets on and off.

The same small robot log (ROS 2 ``cdr``, rosbags' serialiser, simgen's topic names) is
written in each layout with a metadata record and a test-set attachment, and must give
the observations computed from ``synth``'s analytic trajectories, its metadata and test
set, a working ``inspect``, and the same messages through the bulk decoder's batches as
through the library path. Before file-order reading, a chunked file whose summary did not
repeat the channels was refused (``corrupt or truncated MCAP (KeyError: 1)``) or read as
having no pose topic, and its metadata and test set were lost without their indexes.
"""

from __future__ import annotations

import io
import itertools
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.reader import make_reader
from mcap.writer import CompressionType, IndexType
from mcap.writer import Writer as McapWriter
from mcap_ros2.decoder import DecoderFactory as Ros2DecoderFactory

from ermtrace.ingest import inspect, load
from ermtrace.ingest.readers.mcap import McapSource

from .synth import NS, OBJECTS, Msgs, Synth

CONTAINERS = (  # (use_chunking, compression)
    (False, CompressionType.NONE),
    (True, CompressionType.NONE),
    (True, CompressionType.LZ4),
    (True, CompressionType.ZSTD),
)
INDEXES = {
    "chunk": IndexType.CHUNK,
    "message": IndexType.MESSAGE,
    "metadata": IndexType.METADATA,
    "attachment": IndexType.ATTACHMENT,
}
SUMMARY = ("repeat_channels", "repeat_schemas", "use_statistics", "use_summary_offsets")
OPTIONS = (*INDEXES, *SUMMARY)
TEST_SET = pd.DataFrame(
    {
        "object": ["ball", "rover"],
        "dist": [1.5, 0.5],
        "ang": [10.0, -20.0],
        "action": ["left", "right"],
        "label": ["+", "-"],
    }
)  # a usable test set: one lacking columns is warned about (unusable_test_set)
SYNTH = Synth(seed=11, seconds=3)


def writer_options(container: int, flags: dict[str, bool]) -> dict[str, Any]:
    chunked, compression = CONTAINERS[container]
    index = IndexType.NONE
    for name, bit in INDEXES.items():
        if flags[name]:
            index |= bit
    return {
        "use_chunking": chunked,
        "compression": compression,
        "chunk_size": 2048,  # several chunks, each holding several channels
        "index_types": index,
        **{k: flags[k] for k in SUMMARY},
    }


def covering_layouts() -> list[tuple[int, dict[str, bool]]]:
    """32 layouts: the whole product of the five options that steer how a reader finds
    the messages (chunk and message indexes, repeated channels and schemas, statistics),
    and the other three options and the container as sums of them (a 2^(8-3) fractional
    factorial), so every pair of options and every container meets each combination of
    two of the options. :func:`test_every_layout` writes the whole product."""
    out = []
    for bits in itertools.product((True, False), repeat=5):
        b = dict(
            zip(
                ("chunk", "message", "repeat_channels", "repeat_schemas", "use_statistics"),
                bits,
                strict=True,
            )
        )
        b["use_summary_offsets"] = bits[0] ^ bits[1] ^ bits[2]
        b["metadata"] = bits[0] ^ bits[1] ^ bits[3]
        b["attachment"] = bits[0] ^ bits[2] ^ bits[3] ^ bits[4]
        out.append((2 * (bits[1] ^ bits[3]) + (bits[2] ^ bits[4]), b))
    return out


def write_log(path: Path, s: Synth, **options: Any) -> None:
    """simgen's names in ROS 2 ``cdr``: PoseStamped on /robot/pose and
    /objects/<name>/pose, String on /robot/action, in time order; a metadata record and a
    ``testgrid.csv`` attachment at the end, as recorders write them."""
    m = Msgs(ros1=False)
    with path.open("wb") as f:
        w = McapWriter(f, **options)
        w.start(profile="ros2", library="test")
        sid = {}
        for typ in ("geometry_msgs/msg/PoseStamped", "std_msgs/msg/String"):
            text, _ = m.store.generate_msgdef(typ, ros_version=2)
            sid[typ] = w.register_schema(typ, "ros2msg", text.encode())
        cid = {
            body: w.register_channel(
                "/robot/pose" if body == "robot" else f"/objects/{body}/pose",
                "cdr",
                sid["geometry_msgs/msg/PoseStamped"],
            )
            for body in ("robot", *OBJECTS)
        }
        act = w.register_channel("/robot/action", "cdr", sid["std_msgs/msg/String"])
        starts = dict(s.actions)
        for t in s.sample_ns.tolist():
            for body, ch in cid.items():
                msg = m.pose_stamped(t, *s.pose(body, t))
                w.add_message(ch, t, m.ser(msg, "geometry_msgs/msg/PoseStamped"), t)
            if t in starts:
                w.add_message(act, t, m.ser(m.string(starts[t]), "std_msgs/msg/String"), t)
        w.add_metadata("lab", {"operator": "ada", "run": "3"})
        grid = io.BytesIO()
        TEST_SET.to_csv(grid, index=False)
        w.add_attachment(0, 0, "testgrid.csv", "text/csv", grid.getvalue())
        w.finish()


def _fields(msg: Any) -> tuple[Any, ...]:
    if hasattr(msg, "pose"):
        p, q = msg.pose.position, msg.pose.orientation
        return (msg.header.stamp.sec, msg.header.stamp.nanosec, p.x, p.y, q.z, q.w)
    return (msg.data,)


def check_layout(path: Path, options: dict[str, Any]) -> None:
    s, want = SYNTH, SYNTH.expected()
    write_log(path, s, **options)
    result = load(path)
    got = result.observations
    assert got["step"].tolist() == want["step"].tolist(), options
    assert got["object"].tolist() == want["object"].tolist(), options
    np.testing.assert_allclose(got["dist"], want["dist"], rtol=0, atol=1e-9, err_msg=str(options))
    np.testing.assert_allclose(got["ang"], want["ang"], rtol=0, atol=1e-9, err_msg=str(options))
    assert got["action"].tolist() == want["action"].tolist(), options
    assert result.metadata == {"operator": "ada", "run": 3}, options
    assert result.test_set is not None, options
    pd.testing.assert_frame_equal(result.test_set, TEST_SET)
    assert result.warnings == [], options  # a valid layout is no damage
    counts = {t.topic: t.count for t in result.topics}
    assert counts["/robot/pose"] == len(s.sample_ns) and counts["/robot/action"] == s.seconds

    seen = inspect(path)
    assert seen.problems == [], options
    assert seen.result is not None and len(seen.result.observations) == len(want)

    # the bulk decoder's batches and the library path deliver the same messages
    topics = sorted(counts)
    with McapSource(path) as src:
        library = [(t, ns, _fields(msg)) for t, _, ns, msg in src.messages(topics)]
        rows = []
        for batch in src.batches(topics):
            for i, msg in enumerate(batch.decoded()):
                rows.append((int(batch.log_ns[i]), int(batch.order[i]), batch.topic, _fields(msg)))
    bulk = [(t, ns, f) for ns, _, t, f in sorted(rows, key=lambda r: (r[0], r[1]))]
    assert bulk == library, options
    assert len(library) == sum(counts.values())


@pytest.mark.parametrize(("container", "flags"), covering_layouts())
def test_layout(tmp_path: Path, container: int, flags: dict[str, bool]) -> None:
    check_layout(tmp_path / "log.mcap", writer_options(container, flags))


def test_covering_layouts_pair_every_two_options() -> None:
    layouts = covering_layouts()
    for a, b in itertools.combinations(OPTIONS, 2):
        assert {(f[a], f[b]) for _, f in layouts} == set(itertools.product((True, False), repeat=2))
    for c in range(len(CONTAINERS)):
        for a in OPTIONS:
            assert {f[a] for k, f in layouts if k == c} == {True, False}


@pytest.mark.long
def test_every_layout(tmp_path: Path) -> None:
    """The whole product: 4 containers x 2^8 options (1,024 files)."""
    for container in range(len(CONTAINERS)):
        for bits in itertools.product((True, False), repeat=len(OPTIONS)):
            flags = dict(zip(OPTIONS, bits, strict=True))
            check_layout(tmp_path / "log.mcap", writer_options(container, flags))


def test_time_order_restored_in_file_order_reads(tmp_path: Path) -> None:
    """A layout read in file order (no chunk index) whose recording times go back within
    the file still gives the messages in log-time order, as the indexed read does."""
    path = tmp_path / "back.mcap"
    m = Msgs(ros1=False)
    text, _ = m.store.generate_msgdef("std_msgs/msg/String", ros_version=2)
    for index, repeat in ((IndexType.NONE, False), (IndexType.ALL, True)):
        with path.open("wb") as f:
            w = McapWriter(f, index_types=index, repeat_channels=repeat, chunk_size=64)
            w.start()
            ch = w.register_channel(
                "/a", "cdr", w.register_schema("std_msgs/msg/String", "ros2msg", text.encode())
            )
            for k, t in enumerate((3, 1, 2, 1, 0)):
                w.add_message(ch, t * NS, m.ser(m.string(f"m{k}"), "std_msgs/msg/String"), t * NS)
            w.finish()
        with McapSource(path) as src:
            got = [(ns // NS, msg.data) for _, _, ns, msg in src.messages(["/a"])]
        assert got == [(0, "m4"), (1, "m1"), (1, "m3"), (2, "m2"), (3, "m0")], index


@pytest.fixture
def padded_records(monkeypatch: pytest.MonkeyPatch) -> None:
    """The Writer pads every record but messages (whose data runs to the record's end) and
    the footer (found at a fixed distance from the end) with 5 bytes after its fields, as
    the specification allows and its conformance suite's ``pad`` variants do; the offsets
    the Writer records (chunk and message indexes, summary offsets) include the padding."""
    orig = RecordBuilder.finish_record

    def finish_record(self: RecordBuilder) -> None:
        opcode = self._buffer.getvalue()[self._record_start_offset]
        if opcode not in (Opcode.MESSAGE, Opcode.FOOTER):
            self._buffer.write(b"\x00\xff\x00\xff\x00")
        orig(self)

    monkeypatch.setattr(RecordBuilder, "finish_record", finish_record)


@pytest.mark.parametrize(
    "options",
    [
        {"compression": CompressionType.NONE},  # every index: the indexed read
        {"compression": CompressionType.ZSTD, "repeat_channels": False},  # file order
        {"use_chunking": False, "use_statistics": False},
    ],
)
def test_padded_records(tmp_path: Path, padded_records: None, options: dict[str, Any]) -> None:
    path = tmp_path / "pad.mcap"
    check_layout(path, {"chunk_size": 2048, **options})
    data = path.read_bytes()
    assert b"\x00\xff\x00\xff\x00" in data  # the padding is there (in chunks, uncompressed)


@pytest.mark.parametrize("repeat_channels", [True, False])
def test_messages_in_the_library_merge_order(tmp_path: Path, repeat_channels: bool) -> None:
    """Recording times jumping back and forth across many chunks (overlapping time ranges,
    ties on two topics): the order of (log time, position in the file), which is the
    library's time-ordered merge, whether the chunks are merged as they are read
    (indexed) or the file is read in file order and sorted."""
    path = tmp_path / "shuffled.mcap"
    m = Msgs(ros1=False)
    text, _ = m.store.generate_msgdef("std_msgs/msg/String", ros_version=2)
    rng = np.random.default_rng(3)
    written = []
    with path.open("wb") as f:
        w = McapWriter(f, chunk_size=300, repeat_channels=repeat_channels)
        w.start()
        sid = w.register_schema("std_msgs/msg/String", "ros2msg", text.encode())
        chans = {t: w.register_channel(t, "cdr", sid) for t in ("/a", "/b")}
        for k in range(400):
            topic, t = ("/a", "/b")[k % 2], int(rng.integers(0, 60)) * NS // 10
            w.add_message(chans[topic], t, m.ser(m.string(f"m{k}"), "std_msgs/msg/String"), t)
            written.append((topic, t, f"m{k}"))
        w.finish()
    want = sorted(written, key=lambda r: r[1])  # stable: ties in the order written
    with McapSource(path) as src:
        assert src.topics() and src._seekable == repeat_channels
        got = [(t, ns, msg.data) for t, _, ns, msg in src.messages(["/a", "/b"])]
    assert got == want
    if repeat_channels:  # the library's own merge agrees
        with path.open("rb") as f:
            reader = make_reader(f, decoder_factories=[Ros2DecoderFactory()])
            library = [
                (c.topic, msg.log_time, d.data)
                for _, c, msg, d in reader.iter_decoded_messages(log_time_order=True)
            ]
        assert library == want
