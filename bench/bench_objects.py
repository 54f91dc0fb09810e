"""One analysis of hundreds of objects: ERM's pair search batched and spread over workers,
against main before issue 23 (``e73fe68`` unless ``--baseline=COMMIT``), in one run.

The log is ``bench/_scale.py``'s (300 objects x 100 actions, seed 0; ``--quick``: 120 x
40), analysed with nbc, every slice of u = 5, the paper's four strategies, the report
written, each analysis in a fresh process (``bench/_objects_run.py``: wall and CPU time,
peak memory summed over the process, its workers and the Dask workers, report size,
digests of groups, curves and every ERM record):

1. this checkout, ``--jobs 2`` (each slice's pair search on two worker processes),
   ``--pair-table compact`` (the folder the 50 MB goal is about; 2 and 3 write the
   default full form, so both sizes are measured; with ``--jobs2-only``, the full form);
2. this checkout on a local Dask cluster (a ``dask scheduler`` and two ``dask worker``
   processes on localhost, started here), ``--scheduler``;
3. this checkout, ``--jobs 1`` (one process);
4. the baseline, ``--jobs 2`` (its slices on two processes). It takes about 20 minutes, so
   it runs once: its answer is kept in ``$ERMTRACE_BENCH_CACHE`` (default
   ``/tmp/ermtrace-bench``) under the commit and log, and reused by later runs.

It prints the ratios (goal: >= 4x wall against the baseline, peak <= 1 GB) and asserts
that groups, curves and every ERM record are identical in 1-3 (every pair too in 2 and
3, which store them exactly) and that groups and curves equal the baseline's. ``--large`` then analyses 1,000 objects x 50 actions with
``--jobs 2`` (time and memory for docs/engine.md). Long runs: start it under ``nice -n
10`` in the background. The baseline runs from its git worktree
(``$ERMTRACE_BASELINE_DIR`` or ``baseline-<commit>`` beside this checkout, made when
missing) with this interpreter and ``PYTHONPATH`` set to it.

Run: ``.venv/bin/python -m bench objects [--quick] [--size=KxA] [--jobs2-only]
[--fresh-baseline] [--large] [--baseline=COMMIT] [--wait-baseline] [--dask-only]``:
``--dask-only`` measures 1 (in the full form) and 2 only, with no baseline; ``--size=120x100``
another log of ``bench/_scale.py`` (K objects x A actions); ``--jobs2-only`` measures
1 and 4 only (this checkout's Dask and ``--jobs 1`` runs skipped, as when comparing
steps of a change); ``--fresh-baseline`` measures the baseline in this run even when
an earlier answer is kept (and keeps the new one); ``--wait-baseline`` waits for the
baseline's cached answer, which another process is measuring, instead of running it.
"""

from __future__ import annotations

import json
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parent.parent
MAIN_BEFORE = "e73fe68"
RUNNER = REPO / "bench" / "_objects_run.py"
GOAL_RATIO = 4.0
GOAL_PEAK_MB = 1024.0
GOAL_REPORT_MB = 50.0


def _arg(argv: list[str], name: str, default: str) -> str:
    for a in argv:
        if a.startswith(f"--{name}="):
            return a.split("=", 1)[1]
    return default


def baseline_checkout(commit: str) -> Path:
    """The baseline's git worktree (made when missing)."""
    full = subprocess.run(
        ["git", "-C", str(REPO), "rev-parse", f"{commit}^{{commit}}"],
        check=True,
        capture_output=True,
        text=True,
    ).stdout.strip()
    folder = Path(os.environ.get("ERMTRACE_BASELINE_DIR") or REPO.parent / f"baseline-{full[:10]}")
    if not folder.exists():
        subprocess.run(
            ["git", "-C", str(REPO), "worktree", "add", "--detach", str(folder), full],
            check=True,
            stdout=subprocess.DEVNULL,
        )
    return folder


