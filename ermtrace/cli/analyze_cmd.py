"""`ermtrace analyze`, `compare` and `sweep`: the commands that write reports.

Exit codes: 0 ok, 1 the analysis failed, 2 bad input (a one-line ``error:``
message on stderr; nothing is written).
"""

from __future__ import annotations

import json
import re
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from ermtrace.cli.options import config_option, config_parameters, echo_warning, with_options
from ermtrace.config import AnalysisConfig
from ermtrace.errors import InputError

MapOpt = Annotated[
    Path | None,
    typer.Option("--map", help="TOML mapping file for logs that do not follow simgen's names."),
]
TestOpt = Annotated[
    Path | None,
    typer.Option(
        "--test",
        help="Test set: any supported log, or a CSV/Parquet table with dist, ang, action, label.",
    ),
]
ForceOpt = Annotated[bool, typer.Option("--force", help="Replace an existing output folder.")]
QuietOpt = Annotated[
    bool, typer.Option("--quiet", "-q", help="Print nothing but errors (and --json).")
]
JsonOpt = Annotated[
    bool, typer.Option("--json", help="Print a machine-readable summary on stdout.")
]
LogArg = Annotated[
    Path, typer.Argument(help="The log: MCAP, ROS 1 bag, ROS 2 bag folder, CSV or Parquet.")
]
if TYPE_CHECKING:
    from ermtrace.report.build import SliceReport

    StrategyOpt = list[str] | None
else:  # typer reads the option from the config's field
    StrategyOpt = config_option(AnalysisConfig, "strategies")


def _log_inputs(map_file: MapOpt = None, test: TestOpt = None) -> None:
    """The inputs of analyze and compare beside the log (template for ``with_options``)."""


def _force(force: ForceOpt = False) -> None:
    """Template for ``with_options``."""


def _output(quiet: QuietOpt = False, json_out: JsonOpt = False) -> None:
    """What every report-writing command prints (template for ``with_options``)."""


def register(app: typer.Typer, config: type[AnalysisConfig] = AnalysisConfig) -> None:
    """Add analyze, compare and sweep to the app, their analysis options those of
    ``config``'s fields (``ermtrace/config.py``): its help, flags and defaults."""
    for name, command in _commands(config).items():
        app.command(name)(command)


