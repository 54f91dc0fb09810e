"""Format sniffing: which reader a path needs, decided from its bytes, not its name;
:func:`open_messages` opens a message log with that reader."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from ermtrace.errors import InputError
from ermtrace.files import require_regular_file

if TYPE_CHECKING:
    from ermtrace.ingest.readers.mcap import McapSource
    from ermtrace.ingest.readers.ros1_recover import RecoveredRos1Bag
    from ermtrace.ingest.readers.rosbag import RosbagSource

MCAP_MAGIC = b"\x89MCAP0\r\n"
ROS1_MAGIC = b"#ROSBAG V2.0\n"
PARQUET_MAGIC = b"PAR1"
SQLITE_MAGIC = b"SQLite format 3\x00"

FORMATS = ("mcap", "ros1bag", "ros2bag", "csv", "parquet")


def detect_format(path: str | Path) -> str:
    """Return one of :data:`FORMATS` for ``path``, or raise :class:`InputError`.

    A directory holding ``metadata.yaml`` is a ROS 2 bag (either storage), and so is
    one holding ``.db3`` files without it (a split recording whose metadata.yaml was
    never written); a lone ``.db3`` (with or without its bag directory) or ROS 2
    ``.mcap`` file is read on its own terms.
    """
    p = Path(path)
    if p.is_dir():
        entries = sorted(p.iterdir())
        if (p / "metadata.yaml").is_file() or any(e.suffix == ".db3" for e in entries):
            for entry in entries:
                if not entry.is_dir():
                    require_regular_file(entry, "bag file")
            return "ros2bag"
        raise InputError(p, "directory is not a ROS 2 bag (no metadata.yaml, no .db3 file)")
    require_regular_file(p, "log")
    try:
        with p.open("rb") as f:
            head = f.read(64)
    except OSError as exc:
        raise InputError(p, f"cannot read: {exc.strerror or exc}") from None
    if not head:
        raise InputError(p, "file is empty")
    if head.startswith(MCAP_MAGIC):
        return "mcap"
    if head.startswith(ROS1_MAGIC):
        return "ros1bag"
    if head.startswith(PARQUET_MAGIC):
        return "parquet"
    if head.startswith(SQLITE_MAGIC):
        return "ros2bag"  # without metadata.yaml: a recording whose recorder was killed
    if head.startswith(b"#ROSBAG"):
        raise InputError(p, "unsupported ROS bag version (only V2.0 is read)")
    if _looks_like_text(head):
        return "csv"
    raise InputError(p, "unknown file format (not MCAP, ROS bag, Parquet or CSV)")


def _looks_like_text(head: bytes) -> bool:
    try:
        text = head.decode("utf-8")
    except UnicodeDecodeError as exc:
        # A multi-byte character cut at byte 64 is still text: only an error in the
        # last three bytes, where a character can be cut, is forgiven.
        if exc.start < len(head) - 3:
            return False
        text = head[: exc.start].decode("utf-8")
    return "\x00" not in text and ("," in text or "\n" in text or ";" in text or "\t" in text)


def open_messages(p: Path, fmt: str) -> McapSource | RosbagSource | RecoveredRos1Bag:
    """The reader of a message log (``fmt`` from :func:`detect_format`, not a table); a
    ROS 1 bag cut short, which has no index, is read chunk by chunk instead."""
    if fmt == "mcap":
        from ermtrace.ingest.readers.mcap import McapSource

        return McapSource(p)
    from ermtrace.ingest.readers.rosbag import RosbagSource

    try:
        return RosbagSource(p)
    except InputError as exc:
        if fmt != "ros1bag":
            raise
        from ermtrace.ingest.readers.ros1_recover import RecoveredRos1Bag

        try:
            return RecoveredRos1Bag(p)
        except InputError as again:
            raise InputError(
                p,
                f"{exc.message}; reading its chunks without the index failed too "
                f"({again.message}); `rosbag reindex` may repair it",
            ) from None
