"""Sweeps: same numbers on every executor, cached repetitions, resume after interruption."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import pytest

from ermtrace import repetitions
from ermtrace.config import AnalysisConfig
from ermtrace.errors import InputError
from ermtrace.report import schema

SPEC = repetitions.SweepSpec(
    AnalysisConfig(learner="nbc", u=5, n=5, seed=11), scenario="2B", actions=15, repetitions=3
)


def _with(spec: repetitions.SweepSpec, **options: object) -> repetitions.SweepSpec:
    """``spec`` with some analysis options changed."""
    return replace(spec, config=spec.config.with_options(**options))


@pytest.fixture(scope="module")
def uninterrupted() -> repetitions.SweepOutcome:
    """The reference: every repetition computed in this process, no cache."""
    return repetitions.run_sweep(SPEC, cache_dir=None, jobs=1, progress=False)


def test_reference_shape(uninterrupted: repetitions.SweepOutcome) -> None:
    assert uninterrupted.computed == 3
    rows = uninterrupted.runs_rows()
    assert {r["repetition"] for r in rows} == {0, 1, 2}
    assert {r["strategy"] for r in rows} == {"NoMerging", "MergeAll", "Oracle", "ERM"}
    assert {r["actions"] for r in rows} == {5, 10, 15}
    seeds = [t.source.seed for t in uninterrupted.tasks]
    assert seeds == [11, 12, 13]
    # Different seeds are different runs.
    by_rep = [[r["ca"] for r in rows if r["repetition"] == k] for k in range(3)]
    assert by_rep[0] != by_rep[1]


@pytest.mark.slow
def test_dask_local_cluster_gives_the_same_curves(uninterrupted: repetitions.SweepOutcome) -> None:
    import distributed  # the "cluster" extra, part of the dev install: fail, never skip

    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None
    ) as cluster:
        outcome = repetitions.run_sweep(
            SPEC, cache_dir=None, scheduler=cluster.scheduler_address, progress=False
        )
    assert outcome.runs_rows() == uninterrupted.runs_rows()
    assert [r["final_groups"] for r in outcome.results] == [
        r["final_groups"] for r in uninterrupted.results
    ]


@pytest.mark.long  # make test-long and CI (.ci/run); make test leaves it out
@pytest.mark.slow
def test_local_processes_give_the_same_curves(uninterrupted: repetitions.SweepOutcome) -> None:
    outcome = repetitions.run_sweep(SPEC, cache_dir=None, jobs=2, progress=False)
    assert outcome.runs_rows() == uninterrupted.runs_rows()


def test_interrupted_sweep_resumes(tmp_path: Path, uninterrupted: repetitions.SweepOutcome) -> None:
    cache = tmp_path / "cache"

    def stop_after_one(done: int, result: dict) -> None:
        if done == 1:
            raise KeyboardInterrupt  # as Ctrl-C after the first repetition

    with pytest.raises(KeyboardInterrupt):
        repetitions.run_sweep(SPEC, cache_dir=cache, progress=False, on_result=stop_after_one)
    entries = sorted(cache.rglob("*.json"))
    assert len(entries) == 1
    assert not list(cache.rglob("*.tmp"))  # atomic writes leave no partial file
    resumed = repetitions.run_sweep(SPEC, cache_dir=cache, progress=False)
    assert resumed.computed == 2
    assert resumed.runs_rows() == uninterrupted.runs_rows()
    again = repetitions.run_sweep(SPEC, cache_dir=cache, progress=False)
    assert again.computed == 0 and again.runs_rows() == uninterrupted.runs_rows()


def test_cache_is_content_addressed(tmp_path: Path) -> None:
    base = repetitions.tasks(SPEC)
    other_u = repetitions.tasks(_with(SPEC, u=3))
    other_learner = repetitions.tasks(_with(SPEC, learner="c45"))
    keys = {repetitions.task_key(t) for t in base}
    assert len(keys) == 3
    assert keys.isdisjoint(repetitions.task_key(t) for t in other_u)
    assert keys.isdisjoint(repetitions.task_key(t) for t in other_learner)
    # K-fold GLOO is another computation (and another K another one again); the
    # default (exact GLOO) keeps the key it had before the option existed.
    kfold3 = repetitions.tasks(_with(SPEC, gloo_folds=3))
    kfold10 = repetitions.tasks(_with(SPEC, gloo_folds=10))
    assert keys.isdisjoint(repetitions.task_key(t) for t in kfold3)
    assert {repetitions.task_key(t) for t in kfold3}.isdisjoint(
        repetitions.task_key(t) for t in kfold10
    )
    assert "gloo_folds" not in base[0].to_dict() and kfold3[0].to_dict()["gloo_folds"] == 3
    # The repetition index is not part of the key: the same seed is the same work.
    shifted = repetitions.tasks(replace(_with(SPEC, seed=12), repetitions=2))
    assert repetitions.task_key(shifted[0]) == repetitions.task_key(base[1])
    # A damaged cache entry is ignored (recomputed), never trusted.
    cache = repetitions.Cache(tmp_path)
    key = repetitions.task_key(base[0])
    cache.put(key, {"rows": []})
    assert cache.get(key) == {"rows": [], "key": key}
    cache.path(key).write_text("{not json")
    assert cache.get(key) is None
    cache.path(key).write_text(json.dumps({"rows": [], "key": "0" * 64}))
    assert cache.get(key) is None


def test_cache_key_follows_the_source_files(tmp_path: Path) -> None:
    """An edited checkout is another computation even though an editable install's
    version string stays what it was at install time."""
    tree = tmp_path / "ermtrace"
    (tree / "learners").mkdir(parents=True)
    (tree / "__init__.py").write_text("")
    (tree / "learners" / "nbc.py").write_text("x = 1\n")
    (tree / "notes.txt").write_text("not code")
    before = repetitions.source_digest([tree])
    (tree / "notes.txt").write_text("still not code")
    assert repetitions.source_digest([tree]) == before
    (tree / "learners" / "nbc.py").write_text("x = 2\n")
    edited = repetitions.source_digest([tree])
    assert edited != before
    # moving bytes between files is an edit too
    (tree / "learners" / "nbc.py").write_text("")
    (tree / "__init__.py").write_text("x = 2\n")
    assert repetitions.source_digest([tree]) not in {before, edited}
    task = repetitions.tasks(SPEC)[0]
    assert task.to_dict()["versions"]["sources"] == repetitions._source_digest()
    stale = replace(task, versions={**task.versions, "sources": before})
    assert repetitions.task_key(stale) != repetitions.task_key(task)


def test_sweep_over_a_folder_of_logs(tmp_path: Path) -> None:
    samples = Path(__file__).resolve().parents[2] / "sample_logs"
    folder = tmp_path / "logs"
    folder.mkdir()
    for name in (
        "4b4r-parquet.parquet",
        "4b4r-parquet.poses.parquet",
        "4b4r-parquet.testgrid.parquet",
        "4b4r-parquet.actions.parquet",
        "4b4r-parquet.control.parquet",
    ):
        (folder / name).write_bytes((samples / name).read_bytes())
    (folder / "4b4r-cdr.mcap").write_bytes((samples / "4b4r-cdr.mcap").read_bytes())
    logs = repetitions.logs_in(folder)
    # Sidecars are not logs: only the two runs count.
    assert [Path(p).name for p in logs] == ["4b4r-cdr.mcap", "4b4r-parquet.parquet"]
    spec = repetitions.SweepSpec(
        AnalysisConfig(learner="nbc", u=15, strategies=("NoMerging", "ERM")), logs=tuple(logs)
    )
    outcome = repetitions.run_sweep(spec, cache_dir=tmp_path / "c", progress=False)
    assert outcome.computed == 2
    assert {r["evaluation"] for r in outcome.results} == {"shipped"}


def test_sweep_cli_report(tmp_path: Path) -> None:
    from ermtrace.cli.main import main

    out = tmp_path / "sw"
    with pytest.raises(SystemExit) as stop:
        main(
            [
                "sweep",
                "--scenario",
                "2B",
                "--repetitions",
                "3",
                "--actions",
                "10",
                "--learner",
                "nbc",
                "--u",
                "5",
                "--seed",
                "11",
                "--cache",
                str(tmp_path / "c"),
                "--out",
                str(out),
                "--quiet",
            ]
        )
    assert stop.value.code in (0, None)
    report = json.loads((out / "report.json").read_text())
    schema.validate(report)
    assert report["command"] == "sweep" and len(report["repetitions"]) == 3
    # a sweep keeps no evaluated pairs: no pairs table
    assert report["pairs"] is None and not (out / "pairs.parquet").exists()
    assert report["seeds"]["repetitions"] == [11, 12, 13]
    assert all(c["repetitions"] == 3 for c in report["curves"])
    assert all(c["ci_low"] is not None for c in report["curves"] if c["ca_sd"])
    page = (out / "report.html").read_text()
    assert "95% confidence interval" in page and "class='plot curves-plot'" in page
    assert report["parameters"]["gloo_folds"] is None and "exact leave-one-out" in page


REPO_EXAMPLE = Path(__file__).resolve().parents[2] / "simgen" / "examples" / "mixed_speeds.toml"


def test_sweep_robot_speed_is_the_s_variant(tmp_path: Path, capsys) -> None:
    """--robot-speed 3 sweeps 4B4R-s3: the same cached repetitions as --scenario 4B4R-s3,
    other ones than 4B4R's (12x), and the report and its default folder say so."""
    from ermtrace import pipeline
    from ermtrace.cli.main import main

    def run(folder: str, *args: str) -> dict:
        out = [] if folder == "sweep-4B4R-s3-nbc" else ["--out", folder]
        with pytest.raises(SystemExit) as stop:
            main(
                [
                    "sweep",
                    *args,
                    *("-r", "1", "--actions", "5", "-l", "nbc", "-s", "MergeAll"),
                    *("--cache", str(tmp_path / "c"), "--quiet", *out),
                ]
            )
        assert stop.value.code in (0, None)
        return json.loads((tmp_path / folder / "report.json").read_text())

    monkey = pytest.MonkeyPatch()
    monkey.chdir(tmp_path)
    try:  # the first one's folder is the default, named after 4B4R-s3
        by_option = run("sweep-4B4R-s3-nbc", "--scenario", "4B4R", "--robot-speed", "3")
        by_name = run("by-name", "--scenario", "4B4R-s3")
        default = run("default", "--scenario", "4B4R")
    finally:
        monkey.undo()
    assert by_option["parameters"]["scenario"] == "4B4R-s3" == by_name["parameters"]["scenario"]
    keys = [r["cache_key"] for r in by_option["repetitions"]]
    assert keys == [r["cache_key"] for r in by_name["repetitions"]]
    assert keys != [r["cache_key"] for r in default["repetitions"]]
    assert len(list((tmp_path / "c").rglob("*.json"))) == 2
    with pytest.raises(InputError, match="applies to --scenario only"):
        pipeline.sweep(scenario_file=REPO_EXAMPLE, robot_speed=3.0)
    with pytest.raises(SystemExit):
        main(["sweep", "--logs", str(tmp_path), "--robot-speed", "3", "--quiet"])
    assert "applies to --scenario only" in capsys.readouterr().err


