"""report.html: one self-contained page rendered from a report document (Jinja2 templates).

The templates read report.json's data: each typed slice
(``ermtrace.report.build.SliceReport``) in its JSON form. An ERM slice shows its merge
tree, its merges and the rejected pairs report.json lists (the closest to a merge,
``top_rejected`` of them), never every evaluated pair (those are in pairs.parquet), so
the page grows with slices x objects, not with pairs.

Self-contained means no network and no script: the plots are inline SVG
(matplotlib for the learning curves, a small SVG template for each merge tree),
the style sheet is inline, and hovering uses SVG ``<title>`` elements. A
Content-Security-Policy forbids scripts and remote loads, so even a mistake in
escaping could not run code from a log.

The page is rendered from ``ermtrace/report/templates/`` with autoescaping on:
every value from a report (object ids, metadata, warnings, paths) is escaped by
the template engine, so names such as ``<script>``, ``../`` or quotes render as
text without any call site having to ask for it. Only markup ermtrace makes itself
(the matplotlib SVG, the style sheet) is marked safe. Very long names are shortened
for display, with the full name in the tooltip.
"""

from __future__ import annotations

import io
import json
import math
import re
from collections.abc import Callable, Mapping, Sequence
from functools import cache
from html import escape
from typing import Any

from jinja2 import Environment, PackageLoader, StrictUndefined
from markupsafe import Markup
from matplotlib import rc_context
from matplotlib.backends.backend_svg import FigureCanvasSVG
from matplotlib.figure import Figure

from ermtrace.report.build import SliceReport, group_purity
from ermtrace.report.curves import curves_from_records, strategy_sort_key
from ermtrace.report.merge_summary import MERGED, OUTRANKED

#: Longest object name shown in full; longer ones are cut, with the whole name on hover.
NAME_LIMIT = 48

