"""``ermtrace inspect LOG`` and ``ermtrace convert LOG -o trace.parquet``."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Any

import typer

from ermtrace.cli.options import with_options
from ermtrace.errors import InputError

MapOpt = Annotated[Path | None, typer.Option("--map", help="TOML mapping file (same keys as the options).")]
RobotTopic = Annotated[str | None, typer.Option(help="Robot pose topic (default /robot/pose).")]
Objects = Annotated[
    list[str] | None,
    typer.Option(help="Object pose topics: a glob such as '/mocap/*/pose' or topic names; repeatable."),
]
RobotFrame = Annotated[str | None, typer.Option(help="tf child frame of the robot (poses from /tf).")]
ObjectFrames = Annotated[list[str] | None, typer.Option(help="tf child frames (globs) of the objects; repeatable.")]
WorldFrame = Annotated[str | None, typer.Option(help="Keep only transforms whose parent is this frame.")]
TfTopic = Annotated[list[str] | None, typer.Option(help="tf topics (default /tf, /tf_static); repeatable.")]
ActionTopic = Annotated[str | None, typer.Option(help="std_msgs/String action topic (default /robot/action).")]
CmdVelTopic = Annotated[str | None, typer.Option(help="Twist topic to discretise into actions instead.")]
DeadBand = Annotated[float | None, typer.Option(help="|angular.z| (rad/s) at or below which cmd_vel is 'straight' (default 0.05).")]
CmdVelSteps = Annotated[str | None, typer.Option(help="'change' (a step when the action changes) or 'message'.")]
StepPeriod = Annotated[float | None, typer.Option(help="With cmd_vel: also start a step every this many seconds.")]
BumperTopic = Annotated[str | None, typer.Option(help="std_msgs/Bool collision-avoidance topic (default /robot/bumper).")]
Rename = Annotated[list[str] | None, typer.Option(help="Rename an object: 'raw=new'; repeatable.")]
Behaviours = Annotated[Path | None, typer.Option(help="Behaviour labels (object -> class): TOML, JSON or CSV.")]
MaxAge = Annotated[float | None, typer.Option(help="Seconds: a sample farther than this from a step start is a gap (default 0.2).")]
Stamp = Annotated[str | None, typer.Option(help="Pose time: 'header' stamps (default) or 'log' (recording) time.")]


def _build(**kw: Any) -> Any:
    """The Mapping from ``--map`` and the options given on the command line."""
    from ermtrace.ingest import build_mapping

    renames = None
    if kw.get("rename"):
        renames = {}
        for item in kw["rename"]:
            raw, sep, new = item.partition("=")
            if not sep or not raw or not new:
                raise InputError(None, f"--rename expects raw=new, got {item!r}")
            renames[raw] = new
    behaviours = kw.get("behaviours")
    return build_mapping(
        kw.get("map_file"),
        robot_topic=kw.get("robot_topic"),
        objects=tuple(kw.get("objects") or ()) or None,
        robot_frame=kw.get("robot_frame"),
        object_frames=tuple(kw.get("object_frames") or ()) or None,
        world_frame=kw.get("world_frame"),
        tf_topics=tuple(kw.get("tf_topic") or ()) or None,
        action_topic=kw.get("action_topic"),
        cmd_vel_topic=kw.get("cmd_vel_topic"),
        dead_band=kw.get("dead_band"),
        cmd_vel_steps=kw.get("cmd_vel_steps"),
        step_period=kw.get("step_period"),
        bumper_topic=kw.get("bumper_topic"),
        renames=renames,
        behaviours_file=str(behaviours) if behaviours else None,
        max_age=kw.get("max_age"),
        stamp=kw.get("stamp"),
    )


def _summary(result: Any) -> dict[str, Any]:
    obs = result.observations
    steps = int(obs["step"].nunique()) if len(obs) else 0
    return {
        "source": result.source,
        "time_span_s": result.time_span,
        "topics": [
            {"topic": t.topic, "type": t.msgtype, "count": t.count, "encoding": t.encoding} for t in result.topics
        ],
        "resolved": result.resolved,
        "actions": len(result.actions),
        "steps_observed": steps,
        "objects": {
            str(o): {"rows": int(n), "examples": int(result.examples.get(str(o), 0))}
            for o, n in obs.groupby("object").size().items()
        },
        "behaviours": result.behaviours,
        "gaps": result.gaps,
        "test_set_rows": None if result.test_set is None else len(result.test_set),
        "metadata_keys": sorted(result.metadata),
        "warnings": result.warnings,
    }


def _print_summary(s: dict[str, Any]) -> None:
    src = s["source"]
    typer.echo(f"{src['path']}  ({src['format']}, {src['size_bytes']} bytes, sha256 {src['sha256'][:12]})")
    if s["time_span_s"]:
        a, b = s["time_span_s"]
        typer.echo(f"time span: {a:.3f} .. {b:.3f} s ({b - a:.3f} s)")
    if s["topics"]:
        typer.echo("topics:")
        w = max(len(t["topic"]) for t in s["topics"])
        wt = max(len(t["type"]) for t in s["topics"])
        wc = max(len(str(t["count"])) for t in s["topics"])
        for t in s["topics"]:
            typer.echo(f"  {t['topic']:<{w}}  {t['type']:<{wt}}  {t['count']:>{wc}} msgs  [{t['encoding']}]")
    typer.echo("mapping resolved to:")
    for k, v in s["resolved"].items():
        if isinstance(v, dict):
            typer.echo(f"  {k}:")
            for name, where in v.items():
                typer.echo(f"    {name} <- {where}")
        else:
            typer.echo(f"  {k}: {v}")
    typer.echo(f"actions: {s['actions']}; steps with observations: {s['steps_observed']}; gaps: {s['gaps']}")
    if s["objects"]:
        typer.echo("objects (rows, examples, behaviour):")
        beh = s["behaviours"] or {}
        for name, d in s["objects"].items():
            typer.echo(f"  {name}: {d['rows']} rows, {d['examples']} examples, {beh.get(name, '-')}")
    if s["test_set_rows"] is not None:
        typer.echo(f"test set: {s['test_set_rows']} examples")
    if s["metadata_keys"]:
        typer.echo("metadata: " + ", ".join(s["metadata_keys"]))
    for w in s["warnings"]:
        typer.echo(f"warning: {w}")


def _mapping_options(
    map_file: MapOpt = None,
    robot_topic: RobotTopic = None,
    objects: Objects = None,
    robot_frame: RobotFrame = None,
    object_frames: ObjectFrames = None,
    world_frame: WorldFrame = None,
    tf_topic: TfTopic = None,
    action_topic: ActionTopic = None,
    cmd_vel_topic: CmdVelTopic = None,
    dead_band: DeadBand = None,
    cmd_vel_steps: CmdVelSteps = None,
    step_period: StepPeriod = None,
    bumper_topic: BumperTopic = None,
    rename: Rename = None,
    behaviours: Behaviours = None,
    max_age: MaxAge = None,
    stamp: Stamp = None,
) -> None:
    """The mapping options of inspect and convert (template for ``with_options``)."""


@with_options(_mapping_options)
def inspect_cmd(
    log: Annotated[Path, typer.Argument(help="MCAP, ROS 1 .bag, ROS 2 bag directory, CSV or Parquet.")],
    as_json: Annotated[bool, typer.Option("--json", help="Print the summary as JSON.")] = False,
    **mapping: Any,
) -> None:
    """Topics, types, counts, time span, what the mapping resolved to, steps and examples per
    object, and warnings (gaps, time going backwards, objects never seen)."""
    from ermtrace.ingest import inspect

    result = inspect(log, _build(**mapping))
    summary = _summary(result)
    if as_json:
        typer.echo(json.dumps(summary, indent=2, default=str))
    else:
        _print_summary(summary)


@with_options(_mapping_options)
def convert_cmd(
    log: Annotated[Path, typer.Argument(help="MCAP, ROS 1 .bag, ROS 2 bag directory, CSV or Parquet.")],
    output: Annotated[Path, typer.Option("-o", "--output", help="Output file, e.g. trace.parquet.")],
    **mapping: Any,
) -> None:
    """Any supported log to the canonical Parquet: observations in OUTPUT, poses in
    OUTPUT's ``.poses.parquet`` sibling, the test set in ``.testgrid.parquet``."""
    from ermtrace.ingest import load
    from ermtrace.ingest.canonical import write_canonical

    if output.suffix != ".parquet":
        raise InputError(output, "output must end in .parquet")
    if output.exists() and output.resolve() == log.resolve():
        raise InputError(output, "output would overwrite the input")
    result = load(log, _build(**mapping))
    written = write_canonical(result, output)
    for w in result.warnings:
        typer.echo(f"warning: {w}", err=True)
    for p in written:
        typer.echo(f"wrote {p}")


def register(app: typer.Typer) -> None:
    """Add ``inspect`` and ``convert`` to the app."""
    app.command("inspect")(inspect_cmd)
    app.command("convert")(convert_cmd)
