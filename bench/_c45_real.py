"""c45's leave-one-out on the inputs a real analysis gives it: this code vs an earlier one.

``capture`` runs ``ermtrace analyze`` in this process on a simgen log (4B8R, seed 5,
all four strategies, c45) and records every ``loo_proba`` call's ``Problem`` and
output (2,379 calls for the 100-action log). ``earlier_loo`` imports ``loo.py`` as it
was at a git revision, as a separate module beside the current one (it uses this
checkout's ``tree.py`` and ``split.py``); its numba cache lives under
``bench/results/``, so it compiles once. ``compare`` times both on the captured
calls, interleaved, best CPU time of a few rounds, and asserts that every output of
both equals the recorded one exactly.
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
LOO_PATH = "ermtrace/learners/c45/loo.py"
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
            simulate(builtin("4B8R"), actions=actions, seed=seed), Path(tmp) / "r.mcap", "mcap"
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
    """``loo.py`` at git revision ``rev``, imported as its own module."""
    folder = REPO / "bench" / "results" / "loo_before"
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"loo_at_{rev[:12]}.py"
    text = subprocess.run(
        ["git", "-C", str(REPO), "show", f"{rev}:{LOO_PATH}"],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    if not path.exists() or path.read_text() != text:
        path.write_text(text)
    name = path.stem
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    # numba's on-disk cache re-imports the module by name when it loads a kernel
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def compare(calls: list[Call], before: ModuleType, after: ModuleType, rounds: int) -> dict:
    """Best CPU seconds of ``loo_proba`` over all ``calls`` for each side, interleaved;
    asserts every output equals the recorded one bit for bit."""
    sides = {"before": before, "after": after}
    for module in sides.values():  # load (or compile) the kernels first
        module.loo_proba(calls[0][0], calls[0][1])
    best = dict.fromkeys(sides, float("inf"))
    for _ in range(rounds):
        for name, module in sides.items():
            start = time.process_time()
            outs = [module.loo_proba(prob, fixed) for prob, fixed, _ in calls]
            best[name] = min(best[name], time.process_time() - start)
            for (_, _, want), got in zip(calls, outs, strict=True):
                assert np.array_equal(got, want), f"{name}: loo_proba differs"
    return best
