"""Action steps recovered from velocity commands (``cmd_vel``) alone.

Each command is discretised into a named action by the mapping's bins
(:mod:`ermtrace.ingest.actionbins`, renamed by ``[actions]``). By default that is the
paper's three by the angular velocity: ``left`` above the dead band, ``right`` below
minus it, else ``straight``; a command with both velocities inside the dead band (the
robot stopped) is no action (idle). Consecutive commands with one label form a *run*,
ended by a different label, an idle command, a silence longer than three command
periods, or the end of the log.

- ``cmd_vel_steps = "message"``: every command starts a step.
- ``"change"`` without ``step_period``: one step per run. Equal consecutive actions
  cannot be told apart, so when the runs last whole multiples of a common duration
  a warning suggests the ``step_period`` to set.
- ``"change"`` with ``step_period = P``: a run lasting ``D`` holds ``n = round(D / P)``
  actions; its ``n - 1`` inner starts are the commands nearest ``start + k D / n``
  (drift spread over the run rather than accumulated), so each recovered start is
  within one command period of the true one whatever the jitter. A run farther than
  ``step_tolerance`` (default ``P / 4``) from a whole number of periods is counted
  ambiguous, with a warning. A run cut by the end of the log (or a silence) has no
  known end: it holds one action per period begun, at ``start + k P``.

Steps shorter than ``min_step`` (default ``P / 2``, or none without a period) are
merged into the step before them (a one-command blip of another label, a command
repeated at the very end of an action), with a warning.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ermtrace.errors import InputError
from ermtrace.ingest.mapping import LogMapping
from ermtrace.ingest.warning import IngestWarning, WarningKind

NS = 1_000_000_000
SILENCE_PERIODS = 3
MAX_STEPS_PER_COMMAND = 2
"""A ``step_period`` cutting the runs into more steps than this per command is refused."""


@dataclass
class Run:
    """Consecutive commands with one label: ``[start, end)`` in ns, the command indices."""

    label: str
    start: int
    end: int
    first: int
    last: int  # inclusive
    open_end: bool = False  # ended by the end of the log or a silence: its true end is unknown

    @property
    def duration_s(self) -> float:
        return (self.end - self.start) / NS


@dataclass
class Segmentation:
    """Step starts (ns) and labels, and what was learnt about the command stream."""

    starts_ns: np.ndarray
    labels: np.ndarray
    command_period_s: float | None = None
    runs: list[Run] = field(default_factory=list)
    suggested_period_s: float | None = None
    ambiguous: int = 0
    merged: int = 0
    warnings: list[IngestWarning] = field(default_factory=list)


def _warn(kind: WarningKind, message: str) -> IngestWarning:
    return IngestWarning(kind, "cmd_vel", message)


def discretise(angular: np.ndarray, dead_band: float) -> np.ndarray:
    """Angular velocity (rad/s, CCW positive) → ``left`` / ``straight`` / ``right``."""
    return np.where(
        angular > dead_band, "left", np.where(angular < -dead_band, "right", "straight")
    )


def command_period(t_ns: np.ndarray) -> float | None:
    """Median interval between distinct command times (s), or None with fewer than two."""
    d = np.diff(np.unique(t_ns))
    return float(np.median(d)) / NS if len(d) else None


def runs_of(t_ns: np.ndarray, labels: np.ndarray, moving: np.ndarray, period_ns: int) -> list[Run]:
    """Split the command stream into runs (see the module docstring)."""
    runs: list[Run] = []
    cur: Run | None = None
    silence = SILENCE_PERIODS * period_ns
    for i in range(len(t_ns)):
        t = int(t_ns[i])
        if cur is not None and (
            not moving[i] or labels[i] != cur.label or t - int(t_ns[cur.last]) > silence
        ):
            gap = t - int(t_ns[cur.last]) > silence
            cur.end = int(t_ns[cur.last]) + period_ns if gap else t
            cur.open_end = gap
            runs.append(cur)
            cur = None
        if moving[i] and cur is None:
            cur = Run(str(labels[i]), t, t, i, i)
        elif moving[i] and cur is not None:
            cur.last = i
    if cur is not None:
        cur.end = int(t_ns[cur.last]) + period_ns
        cur.open_end = True
        runs.append(cur)
    return runs


def unswap(runs: list[Run], period_ns: int) -> tuple[list[Run], int]:
    """Undo jitter at an action change: ``A... B A B...`` where the lone ``B`` and the
    lone ``A`` are under half a command period apart is ``A... A | B B...``, the new
    action starting at that first ``B``. Returns the runs and how many were fixed."""
    out: list[Run] = []
    fixed = 0
    i = 0
    while i < len(runs):
        r = runs[i]
        if (
            out
            and i + 2 < len(runs)
            and r.first == r.last
            and runs[i + 1].first == runs[i + 1].last
            and out[-1].label == runs[i + 1].label
            and runs[i + 2].label == r.label
            and runs[i + 1].start - r.start < period_ns / 2
            and out[-1].end == r.start
            and r.end == runs[i + 1].start
            and runs[i + 1].end == runs[i + 2].start
        ):
            out[-1].end, out[-1].last = r.start, runs[i + 1].last
            nxt = runs[i + 2]
            nxt.start, nxt.first = r.start, r.first
            fixed += 1
            i += 2
            continue
        out.append(r)
        i += 1
    return out, fixed


def absorb_blips(runs: list[Run], threshold_s: float) -> tuple[list[Run], int]:
    """Merge runs shorter than ``threshold_s`` into their neighbours.

    A short run with the label of the next full run is that run's first command,
    early (jitter put it before the previous action's last command): the full run then
    starts with it. Other short runs extend the run before them. Returns the runs and
    how many short ones were absorbed.
    """
    limit = round(threshold_s * NS)
    if limit <= 0:
        return runs, 0
    out: list[Run] = []
    absorbed = 0
    i = 0
    while i < len(runs):
        if runs[i].end - runs[i].start >= limit:
            out.append(runs[i])
            i += 1
            continue
        j = i
        while j < len(runs) and runs[j].end - runs[j].start < limit:
            j += 1
        absorbed += j - i
        early = next(
            (k for k in range(i, j) if j < len(runs) and runs[k].label == runs[j].label), None
        )
        if early is not None:
            runs[j].start, runs[j].first = runs[early].start, runs[early].first
            if out:
                out[-1].end = runs[early].start
        elif out:
            out[-1].end, out[-1].last, out[-1].open_end = (
                runs[j - 1].end,
                runs[j - 1].last,
                runs[j - 1].open_end,
            )
        i = j
    return out, absorbed


def suggest_period(runs: list[Run], period_s: float | None) -> float | None:
    """The common duration that every run lasts a whole multiple of, if there is one.

    The shortest group of runs that agree within 25% gives the unit; it is refined
    over all runs and accepted only if each run is within a quarter unit of a
    multiple. Rounded to 0.01 s.
    """
    d = np.array([r.duration_s for r in runs[:-1]] or [r.duration_s for r in runs])
    floor = 2 * (period_s or 0.0)
    d = d[d >= floor] if floor else d
    if len(d) < 2:
        return None
    need = max(2, len(d) // 10)
    for lo in np.sort(d):
        cluster = d[(d >= lo) & (d <= 1.25 * lo)]
        if len(cluster) >= need:
            unit = float(np.median(cluster))
            break
    else:
        return None
    k = np.maximum(1, np.round(d / unit))
    unit = float(d.sum() / k.sum())
    if np.any(np.abs(d / unit - np.round(d / unit)) > 0.25):
        return None
    return round(unit, 2) if unit >= 0.05 else unit


def segment(twists: list[tuple[int, float, float]], mapping: LogMapping) -> Segmentation:
    """Step starts from ``(t_ns, linear.x, angular.z)`` commands."""
    empty = Segmentation(np.empty(0, np.int64), np.empty(0, dtype=object))
    if not twists:
        return empty
    arr = sorted(twists, key=lambda r: r[0])
    warnings: list[IngestWarning] = []
    if arr != list(twists):
        warnings.append(
            _warn(WarningKind.CLOCK, "cmd_vel: time goes backwards; commands sorted by time")
        )
    t_ns = np.array([r[0] for r in arr], dtype=np.int64)
    lin = np.array([r[1] for r in arr], dtype=float)
    ang = np.array([r[2] for r in arr], dtype=float)
    finite = np.isfinite(lin) & np.isfinite(ang)
    if (~finite).any():
        warnings.append(
            _warn(
                WarningKind.DROPPED,
                f"cmd_vel: {int((~finite).sum())} command(s) with NaN/inf dropped",
            )
        )
    t_ns, lin, ang = t_ns[finite], lin[finite], ang[finite]
    if len(t_ns) > 1:  # one command per instant: the first received
        first = np.insert(t_ns[1:] != t_ns[:-1], 0, True)
        t_ns, lin, ang = t_ns[first], lin[first], ang[first]
    labels = mapping.bins.label(lin, ang)
    moving = labels != ""
    if mapping.actions:
        labels = np.array([mapping.actions.get(a, a) for a in labels], dtype=object)
    cp = command_period(t_ns)
    cp_ns = round(cp * NS) if cp else 0
    out = Segmentation(empty.starts_ns, empty.labels, cp, warnings=warnings)
    if not moving.any():
        return out
    if mapping.cmd_vel_steps == "message":
        idx = np.flatnonzero(moving)
        out.starts_ns, out.labels = t_ns[idx], labels[idx].astype(object)
        return out
    runs, swapped = unswap(runs_of(t_ns, labels, moving, cp_ns), cp_ns)
    runs, blips = absorb_blips(runs, mapping.min_step_s)
    out.runs = runs
    out.merged = blips
    if swapped:
        warnings.append(
            _warn(
                WarningKind.SEGMENTATION,
                f"cmd_vel: {swapped} action change(s) where the new action's first command came before the old "
                "one's last (jitter); each step starts at the first command of its action",
            )
        )
    if blips:
        warnings.append(
            _warn(
                WarningKind.SEGMENTATION,
                f"cmd_vel: {blips} run(s) of one action shorter than min_step = {mapping.min_step_s:g} s "
                "merged into their neighbours",
            )
        )
    starts: list[int] = []
    ends: list[int] = []
    labs: list[str] = []
    period = mapping.step_period
    if period is not None:
        _check_step_count(runs, period, mapping.min_step_s, len(t_ns), cp)
    off: list[float] = []
    for r in runs:
        n, spacing = 1, 0.0
        if period is not None and r.open_end:
            n = _open_run_steps(r, period, mapping.min_step_s)
            spacing = period * NS
        elif period is not None:
            n = max(1, math.floor(r.duration_s / period + 0.5))
            spacing = (r.end - r.start) / n
            if abs(r.duration_s - n * period) > (mapping.step_tolerance_s or 0.0):
                off.append(r.duration_s)
        inner = t_ns[r.first : r.last + 1]
        picks = [r.start]
        for k in range(1, n):
            target = r.start + k * spacing
            j = int(np.argmin(np.abs(inner - target)))
            if int(inner[j]) > picks[-1]:
                picks.append(int(inner[j]))
        for a, b in zip(picks, [*picks[1:], r.end], strict=True):
            starts.append(a)
            ends.append(b)
            labs.append(r.label)
    out.ambiguous = len(off)
    if off:
        shown = ", ".join(f"{d:.3f}" for d in off[:6]) + (", ..." if len(off) > 6 else "")
        warnings.append(
            _warn(
                WarningKind.SEGMENTATION,
                f"cmd_vel: {len(off)} of {len(runs)} runs of one action last no whole number of "
                f"step_period = {period:g} s (within step_tolerance {mapping.step_tolerance_s:g} s): {shown} s; "
                "their step counts are rounded",
            )
        )
    keep = _merge_short(
        np.array(starts, np.int64), np.array(ends, np.int64), labs, mapping.min_step_s
    )
    short = len(starts) - int(keep.sum())
    out.merged += short
    if short:
        warnings.append(
            _warn(
                WarningKind.SEGMENTATION,
                f"cmd_vel: {short} step(s) shorter than min_step = {mapping.min_step_s:g} s merged into the step before",
            )
        )
    out.starts_ns = np.array(starts, np.int64)[keep]
    out.labels = np.array(labs, dtype=object)[keep]
    out.suggested_period_s = suggest_period(runs, cp)
    if period is None and out.suggested_period_s is not None:
        multi = sum(1 for r in runs if round(r.duration_s / out.suggested_period_s) >= 2)
        if multi:
            warnings.append(
                _warn(
                    WarningKind.SEGMENTATION,
                    f"cmd_vel: {multi} of {len(runs)} runs of one action last several times "
                    f"{out.suggested_period_s:g} s, so equal consecutive actions merged into one step; "
                    f"if each action lasts {out.suggested_period_s:g} s set step_period = {out.suggested_period_s:g}",
                )
            )
    if cp and len(out.starts_ns) > 1:
        short = int((np.diff(out.starts_ns) < cp_ns / 2).sum())
        if short:
            warnings.append(
                _warn(
                    WarningKind.SEGMENTATION,
                    f"cmd_vel: {short} step(s) shorter than half a command period ({cp:.3g} s); set min_step to merge them",
                )
            )
    return out


def _open_run_steps(r: Run, period: float, min_step: float) -> int:
    """Steps in a run the log (or a silence) cut: the periods begun, not counting a last
    one shorter than ``min_step``."""
    return max(1, math.floor((r.duration_s - min_step) / period + 1e-9) + 1)


def _check_step_count(
    runs: list[Run], period: float, min_step: float, commands: int, command_period: float | None
) -> None:
    """Refuse a ``step_period`` that would cut the runs into more steps than
    :data:`MAX_STEPS_PER_COMMAND` per command, before any is made: each step starts at a
    command, and a period of 1e-300 s would otherwise loop for ever."""
    wanted = 0.0
    for r in runs:  # in floats: a period of 1e-320 s makes the count overflow an int
        wanted += max(1.0, (r.duration_s - min_step if r.open_end else r.duration_s) / period)
    if wanted > MAX_STEPS_PER_COMMAND * max(commands, 1):
        shortest = f" (the commands come every {command_period:.3g} s)" if command_period else ""
        raise InputError(
            None,
            f"step_period = {period:g} s would cut the {commands:,} cmd_vel commands into "
            f"{wanted:.3g} steps, more than {MAX_STEPS_PER_COMMAND} per command: a step starts "
            f"at a command, so step_period cannot be shorter than the command period{shortest}",
        )


def _merge_short(
    starts: np.ndarray, ends: np.ndarray, labels: list[str], min_step_s: float
) -> np.ndarray:
    """Which steps to keep. A step active for less than ``min_step_s`` joins the step
    before it, or, when the next full step has its label (a command of the new action
    that arrived a little early), that step, which then starts with it. A short first
    step gives way to the next."""
    keep = np.ones(len(starts), dtype=bool)
    if min_step_s <= 0 or len(starts) == 0:
        return keep
    limit = round(min_step_s * NS)
    nxt = np.append(starts[1:], np.iinfo(np.int64).max)
    short = (np.minimum(ends, nxt) - starts) < limit
    i = 0
    while i < len(starts):
        if not short[i]:
            i += 1
            continue
        j = i
        while j < len(starts) and short[j]:
            j += 1
        # steps i..j-1 are short; j (if any) is the next full step
        early = next((k for k in range(i, j) if j < len(starts) and labels[k] == labels[j]), None)
        keep[i:j] = False
        if early is not None:
            keep[early] = True
            keep[j] = False
        i = j + 1 if early is not None else j
    if not keep.any():
        keep[0] = True
    return keep
