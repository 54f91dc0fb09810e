"""docs/reproduction.md from a run of scripts/reproduce.sh: figures, checks, claims, tables.

Usage: ``python scripts/reproduction_page.py RUN_FOLDER DOCS_FOLDER [--label TEXT]``.
Copies each sweep's data beside the page (``DOCS/reproduction/data/<sweep>/``:
``curves.csv``, ``runs.csv.gz``, ``summary.json``; ``timing.tsv``, ``version.txt``),
draws the figures there (scripts/reproduction_figures.py), and writes
``DOCS/reproduction.md`` from that copy alone, so the page can be regenerated from
what is committed beside it (``--from-data``: skip the copy, regenerate from
``DOCS/reproduction/data``).

Every number the page shows is made by `Page.num` and recorded, with where it comes
from, in ``DOCS/reproduction/quotes.json``; tests/reproduction/test_page.py recomputes
each one from the data with its own code and checks that the page holds no other
decimal number.
"""

from __future__ import annotations

import argparse
import gzip
import json
import re
import shutil
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from scipy import stats

from ermtrace.files import read_csv  # exact floats on every pandas

sys.path.insert(0, str(Path(__file__).resolve().parent))
import reproduction_figures
import reproduction_table

PAGE_NAME = "reproduction.md"
FOLDER = "reproduction"
POINTS = reproduction_table.POINTS


# --------------------------------------------------------------------------- data


RUN_FILES = ("timing.tsv", "version.txt")
"""The run folder's files copied beside the sweeps."""


def copy_data(run: Path, data: Path) -> None:
    """Each sweep's curves, per-repetition CA (gzip) and a small summary, plus timing.

    What an earlier copy made (the sweep folders, the run's files) is removed first, so a
    sweep this run lacks does not stay; other files kept there (docs/strategies.md's
    ``split-evidence-*.md``, made by scripts/split_evidence.py) are left alone."""
    data.mkdir(parents=True, exist_ok=True)
    for old in data.iterdir():
        if old.is_dir():
            shutil.rmtree(old)
        elif old.name in RUN_FILES or old.match("merge-rate-*.md"):
            old.unlink()
    for folder in reproduction_table.sweep_folders([run]):
        dest = data / folder.name
        dest.mkdir()
        shutil.copyfile(folder / "curves.csv", dest / "curves.csv")
        with (
            (folder / "runs.csv").open("rb") as src,
            gzip.GzipFile(dest / "runs.csv.gz", "wb", mtime=0) as gz,
        ):
            shutil.copyfileobj(src, gz)
        report = json.loads((folder / "report.json").read_text())
        summary = {
            "parameters": report["parameters"],
            "versions": {k: v for k, v in report["versions"].items() if k != "platform"},
            "repetitions": [
                {
                    "repetition": r["repetition"],
                    "seed": r["source"].get("seed"),
                    "final_groups": r["final_groups"],
                    "final_purity": r["final_purity"],
                }
                for r in report["repetitions"]
            ],
        }
        (dest / "summary.json").write_text(json.dumps(summary, indent=1, sort_keys=True) + "\n")
    for name in RUN_FILES:
        if (run / name).is_file():
            shutil.copyfile(run / name, data / name)
    for table in sorted(run.glob("merge-rate-*.md")):  # scripts/merge_rate.py's tables
        shutil.copyfile(table, data / table.name)


@dataclass
class Data:
    """The sweeps beside the page."""

    root: Path
    _runs: dict[str, pd.DataFrame] = field(default_factory=dict)

    def sweeps(self) -> list[str]:
        return sorted(p.name for p in self.root.iterdir() if (p / "curves.csv").is_file())

    def has(self, sweep: str) -> bool:
        return (self.root / sweep / "curves.csv").is_file()

    def summary(self, sweep: str) -> dict[str, Any]:
        return json.loads((self.root / sweep / "summary.json").read_text())

    def curves(self, sweep: str) -> pd.DataFrame:
        return read_csv(self.root / sweep / "curves.csv")

    def runs(self, sweep: str) -> pd.DataFrame:
        if sweep not in self._runs:
            self._runs[sweep] = read_csv(self.root / sweep / "runs.csv.gz")
        return self._runs[sweep]

    def points(self, sweep: str) -> list[int]:
        have = set(self.curves(sweep)["actions"])
        return [a for a in POINTS if a in have]

    def last(self, sweep: str) -> int:
        return int(self.curves(sweep)["actions"].max())

    def timing(self) -> dict[str, int]:
        path = self.root / "timing.tsv"
        if not path.is_file():
            return {}
        out = {}
        for line in path.read_text().splitlines():
            name, _, secs = line.partition("\t")
            if secs.strip().isdigit():
                out[name] = int(secs)
        return out


