"""Sensitivity study of simgen's mobile robots (issue 25, docs/robot-study.md).

The paper fixes little about its fast robots (faster than the learner, random
actions, the same bumper manoeuvre); simgen's speed factor, action duration, turn
rate, manoeuvre and wall contact are its own choices. This script measures, for each
setting of those (`SETTINGS`), how the robots' examples would change a model that
pools them with the boxes' (MergeAll), without any learner:

    python scripts/robot_study.py labels [--seeds N] [--out DIR] [SETTING...]
    python scripts/robot_study.py scenarios DIR [SETTING...]    # the settings as TOML files
    python scripts/robot_study.py paired [--reps N] [--readings A,B] [--out CSV] [NAME=]FOLDER...
    python scripts/robot_study.py table LABELS_CSV               # labels.csv as markdown
    python scripts/robot_study.py dist CELLS_CSV [SETTING...]    # nbc's dist likelihood ratios
    python scripts/robot_study.py claims [--reps N] 4B4R-nbc=FOLDER 4B8R-nbc=FOLDER 4B8R-c45=FOLDER
    python scripts/robot_study.py figure LABELS_CSV PAIRED_CSV OUT.png

`labels` simulates seeds 0..N-1 (default 10) of 100 actions of 4 boxes with 4 and 8
robots per setting and prints one markdown row per world: P(+) of boxes and robots
ahead (|ang| <= 90°) and behind, their overall share of "+" (class balance), P(+) near
(dist < 0.4 m) and far (dist > 1.0 m), and the cells whose majority class flips when
the robots' examples are pooled with the boxes' (cells: 30° of ang x 0.25 m of dist x
action), as a share of the boxes' examples and of the dense test set's (what CA is
measured on). It writes `labels.csv` and `cells.csv` (P(+) per cell and class) to
`--out`. `scenarios` writes one scenario file per setting and world (`<world>-<setting>.toml`)
for `ermtrace sweep --scenario-file`. `paired` reads sweeps' `runs.csv` (or
`runs.csv.gz`, as kept in docs/robot-study/data/) and prints the paired 95% intervals
of MergeAll - NoMerging, MergeAll - Oracle and ERM - MergeAll at 25, 50, 90 and 100
actions (those a sweep has; `--readings` others), with the action count from which
ERM - MergeAll is significantly above 0 at every later reading; `--out` writes every
action count's intervals to a CSV. A folder given as NAME=FOLDER is named NAME (the
reproduction's `4B8R-c45` is the study's `4B8R-s3-c45`); `--reps N` keeps repetitions
0..N-1, so a 100-repetition sweep pairs with the study's 40 on the same seeds.
"""

from __future__ import annotations

import argparse
import itertools
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ermtrace.learningsets import LearningSets
from simgen.run import simulate
from simgen.scenarios import load_file

WORLDS = {"4B4R": 4, "4B8R": 8}
"""The paper's two worlds with mobile robots: 4 boxes and this many robots."""

SETTINGS: dict[str, dict[str, Any]] = {
    # speed factor (simgen's default: 3x before this study, 12x after it)
    "s3": {"speed": 3.0},
    "s5": {"speed": 5.0},
    "s8": {"speed": 8.0},
    "s12": {"speed": 12.0},
    "s20": {"speed": 20.0},
    # action duration (default: the learner's 1 s)
    "s3-a0.25": {"speed": 3.0, "action_duration": 0.25},
    "s3-a0.5": {"speed": 3.0, "action_duration": 0.5},
    "s3-a2": {"speed": 3.0, "action_duration": 2.0},
    "s8-a0.25": {"speed": 8.0, "action_duration": 0.25},
    "s8-a0.5": {"speed": 8.0, "action_duration": 0.5},
    "s8-a2": {"speed": 8.0, "action_duration": 2.0},
    # turn rate during left/right (default: speed x the learner's 36 °/s)
    "s3-t36": {"speed": 3.0, "turn_rate": 36.0},
    "s8-t36": {"speed": 8.0, "turn_rate": 36.0},
    "s8-t360": {"speed": 8.0, "turn_rate": 360.0},
    # bumper manoeuvre (default: back speed x 6 cm, turn 30°)
    "s3-b0.06": {"speed": 3.0, "backup_length": 0.06},
    "s3-b0.4": {"speed": 3.0, "backup_length": 0.4},
    "s3-r90": {"speed": 3.0, "avoid_turn": 90.0},
    "s3-r180": {"speed": 3.0, "avoid_turn": 180.0},
    "s8-r180": {"speed": 8.0, "avoid_turn": 180.0},
    # walls and each other
    "s3-slide": {"speed": 3.0, "walls": "slide"},
    "s8-slide": {"speed": 8.0, "walls": "slide"},
    "s3-pass": {"speed": 3.0, "collide_robots": False},
    "s3-fs": {"speed": 3.0, "drive": "foresight"},
    "s8-fs": {"speed": 8.0, "drive": "foresight"},
}
"""Named settings of the robots' [[objects]] keys (docs/simgen.md, "Mobile robots' motion")."""

