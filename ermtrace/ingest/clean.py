"""The clean stage: pose samples per body → the canonical pose table.

What is cleaned, each with a warning (``docs/ingest.md``, "Damaged or odd input"):
non-finite poses and zero quaternions dropped, quaternions of another length
normalised, samples sorted when time goes backwards, duplicate stamps collapsed to the
last sample; a body whose header stamps are all zero is timed by the recording time.
Renames apply here, so two raw names that map to one object are refused.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from ermtrace.errors import InputError
from ermtrace.geometry import canonical_yaw
from ermtrace.ingest.mapping import ROBOT, LogMapping
from ermtrace.ingest.samples import NS, Samples
from ermtrace.ingest.warning import IngestWarning, WarningKind

QUAT_TOLERANCE = 1e-3
"""How far a quaternion's length may be from 1 before its normalisation is warned about."""


def poses_frame(
    raw: dict[str, Samples],
    mapping: LogMapping,
    path: Path,
    warnings: list[IngestWarning],
    static: set[str] | None = None,
) -> pd.DataFrame:
    """Per-object samples (stamp, x, y, yaw, quaternion norm, recording time) → the canonical pose
    table, cleaned, with renames applied. A body whose header stamps are all zero (a
    driver that never sets them) is timed by the recording time instead."""
    frames = []
    seen_names: dict[str, str] = {}
    for raw_name, rows in raw.items():
        name = ROBOT if raw_name == ROBOT else mapping.display_name(raw_name)
        if name in seen_names and seen_names[name] != raw_name:
            raise InputError(
                path, f"objects {seen_names[name]!r} and {raw_name!r} both map to {name!r}"
            )
        seen_names[name] = raw_name
        t_ns, log_ns = rows.column("t"), rows.column("log")
        if len(t_ns) and not t_ns.any() and log_ns.any() and name not in (static or ()):
            warnings.append(
                IngestWarning(
                    WarningKind.CLOCK,
                    name,
                    f"{name}: header stamps are all zero; recording times used",
                )
            )
            t_ns = log_ns
        frames.append(
            clean_samples(
                name,
                t_ns,
                rows.column("x"),
                rows.column("y"),
                rows.column("yaw"),
                rows.column("norm"),
                warnings,
            )
        )
    if not frames:
        return empty_poses()
    return pd.concat(frames, ignore_index=True)


def empty_poses() -> pd.DataFrame:
    """The canonical pose table with no row."""
    return pd.DataFrame(
        {
            "t": pd.Series(dtype=float),
            "object": pd.Series(dtype=str),
            "x": pd.Series(dtype=float),
            "y": pd.Series(dtype=float),
            "yaw": pd.Series(dtype=float),
            "t_ns": pd.Series(dtype=np.int64),
        }
    )


def clean_samples(
    name: str,
    t_ns: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    yaw: np.ndarray,
    quat_norm: np.ndarray,
    warnings: list[IngestWarning],
) -> pd.DataFrame:
    """Drop non-finite and zero-quaternion samples, sort, collapse duplicate stamps."""

    def warn(kind: WarningKind, message: str) -> None:
        warnings.append(IngestWarning(kind, name, message))

    ok = np.isfinite(x) & np.isfinite(y) & np.isfinite(yaw) & np.isfinite(quat_norm)
    if (~ok).any():
        warn(WarningKind.DROPPED, f"{name}: {int((~ok).sum())} pose(s) with NaN/inf values dropped")
    zero = ok & (quat_norm < 1e-9)
    if zero.any():
        warn(
            WarningKind.DROPPED,
            f"{name}: {int(zero.sum())} pose(s) with a zero quaternion dropped",
        )
    ok &= ~zero
    off = ok & (np.abs(quat_norm - 1.0) > QUAT_TOLERANCE)
    if off.any():
        warn(
            WarningKind.REPAIRED,
            f"{name}: {int(off.sum())} quaternion(s) not unit length (norm up to "
            f"{float(np.max(np.abs(quat_norm[off] - 1.0))) + 1:.3g}); yaw taken from the normalised rotation",
        )
    t_ns, x, y, yaw = t_ns[ok], x[ok], y[ok], yaw[ok]
    if len(t_ns) > 1 and (np.diff(t_ns) < 0).any():
        n_back = int((np.diff(t_ns) < 0).sum())
        warn(
            WarningKind.CLOCK,
            f"{name}: time goes backwards {n_back} time(s); samples sorted by time",
        )
    order = np.argsort(t_ns, kind="stable")
    t_ns, x, y, yaw = t_ns[order], x[order], y[order], yaw[order]
    if len(t_ns) > 1:
        # keep the last sample received for each stamp
        last = np.append(t_ns[1:] != t_ns[:-1], True)
        n_dup = int((~last).sum())
        if n_dup:
            warn(
                WarningKind.DROPPED,
                f"{name}: {n_dup} duplicate timestamp(s); the last sample of each kept",
            )
            t_ns, x, y, yaw = t_ns[last], x[last], y[last], yaw[last]
    return pd.DataFrame(
        {
            "t": t_ns / NS,
            "object": pd.Series([name] * len(t_ns), dtype=str),
            "x": x,
            "y": y,
            "yaw": canonical_yaw(yaw),
            "t_ns": t_ns,
        }
    )
