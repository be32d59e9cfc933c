"""What the commands share: the console (never wrapping a message: a pipe or a log file gets each
on one line), the one way a command fails, a figure's text, the scene's warnings."""

from __future__ import annotations

import typer
from rich.console import Console
from rich.markup import escape

from ..workspace import Workspace

_probe = Console()
# tables at least 110 columns wide; text never wrapped by rich when the output is a pipe or a file (a
# log gets each message on one line: "unknown\nkey" broke a test and would break a user's grep)
console = Console(width=max(_probe.width, 110), soft_wrap=not _probe.is_terminal)


def warn_scene(sc) -> None:
    """Print the scene's warnings (``Scene.warnings``: the robot's body inside the table…)."""
    for w in sc.warnings:
        console.print(f"[yellow]warning:[/] {escape(w)}", soft_wrap=True)


def workspace_of(ctx: typer.Context) -> Workspace:
    """The workspace the app's callback built (``--workspace``, else ``HSTUDIO_WORKSPACE``)."""
    obj = ctx.find_root().obj
    return obj if isinstance(obj, Workspace) else Workspace.from_env()


def fail(exc: Exception) -> None:
    """Print ``exc`` as the command's error, on one line (whatever the terminal's width), and exit 2."""
    console.print(f"[bold red]error:[/] {escape(str(exc))}", soft_wrap=True)
    raise typer.Exit(2)


def figure(x) -> str:
    return "—" if x is None else x if isinstance(x, str) else f"{x:.4g}"
