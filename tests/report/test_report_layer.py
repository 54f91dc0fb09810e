"""Report layer on hand-made results: schema, curves, HTML escaping, atomic writing."""

from __future__ import annotations

import json
import math
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from ermtrace.errors import InputError
from ermtrace.report import build, html, schema, writer
from ermtrace.report.curves import mean_curves, runs_table, t_interval
from ermtrace.report.merge_summary import MergeSummary

from .report_helpers import HOSTILE, record, sample_report


def test_sample_report_follows_schema() -> None:
    report = sample_report(repetitions=3)
    assert schema.errors(build.report_data(report)) == []
    schema.validate(json.loads(writer.dumps_json(report)))
    assert json.loads(writer.dumps_json(report)) == build.report_data(report)


def test_schema_rejects_bad_reports() -> None:
    report = sample_report()
    bad = json.loads(writer.dumps_json(report))
    bad["inputs"][0]["sha256"] = "not-a-checksum"
    del bad["slices"][0]["groups"]
    bad["schema_version"] = 99
    problems = schema.errors(bad)
    assert any("sha256" in p for p in problems)
    assert any("groups" in p for p in problems)
    assert any("schema_version" in p for p in problems)


def test_t_interval_matches_scipy() -> None:
    values = np.array([0.61, 0.7, 0.64, 0.69, 0.75, 0.58])
    mean, sd, low, high = t_interval(values)
    ref_low, ref_high = stats.t.interval(
        0.95, len(values) - 1, loc=values.mean(), scale=stats.sem(values)
    )
    assert mean == pytest.approx(values.mean())
    assert sd == pytest.approx(values.std(ddof=1))
    assert (low, high) == pytest.approx((ref_low, ref_high), rel=1e-12)
    single = t_interval(np.array([0.5]))
    assert single[0] == 0.5 and all(math.isnan(v) for v in single[1:])


def test_mean_curves_order_and_unscored_slices() -> None:
    rows = [
        {"repetition": r, "strategy": s, "actions": a, "ca": None if a == 15 else 0.1 * r + a}
        for r in range(4)
        for s in ("ERM", "NoMerging", "Oracle")
        for a in (5, 10, 15)
    ]
    curves = mean_curves(runs_table(rows))
    assert list(pd.unique(curves["strategy"])) == ["NoMerging", "Oracle", "ERM"]
    assert set(curves["actions"]) == {5, 10}  # unscored slices dropped, not zero
    assert (curves["repetitions"] == 4).all()
    row = curves[(curves.strategy == "ERM") & (curves.actions == 10)].iloc[0]
    assert row.ca_mean == pytest.approx(10.15)
    assert row.ci_low < row.ca_mean < row.ci_high


def _text_of(page: str) -> str:
    """Visible text of the page, tags stripped and entities decoded."""
    import html as std_html

    no_tips = re.sub(r"<title>.*?</title>", " ", page, flags=re.S)  # hover text
    no_tags = re.sub(r"<[^>]+>", " ", no_tips)
    return std_html.unescape(no_tags)


def test_hostile_names_render_as_text() -> None:
    page = html.render_html(sample_report(HOSTILE))
    # No tag from a name: the only script-like text is escaped.
    assert "<script>" not in page and "<script" not in page.replace("&lt;script", "")
    assert "&lt;script&gt;alert(1)&lt;/script&gt;" in page
    assert "quote&#34;and&#39;apostrophe" in page
    assert "box&amp;amp;1" in page  # an entity in a name stays literal text
    text = _text_of(page)
    assert "<script>alert(1)</script>" in text
    assert "../../etc/passwd" in text
    # Very long names are shortened for display and kept whole in a tooltip.
    assert "x" * 300 not in text
    assert f"title='{'x' * 300}'" in page
    assert "Content-Security-Policy" in page
    assert "http://" not in page.replace("http://www.w3.org", "")
    assert "https://" not in page


def test_html_has_plots_tables_and_hover() -> None:
    page = html.render_html(sample_report(repetitions=3))
    assert page.count("class='plot curves-plot'") == 1
    assert page.count("class='plot merge-tree'") == 3  # one per ERM slice
    assert "<title>merge 1: box1 + box2" in page
    assert "ER = 0.0500, p_i = 0.0100, p_j = 0.0200" in page
    assert "95% confidence interval" in page
    single = html.render_html(sample_report(repetitions=1))
    assert "no confidence band" in single


