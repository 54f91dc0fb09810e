"""`ermtrace analyze` wall time per learner, and sweep throughput with 1 vs 2 workers.

- analyze: the whole command (ingest, LEARNING-LOOP replay with all four
  strategies, report.json, HTML, atomic write) on one simgen 4B8R log of 100
  actions (40 with --quick) for c45 and nbc; ratios against the fastest. The svm's
  leave-one-out makes a 100-action replay take far longer than the others, so all
  three learners are also timed on a 10-action log (5 with --quick) of the same
  scenario, which gives the svm ratio.
- sweep: repetitions per minute of a small simgen sweep with 1 and with 2 local
  worker processes (no cache), after a warm-up that pays the per-process start
  (imports, the dense test grid); the ratio is the speed-up from the second worker.

Run: ``.venv/bin/python -m bench commands [--quick]`` (``bench analyze`` compares
the analyze command with the previous main).
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

LEARNERS = ("c45", "nbc", "svm")


def _write_log(folder: Path, actions: int) -> Path:
    from simgen.run import simulate
    from simgen.scenarios import builtin
    from simgen.writers import write

    run = simulate(builtin("4B8R-s3"), actions=actions, seed=3)
    return write(run, folder / "4b8r.mcap", "mcap")


def _analyze(log: Path, learner: str, out: Path) -> float:
    import ermtrace

    start = time.perf_counter()
    ermtrace.analyze(log, learner=learner, u=5, n=5).write(out, force=True)
    return time.perf_counter() - start


def _sweep_rate(jobs: int, repetitions: int, actions: int) -> float:
    from ermtrace import repetitions
    from ermtrace.config import AnalysisConfig

    spec = repetitions.SweepSpec(
        AnalysisConfig(learner="nbc", u=5, seed=100),
        scenario="4B4R-s3",
        actions=actions,
        repetitions=repetitions,
    )
    start = time.perf_counter()
    outcome = repetitions.run_sweep(spec, cache_dir=None, jobs=jobs, progress=False)
    elapsed = time.perf_counter() - start
    assert outcome.computed == repetitions
    return repetitions / elapsed * 60.0


def _table(folder: Path, actions: int, learners: tuple[str, ...]) -> None:
    log = _write_log(folder, actions)
    print(
        f"analyze: 4B8R-s3, {actions} actions, u = 5, all strategies, shipped test grid "
        f"({log.stat().st_size / 1e6:.1f} MB MCAP)",
        flush=True,
    )
    times = {}
    for learner in learners:
        times[learner] = _analyze(log, learner, folder / learner)
        print(f"   {learner:4s} {times[learner]:8.2f} s", flush=True)
    fastest = min(times.values())
    print(
        "   ratios: "
        + ", ".join(f"{k} {v / fastest:.2f}x" for k, v in times.items())
        + " the fastest",
        flush=True,
    )


def main(quick: bool) -> None:
    with tempfile.TemporaryDirectory(prefix="bench-analyze-") as tmp:
        folder = Path(tmp)
        for name in ("warm", "long", "short"):
            (folder / name).mkdir()
        # Imports, the dense test grid and other first-use caches, not timed.
        _analyze(_write_log(folder / "warm", 10), "nbc", folder / "warm" / "out")
        _table(folder / "long", 40 if quick else 100, ("c45", "nbc"))
        _table(folder / "short", 5 if quick else 10, LEARNERS)

    reps = 4 if quick else 8
    sweep_actions = 20 if quick else 40
    print(f"sweep: 4B4R, {sweep_actions} actions, nbc, {reps} repetitions, no cache", flush=True)
    _sweep_rate(1, 1, sweep_actions)  # warm the in-process test grid
    _sweep_rate(2, 4, sweep_actions)  # start and warm both workers (loky keeps them)
    one = _sweep_rate(1, reps, sweep_actions)
    two = _sweep_rate(2, reps, sweep_actions)
    print(f"   1 worker  {one:7.1f} repetitions/min")
    print(f"   2 workers {two:7.1f} repetitions/min   {two / one:5.2f}x one worker")
