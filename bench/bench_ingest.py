"""Ingest speed and memory.

1. Speed: ``ermtrace.ingest.load`` (the whole ingest: checksum, decoding, cleaning,
   steps, observations, metadata and test set) of a simgen 4B8R log (seed 5, 100
   actions; 40 with ``--quick``) in every message format, against

   - the libraries' own read-and-decode loop over the topics ermtrace reads, in the
     same process: ``mcap`` ``iter_decoded_messages`` with ``mcap_ros2`` / ``mcap_ros1``
     decoder factories (``json.loads`` for json), ``rosbags`` ``AnyReader.messages`` +
     ``deserialize`` for bags;
   - the previous implementation (git tag ``bench-baseline``, checked out with ``git
     worktree`` and imported in a subprocess), when git and the tag are available; its
     observations must equal this code's exactly.

   Ratios above 1 mean ermtrace is faster. Best of several alternating runs (the
   machine is shared; expect noise in the seconds, less in the ratios).
2. Memory: max RSS of a fresh interpreter ingesting an MCAP (and a ROS 1 bag) with a
   large camera topic (``sensor_msgs/Image``, 640x640 mono8 at 15 Hz, about 1 GB; 8 MB
   with ``--quick``; ``ERMTRACE_BENCH_IMAGE_MB`` overrides) against the same log
   without it. Only the mapped topics are decoded, so the ratio should stay near 1.

Every log is generated in a temporary directory and deleted at the end.
Run: ``.venv/bin/python -m bench ingest [--quick]``.
"""

from __future__ import annotations

import json
import math
import os
import pickle
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd
from mcap.reader import make_reader
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter
from rosbags.highlevel import AnyReader
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import Writer as Writer2
from rosbags.typesys import Stores, get_typestore

REPO = Path(__file__).resolve().parents[1]
BASELINE_TAG = "bench-baseline"
NS = 1_000_000_000

# ---------------------------------------------------------------- the 4B8R log in every format

FORMATS = {  # name -> (file name, simgen format)
    "mcap cdr": ("4b8r.mcap", "mcap"),
    "mcap ros1": ("4b8r-ros1.mcap", None),  # re-encoded from the ROS 1 bag below
    "mcap json": ("4b8r-json.mcap", "mcap-json"),
    "ros1 bag": ("4b8r.bag", "rosbag1"),
    "ros2 bag sqlite3": ("4b8r-sqlite3", "rosbag2-sqlite3"),
    "ros2 bag mcap": ("4b8r-ros2mcap", "rosbag2-mcap"),
}


def write_logs(folder: Path, actions: int) -> dict[str, Path]:
    from simgen.run import simulate
    from simgen.scenarios import builtin
    from simgen.writers import write

    run = simulate(builtin("4B8R-s3"), actions=actions, seed=5)
    out = {}
    for name, (file, fmt) in FORMATS.items():
        if fmt is not None:
            out[name] = write(run, folder / file, fmt)
    out["mcap ros1"] = _ros1_mcap(out["ros1 bag"], folder / FORMATS["mcap ros1"][0])
    return dict(sorted(out.items(), key=lambda kv: list(FORMATS).index(kv[0])))


def _ros1_mcap(bag: Path, path: Path) -> Path:
    """The ROS 1 bag's messages, bytes unchanged, in an MCAP with ``ros1`` encoding."""
    with AnyReader([bag]) as r, path.open("wb") as f:
        w = McapWriter(f, compression=CompressionType.ZSTD)
        w.start()
        chans = {}
        for c in r.connections:
            sid = w.register_schema(
                c.msgtype.replace("/msg/", "/"), "ros1msg", c.msgdef.data.encode()
            )
            chans[c.id] = w.register_channel(c.topic, "ros1", sid)
        for c, t, raw in r.messages():
            w.add_message(chans[c.id], log_time=t, data=bytes(raw), publish_time=t)
        w.finish()
    return path


