"""``hstudio robot init URDF [--srdf SRDF]``: draft a robot.yaml into the workspace (registered on
the app (``studio.cli``); the drafting is ``studio.robots.draft``)."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer
from rich.markup import escape
from rich.table import Table

from ..errors import ConfigError, StudioError
from .common import console, fail, workspace_of

robot_app = typer.Typer(help="Bring your own robot: draft a robot.yaml from a URDF.", no_args_is_help=True)


@robot_app.command("init")
def init(ctx: typer.Context, urdf: Path = typer.Argument(..., help="the robot's URDF"),
         srdf: Optional[Path] = typer.Option(None, help="its SRDF: arm groups, group states, disabled collision pairs"),
         name: Optional[str] = typer.Option(None, help="the robot's name (default: the URDF's robot name)"),
         out: Optional[Path] = typer.Option(None, help="the robot's folder (default: <workspace>/robots/<name>)"),
         package: list[str] = typer.Option([], help="NAME=DIR: where package://NAME/ meshes are (repeatable)"),
         force: bool = typer.Option(False, help="replace an existing robot.yaml")) -> None:
    """Write a draft robot.yaml for URDF, load it, and say what it could not decide."""
    from ..robots import load_robot
    from ..robots.draft import draft_robot, write_draft
    from ..robots.draft_fit import hand_tcp, rest_pose, stand_on_floor

    try:
        dirs = {}
        for p in package:
            if "=" not in p:
                raise ConfigError(f"--package {p!r}: give NAME=DIR (the folder that package://NAME/ stands for)")
            k, v = p.split("=", 1)
            dirs[k] = Path(v).expanduser().resolve()
        d = draft_robot(urdf, srdf, name, dirs)
        if out is None:
            ws = workspace_of(ctx).user
            if ws is None:
                raise ConfigError("where should the robot go? give --workspace DIR (before 'robot'), set "
                                  "HSTUDIO_WORKSPACE, or give --out FOLDER")
            out = ws / "robots" / d.name
        path = write_draft(d, out, overwrite=force)
        robot = load_robot(path, workspace_of(ctx))
        from pinocchio.rpy import matrixToRpy  # (R = Rz Ry Rx, as URDF)

        for arm in d.needs_tcp:  # no end-effector frame: a TCP from the hand's geometry
            T = hand_tcp(robot, arm)
            if T is not None:
                d.yaml["arms"][arm]["tcp"] = {"xyz": [round(float(v), 4) for v in T[:3, 3]],
                                              "rpy": [round(float(v), 4) for v in matrixToRpy(T[:3, :3])]}
        if d.needs_tcp:
            robot = load_robot(write_draft(d, out, overwrite=True), workspace_of(ctx))
        if d.needs_home:  # no SRDF state: sample a resting pose (with the TCP above) and write the draft again
            for arm in d.needs_home:
                d.yaml["arms"][arm]["home"] = [round(float(v), 4) for v in rest_pose(robot, arm)]
            robot = load_robot(write_draft(d, out, overwrite=True), workspace_of(ctx))
        z, shoulder = stand_on_floor(robot)
        if abs(z) > 1e-4:
            d.yaml["base"]["xyz"][2] = round(z, 4)
            d.notes.append(f"base: z = {z:.3f} m puts the lowest collision geometry on the floor; a robot on a "
                           "pedestal or a mobile base needs its own height and position in the scene")
        if shoulder < 0.9:
            d.notes.append(f"the arms' first joints are {shoulder:.2f} m above the floor: on a 0.72 m table they "
                           "reach little; mount the robot higher (base: xyz z) if it stands on a pedestal")
        if abs(z) > 1e-4 or shoulder < 0.9:  # the base and the notes only: the loaded robot's joints, gripper
            write_draft(d, out, overwrite=True)  # and self-collision pairs do not depend on them
        contacts = robot.collision().home_contacts
    except StudioError as exc:
        fail(exc)
    t = Table(title=f"{escape(d.name)}: {escape(str(path))}")
    for col in ("arm", "DoF", "URDF joints", "tip", "gripper", "home", "arm from"):
        t.add_column(col, overflow="fold")
    for arm, a in d.arms.items():
        t.add_row(arm, str(robot.arm_info(arm).dof), str(a["dof"]), a["tip"], a["gripper"], a["home"], a["from"])
    console.print(t)
    if d.yaml["lock"]:
        console.print(f"locked: {len(d.yaml['lock'])} joints; body links: {len(d.yaml['body_links'])}")
    for n in d.notes:
        console.print(f"[yellow]could not decide:[/] {escape(n)}", soft_wrap=True)
    if contacts:
        console.print(f"[yellow]touching at home[/] (these pairs are never checked): "
                      f"{escape(', '.join(f'{a}–{b}' for a, b in contacts[:8]))}"
                      f"{' …' if len(contacts) > 8 else ''}", soft_wrap=True)
    console.print(f"next: hstudio --workspace <ws> plan mug --robot {d.name}")
