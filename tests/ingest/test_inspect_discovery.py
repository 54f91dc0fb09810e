"""``ermtrace inspect`` on logs under a lab's own names: discovery whatever the mapping,
every problem at once, and ``--suggest-map`` giving a mapping that converts the log
exactly once only the action names are edited."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from ermtrace.cli.main import _register_commands, app

from .lablogs import (
    LABELS,
    CmdVelRun,
    write_cmd_vel_ros2_bag,
    write_odom_ros1_bag,
    write_tf_only_mcap,
)
from .synth import Synth

_register_commands()
runner = CliRunner()


def cli(*args: str):
    return runner.invoke(app, [str(a) for a in args])


def edit_actions(toml: str, table: dict[str, str]) -> str:
    """What a user does with the starter mapping who wants the paper's names: uncomment
    the [actions] table and set each label's action."""

    def fix(mt: re.Match[str]) -> str:
        return f'{mt.group(1)} = "{table[mt.group(1)]}"'

    head, sep, tail = toml.partition("# [actions]")
    tail = re.sub(r'^# (\w+) = "[^"]*".*$', fix, tail, flags=re.M)
    return head + "[actions]" + tail if sep else toml


def expected_obs(s: Synth) -> pd.DataFrame:
    want = s.expected()
    want["object"] = want["object"].replace({"box_a": "crate_a"})
    return want.sort_values(["step", "object"], kind="stable", ignore_index=True)


@pytest.mark.parametrize("kind", ["tf", "odom"])
def test_suggested_map_converts_the_log_exactly(tmp_path: Path, kind: str) -> None:
    s = Synth(seed=6)
    log = tmp_path / ("run.mcap" if kind == "tf" else "run.bag")
    (write_tf_only_mcap if kind == "tf" else write_odom_ros1_bag)(s, log)
    res = cli("inspect", log, "--suggest-map")
    assert res.exit_code == 0, res.output
    toml = edit_actions(res.output, {v: k for k, v in LABELS.items()})
    (tmp_path / "lab.toml").write_text(toml)
    out = tmp_path / "trace.parquet"
    res = cli("convert", log, "--map", tmp_path / "lab.toml", "-o", out)
    assert res.exit_code == 0, res.output
    got = pd.read_parquet(out)
    want = expected_obs(s)
    assert got["object"].tolist() == want["object"].tolist()
    assert got["action"].tolist() == want["action"].tolist()
    np.testing.assert_allclose(got["dist"], want["dist"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(got["ang"], want["ang"], rtol=0, atol=1e-9)


def test_suggested_map_recovers_cmd_vel_steps(tmp_path: Path) -> None:
    run = CmdVelRun()
    log = tmp_path / "cmd"
    write_cmd_vel_ros2_bag(run, log)
    res = cli("inspect", log, "--suggest-map")
    assert res.exit_code == 0, res.output
    assert "step_period = 1.0" in res.output and 'cmd_vel_topic = "/cmd_vel"' in res.output
    (tmp_path / "lab.toml").write_text(res.output)
    out = tmp_path / "trace.parquet"
    assert cli("convert", log, "--map", tmp_path / "lab.toml", "-o", out).exit_code == 0
    poses = pd.read_parquet(tmp_path / "trace.poses.parquet")
    acts = poses.dropna(subset=["action"])
    assert acts["action"].tolist() == run.labels
    t_ns = (
        acts["t"].astype("int64").to_numpy()
        if acts["t"].dtype.kind == "M"
        else np.round(acts["t"].to_numpy() * 1e9)
    )
    assert np.abs(t_ns - np.array(run.starts)).max() <= 100_000_000
    obs = pd.read_parquet(out)
    assert obs["step"].nunique() == run.n_actions
    # each observation is the analytic geometry at the recovered start
    first = obs[obs["object"] == "crate_a"].reset_index(drop=True)
    for (_, row), t in zip(first.iterrows(), t_ns, strict=True):
        rx, ry, ryaw = run.robot(int(t))
        ang = math.degrees(math.remainder(math.atan2(0.5 - ry, 1.0 - rx) - ryaw, 2 * math.pi))
        assert abs(row["dist"] - math.hypot(1.0 - rx, 0.5 - ry)) < 1e-5
        assert abs(row["ang"] - ang) < 1e-3


def test_inspect_works_without_a_mapping_and_lists_all_problems(tmp_path: Path) -> None:
    s = Synth(seed=2, seconds=4)
    log = tmp_path / "run.mcap"
    write_tf_only_mcap(s, log)
    res = cli("inspect", log)
    assert res.exit_code == 2
    out = res.output
    for text in (
        "/tf_static",
        "tf2_msgs/msg/TFMessage",
        "30.00 Hz",
        "map -> crate_a",
        "static",
        "odom -> base_link",
        "robot pose: tf frame base_link",
        "turn_left",
        "problems (3)",
    ):
        assert text in out, text
    res = cli("inspect", log, "--robot-frame", "base_lnk", "--action-topic", "/planner/decision")
    assert res.exit_code == 2
    assert "tf frame base_lnk is not in the log" in res.output and "odom -> base_link" in res.output


def test_inspect_json_has_discovery_and_step_counts(tmp_path: Path) -> None:
    s = Synth(seed=2, seconds=4)
    log = tmp_path / "run.bag"
    write_odom_ros1_bag(s, log)
    table = "".join(f'{v} = "{k}"\n' for k, v in LABELS.items())
    (tmp_path / "m.toml").write_text(
        'robot_topic = "/vicon/turtlebot/turtlebot"\nobjects = ["/vicon/*/*"]\naction_topic = "/planner/decision"\n'
        f'bumper_topic = "/base/bumper"\n[actions]\n{table}'
    )
    res = cli("inspect", log, "--map", tmp_path / "m.toml", "--json")
    assert res.exit_code == 0, res.output
    data = json.loads(res.output)
    assert data["problems"] == []
    assert data["discovery"]["roles"]["bumper"]["chosen"] == "/base/bumper"
    assert data["actions"] == 4 and data["steps_with_examples"] == 3
    rates = {t["topic"]: t["rate_hz"] for t in data["discovery"]["topics"]}
    assert rates["/vicon/ball/ball"] == pytest.approx(30.0)
