"""How often ERM ends a slice with Oracle's grouping, against actions, and why not.

Usage: ``python scripts/merge_rate.py [--scenario 2B] [--runs 100] [--learner nbc]
[--seed 0] [--jobs 1] [--exclude-interrupted] [--out TABLE.md]``. Simulates ``--runs`` logs of the scenario
(simgen seeds ``seed .. seed + runs - 1``, 100 actions), analyses each with NoMerging,
Oracle and ERM, and prints, per action count, as Markdown: the share of runs in which
ERM's groups are Oracle's, the share of ERM's pair evaluations rejected on ER < 0 and
on the inequality (pairs below n examples are not counted), the mean ER of the evaluations ERM rejected, and the
mean accuracy gain that merging brings there (Oracle - NoMerging) next to what ERM
loses against Oracle. It backs the reading of docs/reproduction.md on 2B: ERM merges
the boxes while pooling helps and stops once each box's own model is as good.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from collections import defaultdict
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

import ermtrace
from ermtrace.engine.pairs import FAILED_COMPLEMENT, FAILED_ER


def one_run(log: str, learner: str, exclude_interrupted: bool) -> list[dict[str, Any]]:
    """Per ERM slice of one log: grouping equal to Oracle's, evaluations, CA gaps."""
    result = ermtrace.analyze(
        log,
        learner=learner,
        strategies=["NoMerging", "Oracle", "ERM"],
        exclude_interrupted=exclude_interrupted,
    )
    by = {(s["strategy"], s["actions"]): s for s in result.report["slices"]}
    pairs = result.pairs
    rows = []
    for (strategy, actions), s in sorted(by.items()):
        if strategy != "ERM":
            continue
        oracle = by[("Oracle", actions)]
        alone = by[("NoMerging", actions)]
        same = sorted(map(sorted, s["groups"])) == sorted(map(sorted, oracle["groups"]))
        evaluations = pairs[pairs["actions"] == actions]
        rows.append(
            {
                "actions": actions,
                "same": same,
                "rejected": [
                    (e.failed, None if pd.isna(e.er) else float(e.er))
                    for e in evaluations.itertuples()
                    if e.failed in (FAILED_ER, FAILED_COMPLEMENT)
                ],
                "gain": oracle["box_average"] - alone["box_average"],
                "loss": s["box_average"] - oracle["box_average"],
            }
        )
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="2B")
    parser.add_argument("--runs", type=int, default=100)
    parser.add_argument("--learner", default="nbc")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--exclude-interrupted", action="store_true")
    parser.add_argument("--out", type=Path)
    args = parser.parse_args(argv)

    with tempfile.TemporaryDirectory() as tmp:
        simgen = Path(sys.executable).with_name("simgen")
        subprocess.run(
            [str(simgen), "-s", args.scenario, "--seed", str(args.seed), "-k", str(args.runs),
             "-o", str(Path(tmp) / "run.mcap")],
            check=True,
            stdout=subprocess.DEVNULL,
        )  # fmt: skip
        logs = sorted(str(p) for p in Path(tmp).glob("run-*.mcap"))
        with ProcessPoolExecutor(args.jobs) as pool:
            k = len(logs)
            runs = list(pool.map(one_run, logs, [args.learner] * k, [args.exclude_interrupted] * k))

    per: dict[int, list[dict[str, Any]]] = defaultdict(list)
    for rows in runs:
        for row in rows:
            per[row["actions"]].append(row)
    lines = [
        f"{args.scenario} with {args.learner}, {len(runs)} runs (simgen seeds "
        f"{args.seed}-{args.seed + len(runs) - 1}), 100 actions"
        + (", interrupted steps excluded" if args.exclude_interrupted else ""),
        "",
        "| actions | ERM = Oracle | rejected: ER < 0 | rejected: inequality "
        "| mean ER of rejected | Oracle - NoMerging | ERM - Oracle |",
        "|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for actions in sorted(per):
        rows = per[actions]
        rejected = [r for row in rows for r in row["rejected"]]
        n_rej = max(len(rejected), 1)
        er = [e for _, e in rejected]
        lines.append(
            f"| {actions} | {sum(r['same'] for r in rows)}/{len(rows)} "
            f"| {sum(f == FAILED_ER for f, _ in rejected) / n_rej:.0%} "
            f"| {sum(f == FAILED_COMPLEMENT for f, _ in rejected) / n_rej:.0%} "
            f"| {np.mean(er) if er else float('nan'):+.4f} "
            f"| {np.mean([r['gain'] for r in rows]):+.3f} "
            f"| {np.mean([r['loss'] for r in rows]):+.3f} |"
        )
    text = "\n".join(lines) + "\n"
    if args.out:
        args.out.write_text(text, encoding="utf-8")
    sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
