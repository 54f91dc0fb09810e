"""The actions stage: action starts numbered as steps, and the interrupted marks.

Steps come from the action topic's labels (:func:`actions_from_labels`, used as they
are or renamed by the mapping's ``[actions]``) or from velocity commands
(:mod:`ermtrace.ingest.cmdvel`, discretised by :mod:`ermtrace.ingest.actionbins`);
a step is interrupted when the bumper is pressed during it (:func:`mark_interrupted`).
The observations at the step starts are :mod:`ermtrace.ingest.steps`' job.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ermtrace.errors import InputError
from ermtrace.ingest.actionbins import bins_problems
from ermtrace.ingest.cmdvel import Segmentation, segment
from ermtrace.ingest.mapping import LogMapping
from ermtrace.ingest.samples import NS
from ermtrace.ingest.topics import TopicPlan
from ermtrace.ingest.warning import IngestWarning, WarningKind


def actions_of(
    plan: TopicPlan,
    mapping: LogMapping,
    labels: list[tuple[int, str]],
    twists: list[tuple[int, float, float]],
    path: Path,
    warnings: list[IngestWarning],
    problems: list[str],
) -> tuple[pd.DataFrame, Segmentation | None]:
    """The action steps, from the planned action topic's ``labels`` or else from the
    velocity commands ``twists`` (then with their segmentation); a label problem joins
    ``problems``, to be reported with the mapping's other problems."""
    if not plan.action_topic:
        if mapping.action_bins is not None and twists:
            bad = bins_problems(mapping.action_bins, twists, mapping.actions)
            if bad:
                problems += bad
                return empty_actions(), None
        try:
            seg = segment(twists, mapping)
        except InputError as exc:  # a step_period the commands cannot hold
            problems.append(exc.message)
            return empty_actions(), None
        warnings += seg.warnings
        return actions_frame(seg.starts_ns, seg.labels), seg
    try:
        actions = actions_from_labels(
            labels, path, warnings, source=plan.action_topic, mapping=mapping
        )
    except InputError as exc:
        problems.append(exc.message)
        actions = empty_actions()
    return actions, None


def empty_actions() -> pd.DataFrame:
    """The actions table with no row."""
    return pd.DataFrame(
        {
            "t": pd.Series(dtype=float),
            "step": pd.Series(dtype=np.int64),
            "action": pd.Series(dtype=str),
            "interrupted": pd.Series(dtype=bool),
            "t_ns": pd.Series(dtype=np.int64),
        }
    )


def actions_from_labels(
    msgs: list[tuple[int, str]],
    path: Path,
    warnings: list[IngestWarning],
    source: str = "actions",
    mapping: LogMapping | None = None,
) -> pd.DataFrame:
    """Action labels at their start times → numbered steps (sorted, duplicates collapsed).

    Labels are the log's own (stripped, lower-cased), renamed or merged by
    ``mapping.actions`` where it names them; an empty label is an error, with the
    count of such messages.
    """
    if not msgs:
        return empty_actions()
    mapping = mapping or LogMapping()
    labels = [mapping.action_label(a) for _, a in msgs]
    empty = sum(1 for lab in labels if lab is None)
    if empty:
        raise InputError(
            path,
            f"{source}: {empty} action message(s) of {len(msgs)} have an empty label; "
            "every action start needs a name",
        )
    unused = sorted(set(mapping.actions) - {a.strip().lower() for _, a in msgs})
    if unused:
        warnings.append(
            IngestWarning(
                WarningKind.UNUSED_MAPPING,
                source,
                f"[actions] labels never seen on {source}: {', '.join(unused)}",
            )
        )
    t_ns = np.array([t for t, _ in msgs], dtype=np.int64)
    if len(t_ns) > 1 and (np.diff(t_ns) < 0).any():
        warnings.append(
            IngestWarning(
                WarningKind.CLOCK,
                source,
                f"{source}: time goes backwards {int((np.diff(t_ns) < 0).sum())} time(s); actions sorted by time",
            )
        )
    order = np.argsort(t_ns, kind="stable")
    t_ns = t_ns[order]
    lab = np.array(labels, dtype=object)[order]
    if len(t_ns) > 1:
        last = np.append(t_ns[1:] != t_ns[:-1], True)
        if (~last).any():
            warnings.append(
                IngestWarning(
                    WarningKind.DROPPED,
                    source,
                    f"{source}: {int((~last).sum())} action(s) share a start time with a later one; the last kept",
                )
            )
            t_ns, lab = t_ns[last], lab[last]
    return actions_frame(t_ns, lab)


def actions_frame(t_ns: np.ndarray, labels: np.ndarray) -> pd.DataFrame:
    """Steps ``0, 1, ...`` starting at ``t_ns`` with their labels, none interrupted yet."""
    return pd.DataFrame(
        {
            "t": t_ns / NS,
            "step": np.arange(len(t_ns), dtype=np.int64),
            "action": pd.Series(list(labels), dtype=str),
            "interrupted": np.zeros(len(t_ns), dtype=bool),
            "t_ns": np.asarray(t_ns, dtype=np.int64),
        }
    )


def actions_from_cmd_vel(
    twists: list[tuple[int, float, float]], mapping: LogMapping, warnings: list[IngestWarning]
) -> pd.DataFrame:
    """Steps from velocity commands (:mod:`ermtrace.ingest.cmdvel`); its warnings are appended."""
    seg = segment(twists, mapping)
    warnings += seg.warnings
    return actions_frame(seg.starts_ns, seg.labels)


def mark_interrupted(actions: pd.DataFrame, bumper: list[tuple[int, bool]]) -> pd.DataFrame:
    """A step is interrupted when a bumper message stamped during it, ``[start, next
    start)``, is true (the last step runs to the end of the stream).

    The bumper is read as a sampled state, as simgen and periodic publishers write it;
    a true state carried over from before a start does not count, since an action
    starts only once the previous manoeuvre is over.
    """
    if actions.empty or not bumper:
        return actions
    b = sorted(bumper)
    bt = np.array([x[0] for x in b], dtype=np.int64)
    bv = np.array([x[1] for x in b], dtype=bool)
    starts = actions["t_ns"].to_numpy()
    ends = np.append(starts[1:], np.iinfo(np.int64).max)
    cum = np.concatenate([[0], np.cumsum(bv)])
    lo = np.searchsorted(bt, starts, side="left")
    hi = np.searchsorted(bt, ends, side="left")
    out = actions.copy()
    out["interrupted"] = (cum[hi] - cum[lo]) > 0
    return out


def announced_actions_missing(metadata: dict[str, Any], n_read: int) -> IngestWarning | None:
    """A warning when the log's own metadata (simgen writes ``actions``) announces more
    action steps than were read: the file was most likely cut short."""
    announced = metadata.get("actions")
    if isinstance(announced, bool) or not isinstance(announced, int) or announced <= 0:
        return None
    # simgen logs one action start more than it announces (the observation that closes
    # the last example), so from simgen fewer than announced + 1 means steps were lost;
    # another writer may not log it, and fewer than announced is then the sign
    expected = announced + 1 if metadata.get("generator") == "simgen" else announced
    if n_read >= expected:
        return None
    closing = " (and the closing observation)" if expected > announced else ""
    return IngestWarning(
        WarningKind.TRUNCATED,
        None,
        f"the log's metadata announces {announced:,} actions{closing} but {n_read:,} action "
        f"start(s) were read: data lost, the file was cut short or damaged",
    )
