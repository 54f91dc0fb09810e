"""The mobile robots' speed: 12x by default (docs/robot-study.md), the worlds before it
kept as ``4B4R-s3`` / ``4B8R-s3`` (``-s<N>``, ``--robot-speed``), shadows at 3x."""

from __future__ import annotations

import hashlib
import importlib.util
import json
from pathlib import Path

import pandas as pd
import pyarrow.parquet as pq
import pytest

from ermtrace.errors import InputError
from simgen.run import simulate
from simgen.scenarios import (
    MOBILE_SPEED_FACTOR,
    SHADOW_SPEED_FACTOR,
    Scenario,
    builtin,
    from_counts,
    from_name,
    load_file,
)

REPO = Path(__file__).resolve().parents[2]
SAMPLE = REPO / "sample_logs" / "4b4r-parquet.parquet"

#: sha256 (first 16 hex digits) of the observations (`_digest`) of 30 actions that
#: simgen wrote before the mobile robots' default changed (main at ff533a2, robots at
#: 3x): 4B8R seed 21 and 4B4C seed 2.
BEFORE = {("4B8R", 21): "bebc25a73225be75", ("4B4C", 2): "22677beab960e661"}


def _observations(scenario: Scenario, seed: int, actions: int = 30) -> pd.DataFrame:
    return simulate(
        scenario, actions=actions, seed=seed, pose_rate_hz=None, testgrid=False
    ).observations


def _digest(obs: pd.DataFrame) -> str:
    text = obs.to_csv(index=False, float_format="%.17g")
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _speeds(s: Scenario, drive: str = "random") -> list[float]:
    return [o.speed for o in s.objects if o.kind == "robot" and o.drive == drive]


def test_default_speed_is_12_and_shadows_keep_3() -> None:
    assert MOBILE_SPEED_FACTOR == 12.0 and SHADOW_SPEED_FACTOR == 3.0
    assert _speeds(builtin("4B8R")) == [12.0] * 8
    assert _speeds(builtin("4B4C"), "shadow") == [3.0] * 4
    mixed = from_counts(2, 1, 5.0, shadows=2)
    assert _speeds(mixed) == [5.0] and _speeds(mixed, "shadow") == [3.0, 3.0]


def test_scenario_files_default_robots_to_12_and_shadows_to_3(tmp_path: Path) -> None:
    path = tmp_path / "w.toml"
    path.write_text(
        "[[objects]]\nkind = 'robot'\n[[objects]]\nkind = 'robot'\ndrive = 'shadow'\n"
        "[[objects]]\nkind = 'robot'\ndrive = 'foresight'\n"
    )
    s = load_file(path)
    assert {o.name: o.speed for o in s.objects} == {
        "mobile1": 12.0,
        "shadow1": 3.0,
        "mobile2": 12.0,
    }


@pytest.mark.parametrize(
    ("name", "speed", "want", "robot_speed"),
    [
        ("4B4R-s3", None, "4B4R-s3", 3.0),
        ("4b8r-S3", None, "4B8R-s3", 3.0),
        ("4B4R", 3, "4B4R-s3", 3.0),
        ("4B4R-s3", 3.0, "4B4R-s3", 3.0),
        ("4B4R-s12", None, "4B4R", 12.0),  # the default speed names no variant
        ("4B8R-s2.5-nofs", None, "4B8R-s2.5-nofs", 2.5),
        ("4B4C-s5", None, "4B4C", None),  # no mobile robots: the same world
    ],
)
def test_speed_variants_by_name(
    name: str, speed: float | None, want: str, robot_speed: float | None
) -> None:
    s = builtin(name, speed)
    assert s.name == want
    assert set(_speeds(s)) == ({robot_speed} if robot_speed else set())
    assert builtin(s.name) == s  # the name gives the world back (sweeps rebuild it by name)


def test_any_count_name_takes_a_speed() -> None:
    s = from_name("3B6R2C-s8-nofs")
    assert s is not None and s.name == "3B6R2C-s8-nofs" and not s.learner_foresight
    assert _speeds(s) == [8.0] * 6 and _speeds(s, "shadow") == [3.0] * 2
    assert from_counts(2, 3, 2.5).name == "2B3R-s2.5"
    assert from_counts(4, 0, 3.0).name == "4B"


@pytest.mark.parametrize(
    ("name", "speed", "message"),
    [
        ("4B4R-s3", 5.0, "give it once"),
        ("4B4R-s0", None, "must be in"),
        ("4B4R", 25.0, "must be in"),
        ("4B4R-sfast", None, "unknown scenario"),
        ("3B-s3", None, "unknown scenario"),
    ],
)
def test_bad_speeds_are_refused(name: str, speed: float | None, message: str) -> None:
    with pytest.raises(InputError, match=message):
        builtin(name, speed)


def test_4B4R_s3_is_the_world_of_the_sample_logs() -> None:
    """sample_logs/ was written as 4B4R (seed 7, 30 actions) with the robots at 3x:
    4B4R-s3 gives its observations exactly, the new 4B4R does not."""
    shipped = pd.read_parquet(SAMPLE)
    meta = json.loads(pq.read_schema(SAMPLE).metadata[b"simgen"])
    assert meta["scenario"] == "4B4R" and meta["objects"]["mobile1"]["speed"] == 3.0
    assert _observations(builtin("4B4R-s3"), 7).equals(shipped)
    assert not _observations(builtin("4B4R"), 7).equals(shipped)


@pytest.mark.parametrize(("name", "seed"), sorted(BEFORE))
def test_3x_worlds_and_4B4C_are_simgen_before_the_change(name: str, seed: int) -> None:
    old = _observations(builtin(name + "-s3" if name.endswith("R") else name), seed)
    assert _digest(old) == BEFORE[name, seed]
    if name.endswith("R"):
        assert _digest(_observations(builtin(name), seed)) != BEFORE[name, seed]


def test_4B4R_is_the_study_s_12x_world(tmp_path: Path) -> None:
    """The default world is the scenario file docs/robot-study.md measured as 4B4R-s12."""
    spec = importlib.util.spec_from_file_location("robot_study", REPO / "scripts/robot_study.py")
    assert spec is not None and spec.loader is not None
    study = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(study)
    path = tmp_path / "4B4R-s12.toml"
    path.write_text(study.scenario_toml("4B4R", "s12"))
    for seed in (0, 3):
        assert _observations(builtin("4B4R"), seed, 20).equals(
            _observations(load_file(path), seed, 20)
        )