def _commands(config: type[AnalysisConfig]) -> dict[str, Callable[..., None]]:
    """The three commands, with ``config``'s fields as their analysis options."""

    def options(command: str, before: Sequence[Any], skip: Sequence[str] = ()) -> Any:
        # the config's sections, with the command's own options between them
        own_inputs, own_execution = before
        return with_options(
            config_parameters(config, command, "model", skip),
            *own_inputs,
            config_parameters(config, command, "execution", skip),
            *own_execution,
            _force,
            config_parameters(config, command, "run", skip),
            _output,
        )

    @options("analyze", ([_log_inputs], []), skip=["strategies"])
    def analyze(
        log: LogArg,
        strategies: StrategyOpt = None,
        out: Annotated[
            Path | None,
            typer.Option("--out", "-o", help="Report folder (default: <log name>-report)."),
        ] = None,
        **options: Any,
    ) -> None:
        """Replay the LEARNING-LOOP over a log and write a report folder.

        The folder holds report.json, pairs.parquet (every pair ERM evaluated),
        curves.csv/.parquet, runs.csv and a self-contained report.html (learning
        curves, final groups, one merge tree per slice).
        """
        _run_log_command("analyze", config, log, out, strategies=strategies, **options)

    @options("compare", ([_log_inputs], []))
    def compare(
        log: LogArg,
        out: Annotated[
            Path | None,
            typer.Option("--out", "-o", help="Report folder (default: <log name>-compare)."),
        ] = None,
        **options: Any,
    ) -> None:
        """All strategies on one log: one plot, one table (Oracle only with ground truth)."""
        _run_log_command("compare", config, log, out, **options)

    @options("sweep", ([], [_sweep_runs]))
    def sweep(
        scenario: Annotated[
            str | None,
            typer.Option(
                "--scenario",
                help="simgen scenario: the paper's 1B, 2B, 4B, 4B4R, 4B8R, the conflicting 4B4C, or any <boxes>B[<robots>R][<shadows>C] such as 3B6R; -s<N>: mobile robots at N x the learner's speeds (4B4R-s3); -nofs: a learner without collision foresight.",
            ),
        ] = None,
        robot_speed: Annotated[
            float | None,
            typer.Option(
                "--robot-speed",
                metavar="N",
                help="With --scenario: its mobile robots move N times as fast as the learner (default 12; 3 gives the slower robots of simgen before 12 became the default), named like 4B4R-s3.",
            ),
        ] = None,
        scenario_file: Annotated[
            Path | None,
            typer.Option(
                "--scenario-file",
                help="simgen TOML scenario file (docs/simgen.md) instead of --scenario.",
            ),
        ] = None,
        repetitions: Annotated[
            int,
            typer.Option(
                "--repetitions", "-r", min=1, help="simgen runs (seeds seed, seed+1, ...)."
            ),
        ] = 100,
        actions: Annotated[
            int, typer.Option("--actions", min=1, help="Actions per simgen run.")
        ] = 100,
        logs: Annotated[
            Path | None,
            typer.Option(
                "--logs", help="A folder of logs instead of simgen runs (one repetition per log)."
            ),
        ] = None,
        map_file: MapOpt = None,
        **options: Any,
    ) -> None:
        """Mean learning curves with 95% confidence intervals over many runs.

        Either simgen runs of a scenario across seeds, or every log in a folder; all
        strategies by default. Finished repetitions are cached, so an interrupted sweep
        picks up where it stopped.
        """
        _run_sweep(
            config,
            scenario,
            scenario_file,
            repetitions,
            actions,
            logs,
            map_file,
            options,
            robot_speed,
        )

    return {"analyze": analyze, "compare": compare, "sweep": sweep}


def _sweep_runs(
    scheduler: Annotated[
        str | None,
        typer.Option(
            "--scheduler",
            help="Dask scheduler address (tcp://host:8786) to run repetitions on a cluster.",
        ),
    ] = None,
    cache: Annotated[
        Path | None,
        typer.Option(
            "--cache",
            help="Cache folder of finished repetitions (default ~/.cache/ermtrace/sweep).",
        ),
    ] = None,
    no_cache: Annotated[
        bool, typer.Option("--no-cache", help="Compute every repetition; cache nothing.")
    ] = False,
    out: Annotated[
        Path | None,
        typer.Option(
            "--out", "-o", help="Report folder (default: sweep-<scenario or folder>-<learner>)."
        ),
    ] = None,
) -> None:
    """Where sweep's repetitions run and its report goes (template for ``with_options``)."""


# --------------------------------------------------------------------------- analyze / compare


def _run_log_command(
    command: str,
    config: type[AnalysisConfig],
    log: Path,
    out: Path | None,
    *,
    map_file: Path | None,
    test: Path | None,
    force: bool,
    quiet: bool,
    json_out: bool,
    **options: Any,
) -> None:
    from ermtrace import pipeline
    from ermtrace.report.writer import check_target

    if not log.exists():
        raise InputError(log, "no such file or folder")
    out = out or Path(f"{_safe_stem(log)}-{'report' if command == 'analyze' else 'compare'}")
    check_target(out, force)
    cfg = config.from_cli(options)
    on_warning = None if quiet else lambda w: echo_warning(log, w)
    with _SliceProgress(not quiet) as bar:
        run = pipeline.analyze if command == "analyze" else pipeline.compare
        result = run(
            log,
            mapping=map_file,
            test=test,
            config=cfg,
            progress=bar.slices,
            search_progress=bar.search,
            on_warning=on_warning,
        )
    result.write(out, force=force)
    report = result.document
    if not quiet:
        log_info = report["log"]
        from ermtrace.errors import printable

        typer.echo(
            printable(
                f"{log}: {len(log_info['objects'])} objects, {log_info['steps']} steps, "
                f"learner {cfg.learner}; evaluation: {report['evaluation']['description']}",
                limit=1 << 20,
            ),
            err=json_out,
        )
    _print_summary(report, out, quiet, json_out)


