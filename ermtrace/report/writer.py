"""Write a report folder atomically (:mod:`ermtrace.files`).

All files go to a temporary folder beside the target (same file system, so the
final ``rename`` is atomic); only when every file is written (and flushed to disk)
is the folder moved into place. A crash or a bad input half-way therefore leaves the previous complete
report untouched, and never a half-written one. File names are fixed by this
module, never derived from object or topic names (those are untrusted text).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import pandas as pd

from ermtrace.errors import InputError
from ermtrace.report.build import SliceReport

#: The files of a report folder, in the order they are written.
REPORT_FILES = (
    "report.json",
    "pairs.parquet",
    "curves.csv",
    "curves.parquet",
    "runs.csv",
    "report.html",
)
"""pairs.parquet only where the report has a pairs table (not a sweep's)."""


def check_target(out: Path, force: bool) -> None:
    """Refuse an existing output folder without ``force`` (checked before any work)."""
    if out.exists() and not force:
        raise InputError(out, "output folder exists; pass --force to replace it")
    if out.exists() and not out.is_dir():
        raise InputError(out, "output path exists and is not a folder")
    parent = out.resolve().parent
    if not parent.is_dir():
        raise InputError(out, f"parent folder {parent} does not exist")
    if not os.access(parent, os.W_OK):
        raise InputError(out, f"parent folder {parent} is not writable")


def dumps_json(data: Any) -> str:
    """JSON text with NaN/inf mapped to null (strict JSON, as the schema requires);
    typed slices (:class:`~ermtrace.report.build.SliceReport`) in their JSON form."""
    return "".join(_encoder().iterencode(_finite(data))) + "\n"


def write_json(path: Path, data: Any) -> None:
    """Write :func:`dumps_json`'s text to ``path`` piece by piece: a report of 10^6
    evaluated pairs is never one string (nor a list of its tens of millions of parts),
    and each typed slice becomes JSON data only while it is written."""
    encoder = _encoder()
    with path.open("w", encoding="utf-8") as f:
        parts: list[str] = []
        for part in encoder.iterencode(_finite(data)):
            parts.append(part)
            if len(parts) >= _WRITE_PARTS:
                f.write("".join(parts))
                parts.clear()
        parts.append("\n")
        f.write("".join(parts))


_WRITE_PARTS = 1 << 16


def _encoder() -> json.JSONEncoder:
    # indent set: json's pure-Python encoder, which calls ``default`` for a typed slice
    # when it reaches it (and formats its data as if it had been there all along)
    return json.JSONEncoder(indent=2, ensure_ascii=False, allow_nan=False, default=_slice_data)


def _slice_data(value: Any) -> Any:
    if isinstance(value, SliceReport):
        return _finite(value.to_dict())
    raise TypeError(f"Object of type {type(value).__name__} is not JSON serializable")


def _finite(value: Any) -> Any:
    """``value`` with NaN/inf as None, mappings as dicts with str keys, tuples as lists;
    a container that needs no change is returned as it is, not copied."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, Mapping):
        out = {str(k): _finite(v) for k, v in value.items()}
        same = type(value) is dict and all(type(k) is str and out[k] is v for k, v in value.items())
        return value if same else out
    if isinstance(value, list | tuple):
        items = [_finite(v) for v in value]
        return value if all(a is b for a, b in zip(items, value, strict=True)) else items
    return value


def write_report_folder(
    out: Path,
    report: Mapping[str, Any],
    curves: pd.DataFrame,
    runs: pd.DataFrame,
    html: str,
    force: bool = False,
    pairs: Callable[[Path], object] | None = None,
) -> Path:
    """Write report.json, pairs.parquet (``pairs(path)`` writes it; None: none),
    curves.csv/.parquet, runs.csv and report.html into ``out``.

    Returns the final folder. Raises ``InputError`` if ``out`` exists and ``force``
    is false.
    """
    writers: dict[str, Callable[[Path], object]] = {
        "report.json": lambda p: write_json(p, report),
        **({"pairs.parquet": pairs} if pairs is not None else {}),
        "curves.csv": lambda p: curves.to_csv(p, index=False),
        "curves.parquet": lambda p: curves.to_parquet(p, index=False),
        "runs.csv": lambda p: runs.to_csv(p, index=False),
        "report.html": lambda p: p.write_text(html, encoding="utf-8"),
    }
    return write_folder(out, writers, force=force)


def write_folder(out: Path, writers: Mapping[str, Callable[[Path], object]], force: bool) -> Path:
    """Create ``out`` with one file per ``writers`` entry, atomically (see module doc)."""
    from ermtrace.files import atomic_path

    out = Path(out)
    check_target(out, force)
    for name in writers:
        if Path(name).name != name or name.startswith("."):
            raise ValueError(f"report file name must be a plain name: {name!r}")
    with atomic_path(out.resolve(), keep_name=True, replace_dir=force) as tmp:
        tmp.mkdir()
        for name, write in writers.items():
            write(tmp / name)
    return out
