"""J48's text rendering of a pruned tree (``ClassifierTree.toString``).

Each branch is a line ``attr <= 90.5`` / ``attr > 90.5`` / ``attr = value``, nested
with ``|   ``; a leaf ends the line with ``: class (weight/errors)``. An empty branch
shows its parent's majority class with ``(0.0)``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from decimal import ROUND_HALF_EVEN, Decimal

from ermtrace.learners.c45.missing import WeightedTree
from ermtrace.learners.c45.stats import TOL, max_class
from ermtrace.learners.c45.tree import Tree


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
    tree: Tree | WeightedTree,
    names: Sequence[str],
    nominal: Sequence[bool],
    values: Sequence[Sequence[str]],
    classes: Sequence[str],
) -> list[str]:
    """The lines of J48's tree body (without its header and footer)."""
    if tree.is_leaf(0):
        return [": " + _label(tree.counts(0), tree.counts(0), classes)]
    lines: list[str] = []

    def walk(node: int, depth: int) -> None:
        a = tree.attr(node)
        for k, son in enumerate(tree.kids(node)):
            if nominal[a]:
                test = f"{names[a]} = {values[a][k]}"
            else:
                op = "<=" if k == 0 else ">"
                test = f"{names[a]} {op} {threshold_text(tree.thr(node))}"
            line = "|   " * depth + test
            if tree.is_leaf(son):
                lines.append(line + ": " + _label(tree.counts(son), tree.counts(node), classes))
            else:
                lines.append(line)
                walk(son, depth + 1)

    walk(0, 0)
    return lines


def j48_text(
    tree: Tree | WeightedTree,
    names: Sequence[str],
    nominal: Sequence[bool],
    values: Sequence[Sequence[str]],
    classes: Sequence[str],
) -> str:
    """The whole of J48's printout: header, tree, leaf count and size."""
    body = tree_lines(tree, names, nominal, values, classes)
    head = "J48 pruned tree\n------------------\n"
    text = head + (body[0] if tree.is_leaf(0) else "\n" + "\n".join(body))
    return (
        text
        + f"\n\nNumber of Leaves  : \t{tree.n_leaves}\n"
        + f"\nSize of the tree : \t{tree.size}\n"
    )
