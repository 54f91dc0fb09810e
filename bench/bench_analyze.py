"""`ermtrace analyze` against a baseline commit (main before issue 9, ``TAG``, unless
``--baseline=COMMIT`` names another), in one run.

The same simgen 4B8R-s3 log (the 3x robots the documented numbers were measured with;
100 actions, seed 5; 40 with ``--quick``) is analysed by this checkout's ``ermtrace``
and by the baseline's, each as a whole command in its own process (start-up, ingest,
the LEARNING-LOOP replay with all four strategies, report.json, HTML and the atomic
write), for nbc and c45. It prints wall and CPU seconds and the baseline/current
ratios (targets: >= 7x with nbc, >= 15x with c45), and asserts that both wrote the same
learning curves and the same groups for every slice and strategy (and says whether the
whole slice records match).

The baseline is that commit checked out in a git worktree with its own venv; the bench
creates both when they are missing (``git worktree add``, ``python -m venv``, ``pip
install -e``: a few minutes once) and reuses them afterwards. Its folder is
``$ERMTRACE_BASELINE_DIR``, by default ``baseline`` beside this checkout's folder for
``TAG`` and ``baseline-<commit>`` for any other commit. The issue 9 targets are judged
only against ``TAG``; against another commit (e.g. main before a refactor, which must be
"within noise") the bench prints the ratios alone.
Both sides run once untimed first (numba's on-disk cache, file cache), then the
current side is timed three times (best kept) and the baseline once (``--quick``:
once each); against another commit both sides are timed three times, interleaved. Read the ratios; on a shared machine the seconds are noisy.

Run: ``.venv/bin/python -m bench analyze [--quick] [--learner=nbc|c45]
[--baseline=COMMIT]`` (both learners unless one is named).
"""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

#: main before issue 9 (the commit the tag ``bench-baseline`` names; by hash, since a
#: clone does not always bring tags).
TAG = "7bcd7e76f2ebf863cf42ff8ce981844f91775ad5"
LEARNERS = ("nbc", "c45")
TARGETS = {"nbc": 7.0, "c45": 15.0}
USER_TARGETS = {"nbc": 2.0, "c45": 6.0}
REPO = Path(__file__).resolve().parent.parent


def baseline_commit(argv: list[str]) -> str:
    """The commit named by ``--baseline=COMMIT``, else ``TAG``."""
    for arg in argv:
        if arg.startswith("--baseline="):
            return arg.split("=", 1)[1]
    return TAG


def baseline_dir(commit: str) -> Path:
    env = os.environ.get("ERMTRACE_BASELINE_DIR")
    if env:
        return Path(env)
    return REPO.parent / ("baseline" if commit == TAG else f"baseline-{commit[:10]}")


def _run(cmd: list[str], **kw) -> None:
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, **kw)


def ensure_baseline(commit: str = TAG) -> Path:
    """The baseline's ``ermtrace`` executable (worktree and venv made when absent)."""
    want = subprocess.run(
        ["git", "-C", str(REPO), "rev-parse", f"{commit}^{{commit}}"],
        check=True,
        capture_output=True,
        text=True,
    ).stdout.strip()
    folder = baseline_dir(want)
    exe = folder / ".venv" / "bin" / "ermtrace"
    if folder.exists():
        have = subprocess.run(
            ["git", "-C", str(folder), "rev-parse", "HEAD"], capture_output=True, text=True
        ).stdout.strip()
        if have != want:
            raise SystemExit(
                f"{folder} is not a checkout of {want[:10]}; remove it or set ERMTRACE_BASELINE_DIR"
            )
    else:
        print(f"   creating the baseline worktree {folder} ({want[:10]})", flush=True)
        _run(["git", "-C", str(REPO), "worktree", "add", "--detach", str(folder), want])
    if not exe.exists():
        print("   installing the baseline into its own venv (once)", flush=True)
        _run([sys.executable, "-m", "venv", str(folder / ".venv")])
        _run(
            [
                str(folder / ".venv" / "bin" / "python"),
                "-m",
                "pip",
                "install",
                "--quiet",
                "-e",
                str(folder),
            ]
        )
    return exe


