"""Sweeps: the LEARNING-LOOP over many repetitions, with mean curves and 95% CIs.

A repetition is either one simgen run (a scenario and a seed) or one log file.
Each repetition is computed by :func:`run_repetition`, a pure function of its task
(a JSON-ready dict), so it gives the same numbers in this process, in a local
worker process (``jobs``) or on a Dask worker (``scheduler``).

Finished repetitions are cached on disk, content-addressed: the file name is the
SHA-256 of the task (parameters, seed or log checksum, and the versions of
ermtrace and simgen), written to a temporary name and renamed, so an interrupted
sweep resumes where it stopped and a changed parameter never reuses a stale result.
Only the calling process writes the cache (a remote Dask worker needs no access
to it).
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ermtrace.errors import InputError

CACHE_FORMAT = 3
"""Bump when the cached result layout or simgen's numbers change (old entries are then
ignored). 2: simgen writes canonical yaws (ermtrace.geometry), which can move a run's
observations by about 1e-12 rad. 3: simgen's learner avoids actions it foresees
would collide (simgen.foresight)."""

LOG_SUFFIXES = (".mcap", ".bag", ".db3", ".csv", ".parquet")


def scenario_from_name(name: str) -> Any:
    """A simgen scenario by name: the paper's (``4B8R``...), ``4B4C``, or any
    ``<boxes>B[<robots>R][<shadows>C]`` mix, with ``-nofs`` for a learner without
    collision foresight (`simgen.scenarios.from_name`)."""
    from simgen.scenarios import PAPER_SCENARIOS, from_name

    scenario = from_name(name)
    if scenario is None:
        raise InputError(
            None,
            f"unknown scenario {name!r}: use {', '.join(PAPER_SCENARIOS)}, 4B4C "
            "or <boxes>B<robots>R<shadows>C such as 3B6R or 4B4C (-nofs: a learner "
            "without collision foresight)",
        )
    return scenario


def _scenario_of(source: Mapping[str, Any]) -> Any:
    """The task's scenario: by name, or from the scenario file's text it carries."""
    text = source.get("scenario_toml")
    if text is None:
        return scenario_from_name(source["scenario"])
    from simgen.scenarios import load_file

    with tempfile.TemporaryDirectory(prefix="ermtrace-scenario-") as tmp:
        # Named after the scenario, which is also the name a file without one gets.
        path = Path(tmp) / f"{source['scenario']}.toml"
        path.write_text(text, encoding="utf-8")
        return load_file(path)


def default_cache_dir() -> Path:
    """``$XDG_CACHE_HOME/ermtrace/sweep`` (``~/.cache/ermtrace/sweep`` by default)."""
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "ermtrace" / "sweep"


@dataclass(frozen=True)
class SweepSpec:
    """What every repetition shares."""

    learner: str
    learner_params: Mapping[str, Any] = field(default_factory=dict)
    u: int = 5
    n: int = 5
    strategies: tuple[str, ...] | None = None  # None: every applicable strategy
    exclude_interrupted: bool = False
    gloo_folds: int | None = None  # ERM's GLOO by K-fold CV (None: exact leave-one-out)
    slices: tuple[int, ...] | None = None  # chosen action counts (None: every u actions)
    # simgen repetitions
    scenario: str | None = None
    scenario_toml: str | None = None  # a scenario file's text (its name is ``scenario``)
    actions: int = 100
    seed: int = 0
    repetitions: int = 0
    # log repetitions
    logs: tuple[str, ...] = ()
    mapping_file: str | None = None

    def parameters(self) -> dict[str, Any]:
        """The analysis parameters as they enter the cache key and the report.

        ``gloo_folds`` and ``slices`` enter only when set, so exact-GLOO keys of
        every-u analyses (and the caches filled before the options existed) stay as
        they were.
        """
        out: dict[str, Any] = {
            "learner": self.learner,
            "learner_params": dict(sorted(self.learner_params.items())),
            "u": self.u,
            "n": self.n,
            "strategies": None if self.strategies is None else list(self.strategies),
            "exclude_interrupted": self.exclude_interrupted,
        }
        if self.gloo_folds is not None:
            out["gloo_folds"] = self.gloo_folds
        if self.slices is not None:
            out["slices"] = list(self.slices)
        return out


def _versions() -> dict[str, str]:
    from importlib.metadata import PackageNotFoundError, version

    out = {}
    for package in ("ermtrace", "numpy", "scikit-learn", "pymunk"):
        try:
            out[package] = version(package)
        except PackageNotFoundError:
            out[package] = "none"
    return out


def tasks(spec: SweepSpec) -> list[dict[str, Any]]:
    """One task per repetition: seeds ``seed, seed+1, ...`` or the given log files."""
    common = {"format": CACHE_FORMAT, "versions": _versions(), **spec.parameters()}
    out: list[dict[str, Any]] = []
    if spec.scenario is not None:
        for r in range(spec.repetitions):
            # A simgen repetition's learner seed is its run seed: the same seed is
            # the same computation, whatever its position in the sweep.
            source = {
                "kind": "simgen",
                "scenario": spec.scenario,
                "seed": spec.seed + r,
                "actions": spec.actions,
            }
            if spec.scenario_toml is not None:
                source["scenario_toml"] = spec.scenario_toml  # content, so workers need no file
            out.append({**common, "repetition": r, "learner_seed": spec.seed + r, "source": source})
    else:
        from ermtrace.files import sha256_file

        mapping_sha = sha256_file(Path(spec.mapping_file))[0] if spec.mapping_file else None
        for r, log in enumerate(spec.logs):
            digest, size = sha256_file(Path(log))
            out.append(
                {
                    **common,
                    "repetition": r,
                    "learner_seed": spec.seed,
                    "source": {
                        "kind": "log",
                        "path": str(log),
                        "sha256": digest,
                        "size_bytes": size,
                        "mapping": spec.mapping_file,
                        "mapping_sha256": mapping_sha,
                    },
                }
            )
    return out


def task_key(task: Mapping[str, Any]) -> str:
    """Content address of a task: SHA-256 of its canonical JSON.

    The repetition index and a log's path are left out: the same seed or the same
    file content with the same parameters is the same computation.
    """
    source = dict(task["source"])
    source.pop("path", None)
    source.pop("mapping", None)
    body = {k: v for k, v in task.items() if k not in ("repetition", "source")}
    body["source"] = source
    text = json.dumps(body, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def logs_in(folder: Path) -> list[str]:
    """The supported logs directly inside ``folder`` (and ROS 2 bag folders), sorted.

    Sidecars (``run.testgrid.parquet``, ``run.poses.parquet``, ... beside ``run.bag``
    or ``run.parquet``) belong to their log and are not repetitions of their own.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise InputError(folder, "not a folder of logs")
    entries = sorted(folder.iterdir())
    stems = {
        e.name[: -len(e.suffix)]
        for e in entries
        if e.is_file() and e.suffix.lower() in LOG_SUFFIXES
    }
    found = []
    for entry in entries:
        if entry.name.startswith("."):
            continue
        head, dot, _ = entry.name[: -len(entry.suffix) or None].rpartition(".")
        if entry.is_file() and dot and head in stems:
            continue  # a sidecar of the log named ``head``
        is_log_file = entry.is_file() and entry.suffix.lower() in LOG_SUFFIXES
        is_bag_folder = entry.is_dir() and (entry / "metadata.yaml").exists()
        if is_log_file or is_bag_folder:
            found.append(str(entry))
    if not found:
        raise InputError(folder, f"no logs ({', '.join(LOG_SUFFIXES)} or ROS 2 bag folders)")
    return found


