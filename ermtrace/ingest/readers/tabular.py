"""CSV and Parquet tables in the two shapes of ``docs/ingest.md`` ("Formats").

- poses: ``t, object, x, y, yaw`` (s, m, rad; ``object == "robot"`` is the learner) with
  an ``action`` column: a non-empty ``action`` marks an action start at that row's
  ``t``; rows with an action and no pose (empty ``object`` or ``x``) are pure action
  events. An optional ``interrupted`` column flags those actions.
- observations: ``step, object, dist, ang, action`` [``behaviour``, ``interrupted``],
  passed through after validation.

Metadata comes from the Parquet key-value metadata (``ermtrace`` or ``simgen`` key,
JSON) or a ``<name>.meta.json`` sidecar; a test set from ``<name>.testgrid.parquet``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow.parquet as pq

from ermtrace.errors import InputError, describe, printable
from ermtrace.files import read_csv
from ermtrace.ingest.actions import actions_from_labels
from ermtrace.ingest.clean import clean_samples, empty_poses
from ermtrace.ingest.mapping import ROBOT, LogMapping
from ermtrace.ingest.readers.base import sidecar_metadata, sidecar_test_set
from ermtrace.ingest.samples import NS
from ermtrace.ingest.trace import Trace
from ermtrace.ingest.warning import IngestWarning, WarningKind
from ermtrace.parsing import loads_json

MAX_SECONDS = 9.2e9
"""Largest |t| (s) that int64 nanoseconds hold (2^63 ns is about 9.22e9 s)."""
MAX_POSE_OBJECTS = 5_000
"""Most objects a poses table may name (each costs milliseconds of resampling; a table
of 100,000 one-sample objects would otherwise read for an hour without a word)."""

MAX_OBSERVATION_OBJECTS = 5_000
"""Most objects an observations table may name (each becomes a learning set of its own;
10^5 of them would take minutes to hold, for a learner that searches 200)."""

POSE_COLUMNS = ("t", "object", "x", "y", "yaw")
OBS_COLUMNS = ("step", "object", "dist", "ang", "action")


def read_table(path: Path, fmt: str) -> tuple[pd.DataFrame, dict[str, Any]]:
    """The table and the metadata stored with it."""
    meta: dict[str, Any] = {}
    try:
        if fmt == "parquet":
            pf = pq.ParquetFile(path)
            kv = pf.schema_arrow.metadata or {}
            for key in (b"ermtrace", b"simgen"):
                if key in kv:
                    what = f"Parquet metadata {key.decode()!r}"
                    meta = loads_json(kv[key], path, what)
                    if not isinstance(meta, dict):
                        raise InputError(
                            path, f"{what} must hold a JSON object, not {type(meta).__name__}"
                        )
                    break
            table = pf.read()
            table.validate(full=True)  # a damaged page can hold invalid UTF-8 strings
            df = table.to_pandas()
        else:
            df = read_csv(
                path, dtype={"object": str, "action": str, "behaviour": str}, keep_default_na=True
            )
    except InputError:
        raise
    except Exception as exc:  # pyarrow/pandas raise many types for damaged files
        raise InputError(path, f"unreadable {fmt.upper()} ({describe(exc)})") from None
    if not meta:
        meta = sidecar_metadata(path)
    if isinstance(meta.get("metadata"), dict):
        meta = meta["metadata"]
    return df, meta


def table_shape(path: Path, df: pd.DataFrame) -> str:
    cols = set(df.columns)
    if set(OBS_COLUMNS) <= cols:
        return "observations"
    if set(POSE_COLUMNS) <= cols:
        return "poses"
    raise InputError(
        path,
        f"table has columns {', '.join(map(str, df.columns))}; expected poses ({', '.join(POSE_COLUMNS)}, action) "
        f"or observations ({', '.join(OBS_COLUMNS)})",
    )


_TRUE = {"true", "1", "yes", "t", "y"}
_FALSE = {"false", "0", "no", "f", "n", "", "nan", "none", "<na>"}


def _flags(path: Path, col: pd.Series) -> np.ndarray:
    """A boolean column as CSV and Parquet spell it (True/true/1, empty = False)."""
    if pd.api.types.is_bool_dtype(col.dtype) and not col.isna().any():
        return col.to_numpy(bool)
    text = col.astype(object).where(col.notna(), "").astype(str).str.strip().str.lower()
    bad = ~text.isin(_TRUE | _FALSE)
    if bad.any():
        raise InputError(path, f"column 'interrupted' has {text[bad].iloc[0]!r}, not true/false")
    return text.isin(_TRUE).to_numpy()


def _numeric(path: Path, df: pd.DataFrame, cols: tuple[str, ...]) -> None:
    for c in cols:
        try:
            df[c] = pd.to_numeric(df[c], errors="raise").astype(float)
        except (ValueError, TypeError):
            raise InputError(path, f"column {c!r} is not numeric") from None


def trace_from_poses_table(
    path: Path, df: pd.DataFrame, meta: dict[str, Any], mapping: LogMapping
) -> Trace:
    """A poses-shape table → :class:`Trace`."""
    df = df.copy()
    if "action" not in df.columns:
        df = _with_sibling_actions(path, df)
    stamps = pd.api.types.is_datetime64_any_dtype(df["t"])
    if stamps:  # integer-nanosecond timestamps (ermtrace convert writes them): kept exact
        if df["t"].isna().any():
            raise InputError(path, "column 't' has missing times")
        col = df["t"]
        if col.dt.tz is not None:
            col = col.dt.tz_convert("UTC").dt.tz_localize(None)
        t_ns = col.astype("datetime64[ns]").astype(np.int64).to_numpy()
        df["t"] = t_ns / NS
    _numeric(path, df, ("t", "x", "y", "yaw"))
    if not np.isfinite(df["t"]).all():
        raise InputError(path, "column 't' has missing or non-finite times")
    if not stamps:
        if (np.abs(df["t"].to_numpy()) >= MAX_SECONDS).any():
            worst = float(df["t"].abs().max())
            raise InputError(
                path,
                f"column 't' has times nanosecond stamps cannot hold (|t| up to {worst:.3g} s; "
                f"at most {MAX_SECONDS:.3g} s, the year 2262)",
            )
        t_ns = np.round(df["t"].to_numpy() * NS).astype(np.int64)
    df["t_ns"] = t_ns
    act_mask = df["action"].notna() & (df["action"].astype(str).str.strip() != "")
    warnings: list[IngestWarning] = []
    acts = df[act_mask]
    msgs = list(
        zip(acts["t_ns"].to_numpy().tolist(), acts["action"].astype(str).tolist(), strict=True)
    )
    actions = actions_from_labels(msgs, path, warnings, source="action column", mapping=mapping)
    if "interrupted" in df.columns:
        # every row is checked, not only the action rows: a 'maybe' anywhere is refused
        every_flag = _flags(path, df["interrupted"])
    if "interrupted" in df.columns and not actions.empty:
        flags = acts.assign(i=every_flag[act_mask.to_numpy()]).groupby("t_ns")["i"].any()
        actions["interrupted"] = actions["t_ns"].map(flags).fillna(False).astype(bool).to_numpy()
    named = df["object"].notna() & (df["object"].astype(str) != "")
    pose_rows = df[named & df["x"].notna()]
    no_x = named & df["x"].isna() & ~act_mask
    if no_x.any():
        warnings.append(
            IngestWarning(
                WarningKind.DROPPED,
                "x",
                f"{int(no_x.sum())} row(s) with an object but no x dropped",
            )
        )
    if (pose_rows["yaw"].abs() > 2 * np.pi + 1e-9).any():
        warnings.append(
            IngestWarning(
                WarningKind.UNITS,
                "yaw",
                "yaw has values beyond ±2π: the poses shape expects radians",
            )
        )
    n_objects = pose_rows["object"].nunique()
    if n_objects > MAX_POSE_OBJECTS:
        raise InputError(
            path,
            f"the poses table names {n_objects:,} objects; at most {MAX_POSE_OBJECTS:,} are "
            "read (each is resampled on its own: the read would take hours)",
        )
    frames = []
    shown_from: dict[str, str] = {}
    for name, g in pose_rows.groupby("object", sort=False):
        shown = ROBOT if name == ROBOT else mapping.display_name(str(name))
        if shown in shown_from:
            raise InputError(
                path, f"objects {shown_from[shown]!r} and {str(name)!r} both map to {shown!r}"
            )
        shown_from[shown] = str(name)
        _one_body(path, str(name), g)
        frames.append(
            clean_samples(
                shown,
                g["t_ns"].to_numpy(np.int64),
                g["x"].to_numpy(float),
                g["y"].to_numpy(float),
                g["yaw"].to_numpy(float),
                np.ones(len(g)),
                warnings,
            )
        )
    poses = pd.concat(frames, ignore_index=True) if frames else empty_poses()
    if ROBOT not in set(poses["object"]):
        raise InputError(
            path, f"no rows with object == {ROBOT!r}: the learning robot's poses are missing"
        )
    objects = sorted(set(poses["object"]) - {ROBOT})
    return Trace(
        poses=poses,
        actions=actions,
        metadata=meta,
        warnings=warnings,
        expected_objects=[ROBOT, *objects],
        resolved={
            "robot": "object == 'robot'",
            "objects": {o: f"object == {o!r}" for o in objects},
            "actions": "action column",
        },
    )


def _one_body(path: Path, name: str, rows: pd.DataFrame) -> None:
    """Refuse an object whose rows hold two bodies (two poses at many of its times).

    A log's own duplicates are rare and collapse with a warning; when a tenth of an
    object's times carry two poses a centimetre or more apart, two bodies share the
    name (e.g. a box named ``robot``) and merging them would corrupt the track.
    """
    if len(rows) < 10:
        return
    g = rows[["t_ns", "x", "y"]]
    first = g.groupby("t_ns")[["x", "y"]].agg(["min", "max"])
    spread = np.hypot(
        first[("x", "max")] - first[("x", "min")], first[("y", "max")] - first[("y", "min")]
    )
    clash = int((spread > 0.01).sum())
    if clash and clash >= 0.1 * len(first):
        raise InputError(
            path,
            f"object {name!r} has two different poses at {clash:,} of its {len(first):,} times: "
            "two bodies share that name",
        )


def sibling(path: Path, table: str) -> Path:
    """``run.poses.parquet`` → ``run.<table>.parquet`` (named up to the first dot)."""
    return path.with_name(f"{path.name.split('.')[0]}.{table}{path.suffix}")


def _with_sibling_actions(path: Path, df: pd.DataFrame) -> pd.DataFrame:
    """A poses table without an ``action`` column takes its actions from the sibling
    ``<name>.actions.parquet|csv`` (``t, action[, interrupted]``), as simgen writes them."""
    side = sibling(path, "actions")
    if not side.is_file():
        raise InputError(
            path,
            f"poses table has no 'action' column and no {side.name} beside it: the steps cannot be found",
        )
    acts, _ = read_table(side, "parquet" if side.suffix == ".parquet" else "csv")
    if not {"t", "action"} <= set(acts.columns):
        raise InputError(side, "actions table needs columns 't' and 'action'")
    rows = pd.DataFrame(
        {
            "t": acts["t"],
            "object": None,
            "x": np.nan,
            "y": np.nan,
            "yaw": np.nan,
            "action": acts["action"],
        }
    )
    if "interrupted" in acts.columns:
        rows["interrupted"] = _flags(side, acts["interrupted"])
        df = df.assign(interrupted=None)
    return pd.concat([df.assign(action=None), rows], ignore_index=True)


def simgen_siblings(path: Path) -> tuple[pd.DataFrame, pd.DataFrame] | None:
    """simgen's Parquet run: the poses and actions listed under ``simgen.tables``."""
    if path.suffix != ".parquet":
        return None
    try:
        kv = pq.ParquetFile(path).schema_arrow.metadata or {}
    except Exception:
        return None
    listing = loads_json(kv.get(b"simgen.tables", b"{}"), path, "Parquet metadata 'simgen.tables'")
    if not isinstance(listing, dict) or not {"poses", "actions"} <= set(listing):
        return None
    for role in ("poses", "actions"):
        name = listing[role]
        if not isinstance(name, str) or not name or Path(name).name != name or name in (".", ".."):
            raise InputError(
                path,
                f"Parquet metadata 'simgen.tables' names {role} table {printable(repr(name))}, "
                "which is not a file beside the log",
            )
    poses_p, acts_p = path.with_name(listing["poses"]), path.with_name(listing["actions"])
    if not (poses_p.is_file() and acts_p.is_file()):
        return None
    poses, _ = read_table(poses_p, "parquet")
    actions, _ = read_table(acts_p, "parquet")
    wanted = {
        poses_p: ["t", "object", "x", "y", "yaw"],
        acts_p: ["t", "step", "action", "interrupted"],
    }
    for table_path, table in ((poses_p, poses), (acts_p, actions)):
        missing = [c for c in wanted[table_path] if c not in table.columns]
        if missing:
            raise InputError(
                table_path,
                f"simgen {'poses' if table_path == poses_p else 'actions'} table (named in "
                f"{printable(path.name)}'s 'simgen.tables') lacks column(s) {', '.join(missing)}",
            )
    return poses[wanted[poses_p]], actions[wanted[acts_p]]