def paired(data: Data, sweep: str, a: str, b: str, actions: int) -> tuple[float, float]:
    """Mean and 95% t half-width of CA(a) - CA(b) over the repetitions at `actions`."""
    runs = data.runs(sweep)
    block = runs[runs["actions"] == actions].pivot_table(
        index="repetition", columns="strategy", values="ca"
    )
    d = (block[a] - block[b]).to_numpy()
    half = (
        float(stats.t.ppf(0.975, len(d) - 1) * d.std(ddof=1) / np.sqrt(len(d)))
        if len(d) > 1
        else float("nan")
    )
    return float(d.mean()), half


def mean_ci(data: Data, sweep: str, strategy: str, actions: int) -> tuple[float, float]:
    """A strategy's mean CA and 95% CI half-width at `actions` (curves.csv)."""
    c = data.curves(sweep)
    row = c[(c["strategy"] == strategy) & (c["actions"] == actions)].iloc[0]
    return float(row["ca_mean"]), float((row["ci_high"] - row["ci_low"]) / 2)


def same_groups(data: Data, sweep: str, strategy: str = "ERM") -> tuple[int, int]:
    """(repetitions whose final `strategy` grouping equals Oracle's, repetitions)."""
    reps = data.summary(sweep)["repetitions"]
    same = sum(
        sorted(map(sorted, r["final_groups"][strategy]))
        == sorted(map(sorted, r["final_groups"]["Oracle"]))
        for r in reps
    )
    return same, len(reps)


# --------------------------------------------------------------------------- page


@dataclass
class Page:
    """Markdown lines plus the record of every number they quote."""

    data: Data
    lines: list[str] = field(default_factory=list)
    quotes: list[dict[str, Any]] = field(default_factory=list)

    def num(self, text: str, kind: str, **source: Any) -> str:
        self.quotes.append({"text": text, "kind": kind, **source})
        return text

    def pair(self, sweep: str, a: str, b: str, actions: int) -> str:
        m, h = paired(self.data, sweep, a, b, actions)
        return (
            self.num(f"{m:+.3f}", "paired_mean", sweep=sweep, a=a, b=b, actions=actions)
            + " ± "
            + self.num(f"{h:.3f}", "paired_half", sweep=sweep, a=a, b=b, actions=actions)
        )

    def ca(self, sweep: str, strategy: str, actions: int) -> str:
        m, h = mean_ci(self.data, sweep, strategy, actions)
        return (
            self.num(f"{m:.3f}", "ca_mean", sweep=sweep, strategy=strategy, actions=actions)
            + " ± "
            + self.num(f"{h:.3f}", "ca_half", sweep=sweep, strategy=strategy, actions=actions)
        )

    def add(self, *text: str) -> None:
        self.lines.extend(text)


def significant(data: Data, sweep: str, a: str, b: str, actions: int, sign: int) -> bool:
    """The paired interval of a - b lies entirely above (sign 1) or below (-1) zero."""
    m, h = paired(data, sweep, a, b, actions)
    return (m - h > 0) if sign > 0 else (m + h < 0)


def first_from(data: Data, sweep: str, test: Any) -> int | None:
    """The first reading point from which `test(actions)` holds at every later point."""
    pts = data.points(sweep)
    for i, a in enumerate(pts):
        if all(test(p) for p in pts[i:]):
            return a
    return None


def split_holds(data: Data, sweep: str, a: int) -> bool:
    """Split's mean CA at `a` is at least max(MergeAll, ERM) minus that one's half-width."""
    best = max((mean_ci(data, sweep, k, a) for k in ("MergeAll", "ERM")), key=lambda x: x[0])
    return mean_ci(data, sweep, "Split", a)[0] >= best[0] - best[1]


def catches_up(data: Data, sweep: str, a: int) -> bool:
    """ERM − Oracle at `a`: the paired interval includes 0, or its mean is within -0.01."""
    m, h = paired(data, sweep, "ERM", "Oracle", a)
    return m + h >= 0 or m >= -0.01


