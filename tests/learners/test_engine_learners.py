"""What the engine fits for a paper learner keeps scikit-learn out of the run.

``make_for_engine`` gives nbc and c45 their scikit-learn-free cores
(``learners/nbc/core.py``, ``learners/c45/core.py``), so a whole analysis with either
imports neither scikit-learn nor scipy.stats (most of a second of start-up).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

SAMPLE = Path(__file__).resolve().parents[2] / "sample_logs" / "4b4r-cdr.mcap"


@pytest.mark.parametrize("learner", ["nbc", "c45"])
def test_an_analysis_imports_neither_scikit_learn_nor_scipy_stats(
    learner: str, tmp_path: Path
) -> None:
    code = (
        "import sys\n"
        "from ermtrace import pipeline\n"
        f"pipeline.analyze({str(SAMPLE)!r}, learner={learner!r})"
        f".write({str(tmp_path / 'out')!r})\n"
        "loaded = sorted(m for m in ('sklearn', 'scipy.stats') if m in sys.modules)\n"
        "print(','.join(loaded) or 'none')\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=600
    )
    assert done.stdout.strip().splitlines()[-1] == "none"
    assert (tmp_path / "out" / "report.html").is_file()