def test_sweep_cli_gloo_folds(tmp_path: Path) -> None:
    """--gloo-folds reaches every repetition and the report, and is its own cache entry."""
    from ermtrace.cli.main import main

    def run(out: Path, *extra: str) -> dict:
        with pytest.raises(SystemExit) as stop:
            main(
                [
                    "sweep",
                    "--scenario",
                    "2B",
                    "--repetitions",
                    "2",
                    "--actions",
                    "10",
                    "--learner",
                    "nbc",
                    "--u",
                    "5",
                    "--seed",
                    "11",
                    "--strategy",
                    "ERM",
                    "--cache",
                    str(tmp_path / "c"),
                    "--out",
                    str(out),
                    "--quiet",
                    *extra,
                ]
            )
        assert stop.value.code in (0, None)
        return json.loads((out / "report.json").read_text())

    exact = run(tmp_path / "exact")
    kfold = run(tmp_path / "kfold", "--gloo-folds", "3")
    schema.validate(kfold)
    assert kfold["parameters"]["gloo_folds"] == 3
    exact_keys = {r["cache_key"] for r in exact["repetitions"]}
    assert exact_keys.isdisjoint(r["cache_key"] for r in kfold["repetitions"])
    assert len(list((tmp_path / "c").rglob("*.json"))) == 4  # nothing reused across the two
    page = (tmp_path / "kfold" / "report.html").read_text()
    assert "generalized 3-fold CV (approximation), each repetition&#39;s seed" in page


