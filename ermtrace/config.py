"""``AnalysisConfig``: every analysis option, declared once, validated once.

Each option is one field of :class:`AnalysisConfig` with its type, default, bounds and
help (the field's :class:`Option` metadata). Everything else derives from the field:

- the CLI (``ermtrace/cli/options.py``'s ``config_parameters``): the typer option of
  ``analyze``, ``compare`` and ``sweep``, its flags, help and default;
- the library API (``ermtrace.analyze``/``compare``/``sweep``): keyword options
  forwarded into one config (:meth:`AnalysisConfig.with_options`);
- a sweep task (:meth:`AnalysisConfig.task_parameters`, the cache key's options);
- ``report.json``'s ``parameters`` (:meth:`AnalysisConfig.report_parameters`);
- ``ERMClassifier``, whose ERM options are checked by :meth:`AnalysisConfig.check`.

Adding an option is one field here plus the code that uses it. An option added
later enters a sweep's cache key only when set to something other than its default,
so caches filled before it existed stay valid.
"""

from __future__ import annotations

import dataclasses
import operator
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

from ermtrace.errors import InputError
from ermtrace.relation import DIST, Relation, as_relation
from ermtrace.report.schema import PAIR_TABLE_FORMS, TOP_REJECTED

MAX_OBJECTS = 400
"""Default limit on the objects entering ERM's (or Split's) pair search: those with at
least n examples at the last slice. Above it the analysis is refused before it starts,
saying how long it would take (``max_objects`` / ``--max-objects`` raise it). Chosen
from measurements (docs/engine.md, "Why 400"): the most objects whose default analysis
of 100 actions (20 slices, nbc, ``--jobs 2``) the cost model, fitted to whole runs,
puts at about a quarter of an hour of CPU on this project's machine (954 s at 400;
530 s measured at 300); the cost grows with the square of the objects (about 25 min
at 500, 36 min at 600; 1,000 objects x 50 actions took 33 min of CPU)."""

COMMANDS = frozenset({"analyze", "compare", "sweep"})

Section = Literal["model", "execution", "run"]
"""Where a CLI option is listed: after the learner's options (``model``), with the
worker options (``execution``), or with the options of every run (``run``)."""


class _FieldDefault:
    def __repr__(self) -> str:
        return "FIELD_DEFAULT"


FIELD_DEFAULT: Any = _FieldDefault()
"""An :class:`Option`'s ``cli_default`` when the CLI's default is the field's."""


@dataclass(frozen=True)
class Option:
    """What a field declares beyond its type and default (the field's metadata)."""

    help: str
    flags: tuple[str, ...]
    low: int | None = None
    """Least value of an integer option (None: no bound)."""
    metavar: str | None = None
    cli_type: Any = None
    """The type the CLI parses when it is not the field's (e.g. ``KEY=VALUE`` strings)."""
    cli_default: Any = FIELD_DEFAULT
    """The CLI's default when it is not the field's."""
    parse: Callable[[Any], Any] | None = None
    """CLI value -> field value."""
    commands: frozenset[str] = COMMANDS
    section: Section = "run"
    report: Literal["before", "after"] | None = "after"
    """Listed in report.json's ``parameters``: before or after the command's own
    entries (the mapping; a sweep's scenario, ...), or not at all."""
    report_default: bool = True
    """False: listed in ``parameters`` only when not the default (an option added
    after reports were written, so that the default's reports stay as they were)."""
    task: Literal["always", "unless_default"] | None = "unless_default"
    """In a sweep task's cache key: always, only when not the default, or never."""

    @property
    def flag(self) -> str:
        return self.flags[0]


def option(default: Any = dataclasses.MISSING, *, factory: Any = None, **spec: Any) -> Any:
    """A config field: its default (or ``factory``) and its :class:`Option`."""
    meta = {"option": Option(**spec)}
    if factory is not None:
        return field(default_factory=factory, metadata=meta)
    return field(default=default, metadata=meta)


def parse_learner_params(items: Sequence[str] | None) -> dict[str, Any]:
    """``["k=v", ...]`` (``--learner-param``) -> ``{k: v}``, values as Python literals."""
    from ermtrace.learners.registry import LearnerError, parse_params

    try:
        return parse_params(list(items or []))
    except LearnerError as exc:
        raise InputError(None, str(exc)) from None


