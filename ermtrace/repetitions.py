"""Sweeps: the LEARNING-LOOP over many repetitions, with mean curves and 95% CIs.

A repetition is either one simgen run (a scenario and a seed) or one log file.
Each repetition is computed by :func:`run_repetition`, a pure function of its
:class:`Task` (an :class:`~ermtrace.config.AnalysisConfig` and a source, plain
picklable data), so it gives the same numbers in this process, in a local worker
process (``jobs``) or on a Dask worker (``scheduler``).

Finished repetitions are cached on disk, content-addressed: the file name is the
SHA-256 of the task (parameters, seed or log checksum, the versions of ermtrace
and the numeric libraries, and a digest of ermtrace's and simgen's source files),
written to a temporary name and renamed, so an interrupted sweep resumes where it
stopped and a changed parameter or changed code never reuses a stale result.
Only the calling process writes the cache (a remote Dask worker needs no access
to it).
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import tempfile
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from ermtrace.config import AnalysisConfig
from ermtrace.engine.search import dask_client, distributed
from ermtrace.errors import InputError

CACHE_FORMAT = 4
"""Bump when the cached result layout or simgen's numbers change (old entries are then
ignored). 2: simgen writes canonical yaws (ermtrace.geometry), which can move a run's
observations by about 1e-12 rad. 3: simgen's learner avoids actions it foresees
would collide (simgen.foresight). 4: the mobile robots of a named world move at 12x
the learner's speeds (3x is ``4B4R-s3``), so a cached ``4B4R`` is another world."""

LOG_SUFFIXES = (".mcap", ".bag", ".db3", ".csv", ".parquet")


def scenario_from_name(name: str, robot_speed: float | None = None) -> Any:
    """A simgen scenario by name: the paper's (``4B8R``...), ``4B4C``, or any
    ``<boxes>B[<robots>R][<shadows>C]`` mix, with ``-s<N>`` (or `robot_speed`) for
    mobile robots at N times the learner's speeds and ``-nofs`` for a learner without
    collision foresight (`simgen.scenarios.from_name`)."""
    from simgen.scenarios import PAPER_SCENARIOS, from_name

    scenario = from_name(name, robot_speed)
    if scenario is None:
        raise InputError(
            None,
            f"unknown scenario {name!r}: use {', '.join(PAPER_SCENARIOS)}, 4B4C "
            "or <boxes>B<robots>R<shadows>C such as 3B6R or 4B4C (-s<N>: mobile robots "
            "at N x the learner's speeds, 4B4R-s3; -nofs: a learner without collision "
            "foresight)",
        )
    return scenario


def with_robot_speed(
    scenario: str | None, robot_speed: float | None, scenario_file: Any = None
) -> str | None:
    """`scenario`'s name with its mobile robots at `robot_speed` times the learner's
    speeds (``4B4R`` and 3: ``4B4R-s3``; ``--robot-speed``); unchanged without a speed."""
    if robot_speed is None:
        return scenario
    if scenario is None:
        raise InputError(
            scenario_file,
            "--robot-speed applies to --scenario only; a scenario file gives each robot "
            "group its own speed",
        )
    name: str = scenario_from_name(scenario, robot_speed).name
    return name


def _scenario_of(source: SimgenSource) -> Any:
    """The task's scenario: by name, or from the scenario file's text it carries."""
    text = source.scenario_toml
    if text is None:
        return scenario_from_name(source.scenario)
    from simgen.scenarios import load_file

    with tempfile.TemporaryDirectory(prefix="ermtrace-scenario-") as tmp:
        # Named after the scenario, which is also the name a file without one gets.
        path = Path(tmp) / f"{source.scenario}.toml"
        path.write_text(text, encoding="utf-8")
        return load_file(path)


def default_cache_dir() -> Path:
    """``$XDG_CACHE_HOME/ermtrace/sweep`` (``~/.cache/ermtrace/sweep`` by default)."""
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "ermtrace" / "sweep"


