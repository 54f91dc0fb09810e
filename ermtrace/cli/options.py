"""Option lists shared by several commands, written once.

typer builds a command's options from its signature. Commands that take the same
long list of options (``inspect``/``convert``: the mapping options;
``analyze``/``compare``/``sweep``: the analysis options) declare it once, as a
*template* function or as the fields of ``ermtrace.config.AnalysisConfig``
(:func:`config_parameters`), and receive it as ``**kwargs``: :func:`with_options`
gives the command those parameters in place of its ``**kwargs``, so ``--help``,
parsing and defaults come from the one list.
"""

from __future__ import annotations

import dataclasses
import functools
import inspect
from collections.abc import Callable, Sequence
from typing import Annotated, Any, TypeVar

F = TypeVar("F", bound=Callable[..., Any])


def echo_warning(source: Any, message: str) -> None:
    """``warning: <file>: <message>`` on stderr, terminal-safe (escaped, one line)."""
    import typer

    from ermtrace.errors import printable

    text = printable(" ".join(str(message).split()))
    typer.echo(
        f"warning: {printable(str(source))}: {text}" if source else f"warning: {text}", err=True
    )


def config_option(config_cls: type, name: str) -> Any:
    """The typer annotation of one ``AnalysisConfig`` field, from its metadata."""
    import typer

    f = next(f for f in dataclasses.fields(config_cls) if f.name == name)
    spec = f.metadata["option"]
    kind = spec.cli_type if spec.cli_type is not None else _field_type(config_cls, name)
    # typer shows and enforces the bound of a plain integer; the config checks it too
    low = spec.low if kind is int else None
    return Annotated[kind, typer.Option(*spec.flags, help=spec.help, metavar=spec.metavar, min=low)]


def config_default(config_cls: type, name: str) -> Any:
    """The CLI default of one ``AnalysisConfig`` field."""
    f = next(f for f in dataclasses.fields(config_cls) if f.name == name)
    spec = f.metadata["option"]
    from ermtrace.config import FIELD_DEFAULT

    if spec.cli_default is not FIELD_DEFAULT:
        return spec.cli_default
    return f.default


def config_parameters(
    config_cls: type, command: str, section: str, skip: Sequence[str] = ()
) -> list[inspect.Parameter]:
    """The CLI options of ``command`` in one section of ``config_cls``'s fields (in field
    order), as parameters for :func:`with_options`; ``skip``: fields it declares itself."""
    out = []
    for f in dataclasses.fields(config_cls):
        spec = f.metadata["option"]
        if spec.section != section or command not in spec.commands or f.name in skip:
            continue
        out.append(
            inspect.Parameter(
                f.name,
                inspect.Parameter.POSITIONAL_OR_KEYWORD,
                default=config_default(config_cls, f.name),
                annotation=config_option(config_cls, f.name),
            )
        )
    return out


def _field_type(config_cls: type, name: str) -> Any:
    import typing

    return typing.get_type_hints(config_cls)[name]


def with_options(
    *templates: Callable[..., Any] | Sequence[inspect.Parameter],
) -> Callable[[F], F]:
    """Decorator: the command's own parameters, then the templates' (for its ``**kwargs``);
    a template is a function (its parameters) or a list of parameters."""
    shared = [
        p
        for t in templates
        for p in (
            inspect.signature(t, eval_str=True).parameters.values() if callable(t) else list(t)
        )
    ]
    names = ", ".join(getattr(t, "__name__", "the config's options") for t in templates)

    def decorate(command: F) -> F:
        own = inspect.signature(command, eval_str=True)
        if not any(p.kind is p.VAR_KEYWORD for p in own.parameters.values()):
            raise TypeError(f"{command.__name__} needs **kwargs to receive the options of {names}")
        params = [p for p in own.parameters.values() if p.kind is not p.VAR_KEYWORD]
        seen = [p.name for p in params + shared]
        clash = sorted({x for x in seen if seen.count(x) > 1})
        if clash:
            raise TypeError(f"{command.__name__} and {names} define {clash} twice")

        signature = own.replace(parameters=params + shared)

        @functools.wraps(command)
        def wrapper(*args: Any, **kwargs: Any) -> Any:
            # called from Python too (not only by typer): the templates' defaults apply
            bound = signature.bind(*args, **kwargs)
            bound.apply_defaults()
            return command(**bound.arguments)

        wrapper.__signature__ = signature  # type: ignore[attr-defined]
        wrapper.__annotations__ = {
            **{p.name: p.annotation for p in params + shared},
            "return": own.return_annotation,
        }
        return wrapper  # type: ignore[return-value]

    return decorate
