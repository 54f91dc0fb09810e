"""``ermtrace inspect LOG`` and ``ermtrace convert LOG -o trace.parquet``."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Any

import typer

from ermtrace.cli.options import echo_warning, with_options
from ermtrace.errors import InputError

MapOpt = Annotated[
    Path | None, typer.Option("--map", help="TOML mapping file (same keys as the options).")
]
RobotTopic = Annotated[str | None, typer.Option(help="Robot pose topic (default /robot/pose).")]
Objects = Annotated[
    list[str] | None,
    typer.Option(
        help="Object pose topics: a glob such as '/mocap/*/pose' or topic names; repeatable."
    ),
]
RobotFrame = Annotated[
    str | None, typer.Option(help="tf child frame of the robot (poses from /tf).")
]
ObjectFrames = Annotated[
    list[str] | None, typer.Option(help="tf child frames (globs) of the objects; repeatable.")
]
WorldFrame = Annotated[
    str | None, typer.Option(help="Keep only transforms whose parent is this frame.")
]
TfTopic = Annotated[
    list[str] | None, typer.Option(help="tf topics (default /tf, /tf_static); repeatable.")
]
ActionTopic = Annotated[
    str | None, typer.Option(help="std_msgs/String action topic (default /robot/action).")
]
ActionField = Annotated[
    str | None,
    typer.Option(
        help="Field of the action topic's messages holding the label (default data); "
        "any schema (a JSON or protobuf channel) then carries actions."
    ),
]
CmdVelTopic = Annotated[
    str | None, typer.Option(help="Twist topic to discretise into actions instead.")
]
DeadBand = Annotated[
    float | None,
    typer.Option(
        help="|angular.z| (rad/s) at or below which cmd_vel is 'straight' (default 0.05)."
    ),
]
CmdVelSteps = Annotated[
    str | None, typer.Option(help="'change' (a step when the action changes) or 'message'.")
]
StepPeriod = Annotated[
    float | None, typer.Option(help="With cmd_vel: also start a step every this many seconds.")
]
BumperTopic = Annotated[
    str | None,
    typer.Option(help="std_msgs/Bool collision-avoidance topic (default /robot/bumper)."),
]
BumperField = Annotated[
    str | None,
    typer.Option(help="Field of the bumper topic's messages holding the state (default data)."),
]
Rename = Annotated[list[str] | None, typer.Option(help="Rename an object: 'raw=new'; repeatable.")]
Behaviours = Annotated[
    Path | None, typer.Option(help="Behaviour labels (object -> class): TOML, JSON or CSV.")
]
MaxAge = Annotated[
    float | None,
    typer.Option(
        help="Seconds: a sample farther than this from a step start is a gap (default 0.2)."
    ),
]
Stamp = Annotated[
    str | None, typer.Option(help="Pose time: 'header' stamps (default) or 'log' (recording) time.")
]


def _build(**kw: Any) -> Any:
    """The mapping from ``--map`` and the options given on the command line."""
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
        lenient=True,
        robot_topic=kw.get("robot_topic"),
        objects=tuple(kw.get("objects") or ()) or None,
        robot_frame=kw.get("robot_frame"),
        object_frames=tuple(kw.get("object_frames") or ()) or None,
        world_frame=kw.get("world_frame"),
        tf_topics=tuple(kw.get("tf_topic") or ()) or None,
        action_topic=kw.get("action_topic"),
        action_field=kw.get("action_field"),
        cmd_vel_topic=kw.get("cmd_vel_topic"),
        dead_band=kw.get("dead_band"),
        cmd_vel_steps=kw.get("cmd_vel_steps"),
        step_period=kw.get("step_period"),
        bumper_topic=kw.get("bumper_topic"),
        bumper_field=kw.get("bumper_field"),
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
            {"topic": t.topic, "type": t.msgtype, "count": t.count, "encoding": t.encoding}
            for t in result.topics
        ],
        "resolved": result.resolved,
        "actions": len(result.actions),
        "steps_observed": steps,
        "steps_with_examples": _example_steps(obs),
        "objects": {
            str(o): {"rows": int(n), "examples": int(result.examples.get(str(o), 0))}
            for o, n in obs.groupby("object").size().items()
        },
        "behaviours": result.behaviours,
        "gaps": result.gaps,
        "test_set_rows": None if result.test_set is None else len(result.test_set),
        "metadata_keys": sorted(result.metadata),
        "warnings": [str(w) for w in result.warnings],
    }


def _example_steps(obs: Any) -> int:
    """Steps covered by examples, as ``analyze`` counts them: the last step that starts
    an example (an object observed there and at the next step), plus one."""
    if obs.empty:
        return 0
    pairs = set(zip(obs["object"], obs["step"], strict=True))
    starts = [s for o, s in pairs if (o, s + 1) in pairs]
    return int(max(starts)) + 1 if starts else 0


def _inspection_dict(ins: Any) -> dict[str, Any]:
    out: dict[str, Any] = {"source": ins.source}
    if ins.discovery is not None:
        out["discovery"] = ins.discovery.to_dict()
    if ins.result is not None:
        out.update({k: v for k, v in _summary(ins.result).items() if k != "source"})
    out["problems"] = ins.problems
    if ins.result is None:
        out["warnings"] = [str(w) for w in ins.container_warnings]
    return out


def _echo(text: str = "", **kwargs: Any) -> None:
    """``typer.echo`` with control characters escaped on each line: topic, frame and
    object names come from the log and may hold a NUL or an ANSI escape sequence."""
    from ermtrace.errors import printable

    lines = [printable(line, limit=1 << 30) for line in str(text).split("\n")]
    typer.echo("\n".join(lines), **kwargs)


def _print_discovery(d: dict[str, Any]) -> None:
    topics = d["topics"]
    starts = [t["first_s"] for t in topics if t["first_s"] is not None]
    t0 = min(starts) if starts else None
    if t0 is not None:
        t1 = max(t["last_s"] for t in topics if t["last_s"] is not None)
        _echo(
            f"recorded: {t0:.3f} .. {t1:.3f} s ({t1 - t0:.3f} s); topic spans below are from its start"
        )
    if topics:
        _echo("topics:")
        w = max(len(t["topic"]) for t in topics)
        wt = max(len(t["type"]) for t in topics)
        wc = max(len(str(t["count"])) for t in topics)
        for t in topics:
            rate = f"{t['rate_hz']:7.2f} Hz" if t["rate_hz"] else "        - "
            span = (
                f"{t['first_s'] - t0:8.3f} .. {t['last_s'] - t0:8.3f} s"
                if t0 is not None and t["first_s"] is not None
                else ""
            )
            _echo(
                f"  {t['topic']:<{w}}  {t['type']:<{wt}}  {t['count']:>{wc}} msgs  {rate}  {span}  [{t['encoding']}]"
            )
    if d["tf_frames"]:
        _echo("tf frames (parent -> child):")
        w = max(len(f"{e['parent']} -> {e['child']}") for e in d["tf_frames"])
        for e in d["tf_frames"]:
            edge = f"{e['parent']} -> {e['child']}"
            _echo(f"  {edge:<{w}}  {e['count']} msgs{'  static' if e['static'] else ''}")
    for topic, a in (d.get("arrays") or {}).items():
        ids = a["ids"]
        more = f", ... {a['more_ids']} more" if a["more_ids"] else ""
        _echo(
            f"objects on {topic} (up to {a['most_per_message']} a message): "
            + (", ".join(ids) + more if ids else "none seen")
        )
    _echo("roles (candidates, choice):")
    for name, r in d["roles"].items():
        label = {"robot": "robot pose"}.get(name, name)
        _echo(f"  {label}: {r['chosen'] or 'none'}  ({r['why']})")
        if r["candidates"] and (len(r["candidates"]) > 1 or r["chosen"] is None):
            cands = r["candidates"]
            more = f", ... {len(cands) - 10} more" if len(cands) > 10 else ""
            _echo(f"    candidates: {', '.join(cands[:10])}{more}")
        if name == "robot" and r.get("ranked"):
            _print_ranked(r)
        if name == "actions":
            for topic, labels in (r.get("labels") or {}).items():
                shown = ", ".join(f"{k} ({n})" for k, n in list(labels.items())[:10])
                _echo(f"    {topic} labels: {shown}")
        if name == "cmd_vel" and r.get("commands"):
            cp = r.get("command_period_s")
            _echo(
                f"    {r['commands']} commands"
                + (f", every {cp:.3g} s" if cp else "")
                + f"; {r['runs']} runs of one action; {r['steps']} steps with this mapping"
                + (
                    f"; runs last multiples of {r['suggested_step_period_s']:g} s"
                    if r.get("suggested_step_period_s")
                    else ""
                )
            )


def _print_ranked(r: dict[str, Any], limit: int = 10) -> None:
    """The robot's candidates best first, each with its score and evidence."""
    ranked = r["ranked"]
    sure = r.get("confidence")
    cmds = ", ".join(r.get("commands") or []) or "none found"
    _echo(
        f"    ranked by evidence ({'confidence ' + sure if sure else 'no choice'}; commands: {cmds}):"
    )
    w = max(len(c["candidate"]) for c in ranked[:limit])
    for i, c in enumerate(ranked[:limit], 1):
        _echo(
            f"      {i:>2}. {c['candidate']:<{w}}  {c['score']:5.2f}  {'; '.join(c['evidence']) or '-'}"
        )
    if len(ranked) > limit:
        _echo(f"      ... {len(ranked) - limit} more (--json lists them all)")


