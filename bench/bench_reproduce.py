"""How long ``scripts/reproduce.sh`` takes: its nbc and c45 sweeps, from measured
per-repetition times.

Each nbc and c45 sweep of the script (nbc on 1B, 2B, 4B, 4B4R, 4B8R, nbc with
window 0.5 on 4B4R and 4B8R, nbc on the fast-6 4B8R scenario file, c45 on 4B8R; 100
actions, exact GLOO) runs a few repetitions here (seeds 0, 1, ...; no cache; one
process), exactly as a sweep worker computes them (simulation, learning sets, the
replay of all four strategies every 5 actions on the dense test grid). Then two
repetitions of 4B8R nbc run on 2 workers to measure what the second worker gives
on this machine. The estimate of the script with 100 repetitions and ``JOBS=2`` is
the sum over sweeps of 100 x the mean repetition time, divided by that 2-worker
speed-up. The svm sweep (``--gloo-folds 10``) is not part of it.

Run: ``.venv/bin/python -m bench reproduce [--quick]`` (``--quick``: one repetition
per sweep and no 2-worker measurement, which is then taken as 2.0x).
"""

from __future__ import annotations

import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
SWEEPS = (
    ("1B-nbc", "1B", None, "nbc", {}),
    ("2B-nbc", "2B", None, "nbc", {}),
    ("4B-nbc", "4B", None, "nbc", {}),
    ("4B4R-nbc", "4B4R", None, "nbc", {}),
    ("4B8R-nbc", "4B8R", None, "nbc", {}),
    ("4B4R-nbc-w05", "4B4R", None, "nbc", {"window_proportion": 0.5}),
    ("4B8R-nbc-w05", "4B8R", None, "nbc", {"window_proportion": 0.5}),
    ("4B8R-fast6-nbc", None, "scripts/reproduce_4B8R_fast6.toml", "nbc", {}),
    ("4B8R-c45", "4B8R", None, "c45", {}),
)
REPETITIONS = 100
JOBS = 2
TARGET_MIN = 20.0


def spec(scenario, scenario_file, learner, params, reps, seed=0):
    from ermtrace.config import AnalysisConfig
    from ermtrace.repetitions import SweepSpec

    toml = None
    if scenario_file is not None:
        from simgen.scenarios import load_file

        scenario = load_file(REPO / scenario_file).name
        toml = (REPO / scenario_file).read_text(encoding="utf-8")
    return SweepSpec(
        AnalysisConfig(learner=learner, learner_params=params, u=5, n=5, seed=seed),
        scenario=scenario,
        scenario_toml=toml,
        actions=100,
        repetitions=reps,
    )


def timed(s, jobs: int) -> float:
    return timed_cpu(s, jobs)[0]


def timed_cpu(s, jobs: int) -> tuple[float, float]:
    """(wall s, CPU s of this process and its children) of one sweep, no cache."""
    import resource

    from ermtrace.repetitions import run_sweep

    def cpu() -> float:
        own = time.process_time()
        kids = resource.getrusage(resource.RUSAGE_CHILDREN)
        return own + kids.ru_utime + kids.ru_stime

    start, cpu0 = time.perf_counter(), cpu()
    outcome = run_sweep(s, cache_dir=None, jobs=jobs, progress=False)
    assert outcome.computed == s.repetitions
    return time.perf_counter() - start, cpu() - cpu0


def main(quick: bool = False) -> None:
    reps = 1 if quick else 3
    timed(spec("1B", None, "nbc", {}, 1), 1)  # imports, numba's cache
    timed(spec("1B", None, "c45", {}, 1), 1)
    print(
        f"per-repetition times ({reps} repetitions per sweep, 100 actions, one process)", flush=True
    )
    print(
        "| sweep | s per repetition | CPU s per repetition | "
        "estimated s for 100 repetitions (one worker) |"
    )
    print("| --- | --- | --- | --- |")
    total = 0.0
    total_cpu = 0.0
    for name, scenario, scenario_file, learner, params in SWEEPS:
        wall_s, cpu_s = timed_cpu(spec(scenario, scenario_file, learner, params, reps), 1)
        per, per_cpu = wall_s / reps, cpu_s / reps
        total += per * REPETITIONS
        total_cpu += per_cpu * REPETITIONS
        print(
            f"| {name} | {per:.2f} | {per_cpu:.2f} | {per * REPETITIONS:.0f} |",
            flush=True,
        )
    if quick:
        speedup = 2.0
    else:
        one = timed(spec("4B8R", None, "nbc", {}, 2, seed=50), 1)
        timed(spec("4B8R", None, "nbc", {}, 2, seed=60), 2)  # start the workers
        two = timed(spec("4B8R", None, "nbc", {}, 2, seed=50), 2)
        speedup = one / two
    wall = total / speedup
    verdict = "meets" if wall / 60 <= TARGET_MIN else "misses"
    print(
        f"nbc and c45 sweeps of scripts/reproduce.sh, {REPETITIONS} repetitions, JOBS={JOBS}: "
        f"{total / 60:.1f} min of one worker / {speedup:.2f}x (2 workers here) = "
        f"{wall / 60:.1f} min wall clock ({verdict} the {TARGET_MIN:.0f}-minute target); "
        f"from CPU seconds (what a quiet machine's wall time approaches): "
        f"{total_cpu / 60:.1f} min of one worker, {total_cpu / speedup / 60:.1f} min",
        flush=True,
    )


if __name__ == "__main__":
    import sys

    main(quick="--quick" in sys.argv)