def sweep_table(page: Page) -> None:
    data = page.data
    timing = data.timing()
    page.add(
        "| sweep | scenario | learner | repetitions × actions | wall time |",
        "|---|---|---|---|---:|",
    )
    for name in data.sweeps():
        p = data.summary(name)["parameters"]
        extra = ", ".join(f"`{k}={v}`" for k, v in p["learner_params"].items())
        learner = p["learner"] + (f" ({extra})" if extra else "")
        if p.get("gloo_folds"):
            learner += f", GLOO by {p['gloo_folds']}-fold CV"
        secs = timing.get(name)
        wall = f"{secs} s" if secs is not None else "(not recorded)"
        page.add(
            f"| `{name}` | {p['scenario']} | {learner} | {p['repetitions']} × {p['actions']} | {wall} |"
        )
    page.add("")
    total = sum(v for k, v in timing.items() if k != "TOTAL")
    if total:
        page.add(
            f"Wall time, sum of the sweeps computed: {total} s ({total // 3600} h {total % 3600 // 60} min), "
            f"with `JOBS` worker processes on a 2-core machine shared with other work.",
            "",
        )


def must_show(page: Page) -> None:
    """The issue's acceptance numbers: 2B catching up and merging, 4B4C's MergeAll penalty."""
    data = page.data
    page.add("## What the reproduction must show", "")
    if data.has("2B-nbc"):
        s = "2B-nbc"
        reps = data.summary(s)["parameters"]["repetitions"]
        pts = [a for a in data.points(s) if a >= 40]
        ok = all(catches_up(data, s, a) for a in pts)
        same, n = same_groups(data, s)
        share = page.num(f"{100 * same / n:.1f}", "same_groups_percent", sweep=s)
        page.add(
            f"**2B with nbc, {reps} repetitions.** Paired ERM − Oracle from 40 actions on "
            "(mean ± 95% half-width; the requirement: the interval includes 0 or the mean is "
            "within −0.01):",
            "",
            "| actions | ERM − Oracle | holds |",
            "|---:|---:|---|",
        )
        for a in pts:
            page.add(
                f"| {a} | {page.pair(s, 'ERM', 'Oracle', a)} | {'yes' if catches_up(data, s, a) else 'no'} |"
            )
        page.add(
            "",
            f"At every point from 40 actions: **{'yes' if ok else 'no'}**. Both boxes merged "
            f"(ERM's final grouping is Oracle's) in {same} of {n} runs at {data.last(s)} actions, "
            f"{share}% (required: at least 90%): **{'yes' if same >= 0.9 * n else 'no'}**.",
            "",
        )
        tables = sorted((data.root).glob("merge-rate-*.md"))
        if tables:
            links = ", ".join(f"[{t.stem}]({FOLDER}/data/{t.name})" for t in tables)
            page.add(
                "How often ERM holds Oracle's grouping at each action count, which of its "
                "criteria rejects the box pair when it does not, and what merging is worth "
                f"there (scripts/merge_rate.py, same seeds): {links}. The share is highest "
                "while pooling pays and falls as each box's own model catches up: ERM then "
                "leaves the boxes apart, as its criteria prescribe, at almost no cost in "
                "accuracy.",
                "",
            )
    for s in ("4B4C-nbc", "4B4C-c45"):
        if not data.has(s):
            continue
        reps = data.summary(s)["parameters"]["repetitions"]
        last = data.last(s)
        start = first_from(
            data, s, lambda a, s=s: significant(data, s, "MergeAll", "Oracle", a, -1)
        )
        above = significant(data, s, "ERM", "MergeAll", last, 1)
        since = (
            f"from {start} actions on" if start is not None else "at no point through to the end"
        )
        page.add(
            f"**{s.split('-')[0]} with {s.split('-')[1]}, {reps} repetitions.** MergeAll is significantly "
            f"below Oracle (paired interval below 0) at every reading point {since} "
            f"(MergeAll − Oracle {page.pair(s, 'MergeAll', 'Oracle', last)} at {last}); ERM − MergeAll at "
            f"{last} actions: {page.pair(s, 'ERM', 'MergeAll', last)}, significantly above: "
            f"**{'yes' if above else 'no'}**.",
            "",
        )