def _print_summary(s: dict[str, Any], header: bool = True) -> None:
    src = s["source"]
    if header:
        _echo(
            f"{src['path']}  ({src['format']}, {src['size_bytes']} bytes, sha256 {src['sha256'][:12]})"
        )
    if s["time_span_s"]:
        a, b = s["time_span_s"]
        _echo(f"time span: {a:.3f} .. {b:.3f} s ({b - a:.3f} s)")
    if s["topics"] and header:
        _echo("topics:")
        w = max(len(t["topic"]) for t in s["topics"])
        wt = max(len(t["type"]) for t in s["topics"])
        wc = max(len(str(t["count"])) for t in s["topics"])
        for t in s["topics"]:
            _echo(
                f"  {t['topic']:<{w}}  {t['type']:<{wt}}  {t['count']:>{wc}} msgs  [{t['encoding']}]"
            )
    _echo("mapping resolved to:")
    for k, v in s["resolved"].items():
        if k == "cmd_vel" and isinstance(v, dict):
            cp = v.get("command_period_s")
            period = v.get("step_period_s")
            _echo(
                f"  cmd_vel steps: {v['steps']} from {v['runs']} runs of one action"
                + (f" (a command every {cp:.3g} s)" if cp else "")
                + (
                    f", step_period {period:g} s: {v['ambiguous_runs']} ambiguous runs"
                    if period
                    else ", no step_period"
                )
                + f", {v['merged_steps']} short pieces merged"
            )
        elif k == "tf_chains" and isinstance(v, dict):
            for name, chain in v.items():
                _echo(f"  tf chain of {name}: {chain}")
        elif isinstance(v, dict):
            if v:
                _echo(f"  {k}:")
            for name, where in v.items():
                _echo(f"    {name} <- {where}")
        elif isinstance(v, list):
            _echo(f"  {k}: {', '.join(map(str, v)) if v else '-'}")
        else:
            _echo(f"  {k}: {v}")
    _echo(
        f"actions: {s['actions']}; steps with observations: {s['steps_observed']}; gaps: {s['gaps']}"
    )
    _echo(
        f"{s['steps_with_examples']} steps with examples, as analyze counts them "
        f"({s['actions']} action starts; the last starts no example)"
    )
    if s["objects"]:
        _echo("objects (rows, examples, behaviour):")
        beh = s["behaviours"] or {}
        for name, d in s["objects"].items():
            _echo(f"  {name}: {d['rows']} rows, {d['examples']} examples, {beh.get(name, '-')}")
    if s["test_set_rows"] is not None:
        _echo(f"test set: {s['test_set_rows']} examples")
    if s["metadata_keys"]:
        _echo("metadata: " + ", ".join(s["metadata_keys"]))
    for w in s["warnings"]:
        _echo(f"warning: {w}")


