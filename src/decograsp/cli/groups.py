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

# option name -> (its Annotated type: the typer declaration, its default)
Options = Mapping[str, tuple[Any, Any]]


def option_group(
    param: str, options: Options, build: Callable[..., Any], context: bool = False
) -> Callable[[Callable[..., None]], Callable[..., None]]:
    """A command decorator: ``options`` added, ``param=build(**their values)`` handed in.

    With ``context`` the command's :class:`typer.Context` is ``build``'s first argument
    (where an option was given from matters, e.g. ``--threads``).
    """
    ctx_name = f"_{param}_context"

    def decorate(command: Callable[..., None]) -> Callable[..., None]:
        signature = inspect.signature(command)
        if param not in signature.parameters:
            raise TypeError(f"{command.__name__} takes no {param!r} for its option group")
        own = [p for p in signature.parameters.values() if p.name != param]
        added = [
            inspect.Parameter(name, inspect.Parameter.KEYWORD_ONLY, default=d, annotation=a)
            for name, (a, d) in options.items()
        ]
        if context:  # typer hands a Context-typed parameter the context, whatever its name
            added.append(
                inspect.Parameter(
                    ctx_name, inspect.Parameter.KEYWORD_ONLY, annotation=typer.Context
                )
            )

        @functools.wraps(command)
        def grouped(*args: Any, **kwargs: Any) -> None:
            values = {name: kwargs.pop(name) for name in options}
            head = (kwargs.pop(ctx_name),) if context else ()
            command(*args, **{param: build(*head, **values)}, **kwargs)

        grouped.__signature__ = signature.replace(parameters=own + added)  # type: ignore[attr-defined]
        # typer reads the added options' types from the signature; the command's own
        # annotations (strings under postponed evaluation) resolve in its module.
        grouped.__annotations__ = {k: v for k, v in command.__annotations__.items() if k != param}
        return grouped

    return decorate
