"""The layer order of docs/architecture.md, checked on every module's imports.

A module may import modules of its own component and of the components below it,
never above; simgen may import only ermtrace's low layers. Imports inside functions
count too: a lazy import is still a dependency.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: docs/architecture.md's order, top first.
LAYERS = (
    "cli",
    "pipeline",
    "repetitions",
    "merge_table",
    "prepare",
    "analysis",
    "evaluation",
    "classifier",
    "config",
    "report",
    "ingest",
    "engine",
    "learningsets",
    "relation",
    "learners",
    "geometry",
    "parsing",
    "files",
    "errors",
)
#: Outside the order: the entry points, and the kernel warm-up (it imports the learners).
ENTRY = {"__main__", "__init__", "warmup"}
#: What simgen may use of ermtrace (docs/architecture.md).
SIMGEN_MAY_USE = {"geometry", "files", "parsing", "errors"}


def component(module: str) -> str:
    """``ermtrace.ingest.readers.mcap`` -> ``ingest``; ``ermtrace`` -> ``__init__``."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def imports(path: Path) -> list[tuple[int, str, list[str]]]:
    """(line, imported module, names) of every ermtrace import in ``path``."""
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            if node.module == "ermtrace":  # ``from ermtrace import files``: the submodule
                for alias in node.names:
                    name = "ermtrace" if alias.name == "__version__" else f"ermtrace.{alias.name}"
                    found.append((node.lineno, name, [alias.name]))
            elif node.module.startswith("ermtrace."):
                found.append((node.lineno, node.module, [a.name for a in node.names]))
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name == "ermtrace" or alias.name.startswith("ermtrace."):
                    found.append((node.lineno, alias.name, []))
    return found


def test_every_ermtrace_module_imports_downwards_only() -> None:
    rank = {name: i for i, name in enumerate(LAYERS)}
    wrong = []
    for path in sorted((ROOT / "ermtrace").rglob("*.py")):
        rel = path.relative_to(ROOT).with_suffix("")
        mine = component(".".join(rel.parts))
        if mine in ENTRY:
            continue
        assert mine in rank, f"{rel}: component {mine!r} is not in docs/architecture.md's order"
        for line, module, names in imports(path):
            theirs = component(module)
            if theirs == "__init__" and set(names) <= {"__version__"}:
                continue  # the version, which every layer may record
            if theirs == mine:
                continue
            if theirs in ENTRY or rank[theirs] <= rank[mine]:
                wrong.append(f"{rel}:{line} ({mine}) imports {module} ({theirs})")
    assert wrong == []


def test_simgen_imports_only_ermtraces_low_layers() -> None:
    wrong = []
    for path in sorted((ROOT / "simgen").rglob("*.py")):
        for line, module, names in imports(path):
            theirs = component(module)
            if theirs == "__init__" and set(names) <= {"__version__"}:
                continue
            if theirs not in SIMGEN_MAY_USE:
                wrong.append(f"{path.relative_to(ROOT)}:{line} imports {module}")
    assert wrong == []