def _mapping_options(
    map_file: MapOpt = None,
    robot_topic: RobotTopic = None,
    objects: Objects = None,
    robot_frame: RobotFrame = None,
    object_frames: ObjectFrames = None,
    world_frame: WorldFrame = None,
    tf_topic: TfTopic = None,
    action_topic: ActionTopic = None,
    action_field: ActionField = None,
    cmd_vel_topic: CmdVelTopic = None,
    dead_band: DeadBand = None,
    cmd_vel_steps: CmdVelSteps = None,
    step_period: StepPeriod = None,
    bumper_topic: BumperTopic = None,
    bumper_field: BumperField = None,
    rename: Rename = None,
    behaviours: Behaviours = None,
    max_age: MaxAge = None,
    stamp: Stamp = None,
) -> None:
    """The mapping options of inspect and convert (template for ``with_options``)."""


@with_options(_mapping_options)
def inspect_cmd(
    log: Annotated[
        Path, typer.Argument(help="MCAP, ROS 1 .bag, ROS 2 bag directory, CSV or Parquet.")
    ],
    as_json: Annotated[bool, typer.Option("--json", help="Print the summary as JSON.")] = False,
    suggest_map: Annotated[
        bool,
        typer.Option(
            "--suggest-map",
            help="Print a commented starter mapping TOML (to edit and pass to --map).",
        ),
    ] = False,
    **mapping: Any,
) -> None:
    """Every topic (type, encoding, count, rate, time span), the tf frames, the candidates
    for each role (robot pose, objects, actions, cmd_vel, bumper) and which were chosen;
    then what the mapping resolved to, steps and examples per object, and warnings. A
    mapping that does not fit is listed problem by problem (exit 2)."""
    from ermtrace.ingest import inspect, suggest_mapping

    ins = inspect(log, _build(**mapping))
    if suggest_map:
        if ins.discovery is None:
            raise InputError(
                log, "--suggest-map needs a message log (MCAP or ROS bag); tables need no mapping"
            )
        _echo(suggest_mapping(ins.discovery, log), nl=False)
        return
    data = _inspection_dict(ins)
    if as_json:
        typer.echo(json.dumps(data, indent=2, default=str))
    else:
        src = ins.source
        _echo(
            f"{src['path']}  ({src['format']}, {src['size_bytes']} bytes, sha256 {src['sha256'][:12]})"
        )
        if ins.discovery is not None:
            _print_discovery(data["discovery"])
        if ins.result is not None:
            _print_summary({**_summary(ins.result)}, header=ins.discovery is None)
        else:
            for w in ins.container_warnings:
                _echo(f"warning: {w}")
        if ins.problems:
            _echo(f"problems ({len(ins.problems)}):")
            for p in ins.problems:
                _echo(f"  - {p}")
    if ins.problems:
        from ermtrace.ingest import MappingError

        typer.echo(f"error: {MappingError(log, ins.problems).one_line()}", err=True)
        raise typer.Exit(2)


@with_options(_mapping_options)
def convert_cmd(
    log: Annotated[
        Path, typer.Argument(help="MCAP, ROS 1 .bag, ROS 2 bag directory, CSV or Parquet.")
    ],
    output: Annotated[
        Path, typer.Option("-o", "--output", help="Output file, e.g. trace.parquet.")
    ],
    strict: Annotated[
        bool,
        typer.Option(
            "--strict",
            help="Treat every warning about the log (data lost, gaps, objects dropped) as an error: exit 2, nothing written.",
        ),
    ] = False,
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
    result.check_strict(strict)
    written = write_canonical(result, output)
    for w in result.warnings:
        echo_warning(log, str(w))
    for p in written:
        _echo(f"wrote {p}")


def register(app: typer.Typer) -> None:
    """Add ``inspect`` and ``convert`` to the app."""
    app.command("inspect")(inspect_cmd)
    app.command("convert")(convert_cmd)
