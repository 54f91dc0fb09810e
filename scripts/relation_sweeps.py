"""The `ang` relation's sweeps: curves with 95% intervals, a figure, ERM's purity by actions.

Usage: ``python scripts/relation_sweeps.py --cache DIR [--relation ang] [--repetitions 40]
[--figure docs/figures/relations-ang.png]``. Reads the repetitions that
``ermtrace sweep --scenario S --repetitions R --actions 100 -l L --relation ang
--cache DIR`` cached (nbc and c45 in 2B, 4B and 4B8R; nothing is computed here) and
prints the markdown tables docs/relations.md quotes: each strategy's mean box-average
CA with its 95% t interval at a few action counts, and the purity of ERM's groups
against the ground-truth classes (Oracle's groups) by action count. A sweep with
missing repetitions is reported with the number it has.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pandas as pd

from ermtrace.config import AnalysisConfig
from ermtrace.repetitions import Cache, SweepSpec, task_key, tasks
from ermtrace.report.curves import mean_curves, runs_table
from simgen.scenarios import builtin

LEARNERS = ("nbc", "c45")
SCENARIOS = ("2B", "4B", "4B8R")
STRATEGIES = ("NoMerging", "MergeAll", "Oracle", "ERM")
SHOWN = (10, 20, 50, 100)
BEGIN = "<!-- relation-sweeps:begin (scripts/relation_sweeps.py --write docs/relations.md) -->"
END = "<!-- relation-sweeps:end -->"
PURITY_HEAD = (
    "ERM's groups, mean over the repetitions: purity against the behaviour classes "
    "(Oracle's groups; lowest repetition in brackets) / share of robots in a group "
    "with a box / share of the other boxes a box shares its group with:\n\n"
)


def cached(learner: str, scenario: str, relation: str, repetitions: int, cache: Path) -> list[dict]:
    """The cached results of one sweep's repetitions (those that finished)."""
    spec = SweepSpec(
        config=AnalysisConfig(learner=learner, relation=relation),
        scenario=scenario,
        actions=100,
        repetitions=repetitions,
    )
    store = Cache(cache)
    out = []
    for task in tasks(spec):
        hit = store.get(task_key(task))
        if hit is not None:
            out.append({**hit, "repetition": task.repetition})
    return out


def curves(results: list[dict]) -> pd.DataFrame:
    rows = [{"repetition": r["repetition"], **row} for r in results for row in r["rows"]]
    return mean_curves(runs_table(rows))


def purity(results: list[dict], behaviours: dict[str, str]) -> pd.DataFrame:
    """ERM's groups per action count, means over repetitions: purity against the
    ground-truth classes (Oracle's groups), the share of robots in a group with a box,
    and the share of the other boxes each box shares its group with (the last two
    where the cache holds the slice's groups)."""
    rows = []
    for r in results:
        last = max((row["actions"] for row in r.get("purity_rows", [])), default=None)
        for row in r.get("purity_rows", []):
            if row["strategy"] != "ERM":
                continue
            out = {"actions": row["actions"], "purity": row["purity"]}
            groups = row.get("groups")
            if groups is None and row["actions"] == last:
                groups = r["final_groups"].get("ERM")  # cached before slices kept groups
            if groups is not None:
                out.update(separation(groups, behaviours))
            rows.append(out)
    frame = pd.DataFrame(rows, columns=["actions", "purity", "robots_with_box", "boxes_together"])
    return (
        frame.groupby("actions")
        .agg(
            mean=("purity", "mean"),
            min=("purity", "min"),
            robots_with_box=("robots_with_box", "mean"),
            boxes_together=("boxes_together", "mean"),
        )
        .reset_index()
    )


def separation(groups: list[list[str]], behaviours: dict[str, str]) -> dict[str, float]:
    boxes = [o for o, b in behaviours.items() if b == "static"]
    robots = [o for o in behaviours if o not in boxes]
    group_of = {o: k for k, g in enumerate(groups) for o in g}
    with_box = {group_of[b] for b in boxes if b in group_of}
    out = {"robots_with_box": float("nan"), "boxes_together": float("nan")}
    if robots:
        out["robots_with_box"] = sum(group_of.get(o) in with_box for o in robots) / len(robots)
    if len(boxes) > 1:
        shares = [
            sum(group_of.get(o) == group_of.get(b) for o in boxes if o != b) / (len(boxes) - 1)
            for b in boxes
        ]
        out["boxes_together"] = sum(shares) / len(shares)
    return out


