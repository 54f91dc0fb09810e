"""The `simgen` command: simulate runs and write logs; `simgen testgrid` writes the test set.

Bad input (unknown scenario, bad counts, malformed scenario file, unwritable output)
prints one line `error: ...` and exits 2; nothing is left half-written.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer
from typer import Abort, Exit

from ermtrace.errors import InputError

if TYPE_CHECKING:
    from rich.progress import Progress

    from simgen.scenarios import Scenario

try:  # recent typer vendors click as typer._click
    from typer._click.exceptions import ClickException
except ImportError:  # pragma: no cover - older typer uses click itself
    from click.exceptions import ClickException  # type: ignore[assignment,no-redef,unused-ignore]

app = typer.Typer(
    add_completion=False,
    no_args_is_help=False,
    invoke_without_command=True,
    help="Simulate the paper's arena (pymunk) and write synthetic robot logs (MCAP, Parquet, ...).",
)

MAX_REPETITIONS = 10_000
PROGRESS_MIN_ACTIONS = 500  # show a progress bar when a command simulates at least this many


def _output_paths(output: Path | None, fmt: str | None, repetitions: int) -> tuple[list[Path], str]:
    from simgen import writers

    if fmt is not None and fmt not in writers.formats():
        raise InputError(
            None, f"unknown format {fmt!r} (available: {', '.join(writers.formats())})"
        )
    if output is None:
        output = Path("run" + writers.default_suffix(fmt or "mcap"))
    fmt = fmt or writers.infer_format(output)
    if repetitions == 1:
        return [output], fmt
    stem, suffix = writers.split_suffix(output)
    width = max(3, len(str(repetitions - 1)))
    return [output.with_name(f"{stem}-{k:0{width}d}{suffix}") for k in range(repetitions)], fmt


def _check_writable(path: Path) -> None:
    """Fail before simulating when the output cannot be written."""
    import tempfile

    parent = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        raise InputError(
            path, "output path is an existing directory; remove it or choose another name"
        )
    try:
        parent.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=parent):
            pass
    except (FileExistsError, NotADirectoryError):
        raise InputError(
            path, "cannot write here: a parent of the output is not a directory"
        ) from None
    except OSError as exc:
        raise InputError(path, f"cannot write here: {exc.strerror or exc}") from None


def _scenario(
    scenario: str | None,
    boxes: int | None,
    robots: int | None,
    scenario_file: Path | None,
    shadows: int | None = None,
    no_foresight: bool = False,
    arena_size: float | None = None,
    view_range: float | None = None,
    view_angle: float | None = None,
    robot_speed: float | None = None,
) -> Scenario:
    from simgen import scenarios
    from simgen.observe import MAX_RANGE, FieldOfView

    counts = boxes is not None or robots is not None or shadows is not None
    given = sum(x is not None for x in (scenario, scenario_file)) + counts
    if given == 0:
        raise InputError(
            None,
            "give --scenario (1B, 2B, 4B, 4B4R, 4B8R, 4B4C), --boxes/--robots/--shadows, "
            "or --scenario-file",
        )
    if given > 1:
        raise InputError(
            None, "--scenario, --boxes/--robots/--shadows and --scenario-file exclude each other"
        )
    # the fit is checked once, in the arena the options give
    if scenario_file is not None:
        if robot_speed is not None:
            raise InputError(
                scenario_file,
                "--robot-speed applies to --scenario and --boxes/--robots worlds; "
                "a scenario file gives each robot group its own speed",
            )
        world = scenarios.load_file(scenario_file, check=False)
    elif scenario is not None:
        world = scenarios.builtin(scenario, robot_speed)
    else:
        speed = scenarios.MOBILE_SPEED_FACTOR if robot_speed is None else robot_speed
        world = scenarios.from_counts(
            boxes or 0, robots or 0, speed, shadows=shadows or 0, check=False
        )
    if no_foresight and world.learner_foresight:
        import dataclasses

        world = dataclasses.replace(
            world, name=world.name + scenarios.NO_FORESIGHT_SUFFIX, learner_foresight=False
        )
    view = None
    if view_range is not None or view_angle is not None:
        if view_range is not None and not 0 < view_range <= MAX_RANGE:
            raise InputError(
                None, f"--view-range must be in (0, {MAX_RANGE:g}] m, got {view_range:g}"
            )
        if view_angle is not None and not 0 < view_angle <= 360:
            raise InputError(None, f"--view-angle must be in (0, 360] degrees, got {view_angle:g}")
        old = world.view or FieldOfView()
        view = FieldOfView(
            old.range if view_range is None else view_range,
            old.angle if view_angle is None else view_angle,
        )
    try:
        return scenarios.with_world(world, arena_size, view)
    except InputError as exc:
        raise InputError(scenario_file, exc.message) from None


def _progress(total: int, enabled: bool) -> Progress:
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeRemainingColumn,
    )

    return Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeRemainingColumn(),
        disable=not enabled,
        transient=False,
        console=Console(stderr=True),
    )


@app.callback()
def run(
    ctx: typer.Context,
    scenario: Annotated[
        str | None,
        typer.Option(
            "--scenario",
            "-s",
            help="Paper scenario: 1B, 2B, 4B, 4B4R, 4B8R; or 4B4C (with shadow robots); "
            "-s<N>: mobile robots at N x the learner's speeds (4B4R-s3); -nofs: no foresight.",
        ),
    ] = None,
    boxes: Annotated[
        int | None, typer.Option(help="Number of boxes (instead of --scenario).")
    ] = None,
    robots: Annotated[
        int | None, typer.Option(help="Number of other mobile robots (instead of --scenario).")
    ] = None,
    shadows: Annotated[
        int | None,
        typer.Option(
            help="Number of shadow robots, whose labels contradict the boxes' (instead of --scenario)."
        ),
    ] = None,
    robot_speed: Annotated[
        float | None,
        typer.Option(
            "--robot-speed",
            metavar="N",
            help="The mobile robots move N times as fast as the learner (default 12; "
            "3 gives the slower robots of simgen before 12 became the default). Shadow robots "
            "keep theirs.",
        ),
    ] = None,
    no_foresight: Annotated[
        bool,
        typer.Option(
            "--no-foresight",
            help="The learner reacts with its bumper only, without avoiding actions it foresees would collide.",
        ),
    ] = False,
    scenario_file: Annotated[
        Path | None,
        typer.Option("--scenario-file", help="TOML scenario file (see docs/simgen.md)."),
    ] = None,
    arena_size: Annotated[
        float | None,
        typer.Option(
            "--arena-size",
            metavar="M",
            help="Side of the square arena in metres (default 2, the paper's; room for more objects).",
        ),
    ] = None,
    view_range: Annotated[
        float | None,
        typer.Option(
            "--view-range",
            metavar="M",
            help="The learner sees objects within M metres only (default: the whole arena).",
        ),
    ] = None,
    view_angle: Annotated[
        float | None,
        typer.Option(
            "--view-angle",
            metavar="DEG",
            help="The learner sees objects within DEG/2 degrees of its heading only (default 360).",
        ),
    ] = None,
    actions: Annotated[int, typer.Option(help="Learner actions per run.")] = 100,
    seed: Annotated[int, typer.Option(help="Seed of the first run; run k uses seed + k.")] = 0,
    repetitions: Annotated[
        int, typer.Option("--repetitions", "-k", help="Number of runs (files NAME-000.EXT, ...).")
    ] = 1,
    output: Annotated[
        Path | None, typer.Option("--output", "-o", help="Output file (default run.mcap).")
    ] = None,
    fmt: Annotated[
        str | None, typer.Option("--format", help="mcap, parquet, ... (default: from the suffix).")
    ] = None,
    pose_rate: Annotated[
        int, typer.Option(help="Pose messages per second (must divide 120).")
    ] = 30,
    no_testgrid: Annotated[
        bool, typer.Option("--no-testgrid", help="Do not ship the dense test set.")
    ] = False,
    start_time: Annotated[
        float | None,
        typer.Option(
            "--start-time",
            help="Unix time (s) of the run's start; message logs are stamped from it "
            "(default 1704067200 = 2024-01-01T00:00:00Z, recorded in the metadata).",
        ),
    ] = None,
) -> None:
    """Simulate K runs of a scenario and write one log per run."""
    if ctx.invoked_subcommand is not None:
        return
    from simgen.run import MAX_ACTIONS, simulate
    from simgen.writers import write

    if not 1 <= actions <= MAX_ACTIONS:
        raise InputError(None, f"--actions must be in 1..{MAX_ACTIONS}, got {actions}")
    if not 1 <= repetitions <= MAX_REPETITIONS:
        raise InputError(None, f"--repetitions must be in 1..{MAX_REPETITIONS}, got {repetitions}")
    if seed < 0:
        raise InputError(None, f"--seed must be non-negative, got {seed}")
    start_ns = None
    if start_time is not None:
        if not 0 <= start_time <= 4_102_444_800:  # no later than 2100-01-01
            raise InputError(
                None, f"--start-time must be Unix seconds in 0..4102444800, got {start_time:g}"
            )
        start_ns = round(start_time * 1_000_000_000)
    world = _scenario(
        scenario,
        boxes,
        robots,
        scenario_file,
        shadows,
        no_foresight,
        arena_size,
        view_range,
        view_angle,
        robot_speed,
    )
    paths, fmt_name = _output_paths(output, fmt, repetitions)
    for p in paths[:1]:
        _check_writable(p)
    total = actions * repetitions
    with _progress(total, total >= PROGRESS_MIN_ACTIONS and sys.stderr.isatty()) as bar:
        task = bar.add_task(f"simgen {world.name}", total=total)
        for k, path in enumerate(paths):
            done = k * actions

            def tick(step: int, done: int = done) -> None:
                bar.update(task, completed=done + min(step, actions))

            sim = simulate(
                world,
                actions=actions,
                seed=seed + k,
                pose_rate_hz=pose_rate,
                testgrid=not no_testgrid,
                progress=tick,
                start_time_ns=start_ns,
            )
            write(sim, path, fmt_name)
            print(
                f"wrote {path} ({world.name}, seed {seed + k}, {actions} actions, {fmt_name})",
                flush=True,
            )


@app.command("testgrid")
def testgrid_cmd(
    output: Annotated[
        Path, typer.Option("--output", "-o", help="Output .parquet or .csv file.")
    ] = Path("testgrid.parquet"),
) -> None:
    """Write the dense test set (10 x 10 positions x 12 headings x 3 actions around a box)."""
    from ermtrace.files import atomic_paths
    from simgen.testgrid import testgrid

    suffix = output.suffix.lower()
    if suffix not in (".parquet", ".csv"):
        raise InputError(output, "the test grid is written as .parquet or .csv")
    _check_writable(output)
    grid = testgrid()
    with atomic_paths(output) as (tmp,):
        if suffix == ".csv":
            grid.to_csv(tmp, index=False)
        else:
            grid.to_parquet(tmp, index=False)
    counts = grid["label"].value_counts()
    print(
        f"wrote {output} ({len(grid)} examples: {counts.get('+', 0)} '+', {counts.get('-', 0)} '-')"
    )


def main(argv: list[str] | None = None) -> int:
    """Console entry point; returns the exit code (0, or 2 on bad input)."""
    command = typer.main.get_command(app)
    try:
        command.main(
            args=argv if argv is not None else sys.argv[1:],
            prog_name="simgen",
            standalone_mode=False,
        )
    except InputError as exc:
        print(f"error: {exc.one_line()}", file=sys.stderr)
        return 2
    except Abort:
        print("error: interrupted", file=sys.stderr)
        return 130
    except Exit as exc:
        return int(exc.exit_code or 0)
    except ClickException as exc:
        print(f"error: {' '.join(exc.format_message().split())}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