ANG_BAND, DIST_BAND = 30.0, 0.25
NEAR, FAR = 0.4, 1.0
DIFFERENCES = (("MergeAll", "NoMerging"), ("MergeAll", "Oracle"), ("ERM", "MergeAll"))
READINGS = (25, 50, 90, 100)


def scenario_toml(world: str, setting: str) -> str:
    """The scenario file of a world (4B4R, 4B8R) with its robots at a setting."""
    lines = [f'name = "{world}-{setting}"', "", "[[objects]]", 'kind = "box"', "count = 4", ""]
    lines += ["[[objects]]", 'kind = "robot"', f"count = {WORLDS[world]}"]
    for key, value in SETTINGS[setting].items():
        text = ("true" if value else "false") if isinstance(value, bool) else repr(value)
        lines.append(f"{key} = {text}".replace("'", '"'))
    return "\n".join(lines) + "\n"


def write_scenarios(folder: Path, settings: list[str]) -> list[Path]:
    """One scenario file per world and setting."""
    folder.mkdir(parents=True, exist_ok=True)
    out = []
    for setting in settings:
        for world in WORLDS:
            path = folder / f"{world}-{setting}.toml"
            path.write_text(scenario_toml(world, setting))
            out.append(path)
    return out


def examples(path: Path, seeds: int, actions: int = 100) -> pd.DataFrame:
    """Every object's examples over seeds 0..seeds-1: class, ang, dist, action, label is "+"."""
    scenario = load_file(path)
    rows = []
    for seed in range(seeds):
        obs = simulate(
            scenario, actions=actions, seed=seed, pose_rate_hz=None, testgrid=False
        ).observations
        for s in LearningSets.from_observations(obs).sets:
            rows.append(
                pd.DataFrame(
                    {
                        "kind": "box" if s.behaviour == "static" else "robot",
                        "ang": s.X["ang"].to_numpy(float),
                        "dist": s.X["dist"].to_numpy(float),
                        "action": s.X["action"].astype(str).to_numpy(),
                        "plus": s.y == "+",
                    }
                )
            )
    return cells(pd.concat(rows, ignore_index=True))


def cells(df: pd.DataFrame) -> pd.DataFrame:
    """Adds the (ang band, dist band, action) cell of every example."""
    df = df.copy()
    df["ang_band"] = (np.floor(df["ang"] / ANG_BAND) * ANG_BAND).astype(int)
    df["dist_band"] = np.round(np.floor(df["dist"] / DIST_BAND) * DIST_BAND, 2)
    df["cell"] = df["ang_band"].astype(str) + "/" + df["dist_band"].astype(str) + "/" + df["action"]
    return df


def grid_cells() -> pd.DataFrame:
    """The dense test set (3600 examples) with its cells."""
    from simgen.bodies import RobotParams
    from simgen.scenarios import ArenaParams
    from simgen.testgrid import cached_testgrid

    grid = cached_testgrid(RobotParams(), ArenaParams())
    return cells(grid.assign(plus=grid["label"] == "+", kind="grid"))


