"""What the commands share: the console (never wrapping a message: a pipe or a log file gets each
on one line), the one way a command fails, a figure's text, the scene's warnings."""

from __future__ import annotations

import typer
from rich.console import Console
from rich.markup import escape

_probe = Console()
# tables at least 110 columns wide; text never wrapped by rich when the output is a pipe or a file (a
# log gets each message on one line: "unknown\nkey" broke a test and would break a user's grep)
console = Console(width=max(_probe.width, 110), soft_wrap=not _probe.is_terminal)


def warn_scene(scene, robot=None) -> None:
    """Print the scene's warnings (``Scene.warnings``: the robot's body inside the table…)."""
    from ..robots import load_robot
    from ..world.scene import Scene, load_scene, scene_with_robot

    sc = scene if isinstance(scene, Scene) else load_scene(scene)
    if robot is not None:
        sc = scene_with_robot(sc, robot if not isinstance(robot, str) else load_robot(robot))
    for w in sc.warnings:
        console.print(f"[yellow]warning:[/] {escape(w)}", soft_wrap=True)


def fail(exc: Exception) -> None:
    """Print ``exc`` as the command's error, on one line (whatever the terminal's width), and exit 2."""
    console.print(f"[bold red]error:[/] {escape(str(exc))}", soft_wrap=True)
    raise typer.Exit(2)


def figure(x) -> str:
    return "—" if x is None else x if isinstance(x, str) else f"{x:.4g}"
