"""`ermtrace merge SETS --learner L`: run ERM on a table of per-object learning sets."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

if TYPE_CHECKING:
    from ermtrace.merge_table import TableMerge


def _fmt(v: float | None) -> str:
    return "-" if v is None else f"{v:.4g}"


def _print(result: TableMerge, json_out: Path | None) -> None:
    from rich.console import Console
    from rich.table import Table

    from ermtrace.engine.pairs import finite

    record = result.record
    console = Console()
    groups = Table(title=f"groups ({len(record.groups)} from {len(record.objects)} objects)")
    groups.add_column("group")
    groups.add_column("objects")
    groups.add_column("examples", justify="right")
    for gid, members in zip(record.group_ids, record.groups, strict=True):
        groups.add_row(gid, ", ".join(members), str(sum(record.sizes[m] for m in members)))
    console.print(groups)
    if record.merges:
        merges = Table(title="merge order")
        for col in ("#", "pair", "new object", "ER", "p_i", "p_j", "ē(M,M)"):
            merges.add_column(col, justify="right" if col not in ("pair", "new object") else "left")
        for m in record.merges:
            merges.add_row(
                str(m.order),
                f"{m.pair[0]} + {m.pair[1]}",
                m.merged,
                _fmt(finite(m.er)),
                _fmt(finite(m.p_i)),
                _fmt(finite(m.p_j)),
                _fmt(finite(m.estimate.errors.get(("M", "M")))),
            )
        console.print(merges)
    else:
        console.print("no merges: no pair passed the criteria")
    failed: dict[str, int] = {}
    for e in record.evaluations:
        key = e.failed or "passed"
        failed[key] = failed.get(key, 0) + 1
    below = (
        f"; {len(record.below_n)} object(s) below n = {record.n} examples, in no pair"
        if record.below_n
        else ""
    )
    console.print(
        f"{len(record.evaluations)} pairs evaluated: "
        + ", ".join(f"{k} {v}" for k, v in sorted(failed.items()))
        + below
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
        from ermtrace.config import parse_learner_params
        from ermtrace.merge_table import merge_table

        params = parse_learner_params(learner_param)
        result = merge_table(
            sets,
            learner,
            n,
            learner_params=params,
            object_column=object_column,
            label_column=label_column,
            gloo_folds=gloo_folds,
            seed=seed,
        )
        if json_out is not None:
            result.write(json_out)
        _print(result, json_out)
