"""Build the report document (the content of report.json) from typed slice results.

A report document is report.json's fields in order with its ``slices`` typed
(:class:`SliceReport`, holding ERM's :class:`~ermtrace.report.merge_summary.MergeSummary`
or Split's record); each record has one JSON form (its ``to_dict``), which report.json,
the HTML page and the command-line summary all show, so what a user sees and what a
script reads cannot disagree. Every pair ERM evaluated is in pairs.parquet instead
(``ermtrace/report/pair_table.py``).
"""

from __future__ import annotations

import platform
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

import pandas as pd

from ermtrace.engine.erm import MergeRecord
from ermtrace.engine.pairs import finite
from ermtrace.engine.split import SplitRecord
from ermtrace.errors import InputError
from ermtrace.files import sha256_file
from ermtrace.report.curves import curves_records, mean_curves
from ermtrace.report.merge_summary import MergeSummary
from ermtrace.report.pair_table import PAIRS_FILE, PairSpool
from ermtrace.report.schema import SCHEMA_NAME, SCHEMA_VERSION, TOP_REJECTED

#: Packages whose versions can change the numbers of a report.
VERSIONED_PACKAGES = (
    "ermtrace",
    "numpy",
    "pandas",
    "scikit-learn",
    "scipy",
    "joblib",
    "numba",
    "pymunk",
    "mcap",
    "mcap-ros2-support",
    "mcap-ros1-support",
    "rosbags",
    "pyarrow",
    "matplotlib",
    "dask",
    "distributed",
)


def package_versions() -> dict[str, str | None]:
    """Python, platform and the installed versions of ``VERSIONED_PACKAGES``."""
    out: dict[str, str | None] = {
        "python": sys.version.split()[0],
        "platform": platform.platform(),
    }
    for package in VERSIONED_PACKAGES:
        try:
            out[package] = version(package)
        except PackageNotFoundError:
            out[package] = None
    return out


def input_entry(
    path: Path | str,
    role: str,
    fmt: str | None = None,
    sha256: str | None = None,
    size_bytes: int | None = None,
) -> dict[str, Any]:
    """One ``inputs`` entry; the checksum is computed unless given (e.g. by ingest)."""
    if sha256 is None or size_bytes is None:
        sha256, size_bytes = sha256_file(Path(path))
    return {
        "role": role,
        "path": str(path),
        "format": fmt,
        "sha256": sha256,
        "size_bytes": int(size_bytes),
    }


def _majority(group: Sequence[str], behaviours: Mapping[str, str | None] | None) -> int | None:
    """How many members share the group's most common behaviour (None: one is unknown)."""
    if not behaviours:
        return None
    classes = [behaviours.get(m) for m in group]
    if any(c is None for c in classes):
        return None
    counts: dict[str, int] = {}
    for c in classes:
        counts[str(c)] = counts.get(str(c), 0) + 1
    return max(counts.values(), default=0)


def purity(
    groups: Sequence[Sequence[str]], behaviours: Mapping[str, str | None] | None
) -> float | None:
    """Share of objects that sit in a group whose majority behaviour is their own.

    ``sum over groups of (count of the group's most common class) / objects``: 1.0
    when every group holds one behaviour class. None without ground truth for
    every object.
    """
    majorities = [_majority(group, behaviours) for group in groups]
    if any(m is None for m in majorities):
        return None
    total = sum(len(group) for group in groups)
    return sum(m for m in majorities if m is not None) / total if total else None


def group_purity(group: Sequence[str], behaviours: Mapping[str, str | None] | None) -> float | None:
    """:func:`purity` of one group: the share of its most common behaviour."""
    return purity([group], behaviours)


