"""docs/reproduction.md quotes only numbers that come from the data beside it.

The page generator (scripts/reproduction_page.py) records every number it writes in
docs/reproduction/quotes.json; these tests recompute each one from the data with
their own code (per-repetition CA in runs.csv.gz, final groups in summary.json), check
that the page holds no decimal number that is not such a quote, and that the
committed page is exactly what the generator makes from the committed data. A tiny
reproduction (2 repetitions of 10 actions, three sweeps) runs the whole chain:
scripts/reproduce.sh, the figures and the page.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
from scipy import stats

REPO = Path(__file__).resolve().parents[2]
DOCS = REPO / "docs"
NUMBER = re.compile(r"[+\-−]?\d+\.\d+")
THRESHOLDS = {"−0.01", "0.5", "0.1"}
"""Numbers of the rules, not of the data: the issue's ERM − Oracle tolerance, the 0.5
between the classes, SVM's "more than 0.1" gap."""


def _t_interval(x: np.ndarray) -> tuple[float, float]:
    n = len(x)
    return float(np.mean(x)), float(stats.t.ppf(0.975, n - 1) * np.std(x, ddof=1) / np.sqrt(n))


def _expected(quote: dict[str, Any], data: Path, previous: dict[str, list[str]]) -> str:
    """The text a quote must have, recomputed from the data."""
    kind = quote["kind"]
    if kind == "previous":
        return previous[quote["key"]][quote["part"]]
    sweep = data / quote["sweep"]
    if kind == "same_groups_percent":
        reps = json.loads((sweep / "summary.json").read_text())["repetitions"]
        canon = [
            [sorted(sorted(g) for g in r["final_groups"][k]) for k in ("ERM", "Oracle")]
            for r in reps
        ]
        return f"{100 * sum(a == b for a, b in canon) / len(canon):.1f}"
    runs = pd.read_csv(sweep / "runs.csv.gz")
    at = runs[runs["actions"] == quote["actions"]]
    if kind in ("paired_mean", "paired_half"):
        a = at[at["strategy"] == quote["a"]].set_index("repetition")["ca"]
        b = at[at["strategy"] == quote["b"]].set_index("repetition")["ca"]
        mean, half = _t_interval((a - b.reindex(a.index)).to_numpy())
        return f"{mean:+.3f}" if kind == "paired_mean" else f"{half:.3f}"
    if kind in ("ca_mean", "ca_half"):
        mean, half = _t_interval(at[at["strategy"] == quote["strategy"]]["ca"].to_numpy())
        return f"{mean:.3f}" if kind == "ca_mean" else f"{half:.3f}"
    raise AssertionError(f"unknown quote kind {kind}")


def check_page(page: Path, folder: Path) -> int:
    """Every quote recomputes; every decimal number of the page is a quote. Returns the count."""
    text = page.read_text()
    quotes = json.loads((folder / "quotes.json").read_text())
    previous_file = REPO / "docs" / "reproduction" / "previous.json"  # a fixed record of the repo
    previous = json.loads(previous_file.read_text()) if previous_file.is_file() else {}
    for q in quotes:
        want = _expected(q, folder / "data", previous)
        # a rounding tie may differ in the last digit between two correct computations
        assert (
            q["text"] == want
            or abs(float(q["text"].replace("−", "-")) - float(want.replace("−", "-"))) <= 0.0011
        ), (q, want)
        assert q["text"] in text, q
    quoted = {q["text"] for q in quotes}
    # code (the version block, option values such as `window_proportion=0.5`) is verbatim
    # input; names (C4.5, section 6.3) and the rules' stated thresholds are not data
    prose = re.sub(r"`[^`]*`", "", re.sub(r"```.*?```", "", text, flags=re.S))
    prose = re.sub(r"C4\.5|section \d+\.\d+|window[- ]0\.[15]", "", prose)
    stray = [
        n
        for n in NUMBER.findall(prose)
        if n not in quoted and n.lstrip("+") not in quoted and n not in THRESHOLDS
    ]
    assert not stray, f"numbers on the page that no quote accounts for: {stray[:10]}"
    return len(quotes)


@pytest.mark.long  # make test-long and CI (.ci/run); make test leaves it out
def test_committed_page_comes_from_the_data_beside_it(tmp_path: Path) -> None:
    folder = DOCS / "reproduction"
    if not (folder / "quotes.json").is_file():
        pytest.skip("no generated reproduction page committed")
    assert check_page(DOCS / "reproduction.md", folder) > 100
    # regenerating from the committed data gives the committed page
    docs = tmp_path / "docs"
    shutil.copytree(folder, docs / "reproduction")
    done = subprocess.run(
        [
            sys.executable,
            str(REPO / "scripts" / "reproduction_page.py"),
            "-",
            str(docs),
            "--from-data",
        ],
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    assert (docs / "reproduction.md").read_text() == (DOCS / "reproduction.md").read_text()
    for stem in ("fig13", "fig14", "fig15", "conflict"):
        assert (folder / f"{stem}.png").is_file(), stem
        assert f"reproduction/{stem}.png" in (DOCS / "reproduction.md").read_text()


@pytest.mark.long  # make test-long and CI (.ci/run); make test leaves it out
@pytest.mark.slow
def test_a_tiny_reproduction_end_to_end(tmp_path: Path) -> None:
    """scripts/reproduce.sh at 2 repetitions x 10 actions for four sweeps (one of them the
    robots at 3x, 4B4R-s3), then its page."""
    env = {
        **os.environ,
        "OUT": str(tmp_path / "out"),
        "CACHE": str(tmp_path / "cache"),
        "JOBS": "1",
        "ACTIONS": "10",
        "DOCS": str(tmp_path / "docs"),
        "LABEL": "Tiny test run",
        "SWEEPS": "2B-nbc 4B4C-nbc 4B8R-c45 4B4R-s3-nbc",
        "PY": sys.executable,
        "ERMTRACE": str(Path(sys.executable).parent / "ermtrace"),
    }
    done = subprocess.run(
        ["bash", str(REPO / "scripts" / "reproduce.sh"), "2"],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=900,
        check=False,
    )
    assert done.returncode == 0, done.stdout + done.stderr
    docs = tmp_path / "docs"
    page = docs / "reproduction.md"
    text = page.read_text()
    assert text.startswith("# Reproducing the paper's section 6") and "Tiny test run" in text
    for sweep in ("2B-nbc", "4B4C-nbc", "4B8R-c45", "4B4R-s3-nbc"):
        assert (docs / "reproduction" / "data" / sweep / "runs.csv.gz").is_file()
        assert f"**{sweep}:" in text
    assert "| `4B4R-s3-nbc` | 4B4R-s3 | nbc |" in text  # the 3x world, by its name
    assert (docs / "reproduction" / "fig13.png").is_file() and (
        docs / "reproduction" / "conflict.png"
    ).is_file()
    assert not (docs / "reproduction" / "fig14.png").exists()  # none of its sweeps ran
    assert check_page(page, docs / "reproduction") > 20
    timing = (tmp_path / "out" / "timing.tsv").read_text()
    assert "2B-nbc\t" in timing and "TOTAL\t" in timing