def claims(page: Page) -> None:
    """The paper's findings, each judged on the new runs by a stated rule."""
    data = page.data
    page.add(
        "## Claim by claim",
        "",
        "Each verdict follows from the rule in its row, applied to the paired per-repetition "
        'differences (same world, same seed); "significant" means the paired 95% interval '
        "excludes 0.",
        "",
        "| # | Paper | Rule | Here | Verdict |",
        "|---|---|---|---|---|",
    )

    def row(key: str, paper: str, rule: str, here: str, verdict: str) -> None:
        page.add(f"| {key} | {paper} | {rule} | {here} | {verdict} |")

    def yn(ok: bool, partly: bool = False) -> str:
        return "reproduced" if ok else ("partly" if partly else "not reproduced")

    if data.has("2B-nbc") and data.has("4B-nbc"):
        parts, oks = [], []
        for s in ("2B-nbc", "4B-nbc"):
            for strat in ("ERM", "Oracle"):
                f = first_from(
                    data,
                    s,
                    lambda a, s=s, strat=strat: (
                        a > 75 or significant(data, s, strat, "NoMerging", a, 1)
                    ),
                )
                oks.append(f is not None and f <= 10)
                parts.append(
                    f"{s.split('-')[0]} {strat}: from {f}"
                    if f is not None
                    else f"{s.split('-')[0]} {strat}: never"
                )
        row(
            "1a",
            "2B/4B: ERM and Oracle beat NoMerging beyond 5 actions",
            "X − NoMerging significant at every point from 10 to 75 actions",
            "; ".join(parts)
            + f" (ERM − NoMerging at 10: 2B {page.pair('2B-nbc', 'ERM', 'NoMerging', 10)}, "
            f"4B {page.pair('4B-nbc', 'ERM', 'NoMerging', 10)})",
            yn(all(oks), any(oks)),
        )
        f = first_from(data, "2B-nbc", lambda a: catches_up(data, "2B-nbc", a))
        f4 = first_from(data, "4B-nbc", lambda a: catches_up(data, "4B-nbc", a))
        conservative = 10 in data.points("2B-nbc") and significant(
            data, "2B-nbc", "ERM", "Oracle", 10, -1
        )
        row(
            "1b",
            "2B: ERM starts conservative and catches Oracle after about 20 actions",
            "ERM − Oracle below 0 at 10 actions; first point from which the interval includes 0 (or mean ≥ −0.01) ≤ 30",
            f"ERM − Oracle at 10: {page.pair('2B-nbc', 'ERM', 'Oracle', 10)}; caught up from "
            f"{f if f is not None else 'never'} (4B: from {f4 if f4 is not None else 'never'})",
            yn(
                conservative and f is not None and f <= 30,
                conservative or (f is not None and f <= 50),
            ),
        )
        gaps = {
            a: paired(data, "2B-nbc", "Oracle", "NoMerging", a)[0] for a in data.points("2B-nbc")
        }
        peak = max(gaps, key=lambda a: gaps[a])
        last = data.last("2B-nbc")
        row(
            "1c",
            "The gap to NoMerging narrows towards 100 actions",
            "Oracle − NoMerging at the end under half its largest value",
            f"2B Oracle − NoMerging {page.pair('2B-nbc', 'Oracle', 'NoMerging', peak)} at {peak} (largest), "
            f"{page.pair('2B-nbc', 'Oracle', 'NoMerging', last)} at {last}",
            yn(gaps[last] < 0.5 * gaps[peak]),
        )
    if data.has("4B4R-nbc"):
        s = "4B4R-nbc"
        last = data.last(s)
        early = [a for a in (5, 10) if a in data.points(s)]
        ok = all(not significant(data, s, "MergeAll", "Oracle", a, -1) for a in early)
        row(
            "2a",
            "4B4R: MergeAll as good as Oracle at first",
            "MergeAll − Oracle not significantly below 0 at 5 and 10",
            ", ".join(f"{page.pair(s, 'MergeAll', 'Oracle', a)} at {a}" for a in early),
            yn(ok),
        )
        pts = [a for a in (5, 10, 15) if a in data.points(s)]
        ok = all(significant(data, s, "MergeAll", "ERM", a, 1) for a in pts)
        row(
            "2b",
            "4B4R: MergeAll beats ERM until about 15 actions",
            "MergeAll − ERM significant at 5, 10, 15",
            ", ".join(f"{page.pair(s, 'MergeAll', 'ERM', a)} at {a}" for a in pts),
            yn(ok),
        )
        late = [a for a in data.points(s) if a >= 25]
        ahead = [a for a in late if significant(data, s, "ERM", "MergeAll", a, 1)]
        behind = [a for a in late if significant(data, s, "ERM", "MergeAll", a, -1)]
        row(
            "2c",
            "4B4R: from 25 actions ERM is ahead of MergeAll",
            "ERM − MergeAll significant at every point from 25",
            f"ERM − MergeAll {page.pair(s, 'ERM', 'MergeAll', min(25, last))} at {min(25, last)}, "
            f"{page.pair(s, 'ERM', 'MergeAll', last)} at "
            f"{last}; significantly ahead at {len(ahead)} of {len(late)} points, behind at {len(behind)}",
            yn(len(ahead) == len(late), bool(ahead)),
        )
        row(
            "2d",
            "4B4R: MergeAll worse than NoMerging from about 90 actions",
            "MergeAll − NoMerging significantly below 0 at the end",
            f"{page.pair(s, 'MergeAll', 'NoMerging', last)} at {last}",
            yn(significant(data, s, "MergeAll", "NoMerging", last, -1)),
        )
    if data.has("4B8R-nbc") and data.has("4B4R-nbc"):
        last = data.last("4B8R-nbc")
        m8 = paired(data, "4B8R-nbc", "MergeAll", "Oracle", last)[0]
        m4 = paired(data, "4B4R-nbc", "MergeAll", "Oracle", last)[0]
        ok = significant(data, "4B8R-nbc", "MergeAll", "Oracle", last, -1) and m8 < m4
        row(
            "3a",
            "4B8R: MergeAll suffers more than in 4B4R",
            "MergeAll − Oracle at the end significantly below 0 in 4B8R, and below 4B4R's",
            f"MergeAll − Oracle at {last}: 4B8R {page.pair('4B8R-nbc', 'MergeAll', 'Oracle', last)}, "
            f"4B4R {page.pair('4B4R-nbc', 'MergeAll', 'Oracle', last)}",
            yn(ok),
        )
    if data.has("4B8R-c45"):
        s = "4B8R-c45"
        last = data.last(s)
        f = first_from(data, s, lambda a: significant(data, s, "ERM", "MergeAll", a, 1))
        row(
            "3b",
            "4B8R, C4.5: MergeAll ahead of ERM only for the first 5 actions, significantly worse from 15",
            "ERM − MergeAll significant at every point from 15",
            f"ERM − MergeAll {page.pair(s, 'ERM', 'MergeAll', min(15, last))} at {min(15, last)}, "
            f"{page.pair(s, 'ERM', 'MergeAll', last)} "
            f"at {last}; significant from {f if f is not None else 'never'}",
            yn(f is not None and f <= 15, f is not None),
        )
    learners = [s for s in ("4B8R-nbc", "4B8R-c45", "4B8R-svm") if data.has(s)]
    if learners:
        parts = [
            f"{s.split('-')[1]} {page.pair(s, 'ERM', 'NoMerging', data.last(s))} at {data.last(s)}"
            for s in learners
        ]
        ok = all(significant(data, s, "ERM", "NoMerging", data.last(s), 1) for s in learners)
        row(
            "3c",
            "(section 6.3) ERM beats NoMerging with every learner",
            "ERM − NoMerging significant at the end, each learner",
            "; ".join(parts),
            yn(ok),
        )
    if data.has("4B8R-svm"):
        s = "4B8R-svm"
        last = data.last(s)
        gaps = {k: paired(data, s, k, "NoMerging", last)[0] for k in ("ERM", "Oracle")}
        # the paper's other half of the claim, described but not judged: NoMerging
        # "only catching up with the MergeAll strategy after 90 actions"
        at = [a for a in sorted(set(data.curves(s)["actions"])) if 90 <= a < last][:1]
        catch_up = (
            f"; MergeAll − NoMerging {page.pair(s, 'MergeAll', 'NoMerging', at[0])} at {at[0]}, "
            f"{page.pair(s, 'MergeAll', 'NoMerging', last)} at {last} (the paper: NoMerging "
            "catches up with MergeAll only after 90 actions)"
            if at
            else ""
        )
        row(
            "4",
            "SVM: NoMerging far behind (more than 0.1 below ERM and Oracle after 100 actions)",
            "ERM − NoMerging and Oracle − NoMerging above 0.1 at the end",
            f"at {last}: ERM − NoMerging {page.pair(s, 'ERM', 'NoMerging', last)}, Oracle − NoMerging "
            f"{page.pair(s, 'Oracle', 'NoMerging', last)}; NoMerging {page.ca(s, 'NoMerging', last)}"
            + catch_up,
            yn(min(gaps.values()) > 0.1, min(gaps.values()) > 0),
        )
    split_sweeps = [s for s in data.sweeps() if "Split" in set(data.curves(s)["strategy"])]
    if split_sweeps:
        parts, oks, early = [], [], []
        for s in split_sweeps:
            pts = data.points(s)
            held = all(split_holds(data, s, a) for a in pts)
            ahead = [a for a in pts if a <= 15 and significant(data, s, "Split", "ERM", a, 1)]
            runs = data.runs(s).pivot_table(
                index=["repetition", "actions"], columns="strategy", values="ca"
            )
            alike = bool((runs["Split"] == runs["ERM"]).all())  # one object: nothing to pool
            oks.append(held)
            early.append(bool(ahead) or alike)
            first = pts[0]
            parts.append(
                f"{s}: Split − ERM {page.pair(s, 'Split', 'ERM', first)} at {first}, "
                f"{'held' if held else 'NOT held'} at every point"
                + (" (identical in every repetition)" if alike else "")
            )
        row(
            "5",
            "Future work: start merged, split apart as data grows (ermtrace's Split, "
            "docs/strategies.md)",
            "in every sweep: Split's mean ≥ the better of MergeAll and ERM minus that one's "
            "half-width at every point, and Split − ERM significant at some point up to 15 "
            "(unless the two are identical in every repetition, as with one object)",
            "; ".join(parts),
            yn(all(oks) and all(early), any(oks)),
        )
    else:
        row(
            "5",
            "Future work: start merged, split apart as data grows",
            "Split (docs/strategies.md) not run in these sweeps",
            "untested",
            "not tested",
        )
    for s in ("4B4C-nbc", "4B4C-c45"):
        if not data.has(s):
            continue
        last = data.last(s)
        start = first_from(
            data, s, lambda a, s=s: significant(data, s, "MergeAll", "Oracle", a, -1)
        )
        ok = start is not None and significant(data, s, "ERM", "MergeAll", last, 1)
        row(
            f"C ({s.split('-')[1]})",
            "(the paper's explanation of 2c/2d/3a/3b) merging objects of a conflicting "
            "behaviour class hurts; ERM keeps them apart",
            "4B4C: MergeAll − Oracle significantly below 0 from some point on; ERM − MergeAll significant at the end",
            f"MergeAll − Oracle below from {start if start is not None else 'never'} "
            f"({page.pair(s, 'MergeAll', 'Oracle', last)} at {last}); ERM − MergeAll {page.pair(s, 'ERM', 'MergeAll', last)}",
            yn(ok),
        )
    page.add("")