@dataclass(frozen=True)
class SweepSpec:
    """What every repetition shares: the analysis options and where the runs come from."""

    config: AnalysisConfig = field(default_factory=AnalysisConfig)
    """The analysis options; ``config.seed`` is the first simgen seed (and the learner
    seed of log repetitions), ``config.jobs`` the sweep's worker processes."""
    # simgen repetitions
    scenario: str | None = None
    scenario_toml: str | None = None  # a scenario file's text (its name is ``scenario``)
    actions: int = 100
    repetitions: int = 0
    # log repetitions
    logs: tuple[str, ...] = ()
    mapping_file: str | None = None


@dataclass(frozen=True)
class SimgenSource:
    """A repetition that is one simgen run."""

    scenario: str
    seed: int
    actions: int
    scenario_toml: str | None = None  # the scenario file's text, so workers need no file

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "kind": "simgen",
            "scenario": self.scenario,
            "seed": self.seed,
            "actions": self.actions,
        }
        if self.scenario_toml is not None:
            out["scenario_toml"] = self.scenario_toml
        return out


@dataclass(frozen=True)
class LogSource:
    """A repetition that is one log file (identified by its content)."""

    path: str
    sha256: str
    size_bytes: int
    mapping: str | None = None
    mapping_sha256: str | None = None

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "log", **asdict(self)}


@dataclass(frozen=True)
class Task:
    """One repetition: its analysis options and its source. ``config.seed`` is the
    learner seed; ``config.jobs`` is 1 (the sweep's workers run the repetitions)."""

    repetition: int
    config: AnalysisConfig
    source: SimgenSource | LogSource
    versions: Mapping[str, str] = field(default_factory=dict)
    format: int = CACHE_FORMAT

    def to_dict(self) -> dict[str, Any]:
        """The task as JSON data (what its cache key hashes, with the repetition)."""
        return {
            "format": self.format,
            "versions": dict(self.versions),
            **self.config.task_parameters(),
            "repetition": self.repetition,
            "learner_seed": self.config.seed,
            "source": self.source.to_dict(),
        }


def _versions() -> dict[str, str]:
    from importlib.metadata import PackageNotFoundError, version

    out = {}
    for package in ("ermtrace", "numpy", "scikit-learn", "pymunk"):
        try:
            out[package] = version(package)
        except PackageNotFoundError:
            out[package] = "none"
    out["sources"] = _source_digest()
    return out


@functools.cache
def _source_digest() -> str:
    """SHA-256 of ermtrace's and simgen's Python files as this process imports them.

    An editable install's version string is fixed when it is installed, while the code
    it runs is whatever the checkout holds, so the version alone would let a sweep
    resumed after an edit reuse repetitions the older code computed."""
    import ermtrace
    import simgen

    return source_digest([Path(ermtrace.__file__).parent, Path(simgen.__file__).parent])


def source_digest(packages: Sequence[Path]) -> str:
    """SHA-256 over each package folder's ``*.py`` files: name, relative path, bytes."""
    h = hashlib.sha256()
    for root in packages:
        for path in sorted(root.rglob("*.py")):
            rel = f"{root.name}/{path.relative_to(root).as_posix()}"
            data = path.read_bytes()
            h.update(f"{rel}\0{len(data)}\0".encode())
            h.update(data)
    return h.hexdigest()


def tasks(spec: SweepSpec) -> list[Task]:
    """One task per repetition: seeds ``seed, seed+1, ...`` or the given log files."""
    versions = _versions()
    base = spec.config.with_options(jobs=1)
    out: list[Task] = []
    if spec.scenario is not None:
        for r in range(spec.repetitions):
            # A simgen repetition's learner seed is its run seed: the same seed is
            # the same computation, whatever its position in the sweep.
            seed = spec.config.seed + r
            source = SimgenSource(spec.scenario, seed, spec.actions, spec.scenario_toml)
            out.append(Task(r, base.with_options(seed=seed), source, versions))
    else:
        from ermtrace.files import sha256_file

        mapping_sha = sha256_file(Path(spec.mapping_file))[0] if spec.mapping_file else None
        for r, log in enumerate(spec.logs):
            digest, size = sha256_file(Path(log))
            source_log = LogSource(str(log), digest, size, spec.mapping_file, mapping_sha)
            out.append(Task(r, base, source_log, versions))
    return out


