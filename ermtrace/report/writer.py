"""Write a report folder atomically.

All files go to a temporary folder beside the target (same file system, so the
final ``rename`` is atomic); only when every file is written is the folder moved
into place. A crash or a bad input half-way therefore leaves the previous complete
report untouched, and never a half-written one. File names are fixed by this
module, never derived from object or topic names (those are untrusted text).
"""

from __future__ import annotations

import json
import math
import os
import shutil
import tempfile
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import pandas as pd

from ermtrace.errors import InputError

#: The files of a report folder, in the order they are written.
REPORT_FILES = ("report.json", "curves.csv", "curves.parquet", "runs.csv", "report.html")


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
    """JSON text with NaN/inf mapped to null (strict JSON, as the schema requires)."""
    return json.dumps(_finite(data), indent=2, ensure_ascii=False, allow_nan=False) + "\n"


def _finite(value: Any) -> Any:
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, Mapping):
        return {str(k): _finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_finite(v) for v in value]
    return value


def write_report_folder(
    out: Path,
    report: Mapping[str, Any],
    curves: pd.DataFrame,
    runs: pd.DataFrame,
    html: str,
    force: bool = False,
) -> Path:
    """Write report.json, curves.csv/.parquet, runs.csv and report.html into ``out``.

    Returns the final folder. Raises ``InputError`` if ``out`` exists and ``force``
    is false.
    """
    writers: dict[str, Callable[[Path], None]] = {
        "report.json": lambda p: p.write_text(dumps_json(report), encoding="utf-8"),
        "curves.csv": lambda p: curves.to_csv(p, index=False),
        "curves.parquet": lambda p: curves.to_parquet(p, index=False),
        "runs.csv": lambda p: runs.to_csv(p, index=False),
        "report.html": lambda p: p.write_text(html, encoding="utf-8"),
    }
    return write_folder(out, writers, force=force)


def write_folder(out: Path, writers: Mapping[str, Callable[[Path], None]], force: bool) -> Path:
    """Create ``out`` with one file per ``writers`` entry, atomically (see module doc)."""
    out = Path(out)
    check_target(out, force)
    parent = out.resolve().parent
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.tmp-", dir=parent))
    try:
        for name, write in writers.items():
            if Path(name).name != name or name.startswith("."):
                raise ValueError(f"report file name must be a plain name: {name!r}")
            write(tmp / name)
        os.chmod(tmp, 0o755)
        _move_into_place(tmp, out.resolve(), force)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return out


def _move_into_place(tmp: Path, out: Path, force: bool) -> None:
    if not out.exists():
        os.rename(tmp, out)
        return
    if not force:
        raise InputError(out, "output folder exists; pass --force to replace it")
    # Move the old report aside first so that a failure between the two renames
    # leaves a complete report under one of the two names, never neither.
    old = Path(tempfile.mkdtemp(prefix=f".{out.name}.old-", dir=out.parent))
    os.rmdir(old)
    os.rename(out, old)
    try:
        os.rename(tmp, out)
    except BaseException:
        os.rename(old, out)
        raise
    shutil.rmtree(old, ignore_errors=True)