# --------------------------------------------------------------------------- sweep


def _run_sweep(
    config: type[AnalysisConfig],
    scenario: str | None,
    scenario_file: Path | None,
    repetitions: int,
    actions: int,
    logs: Path | None,
    map_file: Path | None,
    options: dict[str, Any],
    robot_speed: float | None = None,
) -> None:
    from ermtrace import pipeline
    from ermtrace.report.writer import check_target

    force: bool = options.pop("force")
    quiet: bool = options.pop("quiet")
    json_out: bool = options.pop("json_out")
    scheduler: str | None = options.pop("scheduler")
    cache: Path | None = options.pop("cache")
    no_cache: bool = options.pop("no_cache")
    out: Path | None = options.pop("out")
    if sum(x is not None for x in (scenario, scenario_file, logs)) != 1:
        raise InputError(None, "give one of --scenario, --scenario-file or --logs FOLDER")
    cfg = config.from_cli(options)
    if robot_speed is not None:
        from ermtrace.repetitions import with_robot_speed

        scenario = with_robot_speed(scenario, robot_speed, scenario_file or logs)  # 4B4R-s3
    if scenario_file is not None:
        from simgen.scenarios import load_file

        name = load_file(scenario_file).name  # validates the file (InputError)
    else:
        name = scenario if scenario is not None else Path(logs or ".").name
    out = out or Path(f"sweep-{_safe(name)}-{_safe(cfg.learner)}")
    check_target(out, force)
    result = pipeline.sweep(
        scenario,
        scenario_file=scenario_file,
        logs=logs,
        repetitions=repetitions,
        actions=actions,
        mapping=map_file,
        scheduler=scheduler,
        cache=False if no_cache else (cache or True),
        progress=not quiet,
        config=cfg,
    )
    result.write(out, force=force)
    if not quiet:
        typer.echo(
            f"{result.computed} repetitions computed, "
            f"{len(result.document['repetitions']) - result.computed} from the cache",
            err=True,
        )
    _print_summary(result.document, out, quiet, json_out)


# --------------------------------------------------------------------------- helpers


class _SliceProgress:
    """A transient progress bar over the slices on a terminal's stderr, with the pair
    search of the slice under way (ERM's pairs evaluated and merges made); elsewhere
    nothing (``slices`` and ``search`` are then None)."""

    def __init__(self, enabled: bool) -> None:
        self.enabled = enabled
        self._bar: Any = None
        self._task: Any = None
        self.slices: Callable[[int, int], None] | None = None
        self.search: Callable[[int, int], None] | None = None

    def __enter__(self) -> _SliceProgress:
        if not self.enabled:
            return self
        from rich.console import Console
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
        )

        console = Console(stderr=True)
        if not console.is_terminal:  # logs and pipes get the summary only
            return self
        self._bar = Progress(
            TextColumn("slices"),
            BarColumn(),
            MofNCompleteColumn(),
            TimeElapsedColumn(),
            TextColumn("{task.fields[search]}"),
            console=console,
            transient=True,
        )
        self._bar.start()
        self._task = self._bar.add_task("replay", total=None, search="")
        self.slices, self.search = self._slices, self._search
        return self

    def _slices(self, done: int, total: int) -> None:
        self._bar.update(self._task, completed=done, total=total, search="")

    def _search(self, evaluated: int, merges: int) -> None:
        self._bar.update(self._task, search=f"ERM: {evaluated:,} pairs, {merges:,} merges")

    def __exit__(self, *exc: object) -> None:
        if self._bar is not None:
            self._bar.stop()


def _safe(text: str) -> str:
    """A file-name-safe rendering of a user-given name (never of log content)."""
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", text).strip("._") or "run"


def _safe_stem(path: Path) -> str:
    return _safe(path.name.removesuffix(path.suffix) if path.is_file() else path.name)