def mapped_topics(path: Path) -> list[str]:
    """The topics ermtrace reads for this log (what the bare loops decode too)."""
    from ermtrace.ingest import load

    r = load(path).resolved
    return [
        r["robot"],
        *r["objects"].values(),
        *r["tf_topics"],
        r["actions"].split()[0],
        *([r["bumper"]] if r["bumper"] else []),
    ]


def library_loop(path: Path, topics: list[str]) -> Callable[[], int]:
    """The library's own read + decode loop; returns the number of messages decoded."""
    if path.is_file() and path.read_bytes()[:5] == b"\x89MCAP":

        def run_mcap() -> int:
            from mcap_ros1.decoder import DecoderFactory as Ros1
            from mcap_ros2.decoder import DecoderFactory as Ros2

            n = 0
            with path.open("rb") as f:
                reader = make_reader(f, decoder_factories=[Ros2(), Ros1()])
                enc = {ch.message_encoding for ch in reader.get_summary().channels.values()}
                if "json" in enc:
                    for _, _, msg in reader.iter_messages(topics=topics):
                        json.loads(msg.data)
                        n += 1
                else:
                    for _ in reader.iter_decoded_messages(topics=topics):
                        n += 1
            return n

        return run_mcap

    def run_bag() -> int:
        n = 0
        with AnyReader([path]) as r:
            conns = [c for c in r.connections if c.topic in topics]
            for c, _, raw in r.messages(connections=conns):
                r.deserialize(raw, c.msgtype)
                n += 1
        return n

    return run_bag


def best_of(fns: list[Callable[[], object]], repeats: int) -> list[float]:
    """Best wall time of each function, run alternately so load on a shared machine hits all alike."""
    best = [math.inf] * len(fns)
    for _ in range(repeats):
        for i, fn in enumerate(fns):
            t0 = time.perf_counter()
            fn()
            best[i] = min(best[i], time.perf_counter() - t0)
    return best


# ---------------------------------------------------------------- the previous implementation

_BASELINE_CODE = """
import pickle, sys, time
from pathlib import Path
import ermtrace
from ermtrace.ingest import load
assert Path(ermtrace.__file__).resolve().is_relative_to(Path(sys.argv[1]).resolve()), ermtrace.__file__
repeats = int(sys.argv[2])
out = {}
for p in sys.argv[4:]:
    load(p)  # imports and first-use caches, as for the in-process runs
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        r = load(p)
        best = min(best, time.perf_counter() - t0)
    out[p] = (best, r.observations)
pickle.dump(out, open(sys.argv[3], "wb"))
"""


def baseline_times(
    folder: Path, logs: list[Path], repeats: int
) -> dict[str, tuple[float, pd.DataFrame]] | None:
    """Times and observations of ``load`` at tag ``bench-baseline``, or None if unavailable."""
    tree = folder / "baseline"
    try:
        subprocess.run(
            ["git", "-C", str(REPO), "worktree", "add", "--detach", str(tree), BASELINE_TAG],
            check=True,
            capture_output=True,
            text=True,
        )
    except (OSError, subprocess.CalledProcessError) as exc:
        print(
            f"   (previous implementation not measured: {getattr(exc, 'stderr', exc)!s}".strip()
            + ")"
        )
        return None
    try:
        result = folder / "baseline.pkl"
        env = {**os.environ, "PYTHONPATH": str(tree)}
        subprocess.run(
            [
                sys.executable,
                "-c",
                _BASELINE_CODE,
                str(tree),
                str(repeats),
                str(result),
                *map(str, logs),
            ],
            check=True,
            env=env,
            cwd=folder,
        )
        with result.open("rb") as f:
            return pickle.load(f)
    finally:
        subprocess.run(
            ["git", "-C", str(REPO), "worktree", "remove", "--force", str(tree)],
            capture_output=True,
        )
        shutil.rmtree(tree, ignore_errors=True)