def label_row(df: pd.DataFrame, grid: pd.DataFrame) -> dict[str, float]:
    """The extended label table's numbers of one world (see the module doc)."""
    box, rob = df[df["kind"] == "box"], df[df["kind"] == "robot"]
    row: dict[str, float] = {}
    for name, part in (("box", box), ("robot", rob)):
        f = part["ang"].abs() <= 90
        row[f"{name}_ahead"] = float(part.loc[f, "plus"].mean())
        row[f"{name}_behind"] = float(part.loc[~f, "plus"].mean())
        row[f"{name}_plus"] = float(part["plus"].mean())
        row[f"{name}_near"] = float(part.loc[part["dist"] < NEAR, "plus"].mean())
        row[f"{name}_far"] = float(part.loc[part["dist"] > FAR, "plus"].mean())
        row[f"{name}_n"] = float(len(part))
        row[f"{name}_far_share"] = float((part["dist"] > FAR).mean())
    box_p = box.groupby("cell")["plus"].mean()
    pooled_p = df.groupby("cell")["plus"].mean().reindex(box_p.index)
    flips = (box_p > 0.5) != (pooled_p > 0.5)
    flips &= box_p != 0.5
    counts = box.groupby("cell").size()
    row["flipped_box"] = float(counts[flips].sum() / counts.sum())
    in_grid = grid["cell"].map(flips).fillna(False).astype(bool)
    row["flipped_grid"] = float(in_grid.mean())
    # CA on the test set of the cell-majority rule: boxes' cells vs pooled cells (ties "+").
    for name, p in (("box", box_p), ("pooled", pooled_p)):
        pred = grid["cell"].map(p >= 0.5)
        known = pred.notna()
        row[f"cellrule_{name}"] = float(
            (pred[known].astype(bool) == grid.loc[known, "plus"]).mean()
        )
    return row


LABEL_HEADER = (
    "| world | setting | P(+) ahead boxes / robots | P(+) behind boxes / robots | "
    "share of + boxes / robots | robots P(+) near / far | robots' examples far (> 1 m) | "
    "flipped cells: box examples / test set | cell rule on the test set: boxes / pooled |\n"
    "|---|---|---|---|---|---|---:|---:|---|"
)


def label_line(world: str, setting: str, r: dict[str, float]) -> str:
    """One markdown row of the extended label table."""
    return (
        f"| {world} | {setting} | {r['box_ahead']:.2f} / {r['robot_ahead']:.2f} | "
        f"{r['box_behind']:.2f} / {r['robot_behind']:.2f} | "
        f"{r['box_plus']:.2f} / {r['robot_plus']:.2f} | "
        f"{r['robot_near']:.2f} / {r['robot_far']:.2f} | {r['robot_far_share']:.2f} | "
        f"{r['flipped_box']:.3f} / {r['flipped_grid']:.3f} | "
        f"{r['cellrule_box']:.3f} / {r['cellrule_pooled']:.3f} |"
    )


def label_markdown(table: pd.DataFrame) -> str:
    """The extended label table of `labels.csv` rows, in `SETTINGS` order, 4B4R first."""
    order = {name: k for k, name in enumerate(SETTINGS)}
    table = table.sort_values(
        ["setting", "world"], key=lambda c: c.map(order) if c.name == "setting" else c
    )
    lines = [LABEL_HEADER]
    lines += [label_line(r["world"], r["setting"], r) for r in table.to_dict("records")]
    return "\n".join(lines)


DIST_RATIO_BANDS = (0.0, 0.5, 1.0, 1.5)
"""dist bands (m, lower edges; the last open) of `dist_ratios`."""


