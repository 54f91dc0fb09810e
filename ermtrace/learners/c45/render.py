"""J48's text rendering of a pruned tree (``ClassifierTree.toString``).

Each branch is a line ``attr <= 90.5`` / ``attr > 90.5`` / ``attr = value``, nested
with ``|   ``; a leaf ends the line with ``: class (weight/errors)``. An empty branch
shows its parent's majority class with ``(0.0)``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from decimal import ROUND_HALF_EVEN, Decimal

from ermtrace.learners.c45.stats import TOL, max_class
from ermtrace.learners.c45.tree import PNode


def java_double(x: float) -> str:
    """``Utils.roundDouble(x, 2)`` printed as Java prints a double (``13.0``, ``2.5``)."""
    r = math.floor(x * 100 + 0.5) / 100.0
    return repr(float(r))


def threshold_text(x: float) -> str:
    """``Utils.doubleToString(x, 6)``: at most 6 decimals, no trailing zeros."""
    d = Decimal(repr(float(x))).quantize(Decimal("0.000001"), rounding=ROUND_HALF_EVEN)
    text = format(d, "f")
    if "." in text:
        text = text.rstrip("0").rstrip(".")
    if text in ("-0", ""):
        text = "0"
    return text


def _label(counts: Sequence[float], fallback: Sequence[float], classes: Sequence[str]) -> str:
    total = float(sum(counts))
    if total > TOL:
        k = max_class(counts)
        wrong = total - counts[k]
    else:
        k = max_class(fallback)
        wrong = 0.0
    text = f"{classes[k]} ({java_double(total)}"
    if wrong > TOL:
        text += f"/{java_double(wrong)}"
    return text + ")"


def tree_lines(
    root: PNode,
    names: Sequence[str],
    nominal: Sequence[bool],
    values: Sequence[Sequence[str]],
    classes: Sequence[str],
) -> list[str]:
    """The lines of J48's tree body (without its header and footer)."""
    if root.is_leaf:
        return [": " + _label(root.counts, root.counts, classes)]
    lines: list[str] = []

    def walk(node: PNode, depth: int) -> None:
        a = node.attr
        for k, son in enumerate(node.children):
            if nominal[a]:
                test = f"{names[a]} = {values[a][k]}"
            else:
                op = "<=" if k == 0 else ">"
                test = f"{names[a]} {op} {threshold_text(node.thr)}"
            line = "|   " * depth + test
            if son.is_leaf:
                lines.append(line + ": " + _label(son.counts, node.counts, classes))
            else:
                lines.append(line)
                walk(son, depth + 1)

    walk(root, 0)
    return lines


def n_leaves(node: PNode) -> int:
    """Leaves, empty ones included (J48's ``numLeaves``)."""
    return 1 if node.is_leaf else sum(n_leaves(c) for c in node.children)


def n_nodes(node: PNode) -> int:
    """All nodes (J48's ``numNodes``, the 'size of the tree')."""
    return 1 if node.is_leaf else 1 + sum(n_nodes(c) for c in node.children)


def j48_text(
    root: PNode,
    names: Sequence[str],
    nominal: Sequence[bool],
    values: Sequence[Sequence[str]],
    classes: Sequence[str],
) -> str:
    """The whole of J48's printout: header, tree, leaf count and size."""
    body = tree_lines(root, names, nominal, values, classes)
    head = "J48 pruned tree\n------------------\n"
    text = head + (body[0] if root.is_leaf else "\n" + "\n".join(body))
    return (
        text
        + f"\n\nNumber of Leaves  : \t{n_leaves(root)}\n"
        + f"\nSize of the tree : \t{n_nodes(root)}\n"
    )
