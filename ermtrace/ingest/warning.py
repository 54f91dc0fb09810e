"""Warnings about a log as typed records: what kind of thing happened, to what, in words.

Every stage of ingest that reads on past a problem (``docs/ingest.md``, "Damaged or odd
input"; ``docs/robustness.md``) records an :class:`IngestWarning`. Its text is what the
console, ``inspect --json``, ``report.json`` and the converted Parquet's metadata show
(``str(warning)`` is the message); its :class:`WarningKind` is what code decides on:
``--strict`` refuses the kinds in :data:`STRICT_KINDS`, and an error raised after reading
cites the first warning of a kind in :data:`CUT_KINDS` ("the log was cut short").
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum


class WarningKind(StrEnum):
    """The closed set of things ingest warns about."""

    TRUNCATED = "truncated"
    """The file was cut short or damaged: what lies past the damage is lost (a cut MCAP
    or ROS 1 bag, fewer action starts than the log's metadata announces)."""
    DROPPED = "dropped"
    """Samples, rows, commands or actions left out: non-finite values, zero quaternions,
    repeated stamps collapsed to the last one, table rows without a pose."""
    GAP = "gap"
    """A body missing at some steps (no sample within ``max_age``), or (object, step)
    pairs absent from an observations table."""
    NEVER_SEEN = "never_seen"
    """A mapped object with no valid pose at all."""
    NO_STEPS = "no_steps"
    """The log has no action step, so no observation."""
    CLOCK = "clock"
    """Time trouble: time going backwards (sorted), header stamps never set (recording
    times used), action and pose times that do not overlap."""
    REPAIRED = "repaired"
    """Values changed so they can be used: a quaternion of another length normalised,
    an angle wrapped into (-180, 180]."""
    UNITS = "units"
    """Values that look like another unit (a yaw beyond 2 pi: degrees?)."""
    SEGMENTATION = "segmentation"
    """Steps recovered from cmd_vel adjusted: jitter undone, short runs or steps merged,
    run lengths rounded, equal consecutive actions counted as one step."""
    MISSING_TOPIC = "missing_topic"
    """An optional topic the log lacks, and what is done without it (no bumper: no step
    interrupted; no action topic: actions from cmd_vel)."""
    UNUSED_TOPIC = "unused_topic"
    """Topics or tf frames of the log left unused: Bool topics not taken as the bumper,
    tf frames not connected to the world, a frame's other parents."""
    UNUSED_MAPPING = "unused_mapping"
    """Entries of the mapping that match nothing in the log: ``[actions]`` labels never
    seen, behaviour labels of objects the log does not have."""
    MISSING_METADATA = "missing_metadata"
    """The log's own description is missing and the data were read without it (a ROS 2
    bag whose metadata.yaml was never written: the recorder was stopped)."""
    UNREADABLE_TOPIC = "unreadable_topic"
    """A topic whose message type cannot be parsed, skipped (an error only when the
    mapping names it)."""
    GUESSED = "guessed"
    """A role nothing names filled from the log's evidence: the robot taken as the body
    whose motion follows the commands (with those commands and the other pose topics
    as objects when nothing names them either)."""
    UNLABELLED = "unlabelled"
    """Objects without a behaviour label (the ground truth is incomplete)."""
    UNUSABLE_TEST_SET = "unusable_test_set"
    """The log's own test set (a testgrid sidecar or attachment) cannot be used: a
    column missing, no rows, labels other than ``+``/``-``, NaN distances (analyze,
    which evaluates on it, refuses it)."""


STRICT_KINDS = frozenset(WarningKind)
"""The kinds ``--strict`` refuses: every kind (``docs/robustness.md``: "--strict turns any
warning into exit 2"). Narrowing strict mode is this one edit."""

CUT_KINDS = frozenset({WarningKind.TRUNCATED})
"""The kinds that say the log was cut short: an error raised after reading cites the
first of them, so that "too few examples" reads as the consequence it is."""


@dataclass(frozen=True)
class IngestWarning:
    """One warning: its ``kind``, the ``source`` it is about (an object such as ``box1``
    or ``robot``, a topic or table column, ``tf``, ``cmd_vel``; ``None`` for the log as a
    whole) and its one-line ``message``, which is also its ``str``."""

    kind: WarningKind
    source: str | None
    message: str

    def __post_init__(self) -> None:
        object.__setattr__(self, "kind", WarningKind(self.kind))  # closed set: refuse others

    def __str__(self) -> str:
        return self.message


def messages(warnings: list[IngestWarning]) -> list[str]:
    """The warnings' texts, as they are shown and written."""
    return [w.message for w in warnings]


def strict_refusals(warnings: list[IngestWarning]) -> list[IngestWarning]:
    """The warnings ``--strict`` refuses, in order (decided by kind, never by text)."""
    return [w for w in warnings if w.kind in STRICT_KINDS]
