"""A perception-sized log end to end: 100 objects in a 3 m arena seen through the
learner's field of view (tracks start and end mid-run), written as MCAP by simgen and
analysed by ``ermtrace analyze`` with nbc."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from ermtrace.ingest.loading import load
from simgen.observe import FieldOfView
from simgen.run import simulate
from simgen.scenarios import from_counts, with_world
from simgen.writers import write

from ..cli import run

pytestmark = pytest.mark.slow

BOXES, ROBOTS, ACTIONS = 20, 80, 60
SPEED = 3.0
"""The robots at 3x, as when this test was written (simgen's default is 12x since issue
25): the test is about tracks and ERM's grouping of them, and at 12x eighty robots in a
3 m arena mix boxes with robots in about half of ERM's merged groups at 60 actions."""


@pytest.fixture(scope="module")
def tracked_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    world = with_world(
        from_counts(BOXES, ROBOTS, SPEED, check=False), 3.0, FieldOfView(range=1.5, angle=180.0)
    )
    sim = simulate(world, actions=ACTIONS, seed=0)
    return write(sim, tmp_path_factory.mktemp("tracks") / "tracks.mcap")


def test_tracks_start_and_end_mid_run_in_the_log(tracked_log: Path) -> None:
    read = load(tracked_log)
    poses = read.poses[read.poses["object"] != "robot"]
    t0, t1 = read.poses["t"].min(), read.poses["t"].max()
    span = poses.groupby("object")["t"].agg(["min", "max"])
    assert len(span) >= 80, "most of the 100 objects come into view at some time"
    assert (span["min"] > t0 + 1.0).sum() >= 20, "tracks that start mid-run"
    assert (span["max"] < t1 - 1.0).sum() >= 20, "tracks that end mid-run"
    steps = read.observations.groupby("object")["step"].agg(["count", "min", "max"])
    assert (steps["count"] < steps["max"] - steps["min"] + 1).sum() >= 10, "tracks with holes"
    assert read.gaps > 0


def test_analyze_groups_a_tracked_world(tracked_log: Path, tmp_path: Path) -> None:
    out = tmp_path / "report"
    done = run("analyze", tracked_log, "-l", "nbc", "--slices", "30,60", "-q", "-o", out)
    assert done.returncode == 0, done.stderr
    report = json.loads((out / "report.json").read_text())
    behaviours = report["log"]["behaviours"]
    erm = {s["actions"]: s for s in report["slices"] if s["strategy"] == "ERM"}
    assert sorted(erm) == [30, 60]
    last = erm[60]
    groups = last["groups"]
    analysed = [o for g in groups for o in g]
    assert len(analysed) >= 50  # objects seen at two consecutive steps at least once
    merged = [g for g in groups if len(g) > 1]
    assert len(groups) < len(analysed) and len(merged) >= 5, "ERM merges tracks"
    # sensible groups: mostly one behaviour each, boxes with boxes, robots with robots
    assert last["purity"] >= 0.85
    mixed = [g for g in merged if len({behaviours[o] for o in g}) > 1]
    assert len(mixed) <= len(merged) // 3
    assert np.isfinite(last["box_average"])
