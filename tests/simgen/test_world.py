"""Perception-sized worlds: an arena of any size holding hundreds of objects, and a field
of view, so that tracks start and end mid-run in every format simgen writes."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from ermtrace.errors import InputError
from ermtrace.geometry import dist_ang
from ermtrace.ingest.loading import load
from simgen.arena import ArenaParams, place
from simgen.bodies import RobotParams, footprint_radius
from simgen.cli import main
from simgen.observe import FieldOfView
from simgen.run import SimRun, build_arena, simulate
from simgen.scenarios import builtin, from_counts, load_file, with_world
from simgen.testgrid import cached_testgrid
from simgen.writers import write

VIEW = FieldOfView(range=1.0, angle=150.0)


@pytest.fixture(scope="module")
def seen_run() -> SimRun:
    """12 boxes and 12 mobile robots in a 3 m arena, seen through VIEW, 40 actions."""
    world = with_world(from_counts(12, 12, check=False), 3.0, VIEW)
    return simulate(world, actions=40, seed=4)


def test_more_objects_fit_in_a_larger_arena() -> None:
    with pytest.raises(InputError, match=r"do not fit in the 2 m x 2 m arena.*--arena-size"):
        from_counts(25, 95)
    world = with_world(from_counts(25, 95, check=False), 3.0)
    assert world.arena.size == 3.0 and len(world.objects) == 120
    run = simulate(world, actions=3, seed=0, testgrid=False)
    assert run.metadata["arena"]["size"] == 3.0
    assert run.metadata["scenario_spec"]["arena_size"] == 3.0
    p = run.poses
    assert p["x"].abs().max() < 1.5 and p["y"].abs().max() < 1.5
    assert p["x"].abs().max() > 1.0  # the objects use the floor beyond the paper's walls
    with pytest.raises(InputError, match="arena size must be in"):
        with_world(builtin("1B"), 0.1)


def test_the_paper_scenarios_keep_their_arena_and_metadata() -> None:
    world = builtin("4B8R")
    assert world.arena == ArenaParams() and world.arena.size == 2.0 and world.view is None
    spec = world.to_dict()
    assert set(spec) == {"name", "learner_foresight", "objects"}


@pytest.mark.parametrize(("objects", "size"), [(300, 6.0), (1000, 8.0)])
def test_hundreds_of_objects_are_placed_apart(objects: int, size: float) -> None:
    world = with_world(from_counts(objects // 4, objects - objects // 4, check=False), size)
    arena = build_arena(world, seed=1)
    xy = np.array([[b.position.x, b.position.y] for b in arena.bodies])
    robot = RobotParams()
    radii = np.array(
        [footprint_radius("robot", robot)]
        + [footprint_radius(o.kind, robot) for o in world.objects]
    )
    d = np.hypot(*(xy[:, None, :] - xy[None, :, :]).transpose(2, 0, 1))
    np.fill_diagonal(d, np.inf)
    assert len(xy) == objects + 1
    assert np.all(d >= radii[:, None] + radii[None, :])
    assert np.all(np.abs(xy) + radii[:, None] <= size / 2)


def test_placement_refuses_what_it_cannot_place() -> None:
    rng = np.random.default_rng(0)
    assert place(rng, [0.3] * 40, 1.0, tries=50) is None


def test_field_of_view_hides_objects_from_the_poses_and_observations(seen_run: SimRun) -> None:
    obs = seen_run.observations
    assert (obs["dist"] <= VIEW.range).all() and (obs["ang"].abs() <= VIEW.angle / 2).all()
    p = seen_run.poses
    robot = p[p["object"] == "robot"].set_index("t")
    assert len(robot) == p["t"].nunique()  # the learner's own pose at every sample
    others = p[p["object"] != "robot"]
    r = robot.loc[others["t"]]
    d, a = dist_ang(r["x"].to_numpy(), r["y"].to_numpy(), r["yaw"].to_numpy(),
                    others["x"].to_numpy(), others["y"].to_numpy())  # fmt: skip
    assert (d <= VIEW.range).all() and (np.abs(a) <= VIEW.angle / 2).all()
    # without the view, the same run (same seed) has every object at every sample
    full = simulate(with_world(from_counts(12, 12, check=False), 3.0), 40, seed=4, testgrid=False)
    assert len(full.observations) == 41 * 24 > len(obs)
    kept = full.observations.merge(obs[["step", "object"]], on=["step", "object"])
    pd.testing.assert_frame_equal(kept, obs.reset_index(drop=True), check_dtype=False)
    assert seen_run.metadata["view"] == {"range": 1.0, "angle": 150.0}


def test_tracks_start_and_end_mid_run(seen_run: SimRun) -> None:
    p = seen_run.poses
    t0, t1 = p["t"].min(), p["t"].max()
    span = p[p["object"] != "robot"].groupby("object")["t"].agg(["min", "max", "count"])
    assert (span["min"] > t0).sum() >= 3, "objects entering the view"
    assert (span["max"] < t1).sum() >= 3, "objects leaving the view"
    samples = p["t"].nunique()
    assert (span["count"] < samples).all()
    steps = seen_run.observations.groupby("object")["step"]
    assert (steps.apply(lambda s: bool((np.diff(np.sort(s)) > 1).any()))).any(), (
        "an object that leaves the view and comes back"
    )


FORMATS = {
    "mcap": "run.mcap",
    "mcap-json": "json.mcap",
    "rosbag1": "run.bag",
    "rosbag2-sqlite3": "ros2",
    "rosbag2-mcap": "ros2mcap",
    "csv": "run.csv",
    "parquet": "run.parquet",
}


@pytest.mark.parametrize("fmt", sorted(FORMATS))
def test_every_format_carries_the_tracks_and_ingest_keeps_the_gaps(
    fmt: str, seen_run: SimRun, tmp_path: Path
) -> None:
    path = write(seen_run, tmp_path / FORMATS[fmt], fmt)
    got = load(path)
    ref = seen_run.observations
    key = ["step", "object"]
    if fmt == "parquet":  # simgen's own observations table, as it is
        assert sorted(map(tuple, got.observations[key].to_numpy().tolist())) == sorted(
            map(tuple, ref[key].to_numpy().tolist())
        )
    else:
        # the pose stream, sample by sample, as simgen logged it
        poses = got.poses
        t = poses["t"] - poses["t"].min()
        have = sorted(zip(np.round(t * 1e6).astype(np.int64), poses["object"], strict=True))
        want = seen_run.poses
        want_keys = sorted(
            zip(np.round(want["t"] * 1e6).astype(np.int64), want["object"], strict=True)
        )
        assert have == want_keys
        # ingest's rule (docs/ingest.md): a step start with no sample within max_age is
        # a gap; one within max_age (the object left or enters the view just then) is used
        merged = got.observations.merge(ref, on=key, how="outer", indicator=True)
        assert (merged["_merge"] != "right_only").all(), "every row simgen observed is read"
        extra = merged[merged["_merge"] == "left_only"]
        at = seen_run.actions.set_index("step")["t"]
        by_object = want.groupby("object")["t"]
        for step, name in zip(extra["step"], extra["object"], strict=True):
            ts = by_object.get_group(name).to_numpy()
            near = np.abs(ts - at[step])
            assert near.min() > 1e-9 and near.min() <= 0.2 + 1e-9, (step, name)
    assert got.gaps > 0
    assert any(w.kind.value == "gap" for w in got.warnings)


def test_learning_sets_make_no_example_across_a_gap(seen_run: SimRun) -> None:
    from ermtrace.learningsets import LearningSets

    obs = seen_run.observations
    sets = LearningSets.from_observations(obs)
    rows = set(zip(obs["object"], obs["step"], strict=True))
    for object_id in sets.ids:
        steps = sets[object_id].steps
        assert all((object_id, int(s)) in rows and (object_id, int(s) + 1) in rows for s in steps)
    expected = sum(
        int((np.diff(np.sort(g.to_numpy())) == 1).sum()) for _, g in obs.groupby("object")["step"]
    )
    assert sum(len(sets[o]) for o in sets.ids) == expected


def test_the_test_grid_is_the_papers_in_any_world(seen_run: SimRun) -> None:
    paper = cached_testgrid(RobotParams(), ArenaParams())
    assert seen_run.testgrid is not None
    pd.testing.assert_frame_equal(seen_run.testgrid, paper)


def test_cli_and_scenario_files_take_the_arena_and_the_view(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "big.parquet"
    args = ["--boxes", "25", "--robots", "95", "--actions", "2", "--no-testgrid", "-o", str(out)]
    assert main(args) == 2
    assert "do not fit" in capsys.readouterr().err
    assert main([*args, "--arena-size", "3", "--view-range", "1.2", "--view-angle", "90"]) == 0
    assert "25B95R" in capsys.readouterr().out
    from simgen.writers.parquet import read

    meta = read(out)["metadata"]
    assert meta["arena"]["size"] == 3.0 and meta["view"] == {"range": 1.2, "angle": 90.0}
    toml = tmp_path / "room.toml"
    toml.write_text(
        "[arena]\nsize = 6\n[view]\nrange = 1.5\nangle = 120\n"
        "[[objects]]\nkind = 'box'\ncount = 75\n[[objects]]\nkind = 'robot'\ncount = 225\n"
    )
    world = load_file(toml)
    assert world.arena.size == 6.0 and len(world.objects) == 300
    assert world.view == FieldOfView(1.5, 120.0)
    # an option overrides the file's view, keeping what it does not name
    csv = tmp_path / "r.csv"
    assert main(["--scenario-file", str(toml), "--view-angle", "360", "--actions", "1",
                 "--no-testgrid", "-o", str(csv)]) == 0  # fmt: skip
    meta = json.loads(csv.with_name("r.meta.json").read_text())
    assert meta["view"] == {"range": 1.5, "angle": 360.0} and meta["arena"]["size"] == 6.0
    assert math.isinf(FieldOfView().range) and FieldOfView().to_dict()["range"] is None


BAD = {
    "arena_size": (["--arena-size", "0.1"], "arena size must be in"),
    "view_range": (["--view-range", "0"], "--view-range must be in"),
    "view_angle": (["--view-angle", "400"], "--view-angle must be in"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_world_options_exit_2_with_one_line(
    case: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    extra, message = BAD[case]
    assert main(["--scenario", "1B", "--actions", "1", "-o", str(tmp_path / "r.mcap"), *extra]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
    assert not list(tmp_path.iterdir())


BAD_FILES = {
    "arena_type": ("arena = 3", "[arena] must be a table"),
    "arena_key": ("[arena]\nwidth = 3", "unknown key"),
    "arena_small": ("[arena]\nsize = 0.2", "[arena] size must be in"),
    "view_key": ("[view]\nfov = 3", "unknown key"),
    "view_angle": ("[view]\nangle = 361", "[view] angle must be in"),
    "view_range": ("[view]\nrange = -1", "[view] range must be in"),
    "too_many": ("[[objects]]\nkind = 'box'\ncount = 1001", "count must be an integer"),
}


@pytest.mark.parametrize("case", sorted(BAD_FILES))
def test_malformed_world_in_scenario_files(case: str, tmp_path: Path) -> None:
    text, message = BAD_FILES[case]
    path = tmp_path / f"{case}.toml"
    path.write_text(text)
    with pytest.raises(InputError, match=message.replace("[", r"\[").replace("]", r"\]")) as info:
        load_file(path)
    assert info.value.path == str(path)
    assert "\n" not in info.value.one_line()


def test_same_seed_same_world() -> None:
    world = with_world(from_counts(6, 6, check=False), 2.5, VIEW)
    a = simulate(world, actions=10, seed=3, testgrid=False)
    b = simulate(world, actions=10, seed=3, testgrid=False)
    pd.testing.assert_frame_equal(a.observations, b.observations)
    pd.testing.assert_frame_equal(a.poses, b.poses)
