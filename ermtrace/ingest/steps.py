"""Steps from action starts, poses at step boundaries, and the observations table.

A step runs from one action start to the next. A body from a static transform
(``/tf_static``) has the same pose at every step. Each other body's pose at a boundary is
interpolated between the samples on either side (yaw on the circle). If the nearest
sample is more than ``max_age`` seconds away the object is missing at that step (a
gap: no row, hence no example for it at that step or the one before); if only one
side is within ``max_age`` that sample is used as is, so nothing is interpolated
across a hole in the data.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from ermtrace.geometry import dist_ang
from ermtrace.ingest.mapping import ROBOT
from ermtrace.ingest.samples import NS
from ermtrace.ingest.sampling import poses_at
from ermtrace.ingest.trace import Trace
from ermtrace.ingest.warning import IngestWarning, WarningKind


@dataclass
class StepResult:
    observations: pd.DataFrame
    gaps: int
    warnings: list[IngestWarning]
    examples: dict[str, int]
    positions: pd.DataFrame | None = None
    """step, object, x, y, t: each object's world position at the steps it is observed
    (the relations about an object's own motion, ``ermtrace/relation.py``)."""


def observe(trace: Trace, max_age: float, behaviours: dict[str, str] | None = None) -> StepResult:
    """The observations table of ``trace`` (see ``docs/architecture.md``)."""
    warnings: list[IngestWarning] = []
    actions = trace.actions
    at = actions["t_ns"].to_numpy(dtype=np.int64)
    n_steps = len(at)
    max_age_ns = round(max_age * NS)
    groups = {name: g for name, g in trace.poses.groupby("object", sort=False)}
    for name in trace.expected_objects:
        if name not in groups:
            warnings.append(
                IngestWarning(
                    WarningKind.NEVER_SEEN, name, f"{name}: never seen (no valid pose in the log)"
                )
            )
    if n_steps == 0:
        warnings.append(
            IngestWarning(
                WarningKind.NO_STEPS, None, "no actions: the log has no steps, so no observations"
            )
        )
    columns = {
        "step": pd.Series(dtype=np.int64),
        "object": pd.Series(dtype=str),
        "dist": pd.Series(dtype=float),
        "ang": pd.Series(dtype=float),
        "action": pd.Series(dtype=str),
    }
    if ROBOT not in groups or n_steps == 0:
        obs = pd.DataFrame(columns)
        return StepResult(_finish(obs, actions, behaviours), 0, warnings, {})

    def at_steps(g: pd.DataFrame, static: bool = False) -> tuple[np.ndarray, ...]:
        if (
            static
        ):  # a static transform holds for all time: the last one published before, else the first
            t = g["t_ns"].to_numpy(np.int64)
            i = np.clip(np.searchsorted(t, at, side="right") - 1, 0, len(t) - 1)
            cols = [g[c].to_numpy(float)[i] for c in ("x", "y", "yaw")]
            return (*cols, np.ones(len(at), dtype=bool))
        return poses_at(
            g["t_ns"].to_numpy(np.int64),
            g["x"].to_numpy(float),
            g["y"].to_numpy(float),
            g["yaw"].to_numpy(float),
            at,
            max_age_ns,
        )

    rx, ry, ryaw, rok = at_steps(groups[ROBOT], ROBOT in trace.static_objects)
    robot_t = groups[ROBOT]["t_ns"].to_numpy(np.int64)
    if not rok.any() and (at[-1] < robot_t[0] or at[0] > robot_t[-1]):
        warnings.append(
            IngestWarning(
                WarningKind.CLOCK,
                None,
                f"action times ({at[0] / NS:.3f}..{at[-1] / NS:.3f} s) and robot pose times "
                f"({robot_t[0] / NS:.3f}..{robot_t[-1] / NS:.3f} s) do not overlap: different clocks? "
                "try stamp = 'log' (recording time for poses)",
            )
        )
    if (~rok).any():
        warnings.append(
            IngestWarning(
                WarningKind.GAP,
                ROBOT,
                f"robot: pose missing at {int((~rok).sum())} of {n_steps} steps (no sample within {max_age:g} s); "
                "no object is observed at those steps",
            )
        )
    steps = actions["step"].to_numpy(np.int64)
    labels = actions["action"].to_numpy(dtype=object)
    parts = []
    where = []
    gaps = 0
    examples: dict[str, int] = {}
    for name in sorted(n for n in groups if n != ROBOT):
        g = groups[name]
        ox, oy, _, ook = at_steps(g, name in trace.static_objects)
        ok = ook & rok
        miss = int((~ok).sum())
        gaps += miss
        if miss:
            first, last = g["t"].iloc[0], g["t"].iloc[-1]
            warnings.append(
                IngestWarning(
                    WarningKind.GAP,
                    name,
                    f"{name}: missing at {miss} of {n_steps} steps (no sample within {max_age:g} s; "
                    f"seen {first:.3f}..{last:.3f} s)",
                )
            )
        dist, ang = dist_ang(rx, ry, ryaw, ox, oy)
        examples[name] = int((ok[:-1] & ok[1:]).sum()) if n_steps > 1 else 0
        where.append(
            pd.DataFrame(
                {"step": steps[ok], "object": name, "x": ox[ok], "y": oy[ok], "t": at[ok] / NS}
            )
        )
        parts.append(
            pd.DataFrame(
                {
                    "step": steps[ok],
                    "object": pd.Series([name] * int(ok.sum()), dtype=str),
                    "dist": dist[ok],
                    "ang": ang[ok],
                    "action": pd.Series(list(labels[ok]), dtype=str),
                }
            )
        )
    obs = pd.concat(parts, ignore_index=True) if parts else pd.DataFrame(columns)
    obs = obs.sort_values(["step", "object"], kind="stable", ignore_index=True)
    positions = pd.concat(where, ignore_index=True) if where else None
    return StepResult(_finish(obs, actions, behaviours), gaps, warnings, examples, positions)


def _finish(
    obs: pd.DataFrame, actions: pd.DataFrame, behaviours: dict[str, str] | None
) -> pd.DataFrame:
    """Add ``interrupted`` from the actions and ``behaviour`` when labels are known."""
    inter = dict(
        zip(actions["step"].to_numpy(), actions["interrupted"].to_numpy(bool), strict=True)
    )
    obs["interrupted"] = np.array([inter.get(int(s), False) for s in obs["step"]], dtype=bool)
    if behaviours:
        obs["behaviour"] = pd.Series(
            [behaviours.get(o) for o in obs["object"]], dtype=str, index=obs.index
        )
    obs["step"] = obs["step"].astype(np.int64)
    cols = (
        ["step", "object", "dist", "ang", "action"]
        + (["behaviour"] if behaviours else [])
        + ["interrupted"]
    )
    return obs[cols]
