"""`ermtrace merge` and `ermtrace learners` end to end (in-process; the subprocess
run of each command is in tests/e2e/test_cli_smoke.py)."""

from __future__ import annotations

import json

import pytest

from tests.synthetic import robot_like_table

from ..cli import run


def run_here(capsys, *args):
    """The same entry point in this process (faster): (exit code, stdout, stderr)."""
    from ermtrace.cli.main import main

    code = 0
    try:
        main(list(args))
    except SystemExit as exc:
        code = exc.code or 0
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.fixture(scope="module")
def sets_files(tmp_path_factory):
    d = tmp_path_factory.mktemp("sets")
    t = robot_like_table(2, 2, 15, seed=5)
    t.to_csv(d / "sets.csv", index=False)
    t.rename(columns={"object": "who", "label": "cls"}).to_parquet(d / "sets.parquet")
    return d


def test_merge_csv_with_sklearn_learner_and_param(sets_files):
    out = sets_files / "out" / "merge.json"
    r = run(
        "merge",
        str(sets_files / "sets.csv"),
        "--learner",
        "sklearn:sklearn.naive_bayes.GaussianNB",
        "--learner-param",
        "var_smoothing=1e-6",
        "--json",
        str(out),
    )
    assert r.returncode == 0, r.stderr
    assert "groups" in r.stdout and "pairs evaluated" in r.stdout
    doc = json.loads(out.read_text())
    assert doc["learner_params"] == {"var_smoothing": 1e-6}
    assert sorted(o for g in doc["groups"] for o in g) == ["box1", "box2", "rnd1", "rnd2"]
    assert len(doc["evaluations"]) >= 6
    for m in doc["merges"]:
        assert set(m) == {"order", "pair", "members", "merged", "er", "p_i", "p_j"}
    assert doc["attributes"] == ["dist", "ang", "action"]  # step and behaviour are not attributes
    assert not [p for p in out.parent.iterdir() if p.name.endswith(".tmp")]


def test_merge_parquet_with_column_options_and_kfold(sets_files, capsys):
    out = sets_files / "k.json"
    code, _, err = run_here(
        capsys,
        "merge",
        str(sets_files / "sets.parquet"),
        "--learner",
        "sklearn:sklearn.tree.DecisionTreeClassifier",
        "--learner-param",
        "random_state=0",
        "--object-column",
        "who",
        "--label-column",
        "cls",
        "--gloo-folds",
        "3",
        "--seed",
        "2",
        "--n",
        "4",
        "--json",
        str(out),
    )
    assert code == 0, err
    doc = json.loads(out.read_text())
    assert doc["gloo"] == "3-fold (seed 2)" and doc["n"] == 4


def test_merge_json_is_the_report_form_of_the_record(tmp_path, capsys):
    """``merge --json`` writes the run's settings and the merge record in report.json's
    ``merge_record`` form; it reads back to the run ``merge_table`` gives."""
    from ermtrace.engine.erm import MergeRecord
    from ermtrace.merge_table import TableMerge, merge_table

    sets = tmp_path / "sets.csv"
    robot_like_table(3, 2, 40, seed=2).to_csv(sets, index=False)
    out = tmp_path / "form.json"
    code, printed, err = run_here(
        capsys, "merge", str(sets), "-l", "nbc", "--n", "3", "--json", str(out)
    )
    assert code == 0, err
    doc = json.loads(out.read_text())
    direct = merge_table(sets, "nbc", 3)
    assert direct.record.merges, "the sets should merge at least once"
    assert TableMerge.from_dict(doc) == direct
    record = {k: doc[k] for k in ("evaluations", "below_n", "merges", "groups")}
    assert record == json.loads(json.dumps(direct.record.to_dict()))
    assert MergeRecord.from_dict(record).to_dict() == record
    assert [m["order"] for m in doc["merges"]] == list(range(1, len(doc["merges"]) + 1))
    for m in doc["merges"]:
        assert len(m["members"]) == 2 and m["merged"] in doc["group_ids"] + [
            x["merged"] for x in doc["merges"]
        ]
    assert doc["group_ids"] == direct.record.group_ids
    first = doc["merges"][0]
    assert f"│ 1 │ {first['pair'][0]} + {first['pair'][1]}" in printed
    assert f"{len(doc['evaluations'])} pairs evaluated" in printed


def test_merge_bad_input_exits_2_with_one_line(sets_files, tmp_path, capsys):
    gnb = "sklearn:sklearn.naive_bayes.GaussianNB"
    code, _, err = run_here(capsys, "merge", str(tmp_path / "missing.csv"), "--learner", gnb)
    assert code == 2 and err.strip().startswith("error: ") and len(err.strip().splitlines()) == 1
    code, _, err = run_here(capsys, "merge", str(sets_files / "sets.csv"), "--learner", "nonesuch")
    assert code == 2 and "unknown learner" in err
    code, _, err = run_here(
        capsys, "merge", str(sets_files / "sets.csv"), "--learner", gnb, "-p", "bogus=1"
    )
    assert code == 2 and "no parameter" in err
    code, _, err = run_here(
        capsys, "merge", str(sets_files / "sets.csv"), "--learner", gnb, "--label-column", "nope"
    )
    assert code == 2 and "nope" in err
    (tmp_path / "bad.parquet").write_text("not parquet")
    code, _, err = run_here(capsys, "merge", str(tmp_path / "bad.parquet"), "--learner", gnb)
    assert code == 2 and "cannot read as Parquet" in err


def test_learners_lists_one_line_each(capsys):
    code, out, _ = run_here(capsys, "learners")
    assert code == 0
    lines = out.strip().splitlines()
    assert [line.split()[0] for line in lines] == ["c45", "nbc", "svm", "sklearn:<module>.<Class>"]


def test_merge_lists_objects_below_n_once(tmp_path, capsys):
    """An object with fewer than n examples is in no pair: ``merge`` says how many there
    were, and ``--json`` lists them in ``below_n`` with their examples."""
    table = robot_like_table(3, 2, 40, seed=2)
    first = table[table["object"] == table["object"].iloc[0]].index[2:]
    table = table.drop(first)  # the first object keeps 2 examples, below n = 3
    sets = tmp_path / "sets.csv"
    table.to_csv(sets, index=False)
    out = tmp_path / "form.json"
    code, printed, err = run_here(
        capsys, "merge", str(sets), "-l", "nbc", "--n", "3", "--json", str(out)
    )
    assert code == 0, err
    doc = json.loads(out.read_text())
    few = str(table["object"].iloc[0])
    assert doc["below_n"] == {few: 2}
    assert not [e for e in doc["evaluations"] if few in e["pair"]]
    assert [few] in doc["groups"]
    assert "1 object(s) below n = 3 examples, in no pair" in " ".join(printed.split())
