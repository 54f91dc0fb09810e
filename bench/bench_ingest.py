"""Ingest speed and memory.

1. Messages per second of ``ermtrace.ingest.load`` on MCAP (cdr), ROS 1 and ROS 2
   (sqlite3) logs, as a ratio to a bare read-and-decode loop of the underlying library
   over the same topics of the same file (mcap's ``iter_decoded_messages``, rosbags'
   ``AnyReader.messages`` + ``deserialize``). 1.0 would mean ingest adds nothing.
2. Peak memory (max RSS of a fresh subprocess) ingesting a log with a large camera
   topic versus the same log without it: the image topic is never decoded, so the
   ratio should stay near 1 however large the images are.

Logs are generated in a temporary directory. ``quick``: a few MB; full: about 1 GB
of images (``ERMTRACE_BENCH_IMAGE_MB`` overrides).
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from mcap.reader import make_reader
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import Writer as Writer2
from rosbags.typesys import Stores, get_typestore

NS = 1_000_000_000
RATE = 30
BODIES = ("robot", "box1", "box2", "mobile1")
POSE = "geometry_msgs/msg/PoseStamped"
STRING = "std_msgs/msg/String"
IMAGE = "sensor_msgs/msg/Image"


def _topic(body: str) -> str:
    return "/robot/pose" if body == "robot" else f"/objects/{body}/pose"


def _events(seconds: int, image_side: int, image_hz: int, ros1: bool):
    """``(store, iterator of (t_ns, topic, type, payload bytes)))`` in time order. Images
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
        msg = T[IMAGE](header=header(0, "camera"), height=image_side, width=image_side, encoding="mono8",
                       is_bigendian=0, step=image_side, data=np.zeros(n_pixels, dtype=np.uint8))
        template = bytes(ser(msg, IMAGE))[:-n_pixels]  # the pixels are the message's last field
    rng = np.random.default_rng(0)
    actions = ("left", "straight", "right")

    def gen():
        for k in range(seconds * RATE + 1):
            t = k * NS // RATE
            for i, body in enumerate(BODIES):
                yaw = 0.3 * t / NS + i
                pose = T["geometry_msgs/msg/Pose"](
                    position=T["geometry_msgs/msg/Point"](x=math.cos(t / NS + i), y=math.sin(t / NS), z=0.0),
                    orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2)),
                )
                yield t, _topic(body), POSE, bytes(ser(T[POSE](header=header(t, "world"), pose=pose), POSE))
            if k % RATE == 0 and k < seconds * RATE:
                yield t, "/robot/action", STRING, bytes(ser(T[STRING](data=actions[(k // RATE) % 3]), STRING))
            if image_side and k % (RATE // image_hz) == 0:
                yield t, "/camera/image_raw", IMAGE, template + rng.bytes(n_pixels)

    return store, gen()


def write_mcap(path: Path, seconds: int, image_side: int = 0, image_hz: int = 10) -> int:
    """Write the log; returns the number of mapped (non-image) messages."""
    store, events = _events(seconds, image_side, image_hz, ros1=False)
    n = 0
    with path.open("wb") as f:
        w = McapWriter(f, compression=CompressionType.ZSTD)
        w.start()
        sids, chans = {}, {}
        for t, topic, typ, data in events:
            if typ not in sids:
                sids[typ] = w.register_schema(typ, "ros2msg", store.generate_msgdef(typ, ros_version=2)[0].encode())
            if topic not in chans:
                chans[topic] = w.register_channel(topic, "cdr", sids[typ])
            w.add_message(chans[topic], log_time=t, data=data, publish_time=t)
            n += typ != IMAGE
        w.finish()
    return n


def write_rosbag(path: Path, seconds: int, ros1: bool, image_side: int = 0, image_hz: int = 10) -> int:
    store, events = _events(seconds, image_side, image_hz, ros1=ros1)
    writer = Writer1(path) if ros1 else Writer2(path, version=9)
    n = 0
    with writer as w:
        conns = {}
        for t, topic, typ, data in events:
            if topic not in conns:
                conns[topic] = w.add_connection(topic, typ, typestore=store)
            w.write(conns[topic], t, data)
            n += typ != IMAGE
    return n


MAPPED = [_topic(b) for b in BODIES] + ["/robot/action"]


def bare_mcap(path: Path) -> None:
    with path.open("rb") as f:
        for _ in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(topics=MAPPED):
            pass


def bare_rosbag(path: Path) -> None:
    with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as r:
        conns = [c for c in r.connections if c.topic in MAPPED]
        for c, _, raw in r.messages(connections=conns):
            r.deserialize(raw, c.msgtype)


def _best_pair(a, b, repeats: int) -> tuple[float, float]:
    """Best times of ``a`` and ``b``, run alternately so load from other processes on a
    shared machine hits both alike."""
    best = [math.inf, math.inf]
    for _ in range(repeats):
        for i, fn in enumerate((a, b)):
            t0 = time.perf_counter()
            fn()
            best[i] = min(best[i], time.perf_counter() - t0)
    return best[0], best[1]


def peak_rss_mb(path: Path) -> float:
    """Max RSS (MB) of a fresh interpreter that ingests ``path``."""
    code = (
        "import resource, sys\n"
        "from ermtrace.ingest import load\n"
        "r = load(sys.argv[1])\n"
        "assert len(r.observations) > 0\n"
        "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)\n"
    )
    out = subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True, text=True, check=True)
    return int(out.stdout.strip().splitlines()[-1]) / 1024


def main(quick: bool) -> None:
    from ermtrace.ingest import load

    seconds = 20 if quick else 120
    repeats = 3 if quick else 5
    with tempfile.TemporaryDirectory(prefix="bench_ingest_") as tmp:
        d = Path(tmp)
        print(f"throughput ({seconds} s of {len(BODIES)} bodies at {RATE} Hz + 1 action/s; best of {repeats})")
        logs = [
            ("mcap (cdr)", d / "run.mcap", lambda p: write_mcap(p, seconds), bare_mcap),
            ("ros1 bag", d / "run.bag", lambda p: write_rosbag(p, seconds, ros1=True), bare_rosbag),
            ("ros2 bag sqlite3", d / "run_bag", lambda p: write_rosbag(p, seconds, ros1=False), bare_rosbag),
        ]
        for name, path, make, bare in logs:
            n = make(path)
            t_bare, t_ing = _best_pair(lambda path=path, bare=bare: bare(path), lambda path=path: load(path), repeats)
            print(
                f"  {name:<17} ingest {n / t_ing:>9.0f} msg/s   bare loop {n / t_bare:>9.0f} msg/s   "
                f"ratio {t_bare / t_ing:.2f}"
            )

        image_mb = float(os.environ.get("ERMTRACE_BENCH_IMAGE_MB", 8 if quick else 1000))
        side, hz = (160, 10) if quick else (640, 15)
        mem_seconds = max(10, round(image_mb * 1e6 / (side * side * hz)))
        plain, heavy = d / "plain.mcap", d / "heavy.mcap"
        write_mcap(plain, mem_seconds)
        write_mcap(heavy, mem_seconds, image_side=side, image_hz=hz)
        rss_plain, rss_heavy = peak_rss_mb(plain), peak_rss_mb(heavy)
        print(
            f"peak memory ({mem_seconds} s; image topic {side}x{side} mono8 at {hz} Hz, "
            f"file {heavy.stat().st_size / 1e6:.0f} MB vs {plain.stat().st_size / 1e6:.1f} MB without)"
        )
        print(f"  mcap: max RSS {rss_heavy:.0f} MB with images, {rss_plain:.0f} MB without; ratio {rss_heavy / rss_plain:.2f}")
        bag_plain, bag_heavy = d / "plain.bag", d / "heavy.bag"
        write_rosbag(bag_plain, mem_seconds, ros1=True)
        write_rosbag(bag_heavy, mem_seconds, ros1=True, image_side=side, image_hz=hz)
        rp, rh = peak_rss_mb(bag_plain), peak_rss_mb(bag_heavy)
        print(f"  ros1 bag: max RSS {rh:.0f} MB with images ({bag_heavy.stat().st_size / 1e6:.0f} MB file), "
              f"{rp:.0f} MB without; ratio {rh / rp:.2f}")


if __name__ == "__main__":
    main(quick="--quick" in sys.argv)