def ca_table(all_curves: dict[tuple[str, str], pd.DataFrame], counts: dict) -> str:
    lines = [
        "| learner | scenario | reps | actions | " + " | ".join(STRATEGIES) + " |",
        "|---|---|---:|---:|" + "---:|" * len(STRATEGIES),
    ]
    for (learner, scenario), c in all_curves.items():
        for a in SHOWN:
            cells = []
            for s in STRATEGIES:
                row = c[(c["strategy"] == s) & (c["actions"] == a)]
                if row.empty:
                    cells.append("–")
                    continue
                r = row.iloc[0]
                half = (r["ci_high"] - r["ci_low"]) / 2 if pd.notna(r["ci_high"]) else float("nan")
                cells.append(f"{r['ca_mean']:.3f} ± {half:.3f}")
            lines.append(
                f"| {learner} | {scenario} | {counts[learner, scenario]} | {a} | "
                + " | ".join(cells)
                + " |"
            )
    return "\n".join(lines)


def purity_table(all_purity: dict[tuple[str, str], pd.DataFrame]) -> str:
    """Per action count: purity mean (min) / robots with a box / boxes together."""
    lines = [
        "| learner | scenario | " + " | ".join(f"{a} actions" for a in SHOWN) + " |",
        "|---|---|" + "---:|" * len(SHOWN),
    ]
    for (learner, scenario), p in all_purity.items():
        cells = []
        for a in SHOWN:
            row = p[p["actions"] == a]
            if row.empty:
                cells.append("–")
                continue
            r = row.iloc[0]
            text = f"{r['mean']:.3f} (min {r['min']:.2f})"
            if pd.notna(r["robots_with_box"]) or pd.notna(r["boxes_together"]):
                text += f" / {_fmt(r['robots_with_box'])} / {_fmt(r['boxes_together'])}"
            cells.append(text)
        lines.append(f"| {learner} | {scenario} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _fmt(value: float) -> str:
    return "–" if pd.isna(value) else f"{value:.2f}"


def figure(all_curves: dict[tuple[str, str], pd.DataFrame], path: Path, relation: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colours = {"NoMerging": "C0", "MergeAll": "C1", "Oracle": "C2", "ERM": "C3"}
    fig, axes = plt.subplots(
        len(LEARNERS), len(SCENARIOS), figsize=(12, 6.5), sharex=True, sharey=True
    )
    for i, learner in enumerate(LEARNERS):
        for j, scenario in enumerate(SCENARIOS):
            ax = axes[i][j]
            c = all_curves.get((learner, scenario))
            ax.set_title(f"{learner}, {scenario}", fontsize=10)
            if c is None or c.empty:
                ax.text(0.5, 0.5, "not run", ha="center", transform=ax.transAxes)
                continue
            for s in STRATEGIES:
                part = c[c["strategy"] == s].sort_values("actions")
                if part.empty:
                    continue
                ax.plot(part["actions"], part["ca_mean"], color=colours[s], label=s, lw=1.4)
                ax.fill_between(
                    part["actions"], part["ci_low"], part["ci_high"], color=colours[s], alpha=0.2
                )
            ax.grid(alpha=0.3)
            ax.set_ylim(0.45, 1.0)
            if i == len(LEARNERS) - 1:
                ax.set_xlabel("actions")
            if j == 0:
                ax.set_ylabel("box-average CA")
    axes[0][0].legend(fontsize=8, loc="lower right")
    fig.suptitle(
        f"relation {relation}: mean over repetitions, 95% t intervals (dense test set)",
        fontsize=11,
    )
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cache", type=Path, required=True)
    ap.add_argument("--relation", default="ang")
    ap.add_argument("--repetitions", type=int, default=40)
    ap.add_argument("--figure", type=Path, default=None)
    ap.add_argument("--write", type=Path, default=None, help="replace the tables in this page")
    args = ap.parse_args(argv)
    all_curves, all_purity, counts = {}, {}, {}
    for learner in LEARNERS:
        for scenario in SCENARIOS:
            results = cached(learner, scenario, args.relation, args.repetitions, args.cache)
            counts[learner, scenario] = len(results)
            if not results:
                print(f"{learner} {scenario}: no finished repetition", file=sys.stderr)
                continue
            all_curves[learner, scenario] = curves(results)
            all_purity[learner, scenario] = purity(results, builtin(scenario).behaviours)
    text = ca_table(all_curves, counts) + "\n\n" + PURITY_HEAD + purity_table(all_purity)
    print(text)
    if args.write is not None:
        page = args.write.read_text(encoding="utf-8")
        start, stop = page.index(BEGIN) + len(BEGIN), page.index(END)
        args.write.write_text(page[:start] + "\n" + text + "\n" + page[stop:], encoding="utf-8")
    if args.figure is not None:
        figure(all_curves, args.figure, args.relation)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