def dist_ratios(cell_table: pd.DataFrame) -> pd.DataFrame:
    """P(band | +) / P(band | -) of the boxes' examples and of every object's pooled,
    per world and setting, from `cells.csv`: the factor a naive Bayes model multiplies
    into a prediction for that attribute alone (above 1: towards "+"). Attribute
    "dist": per dist band (`DIST_RATIO_BANDS`); "ang": ahead (|ang| < 90°, band 0)."""
    c = cell_table.assign(
        pos=cell_table["mean"] * cell_table["size"],
        neg=(1 - cell_table["mean"]) * cell_table["size"],
    )
    edges = np.asarray(DIST_RATIO_BANDS)
    c["dist_group"] = edges[
        np.searchsorted(edges, c["dist_band"].to_numpy(float), side="right") - 1
    ]
    c["ang_group"] = np.where((c["ang_band"] >= -90) & (c["ang_band"] < 90), 0.0, 1.0)
    rows = []
    for (world, setting), g in c.groupby(["world", "setting"], sort=False):
        for name, part in (("boxes", g[g["kind"] == "box"]), ("pooled", g)):
            for attribute in ("dist", "ang"):
                t = part.groupby(f"{attribute}_group")[["pos", "neg"]].sum()
                ratio = (t["pos"] / t["pos"].sum()) / (t["neg"] / t["neg"].sum())
                for band, r in ratio.items():
                    if attribute == "ang" and band != 0.0:
                        continue
                    rows.append(
                        {
                            "world": world,
                            "setting": setting,
                            "examples": name,
                            "attribute": attribute,
                            "band": band,
                            "ratio": r,
                        }
                    )
    return pd.DataFrame(rows)


def dist_markdown(ratios: pd.DataFrame, settings: list[str]) -> str:
    """One row per world and setting: boxes' and pooled factors per dist band, ahead,
    and their product for a near example ahead (dist < 0.5 m, |ang| < 90°)."""
    bands = [f"{lo:g}–{hi:g} m" for lo, hi in itertools.pairwise(DIST_RATIO_BANDS)]
    bands.append(f"≥ {DIST_RATIO_BANDS[-1]:g} m")
    heads = [f"{b}: boxes / pooled" for b in bands]
    heads += ["ahead: boxes / pooled", "near × ahead: boxes / pooled"]
    lines = ["| world | setting | " + " | ".join(heads) + " |"]
    lines.append("|---|---|" + "---:|" * len(heads))
    w = ratios.pivot_table(
        index=["world", "setting", "attribute", "band"], columns="examples", values="ratio"
    )

    def pair(r: pd.Series) -> str:
        return "–" if np.isnan(r["boxes"]) else f"{r['boxes']:.2f} / {r['pooled']:.2f}"

    for world in WORLDS:
        for setting in settings:
            if (world, setting) not in w.index.droplevel(["attribute", "band"]):
                continue
            dist = w.loc[(world, setting, "dist")].reindex(list(DIST_RATIO_BANDS))
            ahead = w.loc[(world, setting, "ang")].reindex([0.0]).iloc[0]
            cells_ = [pair(r) for _, r in dist.iterrows()]
            cells_ += [pair(ahead), pair(dist.iloc[0] * ahead)]
            lines.append(f"| {world} | {setting} | " + " | ".join(cells_) + " |")
    return "\n".join(lines)


def labels(settings: list[str], seeds: int, out: Path) -> pd.DataFrame:
    """The extended label table of every setting (printed as it goes; CSVs in `out`)."""
    out.mkdir(parents=True, exist_ok=True)
    scen = out / "scenarios"
    grid = grid_cells()
    rows, cell_tables = [], []
    print(f"seeds 0..{seeds - 1} x 100 actions per world and setting\n")
    print(LABEL_HEADER, flush=True)
    for setting in settings:
        for path in write_scenarios(scen, [setting]):
            world = path.stem.split("-")[0]
            df = examples(path, seeds)
            r = label_row(df, grid)
            print(label_line(world, setting, r), flush=True)
            rows.append({"world": world, "setting": setting, **r})
            t = df.groupby(["ang_band", "dist_band", "action", "kind"])["plus"].agg(
                ["mean", "size"]
            )
            cell_tables.append(t.reset_index().assign(world=world, setting=setting))
            # written after every world, so an interrupted study keeps what it measured
            pd.DataFrame(rows).to_csv(out / "labels.csv", index=False)
            pd.concat(cell_tables).to_csv(out / "cells.csv", index=False)
    return pd.DataFrame(rows)


def read_table(folder: Path, name: str) -> Path:
    """`folder/name`, or its gzipped copy (`name.gz`) where only that is kept."""
    path = folder / name
    return path if path.exists() or not (folder / f"{name}.gz").exists() else folder / f"{name}.gz"


