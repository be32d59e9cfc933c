"""``hstudio``: the command-line shell over the planner core."""


from __future__ import annotations

import sys
from pathlib import Path
from typing import Optional

import typer

from ..errors import StudioError
from ..workspace import Workspace
from . import batch, library, plan, robot, serve
from .common import fail

app = typer.Typer(help="Handover Studio: plan polite, safe robot-to-human handovers.", no_args_is_help=True,
                  add_completion=False)


@app.callback()
def _workspace(ctx: typer.Context, workspace: Optional[Path] = typer.Option(
        None, "--workspace", help="a folder of your own objects/, robots/, scenes/ and grippers/, merged with the "
        "built-in library (its entries shadow built-ins of the same name); default: $HSTUDIO_WORKSPACE")) -> None:
    """Handover Studio: plan polite, safe robot-to-human handovers."""
    if workspace is not None:
        if not workspace.is_dir():
            fail(StudioError(f"--workspace {workspace}: no such folder (it holds objects/, robots/, scenes/, "
                              "grippers/)"))
    # the process's workspace, built once here and handed to each command (never through os.environ)
    ctx.obj = Workspace.from_env() if workspace is None else Workspace.from_env().with_user(workspace)




for _module in (plan, library, serve, batch):
    for _name, _command in _module.COMMANDS.items():
        app.command(_name)(_command)
app.add_typer(plan.bench_app, name="bench")
for _name, _command in plan.BENCH_COMMANDS.items():
    plan.bench_app.command(_name)(_command)
app.add_typer(robot.robot_app, name="robot")


def main() -> None:
    """The ``hstudio`` command: ``--at X Y [YAW]`` may be given as separate numbers."""
    app(args=join_at(sys.argv[1:]), prog_name="hstudio")


def join_at(argv: list[str]) -> list[str]:
    """``--at 0.4 0.1 30`` → ``--at '0.4 0.1 30'`` (a typer option takes one value)."""
    out, k = [], 0
    while k < len(argv):
        out.append(argv[k])
        if argv[k] == "--at" and k + 1 < len(argv) and _is_number(argv[k + 1]):
            vals: list[str] = []
            while k + 1 < len(argv) and len(vals) < 3 and _is_number(argv[k + 1]):
                vals.append(argv[k + 1])
                k += 1
            out.append(" ".join(vals))
        k += 1
    return out


def _is_number(s: str) -> bool:
    try:
        float(s)
        return True
    except ValueError:
        return False
