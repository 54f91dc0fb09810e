"""Build the report dict (the content of report.json) from loop results.

The report is plain JSON data following ``report.schema.json``; the HTML page and
the command-line summary are rendered from it, so what a user sees and what a
script reads cannot disagree.
"""

from __future__ import annotations

import math
import platform
import sys
from collections.abc import Iterable, Mapping, Sequence
from datetime import UTC, datetime
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

import pandas as pd

from ermtrace.files import sha256_file
from ermtrace.report.curves import curves_records, mean_curves
from ermtrace.report.schema import SCHEMA_NAME, SCHEMA_VERSION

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


def _number(value: Any) -> float | None:
    if value is None:
        return None
    value = float(value)
    return value if math.isfinite(value) else None


def _get(obj: Any, *names: str, default: Any = None) -> Any:
    """First attribute or key of ``obj`` among ``names``."""
    for attr in names:
        if isinstance(obj, Mapping) and attr in obj:
            return obj[attr]
        if hasattr(obj, attr):
            return getattr(obj, attr)
    return default


_ERROR_KEYS = [(a, b) for a in ("i", "j", "M") for b in ("i", "j", "M")]
_ERROR_NAMES = {key: ",".join(key) for key in _ERROR_KEYS}
"""One string per key, shared by every entry (a slice may hold 10^5 evaluations)."""


def evaluation_entry(estimate: Any) -> dict[str, Any]:
    """One evaluated pair (a ``PairEstimate``) as report data, without error vectors."""
    ids = list(_get(estimate, "pair", "ids"))
    sizes = _get(estimate, "sizes")
    if sizes is None:
        sizes = [_get(estimate, "n_i"), _get(estimate, "n_j")]
    means = _get(estimate, "e_bar", "means", "errors", "e", default={}) or {}
    errors: dict[str, float | None] = {}
    for key, name in _ERROR_NAMES.items():
        value = means.get(key, means.get(name)) if isinstance(means, Mapping) else None
        if value is not None:
            errors[name] = _number(value)
    return {
        "pair": [str(ids[0]), str(ids[1])],
        "sizes": [int(sizes[0]), int(sizes[1])],
        "er": _number(_get(estimate, "er")),
        "p_i": _number(_get(estimate, "p_i")),
        "p_j": _number(_get(estimate, "p_j")),
        "errors": errors,
        "passed": bool(_get(estimate, "passed")),
        "failed": _get(estimate, "failed"),
    }


def merge_record_entry(record: Any, objects: Iterable[str]) -> dict[str, Any] | None:
    """A ``MergeRecord`` as report data: evaluations, merges with members, groups.

    Each merge lists the original objects on both sides, as the engine's estimate
    states them or else tracked from the merge order; never parsed from ``M(a,b)``
    ids (object names may contain commas).
    """
    if record is None:
        return None
    members: dict[str, list[str]] = {str(o): [str(o)] for o in objects}
    merges = []
    for order, merge in enumerate(_get(record, "merges", default=[]), start=1):
        estimate = _get(merge, "estimate", "pair_estimate")
        pair = _get(merge, "pair")
        if pair is None and estimate is not None:
            pair = _get(estimate, "pair", "ids")
        a, b = (str(p) for p in pair)
        new_id = str(_get(merge, "merged", "new_id", "id"))
        sides = [members.get(a, [a]), members.get(b, [b])]
        given = [_get(estimate, "members_i"), _get(estimate, "members_j")] if estimate else []
        if all(g is not None for g in given) and given:
            sides = [[str(m) for m in g] for g in given]
        members[new_id] = sides[0] + sides[1]
        source = estimate if estimate is not None else merge
        merges.append(
            {
                "order": order,
                "pair": [a, b],
                "members": sides,
                "merged": new_id,
                "er": _number(_get(source, "er")),
                "p_i": _number(_get(source, "p_i")),
                "p_j": _number(_get(source, "p_j")),
            }
        )
    return {
        "evaluations": [evaluation_entry(e) for e in _get(record, "evaluations", default=[])],
        "merges": merges,
        "groups": [[str(m) for m in g] for g in _get(record, "groups", default=[])],
    }