def parse_slices(text: str | None) -> list[int] | None:
    """``"100,500,1000"`` -> ``[100, 500, 1000]`` (the ``--slices`` option; None for none)."""
    if text is None or not text.strip():
        return None
    out = []
    for part in text.split(","):
        part = part.strip()
        try:
            value = int(part)
        except ValueError:
            raise InputError(
                None,
                f"--slices takes action counts separated by commas, "
                f"such as 100,500,1000; got {part!r}",
            ) from None
        if value < 1:
            raise InputError(None, f"--slices: action counts must be at least 1, got {value}")
        out.append(value)
    return sorted(set(out))


@dataclass(frozen=True)
class AnalysisConfig:
    """The options of one analysis (``analyze``, ``compare``, a sweep's repetitions).

    Frozen and validated when built: a bad value is an :class:`InputError` (one line,
    no file) before any log is read. Field order is the order of report.json's
    ``parameters`` and of the CLI's options within a section.
    """

    learner: str = option(
        "c45",
        help="c45, nbc, svm or sklearn:<module>.<Class> (see `ermtrace learners`).",
        flags=("--learner", "-l"),
        section="model",
        report="before",
        task="always",
    )
    learner_params: Mapping[str, Any] = option(
        factory=dict,
        help="A learner parameter (repeatable).",
        flags=("--learner-param", "-p"),
        metavar="KEY=VALUE",
        cli_type=list[str] | None,
        cli_default=None,
        parse=parse_learner_params,
        section="model",
        report="before",
        task="always",
    )
    u: int = option(
        5,
        help="Actions between ERM runs (slice length).",
        flags=("--u",),
        low=1,
        section="model",
        report="before",
        task="always",
    )
    n: int = option(
        5,
        help="Minimum examples per learning set for a merge.",
        flags=("--n",),
        low=1,  # "at least n examples" is max(n, 1) (docs/engine.md): 0 would mean 1
        section="model",
        report="before",
        task="always",
    )
    strategies: tuple[str, ...] | None = option(
        None,
        help="NoMerging, MergeAll, Oracle, ERM or Split (repeatable; default: the paper's four, those applicable).",
        flags=("--strategy", "-s"),
        cli_type=list[str] | None,
        commands=frozenset({"analyze", "sweep"}),
        section="model",
        report="before",
        task="always",
    )
    seed: int = option(
        0,
        help="Seed for every random choice (learners with a random_state).",
        flags=("--seed",),
        low=0,
        report=None,  # report.json's seeds.analysis
        task=None,  # a task's learner_seed
    )
    exclude_interrupted: bool = option(
        False,
        help="Drop steps cut short by collision avoidance.",
        flags=("--exclude-interrupted",),
        report="before",
        task="always",
    )
    gloo_folds: int | None = option(
        None,
        help="Approximate GLOO by generalized K-fold CV with K folds, seeded by --seed (default: exact leave-one-out; see the user guide on run time).",
        flags=("--gloo-folds",),
        low=2,
        metavar="K",
        report="before",
    )
    jobs: int = option(
        1,
        help="Worker processes (analyze, compare: each slice's ERM pair search is spread over them, slices one after another; without ERM, or in a sweep, slices or repetitions run in parallel).",
        flags=("--jobs", "-j"),
        low=1,
        section="execution",
        report="before",
        task=None,  # the sweep's workers; each repetition runs in one
    )
    scheduler: str | None = option(
        None,
        help="Dask scheduler address (tcp://host:8786): ERM's pair search of each slice runs on that cluster's workers instead of --jobs local processes (docs/engine.md).",
        flags=("--scheduler",),
        metavar="ADDRESS",
        commands=frozenset({"analyze", "compare"}),
        section="execution",
        report=None,
        task=None,
    )
    slices: tuple[int, ...] | None = option(
        None,
        help="Run the strategies only after these numbers of actions, e.g. 100,500,1000 (default: every u actions); the report says which slices were evaluated.",
        flags=("--slices",),
        metavar="A,B,...",
        cli_type=str | None,
        parse=parse_slices,
    )
    strict: bool = option(
        False,
        help="Treat every warning about the log (data lost, gaps, objects dropped) as an error: exit 2, nothing written.",
        flags=("--strict",),
        commands=frozenset({"analyze", "compare"}),
        section="execution",
        report=None,
        task=None,
    )
    relation: Relation = option(  # noqa: RUF009 (a frozen Relation, as the other fields)
        DIST,
        help="What each example learns: dist (the paper's: sgn of the distance change), ang (towards or away from straight ahead), motion (does the object itself move), or a TOML file with a [relation] table (docs/relations.md).",
        flags=("--relation", "--relation-file"),
        metavar="NAME|FILE",
        cli_type=str | None,
        cli_default=None,
        parse=as_relation,
        section="model",
        report="before",
        report_default=False,
    )
    max_objects: int | None = option(
        MAX_OBJECTS,
        help="Refuse to run ERM's pair search over more than K objects with at least n examples (default 400: about 16 min of CPU for 100 actions with nbc; the cost grows with the square of the objects, and the refusal says how long the run would take; see docs/engine.md).",
        flags=("--max-objects",),
        low=2,
        metavar="K",
        cli_type=int,
        commands=frozenset({"analyze", "compare"}),
        section="execution",
        report=None,
        task=None,
    )

    top_rejected: int = option(
        TOP_REJECTED,
        help="Rejected pairs each ERM slice lists in report.json and report.html, those closest to a merge first (every evaluated pair is in pairs.parquet).",
        flags=("--top-rejected",),
        low=0,
        metavar="K",
        commands=frozenset({"analyze", "compare"}),
        section="execution",
        report=None,  # report.json's pairs.top_rejected
        task=None,  # a sweep keeps no pairs
    )

    pair_table: str = option(
        PAIR_TABLE_FORMS[0],
        help="How pairs.parquet stores every evaluated pair: full (every number exactly, the default) or compact (float32 numbers, the columns that follow from others recomputed on read: about half the bytes, for analyses of hundreds of objects; docs/report-schema.md).",
        flags=("--pair-table",),
        metavar="full|compact",
        commands=frozenset({"analyze", "compare"}),
        section="execution",
        report="after",
        report_default=False,  # listed only when compact: earlier reports stay as they were
        task=None,  # a sweep keeps no pairs
    )

    def __post_init__(self) -> None:
        # normal forms, so equal options give equal configs, tasks and cache keys
        set_ = object.__setattr__
        set_(self, "learner_params", dict(self.learner_params or {}))
        set_(self, "relation", as_relation(self.relation))
        if self.strategies is not None:
            if isinstance(self.strategies, str):
                raise InputError(
                    None, f"strategies must be a list of names, got {self.strategies!r}"
                )
            set_(self, "strategies", tuple(self.strategies) or None)
        if self.slices is not None:
            try:
                points = {operator.index(a) for a in self.slices}
            except TypeError:
                raise InputError(
                    None, f"slices must be action counts (integers), got {self.slices!r}"
                ) from None
            set_(self, "slices", tuple(sorted(points)) or None)
        self.check(**{f.name: getattr(self, f.name) for f in dataclasses.fields(self)})
        if self.pair_table not in PAIR_TABLE_FORMS:
            raise InputError(
                None,
                f"pair_table (--pair-table) must be one of {', '.join(PAIR_TABLE_FORMS)}, "
                f"got {self.pair_table!r}",
            )
        if not isinstance(self.learner, str):
            raise InputError(None, f"learner must be a name such as c45, got {self.learner!r}")
        self.make_learner(engine=True)  # the learner's name and parameters
        from ermtrace.engine.strategies import lookup

        for name in self.strategies or ():
            try:
                lookup(name)
            except ValueError as exc:
                raise InputError(None, str(exc)) from None
        if self.slices and self.slices[0] < 1:
            raise InputError(
                None, f"--slices: action counts must be at least 1, got {self.slices[0]}"
            )

    # ------------------------------------------------------------------ validation

    @classmethod
    def check(cls, **values: Any) -> None:
        """Check the bounds and types of the named options (InputError); used for a whole
        config and for the options another interface maps to its fields."""
        specs = {f.name: f for f in dataclasses.fields(cls)}
        for name, value in values.items():
            f = specs[name]
            spec: Option = f.metadata["option"]
            label = name if spec.flag == f"--{name}" else f"{name} ({spec.flag})"
            if spec.low is not None:
                if value is None and "None" in str(f.type):
                    continue
                if isinstance(value, bool) or not isinstance(value, int) or value < spec.low:
                    raise InputError(
                        None, f"{label} must be an integer >= {spec.low}, got {value!r}"
                    )

    # ------------------------------------------------------------------ building

    def with_options(self, **changes: Any) -> AnalysisConfig:
        """This config with some options changed (validated again); an unknown name is
        a TypeError, as for any Python keyword."""
        names = [f.name for f in dataclasses.fields(self)]
        unknown = sorted(set(changes) - set(names))
        if unknown:
            raise TypeError(f"unknown analysis option {unknown[0]!r}; options: {', '.join(names)}")
        return dataclasses.replace(self, **changes) if changes else self

    @classmethod
    def from_cli(cls, values: Mapping[str, Any]) -> AnalysisConfig:
        """A config from the CLI's parsed values (by field name; others ignored)."""
        kwargs = {}
        for f in dataclasses.fields(cls):
            if f.name not in values:
                continue
            spec: Option = f.metadata["option"]
            value = values[f.name]
            kwargs[f.name] = spec.parse(value) if spec.parse is not None else value
        return cls(**kwargs)

    def make_learner(self, engine: bool) -> Any:
        """The learner, built from its name and parameters (InputError if they are bad);
        one that draws random numbers gets ``seed`` unless its parameters set one.
        ``engine``: the engine's scikit-learn-free form where there is one
        (``ermtrace.learners.make_for_engine``), else the estimator."""
        from ermtrace.learners import make, make_for_engine

        try:
            estimator = (make_for_engine if engine else make)(
                self.learner, **dict(self.learner_params)
            )
        except ValueError as exc:
            raise InputError(None, str(exc)) from None
        _seed_learner(estimator, self.learner_params, self.seed)
        return estimator

    # ------------------------------------------------------------------ as data

    def task_parameters(self) -> dict[str, Any]:
        """The options a sweep task's cache key holds (docs: module doc)."""
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):
            spec: Option = f.metadata["option"]
            value = getattr(self, f.name)
            if spec.task is None or (spec.task == "unless_default" and value == _default(f)):
                continue
            out[f.name] = _plain(value, sort=True)
        return out

    def report_parameters(
        self, context: Mapping[str, Any] | None = None, **resolved: Any
    ) -> dict[str, Any]:
        """report.json's ``parameters``: the options, with the command's ``context``
        entries between the ``before`` and ``after`` ones; ``resolved`` gives the
        values an analysis settled (the strategies run, the slices evaluated)."""
        out: dict[str, Any] = {}
        fields = [f for f in dataclasses.fields(self) if f.metadata["option"].report]
        for where in ("before", "after"):
            if where == "after":
                out.update(context or {})
            for f in fields:
                spec = f.metadata["option"]
                if not spec.report_default and getattr(self, f.name) == _default(f):
                    continue
                if spec.report == where:
                    value = resolved[f.name] if f.name in resolved else getattr(self, f.name)
                    out[f.name] = _plain(value, sort=False)
        return out


def _default(f: dataclasses.Field[Any]) -> Any:
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    return f.default


def _plain(value: Any, sort: bool) -> Any:
    """JSON data: tuples as lists, mappings as dicts (sorted by key for cache keys)."""
    if isinstance(value, Mapping):
        items = sorted(value.items()) if sort else value.items()
        return {k: v for k, v in items}
    if isinstance(value, tuple):
        return list(value)
    if isinstance(value, Relation):
        return value.to_dict()
    return value


def _seed_learner(estimator: Any, given: Mapping[str, Any], seed: int) -> None:
    """Give a learner that draws random numbers the analysis seed, unless set by the user."""
    try:
        params = estimator.get_params(deep=True)
    except (AttributeError, TypeError):
        return
    for key in ("random_state", "seed", "estimator__random_state"):
        if key in params and key.rsplit("__", 1)[-1] not in given:
            estimator.set_params(**{key: seed})