# --------------------------------------------------------------------------- cache


class Cache:
    """Finished repetitions on disk, one JSON file per task key."""

    def __init__(self, root: Path | None) -> None:
        self.root = None if root is None else Path(root)

    def path(self, key: str) -> Path:
        assert self.root is not None
        return self.root / key[:2] / f"{key}.json"

    def get(self, key: str) -> dict[str, Any] | None:
        if self.root is None:
            return None
        try:
            data = json.loads(self.path(key).read_text("utf-8"))
        except (OSError, ValueError):
            return None  # missing, or unreadable: recompute
        return data if data.get("key") == key else None

    def put(self, key: str, value: Mapping[str, Any]) -> None:
        if self.root is None:
            return
        from ermtrace.files import write_text

        write_text(self.path(key), json.dumps({**value, "key": key}, sort_keys=True), parents=True)


# --------------------------------------------------------------------------- one repetition


def run_repetition(task: Mapping[str, Any]) -> dict[str, Any]:
    """Compute one repetition: its runs rows and each strategy's final groups.

    Runs wherever it is called (a local worker, a Dask worker); the learner is built
    here from its name and parameters so nothing unpicklable crosses processes.
    """
    from ermtrace import analysis, evaluation

    source = task["source"]
    if source["kind"] == "simgen":
        from simgen.run import simulate

        run = simulate(
            _scenario_of(source),
            actions=int(source["actions"]),
            seed=int(source["seed"]),
            pose_rate_hz=None,
            testgrid=True,
        )
        behaviours = dict(run.metadata.get("behaviours") or {}) or None
        sets = analysis.learning_sets(
            run.observations, behaviours, task["exclude_interrupted"], None
        )
        ev = evaluation.shipped(run.testgrid, f"simgen {source['scenario']} seed {source['seed']}")
    else:
        from ermtrace.ingest import build_mapping, load

        mapping = build_mapping(source.get("mapping"))
        ingested = load(source["path"], mapping)
        sets = analysis.learning_sets(
            ingested.observations, ingested.behaviours, task["exclude_interrupted"], source["path"]
        )
        ev = (
            evaluation.shipped(ingested.test_set, source["path"])
            if ingested.test_set is not None
            else evaluation.prequential(task["u"])
        )
    result = analysis.analyse(
        sets,
        learner=task["learner"],
        learner_params=task["learner_params"],
        strategies=task["strategies"],
        u=task["u"],
        n=task["n"],
        evaluation=ev,
        repetition=int(task["repetition"]),
        seed=int(task.get("learner_seed", 0)),
        gloo_folds=task.get("gloo_folds"),
        slices=task.get("slices"),
    )
    final: dict[str, list[list[str]]] = {}
    purity: dict[str, float | None] = {}
    for s in result.slices:
        if s.strategy not in final or s.actions >= result.last_actions:
            final[s.strategy] = s.groups
            purity[s.strategy] = s.purity
    return {
        "format": CACHE_FORMAT,
        "rows": [{k: r[k] for k in ("strategy", "actions", "ca")} for r in result.runs],
        "final_groups": final,
        "final_purity": purity,
        "strategies": result.strategies,
        "evaluation": ev.source,
    }