@pytest.mark.long  # make test-long and CI (.ci/run); make test leaves it out
@pytest.mark.slow
def test_killed_sweep_process_resumes(tmp_path: Path) -> None:
    """A real `ermtrace sweep` killed (SIGKILL) after its first repetition is cached,
    then run again: it computes only the rest and ends with the uninterrupted result."""
    import os
    import signal
    import subprocess
    import sys
    import time

    cache, out = tmp_path / "cache", tmp_path / "sw"
    args = [
        sys.executable,
        "-m",
        "ermtrace.cli.main",
        "sweep",
        "--scenario",
        "4B4R",
        "--repetitions",
        "4",
        "--actions",
        "20",
        "--learner",
        "nbc",
        "--u",
        "5",
        "--seed",
        "40",
        "--cache",
        str(cache),
        "--out",
        str(out),
        "--quiet",
    ]
    proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 300
    while not list(cache.rglob("*.json")) and proc.poll() is None:
        assert time.monotonic() < deadline, "the sweep never cached a repetition"
        time.sleep(0.01)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    cached = list(cache.rglob("*.json"))
    assert 1 <= len(cached) < 4, "the sweep finished before it could be killed"
    assert not out.exists()  # no report from a killed sweep
    for entry in cached:  # whatever was cached is complete JSON
        assert json.loads(entry.read_text())["key"] == entry.stem
    done = subprocess.run([*args[:-1], "--json"], capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    resumed = json.loads((out / "report.json").read_text())
    spec = repetitions.SweepSpec(
        AnalysisConfig(learner="nbc", u=5, seed=40), scenario="4B4R", actions=20, repetitions=4
    )
    reference = repetitions.run_sweep(spec, cache_dir=None, progress=False)
    from ermtrace.report.curves import curves_records, mean_curves, runs_table

    assert resumed["curves"] == curves_records(mean_curves(runs_table(reference.runs_rows())))
    assert [r["final_groups"] for r in resumed["repetitions"]] == [
        r["final_groups"] for r in reference.results
    ]
    assert len(list(cache.rglob("*.json"))) == 4


def test_sweep_of_a_scenario_file_carries_its_content(tmp_path: Path) -> None:
    text = '[[objects]]\nkind = "box"\ncount = 2\n\n[[objects]]\nkind = "ball"\ncount = 1\n'
    spec = repetitions.SweepSpec(
        AnalysisConfig(learner="nbc", u=5, strategies=("NoMerging", "Oracle")),
        scenario="two-boxes-ball",
        scenario_toml=text,
        actions=10,
        repetitions=1,
    )
    (task,) = repetitions.tasks(spec)
    changed = repetitions.tasks(replace(spec, scenario_toml=text.replace("2", "3")))
    assert repetitions.task_key(task) != repetitions.task_key(changed[0])
    result = repetitions.run_repetition(task)  # no file needed where it runs
    assert sorted(m for g in result["final_groups"]["NoMerging"] for m in g) == [
        "ball1",
        "box1",
        "box2",
    ]
    assert len(result["final_groups"]["Oracle"]) == 2  # static boxes, the rolling ball


def test_scheduler_without_the_cluster_extra_says_what_to_install(monkeypatch) -> None:
    import sys

    from ermtrace.errors import InputError

    monkeypatch.setitem(sys.modules, "distributed", None)  # as if not installed
    with pytest.raises(InputError, match=r"ermtrace\[cluster\]"):
        repetitions.run_sweep(SPEC, cache_dir=None, scheduler="tcp://127.0.0.1:1", progress=False)