def tables(page: Page) -> None:
    data = page.data
    page.add(
        "## Tables",
        "",
        "Mean CA ± 95% CI half-width per strategy, then the paired differences "
        "(per repetition, mean ± 95% t half-width).",
        "",
    )
    for s in data.sweeps():
        p = data.summary(s)["parameters"]
        page.add(
            f"**{s}: {p['scenario']}, {p['learner']}, {p['repetitions']} repetitions × {p['actions']} actions**",
            "",
        )
        strategies = [x for x in reproduction_table.ORDER if x in set(data.curves(s)["strategy"])]
        page.add(
            "| actions | " + " | ".join(strategies) + " |", "|---:|" + "---:|" * len(strategies)
        )
        for a in data.points(s):
            page.add(f"| {a} | " + " | ".join(page.ca(s, x, a) for x in strategies) + " |")
        same, n = same_groups(data, s)
        page.add("", f"ERM's final groups equal Oracle's in {same} of {n} repetitions.", "")
        pairs = [(a, b) for a, b in reproduction_table.PAIRS if a in strategies and b in strategies]
        page.add(
            "| actions | " + " | ".join(f"{a} − {b}" for a, b in pairs) + " |",
            "|---:|" + "---:|" * len(pairs),
        )
        for a in data.points(s):
            page.add(f"| {a} | " + " | ".join(page.pair(s, x, y, a) for x, y in pairs) + " |")
        page.add("")