COLOURS = {
    "NoMerging": "#1f77b4",
    "MergeAll": "#d62728",
    "Oracle": "#2ca02c",
    "ERM": "#9467bd",
    "Split": "#ff7f0e",
}
EXTRA_COLOURS = ["#ff7f0e", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"]

CSP = "default-src 'none'; style-src 'unsafe-inline'; img-src data:"

CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",sans-serif;margin:0 auto;max-width:1100px;
padding:1em 1.5em;color:#222;line-height:1.4}
h1{font-size:1.5em;margin-bottom:.2em}h2{border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:1.6em}
table{border-collapse:collapse;margin:.5em 0 1em}th,td{border:1px solid #ccc;padding:.25em .5em;
text-align:left;vertical-align:top;max-width:36em;overflow-wrap:anywhere}th{background:#f3f3f3}
td.num{text-align:right;font-variant-numeric:tabular-nums;white-space:nowrap}
code,pre{font-family:ui-monospace,Menlo,Consolas,monospace;font-size:.9em}
pre{background:#f7f7f7;padding:.6em;overflow:auto;max-height:24em;white-space:pre-wrap;overflow-wrap:anywhere}
.note{color:#555;font-size:.92em}.warn{color:#8a4b00}
details{margin:.3em 0}summary{cursor:pointer}
svg.plot{max-width:100%;height:auto;display:block}
.tree-wrap{overflow-x:auto}
"""


def fmt(value: object, digits: int = 4) -> str:
    """A number for a table cell ('–' for missing); plain text (the template escapes)."""
    if value is None:
        return "–"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "–"
        if value != 0 and abs(value) < 10 ** (-digits):
            return f"{value:.2e}"
        return f"{value:.{digits}f}"
    return str(value)


def strategy_colour(strategy: str, index: int) -> str:
    """The paper's strategies keep their colour in every plot; others take the next free one."""
    return COLOURS.get(strategy, EXTRA_COLOURS[index % len(EXTRA_COLOURS)])


# --------------------------------------------------------------------------- plots


def curves_svg(curve_records: Sequence[Mapping[str, Any]], title: str, salt: str = "curves") -> str:
    """Learning curves (mean CA, 95% CI band where defined) as an inline SVG string."""
    curves = curves_from_records(curve_records)
    fig = Figure(figsize=(8.0, 4.6))
    FigureCanvasSVG(fig)
    ax = fig.add_subplot(1, 1, 1)
    strategies = sorted(set(curves["strategy"]), key=strategy_sort_key)
    for index, strategy in enumerate(strategies):
        part = curves[curves["strategy"] == strategy].sort_values("actions")
        colour = strategy_colour(strategy, index)
        reps = int(part["repetitions"].max()) if len(part) else 0
        label = strategy if reps <= 1 else f"{strategy} (n={reps})"
        ax.plot(
            part["actions"],
            part["ca_mean"],
            marker="o",
            markersize=3,
            color=colour,
            label=_plain(label),
        )
        band = part.dropna(subset=["ci_low", "ci_high"])
        if len(band):
            ax.fill_between(
                band["actions"],
                band["ci_low"],
                band["ci_high"],
                color=colour,
                alpha=0.18,
                linewidth=0,
            )
    low, high = ax.get_ylim()  # accuracy lives in [0, 1]; a t band may poke out
    ax.set_ylim(max(low, -0.01), min(high, 1.01))
    ax.set_xlabel("actions")
    ax.set_ylabel("classification accuracy")
    ax.set_title(_plain(title), fontsize=11)
    ax.grid(True, alpha=0.3)
    if strategies:
        ax.legend(loc="lower right", fontsize=9)
    fig.tight_layout()
    return _svg_text(fig, salt, "plot curves-plot", "Learning curves")


def _plain(text: str) -> str:
    """Keep matplotlib from reading '$' as mathtext in labels."""
    return text.replace("$", r"\$")


def _svg_text(fig: Figure, salt: str, css_class: str, label: str) -> str:
    buf = io.StringIO()
    # A distinct salt per figure keeps matplotlib's element ids (clip paths) unique
    # when several figures share one page, and makes the output reproducible.
    with rc_context({"svg.hashsalt": salt, "svg.fonttype": "path"}):
        fig.savefig(buf, format="svg", metadata={"Date": None})
    text = buf.getvalue()
    text = text[text.index("<svg") :]
    # matplotlib's RDF block only names the generator; drop it to keep the page small.
    text = re.sub(r"<metadata>.*?</metadata>\s*", "", text, count=1, flags=re.S)
    return text.replace(
        "<svg ", f"<svg class='{escape(css_class)}' role='img' aria-label='{escape(label)}' ", 1
    )


def tree_layout(
    record: Mapping[str, Any],
    objects: Sequence[str],
    tip: Callable[[Mapping[str, Any]], str] | None = None,
) -> dict[str, Any]:
    """Geometry of one slice's merge dendrogram: leaves are objects, node k the k-th merge.

    Returns ``width``, ``height``, ``edges`` (polyline point lists), ``nodes`` (x, y,
    merge order and hover text with the pair, ER and both p-values) and ``leaves``
    (x, y, full and shortened name); ``merge_tree.svg`` draws it.
    """
    merges = list(record.get("merges", []))
    groups = [list(g) for g in record.get("groups", [])]
    known = [str(o) for o in objects]
    for group in groups:
        known.extend(str(o) for o in group if str(o) not in known)
    # Nodes: leaves first, then one per merge; each node knows its children.
    node_of: dict[frozenset[str], int] = {}
    children: dict[int, tuple[int, int]] = {}
    label: dict[int, str] = {}
    level: dict[int, int] = {}
    for i, obj in enumerate(known):
        node_of[frozenset([obj])] = i
        label[i] = obj
        level[i] = 0
    next_id = len(known)
    for merge in merges:
        sides = [frozenset(str(m) for m in side) for side in merge["members"]]
        kids = []
        for side in sides:
            if side not in node_of:  # a side we never saw as a node: show it as one leaf
                node_of[side] = next_id
                label[next_id] = ", ".join(sorted(side))
                level[next_id] = 0
                next_id += 1
            kids.append(node_of[side])
        node = next_id
        next_id += 1
        children[node] = (kids[0], kids[1])
        level[node] = int(merge["order"])
        label[node] = str(merge.get("merged", ""))
        node_of[sides[0] | sides[1]] = node
    has_parent = {k for pair in children.values() for k in pair}
    roots = [n for n in sorted(level) if n not in has_parent]
    # Leaf order: depth-first from each root, so each group's leaves are adjacent.
    order: list[int] = []

    def visit(node: int) -> None:
        if node in children:
            visit(children[node][0])
            visit(children[node][1])
        else:
            order.append(node)

    for root in sorted(roots, key=lambda r: (-level[r], r)):
        visit(root)
    dx, dy, left, top, label_h = 46, 34, 70, 20, 110
    depth = max([level[n] for n in level] + [0])
    width = left * 2 + dx * max(len(order), 1)
    base = top + dy * (depth + 1)
    x: dict[int, float] = {leaf: left + dx * (i + 0.5) for i, leaf in enumerate(order)}
    y: dict[int, float] = {leaf: float(base) for leaf in order}

    def place(node: int) -> None:
        if node in x:
            return
        a, b = children[node]
        place(a)
        place(b)
        x[node] = (x[a] + x[b]) / 2.0
        y[node] = base - dy * level[node]

    for node in children:
        place(node)
    by_order = {int(m["order"]): m for m in merges}
    edges = [
        f"{x[kid]:.1f},{y[kid]:.1f} {x[kid]:.1f},{y[node]:.1f} {x[node]:.1f},{y[node]:.1f}"
        for node, pair in children.items()
        for kid in pair
    ]
    nodes = []
    for node in children:
        merge = by_order[level[node]]
        text = (
            tip(merge)
            if tip is not None
            else (
                f"merge {merge['order']}: {' + '.join(str(p) for p in merge['pair'])}\n"
                f"ER = {fmt(merge.get('er'))}, p_i = {fmt(merge.get('p_i'))}, "
                f"p_j = {fmt(merge.get('p_j'))}"
            )
        )
        nodes.append({"x": x[node], "y": y[node], "level": level[node], "tip": text})
    leaves = [
        {
            "x": x[leaf],
            "y": y[leaf],
            "full": label[leaf],
            "shown": label[leaf] if len(label[leaf]) <= 18 else label[leaf][:17] + "…",
        }
        for leaf in order
    ]
    return {
        "width": width,
        "height": base + label_h,
        "edges": edges,
        "nodes": nodes,
        "leaves": leaves,
    }


def split_tree_layout(record: Mapping[str, Any]) -> dict[str, Any]:
    """Geometry of one slice's split tree (Split's record): the same dendrogram drawn
    from the top, the first split highest; leaves are the final groups (their members
    on hover), node labels count splits from the top."""
    splits = list(record.get("splits", []))
    total = len(splits)
    as_merges = [
        {
            "order": total - int(sp["order"]) + 1,
            "pair": list(sp["parts"]),
            "members": [list(m) for m in sp["members"]],
            "merged": sp["group"],
            "er": sp.get("er"),
            "split": sp,
        }
        for sp in reversed(splits)
    ]
    tests = {t["group"]: t for t in record.get("tests", [])}

    def tip(node: Mapping[str, Any]) -> str:
        sp = node["split"]
        t = tests.get(sp["group"], {})
        p_parts = t.get("p_parts") or [None, None]
        return (
            f"split {sp['order']}: {sp['group']} -> {' | '.join(str(p) for p in sp['parts'])}\n"
            f"ER = {fmt(sp.get('er'))}, p_P = {fmt(p_parts[0])}, p_Q = {fmt(p_parts[1])}, "
            f"threshold = {fmt(t.get('threshold'))}"
        )

    layout = tree_layout({"merges": as_merges, "groups": []}, [], tip=tip)
    for n in layout["nodes"]:
        n["level"] = total - int(n["level"]) + 1
    return layout


def merge_tree_svg(record: Mapping[str, Any], objects: Sequence[str]) -> str:
    """One slice's merge tree as an inline SVG string (hover: pair, ER, p-values)."""
    macro = _environment().get_template("sections.html.j2").module.merge_tree  # type: ignore[attr-defined]
    return str(macro(record, objects))


# --------------------------------------------------------------------------- page


def render_html(document: Mapping[str, Any]) -> str:
    """The whole report page for a report document (``report.build.build_report``)."""
    report = _view(document)
    log_inputs = [i for i in report.get("inputs", []) if i.get("role") == "log"]
    subject = log_inputs[0]["path"] if len(log_inputs) == 1 else f"{len(log_inputs)} logs"
    if report["command"] == "sweep" and report["parameters"].get("scenario"):
        subject = f"scenario {report['parameters']['scenario']}"
    return (
        _environment()
        .get_template("report.html.j2")
        .render(
            report=report,
            title=f"ermtrace {report['command']}: {subject}",
            csp=Markup(CSP),  # our own constant policy
            css=Markup(CSS),  # our own constant style sheet
            curves_plot=_curves_plot(report),
        )
    )


def render_fragment(document: Mapping[str, Any]) -> str:
    """A notebook's view of a report: summary, learning curves and final groups.

    An HTML fragment (no page head) with the page's style scoped to its ``div``.
    """
    report = _view(document)
    return (
        _environment()
        .get_template("fragment.html.j2")
        .render(
            report=report,
            css=Markup(_scoped_css(".ermtrace-report")),
            curves_plot=_curves_plot(report),
        )
        .strip()
    )


def _curves_plot(report: Mapping[str, Any]) -> Markup:
    """The learning-curve SVG (matplotlib output: numbers and paths, text drawn as paths)."""
    curves = report.get("curves", [])
    if not curves:
        return Markup("")
    params = report["parameters"]
    name = (report.get("relation") or {}).get("name", "dist")
    return Markup(
        curves_svg(curves, f"learner {params['learner']}, u = {params['u']}, relation {name}")
    )


def relation_text(report: Mapping[str, Any]) -> str:
    """The relation in words: name, attributes and class (a version 1 report's is the
    paper's, the only one there was)."""
    from ermtrace.relation import TARGET_TEXT

    r = report.get("relation") or {
        "name": "dist",
        "features": ["dist", "ang"],
        "action": "action",
        "target": "dist",
        "discretisation": {"kind": "sign", "edges": [0.0]},
        "classes": ["+", "-"],
    }
    attrs = ", ".join([*r["features"], r["action"]])
    d = r["discretisation"]
    change = TARGET_TEXT.get(r["target"], f"Δ{r['target']}")
    if d["kind"] == "sign":
        cls = f"sgn({change})"
    else:
        cls = f"{change} in bins at {', '.join(f'{e:g}' for e in d['edges'])}"
    labels = r["classes"] if d["kind"] == "sign" else d.get("labels", r["classes"])
    return f"{r['name']}: ({attrs}) → {cls}, classes {', '.join(labels)}"


def _scoped_css(scope: str) -> str:
    """The page's style sheet with every rule limited to ``scope``."""

    def rule(match: re.Match[str]) -> str:
        selectors = ",".join(f"{scope} {sel.strip()}" for sel in match.group(2).split(","))
        return match.group(1) + selectors + "{"

    return re.sub(r"(^|})\s*([^{}@]+){", rule, CSS.replace("body{", scope + "{")).replace(
        f"{scope} {scope}", scope
    )


def _view(document: Mapping[str, Any]) -> dict[str, Any]:
    """What the templates read: report.json's data (each slice in its JSON form)."""
    return {**document, "slices": [_slice_data(s) for s in document["slices"]]}


def _slice_data(s: SliceReport | Mapping[str, Any]) -> Mapping[str, Any]:
    return s.to_dict() if isinstance(s, SliceReport) else s


# --------------------------------------------------------------------------- template helpers


def _gloo_text(report: Mapping[str, Any]) -> str:
    """How ERM estimated its errors: exact GLOO, or the K-fold approximation and its seed."""
    k = report["parameters"].get("gloo_folds")
    if not k:
        return "exact leave-one-out"
    seeds = report["seeds"]
    seed = "each repetition's seed" if seeds.get("repetitions") else f"seed {seeds.get('analysis')}"
    return f"generalized {k}-fold CV (approximation), {seed}"


def _slices_text(report: Mapping[str, Any]) -> str:
    """Which slices the strategies ran at: every u actions, or the ones chosen (--slices)."""
    p = report["parameters"]
    chosen = p.get("slices")
    if chosen:
        return f"only after {', '.join(str(a) for a in chosen)} actions (chosen with --slices)"
    return f"every {p['u']} actions"


def _curve_grid(curves: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """The curves as a table: strategies (columns) and, per action count, one cell each."""
    strategies = sorted({c["strategy"] for c in curves}, key=strategy_sort_key)
    cell = {(c["strategy"], int(c["actions"])): c for c in curves}
    rows = [
        (a, [cell.get((s, a)) for s in strategies])
        for a in sorted({int(c["actions"]) for c in curves})
    ]
    return {"strategies": strategies, "rows": rows}


def _last_slices(slices: Sequence[Mapping[str, Any]]) -> list[Mapping[str, Any]]:
    """Each strategy's last slice, strategies in the paper's order."""
    last: dict[str, Mapping[str, Any]] = {}
    for s in slices:
        if s["strategy"] not in last or s["actions"] > last[s["strategy"]]["actions"]:
            last[s["strategy"]] = s
    return [last[k] for k in sorted(last, key=strategy_sort_key)]


def _outcome_texts(outcomes: Mapping[str, int]) -> list[str]:
    """How the rejected pairs of an ERM slice were decided, e.g. ``3 outranked``,
    ``40 failed er`` (decisions without pairs left out)."""
    texts = []
    for decision, count in outcomes.items():
        if decision == MERGED or not count:
            continue
        texts.append(
            f"{count} {decision}" if decision == OUTRANKED else f"{count} failed {decision}"
        )
    return texts


def _failed_counts(evaluations: Sequence[Mapping[str, Any]]) -> list[tuple[str, int]]:
    counts: dict[str, int] = {}
    for e in evaluations:
        if not e["passed"]:
            counts[str(e["failed"])] = counts.get(str(e["failed"]), 0) + 1
    return sorted(counts.items())


@cache
def _environment() -> Environment:
    env = Environment(
        loader=PackageLoader("ermtrace.report", "templates"),
        autoescape=True,  # every template, whatever its suffix
        undefined=StrictUndefined,
        keep_trailing_newline=True,
    )
    env.filters.update(
        relation_text=relation_text,
        fmt=fmt,
        purity=lambda v: fmt(v, 3) if v is not None else "–",
        json=lambda v: json.dumps(v, sort_keys=True),
        json_pretty=lambda v: json.dumps(
            v, indent=2, sort_keys=True, ensure_ascii=False, default=str
        ),
        gloo_text=_gloo_text,
        slices_text=_slices_text,
        curve_grid=_curve_grid,
        last_slices=_last_slices,
        group_purity=group_purity,
        failed_counts=_failed_counts,
        outcome_texts=_outcome_texts,
        by_strategy_and_actions=lambda ss: sorted(
            ss, key=lambda s: (strategy_sort_key(s["strategy"]), s["actions"])
        ),
        rep_strategies=lambda reps: sorted(
            {k for r in reps for k in r["final_groups"]}, key=strategy_sort_key
        ),
    )
    env.filters.update(split_slices=lambda ss: [s for s in ss if s.get("split_record")])
    env.globals.update(
        name_limit=NAME_LIMIT, tree_layout=tree_layout, split_tree_layout=split_tree_layout
    )
    return env
