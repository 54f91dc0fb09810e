"""`ermtrace merge SETS --learner L`: run ERM on a table of per-object learning sets."""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from ermtrace.errors import InputError
from ermtrace.files import read_csv

if TYPE_CHECKING:
    import pandas as pd


def read_table(path: Path, object_column: str = "object") -> pd.DataFrame:
    """A CSV or Parquet table (by suffix; else sniffed: Parquet magic, else CSV).
    The object column of a CSV is read as text (ids like ``007`` stay as written)."""
    import pandas as pd

    if not path.exists():
        raise InputError(path, "no such file")
    if path.is_dir():
        raise InputError(path, "is a folder, expected a CSV or Parquet file")
    suffix = path.suffix.lower()
    try:
        with path.open("rb") as fh:
            magic = fh.read(4)
    except OSError as exc:
        raise InputError(path, f"cannot read: {exc.strerror}") from None
    try:
        if suffix in (".parquet", ".pq") or magic == b"PAR1":
            return pd.read_parquet(path)
        return read_csv(path, dtype={object_column: str})
    except Exception as exc:
        kind = "Parquet" if (suffix in (".parquet", ".pq") or magic == b"PAR1") else "CSV"
        raise InputError(path, f"cannot read as {kind}: {exc}") from None


def write_json_atomic(path: Path, data: Any) -> None:
    """The merge record as JSON (strict: no NaN), written atomically; parents created."""
    from ermtrace.files import write_text

    write_text(path, json.dumps(data, indent=2, allow_nan=False) + "\n", parents=True)


def run_merge(
    sets_path: Path,
    learner: str,
    n: int = 5,
    json_out: Path | None = None,
    learner_params: list[str] | None = None,
    object_column: str = "object",
    label_column: str = "label",
    gloo_folds: int | None = None,
    seed: int = 0,
) -> dict[str, Any]:
    """The merge command without the printing: returns the JSON document."""
    from ermtrace import __version__
    from ermtrace.config import AnalysisConfig, parse_learner_params
    from ermtrace.engine.erm import merge
    from ermtrace.engine.gloo import KFoldCV
    from ermtrace.learningsets import LearningSets

    params = parse_learner_params(learner_params)
    # the analysis's rules for these options (n >= 1, gloo_folds >= 2, seed >= 0)
    config = AnalysisConfig(
        learner=learner, learner_params=params, n=n, gloo_folds=gloo_folds, seed=seed
    )
    estimator = config.make_learner(engine=False)
    table = read_table(sets_path, object_column)
    try:
        sets = LearningSets.from_table(
            table, object_column=object_column, label_column=label_column
        )
    except ValueError as exc:
        raise InputError(sets_path, str(exc)) from None
    if len(sets) == 0:
        raise InputError(sets_path, "no rows")
    cv = KFoldCV(gloo_folds, seed) if gloo_folds else None
    try:
        result = merge(sets, estimator, n=n, cv=cv, fit_models=False)
    except ValueError as exc:
        raise InputError(sets_path, f"the learner failed on these sets: {exc}") from None
    doc = {
        "ermtrace_version": __version__,
        "input": str(sets_path),
        "learner": learner,
        "learner_params": params,
        "n": n,
        "gloo": cv.describe() if cv else "leave-one-out",
        "seed": seed,
        "classes": [str(c) for c in sets.classes],
        "attributes": list(sets.columns),
        **result.record.to_dict(),
    }
    if json_out is not None:
        write_json_atomic(json_out, doc)
    return doc


def _fmt(v: float | None) -> str:
    return "-" if v is None else f"{v:.4g}"


def _print(doc: dict[str, Any], json_out: Path | None) -> None:
    from rich.console import Console
    from rich.table import Table

    console = Console()
    groups = Table(title=f"groups ({len(doc['groups'])} from {len(doc['objects'])} objects)")
    groups.add_column("group")
    groups.add_column("objects")
    groups.add_column("examples", justify="right")
    for gid, members in zip(doc["group_ids"], doc["groups"], strict=True):
        groups.add_row(gid, ", ".join(members), str(sum(doc["sizes"][m] for m in members)))
    console.print(groups)
    if doc["merges"]:
        merges = Table(title="merge order")
        for col in ("#", "pair", "new object", "ER", "p_i", "p_j", "ē(M,M)"):
            merges.add_column(col, justify="right" if col not in ("pair", "new object") else "left")
        for m in doc["merges"]:
            merges.add_row(
                str(m["order"] + 1),
                f"{m['pair'][0]} + {m['pair'][1]}",
                m["new_id"],
                _fmt(m["er"]),
                _fmt(m["p_i"]),
                _fmt(m["p_j"]),
                _fmt(m["errors"].get("M,M")),
            )
        console.print(merges)
    else:
        console.print("no merges: no pair passed the criteria")
    failed: dict[str, int] = {}
    for e in doc["evaluations"]:
        key = e["failed"] or "passed"
        failed[key] = failed.get(key, 0) + 1
    console.print(
        f"{len(doc['evaluations'])} pairs evaluated: "
        + ", ".join(f"{k} {v}" for k, v in sorted(failed.items()))
    )
    if json_out is not None:
        console.print(f"merge record written to {json_out}")


def register(app: typer.Typer) -> None:
    @app.command("merge")
    def merge_command(
        sets: Annotated[
            Path,
            typer.Argument(
                help="CSV or Parquet table: an object column, attribute columns, a label column (optional step and behaviour columns are not attributes)."
            ),
        ],
        learner: Annotated[
            str, typer.Option("--learner", "-l", help="c45, nbc, svm, or sklearn:<module>.<Class>.")
        ] = "c45",
        n: Annotated[
            int,
            typer.Option("--n", help="Minimum examples per object for a pair to be a candidate."),
        ] = 5,
        json_out: Annotated[
            Path | None, typer.Option("--json", help="Write the merge record as JSON here.")
        ] = None,
        learner_param: Annotated[
            list[str] | None,
            typer.Option(
                "--learner-param",
                "-p",
                help="KEY=VALUE for the learner (repeatable); values parsed as Python literals where possible.",
            ),
        ] = None,
        object_column: Annotated[
            str, typer.Option("--object-column", help="Column with the object ids.")
        ] = "object",
        label_column: Annotated[
            str, typer.Option("--label-column", help="Column with the class labels.")
        ] = "label",
        gloo_folds: Annotated[
            int | None,
            typer.Option(
                "--gloo-folds",
                help="Approximate GLOO by generalized K-fold CV with K folds (default: exact leave-one-out).",
            ),
        ] = None,
        seed: Annotated[
            int,
            typer.Option(
                "--seed", help="Seed of the K-fold assignment and of learners with a random_state."
            ),
        ] = 0,
    ) -> None:
        """Merge objects that behave alike (ERM); print the groups and the merge order."""
        doc = run_merge(
            sets, learner, n, json_out, learner_param, object_column, label_column, gloo_folds, seed
        )
        _print(doc, json_out)
