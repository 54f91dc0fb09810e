"""CSV and Parquet in the poses and observations shapes of docs/ingest.md ("Formats")."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from ermtrace.errors import InputError
from ermtrace.ingest import build_mapping, load

from .synth import OBJECTS, Synth


def poses_csv(s: Synth, path: Path) -> None:
    rows = []
    starts = dict(s.actions)
    for t in s.sample_ns.tolist():
        for body in ("robot", *OBJECTS):
            x, y, yaw = s.pose(body, t)
            act = starts.get(t) if body == "robot" else None
            rows.append({"t": t / 1e9, "object": body, "x": x, "y": y, "yaw": yaw, "action": act})
    pd.DataFrame(rows).to_csv(path, index=False, float_format="%.17g")


def test_poses_csv(tmp_path: Path) -> None:
    s = Synth(seed=31, seconds=4)
    poses_csv(s, tmp_path / "p.csv")
    result = load(tmp_path / "p.csv")
    np.testing.assert_allclose(result.observations["dist"], s.expected()["dist"], atol=1e-9)
    np.testing.assert_allclose(result.observations["ang"], s.expected()["ang"], atol=1e-9)
    assert result.source["format"] == "csv"


def test_poses_parquet_with_shuffled_rows_and_renames(tmp_path: Path) -> None:
    s = Synth(seed=32, seconds=4)
    poses_csv(s, tmp_path / "p.csv")
    df = pd.read_csv(tmp_path / "p.csv").sample(frac=1.0, random_state=0)
    df.to_parquet(tmp_path / "p.parquet")
    result = load(tmp_path / "p.parquet", build_mapping(renames={"ball": "sphere"}))
    assert sorted(result.observations["object"].unique()) == ["box_a", "rover", "sphere"]
    want = (
        s.expected()
        .replace({"object": {"ball": "sphere"}})
        .sort_values(["step", "object"], ignore_index=True)
    )
    np.testing.assert_allclose(result.observations["dist"], want["dist"], atol=1e-9)
    assert any("time goes backwards" in w for w in map(str, result.warnings))


def test_observations_csv_with_behaviour_column(tmp_path: Path) -> None:
    obs = Synth(seed=33, seconds=3).expected()
    obs["behaviour"] = obs["object"].map({"box_a": "static", "ball": "rolling", "rover": "moving"})
    obs.sample(frac=1.0, random_state=1).to_csv(tmp_path / "o.csv", index=False)
    result = load(tmp_path / "o.csv")
    assert result.behaviours == {"ball": "rolling", "box_a": "static", "rover": "moving"}
    assert result.examples == {"ball": 2, "box_a": 2, "rover": 2}
    assert result.observations["step"].is_monotonic_increasing


def test_observations_table_with_missing_rows_counts_gaps(tmp_path: Path) -> None:
    obs = Synth(seed=34, seconds=4).expected()
    obs = obs[~((obs.object == "ball") & (obs.step == 2))]
    obs.to_parquet(tmp_path / "o.parquet")
    result = load(tmp_path / "o.parquet")
    assert result.gaps == 1
    assert result.examples["ball"] == 1


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("step,object,dist,ang,action\n0,a,1.0,10,left\n1,a,x,10,left\n", "'dist' is not numeric"),
        ("step,object,dist,ang,action\n0.5,a,1.0,10,left\n", "whole numbers"),
        ("step,object,dist,ang,action\n0,a,1.0,10,left\n1,a,1.0,10,\n", "'action' is empty"),
        ("step,object,dist,ang,action\n0,a,-1.0,10,left\n", "negative"),
        ("t,object,x,y,yaw\n0,robot,0,0,0\n", "no 'action' column"),
        ("t,object,x,y,yaw,action\n0,box,0,0,0,left\n", "'robot'"),
    ],
)
def test_bad_tables(tmp_path: Path, text: str, match: str) -> None:
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(InputError, match=match) as info:
        load(path)
    assert info.value.path == str(path)


def test_corrupt_parquet(tmp_path: Path) -> None:
    obs = Synth(seed=35, seconds=2).expected()
    obs.to_parquet(tmp_path / "o.parquet")
    data = (tmp_path / "o.parquet").read_bytes()
    (tmp_path / "o.parquet").write_bytes(data[: len(data) // 2])
    with pytest.raises(InputError, match="unreadable PARQUET"):
        load(tmp_path / "o.parquet")


def test_nan_observations_are_dropped_with_a_warning(tmp_path: Path) -> None:
    obs = Synth(seed=36, seconds=3).expected()
    obs.loc[3, "dist"] = np.nan
    obs.to_csv(tmp_path / "o.csv", index=False)
    result = load(tmp_path / "o.csv")
    assert len(result.observations) == len(obs) - 1
    assert any("NaN/inf" in w for w in map(str, result.warnings))


def test_interrupted_spellings(tmp_path: Path) -> None:
    text = "step,object,dist,ang,action,interrupted\n0,a,1,0,left,true\n1,a,1,0,left,0\n2,a,1,0,left,\n3,a,1,0,left,True\n"
    (tmp_path / "o.csv").write_text(text)
    assert load(tmp_path / "o.csv").observations["interrupted"].tolist() == [
        True,
        False,
        False,
        True,
    ]
    (tmp_path / "o.csv").write_text(text.replace("True", "maybe"))
    with pytest.raises(InputError, match="'maybe'"):
        load(tmp_path / "o.csv")


def test_yaw_in_degrees_warns(tmp_path: Path) -> None:
    (tmp_path / "p.csv").write_text(
        "t,object,x,y,yaw,action\n0,robot,0,0,90,left\n0,a,1,0,0,\n1,robot,0,0,90,left\n1,a,1,0,0,\n"
    )
    assert any("radians" in w for w in map(str, load(tmp_path / "p.csv").warnings))
