"""How far each simgen behaviour class's labels follow the boxes' rule, per built-in relation.

Usage: ``python scripts/relation_labels.py [--seeds N] [--write docs/simgen.md] [SCENARIO...]``
(default: 6 seeds of 100 actions of 4B4R, 4B8R and 4B4C). For each built-in relation
of ``ermtrace/relation.py`` (dist, ang, motion) the boxes' rule is read off the boxes'
own examples: the majority class of each cell of (30° of ang x 0.25 m of dist x
action). Each row gives a class's share of each label, its agreement with the boxes'
rule (share of its examples with the boxes' majority class of their cell; the boxes'
own agreement is the ceiling a rule of those cells reaches), and the share of box
examples whose cell keeps its majority class when every object's examples are pooled
(near 1: pooling only dilutes the boxes' rule; well below 1: it overturns it).
``--write FILE`` replaces the table between the ``relation-labels`` markers of FILE
(docs/simgen.md), so the page holds what the script printed.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pandas as pd

from ermtrace.relation import BUILTINS, examples
from simgen.run import simulate
from simgen.scenarios import builtin

BEGIN = "<!-- relation-labels:begin (scripts/relation_labels.py --write docs/simgen.md) -->"
END = "<!-- relation-labels:end -->"


def runs(name: str, seeds: int, actions: int) -> list[tuple[pd.DataFrame, pd.DataFrame]]:
    """(observations, positions) of each seed's run."""
    out = []
    for seed in range(seeds):
        run = simulate(builtin(name), actions=actions, seed=seed, pose_rate_hz=None, testgrid=False)
        out.append((run.observations, run.positions))
    return out


def cells(table: pd.DataFrame) -> pd.Series:
    """Each example's cell: 30° of ang x 0.25 m of dist x action."""
    return (
        (table["ang"] // 30).astype(int).astype(str)
        + "/"
        + (table["dist"] // 0.25).astype(int).astype(str)
        + table["action"].astype(str)
    )


def rows(name: str, data: list[tuple[pd.DataFrame, pd.DataFrame]]) -> list[str]:
    """The markdown rows of one scenario: one per (relation, class)."""
    out = []
    for rel in BUILTINS.values():
        parts = [examples(rel, o, p) for o, p in data]
        df = pd.concat(parts, ignore_index=True)
        df["cell"] = cells(df)  # every built-in has dist and ang among its features
        box = df[df["behaviour"] == "static"]
        rule = box.groupby("cell")["label"].agg(lambda s: s.value_counts().index[0])
        pooled = df.groupby("cell")["label"].agg(lambda s: s.value_counts().index[0])
        kept = float((box["cell"].map(pooled) == box["cell"].map(rule)).mean())
        labels = list(rel.labels_in_order())
        for kind in ["static", *sorted(set(df["behaviour"]) - {"static"})]:
            mine = df[df["behaviour"] == kind]
            share = mine["label"].value_counts(normalize=True)
            dist = ", ".join(f"{lab} {share.get(lab, 0.0):.2f}" for lab in labels)
            follows = mine["cell"].map(rule)
            agree = float((follows == mine["label"]).sum() / follows.notna().sum())
            out.append(
                f"| {name} | {rel.name} | {kind} | {len(mine)} | {dist} | {agree:.2f} | "
                f"{kept:.2f} |"
            )
    return out


def table(scenarios: list[str], seeds: int, actions: int) -> str:
    head = [
        f"{seeds} seeds (0..{seeds - 1}) x {actions} actions per scenario.",
        "",
        "| scenario | relation | class | examples | share of each label | follows the boxes' "
        "rule | box examples keeping their cell's class when pooled |",
        "|---|---|---|---:|---|---:|---:|",
    ]
    body = [r for name in scenarios for r in rows(name, runs(name, seeds, actions))]
    return "\n".join(head + body)


def write(path: Path, text: str) -> None:
    page = path.read_text(encoding="utf-8")
    start, stop = page.index(BEGIN) + len(BEGIN), page.index(END)
    path.write_text(page[:start] + "\n" + text + "\n" + page[stop:], encoding="utf-8")


def main(argv: list[str]) -> int:
    """Print the table (and write it into a page with ``--write``)."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=6)
    ap.add_argument("--actions", type=int, default=100)
    ap.add_argument("--write", type=Path, default=None)
    ap.add_argument("scenarios", nargs="*", default=["4B4R", "4B8R", "4B4C"])
    args = ap.parse_args(argv)
    text = table(args.scenarios, args.seeds, args.actions)
    print(text)
    if args.write is not None:
        write(args.write, text)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
