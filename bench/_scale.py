"""A log of many objects for the scale bench and tests: ``k`` objects x ``actions``.

simgen's 2 m arena holds a dozen objects; ERM's pair search is tested at a few hundred,
so this builds the observations table directly with simple kinematics: a robot that
turns 30 degrees or drives 5 cm per action among ``static`` boxes and ``moving``
objects (random walks of 10 cm per action) scattered over a 20 m floor. Deterministic
in ``seed``. Not a bench itself (``python -m bench`` runs only ``bench_*`` modules).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

ACTIONS = ("left", "straight", "right")


def observations(
    objects: int = 300, actions: int = 100, seed: int = 0, moving_share: float = 1 / 3
) -> pd.DataFrame:
    """The observations table (``step, object, dist, ang, action, behaviour``),
    ``actions + 1`` rows per object (the last action's end is observed)."""
    rng = np.random.default_rng(seed)
    n_moving = round(objects * moving_share)
    names = [f"box{k}" for k in range(objects - n_moving)] + [f"mobile{k}" for k in range(n_moving)]
    moving = np.array([n.startswith("mobile") for n in names])
    pos = rng.uniform(-10.0, 10.0, (objects, 2))
    robot, heading = np.zeros(2), 0.0
    acts = rng.choice(len(ACTIONS), actions + 1)
    rows = []
    for t in range(actions + 1):
        rel = pos - robot
        dist = np.hypot(rel[:, 0], rel[:, 1])
        bearing = np.degrees(np.arctan2(rel[:, 1], rel[:, 0]) - heading)
        ang = (bearing + 180.0) % 360.0 - 180.0
        rows.append(
            pd.DataFrame(
                {
                    "step": t,
                    "object": names,
                    "dist": np.round(dist, 4),
                    "ang": np.round(ang, 3),
                    "action": ACTIONS[acts[t]],
                    "behaviour": np.where(moving, "moving", "static"),
                }
            )
        )
        a = ACTIONS[acts[t]]
        if a == "straight":
            robot = robot + 0.05 * np.array([np.cos(heading), np.sin(heading)])
        else:
            heading += np.radians(30.0 if a == "left" else -30.0)
        pos[moving] += rng.normal(0.0, 0.1, (int(moving.sum()), 2))
    return pd.concat(rows, ignore_index=True)


def write_csv(path: Path, objects: int = 300, actions: int = 100, seed: int = 0) -> Path:
    """The table as an observations CSV log ``ermtrace analyze`` reads."""
    observations(objects, actions, seed).to_csv(path, index=False)
    return path


def in_child(*args: str) -> dict[str, Any]:
    """``python -m bench._scale ARGS`` in a fresh process (its own peak RSS and CPU);
    its JSON answer."""
    done = subprocess.run(
        [sys.executable, "-m", "bench._scale", *args], capture_output=True, text=True
    )
    if done.returncode:
        raise RuntimeError(f"bench._scale {' '.join(args)} failed:\n{done.stderr}")
    answer: dict[str, Any] = json.loads(done.stdout.splitlines()[-1])
    return answer


def _peak_rss_mb() -> float:
    """This process's peak resident memory so far (Linux: ru_maxrss in KiB)."""
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def _cpu_s() -> float:
    import resource

    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def search_cost(objects: int, actions: int, method: str, upto: int = 5) -> dict[str, object]:
    """One ERM run with nbc on the slice at ``upto`` actions of the ``objects`` x
    ``actions`` table: ``method`` "engine" is the search an analysis runs (per-object
    caching, no error vectors kept), "literal" the literal pair loop (``cache=False``:
    every pair recomputes both objects' LOO and models, vectors kept). Its wall and CPU
    time, pairs, merges, a digest of the record (to check that both decide alike) and the process's
    memory before and at its peak. Meant for a fresh process (``python -m bench._scale
    search K ACTIONS METHOD``), so that the peak is this run's."""
    import hashlib
    import json
    import time

    from ermtrace.engine import erm
    from ermtrace.learners import make
    from ermtrace.learningsets import LearningSets

    sets = LearningSets.from_observations(observations(objects, actions).drop(columns="behaviour"))
    sets.encode()
    nbc = make("nbc")
    erm.merge(sets.upto(5).subset(list(sets.ids)[:4]), nbc)  # first use (numba's cache)
    cut = sets.upto(upto)
    base = _peak_rss_mb()
    cpu, start = _cpu_s(), time.perf_counter()
    if method == "literal":
        record = erm.merge(cut, nbc, cache=False, fit_models=False).record
    else:
        record = erm.merge(cut, nbc, fit_models=False, vectors=False).record
    seconds, cpu = time.perf_counter() - start, _cpu_s() - cpu
    text = json.dumps(record.to_dict(), sort_keys=True, allow_nan=True)
    return {
        "seconds": seconds,
        "cpu_s": cpu,
        "pairs": len(record.evaluations),
        "merges": len(record.merges),
        "digest": hashlib.sha256(text.encode()).hexdigest(),
        "base_rss_mb": base,
        "peak_rss_mb": _peak_rss_mb(),
    }


def analysis_cost(log: Path, out: Path, n: int = 5) -> dict[str, object]:
    """One whole ``ermtrace analyze`` of ``log`` with nbc (``pipeline.analyze``, every
    slice, the paper's four strategies, the report written to ``out``), no object limit:
    per slice its wall time (all strategies, ERM's pair search most of it), objects in
    the pair search, pairs evaluated and merges; in total wall and CPU time and the
    process's peak memory. Meant for a fresh process (``python -m bench._scale analysis
    LOG OUT``), so that the peak is this analysis's."""
    import time

    from ermtrace import pipeline
    from ermtrace.learningsets import LearningSets

    cpu, start = _cpu_s(), time.perf_counter()
    marks: list[float] = []
    result = pipeline.analyze(
        log, "nbc", n=n, max_objects=None, progress=lambda *_: marks.append(time.perf_counter())
    )
    analysed = time.perf_counter()
    result.write(out, force=True)
    written = time.perf_counter()
    sets = LearningSets.from_observations(pd.read_csv(log).drop(columns="behaviour"))
    slices = []
    for k, s in enumerate(s for s in result.results if s.strategy == "ERM"):
        record = s.merge_record
        assert record is not None
        searched = sum(v >= n for v in sets.upto(s.actions).sizes().values())
        slices.append(
            {
                "actions": s.actions,
                "objects": searched,
                "pairs": record.evaluated,
                "merges": len(record.merges),
                "seconds": marks[k] - (marks[k - 1] if k else start),
            }
        )
    return {
        "slices": slices,
        "analysis_s": analysed - start,
        "write_s": written - analysed,
        "wall_s": written - start,
        "cpu_s": _cpu_s() - cpu,
        "peak_rss_mb": _peak_rss_mb(),
        "report_json_bytes": (out / "report.json").stat().st_size,
        "report_folder_bytes": sum(p.stat().st_size for p in out.iterdir()),
    }


if __name__ == "__main__":
    import json
    import sys

    what, *args = sys.argv[1:]
    if what == "search":
        cost = search_cost(int(args[0]), int(args[1]), args[2])
    else:
        cost = analysis_cost(Path(args[0]), Path(args[1]))
    print(json.dumps(cost))
