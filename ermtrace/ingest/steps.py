"""Steps from action starts, poses at step boundaries, and the observations table.

A step runs from one action start to the next. Each object's pose at a boundary is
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

from ermtrace.geometry import canonical_yaw, dist_ang, wrap_radians
from ermtrace.ingest.mapping import ROBOT
from ermtrace.ingest.trace import NS, Trace


@dataclass
class StepResult:
    observations: pd.DataFrame
    gaps: int
    warnings: list[str]
    examples: dict[str, int]


def poses_at(
    t_ns: np.ndarray, x: np.ndarray, y: np.ndarray, yaw: np.ndarray, at_ns: np.ndarray, max_age_ns: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(x, y, yaw, ok)`` at each time in ``at_ns`` from samples sorted by ``t_ns``.

    A time equal to a sample's stamp gets that sample's values as they are (no
    ``a + 0 * (b - a)`` rounding), so logs sampled at the action starts give the
    poses themselves.
    """
    n = len(at_ns)
    if len(t_ns) == 0:
        nan = np.full(n, np.nan)
        return nan, nan.copy(), nan.copy(), np.zeros(n, dtype=bool)
    hi = np.searchsorted(t_ns, at_ns, side="left")
    lo = hi - 1
    hi_c = np.clip(hi, 0, len(t_ns) - 1)
    lo_c = np.clip(lo, 0, len(t_ns) - 1)
    big = np.iinfo(np.int64).max
    d_hi = np.where(hi < len(t_ns), t_ns[hi_c] - at_ns, big)
    d_lo = np.where(lo >= 0, at_ns - t_ns[lo_c], big)
    ok_hi = d_hi <= max_age_ns
    ok_lo = d_lo <= max_age_ns
    ok = ok_hi | ok_lo
    exact = d_hi == 0
    both = ok_hi & ok_lo & ~exact
    use_hi = ok_hi & (~ok_lo | (d_hi <= d_lo))
    pick = np.where(use_hi, hi_c, lo_c)
    ox, oy, oyaw = x[pick].copy(), y[pick].copy(), yaw[pick].copy()
    if both.any():
        a, b = lo_c[both], hi_c[both]
        w = (at_ns[both] - t_ns[a]) / (t_ns[b] - t_ns[a])
        ox[both] = x[a] + w * (x[b] - x[a])
        oy[both] = y[a] + w * (y[b] - y[a])
        oyaw[both] = canonical_yaw(yaw[a] + w * wrap_radians(yaw[b] - yaw[a]))
    ox[~ok] = np.nan
    oy[~ok] = np.nan
    oyaw[~ok] = np.nan
    return ox, oy, oyaw, ok


def observe(trace: Trace, max_age: float, behaviours: dict[str, str] | None = None) -> StepResult:
    """The observations table of ``trace`` (see ``docs/architecture.md``)."""
    warnings: list[str] = []
    actions = trace.actions
    at = actions["t_ns"].to_numpy(dtype=np.int64)
    n_steps = len(at)
    max_age_ns = round(max_age * NS)
    groups = {name: g for name, g in trace.poses.groupby("object", sort=False)}
    for name in trace.expected_objects:
        if name not in groups:
            warnings.append(f"{name}: never seen (no valid pose in the log)")
    if n_steps == 0:
        warnings.append("no actions: the log has no steps, so no observations")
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

    def at_steps(g: pd.DataFrame) -> tuple[np.ndarray, ...]:
        return poses_at(
            g["t_ns"].to_numpy(np.int64),
            g["x"].to_numpy(float),
            g["y"].to_numpy(float),
            g["yaw"].to_numpy(float),
            at,
            max_age_ns,
        )

    rx, ry, ryaw, rok = at_steps(groups[ROBOT])
    robot_t = groups[ROBOT]["t_ns"].to_numpy(np.int64)
    if not rok.any() and (at[-1] < robot_t[0] or at[0] > robot_t[-1]):
        warnings.append(
            f"action times ({at[0] / NS:.3f}..{at[-1] / NS:.3f} s) and robot pose times "
            f"({robot_t[0] / NS:.3f}..{robot_t[-1] / NS:.3f} s) do not overlap: different clocks? "
            "try stamp = 'log' (recording time for poses)"
        )
    if (~rok).any():
        warnings.append(
            f"robot: pose missing at {int((~rok).sum())} of {n_steps} steps (no sample within {max_age:g} s); "
            "no object is observed at those steps"
        )
    steps = actions["step"].to_numpy(np.int64)
    labels = actions["action"].to_numpy(dtype=object)
    parts = []
    gaps = 0
    examples: dict[str, int] = {}
    for name in sorted(n for n in groups if n != ROBOT):
        g = groups[name]
        ox, oy, _, ook = at_steps(g)
        ok = ook & rok
        miss = int((~ok).sum())
        gaps += miss
        if miss:
            first, last = g["t"].iloc[0], g["t"].iloc[-1]
            warnings.append(
                f"{name}: missing at {miss} of {n_steps} steps (no sample within {max_age:g} s; "
                f"seen {first:.3f}..{last:.3f} s)"
            )
        dist, ang = dist_ang(rx, ry, ryaw, ox, oy)
        examples[name] = int((ok[:-1] & ok[1:]).sum()) if n_steps > 1 else 0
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
    return StepResult(_finish(obs, actions, behaviours), gaps, warnings, examples)


def _finish(obs: pd.DataFrame, actions: pd.DataFrame, behaviours: dict[str, str] | None) -> pd.DataFrame:
    """Add ``interrupted`` from the actions and ``behaviour`` when labels are known."""
    inter = dict(zip(actions["step"].to_numpy(), actions["interrupted"].to_numpy(bool), strict=True))
    obs["interrupted"] = np.array([inter.get(int(s), False) for s in obs["step"]], dtype=bool)
    if behaviours:
        obs["behaviour"] = pd.Series(
            [behaviours.get(o) for o in obs["object"]], dtype=str, index=obs.index
        )
    obs["step"] = obs["step"].astype(np.int64)
    cols = ["step", "object", "dist", "ang", "action"] + (["behaviour"] if behaviours else []) + ["interrupted"]
    return obs[cols]
