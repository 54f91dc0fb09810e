"""One whole analysis for ``bench/bench_objects.py``, run as a script in a fresh process.

``python bench/_objects_run.py LOG OUT JOBS MAX_OBJECTS [SCHEDULER]`` runs
``ermtrace.analyze(LOG, "nbc", jobs=JOBS, max_objects=MAX_OBJECTS)`` (on the Dask
cluster at SCHEDULER when given; with ``pair_table=$ERMTRACE_BENCH_PAIR_TABLE`` when
that is set), writes the report folder to OUT and prints one JSON
line: wall and CPU seconds (analysis, write), this process's peak RSS and the peak of
the sum over it, its worker processes and ``$ERMTRACE_BENCH_WATCH``'s and their
descendants (and their CPU seconds, the watched ones' from the start of the run:
worker processes are not waited for, so ``RUSAGE_CHILDREN`` misses them), the report
folder's size, and digests of the groups, the learning curves and every ERM record
(its ``to_dict()``), a digest of every evaluated pair's numbers in one form for both
versions (``pairs_digest``: from the records' evaluations before issue 23, from
``pairs.parquet`` after), plus the groups and curves themselves.

Self-contained on purpose (it imports only ``ermtrace``, nothing from ``bench``): run as
a script, its own folder is first on ``sys.path`` and ``ermtrace`` comes from
``PYTHONPATH``, so the same file measures this checkout and a baseline's.
"""

from __future__ import annotations

import hashlib
import json
import os
import resource
import sys
import time
from pathlib import Path
from typing import Any


