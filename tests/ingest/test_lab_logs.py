"""A lab's own logs: tf chains and /tf_static, custom action names, a bumper elsewhere,
cmd_vel-only steps with jitter, and every mapping problem reported in one run."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ermtrace.errors import InputError
from ermtrace.ingest import build_mapping, load

from .lablogs import (
    LABELS,
    CmdVelRun,
    write_cmd_vel_ros2_bag,
    write_odom_ros1_bag,
    write_tf_only_mcap,
)
from .synth import Synth

ACTIONS_TABLE = {v: k for k, v in LABELS.items()}


def expected(s: Synth, renames: dict[str, str]):
    want = s.expected()
    want["object"] = want["object"].map(lambda o: renames.get(o, o))
    return want.sort_values(["step", "object"], kind="stable", ignore_index=True)


def assert_obs(got, want) -> None:
    assert got["step"].tolist() == want["step"].tolist()
    assert got["object"].tolist() == want["object"].tolist()
    np.testing.assert_allclose(got["dist"], want["dist"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(got["ang"], want["ang"], rtol=0, atol=1e-9)
    assert got["action"].tolist() == want["action"].tolist()


def test_tf_chain_and_a_static_object_never_ages(tmp_path: Path) -> None:
    s = Synth(seed=3)
    path = tmp_path / "tf.mcap"
    write_tf_only_mcap(s, path)
    m = build_mapping(
        robot_frame="base_link", action_topic="/planner/decision", actions=ACTIONS_TABLE
    )
    res = load(path, m)
    assert_obs(res.observations, expected(s, {"box_a": "crate_a"}))
    assert res.gaps == 0
    assert res.resolved["world_frame"] == "map"
    assert res.resolved["tf_chains"] == {"robot": "map -> odom -> base_link"}
    assert res.resolved["static"] == ["crate_a"]
    assert not any("crate_a" in w for w in map(str, res.warnings)), res.warnings


def test_custom_action_names_bumper_and_glob_names(tmp_path: Path) -> None:
    s = Synth(seed=4)
    bag = tmp_path / "odom.bag"
    write_odom_ros1_bag(s, bag, bumps=(3,))
    base = {
        "robot_topic": "/vicon/turtlebot/turtlebot",
        "objects": ("/vicon/*/*",),
        "action_topic": "/planner/decision",
        "actions": ACTIONS_TABLE,
    }
    res = load(bag, build_mapping(**base, bumper_topic="/base/bumper"))
    assert_obs(res.observations, expected(s, {"box_a": "crate_a"}))
    assert res.actions["interrupted"].tolist() == [k == 3 for k in range(len(s.actions))]
    quiet = load(bag, build_mapping(**base))
    assert not quiet.actions["interrupted"].any()
    assert any("/base/bumper" in w and "bumper_topic" in w for w in map(str, quiet.warnings))


def test_labels_the_actions_table_does_not_name_are_kept(tmp_path: Path) -> None:
    s = Synth(seed=4)
    bag = tmp_path / "odom.bag"
    write_odom_ros1_bag(s, bag)
    m = build_mapping(
        robot_topic="/vicon/turtlebot/turtlebot",
        objects=("/vicon/*/*",),
        action_topic="/planner/decision",
        actions={"forward": "straight"},
    )
    got = load(bag, m).actions["action"].tolist()
    assert got == ["straight" if LABELS[a] == "forward" else LABELS[a] for _, a in s.actions]


def test_bad_mapping_lists_every_problem(tmp_path: Path) -> None:
    s = Synth(seed=4, seconds=3)
    bag = tmp_path / "odom.bag"
    write_odom_ros1_bag(s, bag)
    (tmp_path / "lab.toml").write_text(
        'robot_topik = "/x"\ndead_band = -1\nrobot_topic = "/nope"\nobjects = ["/mocap/*/pose"]\n'
        'action_topic = "/planner/decision"\n[actions]\nforward = " "\n'
    )
    m = build_mapping(tmp_path / "lab.toml", lenient=True)
    with pytest.raises(InputError) as info:
        load(bag, m)
    msg = str(info.value)
    assert msg.count(";") >= 4, msg
    for part in ("robot_topik", "dead_band", "forward = ''", "/nope", "/mocap/*/pose"):
        assert part in msg
    with pytest.raises(InputError, match="3 problems"):
        build_mapping(tmp_path / "lab.toml")


def test_cmd_vel_steps_recovered_from_jittered_commands(tmp_path: Path) -> None:
    run = CmdVelRun()
    bag = tmp_path / "cmd"
    write_cmd_vel_ros2_bag(run, bag)
    base = {
        "robot_topic": "/odom",
        "objects": ("/mocap/crate_*/pose",),
        "cmd_vel_topic": "/cmd_vel",
    }
    res = load(bag, build_mapping(**base, step_period=1.0))
    acts = res.actions
    assert len(acts) == run.n_actions
    assert acts["action"].tolist() == run.labels
    starts = acts["t_ns"].to_numpy() if "t_ns" in acts else np.round(acts["t"].to_numpy() * 1e9)
    assert np.abs(starts - np.array(run.starts)).max() <= 100_000_000  # one command period
    assert np.diff(starts).min() > 500_000_000  # no micro-steps
    assert sorted(res.observations["object"].unique()) == ["crate_a", "crate_b"]
    assert res.resolved["cmd_vel"]["ambiguous_runs"] == 0
    # without step_period equal consecutive actions merge, and a warning says what to set
    merged = load(bag, build_mapping(**base))
    assert len(merged.actions) < run.n_actions
    assert any("set step_period = 1" in w for w in map(str, merged.warnings)), merged.warnings


def test_epoch_stamps_survive_the_canonical_round_trip(tmp_path: Path) -> None:
    import pyarrow.parquet as pq

    from ermtrace.ingest.canonical import write_canonical

    run = CmdVelRun(n_actions=8)
    bag = tmp_path / "cmd"
    write_cmd_vel_ros2_bag(run, bag)
    first = load(
        bag,
        build_mapping(
            robot_topic="/odom",
            objects=("/mocap/crate_*/pose",),
            cmd_vel_topic="/cmd_vel",
            step_period=1.0,
        ),
    )
    written = write_canonical(first, tmp_path / "trace.parquet")
    assert str(pq.read_schema(written[1]).field("t").type) == "timestamp[ns]"
    again = load(written[1])

    def stamps(r):
        return sorted(zip(r.poses["object"], r.poses["t_ns"].tolist(), strict=True))

    assert stamps(again) == stamps(first)
    assert again.actions["t_ns"].tolist() == first.actions["t_ns"].tolist()
    assert (
        again.observations[["dist", "ang"]].to_numpy()
        == first.observations[["dist", "ang"]].to_numpy()
    ).all()


def test_cut_short_ros1_bag_is_read_to_its_last_complete_chunk(tmp_path: Path) -> None:
    from .synth import write_ros1_tf_bag

    s = Synth(seed=7)
    bag = tmp_path / "cut.bag"
    write_ros1_tf_bag(s, bag, image_side=0, chunk_bytes=20_000)
    data = bag.read_bytes()
    bag.write_bytes(data[: len(data) * 2 // 3])  # a recorder that died: no index at the end
    res = load(bag, build_mapping(robot_frame="base_link", action_topic="/teleop/action"))
    assert any("cut short" in w and "last complete chunk" in w for w in map(str, res.warnings)), (
        res.warnings
    )
    got = res.observations
    n = int(got["step"].max()) + 1
    assert 2 <= n < len(s.actions)
    want = s.expected()
    want = want[want["step"] < n].reset_index(drop=True)
    assert_obs(got, want)
