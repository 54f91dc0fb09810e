"""``load``: a log file through the ingest stages into an :class:`IngestResult`.

The format is sniffed from the file's bytes (:mod:`ermtrace.ingest.detect`). A message
log (MCAP, ROS bags) is opened with its reader and made a trace
(:func:`ermtrace.ingest.trace.trace_from_source`: plan, read/decode, tf, clean,
actions), then observed at its step starts; when nothing names the robot, the body
whose motion follows the commands is taken, with a warning
(:func:`ermtrace.ingest.discover.robot_by_evidence`) (:func:`ermtrace.ingest.result.from_trace`);
a CSV or Parquet table is read by :mod:`ermtrace.ingest.readers.tabular`, in the poses
shape as a trace, in the observations shape as it is.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pandas as pd

from ermtrace.ingest.detect import detect_format, open_messages
from ermtrace.ingest.discover import robot_by_evidence
from ermtrace.ingest.mapping import LogMapping, MappingError
from ermtrace.ingest.readers.base import test_set_problem
from ermtrace.ingest.result import IngestResult, from_observations, from_trace, source_entry
from ermtrace.ingest.trace import trace_from_source
from ermtrace.ingest.warning import IngestWarning, WarningKind


def load(path: str | Path, mapping: LogMapping | None = None) -> IngestResult:
    """Read ``path`` into an :class:`IngestResult`; bad input raises
    :class:`~ermtrace.errors.InputError` (:class:`~ermtrace.ingest.mapping.MappingError`,
    listing every problem, when the mapping does not fit)."""
    p = Path(path)
    mapping = mapping or LogMapping()
    fmt = detect_format(p)
    source = source_entry(p, fmt)
    if fmt in ("csv", "parquet"):
        if mapping.problems:
            raise MappingError(p, mapping.problems)
        return _load_table(p, fmt, mapping, source)
    with open_messages(p, fmt) as src:
        mapping, guessed = robot_by_evidence(src, mapping)
        trace = trace_from_source(src, mapping)
        trace.metadata = src.metadata()
        trace.test_set = src.test_set()
        span = src.time_span()
        trace.warnings[:0] = [*src.warnings, *guessed]
        trace.warnings += _test_set_warnings(trace.test_set)
    time_span = None if span is None else (span[0] / 1e9, span[1] / 1e9)
    return from_trace(trace, mapping, source, time_span)


def _load_table(p: Path, fmt: str, mapping: LogMapping, source: dict[str, Any]) -> IngestResult:
    """A CSV or Parquet log: the poses shape as a trace, the observations shape as it is."""
    from ermtrace.ingest.readers import tabular

    df, meta = tabular.read_table(p, fmt)
    shape = tabular.table_shape(p, df)
    test_set = tabular.test_set_for(p)
    if shape == "poses":
        trace = tabular.trace_from_poses_table(p, df, meta, mapping)
        trace.test_set = test_set
        trace.warnings += _test_set_warnings(test_set)
        return from_trace(trace, mapping, source, None)
    obs, warnings = tabular.observations_from_table(p, df, mapping)
    warnings += _test_set_warnings(test_set)
    return from_observations(obs, warnings, meta, test_set, mapping, source)


def _test_set_warnings(test_set: pd.DataFrame | None) -> list[IngestWarning]:
    """A warning when the log's own test set cannot be used. Only a warning: the log's
    data are fine, and inspect and convert do not use the test set; analyze, which
    evaluates on it, refuses it (``ermtrace.evaluation.shipped``)."""
    why = None if test_set is None else test_set_problem(test_set)
    if why is None:
        return []
    return [
        IngestWarning(
            WarningKind.UNUSABLE_TEST_SET,
            "test set",
            f"the log's own test set cannot be used for evaluation: {why} "
            "(analyze refuses it; give another with --test)",
        )
    ]
