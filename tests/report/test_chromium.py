"""report.html in headless Chromium: it loads without console errors, the plots are
in the DOM, and the screenshot shows them (not a blank page)."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from matplotlib import image

from ermtrace.report import html

from .report_helpers import HOSTILE, sample_report

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
# On a developer's machine without Chromium these tests skip; in CI (CI=true), where
# scripts/test.sh installs it, a missing browser is a failure, not a silent skip.
pytestmark = pytest.mark.skipif(
    CHROMIUM is None and os.environ.get("CI", "").lower() not in ("1", "true"),
    reason="chromium not installed (scripts/test.sh installs it as root)",
)


def chromium(tmp_path: Path, page: Path, *args: str) -> subprocess.CompletedProcess[str]:
    assert CHROMIUM is not None
    cmd = [
        CHROMIUM,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        f"--user-data-dir={tmp_path / 'profile'}",
        "--enable-logging=stderr",
        "--v=0",
        *args,
        page.as_uri(),
    ]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120, check=False)


def render_page(tmp_path: Path) -> Path:
    page = tmp_path / "report.html"
    page.write_text(html.render_html(sample_report(HOSTILE, repetitions=3)), encoding="utf-8")
    return page


def test_dom_has_plots_and_no_console_errors(tmp_path: Path) -> None:
    page = render_page(tmp_path)
    done = chromium(tmp_path, page, "--dump-dom")
    assert done.returncode == 0, done.stderr[-2000:]
    dom = done.stdout
    assert 'class="plot curves-plot"' in dom
    assert dom.count('class="plot merge-tree"') == 3
    assert "<script" not in dom  # hostile names stayed text
    assert "&lt;script&gt;alert(1)&lt;/script&gt;" in dom
    console = [line for line in done.stderr.splitlines() if ":CONSOLE" in line]
    assert console == [], console


def test_screenshot_shows_the_curves(tmp_path: Path) -> None:
    page = render_page(tmp_path)
    shot = tmp_path / "shot.png"
    done = chromium(tmp_path, page, f"--screenshot={shot}", "--window-size=1200,1400")
    assert done.returncode == 0 and shot.exists(), done.stderr[-2000:]
    pixels = image.imread(shot)[..., :3]
    assert pixels.shape[0] >= 1000 and pixels.shape[1] >= 1000
    non_white = np.any(pixels < 0.95, axis=-1).mean()
    assert non_white > 0.03, f"page looks blank ({non_white:.3%} non-white)"
    # ERM's curve colour (#9467bd) and MergeAll's (#d62728) are drawn by the plot only.
    for rgb in ((0x94, 0x67, 0xBD), (0xD6, 0x27, 0x28)):
        target = np.array(rgb) / 255.0
        close = np.all(np.abs(pixels - target) < 0.04, axis=-1).sum()
        assert close > 50, f"no plotted pixels of colour {rgb}"


def test_real_analysis_report_opens(tmp_path: Path) -> None:
    import ermtrace

    sample = Path(__file__).resolve().parents[2] / "sample_logs" / "4b4r-parquet.parquet"
    out = tmp_path / "rep"
    ermtrace.analyze(sample, learner="nbc", u=15, n=5).write(out)
    done = chromium(tmp_path, out / "report.html", "--dump-dom")
    assert done.returncode == 0, done.stderr[-2000:]
    assert 'class="plot curves-plot"' in done.stdout
    assert done.stdout.count('class="plot merge-tree"') == 2
    assert [line for line in done.stderr.splitlines() if ":CONSOLE" in line] == []


@pytest.mark.long
def test_a_long_run_writes_a_small_folder_whose_page_opens(tmp_path: Path) -> None:
    """Issue 23: 4B8R, 1,600 actions, the default slices (every 5 actions): the report
    folder stays within 20 MB (about 35 MB when report.json and report.html held every
    evaluated pair) and the page renders in Chromium. About 4 minutes on two cores
    (8.5 MB written, docs/engine.md)."""
    import ermtrace
    from simgen.cli import main as simgen

    log = tmp_path / "4b8r.mcap"
    assert simgen(["--scenario", "4B8R", "--actions", "1600", "--seed", "0", "-o", str(log)]) == 0
    # two workers: the same records as one (tests/engine/test_search.py), half the wall
    out = ermtrace.analyze(log, learner="nbc", jobs=2).write(tmp_path / "rep")
    sizes = {p.name: p.stat().st_size for p in out.iterdir()}
    assert sum(sizes.values()) <= 20_000_000, sizes
    assert ermtrace.Analysis.read(out).document["pairs"]["rows"] > 20_000  # ~100 a slice
    shot = tmp_path / "shot.png"
    done = chromium(
        tmp_path, out / "report.html", f"--screenshot={shot}", "--window-size=1200,1400"
    )
    assert done.returncode == 0 and shot.exists(), done.stderr[-2000:]
    pixels = image.imread(shot)[..., :3]
    assert np.any(pixels < 0.95, axis=-1).mean() > 0.03, "page looks blank"
    dom = chromium(tmp_path, out / "report.html", "--dump-dom")
    assert dom.returncode == 0, dom.stderr[-2000:]
    assert dom.stdout.count('class="plot merge-tree"') == 320
    assert [line for line in dom.stderr.splitlines() if ":CONSOLE" in line] == []