PLACEHOLDER = re.compile(r"\{\{(\w+) ([^}]*)\}\}")


def render(page: Page, text: str, previous: dict[str, list[str]]) -> str:
    """Fill the prose's placeholders with recorded numbers: ``{{pair SWEEP A B ACTIONS}}``,
    ``{{ca SWEEP STRATEGY ACTIONS}}``, ``{{same SWEEP}}`` ("k of n" runs ending with
    Oracle's groups) and ``{{prev KEY}}`` (a paired difference "mean ± half-width" of the
    20-repetition page, from ``previous.json``: KEY -> [mean, half]). A sweep or reading point the run lacks gives "(not run)"."""
    data = page.data

    def fill(match: re.Match[str]) -> str:
        kind, args = match.group(1), match.group(2).split()
        if kind == "prev":
            mean, half = previous[args[0]]
            return (
                page.num(mean, "previous", key=args[0], part=0)
                + " ± "
                + page.num(half, "previous", key=args[0], part=1)
            )
        sweep = args[0]
        if not data.has(sweep):
            return "(not run)"
        if kind == "same":
            same, n = same_groups(data, sweep)
            return f"{same} of {n}"
        actions = int(args[-1])
        if actions not in set(data.curves(sweep)["actions"]):
            return "(not run)"
        if kind == "pair":
            return page.pair(sweep, args[1], args[2], actions)
        if kind == "ca":
            return page.ca(sweep, args[1], actions)
        raise ValueError(f"unknown placeholder {match.group(0)}")

    return PLACEHOLDER.sub(fill, text)


