"""Log files → canonical trace (poses, actions) → observations table.

``load(path, mapping=None)`` reads any supported log (format sniffed from its bytes)
and returns an :class:`IngestResult`; ``inspect(path, mapping=None)`` shows what a
user needs to write or check a mapping: every topic and tf frame, the candidates per
role, and the mapping's result or all its problems.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from ermtrace.errors import InputError
from ermtrace.files import sha256_file
from ermtrace.ingest.detect import detect_format
from ermtrace.ingest.discover import Discovery, discover, suggest_mapping
from ermtrace.ingest.mapping import ROBOT, Mapping, MappingError, build_mapping, load_mapping_file
from ermtrace.ingest.readers.base import TopicInfo
from ermtrace.ingest.steps import observe
from ermtrace.ingest.trace import Trace, trace_from_source

__all__ = [
    "Discovery",
    "IngestResult",
    "InputError",
    "Inspection",
    "Mapping",
    "MappingError",
    "build_mapping",
    "inspect",
    "load",
    "load_mapping_file",
    "suggest_mapping",
]


@dataclass
class IngestResult:
    """What ingest hands to the engine (contract: ``docs/architecture.md``).

    Beyond the contract: ``topics`` (every topic of a message log), ``resolved`` (what
    the mapping matched), ``examples`` (examples per object), ``time_span`` (s).
    """

    observations: pd.DataFrame
    test_set: pd.DataFrame | None
    metadata: dict[str, Any]
    behaviours: dict[str, str] | None
    warnings: list[str]
    gaps: int
    source: dict[str, Any]
    poses: pd.DataFrame
    actions: pd.DataFrame
    topics: list[TopicInfo] = field(default_factory=list)
    resolved: dict[str, Any] = field(default_factory=dict)
    examples: dict[str, int] = field(default_factory=dict)
    time_span: tuple[float, float] | None = None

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
        lost = [w for w in self.warnings if _is_data_loss(w)]
        return f"{text}; {lost[0]}" if lost else text

    def check_strict(self, strict: bool) -> None:
        """Under ``--strict`` a warning is an error: raise on the first one."""
        if strict and self.warnings:
            more = len(self.warnings) - 1
            tail = f" (and {more} more warning{'s' * (more != 1)})" if more else ""
            raise InputError(self.source.get("path"), f"{self.warnings[0]}{tail} [--strict]")


def announced_actions_missing(metadata: dict[str, Any], n_read: int) -> str | None:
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
    return (
        f"the log's metadata announces {announced:,} actions{closing} but {n_read:,} action "
        f"start(s) were read: data lost, the file was cut short or damaged"
    )


def _is_data_loss(warning: str) -> bool:
    text = warning.lower()
    return any(w in text for w in ("cut short", "truncat", "damaged", "lost", "skipped"))


def _open(p: Path, fmt: str) -> Any:
    if fmt == "mcap":
        from ermtrace.ingest.readers.mcap import McapSource

        return McapSource(p)
    from ermtrace.ingest.readers.rosbag import RosbagSource

    try:
        return RosbagSource(p)
    except InputError as exc:
        if fmt != "ros1bag":
            raise
        # a ROS 1 bag cut short has no index: read its complete chunks, as MCAP's are read
        from ermtrace.ingest.readers.ros1_recover import RecoveredRos1Bag

        try:
            return RecoveredRos1Bag(p)
        except InputError as again:
            raise InputError(
                p,
                f"{exc.message}; reading its chunks without the index failed too "
                f"({again.message}); `rosbag reindex` may repair it",
            ) from None


def load(path: str | Path, mapping: Mapping | None = None) -> IngestResult:
    """Read ``path`` into an :class:`IngestResult`; bad input raises :class:`InputError`
    (:class:`MappingError`, listing every problem, when the mapping does not fit)."""
    p = Path(path)
    mapping = mapping or Mapping()
    fmt = detect_format(p)
    digest, size = sha256_file(p)
    source = {"path": str(p), "format": fmt, "sha256": digest, "size_bytes": size}
    if fmt in ("csv", "parquet"):
        if mapping.problems:
            raise MappingError(p, mapping.problems)
        return _load_table(p, fmt, mapping, source)
    with _open(p, fmt) as src:
        trace = trace_from_source(src, mapping)
        trace.metadata = src.metadata()
        trace.test_set = src.test_set()
        span = src.time_span()
        trace.warnings[:0] = src.warnings
    time_span = None if span is None else (span[0] / 1e9, span[1] / 1e9)
    return _finish(trace, mapping, source, time_span)


def _behaviours(trace_meta: dict[str, Any], mapping: Mapping) -> dict[str, str] | None:
    out: dict[str, str] = {}
    meta_b = trace_meta.get("behaviours")
    if isinstance(meta_b, dict):
        out.update({mapping.display_name(str(k)): str(v) for k, v in meta_b.items()})
    out.update({mapping.display_name(k): v for k, v in mapping.all_behaviours().items()})
    out.pop(ROBOT, None)
    return out or None


def _finish(
    trace: Trace, mapping: Mapping, source: dict[str, Any], time_span: tuple[float, float] | None
) -> IngestResult:
    behaviours = _behaviours(trace.metadata, mapping)
    steps = observe(trace, mapping.max_age, behaviours)
    short = announced_actions_missing(trace.metadata, len(trace.actions))
    if short:
        steps.warnings.append(short)
    if behaviours:
        unlabelled = sorted(set(steps.observations["object"].unique()) - set(behaviours))
        if unlabelled:
            steps.warnings.append(f"no behaviour label for: {', '.join(unlabelled)}")
        known = set(trace.poses["object"].unique()) | set(trace.expected_objects)
        strangers = sorted(set(mapping.all_behaviours()) - known - {ROBOT})
        strangers = [
            mapping.display_name(o) for o in strangers if mapping.display_name(o) not in known
        ]
        if strangers:
            steps.warnings.append(
                f"behaviour labels for objects not in the log ignored: {', '.join(strangers)} "
                f"(objects: {', '.join(sorted(known - {ROBOT})) or 'none'})"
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
    )


def _load_table(p: Path, fmt: str, mapping: Mapping, source: dict[str, Any]) -> IngestResult:
    from ermtrace.ingest.readers import tabular

    df, meta = tabular.read_table(p, fmt)
    shape = tabular.table_shape(p, df)
    test_set = tabular.test_set_for(p)
    if shape == "poses":
        trace = tabular.trace_from_poses_table(p, df, meta, mapping)
        trace.test_set = test_set
        return _finish(trace, mapping, source, None)
    obs, warnings = tabular.observations_from_table(p, df, mapping)
    behaviours = _behaviours(meta, mapping)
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
        warnings.append(f"{gaps} (object, step) pair(s) absent from the table")
    siblings = tabular.simgen_siblings(p)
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
        metadata=meta,
        behaviours=behaviours,
        warnings=warnings,
        gaps=gaps,
        source=source,
        poses=poses,
        actions=acts,
        resolved={"shape": "observations"},
        examples=examples,
    )


@dataclass
class Inspection:
    """What ``ermtrace inspect`` shows: the log's content whatever the mapping
    (``discovery``: topics, tf frames, candidates per role), the result of reading it
    with the mapping when that works, and otherwise every problem found."""

    source: dict[str, Any]
    discovery: Discovery | None
    result: IngestResult | None
    problems: list[str]
    container_warnings: list[str] = field(default_factory=list)


def inspect(path: str | Path, mapping: Mapping | None = None) -> Inspection:
    """Discover what the log holds, then read it with ``mapping``; a mapping that does
    not fit is reported in ``problems`` rather than raised. A file that cannot be read
    at all still raises :class:`InputError`."""
    p = Path(path)
    mapping = mapping or Mapping()
    fmt = detect_format(p)
    digest, size = sha256_file(p)
    source = {"path": str(p), "format": fmt, "sha256": digest, "size_bytes": size}
    discovery = None
    container: list[str] = []
    if fmt not in ("csv", "parquet"):
        with _open(p, fmt) as src:
            discovery = discover(src, mapping)
            container = list(src.warnings)
    try:
        return Inspection(source, discovery, load(p, mapping), [], container)
    except MappingError as exc:
        return Inspection(source, discovery, None, exc.problems, container)
    except InputError as exc:
        if discovery is None:
            raise
        return Inspection(source, discovery, None, [exc.message], container)
