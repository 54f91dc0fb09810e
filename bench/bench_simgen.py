"""simgen speed: simulated learner actions per second for 4B8R, pose logging on vs off.

The baseline is the same simulation without the pose stream, measured in the same
run; the ratio says what logging poses at 30 Hz costs. Writer throughput (MCAP,
Parquet) is reported relative to the simulation time of the same run.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from simgen.run import simulate
from simgen.scenarios import builtin
from simgen.writers import write


def _actions_per_second(
    actions: int, repeats: int, pose_rate_hz: int | None, name: str = "4B8R"
) -> tuple[float, float]:
    scenario = builtin(name)
    best = float("inf")
    for seed in range(repeats):
        start = time.perf_counter()
        simulate(scenario, actions=actions, seed=seed, pose_rate_hz=pose_rate_hz, testgrid=False)
        best = min(best, time.perf_counter() - start)
    return actions / best, best


def main(quick: bool) -> None:
    actions, repeats = (30, 2) if quick else (100, 3)
    off, t_off = _actions_per_second(actions, repeats, None)
    on, t_on = _actions_per_second(actions, repeats, 30)
    print(f"   4B8R, {actions} actions, best of {repeats}")
    print(f"   poses off: {off:8.1f} actions/s ({t_off:.3f} s per run)  [baseline]")
    print(
        f"   poses 30 Hz: {on:6.1f} actions/s ({t_on:.3f} s per run)  ratio on/off = {on / off:.2f}"
    )
    bare, _ = _actions_per_second(actions, repeats, None, "4B8R-nofs")
    print(
        f"   poses off, learner without foresight: {bare:6.1f} actions/s  "
        f"ratio foresight/without = {off / bare:.2f}"
    )
    run = simulate(builtin("4B8R-s3"), actions=actions, seed=0, pose_rate_hz=30, testgrid=False)
    with tempfile.TemporaryDirectory() as d:
        for fmt in ("mcap", "parquet"):
            start = time.perf_counter()
            write(run, Path(d) / f"run.{fmt}", fmt)
            elapsed = time.perf_counter() - start
            print(
                f"   write {fmt:8s}: {elapsed:.3f} s = {elapsed / t_on:.2f} x the simulation time"
            )
    start = time.perf_counter()
    from simgen.testgrid import testgrid

    testgrid()
    elapsed = time.perf_counter() - start
    print(
        f"   dense test grid (3600 one-action runs): {elapsed:.2f} s = {elapsed / t_on:.1f} x a 4B8R run"
    )
