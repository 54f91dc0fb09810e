"""Split in the report: report.json's split_record (schema-valid) and the HTML split tree."""

from __future__ import annotations

import re

from ermtrace.engine.split import split
from ermtrace.learners import make
from ermtrace.report import build, schema
from ermtrace.report.curves import runs_table
from ermtrace.report.html import render_html, split_tree_layout

from .test_split import behaviour_sets, spec_of

HOSTILE = "<script>alert(1)</script>"


def split_report():
    sets = behaviour_sets(spec_of({"rule": 3, "flip": 3, "left": 3}), 40, seed=2)
    rename = {"rule0": HOSTILE}
    sets = type(sets)(
        [
            type(s)(rename.get(s.object_id, s.object_id), s.X, s.y, s.steps, s.behaviour)
            for s in sets.sets
        ],
        classes=sets.classes,
    )
    behaviours = sets.behaviours()
    slices, runs = [], []
    records = {}
    for a in (5, 40):
        rec = split(sets.upto(a), make("nbc"), n=5)
        records[a] = rec
        slices.append(build.slice_report("Split", a, rec.groups, rec, None, 0.7, behaviours))
        runs.append({"repetition": 0, "strategy": "Split", "actions": a, "ca": 0.7})
    report = build.build_report(
        command="analyze",
        inputs=[
            {"role": "log", "path": "x.csv", "format": "csv", "sha256": "0" * 64, "size_bytes": 1}
        ],
        parameters={
            "learner": "nbc",
            "learner_params": {},
            "u": 5,
            "n": 5,
            "strategies": ["Split"],
            "exclude_interrupted": False,
        },
        seeds={"analysis": 0},
        evaluation={
            "source": "shipped",
            "description": "test",
            "examples": 10,
            "path": None,
            "scored": "all",
            "scored_objects": list(sets.ids),
        },
        ground_truth=True,
        log={
            "objects": list(sets.ids),
            "steps": 40,
            "examples_per_object": sets.sizes(),
            "behaviours": behaviours,
            "metadata": {},
            "gaps": 0,
            "warnings": [],
        },
        slices=slices,
        runs=runs_table(runs),
    )
    return report, records


def test_split_record_in_report_json_is_schema_valid_and_matches_the_engine():
    report, records = split_report()
    report = build.report_data(report)
    schema.validate(report)
    for s in report["slices"]:
        assert s["merge_record"] is None
        entry, rec = s["split_record"], records[s["actions"]]
        assert entry["groups"] == rec.groups and entry["group_ids"] == rec.group_ids
        assert [sp["members"] for sp in entry["splits"]] == [
            [list(m) for m in sp.members] for sp in rec.splits
        ]
        assert [t["failed"] for t in entry["tests"]] == [t.failed for t in rec.tests]
    assert len(report["slices"][-1]["split_record"]["splits"]) == 2


def test_split_tree_in_the_html_page():
    report, _ = split_report()
    page = render_html(report)
    assert "<section id='splits'>" in page and page.count("class='plot split-tree'") == 1
    assert "No group passed the criteria" in page  # the 5-action slice stays one group
    assert HOSTILE not in page and "&lt;script&gt;" in page
    layout = split_tree_layout(report["slices"][-1].split_record.to_dict())
    assert len(layout["nodes"]) == 2 and len(layout["leaves"]) == 3
    assert sorted(n["level"] for n in layout["nodes"]) == [1, 2]
    top = min(layout["nodes"], key=lambda n: n["y"])
    assert top["level"] == 1 and re.match(r"split 1: ALL -> ALL\.1 \| ALL\.2", top["tip"])
