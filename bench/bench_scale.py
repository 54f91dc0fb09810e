"""ERM's pair search at k objects (``bench/_scale.py``'s logs: k objects x 100 actions,
seed 0; ``--quick``: k = 50, 100 x 30 actions), exact GLOO, nbc. Every measurement runs
in a fresh process, so that its peak memory (RSS) is its own.

1. The first slice (5 actions: 5 examples per object, every object in the pair search)
   at k = 50, 100, 200, 300: the literal pair loop (``erm.merge(cache=False)``: every
   pair recomputes both objects' LOO and models; the baseline, measured in this run)
   against the engine's search as an analysis runs it (per-object caching, numpy
   candidates, no error vectors kept) -> wall and CPU time, peak RSS, ratio; same record
   asserted. On a shared machine the CPU ratio is the steadier one.
2. The whole analysis at each k (``pipeline.analyze`` as ``ermtrace analyze -l nbc
   --max-objects K``: every slice of u = 5, the paper's four strategies, report
   written): wall and CPU time, peak RSS, pairs evaluated, and CPU time against the
   smallest k's; then the largest k slice by slice (objects in the search, pairs, merges, time).

Run: ``.venv/bin/python -m bench scale [--quick]``.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path
from typing import Any

from bench._scale import in_child


def main(quick: bool = False) -> None:
    ks, actions = ((50, 100), 30) if quick else ((50, 100, 200, 300), 100)
    print(f"logs: k objects x {actions} actions (bench/_scale.py, seed 0), nbc, exact GLOO")
    search_table(ks, actions)
    analysis_table(ks, actions)


def search_table(ks: tuple[int, ...], actions: int) -> None:
    """Part 1: the first slice's search, literal against the engine's, at each k."""
    print("1. first slice (5 actions), one ERM run: literal pair loop vs the engine's search")
    print(
        "     k    pairs  merges  literal s (CPU)  engine s (CPU)  ratio (CPU)  "
        "literal RSS MB  engine RSS MB"
    )
    for k in ks:
        lit = in_child("search", str(k), str(actions), "literal")
        eng = in_child("search", str(k), str(actions), "engine")
        assert lit["digest"] == eng["digest"], f"k = {k}: the two searches differ"
        print(
            f"  {k:4d}  {eng['pairs']:7,d}  {eng['merges']:6d}  "
            f"{lit['seconds']:7.1f} ({lit['cpu_s']:5.1f})  {eng['seconds']:6.1f} ({eng['cpu_s']:5.1f})  "
            f"{lit['seconds'] / eng['seconds']:4.1f}x ({lit['cpu_s'] / eng['cpu_s']:3.1f}x)  "
            f"{lit['peak_rss_mb']:14.0f}  {eng['peak_rss_mb']:13.0f}",
            flush=True,
        )
    print(f"   (identical records; RSS after imports and the log: {eng['base_rss_mb']:.0f} MB)")


def analysis_table(ks: tuple[int, ...], actions: int) -> None:
    """Part 2: the whole analysis at each k, and the largest k slice by slice."""
    from bench._scale import write_csv

    print(
        "2. whole analysis (pipeline.analyze, every 5 actions, NoMerging/MergeAll/Oracle/ERM, "
        "report written)"
    )
    print("     k  slices      pairs  wall s  CPU s  peak RSS MB  report.json MB  CPU vs first k")
    costs: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory() as tmp:
        for k in ks:
            log = write_csv(Path(tmp) / f"scale{k}.csv", k, actions)
            cost = in_child("analysis", str(log), str(Path(tmp) / f"report{k}"))
            costs.append(cost)
            pairs = sum(s["pairs"] for s in cost["slices"])
            print(
                f"  {k:4d}  {len(cost['slices']):6d}  {pairs:9,d}  {cost['wall_s']:6.0f}  "
                f"{cost['cpu_s']:5.0f}  {cost['peak_rss_mb']:11.0f}  "
                f"{cost['report_json_bytes'] / 1e6:14.0f}  "
                f"{cost['cpu_s'] / costs[0]['cpu_s']:13.1f}x",
                flush=True,
            )
    print(f"   k = {ks[-1]} by slice:")
    print("     actions  objects    pairs  merges  slice s  us/pair")
    for s in costs[-1]["slices"]:
        print(
            f"     {s['actions']:7d}  {s['objects']:7d}  {s['pairs']:7,d}  {s['merges']:6d}  "
            f"{s['seconds']:7.1f}  {s['seconds'] / s['pairs'] * 1e6:7.0f}"
        )


if __name__ == "__main__":
    main(quick="--quick" in sys.argv)