def speed(folder: Path, quick: bool) -> None:
    from ermtrace.ingest import load

    actions = 40 if quick else 100
    repeats = 3 if quick else 5
    logs = write_logs(folder, actions)
    print(
        f"speed: simgen 4B8R-s3, seed 5, {actions} actions; best of {repeats}, alternating",
        flush=True,
    )
    base = baseline_times(folder, list(logs.values()), repeats)
    print(
        f"   {'format':<17} {'msgs':>6} {'ermtrace':>9} {'library':>9} {'ratio':>6}"
        + (f" {'previous':>9} {'ratio':>6}" if base else "")
    )
    ratios = []
    for name, path in logs.items():
        topics = mapped_topics(path)
        loop = library_loop(path, topics)
        n = loop()
        result: list[object] = []
        t_ing, t_lib = best_of(
            [lambda path=path, result=result: result.append(load(path)), loop], repeats
        )
        line = f"   {name:<17} {n:>6} {t_ing * 1e3:>7.0f}ms {t_lib * 1e3:>7.0f}ms {t_lib / t_ing:>5.1f}x"
        ratios.append(t_lib / t_ing)
        if base:
            t_old, obs_old = base[str(path)]
            pd.testing.assert_frame_equal(result[-1].observations, obs_old, check_exact=True)
            line += f" {t_old * 1e3:>7.0f}ms {t_old / t_ing:>5.1f}x"
        print(line, flush=True)
    print(
        f"   ermtrace against the library loop: {min(ratios):.1f}x to {max(ratios):.1f}x"
        + ("; observations identical to the previous implementation's" if base else "")
    )


# ---------------------------------------------------------------- memory with a camera topic

RATE = 30
BODIES = ("robot", "box1", "box2", "mobile1")
POSE = "geometry_msgs/msg/PoseStamped"
STRING = "std_msgs/msg/String"
IMAGE = "sensor_msgs/msg/Image"


def _topic(body: str) -> str:
    return "/robot/pose" if body == "robot" else f"/objects/{body}/pose"


