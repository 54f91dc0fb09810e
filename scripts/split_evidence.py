"""What GLOO says about splitting a world by behaviour, next to what the split does to CA.

Usage: ``python scripts/split_evidence.py [--scenario 4B8R] [--runs 40] [--seed 1]
[--actions 10,20,50,100] [--learners nbc,c45] [--jobs 1] [--out TABLE.md]``.

For each simulated run (simgen seeds ``seed .. seed + runs - 1``) and action count, and
for each learner, it takes the bipartition Split would have to find, the log's behaviour
classes (boxes | mobile robots in 4B8R: Oracle's groups), and computes the evidence any
GLOO-based split rule sees, with the errors Split uses (leave-one-object-out: each
object's examples under its part's model built without it, and under the whole group's):
``ER`` (mean error of the whole group minus that of the split), its paired one-sided
p-value, each part's gain, and the one-sided p-value that a part is *worse* split.
Next to it, what the split does on the test grid: CA(Oracle) - CA(MergeAll) of that run.

It backs the closing note of issue 11 and docs/strategies.md ("Why the sweep criterion
cannot hold for nbc and c45 together"): on 4B8R the evidence for the split is as
strong with nbc as with c45, while the split costs nbc CA and gains c45 CA, so no rule
that decides from these errors can follow MergeAll with nbc and Oracle with c45.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from collections import defaultdict
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

import ermtrace
from ermtrace.engine.gloo import gloo
from ermtrace.engine.pairs import one_sided_paired_p
from ermtrace.engine.split import bonferroni_threshold
from ermtrace.learners import make
from ermtrace.learningsets import LearningSets
from ermtrace.prepare import learning_sets


def held_out(sets: LearningSets, learner: Any, part: tuple[str, ...], o: str) -> np.ndarray:
    """Errors on o's examples of the model of ``part`` without o (Split's GLOO)."""
    rest = [sets[x] for x in part if x != o]
    return gloo(learner, rest, [sets[o]], classes=list(sets.classes)).errors


def evidence(sets: LearningSets, learner: Any, parts: list[tuple[str, ...]]) -> dict[str, float]:
    """ER, its p, and per part: gain and the p-value that the part loses by the split."""
    ids = tuple(sets.ids)
    part_of = {o: k for k, p in enumerate(parts) for o in p}
    e_g = np.concatenate([held_out(sets, learner, ids, o) for o in ids])
    e_s = np.concatenate([held_out(sets, learner, parts[part_of[o]], o) for o in ids])
    out = {"er": float(e_g.mean() - e_s.mean()), "p": one_sided_paired_p(e_s, e_g)}
    for k in range(len(parts)):
        mask = np.concatenate([np.full(len(sets[o]), part_of[o] == k) for o in ids])
        out[f"gain{k}"] = float(e_g[mask].mean() - e_s[mask].mean())
        out[f"p_loss{k}"] = one_sided_paired_p(e_g[mask], e_s[mask])
    return out


def one_run(log: str, learners: list[str], actions: list[int]) -> list[dict[str, Any]]:
    ingested = ermtrace.load(log)
    sets = learning_sets(ingested.observations, ingested.behaviours, False, log)
    sets.encode()
    beh = sets.behaviours()
    classes = sorted({b for b in beh.values() if b is not None})
    parts = [tuple(o for o in sets.ids if beh[o] == c) for c in classes]
    rows = []
    for name in learners:
        result = ermtrace.analyze(
            log, learner=name, strategies=["MergeAll", "Oracle"], slices=actions
        )
        ca = {(c["strategy"], c["actions"]): c["ca_mean"] for c in result.report["curves"]}
        for a in actions:
            cut = sets.upto(a)
            row = {"learner": name, "actions": a, "k": len(cut.ids), "parts": classes}
            row.update(evidence(cut, make(name), parts))
            row["ca_gain"] = ca[("Oracle", a)] - ca[("MergeAll", a)]
            rows.append(row)
    return rows


def table(rows: list[dict[str, Any]], learners: list[str], alpha: float) -> str:
    """Markdown: per action count and learner, the evidence and the CA effect."""
    by: dict[tuple[int, str], list[dict[str, Any]]] = defaultdict(list)
    for r in rows:
        by[(r["actions"], r["learner"])].append(r)
    names = " / ".join(rows[0]["parts"])
    head = (
        "| actions | learner | runs | mean ER | median p(ER) | ER > 0, p <= threshold | "
        f"mean gain {names} | {names} significantly worse | CA(Oracle) - CA(MergeAll) |"
    )
    lines = [head, "|---:|---|---:|---:|---:|---:|---:|---:|---:|"]
    for a in sorted({r["actions"] for r in rows}):
        for name in learners:
            rs = by[(a, name)]
            thr = bonferroni_threshold(alpha, rs[0]["k"])
            passed = sum(r["er"] > 0 and r["p"] <= thr for r in rs)
            worse = " / ".join(
                f"{sum(r[f'p_loss{k}'] <= alpha for r in rs)}" for k in range(len(r["parts"]))
            )
            ca = np.array([r["ca_gain"] for r in rs])
            hw = 1.96 * ca.std(ddof=1) / np.sqrt(len(ca)) if len(ca) > 1 else float("nan")
            lines.append(
                f"| {a} | {name} | {len(rs)} | {np.mean([r['er'] for r in rs]):+.3f} | "
                f"{np.median([r['p'] for r in rs]):.1e} | {passed}/{len(rs)} | "
                + " / ".join(
                    f"{np.mean([r[f'gain{k}'] for r in rs]):+.3f}" for k in range(len(r["parts"]))
                )
                + f" | {worse} of {len(rs)} | "
                f"{ca.mean():+.3f} ± {hw:.3f} |"
            )
    if len(learners) == 2:
        a0, a1 = learners
        lines += [
            "",
            f"Runs where {a0}'s evidence for the split is at least {a1}'s "
            "(ER at least as large and p at most as large):",
            "",
        ]
        for a in sorted({r["actions"] for r in rows}):
            pairs = list(zip(by[(a, a0)], by[(a, a1)], strict=True))
            dom = sum(x["er"] >= y["er"] and x["p"] <= y["p"] for x, y in pairs)
            lines.append(f"- {a} actions: {dom}/{len(pairs)}")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="4B8R")
    ap.add_argument("--runs", type=int, default=40)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--actions", default="10,20,50,100")
    ap.add_argument("--learners", default="nbc,c45")
    ap.add_argument("--alpha", type=float, default=0.05)
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--rows", type=Path, default=None, help="write every run's numbers here (JSON)")
    args = ap.parse_args()
    actions = [int(a) for a in args.actions.split(",")]
    learners = args.learners.split(",")
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(tmp) / "run.mcap"
        simgen = Path(sys.executable).with_name("simgen")
        subprocess.run(
            [str(simgen), "--scenario", args.scenario, "--seed", str(args.seed),
             "-k", str(args.runs), "--actions", str(max(actions)), "-o", str(base)],
            check=True, stdout=subprocess.DEVNULL,
        )  # fmt: skip
        # simgen numbers its logs only when it writes more than one
        logs = sorted(str(p) for p in Path(tmp).glob("run-*.mcap")) or [str(base)]
        with ProcessPoolExecutor(args.jobs) as pool:
            runs = list(pool.map(one_run, logs, [learners] * len(logs), [actions] * len(logs)))
    rows = [r for run in runs for r in run]
    text = (
        f"{args.scenario}, {len(logs)} runs (simgen seeds {args.seed}..{args.seed + len(logs) - 1}), "
        f"the behaviour bipartition, Split's leave-one-object-out GLOO, alpha {args.alpha} "
        "with Split's Bonferroni threshold; 'significantly worse': one-sided p <= alpha that "
        "the part's errors are higher split; CA: mean over runs ± the 95% half-width\n\n"
        + table(rows, learners, args.alpha)
    )
    print(text)
    if args.out:
        args.out.write_text(text + "\n")
    if args.rows:
        args.rows.write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