def test_writer_is_atomic_and_refuses_existing(tmp_path: Path) -> None:
    report = sample_report()
    curves = pd.DataFrame(report["curves"])
    out = tmp_path / "rep"
    writer.write_report_folder(
        out, report, curves, curves, "<html></html>", pairs=lambda p: p.write_bytes(b"")
    )
    assert sorted(p.name for p in out.iterdir()) == sorted(writer.REPORT_FILES)
    with pytest.raises(InputError, match="--force"):
        writer.write_report_folder(out, report, curves, curves, "<html>2</html>")
    assert (out / "report.html").read_text() == "<html></html>"

    def boom(path: Path) -> None:
        raise RuntimeError("disk full")

    with pytest.raises(RuntimeError):
        writer.write_folder(
            out, {"report.json": lambda p: p.write_text("{}"), "x": boom}, force=True
        )
    # The failed write left the previous report intact and no temporary folder.
    assert (out / "report.html").read_text() == "<html></html>"
    assert [p.name for p in tmp_path.iterdir()] == ["rep"]
    writer.write_report_folder(out, report, curves, curves, "<html>3</html>", force=True)
    assert (out / "report.html").read_text() == "<html>3</html>"
    assert [p.name for p in tmp_path.iterdir()] == ["rep"]


def test_writer_never_uses_names_as_paths(tmp_path: Path) -> None:
    with pytest.raises(ValueError):
        writer.write_folder(tmp_path / "r", {"../evil": lambda p: p.write_text("x")}, force=False)
    assert not (tmp_path / "evil").exists()
    assert list(tmp_path.iterdir()) == []


def test_json_is_strict() -> None:
    text = writer.dumps_json({"a": float("nan"), "b": [float("inf"), 1.0]})
    assert json.loads(text) == {"a": None, "b": [None, 1.0]}


def test_json_written_in_pieces_is_the_same_text(tmp_path: Path) -> None:
    report = sample_report(repetitions=3)
    data = {**report, "odd": {1: (float("-inf"), np.float64(0.5)), "t": ("a", [float("nan")])}}
    path = tmp_path / "r.json"
    writer.write_json(path, data)
    assert path.read_text(encoding="utf-8") == writer.dumps_json(data)
    # only what changes is copied: a finite report passes through as it is
    assert writer._finite(report["slices"]) is report["slices"]


def test_a_big_slice_lists_its_closest_rejected_pairs_not_all() -> None:
    small, big = sample_report(), sample_report()
    pair = record(["box1", "box2", "box3", "robot1"]).evaluations[1]  # failed er
    for report, extra in ((small, 10), (big, 5000)):
        for k, s in enumerate(report["slices"]):
            if s.merge_record is not None:
                full = record(["box1", "box2", "box3", "robot1"])
                full.evaluations += [pair] * extra
                report["slices"][k] = replace(s, record=MergeSummary.of(full, top_rejected=3))
    page, text = html.render_html(big), writer.dumps_json(big)
    assert "(5003 pairs evaluated; 5001 failed er)" in page  # the summary counts them all
    assert "The 3 rejected pairs closest to a merge, of 11 rejected" in html.render_html(small)
    assert "The 3 rejected pairs closest to a merge, of 5001 rejected" in page
    table = page.split("class='pairs-table'")[1].split("</table>")[0]
    assert table.count("<tr>") == 3 + 1  # and the header row
    # the page and report.json do not grow with the pairs: 11 or 5001 rejected, the
    # same length but for the counts' digits
    assert 0 < len(page) - len(html.render_html(small)) < 100
    assert 0 < len(text) - len(writer.dumps_json(small)) < 100
    assert '"evaluations"' not in text


def test_templates_escape_everything_they_are_given() -> None:
    """Autoescaping is on for every template, and no template opts out with |safe."""
    from importlib.resources import files

    templates = files("ermtrace.report") / "templates"
    names = [t.name for t in templates.iterdir() if t.name.endswith(".j2")]
    assert {"report.html.j2", "sections.html.j2", "fragment.html.j2"} <= set(names)
    for name in names:
        assert "|safe" not in (templates / name).read_text("utf-8").replace(" ", ""), name
    env = html._environment()
    assert env.from_string("{{ x }}").render(x="<b a='1'>") == "&lt;b a=&#39;1&#39;&gt;"
