"""Report documents built from hand-made engine records (no engine run)."""

from __future__ import annotations

from typing import Any

import pandas as pd

from ermtrace.engine.erm import Merge, MergeRecord
from ermtrace.engine.pairs import PairEstimate
from ermtrace.report import build
from ermtrace.report.curves import runs_table

HOSTILE = [
    "<script>alert(1)</script>",
    "../../etc/passwd",
    "quote\"and'apostrophe",
    "x" * 300,
    "box&amp;1",
]


def estimate(
    a: str,
    b: str,
    er: float,
    p_i: float,
    p_j: float,
    passed: bool = True,
    members: tuple[tuple[str, ...], tuple[str, ...]] | None = None,
) -> PairEstimate:
    """A pair estimate with made-up numbers (two of the nine errors)."""
    left, right = members or ((a,), (b,))
    return PairEstimate(
        a,
        b,
        left,
        right,
        10,
        12,
        {("i", "i"): 0.3, ("M", "M"): 0.2},
        er=er,
        p_i=p_i,
        p_j=p_j,
        passed=passed,
        failed=None if passed else "er",
    )


def record(objects: list[str]) -> MergeRecord:
    """Two merges: objects[0]+objects[1], then that with objects[2]."""
    a, b, c = objects[:3]
    m1 = f"M({a},{b})"
    e1 = estimate(a, b, 0.05, 0.01, 0.02)
    e2 = estimate(m1, c, 0.02, 0.03, 0.04, members=((a, b), (c,)))
    rest = [[o] for o in objects[3:]]
    return MergeRecord(
        objects=list(objects),
        sizes={o: 15 for o in objects},
        n=5,
        evaluations=[e1, estimate(a, c, -0.1, 0.5, 0.6, passed=False), e2],
        merges=[
            Merge(1, (a, b), m1, ((a,), (b,)), e1),
            Merge(2, (m1, c), f"M({m1},{c})", ((a, b), (c,)), e2),
        ],
        groups=[[a, b, c], *rest],
        group_ids=[f"M({m1},{c})", *objects[3:]],
    )


def sample_report(objects: list[str] | None = None, repetitions: int = 1) -> dict[str, Any]:
    objects = objects or ["box1", "box2", "box3", "robot1"]
    behaviours = {
        o: ("moving" if i == len(objects) - 1 else "static") for i, o in enumerate(objects)
    }
    slices = []
    runs = []
    for actions in (5, 10, 15):
        for strategy in ("NoMerging", "MergeAll", "ERM"):
            rec = record(objects) if strategy == "ERM" else None
            groups = (
                rec.groups
                if rec
                else [[o] for o in objects]
                if strategy == "NoMerging"
                else [objects]
            )
            ca = {o: 0.5 + actions / 100 for o in objects}
            slices.append(
                build.slice_report(
                    strategy, actions, groups, rec, ca, 0.5 + actions / 100, behaviours
                )
            )
            for r in range(repetitions):
                runs.append(
                    {
                        "repetition": r,
                        "strategy": strategy,
                        "actions": actions,
                        "ca": 0.5 + actions / 100 + 0.01 * r + (0.02 if strategy == "ERM" else 0),
                    }
                )
    return build.build_report(
        command="analyze",
        inputs=[
            {
                "role": "log",
                "path": objects[0] + ".mcap",
                "format": "mcap",
                "sha256": "0" * 64,
                "size_bytes": 10,
            }
        ],
        parameters={
            "learner": "nbc",
            "learner_params": {},
            "u": 5,
            "n": 5,
            "strategies": ["NoMerging", "MergeAll", "ERM"],
            "exclude_interrupted": False,
        },
        seeds={"analysis": 0, "log": 3},
        evaluation={
            "source": "shipped",
            "description": "the log's <test> set",
            "examples": 3600,
            "path": None,
            "scored": "static",
            "scored_objects": objects[:-1],
        },
        ground_truth=True,
        log={
            "objects": objects,
            "steps": 15,
            "examples_per_object": {o: 15 for o in objects},
            "behaviours": behaviours,
            "metadata": {"scenario": "<b>x</b>"},
            "gaps": 0,
            "warnings": ["object <script> seen late"],
        },
        slices=slices,
        runs=runs_table(runs),
    )


def as_frame(report: dict[str, Any]) -> pd.DataFrame:
    return pd.DataFrame(report["curves"])