def _cpu_s() -> float:
    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def _digest(data: Any) -> str:
    text = json.dumps(data, sort_keys=True, allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()


def _folder_bytes(folder: Path) -> int:
    return sum(p.stat().st_size for p in folder.rglob("*") if p.is_file())


class TreeMemory:
    """The largest sum of resident memory over this process, its descendants (worker
    processes) and the processes named in ``$ERMTRACE_BENCH_WATCH`` (Dask workers, comma
    separated pids), sampled every 0.2 s in a thread until :meth:`stop`: the sum of RSS
    (which counts the pages of shared libraries once per process: numpy, pandas, numba
    and LLVM are about 200 MB of each) and the sum of PSS (each shared page split among
    the processes that map it: what the tree occupies)."""

    def __init__(self) -> None:
        import os
        import threading

        import psutil

        self.peak = 0
        self.peak_pss = 0
        self._cpu: dict[int, float] = {}
        self._me = psutil.Process()
        watch = os.environ.get("ERMTRACE_BENCH_WATCH", "")
        self._others = [psutil.Process(int(p)) for p in watch.split(",") if p]
        # a `dask worker` is a nanny whose child does the work: count the children, and
        # only the CPU they spend from now on (not their start-up before this run)
        self._before = {p.pid: sum(p.cpu_times()[:2]) for p in self._watched()}
        self._done = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _watched(self) -> list[Any]:
        """The watched processes and their descendants, as they are now."""
        import contextlib

        import psutil

        found = []
        for p in self._others:
            with contextlib.suppress(psutil.Error):
                found += [p, *p.children(recursive=True)]
        return found

    def _sample(self) -> tuple[int, int]:
        import psutil

        total = shared = 0
        for p in [self._me, *self._me.children(recursive=True), *self._watched()]:
            try:
                memory = p.memory_full_info()
                total += memory.rss
                shared += memory.pss
                times = p.cpu_times()
                self._cpu[p.pid] = times.user + times.system - self._before.get(p.pid, 0.0)
            except psutil.Error:
                pass
        return total, shared

    def _run(self) -> None:
        while not self._done.is_set():
            rss, pss = self._sample()
            self.peak = max(self.peak, rss)
            self.peak_pss = max(self.peak_pss, pss)
            self._done.wait(0.2)

    def stop(self) -> tuple[float, float, float]:
        """The peaks of the RSS sum and of the PSS sum in MB, and the CPU seconds of every
        process seen (as last sampled)."""
        self._done.set()
        self._thread.join()
        self._sample()
        return self.peak / 2**20, self.peak_pss / 2**20, sum(self._cpu.values())


_KEYS = ("i,i", "i,j", "i,M", "j,i", "j,j", "j,M", "M,i", "M,j", "M,M")


def _number(v: Any) -> float | None:
    """A number as both versions' reports write it: None for null, NaN and infinities."""
    import math

    return None if v is None or not math.isfinite(float(v)) else float(v)


def _pair_row(actions: int, e: dict[str, Any]) -> list[Any]:
    """One evaluated pair of a record's ``evaluations`` (before issue 23), canonically."""
    errors = e["errors"]
    return [
        int(actions),
        *e["pair"],
        *e["sizes"],
        *(_number(e[k]) for k in ("er", "p_i", "p_j")),
        *(_number(errors.get(k)) for k in _KEYS),
        bool(e["passed"]),
        e["failed"],
    ]


def _table_row(row: Any) -> list[Any]:
    """The same from a row of ``Analysis.pairs`` (pairs.parquet, after issue 23)."""
    errors = [getattr(row, "e_" + k.replace(",", "_")) for k in _KEYS]
    failed = row.failed if isinstance(row.failed, str) else None
    return [
        int(row.actions),
        row.object_i,
        row.object_j,
        int(row.size_i),
        int(row.size_j),
        *(_number(v) for v in (row.er, row.p_i, row.p_j)),
        *(_number(v) for v in errors),
        bool(row.passed),
        failed,
    ]


def main(log: Path, out: Path, jobs: int, max_objects: int, scheduler: str | None) -> None:
    import ermtrace

    options: dict[str, Any] = {"jobs": jobs, "max_objects": max_objects}
    if scheduler:
        options["scheduler"] = scheduler
    if os.environ.get("ERMTRACE_BENCH_PAIR_TABLE"):  # pairs.parquet's form (after issue 23)
        options["pair_table"] = os.environ["ERMTRACE_BENCH_PAIR_TABLE"]
    memory = TreeMemory()
    cpu, start = _cpu_s(), time.perf_counter()
    result = ermtrace.analyze(log, "nbc", **options)
    analysed = time.perf_counter()
    result.write(out, force=True)
    written = time.perf_counter()
    cpu = _cpu_s() - cpu
    tree, tree_pss, tree_cpu = memory.stop()
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    groups = [[s.strategy, s.actions, s.groups] for s in result.results]
    curves = json.loads(result.curves.to_json(orient="records", double_precision=15))
    # one slice's record at a time: all of them at once would be gigabytes at 300 objects
    records, pairs = hashlib.sha256(), 0
    table = hashlib.sha256()  # every pair's numbers, in one form for both versions
    for s in result.results:
        if s.strategy == "ERM" and s.record is not None:
            record = s.record.to_dict()
            records.update(_digest(record).encode())
            if "evaluations" in record:  # before issue 23: the record lists every pair
                pairs += len(record["evaluations"])
                for e in record["evaluations"]:
                    table.update(_digest(_pair_row(s.actions, e)).encode())
    if hasattr(result, "pairs"):  # after: every pair in pairs.parquet
        frame = result.pairs
        pairs = len(frame)
        frame = frame[frame["strategy"] == "ERM"]
        for row in frame.itertuples(index=False):
            table.update(_digest(_table_row(row)).encode())
    answer = {
        "version": ermtrace.__version__,
        "analysis_s": analysed - start,
        "write_s": written - analysed,
        "wall_s": written - start,
        "cpu_s": cpu,
        "tree_cpu_s": tree_cpu,
        "peak_rss_mb": peak,
        "tree_rss_mb": tree,
        "tree_pss_mb": tree_pss,
        "report_bytes": _folder_bytes(out),
        "pairs": pairs,
        "groups_digest": _digest(groups),
        "curves_digest": _digest(curves),
        "records_digest": records.hexdigest(),
        "pairs_digest": table.hexdigest(),
        "groups": groups,
        "curves": curves,
    }
    print(json.dumps(answer))


if __name__ == "__main__":
    args = sys.argv[1:]
    main(
        Path(args[0]),
        Path(args[1]),
        int(args[2]),
        int(args[3]),
        args[4] if len(args) > 4 and args[4] else None,
    )
