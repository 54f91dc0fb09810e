"""End-to-end: the `ermtrace` CLI on every shipped sample log and on bad input.

The commands run in-process through Typer's CliRunner (``tests/cli.py``); one real
subprocess per command is in ``test_cli_smoke.py``. Runs are kept small (nbc, u = 10
or 15, 30-action sample logs) so the suite stays fast.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from ermtrace.report import schema

from ..cli import Done, run

REPO = Path(__file__).resolve().parents[2]
SAMPLES = REPO / "sample_logs"

#: Every format of sample_logs/ (scripts/make_sample_logs.sh writes them).
SAMPLE_LOGS = {
    "mcap-cdr": "4b4r-cdr.mcap",
    "mcap-json": "4b4r-json.mcap",
    "rosbag1": "4b4r.bag",
    "rosbag2-sqlite3": "4b4r-ros2-sqlite3",
    "rosbag2-mcap": "4b4r-ros2-mcap",
    "csv": "4b4r-csv.csv",
    "parquet": "4b4r-parquet.parquet",
}
BOXES = ["box1", "box2", "box3", "box4"]
MOBILES = ["mobile1", "mobile2", "mobile3", "mobile4"]


def ermtrace(*args: str | Path, cwd: Path | None = None) -> Done:
    return run(*args, cwd=cwd)


def read_report(folder: Path) -> dict:
    report = json.loads((folder / "report.json").read_text("utf-8"))
    schema.validate(report)
    return report


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> dict:
    """The MCAP (cdr) sample analyzed once; the other formats must agree with it."""
    out = tmp_path_factory.mktemp("ref") / "rep"
    done = ermtrace(
        "analyze",
        SAMPLES / SAMPLE_LOGS["mcap-cdr"],
        "--learner",
        "nbc",
        "--u",
        "15",
        "--out",
        out,
        "--quiet",
    )
    assert done.returncode == 0, done.stderr
    return read_report(out)


def curve_values(report: dict) -> dict[tuple[str, int], float]:
    return {(c["strategy"], c["actions"]): c["ca_mean"] for c in report["curves"]}


@pytest.mark.slow
@pytest.mark.parametrize("fmt", sorted(SAMPLE_LOGS))
def test_analyze_every_sample_log(fmt: str, tmp_path: Path, reference: dict) -> None:
    log = SAMPLES / SAMPLE_LOGS[fmt]
    out = tmp_path / "report"
    done = ermtrace("analyze", log, "--learner", "nbc", "--u", "15", "--out", out, "--json")
    assert done.returncode == 0, done.stderr
    summary = json.loads(done.stdout)
    assert summary["report"] == str(out)
    assert sorted(p.name for p in out.iterdir()) == sorted(
        ["report.json", "pairs.parquet", "curves.csv", "curves.parquet", "runs.csv", "report.html"]
    )
    report = read_report(out)
    assert report["inputs"][0]["role"] == "log" and len(report["inputs"][0]["sha256"]) == 64
    assert report["evaluation"]["source"] == "shipped"
    assert report["evaluation"]["examples"] == 3600
    assert report["evaluation"]["scored_objects"] == BOXES
    assert report["ground_truth"] is True
    assert report["seeds"]["log"] == 7
    assert report["log"]["objects"] == BOXES + MOBILES
    assert report["parameters"]["strategies"] == ["NoMerging", "MergeAll", "Oracle", "ERM"]
    assert {s["actions"] for s in report["slices"]} == {15, 30}
    oracle = [s for s in report["slices"] if s["strategy"] == "Oracle"]
    assert all(s["groups"] == [BOXES, MOBILES] and s["purity"] == 1.0 for s in oracle)
    for s in report["slices"]:
        assert (s["merge_record"] is not None) == (s["strategy"] == "ERM")
        assert sorted(m for g in s["groups"] for m in g) == sorted(BOXES + MOBILES)
    # The same run in another container gives the same analysis, exactly: the
    # observations are bit-identical across formats (see test_observations_are_bit_identical).
    ref_slices = [(s["strategy"], s["actions"], s["groups"]) for s in reference["slices"]]
    assert [(s["strategy"], s["actions"], s["groups"]) for s in report["slices"]] == ref_slices
    assert curve_values(report) == curve_values(reference)
    curves = pd.read_csv(out / "curves.csv")
    assert list(curves.columns) == [
        "strategy",
        "actions",
        "repetitions",
        "ca_mean",
        "ca_sd",
        "ci_low",
        "ci_high",
    ]
    assert len(curves) == 8 and (curves["repetitions"] == 1).all()
    page = (out / "report.html").read_text("utf-8")
    assert "class='plot curves-plot'" in page and page.count("class='plot merge-tree'") == 2


def test_observations_are_bit_identical() -> None:
    """Every format gives the same observations table, to the last bit.

    Parquet ships simgen's own observations; the others are derived by ingest from
    the pose stream (quaternions in MCAP and bags, text in CSV). One dist/ang
    definition (ermtrace.geometry) and canonical yaws make them agree exactly.
    """
    from ermtrace.ingest import load

    columns = ["step", "object", "dist", "ang", "action", "behaviour", "interrupted"]
    tables = {fmt: load(SAMPLES / name).observations for fmt, name in SAMPLE_LOGS.items()}
    ref = tables["parquet"]
    assert len(ref) == 8 * 31
    for fmt, obs in tables.items():
        assert list(obs.columns) == columns, fmt
        for column in columns:
            a, b = obs[column].to_numpy(), ref[column].to_numpy()
            assert a.dtype == b.dtype and np.array_equal(a, b), (fmt, column)


def test_compare_shows_all_strategies(tmp_path: Path) -> None:
    out = tmp_path / "cmp"
    done = ermtrace(
        "compare", SAMPLES / SAMPLE_LOGS["parquet"], "--learner", "nbc", "--u", "15", "--out", out
    )
    assert done.returncode == 0, done.stderr
    assert "CA per slice" in done.stdout and "report.html" in done.stdout
    report = read_report(out)
    assert report["command"] == "compare"
    assert {c["strategy"] for c in report["curves"]} == {
        "NoMerging",
        "MergeAll",
        "Oracle",
        "ERM",
        "Split",
    }
    page = (out / "report.html").read_text("utf-8")
    assert page.count("class='plot curves-plot'") == 1
    assert page.count("class='curves-table'") == 1


def observations_without_ground_truth(tmp_path: Path, rename: dict[str, str] | None = None) -> Path:
    """The sample's observations table as a plain CSV: no behaviours, no test set."""
    obs = pd.read_parquet(SAMPLES / SAMPLE_LOGS["parquet"])
    obs = obs[["step", "object", "dist", "ang", "action"]].copy()
    if rename:
        obs["object"] = obs["object"].map(lambda o: rename.get(o, o))
    path = tmp_path / "lab.csv"
    obs.to_csv(path, index=False)
    return path


