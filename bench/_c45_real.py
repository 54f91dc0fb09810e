"""c45's leave-one-out on the inputs a real analysis gives it: this code vs an earlier one.

``capture`` runs ``ermtrace analyze`` in this process on a simgen log (4B8R, seed 5,
all four strategies, c45) and records every ``loo_proba`` call's ``Problem`` and
output (2,379 calls for the 100-action log). ``earlier_loo`` imports the c45 package
as it was at a git revision (every file of ``ermtrace/learners/c45/``), as a separate
package beside the current one, and returns its ``loo`` module; it lives with its
numba cache under ``bench/results/``, so it compiles once. ``compare`` times both on
the captured calls (each side gets the problem as its own ``tree.Problem``),
interleaved (the side that goes first alternates), best CPU time of a few rounds, and asserts that every output of both
equals the recorded one exactly.
"""

from __future__ import annotations

import importlib.util
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

REPO = Path(__file__).resolve().parents[1]
PACKAGE = "ermtrace/learners/c45"
# main just before the records of changed split choices (issue 9, c45's leave-one-out)
BEFORE_RECORDS = "41dde6456fc3b20e01fe6445d991a1fb769a8388"

Call = tuple[Any, bool, np.ndarray]


def capture(actions: int = 100, seed: int = 5) -> list[Call]:
    """Every c45 ``loo_proba`` call of ``ermtrace analyze`` on a 4B8R log: (problem,
    fixed_classes, output)."""
    import ermtrace.learners.c45.core as core  # the engine fits C45ClassifierCore
    from ermtrace.cli.main import main as ermtrace_main
    from simgen.run import simulate
    from simgen.scenarios import builtin
    from simgen.writers import write

    calls: list[Call] = []
    original = core.loo_proba

    def record(prob: Any, fixed_classes: bool = True) -> np.ndarray:
        out = original(prob, fixed_classes)
        calls.append((prob, fixed_classes, out.copy()))
        return out

    with tempfile.TemporaryDirectory() as tmp:
        log = write(
            simulate(builtin("4B8R-s3"), actions=actions, seed=seed), Path(tmp) / "r.mcap", "mcap"
        )
        core.loo_proba = record
        try:
            args = ["analyze", str(log), "--learner", "c45", "--out", f"{tmp}/out"]
            for strategy in ("NoMerging", "MergeAll", "Oracle", "ERM"):
                args += ["-s", strategy]
            try:
                ermtrace_main(args)
            except SystemExit as stop:
                if stop.code:
                    raise
        finally:
            core.loo_proba = original
    return calls


def earlier_loo(rev: str = BEFORE_RECORDS) -> ModuleType:
    """The ``loo`` module of the c45 package at git revision ``rev``, imported as the
    package ``c45_at_<rev>`` (its imports of ``ermtrace.learners.c45`` point to itself)."""
    folder = REPO / "bench" / "results" / f"c45_at_{rev[:12]}"
    folder.mkdir(parents=True, exist_ok=True)
    listing = subprocess.run(
        ["git", "-C", str(REPO), "ls-tree", "--name-only", f"{rev}:{PACKAGE}"],
        check=True,
        capture_output=True,
        text=True,
    ).stdout.split()
    for name in listing:
        if not name.endswith(".py"):
            continue
        text = subprocess.run(
            ["git", "-C", str(REPO), "show", f"{rev}:{PACKAGE}/{name}"],
            check=True,
            capture_output=True,
            text=True,
        ).stdout.replace("ermtrace.learners.c45", folder.name)
        path = folder / name
        if not path.exists() or path.read_text() != text:
            path.write_text(text)
    if str(folder.parent) not in sys.path:
        # numba's on-disk cache re-imports the package by name when it loads a kernel
        sys.path.insert(0, str(folder.parent))
    return importlib.import_module(f"{folder.name}.loo")


def _problem_for(module: ModuleType, prob: Any) -> Any:
    """``prob`` as ``module``'s own ``Problem`` (the same fields)."""
    if isinstance(prob, module.Problem):
        return prob
    return module.Problem(
        mat=prob.mat,
        nominal=prob.nominal,
        n_values=prob.n_values,
        y=prob.y,
        n_classes=prob.n_classes,
        min_obj=prob.min_obj,
        cf=prob.cf,
        raising=prob.raising,
        do_collapse=prob.do_collapse,
        n_all=prob.n_all,
    )


def compare(calls: list[Call], before: ModuleType, after: ModuleType, rounds: int) -> dict:
    """Best CPU seconds of ``loo_proba`` over all ``calls`` for each side, interleaved;
    asserts every output equals the recorded one bit for bit."""
    sides = {"before": before, "after": after}
    problems = {
        name: [_problem_for(module, prob) for prob, _, _ in calls] for name, module in sides.items()
    }
    for name, module in sides.items():  # load (or compile) the kernels first
        module.loo_proba(problems[name][0], calls[0][1])
    best = dict.fromkeys(sides, float("inf"))
    for k in range(rounds):
        # alternate which side goes first, so a change of load hits both alike
        for name, module in list(sides.items())[:: 1 if k % 2 == 0 else -1]:
            start = time.process_time()
            outs = [
                module.loo_proba(prob, fixed)
                for prob, (_, fixed, _) in zip(problems[name], calls, strict=True)
            ]
            best[name] = min(best[name], time.process_time() - start)
            for (_, _, want), got in zip(calls, outs, strict=True):
                assert np.array_equal(got, want), f"{name}: loo_proba differs"
    return best
