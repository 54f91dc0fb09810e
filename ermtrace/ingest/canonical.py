"""The canonical Parquet layout written by ``ermtrace convert``.

``convert LOG -o trace.parquet`` writes, each to a temporary name then renamed:

- ``trace.parquet``: the observations table (``step, object, dist, ang, action,
  [behaviour,] interrupted``), one row per (step, object);
- ``trace.poses.parquet``: the canonical trace in the poses shape (``t, object, x, y,
  yaw, action, interrupted``; ``t`` a ``timestamp[ns]``, the log's own integer stamps;
  ``action`` set at action starts);
- ``trace.testgrid.parquet``: the test set, when the log has one.

Both tables carry the Parquet key-value entry ``ermtrace`` (JSON: ``layout``,
``metadata``, ``behaviours``, ``source``, ``gaps``, ``warnings``), so reading either
back with ``ermtrace.ingest.load`` restores the metadata.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from ermtrace.files import atomic_paths
from ermtrace.ingest.mapping import ROBOT

if TYPE_CHECKING:
    from ermtrace.ingest import IngestResult

LAYOUT = "ermtrace.trace/1"


def _ns(df: pd.DataFrame) -> np.ndarray:
    """Integer nanosecond times of a table: its ``t_ns`` column, else ``t`` (seconds) rounded."""
    if "t_ns" in df.columns:
        return df["t_ns"].to_numpy(np.int64)
    return np.round(df["t"].to_numpy(float) * 1e9).astype(np.int64)


def poses_table(poses: pd.DataFrame, actions: pd.DataFrame) -> pd.DataFrame:
    """Poses with the action starts folded in (on the robot's row at that instant, or an
    action-only row with no object and pose). ``t`` is a nanosecond timestamp, so
    epoch-stamped logs keep every digit (a float of seconds near 1.7e9 s keeps ~0.2 us)."""
    p = poses[["object", "x", "y", "yaw"]].copy()
    t_ns = _ns(poses)
    p["object"] = p["object"].astype(object)
    p["action"] = pd.Series([None] * len(p), dtype=object, index=p.index)
    p["interrupted"] = pd.Series([None] * len(p), dtype=object, index=p.index)
    p.insert(0, "t_ns", t_ns)
    robot = p["object"].to_numpy() == ROBOT
    robot_at = {int(t): i for t, i in zip(t_ns[robot], p.index[robot], strict=True)}
    extra = []
    for t, act, cut in zip(
        _ns(actions),
        actions["action"].astype(str),
        actions["interrupted"].astype(bool),
        strict=True,
    ):
        i = robot_at.get(int(t))
        if i is not None:
            p.at[i, "action"] = act
            p.at[i, "interrupted"] = bool(cut)
        else:
            extra.append(
                {
                    "t_ns": int(t),
                    "object": None,
                    "x": np.nan,
                    "y": np.nan,
                    "yaw": np.nan,
                    "action": act,
                    "interrupted": bool(cut),
                }
            )
    if extra:
        p = pd.concat([p, pd.DataFrame(extra)], ignore_index=True)
    p = p.sort_values("t_ns", kind="stable", ignore_index=True)
    p.insert(0, "t", pd.to_datetime(p.pop("t_ns").to_numpy(np.int64), unit="ns"))
    p["interrupted"] = p["interrupted"].astype("boolean")
    return p


def _json_default(o: Any) -> Any:
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    return str(o)


def _write_parquet(df: pd.DataFrame, target: Path, kv: bytes) -> None:
    table = pa.Table.from_pandas(df, preserve_index=False)
    table = table.replace_schema_metadata({**(table.schema.metadata or {}), b"ermtrace": kv})
    pq.write_table(table, target)


def sibling(out: Path, part: str) -> Path:
    """``trace.parquet`` → ``trace.<part>.parquet``."""
    stem = out.name[: -len(".parquet")] if out.name.endswith(".parquet") else out.name
    return out.with_name(f"{stem}.{part}.parquet")


def write_canonical(result: IngestResult, out: str | Path) -> list[Path]:
    """Write the layout above; nothing is renamed into place until every file is written."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    info = {
        "layout": LAYOUT,
        "metadata": result.metadata,
        "behaviours": result.behaviours,
        "source": result.source,
        "gaps": result.gaps,
        "warnings": [str(w) for w in result.warnings],
    }
    kv = json.dumps(info, default=_json_default).encode()
    jobs: list[tuple[pd.DataFrame, Path]] = [(result.observations, out)]
    if not result.poses.empty:
        jobs.append((poses_table(result.poses, result.actions), sibling(out, "poses")))
    if result.test_set is not None:
        jobs.append((result.test_set, sibling(out, "testgrid")))
    targets = [target for _, target in jobs]
    with atomic_paths(*targets) as temps:  # all files or none
        for (df, _), tmp in zip(jobs, temps, strict=True):
            _write_parquet(df, tmp, kv)
    return targets
