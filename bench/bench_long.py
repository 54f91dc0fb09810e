"""Long logs: time per slice against learning-set size, and a whole 1,600-action run.

simgen 4B8R logs of 100, 400 and 1,600 actions (seed 5; ``--quick``: 100 and 400),
learning sets straight from the simulated observations (no file: ingest has its own
bench), exact GLOO, the shipped dense test grid, nbc and c45. For each log the
strategies run at a few slices (``replay(actions=...)``, what ``--slices`` does) and
the bench prints, per slice, the examples per object, the seconds of ERM and of all
four strategies together (grouping, group models, scoring), and ERM's seconds per
1,000 examples per object: flat means the per-slice cost grows like the sets.

Then the 1,600-action log with each learner at every 100th action (``--slices
100,...,1600``, 16 slices x 4 strategies, one process, one core; nbc against the
2-minute target), and the default analysis (a slice every u = 5 actions, 320 slices) estimated from those
slices' times (interpolated by size). ``--quick`` skips it.

Run: ``.venv/bin/python -m bench long [--quick] [--learner=nbc|c45]`` (both learners
unless one is named).
"""

from __future__ import annotations

import time

import numpy as np

LEARNERS = ("nbc", "c45")
STRATEGIES = ["NoMerging", "MergeAll", "Oracle", "ERM"]


def problem(actions: int):
    """(learning sets, test grid) of a simgen 4B8R run."""
    from ermtrace.learningsets import LearningSets
    from simgen.run import simulate
    from simgen.scenarios import builtin

    run = simulate(builtin("4B8R-s3"), actions=actions, seed=5)
    sets = LearningSets.from_observations(run.observations, behaviours=run.metadata["behaviours"])
    return sets, run.testgrid


def per_slice(sets, test, learner: str, points: list[int]) -> list[tuple[int, int, float, float]]:
    """``[(actions, mean examples per object, ERM s, all strategies s)]``."""
    from ermtrace.engine.loop import replay
    from ermtrace.learners import make

    out = []
    for a in points:
        res = replay(
            sets, make(learner), STRATEGIES, u=5, test=test, actions=[a], keep_models=False
        )
        erm = sum(s.elapsed_s for s in res.slices if s.strategy == "ERM")
        total = sum(s.elapsed_s for s in res.slices)
        size = round(sum(res.slices[0].sizes.values()) / len(res.slices[0].sizes))
        out.append((a, size, erm, total))
    return out


def chosen_learners(argv: list[str]) -> tuple[str, ...]:
    """The learners of ``--learner=a,b`` among ``argv``, else both."""
    for arg in argv:
        if arg.startswith("--learner="):
            return tuple(arg.split("=", 1)[1].split(","))
    return LEARNERS


def main(quick: bool = False, learners: tuple[str, ...] | None = None) -> None:
    import sys

    from ermtrace.engine.loop import replay
    from ermtrace.learners import make

    if learners is None:
        learners = chosen_learners(sys.argv[1:])

    logs = (100, 400) if quick else (100, 400, 1600)
    problems = {a: problem(a) for a in logs}
    # first use: numba's cache, imports, the test grid's encoding
    small, grid = problems[100]
    for learner in learners:
        replay(small, make(learner), STRATEGIES, u=5, test=grid, actions=[10])
    print(
        "time per slice against learning-set size (4B8R, seed 5, exact GLOO, u = 5, "
        "test grid of 3600 examples)",
        flush=True,
    )
    print(
        "| learner | log (actions) | slice (actions) | examples per object | ERM s | "
        "all four strategies s | ERM s per 1000 examples per object |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for learner in learners:
        for total in logs:
            sets, test = problems[total]
            points = sorted({p for p in (50, 100, 200, 400, 800, 1600) if p <= total} | {total})
            for a, size, erm, all4 in per_slice(sets, test, learner, points):
                print(
                    f"| {learner} | {total} | {a} | {size} | {erm:.3f} | {all4:.3f} | "
                    f"{1000 * erm / max(size, 1):.3f} |",
                    flush=True,
                )
    if quick:
        return
    sets, test = problems[1600]
    points = list(range(100, 1601, 100))
    for learner in learners:
        start = time.perf_counter()
        res = replay(
            sets, make(learner), STRATEGIES, u=5, test=test, actions=points, keep_models=False
        )
        wall = time.perf_counter() - start
        # the issue's 2-minute target is nbc's; c45's is "practical"
        verdict = (" (meets" if wall < 120 else " (misses") + " the 2-minute target)"
        print(
            f"1600-action log, {learner}, --slices 100,200,...,1600 (16 slices x 4 "
            f"strategies): {wall:.1f} s{verdict if learner == 'nbc' else ''}",
            flush=True,
        )
        # every u = 5 actions: 320 slices, each costing what a slice of its size costs
        per = {s.actions: 0.0 for s in res.slices}
        for s in res.slices:
            per[s.actions] += s.elapsed_s
        every5 = sum(
            float(np.interp(a, points, [per[p] for p in points])) for a in range(5, 1601, 5)
        )
        print(
            f"1600-action log, {learner}, every 5 actions (320 slices), estimated from "
            f"those slices' times: {every5:.0f} s",
            flush=True,
        )


if __name__ == "__main__":
    import sys

    main(quick="--quick" in sys.argv)