def test_prequential_without_test_set_or_ground_truth(tmp_path: Path) -> None:
    log = observations_without_ground_truth(tmp_path)
    out = tmp_path / "rep"
    done = ermtrace(
        "analyze", log, "--learner", "nbc", "--u", "10", "--out", out, "--json", "--quiet"
    )
    assert done.returncode == 0, done.stderr
    report = read_report(out)
    assert report["evaluation"]["source"] == "prequential"
    assert report["evaluation"]["scored"] == "all"
    assert report["ground_truth"] is False
    assert report["parameters"]["strategies"] == ["NoMerging", "MergeAll", "ERM"]
    assert all(s["purity"] is None for s in report["slices"])
    # The slice at 30 actions has no later steps to predict: scored slices are 10, 20.
    assert {c["actions"] for c in report["curves"]} == {10, 20}
    done = ermtrace("analyze", log, "--strategy", "Oracle", "--out", tmp_path / "o")
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and "ground-truth" in done.stderr


def test_test_option_uses_the_given_file(tmp_path: Path) -> None:
    log = observations_without_ground_truth(tmp_path)
    grid = SAMPLES / "4b4r-parquet.testgrid.parquet"
    out = tmp_path / "rep"
    done = ermtrace(
        "analyze", log, "--learner", "nbc", "--u", "15", "--test", grid, "--out", out, "--quiet"
    )
    assert done.returncode == 0, done.stderr
    report = read_report(out)
    assert report["evaluation"]["source"] == "file"
    assert report["evaluation"]["examples"] == 3600
    assert [i["role"] for i in report["inputs"]] == ["log", "test"]
    assert {c["actions"] for c in report["curves"]} == {15, 30}


def test_hostile_object_names_stay_text(tmp_path: Path) -> None:
    hostile = {
        "box1": "<script>alert('x')</script>",
        "box2": "../../../tmp/evil",
        "mobile1": "a \"quoted\" 'name'",
        "mobile2": "long" * 80,
    }
    log = observations_without_ground_truth(tmp_path, hostile)
    out = tmp_path / "rep"
    done = ermtrace("analyze", log, "--learner", "nbc", "--u", "15", "--out", out, "--quiet")
    assert done.returncode == 0, done.stderr
    assert sorted(p.name for p in out.iterdir()) == sorted(
        ["report.json", "pairs.parquet", "curves.csv", "curves.parquet", "runs.csv", "report.html"]
    )
    assert sorted(p.name for p in tmp_path.iterdir()) == ["lab.csv", "rep"]
    report = read_report(out)
    assert set(hostile.values()) <= set(report["log"]["objects"])
    page = (out / "report.html").read_text("utf-8")
    assert "<script" not in page
    assert "&lt;script&gt;alert(&#39;x&#39;)&lt;/script&gt;" in page
    assert "a &#34;quoted&#34; &#39;name&#39;" in page


