"""A quick in-process subset of the hostile-input corpus (the whole corpus: ``make fuzz``).

Every case here must end with exit 0 or one clear ``error: <file>: ...`` line, with
nothing written outside the output, no partial output, inputs unmodified and no raw
control characters on the terminal. Besides the option-file, sidecar and special-file
kinds (all their quick cases), a representative subset of the damaged logs: a few
cases spread over each log format's damage (cuts at and inside records, flips, zeroed
ranges, broken metadata), the absurd MCAP sizes and the named regressions; a cut-short
log that is read must say so on the console.
"""

from __future__ import annotations

import atexit
import shutil
import tempfile
from functools import cache
from pathlib import Path

import pytest

from tests.fuzz.corpus import Case, Sources, build_corpus
from tests.fuzz.run import run_inprocess

REPO = Path(__file__).resolve().parents[2]
# the kinds that need no log replay (fast): option files, sidecars, metadata, special files
QUICK = (
    "special-",
    "mapping-",
    "sidecar-",
    "parquet-meta",
    "behaviours-",
    "testset-",
    "mcap-json-metadata",
    "regress-",
)


LOG_KINDS = ("mcap", "ros1bag", "ros2bag", "csv", "parquet")
LOG_PER_KIND = 5
LOG_ALWAYS = (
    "mcap-chunk-claims-1tib",
    "mcap-record-length-2^63",
    "mcap-json-stamp-1e30",
    "mcap-json-stamp-past-int64",
    "bag-2kib-zeroed-middle",
    "csv-object-robot-twice",
    "csv-x-nan",
)


def _spread(items: list[Case], k: int) -> list[Case]:
    if len(items) <= k:
        return items
    step = (len(items) - 1) / (k - 1)
    return [items[round(i * step)] for i in range(k)]


@cache
def _cases() -> tuple[Case, ...]:
    root = Path(tempfile.mkdtemp(prefix="ermtrace-fuzz-"))
    atexit.register(shutil.rmtree, root, True)
    cases = build_corpus(root / "corpus", Sources.from_folder(REPO / "sample_logs"), quick=True)
    chosen = [c for c in cases if c.name.startswith(QUICK) or c.name in LOG_ALWAYS]
    for kind in LOG_KINDS:
        chosen += _spread([c for c in cases if c.kind == kind and c not in chosen], LOG_PER_KIND)
    return tuple(chosen)


def _ids() -> list[str]:
    return [c.name for c in _cases()]


@pytest.mark.parametrize("name", _ids())
def test_case_is_handled(name: str, tmp_path: Path) -> None:
    case = next(c for c in _cases() if c.name == name)
    # inspect reads everything analyze and convert read; analyze adds --test files
    command = "analyze" if case.commands == ("analyze",) else "inspect"
    outcome = run_inprocess(case, command, 60.0, tmp_path / "work")
    assert outcome.verdict in ("ok", "clear"), (outcome.verdict, outcome.message)
    assert outcome.problems == []


def test_quick_subset_covers_every_kind() -> None:
    kinds = {c.kind for c in _cases()}
    assert {"special", "mapping", "sidecar", "behaviours", "testset", *LOG_KINDS} <= kinds
    names = {c.name for c in _cases()}
    assert set(LOG_ALWAYS) <= names
    assert any(c.expect_warning for c in _cases())  # some cut-short log is among them