def _events(seconds: int, image_side: int, image_hz: int, ros1: bool):
    """``(store, iterator of (t_ns, topic, type, payload bytes))`` in time order. Images
    are seeded noise, a fresh frame each time (so chunk compression cannot fold them
    away), made lazily so the writer never holds them all."""
    store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    T = store.types
    ser = store.serialize_ros1 if ros1 else store.serialize_cdr

    def header(t: int, frame: str):
        stamp = T["builtin_interfaces/msg/Time"](sec=t // NS, nanosec=t % NS)
        H = T["std_msgs/msg/Header"]
        return H(seq=0, stamp=stamp, frame_id=frame) if ros1 else H(stamp=stamp, frame_id=frame)

    n_pixels = image_side * image_side
    template = b""
    if image_side:
        msg = T[IMAGE](
            header=header(0, "camera"),
            height=image_side,
            width=image_side,
            encoding="mono8",
            is_bigendian=0,
            step=image_side,
            data=np.zeros(n_pixels, dtype=np.uint8),
        )
        template = bytes(ser(msg, IMAGE))[:-n_pixels]  # the pixels are the message's last field
    rng = np.random.default_rng(0)
    actions = ("left", "straight", "right")

    def gen():
        for k in range(seconds * RATE + 1):
            t = k * NS // RATE
            for i, body in enumerate(BODIES):
                yaw = 0.3 * t / NS + i
                pose = T["geometry_msgs/msg/Pose"](
                    position=T["geometry_msgs/msg/Point"](
                        x=math.cos(t / NS + i), y=math.sin(t / NS), z=0.0
                    ),
                    orientation=T["geometry_msgs/msg/Quaternion"](
                        x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2)
                    ),
                )
                yield (
                    t,
                    _topic(body),
                    POSE,
                    bytes(ser(T[POSE](header=header(t, "world"), pose=pose), POSE)),
                )
            if k % RATE == 0 and k < seconds * RATE:
                yield (
                    t,
                    "/robot/action",
                    STRING,
                    bytes(ser(T[STRING](data=actions[(k // RATE) % 3]), STRING)),
                )
            if image_side and k % (RATE // image_hz) == 0:
                yield t, "/camera/image_raw", IMAGE, template + rng.bytes(n_pixels)

    return store, gen()


def write_mcap(path: Path, seconds: int, image_side: int = 0, image_hz: int = 10) -> None:
    store, events = _events(seconds, image_side, image_hz, ros1=False)
    with path.open("wb") as f:
        w = McapWriter(f, compression=CompressionType.ZSTD)
        w.start()
        sids, chans = {}, {}
        for t, topic, typ, data in events:
            if typ not in sids:
                sids[typ] = w.register_schema(
                    typ, "ros2msg", store.generate_msgdef(typ, ros_version=2)[0].encode()
                )
            if topic not in chans:
                chans[topic] = w.register_channel(topic, "cdr", sids[typ])
            w.add_message(chans[topic], log_time=t, data=data, publish_time=t)
        w.finish()


def write_rosbag(
    path: Path, seconds: int, ros1: bool, image_side: int = 0, image_hz: int = 10
) -> None:
    store, events = _events(seconds, image_side, image_hz, ros1=ros1)
    writer = Writer1(path) if ros1 else Writer2(path, version=9)
    with writer as w:
        conns = {}
        for t, topic, typ, data in events:
            if topic not in conns:
                conns[topic] = w.add_connection(topic, typ, typestore=store)
            w.write(conns[topic], t, data)


def peak_rss_mb(path: Path) -> float:
    """Max RSS (MB) of a fresh interpreter that ingests ``path``."""
    code = (
        "import resource, sys\n"
        "from ermtrace.ingest import load\n"
        "r = load(sys.argv[1])\n"
        "assert len(r.observations) > 0\n"
        "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code, str(path)], capture_output=True, text=True, check=True
    )
    return int(out.stdout.strip().splitlines()[-1]) / 1024


def memory(folder: Path, quick: bool) -> None:
    image_mb = float(os.environ.get("ERMTRACE_BENCH_IMAGE_MB", 8 if quick else 1000))
    side, hz = (160, 10) if quick else (640, 15)
    seconds = max(10, round(image_mb * 1e6 / (side * side * hz)))
    print(
        f"memory: {seconds} s of {len(BODIES)} pose topics at {RATE} Hz, with and without "
        f"{IMAGE} {side}x{side} mono8 at {hz} Hz",
        flush=True,
    )
    for name, ext, write in (
        ("mcap", ".mcap", lambda p, **kw: write_mcap(p, seconds, **kw)),
        ("ros1 bag", ".bag", lambda p, **kw: write_rosbag(p, seconds, ros1=True, **kw)),
    ):
        plain, heavy = folder / f"plain{ext}", folder / f"heavy{ext}"
        write(plain)
        write(heavy, image_side=side, image_hz=hz)
        rp, rh = peak_rss_mb(plain), peak_rss_mb(heavy)
        print(
            f"   {name:<9} max RSS {rh:5.0f} MB with images ({heavy.stat().st_size / 1e6:.0f} MB file), "
            f"{rp:5.0f} MB without ({plain.stat().st_size / 1e6:.1f} MB); ratio {rh / rp:.2f}",
            flush=True,
        )
        heavy.unlink()
        plain.unlink()


def main(quick: bool) -> None:
    with tempfile.TemporaryDirectory(prefix="bench_ingest_") as tmp:
        speed(Path(tmp), quick)
    with tempfile.TemporaryDirectory(prefix="bench_ingest_") as tmp:
        memory(Path(tmp), quick)


if __name__ == "__main__":
    main(quick="--quick" in sys.argv)