def paired(
    folders: list[Path] | dict[str, Path],
    readings: tuple[int, ...] | None = READINGS,
    reps: int | None = None,
) -> pd.DataFrame:
    """Paired differences (mean, 95% t half-width) of every sweep folder's runs.csv, at
    `readings` (None: every action count), over repetitions 0..reps-1 (None: all).
    A dict names each folder; a list names it by the folder's name."""
    from scipy import stats

    named = folders if isinstance(folders, dict) else {f.name: f for f in folders}
    rows = []
    for sweep, folder in named.items():
        runs = pd.read_csv(read_table(folder, "runs.csv"))
        if reps is not None:
            runs = runs[runs["repetition"] < reps]
        wide = runs.pivot_table(index=["repetition", "actions"], columns="strategy", values="ca")
        for a, b in DIFFERENCES:
            if a not in wide or b not in wide:
                continue
            d = (wide[a] - wide[b]).unstack("actions")
            for actions in readings if readings is not None else sorted(d.columns):
                if actions not in d:
                    continue
                x = d[actions].dropna().to_numpy()
                half = stats.t.ppf(0.975, len(x) - 1) * x.std(ddof=1) / np.sqrt(len(x))
                rows.append(
                    {
                        "sweep": sweep,
                        "difference": f"{a} - {b}",
                        "actions": actions,
                        "mean": float(x.mean()),
                        "half": float(half),
                        "n": len(x),
                    }
                )
    return pd.DataFrame(rows)


def above_from(table: pd.DataFrame, sweep: str, difference: str) -> int | None:
    """The smallest action count from which `difference` is significantly above 0 at
    every later action count of `table` (claims 2c, 3b); None if not at the last."""
    part = table[(table["sweep"] == sweep) & (table["difference"] == difference)]
    part = part.sort_values("actions")
    above = (part["mean"] - part["half"] > 0).to_numpy()
    if not len(above) or not above[-1]:
        return None
    k = len(above)
    while k > 0 and above[k - 1]:
        k -= 1
    return int(part["actions"].to_numpy()[k])


def claims(named: dict[str, Path], reps: int | None = None) -> list[str]:
    """The reproduction page's claim rows (scripts/reproduction_page.py, its rules at
    its reading points) for sweeps of other worlds, each given the page's sweep name
    (`4B4R-nbc`, `4B8R-nbc`, `4B8R-c45`): so a setting is judged as the page judges
    simgen's default."""
    import importlib.util
    import tempfile

    spec = importlib.util.spec_from_file_location(
        "reproduction_page", Path(__file__).resolve().parent / "reproduction_page.py"
    )
    assert spec is not None and spec.loader is not None
    page_module = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("reproduction_page", page_module)  # its dataclasses look it up
    spec.loader.exec_module(page_module)
    with tempfile.TemporaryDirectory() as tmp:
        for name, folder in named.items():
            runs = pd.read_csv(read_table(folder, "runs.csv"))
            if reps is not None:
                runs = runs[runs["repetition"] < reps]
            # the paper's four strategies: the page's claims 1a-4 (Split's claim 5 and
            # svm's claim 4 need the page's mean curves, which a study sweep has not)
            runs = runs[runs["strategy"].isin(["NoMerging", "MergeAll", "Oracle", "ERM"])]
            dest = Path(tmp) / name
            dest.mkdir()
            runs.to_csv(dest / "runs.csv.gz", index=False)
            # the page reads only which strategies and action counts a sweep has from it
            runs[["strategy", "actions"]].drop_duplicates().to_csv(dest / "curves.csv", index=False)
        page = page_module.Page(page_module.Data(Path(tmp)))
        page_module.claims(page)
    return [line for line in page.lines if line.startswith("| ") and "| not tested |" not in line]


