"""Writers of a `SimRun`, by format name: `write(run, path, fmt=None)`.

simgen's own formats are `mcap` (ROS 2 messages, cdr) and `parquet`. Other modules
(simgen.formats: ROS 1/2 bags, CSV, MCAP-json) add theirs with `register(...)` or by
exposing a `WRITERS` mapping; they are imported on first use and their absence is
not an error.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import Any

from ermtrace.errors import InputError

Writer = Callable[[Any, Path], None]

_WRITERS: dict[str, Writer] = {}
_SUFFIXES: dict[str, str] = {}  # suffix -> format inferred from it
_FORMAT_SUFFIX: dict[str, str] = {}  # format -> suffix of its default file name
# Formats that register no suffix of their own: MCAP with json messages is still an
# .mcap file; ROS 2 bags are directories (no suffix).
_FALLBACK_SUFFIX = {"mcap-json": ".mcap"}
_PLUGINS_LOADED = False
PLUGIN_MODULES = ("simgen.formats",)


def register(name: str, writer: Writer, suffixes: Iterable[str] = ()) -> None:
    """Make `writer(run, path)` available as format `name`, inferred from `suffixes`."""
    _WRITERS[name] = writer
    suffixes = [s.lower() for s in suffixes]
    _FORMAT_SUFFIX[name] = suffixes[0] if suffixes else _FALLBACK_SUFFIX.get(name, "")
    for s in suffixes:
        _SUFFIXES.setdefault(s, name)


def _load_builtin() -> None:
    from simgen.writers import mcap_ros2, parquet

    register("mcap", mcap_ros2.write, (".mcap",))
    register("parquet", parquet.write, (".parquet",))


def _load_plugins() -> None:
    global _PLUGINS_LOADED
    if _PLUGINS_LOADED:
        return
    _PLUGINS_LOADED = True
    _load_builtin()
    for mod_name in PLUGIN_MODULES:
        try:
            mod = importlib.import_module(mod_name)
        except ImportError:
            continue
        extra: Mapping[str, Writer] = getattr(mod, "WRITERS", {}) or {}
        suffixes: Mapping[str, Iterable[str]] = getattr(mod, "SUFFIXES", {}) or {}
        for name, writer in extra.items():
            if name not in _WRITERS:
                register(name, writer, suffixes.get(name, ()))


def formats() -> list[str]:
    """Names of every available format."""
    _load_plugins()
    return sorted(_WRITERS)


def default_suffix(fmt: str) -> str:
    """Suffix of a file of format `fmt` (`""` for directory formats such as ROS 2 bags)."""
    _load_plugins()
    if fmt not in _WRITERS:
        raise InputError(None, f"unknown format {fmt!r} (available: {', '.join(formats())})")
    return _FORMAT_SUFFIX[fmt]


def split_suffix(path: str | Path) -> tuple[str, str]:
    """`run.parquet` -> (`run`, `.parquet`), using the registered suffixes first."""
    _load_plugins()
    name = Path(path).name
    for suffix in sorted(_SUFFIXES, key=len, reverse=True):
        if name.lower().endswith(suffix):
            return name[: len(name) - len(suffix)], name[len(name) - len(suffix) :]
    suffix = Path(name).suffix
    return name[: len(name) - len(suffix)], suffix


def infer_format(path: str | Path) -> str:
    """Format from the file suffix (`.mcap` -> mcap, `.parquet` -> parquet, ...)."""
    _load_plugins()
    p = Path(path)
    name = p.name.lower()
    for suffix in sorted(_SUFFIXES, key=len, reverse=True):
        if name.endswith(suffix):
            return _SUFFIXES[suffix]
    raise InputError(p, f"cannot infer the format from the suffix {p.suffix!r}; "
                        f"use --format ({', '.join(formats())})")


def write(run: Any, path: str | Path, fmt: str | None = None) -> Path:
    """Write `run` to `path` in format `fmt` (inferred from the suffix when None)."""
    _load_plugins()
    path = Path(path)
    fmt = fmt or infer_format(path)
    writer = _WRITERS.get(fmt)
    if writer is None:
        raise InputError(path, f"unknown format {fmt!r} (available: {', '.join(formats())})")
    writer(run, path)
    return path