@dataclass
class SliceReport:
    """One ``slices[]`` entry of report.json, typed: a strategy's groups, scores and
    record at one slice. ``record`` is ERM's
    :class:`~ermtrace.report.merge_summary.MergeSummary` (a full
    :class:`~ermtrace.engine.erm.MergeRecord` given here is summarized with the default
    number of rejected pairs), Split's :class:`~ermtrace.engine.split.SplitRecord`, or
    None.

    :meth:`to_dict` is its one JSON form (``split_record`` only for Split's slices);
    :meth:`from_dict` reads it back. ``analysis`` makes these slice by slice, the
    report folder writes them one at a time (``writer.write_json``), and
    ``pipeline.Analysis`` builds its tables from them."""

    strategy: str
    actions: int
    groups: list[list[str]]
    purity: float | None
    ca: dict[str, float | None] | None
    box_average: float | None
    record: MergeSummary | SplitRecord | None = None

    def __post_init__(self) -> None:
        if isinstance(self.record, MergeRecord):
            self.record = MergeSummary.of(self.record)

    @property
    def merge_record(self) -> MergeSummary | None:
        return self.record if isinstance(self.record, MergeSummary) else None

    @property
    def split_record(self) -> SplitRecord | None:
        return self.record if isinstance(self.record, SplitRecord) else None

    def to_dict(self) -> dict[str, Any]:
        merge_record = self.merge_record
        split_record = self.split_record
        return {
            "strategy": self.strategy,
            "actions": int(self.actions),
            "groups": [list(g) for g in self.groups],
            "purity": self.purity,
            "ca": None if self.ca is None else {k: finite(v) for k, v in self.ca.items()},
            "box_average": finite(self.box_average),
            "merge_record": None if merge_record is None else merge_record.to_dict(),
            **({"split_record": split_record.to_dict()} if split_record is not None else {}),
        }

    @classmethod
    def from_dict(
        cls,
        data: Mapping[str, Any],
        objects: Sequence[str] | None = None,
        n: int = 5,
        *,
        version: int = SCHEMA_VERSION,
        pairs: PairSpool | None = None,
    ) -> SliceReport:
        """The slice :meth:`to_dict` wrote; ``objects`` (the log's, in order) and ``n``
        describe the run its record came from. ``version`` 1 (every evaluated pair in
        ``merge_record``): the record is read whole, summarized, and its pairs go to
        ``pairs`` when given."""
        record: MergeSummary | SplitRecord | None = None
        merge_record = data["merge_record"]
        if data.get("split_record") is not None:
            record = SplitRecord.from_dict(data["split_record"], objects=objects, n=n)
        elif merge_record is not None and version == 1:
            full = MergeRecord.from_dict(merge_record, objects=objects, n=n)
            if pairs is not None:
                pairs.add(str(data["strategy"]), int(data["actions"]), full)
            record = MergeSummary.of(full)
        elif merge_record is not None:
            record = MergeSummary.from_dict(merge_record)
        ca = data["ca"]
        return cls(
            strategy=str(data["strategy"]),
            actions=int(data["actions"]),
            groups=[[str(m) for m in g] for g in data["groups"]],
            purity=data["purity"],
            ca=None if ca is None else {str(k): v for k, v in ca.items()},
            box_average=data["box_average"],
            record=record,
        )


def slice_report(
    strategy: str,
    actions: int,
    groups: Sequence[Sequence[str]],
    record: MergeRecord | SplitRecord | None,
    ca: Mapping[str, float | None] | None,
    box_average: float | None,
    behaviours: Mapping[str, str | None] | None,
    *,
    top_rejected: int = TOP_REJECTED,
    pairs: PairSpool | None = None,
) -> SliceReport:
    """A :class:`SliceReport`, its purity computed from the ground truth (None: none).
    ERM's record is summarized (its ``top_rejected`` closest rejected pairs listed) and
    its evaluated pairs go to ``pairs`` when given: the full record is not kept. A
    record whose pairs went to its sink (``erm.merge(sink=...)``) is summarized by
    that sink, which spooled them already (``PairSpool.slice``)."""
    groups = [list(g) for g in groups]
    kept: MergeSummary | SplitRecord | None
    if isinstance(record, MergeRecord):
        if pairs is not None and record.sink is None:
            pairs.add(strategy, int(actions), record)
        kept = MergeSummary.of(record, top_rejected)
    else:
        kept = record
    return SliceReport(
        strategy,
        int(actions),
        groups,
        purity(groups, behaviours),
        None if ca is None else {str(k): finite(v) for k, v in ca.items()},
        finite(box_average),
        kept,
    )


def report_data(document: Mapping[str, Any]) -> dict[str, Any]:
    """report.json's content as plain JSON data: ``document`` (what :func:`build_report`
    returns) with every slice serialized. This holds the whole report at once; the
    report folder's writer serializes one slice at a time instead."""
    return {k: [s.to_dict() for s in v] if k == "slices" else v for k, v in document.items()}