# --------------------------------------------------------------------------- executors


Runner = Callable[[Sequence[dict[str, Any]]], Iterator[tuple[dict[str, Any], dict[str, Any]]]]


def local_runner(jobs: int) -> Runner:
    """Run tasks in this process (jobs == 1) or in ``jobs`` worker processes (joblib/loky)."""

    def run(todo: Sequence[dict[str, Any]]) -> Iterator[tuple[dict[str, Any], dict[str, Any]]]:
        if jobs <= 1 or len(todo) <= 1:
            for task in todo:
                yield task, run_repetition(task)
            return
        from joblib import Parallel, delayed

        parallel = Parallel(n_jobs=jobs, return_as="generator_unordered")
        yield from parallel(delayed(_with_task)(task) for task in todo)

    return run


def _with_task(task: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    return task, run_repetition(task)


def _distributed() -> tuple[Any, Any]:
    """Dask's client and ``as_completed``, or an InputError saying which extra to install."""
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise InputError(
            None,
            "--scheduler needs Dask distributed, an optional extra: "
            "pip install 'ermtrace[cluster]'",
        ) from None
    return Client, as_completed


def dask_runner(address: str) -> Runner:
    """Run tasks on the Dask cluster whose scheduler is at ``address`` (the ``cluster``
    extra: Dask is imported only here)."""
    _distributed()  # fail before any work when it is not installed

    def run(todo: Sequence[dict[str, Any]]) -> Iterator[tuple[dict[str, Any], dict[str, Any]]]:
        Client, as_completed = _distributed()
        try:
            client = Client(address, timeout=30, set_as_default=False)
        except (OSError, TimeoutError) as exc:
            raise InputError(None, f"cannot reach Dask scheduler {address}: {exc}") from None
        try:
            # The repetition is in the Dask key too: two identical logs in one folder are
            # two repetitions, not one task.
            futures = [
                client.submit(
                    _with_task,
                    task,
                    pure=False,
                    key=f"ermtrace-rep{task['repetition']}-{task_key(task)}",
                )
                for task in todo
            ]
            for future in as_completed(futures, loop=client.loop):
                yield future.result()
        finally:
            client.close()

    return run


# --------------------------------------------------------------------------- the sweep


@dataclass
class SweepOutcome:
    """All repetitions of a sweep, in repetition order."""

    tasks: list[dict[str, Any]]
    results: list[dict[str, Any]]
    computed: int  # repetitions computed in this call (the rest came from the cache)

    def runs_rows(self) -> list[dict[str, Any]]:
        return [
            {"repetition": int(task["repetition"]), **row}
            for task, result in zip(self.tasks, self.results, strict=True)
            for row in result["rows"]
        ]


def run_sweep(
    spec: SweepSpec,
    cache_dir: Path | None,
    jobs: int = 1,
    scheduler: str | None = None,
    progress: bool = True,
    on_result: Callable[[int, dict[str, Any]], None] | None = None,
) -> SweepOutcome:
    """Run (or resume) a sweep; ``on_result(done, result)`` is called as each finishes."""
    todo_all = tasks(spec)
    if not todo_all:
        raise InputError(None, "a sweep needs at least one repetition")
    cache = Cache(cache_dir)
    results: dict[int, dict[str, Any]] = {}
    pending = []
    for task in todo_all:
        hit = cache.get(task_key(task))
        if hit is not None:
            results[int(task["repetition"])] = hit
        else:
            pending.append(task)
    runner = dask_runner(scheduler) if scheduler else local_runner(jobs)
    computed = 0
    with _progress(progress, len(todo_all), len(results)) as advance:
        for task, result in runner(pending):
            key = task_key(task)
            cache.put(key, result)
            results[int(task["repetition"])] = result
            computed += 1
            advance()
            if on_result is not None:
                on_result(computed, result)
    ordered = [results[int(t["repetition"])] for t in todo_all]
    return SweepOutcome(todo_all, ordered, computed)


class _progress:
    """A rich progress bar with an ETA on stderr (a no-op when disabled)."""

    def __init__(self, enabled: bool, total: int, done: int) -> None:
        self.enabled, self.total, self.done = enabled, total, done
        self._bar: Any = None

    def __enter__(self) -> Callable[[], None]:
        if not self.enabled:
            return lambda: None
        from rich.console import Console
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )

        console = Console(stderr=True)
        if not console.is_terminal:  # no bar in logs and pipes
            return lambda: None
        self._bar = Progress(
            TextColumn("repetitions"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("elapsed"),
            TimeElapsedColumn(),
            TextColumn("left"),
            TimeRemainingColumn(),
            console=console,
        )
        self._bar.start()
        task = self._bar.add_task("sweep", total=self.total, completed=self.done)
        return lambda: self._bar.advance(task)

    def __exit__(self, *exc: object) -> None:
        if self._bar is not None:
            self._bar.stop()