def run(
    code: Path,
    log: Path,
    out: Path,
    jobs: int,
    max_objects: int,
    scheduler: str = "",
    watch: str = "",
    pair_table: str = "",
) -> dict[str, Any]:
    """One analysis in a fresh process with ``code`` first on ``PYTHONPATH`` (and
    pairs.parquet in the form ``pair_table``, when given)."""
    env = {**os.environ, "PYTHONPATH": str(code), "PYTHONHASHSEED": "0"}
    env["ERMTRACE_BENCH_WATCH"] = watch
    env["ERMTRACE_BENCH_PAIR_TABLE"] = pair_table
    done = subprocess.run(
        [sys.executable, str(RUNNER), str(log), str(out), str(jobs), str(max_objects), scheduler],
        capture_output=True,
        text=True,
        env=env,
    )
    if done.returncode:
        raise RuntimeError(f"analysis of {log.name} failed:\n{done.stderr[-3000:]}")
    shutil.rmtree(out, ignore_errors=True)
    answer: dict[str, Any] = json.loads(done.stdout.splitlines()[-1])
    answer["load_after"] = list(os.getloadavg())  # the machine's share is not ours alone
    return answer


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class DaskCluster:
    """A ``dask scheduler`` and two ``dask worker`` processes (one thread each) on localhost."""

    def __init__(self, workers: int = 2) -> None:
        port = _free_port()
        self.address = f"tcp://127.0.0.1:{port}"
        env = {**os.environ, "PYTHONPATH": str(REPO)}
        dask = str(Path(sys.executable).parent / "dask")
        self.procs = [
            subprocess.Popen(
                [dask, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
                env=env,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )
        ]
        time.sleep(3)
        for _ in range(workers):
            self.procs.append(
                subprocess.Popen(
                    [dask, "worker", self.address, "--nthreads", "1", "--no-dashboard"],
                    env=env,
                    stdout=subprocess.DEVNULL,
                    stderr=subprocess.DEVNULL,
                )
            )
        from distributed import Client

        with Client(self.address, timeout=60) as client:
            client.wait_for_workers(workers, timeout=120)

    @property
    def pids(self) -> str:
        return ",".join(str(p.pid) for p in self.procs)

    def close(self) -> None:
        for p in reversed(self.procs):
            p.terminate()
        for p in self.procs:
            p.wait(timeout=60)


def _line(name: str, r: dict[str, Any]) -> str:
    pss = f"{r['tree_pss_mb']:.0f}" if "tree_pss_mb" in r else "?"
    return (
        f"   {name:<26} {r['wall_s']:7.0f} s wall  {r['tree_cpu_s']:6.0f} s CPU  "
        f"peak {r['tree_rss_mb']:6.0f} MB RSS, {pss} MB PSS (main process {r['peak_rss_mb']:5.0f})  "
        f"report {r['report_bytes'] / 1e6:7.1f} MB  {r['pairs']:,} pairs"
        + (f"  (load {'/'.join(f'{x:.1f}' for x in r['load_after'])})" if "load_after" in r else "")
    )


def baseline_answer(
    commit: str, log: Path, tag: str, tmp: Path, k: int, wait: bool = False, fresh: bool = False
) -> dict[str, Any]:
    """The baseline's ``--jobs 2`` analysis: from the cache, or run once and kept
    (``wait``: wait for the cache instead, another process being at it; ``fresh``:
    run it even when kept)."""
    cache = Path(os.environ.get("ERMTRACE_BENCH_CACHE", "/tmp/ermtrace-bench"))
    kept = cache / f"objects-{commit[:10]}-{tag}-jobs2.json"
    if wait and not kept.exists():
        # another process is measuring the baseline: one at a time on a shared machine
        print(f"   baseline: waiting for {kept}", flush=True)
        while not kept.exists():
            time.sleep(30)
    if kept.exists() and not fresh:
        print(f"   baseline: measured earlier, {kept}", flush=True)
        answer: dict[str, Any] = json.loads(kept.read_text())
        return answer
    from bench._scale import write_csv

    folder = baseline_checkout(commit)
    run(folder, write_csv(tmp / "warm.csv", 20, 20), tmp / "warm", 2, k)  # numba's cache
    answer = run(folder, log, tmp / "base", 2, k)
    cache.mkdir(parents=True, exist_ok=True)
    kept.write_text(json.dumps(answer))
    return answer


def on_local_dask(log: Path, tmp: Path, k: int) -> dict[str, Any]:
    """This checkout's analysis on a local Dask cluster of two workers, started for it."""
    cluster = DaskCluster(2)
    try:
        on_dask = run(REPO, log, tmp / "dask", 1, k, cluster.address, cluster.pids)
    finally:
        cluster.close()
    print(_line("this checkout, Dask (2)", on_dask), flush=True)
    return on_dask


def dask_only(log: Path, tmp: Path, k: int) -> None:
    """``--dask-only``: this checkout on the local Dask cluster against ``--jobs 2``
    (both writing every number exactly), every record and pair asserted identical."""
    two = run(REPO, log, tmp / "two", 2, k)
    print(_line("this checkout, --jobs 2", two), flush=True)
    on_dask = on_local_dask(log, tmp, k)
    for what in ("groups", "curves", "records", "pairs"):
        assert on_dask[f"{what}_digest"] == two[f"{what}_digest"], f"Dask: {what} differ"
    print("   Dask and --jobs 2: groups, curves, every ERM record and every pair identical")


def main(quick: bool = False) -> None:
    from bench._scale import write_csv

    argv = sys.argv[1:]
    commit = _arg(argv, "baseline", MAIN_BEFORE)
    k, actions = (120, 40) if quick else (300, 100)
    size = _arg(argv, "size", "")
    if size:
        k, actions = (int(x) for x in size.lower().split("x"))
    tag = f"{k}x{actions}"
    with tempfile.TemporaryDirectory(prefix="bench-objects-") as tmp_name:
        tmp = Path(tmp_name)
        log = write_csv(tmp / f"s{tag}.csv", k, actions)
        print(
            f"objects: bench/_scale.py log, {k} objects x {actions} actions (seed 0), nbc, "
            f"u = 5, four strategies, report written; baseline {commit}",
            flush=True,
        )
        warm = write_csv(tmp / "warm.csv", 20, 20)
        run(REPO, warm, tmp / "warm", 2, k)  # numba's on-disk cache for this checkout
        jobs2_only = "--jobs2-only" in argv
        if "--dask-only" in argv:
            dask_only(log, tmp, k)
            return
        form = "" if jobs2_only else "compact"  # --jobs2-only: its pairs compared exactly
        two = run(REPO, log, tmp / "two", 2, k, pair_table=form)
        print(_line(f"this checkout, --jobs 2{' --pair-table compact' if form else ''}", two))
        exact = two  # the run whose pairs.parquet holds every number exactly
        if not jobs2_only:
            on_dask = on_local_dask(log, tmp, k)
            one = run(REPO, log, tmp / "one", 1, k)
            print(_line("this checkout, --jobs 1", one), flush=True)
            for name, r in (("Dask", on_dask), ("--jobs 2", two)):
                for what in ("groups", "curves", "records"):
                    assert r[f"{what}_digest"] == one[f"{what}_digest"], f"{name}: {what} differ"
            assert on_dask["pairs_digest"] == one["pairs_digest"], "Dask: pairs differ"
            print("   --jobs 2, Dask and --jobs 1: groups, curves and every ERM record identical")
            exact = one
        base = baseline_answer(
            commit,
            log,
            tag,
            tmp,
            k,
            wait="--wait-baseline" in argv,
            fresh="--fresh-baseline" in argv,
        )
        print(_line(f"baseline {commit[:10]}, --jobs 2", base), flush=True)
        assert base["groups_digest"] == two["groups_digest"], "groups differ from the baseline's"
        assert base["curves_digest"] == two["curves_digest"], "curves differ from the baseline's"
        same = {True: "identical", False: "differ"}.get(
            base.get("pairs_digest") == exact["pairs_digest"] if "pairs_digest" in base else None,
            "not compared (the cached baseline answer has no pairs digest)",
        )
        ratio = base["wall_s"] / two["wall_s"]
        cpu = base["tree_cpu_s"] / two["tree_cpu_s"]
        print(
            f"   ratio {ratio:.2f}x wall, {cpu:.2f}x CPU (goal >= {GOAL_RATIO:.0f}x: "
            f"{'met' if ratio >= GOAL_RATIO else 'not met'}); peak {two['tree_rss_mb']:.0f} MB RSS, "
            f"{two['tree_pss_mb']:.0f} MB PSS (goal <= {GOAL_PEAK_MB:.0f} MB: RSS "
            f"{'met' if two['tree_rss_mb'] <= GOAL_PEAK_MB else 'not met'}, PSS "
            f"{'met' if two['tree_pss_mb'] <= GOAL_PEAK_MB else 'not met'}); report folder "
            f"{two['report_bytes'] / 1e6:.1f} MB{' with --pair-table compact' if form else ''} "
            f"(goal <= {GOAL_REPORT_MB:.0f} MB: "
            f"{'met' if two['report_bytes'] / 1e6 <= GOAL_REPORT_MB else 'not met'}; "
            f"{exact['report_bytes'] / 1e6:.1f} MB in the default full form, every number exact); "
            f"groups and curves identical to the baseline's, every pair's numbers {same}",
            flush=True,
        )
        if "--large" in argv:
            big = write_csv(tmp / "s1000x50.csv", 1000, 50)
            large = run(REPO, big, tmp / "large", 2, 1000)
            print(_line("1,000 x 50, --jobs 2", large), flush=True)


if __name__ == "__main__":
    main(quick="--quick" in sys.argv)