READABLE_VERSIONS = (1, SCHEMA_VERSION)
"""The report.json schema versions :func:`read_document` reads (docs/report-schema.md)."""


def schema_version(data: Mapping[str, Any], where: Path | str | None = None) -> int:
    """report.json's schema version, checked readable (InputError naming ``where``)."""
    if not isinstance(data, Mapping) or data.get("schema") != SCHEMA_NAME:
        raise InputError(where, f"not an ermtrace report (its schema is not {SCHEMA_NAME!r})")
    version = data.get("schema_version")
    if isinstance(version, bool) or not isinstance(version, int):
        raise InputError(where, f"not an ermtrace report (no {SCHEMA_NAME!r} schema version)")
    if version not in READABLE_VERSIONS:
        raise InputError(
            where,
            f"report schema version {version}: this ermtrace reads versions "
            f"{', '.join(map(str, READABLE_VERSIONS))} (a newer ermtrace wrote it?)",
        )
    return version


def read_document(
    data: Mapping[str, Any], pairs: PairSpool | None = None, where: Path | str | None = None
) -> dict[str, Any]:
    """A report document from report.json's content: its slices read back typed
    (:meth:`SliceReport.from_dict`), everything else as it is. A version-1 report
    (every pair in report.json) becomes a current one: its pairs go to ``pairs``
    (when given) and the document says the current version and where they are."""
    version = schema_version(data, where)
    objects = (data.get("log") or {}).get("objects")
    n = int((data.get("parameters") or {}).get("n", 5))
    document = {
        k: [SliceReport.from_dict(s, objects, n, version=version, pairs=pairs) for s in v]
        if k == "slices"
        else v
        for k, v in data.items()
    }
    if version == 1:
        document["schema_version"] = SCHEMA_VERSION
        document = _with_pairs_entry(document, pairs_entry(pairs.rows if pairs else 0))
    return document


def pairs_entry(rows: int, top_rejected: int = TOP_REJECTED) -> dict[str, Any]:
    """report.json's ``pairs``: the pairs table beside it, its rows, and how many
    rejected pairs each ERM slice lists."""
    return {"file": PAIRS_FILE, "rows": int(rows), "top_rejected": int(top_rejected)}


def _with_pairs_entry(document: Mapping[str, Any], entry: dict[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in document.items():
        if k == "curves":
            out["pairs"] = entry
        out[k] = v
    out.setdefault("pairs", entry)
    return out


def build_report(
    *,
    command: str,
    inputs: Sequence[Mapping[str, Any]],
    parameters: Mapping[str, Any],
    seeds: Mapping[str, Any],
    evaluation: Mapping[str, Any],
    ground_truth: bool,
    log: Mapping[str, Any] | None,
    slices: Sequence[SliceReport],
    runs: pd.DataFrame,
    pairs: Mapping[str, Any] | None = None,
    repetitions: Sequence[Mapping[str, Any]] | None = None,
    created: datetime | None = None,
    relation: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """Assemble the report document: report.json's fields in order, ``slices`` as
    typed :class:`SliceReport` (:func:`report_data` gives the plain JSON data);
    ``pairs`` is :func:`pairs_entry` (None: no pairs table, a sweep); ``runs`` is the
    runs table of ``report.curves``.
    ``relation`` is what each example learns (``ermtrace.relation.Relation.to_dict``;
    default the paper's)."""
    if relation is None:
        from ermtrace.relation import DIST

        relation = DIST.to_dict()
    created = created or datetime.now(UTC)
    versions = package_versions()
    report: dict[str, Any] = {
        "schema": SCHEMA_NAME,
        "schema_version": SCHEMA_VERSION,
        "command": command,
        "created_utc": created.strftime("%Y-%m-%dT%H:%M:%SZ"),
        "tool": {"name": "ermtrace", "version": versions.get("ermtrace") or "0.0.0"},
        "versions": versions,
        "inputs": [dict(i) for i in inputs],
        "parameters": dict(parameters),
        "seeds": dict(seeds),
        "evaluation": dict(evaluation),
        "relation": dict(relation),
        "ground_truth": bool(ground_truth),
        "log": None if log is None else dict(log),
        "slices": list(slices),
        "pairs": None if pairs is None else dict(pairs),
        "curves": curves_records(mean_curves(runs)),
    }
    if repetitions is not None:
        report["repetitions"] = [dict(r) for r in repetitions]
    return report
