"""scripts/robot_study.py: its settings are valid scenario files, its label numbers and
paired intervals are what they say (docs/robot-study.md)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from simgen.scenarios import load_file

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def study() -> ModuleType:
    spec = importlib.util.spec_from_file_location("robot_study", REPO / "scripts/robot_study.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["robot_study"] = module
    spec.loader.exec_module(module)
    return module


def test_every_setting_is_a_valid_scenario(study: ModuleType, tmp_path: Path) -> None:
    paths = study.write_scenarios(tmp_path, list(study.SETTINGS))
    assert len(paths) == 2 * len(study.SETTINGS)
    for path in paths:
        scenario = load_file(path)
        robots = [o for o in scenario.objects if o.kind == "robot"]
        setting = study.SETTINGS[path.stem.split("-", 1)[1]]
        assert len(robots) == study.WORLDS[path.stem.split("-")[0]]
        assert robots[0].speed == setting["speed"]
        assert dict(robots[0].motion).keys() <= setting.keys()


def test_label_row_counts_flipped_cells(study: ModuleType) -> None:
    # one cell where the boxes say "-" 3:1 and the robots "+" 10:0 (pooled 11:3 -> flips),
    # one where both say "+"
    rows = [("box", 10.0, 0.3, "left", False)] * 3 + [("box", 10.0, 0.3, "left", True)]
    rows += [("robot", 10.0, 0.3, "left", True)] * 10
    rows += [("box", 150.0, 0.3, "left", True)] * 4 + [("robot", 150.0, 0.3, "left", True)] * 2
    df = study.cells(pd.DataFrame(rows, columns=["kind", "ang", "dist", "action", "plus"]))
    grid = study.cells(
        pd.DataFrame(
            [(10.0, 0.3, "left", False), (150.0, 0.3, "left", True)] * 2,
            columns=["ang", "dist", "action", "plus"],
        )
    )
    r = study.label_row(df, grid)
    assert r["flipped_box"] == pytest.approx(4 / 8)
    assert r["flipped_grid"] == pytest.approx(0.5)
    assert r["cellrule_box"] == 1.0 and r["cellrule_pooled"] == 0.5
    assert r["robot_plus"] == 1.0 and r["box_ahead"] == 0.25


def test_paired_intervals(study: ModuleType, tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    rows = []
    for rep in range(12):
        for actions in (25, 50, 100):
            base = rng.uniform(0.6, 0.9)
            for strategy, shift in (("NoMerging", 0.0), ("MergeAll", 0.02), ("Oracle", 0.03)):
                rows.append((rep, strategy, actions, base + shift + rng.normal(0, 0.01)))
    folder = tmp_path / "sweep-a"
    folder.mkdir()
    runs = pd.DataFrame(rows, columns=["repetition", "strategy", "actions", "ca"])
    runs.to_csv(folder / "runs.csv", index=False)
    table = study.paired([folder])
    got = table[(table["difference"] == "MergeAll - Oracle") & (table["actions"] == 50)].iloc[0]
    w = runs[runs["actions"] == 50].pivot(index="repetition", columns="strategy", values="ca")
    d = (w["MergeAll"] - w["Oracle"]).to_numpy()
    assert got["mean"] == pytest.approx(d.mean())
    assert got["half"] == pytest.approx(stats.t.ppf(0.975, 11) * d.std(ddof=1) / np.sqrt(12))
    assert set(table["actions"]) == {25, 50, 100}  # 90 is not in this sweep
    assert "ERM - MergeAll" not in set(table["difference"])
    assert "| sweep-a | 12 |" in study.paired_markdown(table)


def test_paired_reads_gzip_and_keeps_the_first_repetitions(
    study: ModuleType, tmp_path: Path
) -> None:
    rng = np.random.default_rng(1)
    rows = [
        (rep, strategy, actions, rng.uniform(0.5, 1.0))
        for rep in range(10)
        for actions in (5, 100)
        for strategy in ("MergeAll", "ERM")
    ]
    runs = pd.DataFrame(rows, columns=["repetition", "strategy", "actions", "ca"])
    folder = tmp_path / "4B8R-c45"
    folder.mkdir()
    runs.to_csv(folder / "runs.csv.gz", index=False)
    table = study.paired({"4B8R-s3-c45": folder}, None, reps=6)
    assert set(table["sweep"]) == {"4B8R-s3-c45"} and set(table["actions"]) == {5, 100}
    got = table[table["actions"] == 100].iloc[0]
    w = runs[(runs["actions"] == 100) & (runs["repetition"] < 6)]
    w = w.pivot(index="repetition", columns="strategy", values="ca")
    assert got["n"] == 6 and got["mean"] == pytest.approx((w["ERM"] - w["MergeAll"]).mean())


def test_above_from_is_the_start_of_the_last_significant_run(study: ModuleType) -> None:
    # significant at 15, not at 20, then from 25 to the end -> 25; not at the end -> None
    means = {5: -0.05, 10: 0.0, 15: 0.03, 20: 0.01, 25: 0.03, 30: 0.04}
    table = pd.DataFrame(
        [("s", "ERM - MergeAll", a, m, 0.02, 40) for a, m in means.items()],
        columns=["sweep", "difference", "actions", "mean", "half", "n"],
    )
    assert study.above_from(table, "s", "ERM - MergeAll") == 25
    last_not = table.assign(mean=np.where(table["actions"] == 30, 0.0, table["mean"]))
    assert study.above_from(last_not, "s", "ERM - MergeAll") is None
    assert "| s | 40 |" in study.paired_markdown(table, readings=(25, 30))
    assert "| 25 |" in study.paired_markdown(table, readings=(25, 30))


def test_label_markdown_follows_the_settings_order(study: ModuleType) -> None:
    keys = ["box_ahead", "robot_ahead", "box_behind", "robot_behind", "box_plus"]
    keys += ["robot_plus", "robot_near", "robot_far", "robot_far_share", "flipped_box"]
    keys += ["flipped_grid", "cellrule_box", "cellrule_pooled"]
    rows = [
        {"world": w, "setting": s, **dict.fromkeys(keys, 0.5)}
        for w, s in (("4B8R", "s8"), ("4B4R", "s8"), ("4B8R", "s3"))
    ]
    lines = study.label_markdown(pd.DataFrame(rows)).splitlines()[2:]
    assert [line.split(" | ")[:2] for line in lines] == [
        ["| 4B8R", "s3"],
        ["| 4B4R", "s8"],
        ["| 4B8R", "s8"],
    ]


def test_dist_ratios_are_the_naive_bayes_factors(study: ModuleType) -> None:
    # near (0.2 m): boxes 1 "+" of 4, robots 6 of 6; far (1.7 m): boxes 3 of 4, robots 0 of 2
    rows = [
        (0, 0.0, "left", "box", 0.25, 4),
        (0, 0.0, "left", "robot", 1.0, 6),
        (0, 1.5, "left", "box", 0.75, 4),
        (0, 1.5, "left", "robot", 0.0, 2),
    ]
    cols = ["ang_band", "dist_band", "action", "kind", "mean", "size"]
    cells_ = pd.DataFrame(rows, columns=cols).assign(world="4B4R", setting="s8")
    ratios = study.dist_ratios(cells_)
    r = ratios[ratios["attribute"] == "dist"].set_index(["examples", "band"])["ratio"]
    assert r[("boxes", 0.0)] == pytest.approx((1 / 4) / (3 / 4))
    assert r[("pooled", 0.0)] == pytest.approx((7 / 10) / (3 / 6))
    assert r[("pooled", 1.5)] == pytest.approx((3 / 10) / (3 / 6))
    # every example is ahead (ang 0): the ahead factor is 1, the product the near factor
    assert set(ratios.loc[ratios["attribute"] == "ang", "ratio"]) == {1.0}
    row = "| 4B4R | s8 | 0.33 / 1.40 | – | – | 3.00 / 0.60 | 1.00 / 1.00 | 0.33 / 1.40 |"
    assert row in study.dist_markdown(ratios, ["s8"])
    # boxes ahead: 4 "+" and 4 "-"; behind (8 more) all "+": (4/12) / (4/4)
    behind = cells_.assign(ang_band=120, mean=[1.0, 0.0, 1.0, 1.0])
    both = study.dist_ratios(pd.concat([cells_, behind]))
    ahead = both[(both["attribute"] == "ang") & (both["examples"] == "boxes")]["ratio"]
    assert ahead.iloc[0] == pytest.approx((4 / 12) / (4 / 4))


@pytest.mark.parametrize(("shift", "verdict"), [(-0.05, "reproduced"), (0.05, "not reproduced")])
def test_claims_judges_a_study_sweep_by_the_pages_rules(
    study: ModuleType, tmp_path: Path, shift: float, verdict: str
) -> None:
    # 2d: MergeAll - NoMerging significantly below 0 at the last reading, or above it
    rng = np.random.default_rng(2)
    rows = []
    for rep in range(10):
        for actions in (5, 10, 15, 25, 100):
            base = rng.uniform(0.6, 0.8)
            cas = {"NoMerging": base, "MergeAll": base + shift, "Oracle": base, "ERM": base}
            cas = {k: v + rng.normal(0, 0.005) for k, v in cas.items()}
            rows += [(rep, k, actions, v) for k, v in cas.items()]
    runs = pd.DataFrame(rows, columns=["repetition", "strategy", "actions", "ca"])
    folder = tmp_path / "4B4R-s12-nbc"
    folder.mkdir()
    runs.to_csv(folder / "runs.csv.gz", index=False)
    lines = study.claims({"4B4R-nbc": folder})
    row = next(line for line in lines if line.startswith("| 2d |"))
    assert row.endswith(f"| {verdict} |")
    assert not any(line.startswith("| 5 |") for line in lines)