def observations_from_table(
    path: Path, df: pd.DataFrame, mapping: LogMapping
) -> tuple[pd.DataFrame, list[IngestWarning]]:
    """An observations-shape table, validated: integer steps, finite numbers, named actions."""
    df = df.copy()
    warnings: list[IngestWarning] = []
    _numeric(path, df, ("dist", "ang"))
    try:
        steps = pd.to_numeric(df["step"], errors="raise")
    except (ValueError, TypeError):
        raise InputError(path, "column 'step' is not numeric") from None
    if steps.isna().any() or (steps != np.round(steps)).any():
        raise InputError(path, "column 'step' must hold whole numbers")
    df["step"] = steps.astype(np.int64)
    n_objects = df["object"].nunique()
    if n_objects > MAX_OBSERVATION_OBJECTS:
        raise InputError(
            path,
            f"the observations table names {n_objects:,} objects; at most "
            f"{MAX_OBSERVATION_OBJECTS:,} are read (each is a learning set of its own)",
        )
    df["object"] = df["object"].astype(str).map(mapping.display_name).astype(str)
    if (df["object"] == ROBOT).any():
        raise InputError(
            path,
            f"observation rows name an object {ROBOT!r}, the learning robot's own name "
            "(observations are of the other objects); rename it",
        )
    missing = df["action"].isna() | (df["action"].astype(str).str.strip() == "")
    if missing.any():
        raise InputError(
            path,
            f"column 'action' is empty in {int(missing.sum()):,} row(s) "
            f"(first at step {int(df.loc[missing, 'step'].iloc[0])}): every step needs an action",
        )
    # the log's own labels, renamed or merged by the mapping's [actions] where it names them
    df["action"] = df["action"].astype(str).map(mapping.action_label).astype(str)
    finite = np.isfinite(df["dist"]) & np.isfinite(df["ang"])
    if (~finite).any():
        warnings.append(
            IngestWarning(
                WarningKind.DROPPED,
                None,
                f"{int((~finite).sum())} observation(s) with NaN/inf dist or ang dropped",
            )
        )
        df = df[finite]
    if (df["dist"] < 0).any():
        raise InputError(path, "column 'dist' has negative distances")
    dup = df.duplicated(["step", "object"], keep="last")
    if dup.any():
        warnings.append(
            IngestWarning(
                WarningKind.DROPPED,
                None,
                f"{int(dup.sum())} duplicate (step, object) row(s); the last of each kept",
            )
        )
        df = df[~dup]
    ang = df["ang"].to_numpy(float)
    if ((ang <= -180) | (ang > 180)).any():
        warnings.append(
            IngestWarning(WarningKind.REPAIRED, "ang", "ang outside (-180, 180] wrapped")
        )
        w = np.mod(ang + 180.0, 360.0) - 180.0
        df["ang"] = np.where(w <= -180.0, 180.0, w)
    if "interrupted" in df.columns:
        df["interrupted"] = _flags(path, df["interrupted"])
    else:
        df["interrupted"] = False
    cols = [*OBS_COLUMNS] + (["behaviour"] if "behaviour" in df.columns else []) + ["interrupted"]
    out = df[cols].sort_values(["step", "object"], kind="stable", ignore_index=True)
    return out, warnings


def test_set_for(path: Path) -> pd.DataFrame | None:
    return sidecar_test_set(path)