def _print_summary(report: dict[str, Any], out: Path, quiet: bool, json_out: bool) -> None:
    """The short summary: final groups (with purity), CA per slice, where the report is.
    ``report`` is the report document (``Analysis.document``: its slices typed)."""
    last: dict[str, SliceReport] = {}
    for s in report["slices"]:
        if s.strategy not in last or s.actions > last[s.strategy].actions:
            last[s.strategy] = s
    if json_out:
        summary = {
            "report": str(out),
            "command": report["command"],
            "evaluation": report["evaluation"]["source"],
            "final": {
                k: {
                    "actions": v.actions,
                    "groups": v.groups,
                    "purity": v.purity,
                    "box_average": v.box_average,
                }
                for k, v in last.items()
            },
            "curves": report["curves"],
        }
        if report.get("repetitions"):
            summary["repetitions"] = len(report["repetitions"])
        sys.stdout.write(json.dumps(summary, indent=2, allow_nan=False) + "\n")
    if quiet:
        return
    from rich.console import Console
    from rich.table import Table
    from rich.text import Text

    from ermtrace.errors import printable

    console = Console(stderr=json_out, highlight=False)
    behaviours = (report.get("log") or {}).get("behaviours") or {}
    shown = [s for s in ("ERM", "Oracle") if s in last] or list(last)[:1]
    for strategy in shown[:1]:
        s = last[strategy]
        table = Table(title=f"{strategy}: final groups after {s.actions} actions")
        table.add_column("group", justify="right")
        table.add_column("members")
        table.add_column("size", justify="right")
        if behaviours:
            table.add_column("purity", justify="right")
        from ermtrace.report.build import group_purity

        for index, group in enumerate(s.groups, start=1):
            # object names come from the log: a NUL or an escape sequence is shown escaped
            members = Text(
                ", ".join(printable(m) for m in group[:12])
                + (f", … (+{len(group) - 12})" if len(group) > 12 else "")
            )
            row: list[Any] = [str(index), members, str(len(group))]
            if behaviours:
                p = group_purity(group, behaviours)
                row.append("–" if p is None else f"{p:.2f}")
            table.add_row(*row)
        console.print(table)
    repetitions = report.get("repetitions") or []
    if repetitions:
        table = Table(title=f"final groups over {len(repetitions)} repetitions")
        table.add_column("strategy")
        table.add_column("mean groups", justify="right")
        table.add_column("mean purity", justify="right")
        from ermtrace.report.curves import strategy_sort_key

        names = sorted({k for r in repetitions for k in r["final_groups"]}, key=strategy_sort_key)
        for strategy in names:
            counts = [
                len(r["final_groups"][strategy])
                for r in repetitions
                if strategy in r["final_groups"]
            ]
            purities = [
                p
                for r in repetitions
                if (p := (r.get("final_purity") or {}).get(strategy)) is not None
            ]
            table.add_row(
                strategy,
                f"{sum(counts) / len(counts):.2f}",
                f"{sum(purities) / len(purities):.3f}" if purities else "–",
            )
        console.print(table)
    curves = report["curves"]
    if curves:
        strategies = list(dict.fromkeys(c["strategy"] for c in curves))
        spread = (
            ", mean ± 95% CI half-width" if any(c["ci_low"] is not None for c in curves) else ""
        )
        table = Table(title=f"CA per slice ({report['evaluation']['source']}{spread})")
        table.add_column("actions", justify="right")
        for strategy in strategies:
            table.add_column(strategy, justify="right")
        cell = {(c["strategy"], c["actions"]): c for c in curves}
        for a in sorted({c["actions"] for c in curves}):
            row = [str(a)]
            for strategy in strategies:
                c = cell.get((strategy, a))
                if c is None or c["ca_mean"] is None:
                    row.append("–")
                elif c["ci_low"] is None:
                    row.append(f"{c['ca_mean']:.3f}")
                else:
                    row.append(f"{c['ca_mean']:.3f} ±{(c['ci_high'] - c['ci_low']) / 2:.3f}")
            table.add_row(*row)
        console.print(table)
    typer.echo(f"report: {printable(str(out / 'report.html'))}", err=json_out)