def task_key(task: Task) -> str:
    """Content address of a task: SHA-256 of its canonical JSON.

    The repetition index and a log's path are left out: the same seed or the same
    file content with the same parameters is the same computation.
    """
    body = task.to_dict()
    del body["repetition"]
    body["source"].pop("path", None)
    body["source"].pop("mapping", None)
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


def run_repetition(task: Task) -> dict[str, Any]:
    """Compute one repetition: its runs rows and each strategy's final groups.

    Runs wherever it is called (a local worker, a Dask worker); the learner is built
    here from its name and parameters so nothing unpicklable crosses processes.
    """
    from ermtrace.analysis import run_analysis
    from ermtrace.prepare import prepare, prepared_run

    source = task.source
    if isinstance(source, SimgenSource):
        from simgen.run import simulate

        run = simulate(
            _scenario_of(source),
            actions=source.actions,
            seed=source.seed,
            pose_rate_hz=None,
            testgrid=True,
        )
        prepared = prepared_run(run, task.config, f"simgen {source.scenario} seed {source.seed}")
    else:
        from ermtrace.ingest import build_mapping

        prepared = prepare(source.path, task.config, mapping=build_mapping(source.mapping))
    ev = prepared.evaluation
    # a repetition keeps its runs rows and final groups, not ERM's evaluated pairs
    result = run_analysis(
        prepared.sets, task.config, ev, repetition=task.repetition, keep_pairs=False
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
        # each slice's purity of the groups against the ground truth (scripts read it
        # from the cache, e.g. scripts/relation_sweeps.py; the report has the final one)
        "purity_rows": [
            {"strategy": s.strategy, "actions": s.actions, "purity": s.purity, "groups": s.groups}
            for s in result.slices
            if s.strategy in ("ERM", "Split")
        ],
    }


# --------------------------------------------------------------------------- executors


Runner = Callable[[Sequence[Task]], Iterator[tuple[Task, dict[str, Any]]]]


def local_runner(jobs: int) -> Runner:
    """Run tasks in this process (jobs == 1) or in ``jobs`` worker processes (joblib/loky)."""

    def run(todo: Sequence[Task]) -> Iterator[tuple[Task, dict[str, Any]]]:
        if jobs <= 1 or len(todo) <= 1:
            for task in todo:
                yield task, run_repetition(task)
            return
        from joblib import Parallel, delayed

        parallel = Parallel(n_jobs=jobs, return_as="generator_unordered")
        yield from parallel(delayed(_with_task)(task) for task in todo)

    return run


def _with_task(task: Task) -> tuple[Task, dict[str, Any]]:
    return task, run_repetition(task)


def dask_runner(address: str) -> Runner:
    """Run tasks on the Dask cluster whose scheduler is at ``address`` (the ``cluster``
    extra: Dask is imported only here)."""
    distributed()  # fail before any work when it is not installed

    def run(todo: Sequence[Task]) -> Iterator[tuple[Task, dict[str, Any]]]:
        as_completed = distributed().as_completed
        client = dask_client(address)
        try:
            # The repetition is in the Dask key too: two identical logs in one folder are
            # two repetitions, not one task.
            futures = [
                client.submit(
                    _with_task,
                    task,
                    pure=False,
                    key=f"ermtrace-rep{task.repetition}-{task_key(task)}",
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

    tasks: list[Task]
    results: list[dict[str, Any]]
    computed: int  # repetitions computed in this call (the rest came from the cache)

    def runs_rows(self) -> list[dict[str, Any]]:
        return [
            {"repetition": task.repetition, **row}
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
            results[task.repetition] = hit
        else:
            pending.append(task)
    runner = dask_runner(scheduler) if scheduler else local_runner(jobs)
    computed = 0
    with _progress(progress, len(todo_all), len(results)) as advance:
        for task, result in runner(pending):
            key = task_key(task)
            cache.put(key, result)
            results[task.repetition] = result
            computed += 1
            advance()
            if on_result is not None:
                on_result(computed, result)
    ordered = [results[t.repetition] for t in todo_all]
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