def build(data_root: Path, label: str, prose: str) -> Page:
    """The whole page from the data folder; `prose` is the hand-written part."""
    page = Page(Data(data_root))
    page.add("# Reproducing the paper's section 6", "")
    if label:
        page.add(f"> {label}", "")
    page.add(
        "<!-- Generated by scripts/reproduction_page.py from docs/reproduction/data; do not edit by hand. -->",
        "",
    )
    # the 20-repetition page's numbers are a fixed record of the repository, wherever
    # this run's page is written
    previous_file = Path(__file__).resolve().parents[1] / "docs" / "reproduction" / "previous.json"
    previous = json.loads(previous_file.read_text()) if previous_file.is_file() else {}
    intro, _, changes = prose.partition("<!-- claims -->")
    page.add(render(page, intro, previous).rstrip(), "")
    page.add("## What was run", "")
    sweep_table(page)
    version = data_root / "version.txt"
    if version.is_file():
        page.add(
            "Versions (`ermtrace version` at the start of the run):",
            "",
            "```",
            *version.read_text().strip().splitlines(),
            "```",
            "",
        )
    page.add(
        "## Figures",
        "",
        "Mean classification accuracy on the dense test set with its 95% confidence band, "
        "against the actions done, one panel per scenario or learner as in the paper.",
        "",
    )
    for stem, (title, _) in reproduction_figures.FIGURES.items():
        if (data_root.parent / f"{stem}.png").is_file():
            page.add(f"![{title}]({FOLDER}/{stem}.png)", "")
    must_show(page)
    claims(page)
    if changes.strip():
        page.add(render(page, changes, previous).strip(), "")
    tables(page)
    return page


PROSE_FILE = Path(__file__).resolve().parent / "reproduction_prose.md"


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "run", type=Path, help="the reproduce.sh output folder (ignored with --from-data)"
    )
    ap.add_argument("docs", type=Path)
    ap.add_argument("--label", default="")
    ap.add_argument("--from-data", action="store_true")
    args = ap.parse_args(argv)
    folder = args.docs / FOLDER
    data_root = folder / "data"
    if not args.from_data:
        copy_data(args.run, data_root)
        for stem in reproduction_figures.FIGURES:
            reproduction_figures.draw(data_root, stem, folder)
    label_file = data_root / "label.txt"
    if not args.from_data:
        label_file.write_text(args.label + "\n")
    label = label_file.read_text().strip() if label_file.is_file() else ""
    page = build(data_root, label, PROSE_FILE.read_text())
    (args.docs / PAGE_NAME).write_text("\n".join(page.lines).rstrip() + "\n")
    (folder / "quotes.json").write_text(json.dumps(page.quotes, indent=0) + "\n")
    print(f"wrote {args.docs / PAGE_NAME} ({len(page.quotes)} numbers quoted from {data_root})")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