def erm_final(folder: Path, reps: int | None = None) -> str:
    """ERM's final grouping over a sweep's repetitions (0..reps-1; None: all): the share
    of repetitions with a group holding boxes and robots together, and the mean number
    of groups the boxes are spread over (Oracle: 1). Read from the sweep's report.json,
    or the reproduction's summary.json."""
    import gzip
    import json

    for name in ("report.json", "summary.json"):
        path = read_table(folder, name)
        if path.exists():
            break
    else:
        return "–"
    text = gzip.decompress(path.read_bytes()).decode() if path.suffix == ".gz" else path.read_text()
    done = [
        r["final_groups"]["ERM"]
        for r in json.loads(text)["repetitions"]
        if "ERM" in r.get("final_groups", {}) and (reps is None or r["repetition"] < reps)
    ]
    if not done:
        return "–"

    def is_box(name: str) -> bool:
        return name.startswith("box")

    mixed = sum(
        any(any(map(is_box, g)) and not all(map(is_box, g)) for g in groups) for groups in done
    )
    box_groups = np.mean([sum(any(map(is_box, g)) for g in groups) for groups in done])
    return f"{mixed / len(done):.2f} / {box_groups:.1f}"


def paired_markdown(
    table: pd.DataFrame,
    folders: dict[str, Path] | None = None,
    readings: tuple[int, ...] = READINGS,
    reps: int | None = None,
) -> str:
    """One row per sweep: each difference at the readings, mean ± half-width; the
    action count from which ERM - MergeAll is significantly above 0 at every later one
    of `table` (so pass every action count's rows for it); ERM's final grouping."""
    diffs = [f"{a} - {b}" for a, b in DIFFERENCES]
    at = " / ".join(map(str, readings))
    head = "| sweep | reps | " + " | ".join(f"{d} at {at}" for d in diffs)
    head += " | ERM > MergeAll from | ERM at 100: mixed box+robot groups / box groups |"
    lines = [head, "|---|---:|" + "---|" * len(diffs) + "---:|---|"]
    for sweep, g in table.groupby("sweep", sort=False):
        cells_ = []
        for d in diffs:
            part = g[g["difference"] == d].set_index("actions")
            cells_.append(
                " / ".join(
                    f"{part.loc[a, 'mean']:+.3f} ± {part.loc[a, 'half']:.3f}"
                    if a in part.index
                    else "–"
                    for a in readings
                )
            )
        start = above_from(table, str(sweep), "ERM - MergeAll")
        cells_.append("–" if start is None else str(start))
        erm = erm_final(folders[str(sweep)], reps) if folders else "–"
        lines.append(f"| {sweep} | {int(g['n'].max())} | " + " | ".join(cells_) + f" | {erm} |")
    return "\n".join(lines)


