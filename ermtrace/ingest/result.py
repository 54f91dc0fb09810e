"""What ingest hands on: the :class:`IngestResult`, made from a trace or from a table.

:func:`from_trace` observes a :class:`~ermtrace.ingest.trace.Trace` at its step starts
(:mod:`ermtrace.ingest.steps`) and adds the behaviour labels; :func:`from_observations`
takes an observations table as it is. Both add the warnings about labels, and the
result decides by kind what ``--strict`` refuses (:mod:`ermtrace.ingest.warning`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from ermtrace.errors import InputError
from ermtrace.files import sha256_file
from ermtrace.ingest.actions import announced_actions_missing
from ermtrace.ingest.mapping import ROBOT, LogMapping
from ermtrace.ingest.readers.base import TopicInfo
from ermtrace.ingest.steps import observe
from ermtrace.ingest.trace import Trace
from ermtrace.ingest.warning import CUT_KINDS, IngestWarning, WarningKind, strict_refusals


@dataclass
class IngestResult:
    """What ingest hands to the engine (contract: ``docs/architecture.md``).

    Beyond the contract: ``topics`` (every topic of a message log), ``resolved`` (what
    the mapping matched), ``examples`` (examples per object), ``time_span`` (s).
    ``warnings`` are :class:`~ermtrace.ingest.warning.IngestWarning` records; their
    ``str`` is the text shown and written.
    """

    observations: pd.DataFrame
    test_set: pd.DataFrame | None
    metadata: dict[str, Any]
    behaviours: dict[str, str] | None
    warnings: list[IngestWarning]
    gaps: int
    source: dict[str, Any]
    poses: pd.DataFrame
    actions: pd.DataFrame
    topics: list[TopicInfo] = field(default_factory=list)
    resolved: dict[str, Any] = field(default_factory=dict)
    examples: dict[str, int] = field(default_factory=dict)
    time_span: tuple[float, float] | None = None
    positions: pd.DataFrame | None = None
    """step, object, x, y, t: the objects' own world positions at the step starts
    (``ermtrace/relation.py``'s motion columns); None when not computed."""

    def read_summary(self) -> str:
        """What was read, in words, for errors that come after reading ("3 action steps,
        8 objects, 1,204 pose samples read; log cut short ...")."""
        steps = int(self.observations["step"].nunique()) if len(self.observations) else 0
        objects = int(self.observations["object"].nunique()) if len(self.observations) else 0
        parts = [
            f"{steps:,} action step{'s' * (steps != 1)}",
            f"{objects:,} object{'s' * (objects != 1)}",
        ]
        if len(self.poses):
            parts.append(f"{len(self.poses):,} pose sample{'s' * (len(self.poses) != 1)}")
        text = ", ".join(parts) + " read"
        cut = [w for w in self.warnings if w.kind in CUT_KINDS]
        return f"{text}; {cut[0]}" if cut else text

    def check_strict(self, strict: bool) -> None:
        """Under ``--strict`` the warnings of the kinds it refuses are errors: raise on the
        first one (decided by kind, :data:`~ermtrace.ingest.warning.STRICT_KINDS`)."""
        refused = strict_refusals(self.warnings) if strict else []
        if refused:
            more = len(refused) - 1
            tail = f" (and {more} more warning{'s' * (more != 1)})" if more else ""
            raise InputError(self.source.get("path"), f"{refused[0]}{tail} [--strict]")


def behaviours_of(metadata: dict[str, Any], mapping: LogMapping) -> dict[str, str] | None:
    """Behaviour labels: the log's metadata overlaid by the mapping's, by display name."""
    out: dict[str, str] = {}
    meta_b = metadata.get("behaviours")
    if isinstance(meta_b, dict):
        out.update({mapping.display_name(str(k)): str(v) for k, v in meta_b.items()})
    out.update({mapping.display_name(k): v for k, v in mapping.all_behaviours().items()})
    out.pop(ROBOT, None)
    return out or None


def from_trace(
    trace: Trace,
    mapping: LogMapping,
    source: dict[str, Any],
    time_span: tuple[float, float] | None,
) -> IngestResult:
    """The observations of ``trace`` at its step starts, with labels and every warning
    (the trace's first, then the observations')."""
    behaviours = behaviours_of(trace.metadata, mapping)
    steps = observe(trace, mapping.max_age, behaviours)
    short = announced_actions_missing(trace.metadata, len(trace.actions))
    if short:
        steps.warnings.append(short)
    if behaviours:
        unlabelled = sorted(set(steps.observations["object"].unique()) - set(behaviours))
        if unlabelled:
            steps.warnings.append(
                IngestWarning(
                    WarningKind.UNLABELLED,
                    None,
                    f"no behaviour label for: {', '.join(unlabelled)}",
                )
            )
        known = set(trace.poses["object"].unique()) | set(trace.expected_objects)
        strangers = sorted(set(mapping.all_behaviours()) - known - {ROBOT})
        strangers = [
            mapping.display_name(o) for o in strangers if mapping.display_name(o) not in known
        ]
        if strangers:
            steps.warnings.append(
                IngestWarning(
                    WarningKind.UNUSED_MAPPING,
                    "behaviours",
                    f"behaviour labels for objects not in the log ignored: {', '.join(strangers)} "
                    f"(objects: {', '.join(sorted(known - {ROBOT})) or 'none'})",
                )
            )
    if time_span is None and not trace.poses.empty:
        time_span = (float(trace.poses["t"].min()), float(trace.poses["t"].max()))
    return IngestResult(
        observations=steps.observations,
        test_set=trace.test_set,
        metadata=trace.metadata,
        behaviours=behaviours,
        warnings=trace.warnings + steps.warnings,
        gaps=steps.gaps,
        source=source,
        poses=trace.poses[["t", "object", "x", "y", "yaw", "t_ns"]].reset_index(drop=True),
        actions=trace.actions[["t", "step", "action", "interrupted", "t_ns"]].reset_index(
            drop=True
        ),
        topics=trace.topics,
        resolved=trace.resolved,
        examples=steps.examples,
        time_span=time_span,
        positions=steps.positions,
    )


def from_observations(
    obs: pd.DataFrame,
    warnings: list[IngestWarning],
    metadata: dict[str, Any],
    test_set: pd.DataFrame | None,
    mapping: LogMapping,
    source: dict[str, Any],
) -> IngestResult:
    """An observations table as it is (validated by the reader), with labels, examples
    and gaps counted; the poses and actions from simgen's tables beside it, if any."""
    from ermtrace.ingest.readers import tabular

    behaviours = behaviours_of(metadata, mapping)
    if behaviours is None and "behaviour" in obs.columns:
        labelled = obs.dropna(subset=["behaviour"]).drop_duplicates("object")
        behaviours = (
            dict(zip(labelled["object"], labelled["behaviour"].astype(str), strict=True)) or None
        )
    elif behaviours:
        obs["behaviour"] = pd.Series(
            [behaviours.get(o) for o in obs["object"]], dtype=str, index=obs.index
        )
        cols = [c for c in obs.columns if c != "interrupted"] + ["interrupted"]
        obs = obs[cols]
    examples = {}
    for name, g in obs.groupby("object"):
        s = set(g["step"].tolist())
        examples[str(name)] = sum(1 for t in s if t + 1 in s)
    steps_seen = sorted(set(obs["step"].tolist()))
    gaps = 0
    if steps_seen:
        n_steps = steps_seen[-1] - steps_seen[0] + 1
        gaps = sum(n_steps - len(g) for _, g in obs.groupby("object"))
    if gaps:
        warnings.append(
            IngestWarning(
                WarningKind.GAP, None, f"{gaps} (object, step) pair(s) absent from the table"
            )
        )
    siblings = tabular.simgen_siblings(Path(source["path"]))
    if siblings is not None:
        poses, acts = siblings
    else:
        poses = pd.DataFrame({"t": [], "object": pd.Series(dtype=str), "x": [], "y": [], "yaw": []})
        acts = (
            obs.drop_duplicates("step")[["step", "action", "interrupted"]]
            .assign(t=float("nan"))[["t", "step", "action", "interrupted"]]
            .reset_index(drop=True)
        )
    return IngestResult(
        observations=obs,
        test_set=test_set,
        metadata=metadata,
        behaviours=behaviours,
        warnings=warnings,
        gaps=gaps,
        source=source,
        poses=poses,
        actions=acts,
        resolved={"shape": "observations"},
        examples=examples,
    )


def source_entry(p: Path, fmt: str) -> dict[str, Any]:
    """``source``: the file's path, format, SHA-256 and size."""
    digest, size = sha256_file(p)
    return {"path": str(p), "format": fmt, "sha256": digest, "size_bytes": size}
