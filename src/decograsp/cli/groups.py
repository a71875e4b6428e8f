"""Option groups: options declared once, handed to a command as the one object they build.

``@option_group("loop", LOOP_OPTIONS, LoopConfig)`` adds the group's options to a
command's signature (after its own) and calls the command with ``loop=LoopConfig(...)``
built from them, so a command declares only what is its own and every command that shares
a group names, documents and defaults it alike (:mod:`decograsp.cli.loop_options`, the
scale-out group of :mod:`decograsp.cli.options`).
"""

from __future__ import annotations

import functools
import inspect
from collections.abc import Callable, Mapping
from typing import Any

import typer

# option name -> (its Annotated type: the typer declaration, its default or REQUIRED)
Options = Mapping[str, tuple[Any, Any]]
REQUIRED = inspect.Parameter.empty  # an option with no default: the command line must give it


def option_group(
    param: str, options: Options, build: Callable[..., Any], context: bool = False
) -> Callable[[Callable[..., None]], Callable[..., None]]:
    """A command decorator: ``options`` added, ``param=build(**their values)`` handed in.

    With ``context`` the command's :class:`typer.Context` is ``build``'s first argument
    (where an option was given from matters, e.g. ``--threads``).
    """

    def decorate(command: Callable[..., None]) -> Callable[..., None]:
        signature = inspect.signature(command)
        if param not in signature.parameters:
            raise TypeError(f"{command.__name__} takes no {param!r} for its option group")
        own = [p for p in signature.parameters.values() if p.name != param]
        added = [
            inspect.Parameter(name, inspect.Parameter.KEYWORD_ONLY, default=d, annotation=a)
            for name, (a, d) in options.items()
        ]
        ctx_name, ours = _context(own, param) if context else (None, None)

        @functools.wraps(command)
        def grouped(*args: Any, **kwargs: Any) -> None:
            values = {name: kwargs.pop(name) for name in options}
            head = () if ctx_name is None else (kwargs[ctx_name],)
            if ours is not None:
                kwargs.pop(ctx_name)
            command(*args, **{param: build(*head, **values)}, **kwargs)

        extra = [] if ours is None else [ours]
        grouped.__signature__ = signature.replace(parameters=own + added + extra)  # type: ignore[attr-defined]
        # typer reads the added options' types from the signature; the command's own
        # annotations (strings under postponed evaluation) resolve in its module.
        grouped.__annotations__ = {k: v for k, v in command.__annotations__.items() if k != param}
        return grouped

    return decorate


def _context(own: list[inspect.Parameter], param: str) -> tuple[str, inspect.Parameter | None]:
    """Where the context comes from: the command's own parameter, or one added for it.

    typer hands the context to one Context-typed parameter only, so a command's own (or
    another group's) is shared.
    """
    name = next((p.name for p in own if _is_context(p)), None)
    if name is not None:
        return name, None
    name = f"_{param}_context"
    return name, inspect.Parameter(name, inspect.Parameter.KEYWORD_ONLY, annotation=typer.Context)


def _is_context(p: inspect.Parameter) -> bool:
    """A parameter typer gives the command's context (annotations may be strings)."""
    return p.annotation in (typer.Context, "typer.Context", "Context")
