"""Log files → canonical trace (poses, actions) → observations table.

``load(path, mapping=None)`` reads any supported log (format sniffed from its bytes)
and returns an :class:`IngestResult`; ``inspect(path, mapping=None)`` shows what a
user needs to write or check a mapping: every topic and tf frame, the candidates per
role, and the mapping's result or all its problems. A :class:`LogMapping` says which
topics or frames carry what (``build_mapping``, ``load_mapping_file``); warnings are
:class:`IngestWarning` records of a :class:`WarningKind`.

This module is the package's face only: the stages live in their own modules
(``docs/ingest.md``, "Stages").
"""

from __future__ import annotations

from typing import Any

from ermtrace.errors import InputError
from ermtrace.ingest.discover import Discovery, suggest_mapping
from ermtrace.ingest.inspection import Inspection, inspect
from ermtrace.ingest.loading import load
from ermtrace.ingest.mapping import LogMapping, MappingError, build_mapping, load_mapping_file
from ermtrace.ingest.result import IngestResult
from ermtrace.ingest.warning import IngestWarning, WarningKind

__all__ = [
    "Discovery",
    "IngestResult",
    "IngestWarning",
    "InputError",
    "Inspection",
    "LogMapping",
    "MappingError",
    "WarningKind",
    "build_mapping",
    "inspect",
    "load",
    "load_mapping_file",
    "suggest_mapping",
]


def __getattr__(name: str) -> Any:
    if name == "Mapping":  # documented in docs/api.md before it was renamed
        import warnings

        warnings.warn(
            "ermtrace.ingest.Mapping is deprecated: use ermtrace.ingest.LogMapping",
            DeprecationWarning,
            stacklevel=2,
        )
        return LogMapping
    raise AttributeError(f"module 'ermtrace.ingest' has no attribute {name!r}")
