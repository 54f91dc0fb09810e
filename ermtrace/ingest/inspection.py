"""``inspect``: what a log holds whatever the mapping, and what the mapping makes of it.

``ermtrace inspect`` shows the discovery (:mod:`ermtrace.ingest.discover`: topics, tf
frames, candidates per role) and then the result of :func:`ermtrace.ingest.load` with
the mapping, or every problem the mapping has against the log.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ermtrace.errors import InputError
from ermtrace.ingest.detect import detect_format, open_messages
from ermtrace.ingest.discover import Discovery, discover, evidence_mapping
from ermtrace.ingest.loading import load
from ermtrace.ingest.mapping import LogMapping, MappingError
from ermtrace.ingest.result import IngestResult, source_entry
from ermtrace.ingest.warning import IngestWarning


@dataclass
class Inspection:
    """What ``ermtrace inspect`` shows: the log's content whatever the mapping
    (``discovery``: topics, tf frames, candidates per role), the result of reading it
    with the mapping when that works, and otherwise every problem found."""

    source: dict[str, Any]
    discovery: Discovery | None
    result: IngestResult | None
    problems: list[str]
    container_warnings: list[IngestWarning] = field(default_factory=list)


def inspect(path: str | Path, mapping: LogMapping | None = None) -> Inspection:
    """Discover what the log holds, then read it with ``mapping``; a mapping that does
    not fit is reported in ``problems`` rather than raised. A file that cannot be read
    at all still raises :class:`~ermtrace.errors.InputError`."""
    p = Path(path)
    mapping = mapping or LogMapping()
    fmt = detect_format(p)
    source = source_entry(p, fmt)
    discovery = None
    container: list[IngestWarning] = []
    guessed: list[IngestWarning] = []
    if fmt not in ("csv", "parquet"):
        with open_messages(p, fmt) as src:
            discovery = discover(src, mapping)
            container = list(src.warnings)
            # the robot the evidence chose, as load would take it (without a second look)
            mapping, guessed = evidence_mapping(discovery, mapping, src.topics())
    try:
        result = load(p, mapping)
        result.warnings[len(container) : len(container)] = guessed
        return Inspection(source, discovery, result, [], container)
    except MappingError as exc:
        return Inspection(source, discovery, None, exc.problems, container)
    except InputError as exc:
        if discovery is None:
            raise
        return Inspection(source, discovery, None, [exc.message], container)
