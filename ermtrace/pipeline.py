"""The log -> report pipeline as functions, for scripts and notebooks.

``ermtrace analyze``, ``compare`` and ``sweep`` are these functions plus option
parsing and a printed summary, so a result computed here is the one the command
line writes:

- :func:`load`: a log (any supported format) -> :class:`ermtrace.ingest.IngestResult`;
- :func:`analyze` / :func:`compare`: one log -> :class:`Analysis`;
- :func:`sweep`: many simgen seeds or a folder of logs -> :class:`Analysis` with means
  and 95% confidence intervals.

An :class:`Analysis` holds the typed report (the content of ``report.json``, its
slices as typed results), every pair ERM evaluated (``pairs.parquet``, on disk) and
pandas tables of them; ``.write(folder)`` writes the same report folder as the CLI,
:meth:`Analysis.read` reads one back. Bad input
raises :class:`ermtrace.errors.InputError`, a failed analysis
:class:`ermtrace.errors.AnalysisError`.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pandas as pd

from ermtrace.errors import InputError

if TYPE_CHECKING:
    from ermtrace.config import AnalysisConfig
    from ermtrace.ingest import IngestResult
    from ermtrace.ingest.mapping import LogMapping
    from ermtrace.repetitions import SweepOutcome, SweepSpec
    from ermtrace.report.build import SliceReport
    from ermtrace.report.pair_table import Pairs

PathLike = str | Path


# --------------------------------------------------------------------------- the result


MERGE_COLUMNS = (
    "strategy", "actions", "order", "object_i", "object_j", "members_i", "members_j",
    "merged", "er", "p_i", "p_j",
)  # fmt: skip
"""Columns of ``Analysis.merges``, in order."""
EVALUATION_COLUMNS = (
    "strategy", "actions", "evaluation", "object_i", "object_j", "size_i", "size_j",
    "er", "p_i", "p_j", "passed", "failed",
)  # fmt: skip
"""Columns of ``Analysis.evaluations``, in order (a part of ``Analysis.pairs``)."""


@dataclass(eq=False, repr=False)
class Analysis:
    """One analysis or sweep: the typed report and tables of it.

    ``document`` is report.json's fields in order with its ``slices`` typed
    (:class:`ermtrace.report.build.SliceReport`, each holding its strategy's record);
    ``report`` is the same as plain JSON data (schema: ``docs/report-schema.md``).
    ``runs`` has one row per (repetition, strategy, actions) with that slice's
    box-average CA; ``curves`` the mean per (strategy, actions) with a 95% t
    interval (empty for a single run), exactly ``curves.csv``. ``pair_source`` holds
    every pair ERM evaluated (a spool on disk while the analysis is in memory, the
    folder's pairs.parquet once read back; None for a sweep), read as ``pairs``. The
    tables are built from the typed slices; :meth:`read` builds an Analysis from a
    report folder.
    """

    document: dict[str, Any]
    runs: pd.DataFrame
    pair_source: Pairs | None = None
    curves: pd.DataFrame = field(init=False)

    def __post_init__(self) -> None:
        from ermtrace.report.curves import mean_curves

        self.curves = mean_curves(self.runs)

    @classmethod
    def read(cls, folder: PathLike) -> Analysis:
        """The Analysis of a report folder written by :meth:`write` (or the CLI):
        report.json read back typed, runs.csv as ``runs``, pairs.parquet as ``pairs``.
        A folder of schema version 1 (every pair in report.json, no pairs.parquet) is
        read too, its pairs spooled from report.json; a newer version is refused."""
        from ermtrace.report.build import read_document, schema_version
        from ermtrace.report.curves import runs_table
        from ermtrace.report.pair_table import PairFile, PairSpool

        folder = Path(folder)
        try:
            data = json.loads((folder / "report.json").read_text("utf-8"))
            rows = pd.read_csv(folder / "runs.csv").to_dict("records")
        except (OSError, ValueError) as exc:
            raise InputError(folder, f"not a readable report folder: {exc}") from None
        runs = runs_table([{**r, "ca": None if pd.isna(r["ca"]) else float(r["ca"])} for r in rows])
        source: Pairs | None = None
        if schema_version(data, folder / "report.json") == 1:
            spool = PairSpool()
            document = read_document(data, spool, folder / "report.json")
            source = spool.close()
        else:
            document = read_document(data, where=folder / "report.json")
            entry = document.get("pairs")
            if entry is not None:
                path = folder / str(entry["file"])
                try:
                    source = PairFile(path)
                except (OSError, ValueError) as exc:
                    raise InputError(path, f"not a readable pairs table: {exc}") from None
        return cls(document, runs, source)

    @property
    def report(self) -> dict[str, Any]:
        """report.json's content as plain JSON data (built on each call, every slice's
        record included: large for a long analysis; :meth:`write` streams it instead)."""
        from ermtrace.report.build import report_data

        return report_data(self.document)

    @property
    def results(self) -> list[SliceReport]:
        """The typed slices: one per (slice, strategy), in the order the report lists them."""
        return list(self.document["slices"])

    @property
    def command(self) -> str:
        return str(self.document["command"])

    @property
    def strategies(self) -> list[str]:
        return list(self.document["parameters"]["strategies"])

    @property
    def slices(self) -> pd.DataFrame:
        """One row per (strategy, slice): groups, purity, box-average CA, merges made."""
        rows = [
            {
                "strategy": s.strategy,
                "actions": s.actions,
                "groups": len(s.groups),
                "purity": s.purity,
                "box_average": s.box_average,
                "merges": None if s.merge_record is None else len(s.merge_record.merges),
            }
            for s in self.document["slices"]
        ]
        frame = pd.DataFrame(
            rows, columns=["strategy", "actions", "groups", "purity", "box_average", "merges"]
        )
        return frame.astype({"merges": "Int64"})  # None for strategies without a record

    @property
    def groups(self) -> pd.DataFrame:
        """The final groups: one row per (repetition, strategy, group, object).

        For one log, each strategy's groups at its last slice (repetition 0); for a
        sweep, each repetition's. ``behaviour`` is the ground truth when known.
        """
        behaviours = (self.document.get("log") or {}).get("behaviours") or {}
        rows = []
        for rep, strategy, groups in self._final_groups():
            for index, group in enumerate(groups, start=1):
                for member in group:
                    rows.append(
                        {
                            "repetition": rep,
                            "strategy": strategy,
                            "group": index,
                            "object": member,
                            "behaviour": behaviours.get(member),
                        }
                    )
        return pd.DataFrame(
            rows, columns=["repetition", "strategy", "group", "object", "behaviour"]
        )

    @property
    def merges(self) -> pd.DataFrame:
        """ERM's merge record of every slice: one row per merge, in merge order."""
        from ermtrace.engine.pairs import finite

        rows = [
            (
                s.strategy,
                s.actions,
                m.order,
                *m.pair,
                list(m.members[0]),
                list(m.members[1]),
                m.merged,
                finite(m.er),
                finite(m.p_i),
                finite(m.p_j),
            )
            for s in self.document["slices"]
            if s.merge_record is not None
            for m in s.merge_record.merges
        ]
        return pd.DataFrame(rows, columns=list(MERGE_COLUMNS))

    @property
    def pairs(self) -> pd.DataFrame:
        """Every pair ERM evaluated (pairs.parquet): one row per pair, slices in the
        report's order, each slice's pairs in evaluation order; columns
        ``ermtrace.report.pair_table.PAIR_COLUMNS`` (docs/report-schema.md). Read from
        disk on each call."""
        from ermtrace.report.pair_table import empty_frame

        if self.pair_source is None:
            return empty_frame()
        order = [(s.strategy, s.actions) for s in self.document["slices"] if s.merge_record]
        return self.pair_source.frame(order)

    @property
    def below_n(self) -> pd.DataFrame:
        """The objects with fewer than n examples in each ERM slice, which entered no
        pair (report.json's ``merge_record.below_n``): one row per (slice, object),
        columns ``strategy``, ``actions``, ``object``, ``examples``; empty for a report
        written before they were listed (its pairs of them are ``min_examples`` rows of
        :attr:`pairs`)."""
        rows = [
            (s.strategy, s.actions, o, size)
            for s in self.document["slices"]
            if s.merge_record is not None
            for o, size in s.merge_record.below_n.items()
        ]
        frame = pd.DataFrame(rows, columns=["strategy", "actions", "object", "examples"])
        return frame.astype({"actions": "int64", "examples": "int64"})

    @property
    def evaluations(self) -> pd.DataFrame:
        """Every pair ERM evaluated, per slice, in order (passed or the criterion it
        failed): the columns ``EVALUATION_COLUMNS`` of :attr:`pairs`."""
        frame = self.pairs[list(EVALUATION_COLUMNS)]
        return frame.reset_index(drop=True)

    def _final_groups(self) -> list[tuple[int, str, list[list[str]]]]:
        if self.document.get("repetitions"):
            return [
                (int(r["repetition"]), strategy, groups)
                for r in self.document["repetitions"]
                for strategy, groups in r["final_groups"].items()
            ]
        last: dict[str, SliceReport] = {}
        for s in self.document["slices"]:
            if s.strategy not in last or s.actions > last[s.strategy].actions:
                last[s.strategy] = s
        return [(0, strategy, [list(g) for g in s.groups]) for strategy, s in last.items()]

    def html(self) -> str:
        """The self-contained report page (``report.html``)."""
        from ermtrace.report.html import render_html

        return render_html(self.document)

    def write(self, folder: PathLike, force: bool = False) -> Path:
        """Write the report folder (report.json, pairs.parquet, curves.csv/.parquet,
        runs.csv, report.html) atomically; an existing folder is replaced only with
        ``force``."""
        from ermtrace.report.writer import write_report_folder

        source = self.pair_source
        order = [(s.strategy, s.actions) for s in self.document["slices"] if s.merge_record]
        return write_report_folder(
            Path(folder),
            self.document,
            self.curves,
            self.runs,
            self.html(),
            force=force,
            pairs=None if source is None else lambda path: source.write(path, order),
        )

    def _repr_html_(self) -> str:
        from ermtrace.report.html import render_fragment

        return render_fragment(self.document)

    def __repr__(self) -> str:
        p = self.document["parameters"]
        return (
            f"<Analysis {self.command}: learner {p['learner']}, u={p['u']}, n={p['n']}, "
            f"strategies {', '.join(self.strategies)}; {len(self.curves)} curve points>"
        )


# --------------------------------------------------------------------------- reading logs


def load(log: PathLike, mapping: PathLike | LogMapping | None = None) -> IngestResult:
    """Read a log into observations, test set, metadata and the canonical trace.

    ``mapping``: None for simgen's names, a TOML mapping file (``docs/ingest.md``),
    or an :class:`ermtrace.ingest.LogMapping`.
    """
    from ermtrace.ingest import load as ingest_load

    path = Path(log)
    if not path.exists():
        raise InputError(path, "no such file or folder")
    return ingest_load(path, _mapping(mapping))


def _mapping(mapping: PathLike | LogMapping | None) -> LogMapping | None:
    from ermtrace.ingest import build_mapping

    if mapping is None or not isinstance(mapping, str | Path):
        return mapping
    return build_mapping(Path(mapping))


# --------------------------------------------------------------------------- one log


def analyze(
    log: PathLike,
    learner: str | None = None,
    u: int | None = None,
    n: int | None = None,
    strategies: Sequence[str] | None = None,
    mapping: PathLike | LogMapping | None = None,
    test: PathLike | pd.DataFrame | None = None,
    *,
    config: AnalysisConfig | None = None,
    progress: Callable[[int, int], None] | None = None,
    on_warning: Callable[[str], None] | None = None,
    search_progress: Callable[[int, int], None] | None = None,
    **options: Any,
) -> Analysis:
    """Replay the LEARNING-LOOP over one log; what ``ermtrace analyze`` computes.

    The analysis options are those of :class:`ermtrace.config.AnalysisConfig` (defaults,
    bounds and meaning there; docs/api.md): give a ``config``, keyword options
    (``learner_params``, ``seed``, ``jobs``, ``exclude_interrupted``, ``gloo_folds``,
    ``slices``, ``strict``, ``max_objects``, ...) or both (the keywords change the
    config's values); ``learner``, ``u``, ``n`` and ``strategies`` may also be given by
    position (None: the config's).

    - ``mapping``: a TOML mapping file or an :class:`ermtrace.ingest.Mapping`.
    - ``test``: a test set (a log, a CSV/Parquet table, or a DataFrame with
      ``dist, ang, action, label``); default the log's own, else prequential.
    - ``progress(done, total)`` is called after each slice; ``search_progress(evaluated,
      merges)`` during ERM's pair search in a slice (every 1,000 pairs and each merge;
      with ``jobs=1`` only).
    - ``on_warning(message)`` is called for each warning about the log (data lost to a
      cut-short file, gaps, objects dropped, ...; all are in the report too); with
      ``strict`` a warning is an :class:`~ermtrace.errors.InputError` instead.
    """
    cfg = _config(config, options, learner=learner, u=u, n=n, strategies=strategies)
    return _analyze_log(
        "analyze",
        log,
        cfg,
        mapping,
        test,
        progress=progress,
        on_warning=on_warning,
        search_progress=search_progress,
    )


def compare(
    log: PathLike,
    learner: str | None = None,
    u: int | None = None,
    n: int | None = None,
    mapping: PathLike | LogMapping | None = None,
    test: PathLike | pd.DataFrame | None = None,
    *,
    config: AnalysisConfig | None = None,
    progress: Callable[[int, int], None] | None = None,
    on_warning: Callable[[str], None] | None = None,
    search_progress: Callable[[int, int], None] | None = None,
    **options: Any,
) -> Analysis:
    """Every applicable strategy on one log, Split included (``ermtrace compare``);
    options as :func:`analyze` (its ``strategies`` do not apply)."""
    cfg = _config(config, options, learner=learner, u=u, n=n).with_options(strategies=None)
    return _analyze_log(
        "compare",
        log,
        cfg,
        mapping,
        test,
        progress=progress,
        on_warning=on_warning,
        search_progress=search_progress,
    )


def _config(
    config: AnalysisConfig | None, options: Mapping[str, Any], **given: Any
) -> AnalysisConfig:
    """``config`` (default: the defaults) with the keyword options and the positional
    ones that were given (not None) forwarded into it."""
    from ermtrace.config import AnalysisConfig

    base = config if config is not None else AnalysisConfig()
    changes = {k: v for k, v in given.items() if v is not None}
    clash = sorted(set(changes) & set(options))
    if clash:
        raise TypeError(f"got multiple values for argument {clash[0]!r}")
    return base.with_options(**changes, **options)


def _analyze_log(
    command: str,
    log: PathLike,
    config: AnalysisConfig,
    mapping: PathLike | LogMapping | None,
    test: PathLike | pd.DataFrame | None,
    *,
    progress: Callable[[int, int], None] | None = None,
    on_warning: Callable[[str], None] | None = None,
    search_progress: Callable[[int, int], None] | None = None,
) -> Analysis:
    from ermtrace import analysis, evaluation
    from ermtrace.prepare import prepare
    from ermtrace.report.build import build_report, input_entry, pairs_entry
    from ermtrace.report.curves import runs_table

    log = Path(log)
    if not log.exists():
        raise InputError(log, "no such file or folder")
    map_file = Path(mapping) if isinstance(mapping, str | Path) else None
    log_mapping = _mapping(mapping)
    config = _with_mapping_relation(config, log_mapping)
    prepared = prepare(log, config, mapping=log_mapping, test=test, on_warning=on_warning)
    sets, ev, ingested = prepared.sets, prepared.evaluation, prepared.ingested
    assert ingested is not None
    behaviours = {o: b for o, b in sets.behaviours().items() if b is not None}
    try:
        result = analysis.run_analysis(
            sets,
            config,
            ev,
            every=command == "compare",
            progress=progress,
            search_progress=search_progress,
        )
    except InputError as exc:
        if exc.path is not None:
            raise
        # the engine knows no files: say which log, and what was read from it
        raise InputError(log, f"{exc.message} ({ingested.read_summary()})") from None
    runs = runs_table(result.runs)
    if not len(runs) and ev.source == "prequential":
        ev = evaluation.none()
    src = ingested.source
    inputs = [input_entry(log, "log", src.get("format"), src.get("sha256"), src.get("size_bytes"))]
    if map_file is not None:
        inputs.append(input_entry(map_file, "mapping", "toml"))
    if ev.input_entry is not None:
        inputs.append(ev.input_entry)
    report = build_report(
        command=command,
        inputs=inputs,
        parameters=config.report_parameters(
            {"mapping": None if log_mapping is None else _jsonable(_mapping_dict(log_mapping))},
            strategies=result.strategies,
            slices=result.evaluated if result.chosen else None,
        ),
        seeds={"analysis": config.seed, "log": _int_or_none(ingested.metadata.get("seed"))},
        evaluation=ev.report_entry(result.scored, result.scored_objects),
        ground_truth=all(behaviours.get(o) for o in sets.ids),
        log={
            "objects": sets.ids,
            "steps": sets.n_actions(),
            "examples_per_object": sets.sizes(),
            "action_set": list(sets.actions or ()),
            "behaviours": dict(behaviours) if behaviours else None,
            "metadata": _jsonable(ingested.metadata),
            "gaps": int(ingested.gaps),
            "warnings": [str(w) for w in ingested.warnings],
        },
        slices=result.slices,
        pairs=pairs_entry(result.pairs.rows if result.pairs else 0, config.top_rejected),
        runs=runs,
        relation=config.relation.to_dict(),
    )
    return Analysis(report, runs, result.pairs)


def _check_relation_early(config: AnalysisConfig) -> None:
    """A sweep's relation problems that need no log, before any repetition runs (each
    repetition checks the rest against its own log)."""
    from ermtrace.relation import bad_relation

    problems = config.relation.problems()
    if problems:
        raise InputError(None, bad_relation(config.relation.name, problems, config.relation.source))


def _with_mapping_relation(config: AnalysisConfig, mapping: LogMapping | None) -> AnalysisConfig:
    """The mapping's ``[relation]`` table, unless the analysis names one itself."""
    if mapping is None or mapping.relation is None or not config.relation.is_paper:
        return config
    return config.with_options(relation=mapping.relation)


# --------------------------------------------------------------------------- many runs


def _extra_actions(spec: Any) -> list[str]:
    """The learner's actions a sweep's scenario file adds to the paper's three."""
    if spec.scenario_toml is None:
        return []
    from ermtrace import repetitions as reps

    source = reps.SimgenSource(spec.scenario, 0, spec.actions, spec.scenario_toml)
    return [a.name for a in reps._scenario_of(source).actions]


def sweep(
    scenario: str | None = None,
    *,
    scenario_file: PathLike | None = None,
    logs: PathLike | None = None,
    repetitions: int = 100,
    actions: int = 100,
    mapping: PathLike | None = None,
    scheduler: str | None = None,
    cache: PathLike | bool = True,
    progress: bool = False,
    config: AnalysisConfig | None = None,
    robot_speed: float | None = None,
    **options: Any,
) -> SweepAnalysis:
    """Mean learning curves with 95% CIs over many runs (``ermtrace sweep``).

    Give one of ``scenario`` (a simgen scenario name such as ``4B8R``: repetitions
    use seeds ``seed, seed+1, ...``), ``scenario_file`` (a simgen TOML scenario) or
    ``logs`` (a folder: one repetition per log, read with the TOML ``mapping`` file).
    ``robot_speed``: the scenario's mobile robots at that many times the learner's
    speeds (``--robot-speed``; the sweep's scenario is then named ``4B4R-s3``, say).
    ``cache``: True for the default cache folder, False for none, or a folder;
    finished repetitions are reused. ``scheduler``: a Dask scheduler address.
    The analysis options (``learner``, ``u``, ``n``, ``strategies``, ``seed``,
    ``jobs``, ``slices``, ...) are a ``config`` and/or keywords, as for :func:`analyze`;
    ``slices`` are each at most ``actions`` for simgen runs.
    """
    from ermtrace import repetitions as reps

    if sum(x is not None for x in (scenario, scenario_file, logs)) != 1:
        raise InputError(None, "give one of scenario, scenario_file or logs (a folder)")
    scenario_toml = None
    if scenario_file is not None:
        from simgen.scenarios import load_file

        scenario = load_file(Path(scenario_file)).name  # validates the file (InputError)
        scenario_toml = Path(scenario_file).read_text(encoding="utf-8")
    cfg = _config(config, options)
    if repetitions < 1 or actions < 1:
        raise InputError(None, "repetitions and actions must be at least 1")
    if cfg.slices:
        from ermtrace.analysis import chosen_slices

        chosen_slices(cfg.slices, actions if logs is None else max(cfg.slices))
    if robot_speed is not None:
        scenario = reps.with_robot_speed(
            None if scenario_toml is not None else scenario, robot_speed, scenario_file
        )
    if scenario is not None and scenario_toml is None:
        reps.scenario_from_name(scenario)  # an unknown scenario or one that cannot fit
    log_files = reps.logs_in(Path(logs)) if logs is not None else []
    if mapping is not None and not Path(mapping).is_file():
        raise InputError(mapping, "mapping file not found")
    if mapping is not None:
        cfg = _with_mapping_relation(cfg, _mapping(mapping))
    _check_relation_early(cfg)
    spec = reps.SweepSpec(
        config=cfg,
        scenario=scenario,
        scenario_toml=scenario_toml,
        actions=actions,
        repetitions=repetitions if scenario is not None else 0,
        logs=tuple(log_files),
        mapping_file=str(mapping) if mapping else None,
    )
    if cache is True:
        cache_dir: Path | None = reps.default_cache_dir()
    elif cache is False:
        cache_dir = None
    else:
        cache_dir = Path(cache)
    outcome = reps.run_sweep(spec, cache_dir, jobs=cfg.jobs, scheduler=scheduler, progress=progress)
    return sweep_analysis(
        spec,
        outcome,
        scheduler=scheduler,
        scenario_file=None if scenario_file is None else Path(scenario_file),
    )


@dataclass(eq=False, repr=False)
class SweepAnalysis(Analysis):
    """A sweep's :class:`Analysis`; ``computed`` counts repetitions not from the cache."""

    computed: int = 0


def sweep_analysis(
    spec: SweepSpec,
    outcome: SweepOutcome,
    *,
    scheduler: str | None = None,
    scenario_file: Path | None = None,
) -> SweepAnalysis:
    """The report of a finished sweep (a ``SweepSpec`` and its ``SweepOutcome``)."""
    from ermtrace.engine.strategies import ALL_STRATEGIES
    from ermtrace.repetitions import LogSource, task_key
    from ermtrace.report.build import build_report, input_entry
    from ermtrace.report.curves import runs_table

    runs = runs_table(outcome.runs_rows())
    strategies = [s for s in ALL_STRATEGIES if any(s in r["strategies"] for r in outcome.results)]
    repetitions_data = []
    for task, result in zip(outcome.tasks, outcome.results, strict=True):
        src = task.source
        source = (
            {"kind": "log", "path": src.path, "sha256": src.sha256}
            if isinstance(src, LogSource)
            else {"kind": "simgen", "scenario": src.scenario, "seed": int(src.seed)}
        )
        repetitions_data.append(
            {
                "repetition": task.repetition,
                "source": source,
                "cache_key": task_key(task),
                "final_groups": result["final_groups"],
                "final_purity": result["final_purity"],
            }
        )
    sources = {r["evaluation"] for r in outcome.results}
    scenario = spec.scenario
    relation = spec.config.relation
    extra = _extra_actions(spec)
    if scenario is not None and sources <= {"shipped"}:
        description = (
            f"the dense test set simgen ships with each run ({1200 * (3 + len(extra))} examples)"
        )
        if not relation.is_paper:
            description += f", labelled by relation {relation.name!r}"
    elif scenario is not None:
        description = (
            f"simgen's dense test set has no ground truth for relation {relation.name!r}, so "
            f"prequential: each slice's models predict each object's next {spec.config.u} steps"
        )
    elif sources == {"shipped"}:
        description = "the test set shipped in each log"
    elif sources == {"prequential"}:
        description = (
            f"prequential: each slice's models predict each object's next {spec.config.u} steps"
        )
    else:
        description = "per log: its shipped test set, else prequential scoring"
    inputs = [
        input_entry(t.source.path, "log", None, t.source.sha256, t.source.size_bytes)
        for t in outcome.tasks
        if isinstance(t.source, LogSource)
    ]
    if spec.mapping_file is not None:
        inputs.append(input_entry(spec.mapping_file, "mapping", "toml"))
    if scenario_file is not None:
        inputs.append(input_entry(scenario_file, "scenario", "toml"))
    report = build_report(
        command="sweep",
        inputs=inputs,
        parameters=spec.config.report_parameters(
            {
                "scenario": scenario,
                "actions": spec.actions if scenario else None,
                "repetitions": len(outcome.tasks),
                "scheduler": scheduler,
                # only a scenario that extends the learner's actions: the paper's
                # sweeps keep their parameters
                **({"action_set": ["left", "straight", "right", *extra]} if extra else {}),
            },
            strategies=strategies,
        ),
        seeds={
            "analysis": spec.config.seed,
            "log": None,
            "repetitions": [
                int(t.source.seed) for t in outcome.tasks if not isinstance(t.source, LogSource)
            ],
        },
        evaluation={
            "source": "shipped"
            if (scenario and sources <= {"shipped"}) or sources == {"shipped"}
            else ("prequential" if sources == {"prequential"} else "shipped"),
            "description": description,
            "examples": None,
            "path": None,
            "scored": "static" if scenario is not None else "all",
            "scored_objects": [],
        },
        ground_truth=scenario is not None or "Oracle" in strategies,
        log=None,
        slices=[],
        runs=runs,
        repetitions=repetitions_data,
        relation=spec.config.relation.to_dict(),
    )
    return SweepAnalysis(report, runs, computed=outcome.computed)


# --------------------------------------------------------------------------- helpers


def _int_or_none(value: Any) -> int | None:
    try:
        return None if value is None or isinstance(value, bool) else int(value)
    except (TypeError, ValueError):
        return None


def _jsonable(value: Any) -> Any:
    """Metadata as JSON data: unknown types (numpy scalars, paths...) become strings;
    NaN and infinities become null when the report is written."""
    return json.loads(json.dumps(value, default=str))


def _mapping_dict(mapping: Any) -> dict[str, Any]:
    from dataclasses import is_dataclass

    out = (
        asdict(mapping)
        if is_dataclass(mapping) and not isinstance(mapping, type)
        else dict(mapping)
    )
    relation = getattr(mapping, "relation", None)
    if relation is None:
        out.pop("relation", None)  # a mapping without one reports as it did
    else:
        out["relation"] = relation.to_dict()
    return out