@pytest.mark.slow
def test_bad_input_exits_2_with_one_line(tmp_path: Path) -> None:
    done = ermtrace("analyze", tmp_path / "missing.mcap", "--out", tmp_path / "r")
    assert done.returncode == 2
    assert done.stderr.startswith("error: ") and done.stderr.count("\n") == 1
    assert "missing.mcap" in done.stderr
    assert not (tmp_path / "r").exists()

    existing = tmp_path / "existing"
    existing.mkdir()
    (existing / "keep.txt").write_text("mine")
    done = ermtrace("analyze", SAMPLES / SAMPLE_LOGS["csv"], "--out", existing)
    assert done.returncode == 2 and done.stderr.count("\n") == 1 and "--force" in done.stderr
    assert [p.name for p in existing.iterdir()] == ["keep.txt"]

    corrupt = tmp_path / "broken.mcap"
    corrupt.write_bytes((SAMPLES / SAMPLE_LOGS["mcap-cdr"]).read_bytes()[:5000])
    done = ermtrace("analyze", corrupt, "--out", tmp_path / "r2")
    assert done.returncode == 2 and done.stderr.count("\n") == 1, done.stderr
    assert not (tmp_path / "r2").exists()

    done = ermtrace(
        "analyze", SAMPLES / SAMPLE_LOGS["csv"], "--strategy", "Bogus", "--out", tmp_path / "r3"
    )
    assert done.returncode == 2 and "Bogus" in done.stderr

    done = ermtrace(
        "analyze", SAMPLES / SAMPLE_LOGS["csv"], "--learner", "bogus", "--out", tmp_path / "r5"
    )
    assert done.returncode == 2 and "unknown learner" in done.stderr
    done = ermtrace("analyze", SAMPLES / SAMPLE_LOGS["csv"], "--u", "500", "--out", tmp_path / "r6")
    assert done.returncode == 2 and "fewer than u = 500" in done.stderr
    assert not any((tmp_path / f"r{k}").exists() for k in range(2, 7))

    done = ermtrace("sweep", "--scenario", "9Z", "--out", tmp_path / "r4")
    assert done.returncode == 2 and done.stderr.count("\n") == 1


@pytest.mark.slow
def test_analyze_with_k_fold_gloo(tmp_path: Path, reference: dict) -> None:
    """--gloo-folds 3 runs, is recorded and stated; exact GLOO is the default."""
    out = tmp_path / "rep"
    done = ermtrace(
        "analyze",
        SAMPLES / SAMPLE_LOGS["mcap-cdr"],
        "--learner",
        "nbc",
        "--u",
        "15",
        "--strategy",
        "ERM",
        "--gloo-folds",
        "3",
        "--seed",
        "4",
        "--out",
        out,
        "--quiet",
    )
    assert done.returncode == 0, done.stderr
    report = read_report(out)
    assert report["parameters"]["gloo_folds"] == 3 and report["seeds"]["analysis"] == 4
    assert {s["actions"] for s in report["slices"]} == {15, 30}
    assert all(s["merge_record"] is not None for s in report["slices"])
    page = (out / "report.html").read_text("utf-8")
    assert "generalized 3-fold CV (approximation), seed 4" in page
    assert "exact leave-one-out" not in page
    assert reference["parameters"]["gloo_folds"] is None
    done = ermtrace(
        "analyze", SAMPLES / SAMPLE_LOGS["csv"], "--gloo-folds", "1", "--out", tmp_path / "bad"
    )
    assert done.returncode == 2 and done.stderr.count("\n") == 1 and "--gloo-folds" in done.stderr
    assert not (tmp_path / "bad").exists()


def test_force_replaces_a_report(tmp_path: Path) -> None:
    out = tmp_path / "rep"
    out.mkdir()
    (out / "old.txt").write_text("old")
    done = ermtrace(
        "analyze",
        SAMPLES / SAMPLE_LOGS["parquet"],
        "--learner",
        "nbc",
        "--u",
        "15",
        "--strategy",
        "NoMerging",
        "--out",
        out,
        "--force",
        "--quiet",
    )
    assert done.returncode == 0, done.stderr
    assert not (out / "old.txt").exists() and (out / "report.json").exists()
    assert done.stdout == "" and done.stderr == ""