def split_record_entry(record: Any) -> dict[str, Any] | None:
    """A ``SplitRecord`` (``ermtrace.engine.split``) as report data: every group tested, the
    splits in order with the members of each part, the final groups."""
    if record is None:
        return None
    tests = []
    for t in _get(record, "tests", default=[]):
        errors = _get(t, "errors", default={}) or {}
        p_parts = _get(t, "p_parts")
        tests.append(
            {
                "group": str(_get(t, "group")),
                "members": [str(m) for m in _get(t, "members", default=[])],
                "parts": [[str(m) for m in part] for part in _get(t, "parts", default=[])],
                "sizes": [int(v) for v in _get(t, "part_sizes", default=[])],
                "passes": int(_get(t, "passes", default=0)),
                "errors": {str(k): _number(v) for k, v in errors.items()},
                "er": _number(_get(t, "er")),
                "p": _number(_get(t, "p")),
                "p_parts": None if p_parts is None else [_number(v) for v in p_parts],
                "threshold": _number(_get(t, "threshold")),
                "passed": bool(_get(t, "passed")),
                "failed": _get(t, "failed"),
            }
        )
    splits = []
    for order, sp in enumerate(_get(record, "splits", default=[]), start=1):
        test = _get(sp, "test")
        source = test if test is not None else sp
        splits.append(
            {
                "order": order,
                "group": str(_get(sp, "group")),
                "parts": [str(p) for p in _get(sp, "parts")],
                "members": [[str(m) for m in side] for side in _get(sp, "members")],
                "er": _number(_get(source, "er")),
                "p": _number(_get(source, "p")),
            }
        )
    return {
        "alpha": _number(_get(record, "alpha")),
        "gloo": str(_get(record, "gloo", default="")),
        "tests": tests,
        "splits": splits,
        "groups": [[str(m) for m in g] for g in _get(record, "groups", default=[])],
        "group_ids": [str(g) for g in _get(record, "group_ids", default=[])],
    }


def is_split_record(record: Any) -> bool:
    """Is ``record`` Split's record (rather than ERM's merge record)?"""
    return record is not None and _get(record, "kind") == "split"


def slice_entry(
    strategy: str,
    actions: int,
    groups: Sequence[Sequence[str]],
    record: Any,
    ca: Mapping[str, float | None] | None,
    box_average: float | None,
    behaviours: Mapping[str, str | None] | None,
    objects: Sequence[str],
) -> dict[str, Any]:
    """One ``slices`` entry (``split_record`` only for Split's slices)."""
    groups = [[str(m) for m in g] for g in groups]
    split = is_split_record(record)
    return {
        "strategy": str(strategy),
        "actions": int(actions),
        "groups": groups,
        "purity": purity(groups, behaviours),
        "ca": None if ca is None else {str(k): _number(v) for k, v in ca.items()},
        "box_average": _number(box_average),
        "merge_record": None if split else merge_record_entry(record, objects),
        **({"split_record": split_record_entry(record)} if split else {}),
    }


def build_report(
    *,
    command: str,
    inputs: Sequence[Mapping[str, Any]],
    parameters: Mapping[str, Any],
    seeds: Mapping[str, Any],
    evaluation: Mapping[str, Any],
    ground_truth: bool,
    log: Mapping[str, Any] | None,
    slices: Sequence[Mapping[str, Any]],
    runs: pd.DataFrame,
    repetitions: Sequence[Mapping[str, Any]] | None = None,
    created: datetime | None = None,
) -> dict[str, Any]:
    """Assemble the report dict; ``runs`` is the runs table of ``report.curves``."""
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
        "ground_truth": bool(ground_truth),
        "log": None if log is None else dict(log),
        "slices": [dict(s) for s in slices],
        "curves": curves_records(mean_curves(runs)),
    }
    if repetitions is not None:
        report["repetitions"] = [dict(r) for r in repetitions]
    return report