def write_log(folder: Path, actions: int) -> Path:
    from simgen.run import simulate
    from simgen.scenarios import builtin
    from simgen.writers import write

    run = simulate(builtin("4B8R-s3"), actions=actions, seed=5)
    return write(run, folder / "4b8r.mcap", "mcap")


def analyze(
    exe: Path, log: Path, learner: str, out: Path, baseline: bool = False
) -> tuple[float, float]:
    """(wall s, CPU s) of one ``ermtrace analyze`` process."""
    env = {**os.environ, "PYTHONHASHSEED": "0"}
    if baseline:
        env.pop("PYTHONPATH", None)  # the baseline runs its own checkout, nothing else
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    _run(
        [str(exe), "analyze", str(log), "--learner", learner, "-o", str(out), "--force", "-q"],
        env=env,
    )
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def compare_reports(a: Path, b: Path) -> tuple[bool, bool]:
    """(same curves and groups, same slice records): asserts the first."""
    ra = json.loads((a / "report.json").read_text())
    rb = json.loads((b / "report.json").read_text())
    assert ra["curves"] == rb["curves"], "learning curves differ from the baseline's"
    key = lambda r: [(s["strategy"], s["actions"], s["groups"]) for s in r["slices"]]  # noqa: E731
    assert key(ra) == key(rb), "groups differ from the baseline's"
    return True, ra["slices"] == rb["slices"]


def main(quick: bool = False) -> None:
    from bench.bench_long import chosen_learners

    learners = chosen_learners(sys.argv[1:])
    exe_new = Path(sys.executable).parent / "ermtrace"
    commit = baseline_commit(sys.argv[1:])
    exe_old = ensure_baseline(commit)
    judged = commit == TAG
    actions = 40 if quick else 100
    repeats = 1 if quick else 3
    with tempfile.TemporaryDirectory(prefix="bench-analyze-") as tmp:
        folder = Path(tmp)
        log = write_log(folder, actions)
        print(
            f"analyze: 4B8R-s3, {actions} actions, seed 5, u = 5, all four strategies, shipped "
            f"test grid ({log.stat().st_size / 1e6:.1f} MB MCAP); baseline = {commit[:10]}",
            flush=True,
        )
        for learner in learners:
            # untimed first runs: numba's on-disk cache, imports, the file cache
            analyze(exe_new, log, learner, folder / f"{learner}-new")
            if not quick:
                analyze(exe_old, log, learner, folder / f"{learner}-old", baseline=True)
            if judged:
                new = min(
                    (
                        analyze(exe_new, log, learner, folder / f"{learner}-new")
                        for _ in range(repeats)
                    ),
                    key=lambda t: t[0],
                )
                old = analyze(exe_old, log, learner, folder / f"{learner}-old", baseline=True)
            else:
                # a within-noise comparison: both sides timed alike, interleaved, best kept
                pairs = [
                    (
                        analyze(exe_new, log, learner, folder / f"{learner}-new"),
                        analyze(exe_old, log, learner, folder / f"{learner}-old", baseline=True),
                    )
                    for _ in range(repeats)
                ]
                new = min((p[0] for p in pairs), key=lambda t: t[0])
                old = min((p[1] for p in pairs), key=lambda t: t[0])
            _, same_records = compare_reports(folder / f"{learner}-new", folder / f"{learner}-old")
            wall, cpu = old[0] / new[0], old[1] / new[1]
            verdict = "meets" if wall >= TARGETS[learner] else "below"
            print(
                f"   {learner}: baseline {old[0]:7.2f} s wall ({old[1]:6.2f} s CPU), "
                f"now {new[0]:6.2f} s wall ({new[1]:5.2f} s CPU)",
                flush=True,
            )
            if judged:
                print(
                    f"        ratio {wall:5.1f}x wall, {cpu:5.1f}x CPU ({verdict} the "
                    f"{TARGETS[learner]:.0f}x target); whole command now {new[0]:.2f} s against "
                    f"the {USER_TARGETS[learner]:.0f} s user target (quiet core)",
                    flush=True,
                )
            else:
                print(f"        ratio {wall:5.2f}x wall, {cpu:5.2f}x CPU", flush=True)
            print(
                f"        curves and groups identical; whole slice records "
                f"{'identical' if same_records else 'differ (p-values/errors in the last bits)'}",
                flush=True,
            )


if __name__ == "__main__":
    main(quick="--quick" in sys.argv)
