"""Extra log formats for a SimRun: MCAP/json, ROS 1 bag, ROS 2 bags, CSV.

``simgen.writers`` picks these up from ``WRITERS`` (format name → writer
``(run, path) -> None``) and ``SUFFIXES`` (format name → file suffixes it is inferred
from); ``register(add)`` offers the same to any other registry.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from simgen.formats._stream import RunLike, Writer


def _lazy(module: str, name: str) -> Writer:
    def write(run: RunLike, path: Path) -> None:
        import importlib

        getattr(importlib.import_module(f"simgen.formats.{module}"), name)(run, Path(path))

    write.__name__ = name
    return write


FORMATS: dict[str, Writer] = {
    "mcap-json": _lazy("mcap_json", "write_mcap_json"),
    "rosbag1": _lazy("rosbag", "write_rosbag1"),
    "rosbag2-sqlite3": _lazy("rosbag", "write_rosbag2_sqlite3"),
    "rosbag2-mcap": _lazy("rosbag", "write_rosbag2_mcap"),
    "csv": _lazy("csv", "write_csv"),
}

WRITERS = FORMATS

# ".mcap" stays with simgen's own cdr writer; ROS 2 bags are directories (no suffix).
SUFFIXES: dict[str, tuple[str, ...]] = {
    "mcap-json": (),
    "rosbag1": (".bag",),
    "rosbag2-sqlite3": (),
    "rosbag2-mcap": (),
    "csv": (".csv",),
}


def register(add: Callable[[str, Writer], None]) -> None:
    """Give each format to a registry's ``add(name, writer)``."""
    for name, writer in FORMATS.items():
        add(name, writer)