def figure(labels_csv: Path, paired_csv: Path, out: Path) -> None:
    """Left: robots' P(+) near/far and ahead/behind by setting; right: MergeAll - Oracle
    and MergeAll - NoMerging at 100 actions by sweep (4B4R and 4B8R)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    lab = pd.read_csv(labels_csv)
    pair = pd.read_csv(paired_csv)
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(13, 5.2))
    for world, marker in (("4B4R", "o"), ("4B8R", "s")):
        order = [name for name in SETTINGS if name in set(lab["setting"])]
        g = lab[lab["world"] == world].set_index("setting").reindex(order).reset_index()
        x = np.arange(len(g))
        for col, colour, what in (
            ("robot_ahead", "tab:blue", "ahead"),
            ("robot_behind", "tab:orange", "behind"),
            ("robot_near", "tab:green", "near (< 0.4 m)"),
            ("robot_far", "tab:red", "far (> 1 m)"),
        ):
            ax1.plot(
                x,
                g[col],
                marker=marker,
                color=colour,
                ls="-" if world == "4B4R" else ":",
                label=f"{world} robots {what}",
            )
        ax1.set_xticks(x, g["setting"], rotation=70, fontsize=8)
    ax1.axhline(0.5, color="grey", lw=0.8)
    ax1.set_ylabel("robots' P(+)")
    ax1.set_title("Robots' labels by setting (boxes: ahead ~0.1, behind ~0.9)")
    ax1.set_ylim(0.25, 1.05)
    ax1.legend(fontsize=6, ncol=4, loc="upper center")
    end = pair[pair["actions"] == 100]
    sweeps = list(dict.fromkeys(end["sweep"]))
    for k, (diff, colour) in enumerate(
        (
            ("MergeAll - Oracle", "tab:purple"),
            ("MergeAll - NoMerging", "tab:brown"),
            ("ERM - MergeAll", "tab:olive"),
        )
    ):
        g = end[end["difference"] == diff].set_index("sweep").reindex(sweeps)
        x = np.arange(len(sweeps)) + (k - 1) * 0.25
        ax2.errorbar(x, g["mean"], yerr=g["half"], fmt="o", color=colour, label=diff, ms=4)
    ax2.axhline(0, color="grey", lw=0.8)
    ax2.set_xticks(np.arange(len(sweeps)), sweeps, rotation=70, fontsize=8)
    ax2.set_ylabel("paired CA difference at 100 actions (95% CI)")
    ax2.set_title("sweeps (world-setting-learner)")
    ax2.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=110)


def main(argv: list[str]) -> int:
    """Command line (see the module doc)."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="command", required=True)
    lab = sub.add_parser("labels")
    lab.add_argument("--seeds", type=int, default=10)
    lab.add_argument("--out", type=Path, default=Path("robot_study"))
    lab.add_argument("settings", nargs="*")
    sc = sub.add_parser("scenarios")
    sc.add_argument("folder", type=Path)
    sc.add_argument("settings", nargs="*")
    pa = sub.add_parser("paired")
    pa.add_argument("folders", nargs="+", help="sweep folders, each FOLDER or NAME=FOLDER")
    pa.add_argument(
        "--readings", default=",".join(map(str, READINGS)), help="action counts, e.g. 5,10,15"
    )
    pa.add_argument("--reps", type=int, help="repetitions 0..N-1 only (default: all)")
    pa.add_argument("--out", type=Path, help="CSV of every action count's intervals")
    di = sub.add_parser("dist")
    di.add_argument("cells_csv", type=Path)
    di.add_argument("settings", nargs="*")
    cl = sub.add_parser("claims")
    cl.add_argument("folders", nargs="+", help="NAME=FOLDER, NAME one of the page's sweeps")
    cl.add_argument("--reps", type=int, help="repetitions 0..N-1 only (default: all)")
    ta = sub.add_parser("table")
    ta.add_argument("labels_csv", type=Path)
    fi = sub.add_parser("figure")
    fi.add_argument("labels_csv", type=Path)
    fi.add_argument("paired_csv", type=Path)
    fi.add_argument("out", type=Path)
    args = ap.parse_args(argv)
    chosen = getattr(args, "settings", None) or list(SETTINGS)
    unknown = sorted(set(chosen) - set(SETTINGS))
    if unknown:
        print(f"error: unknown setting(s) {', '.join(unknown)} (known: {', '.join(SETTINGS)})")
        return 2
    if args.command == "labels":
        labels(chosen, args.seeds, args.out)
    elif args.command == "scenarios":
        for path in write_scenarios(args.folder, chosen):
            print(path)
    elif args.command == "paired":
        readings = tuple(int(a) for a in args.readings.split(","))
        named = dict(
            (f.split("=", 1)[0], Path(f.split("=", 1)[1])) if "=" in f else (Path(f).name, Path(f))
            for f in args.folders
        )
        missing = [str(f) for f in named.values() if not read_table(f, "runs.csv").exists()]
        if missing:
            print(f"error: no runs.csv or runs.csv.gz in {', '.join(missing)}")
            return 2
        table = paired(named, None, args.reps)
        if args.out:
            table.to_csv(args.out, index=False)
        print(paired_markdown(table, named, readings, args.reps))
    elif args.command == "dist":
        print(dist_markdown(dist_ratios(pd.read_csv(args.cells_csv)), chosen))
    elif args.command == "claims":
        bad = [f for f in args.folders if "=" not in f]
        if bad:
            print(f"error: give NAME=FOLDER (e.g. 4B8R-c45=sweeps/4B8R-s12-c45), not {bad[0]}")
            return 2
        named = {f.split("=", 1)[0]: Path(f.split("=", 1)[1]) for f in args.folders}
        print("\n".join(claims(named, args.reps)))
    elif args.command == "table":
        print(label_markdown(pd.read_csv(args.labels_csv)))
    else:
        figure(args.labels_csv, args.paired_csv, args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
