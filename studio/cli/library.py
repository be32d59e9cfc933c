"""``hstudio objects``, ``robots``, ``scenes``: what the built-in library and the workspace hold,
and where each entry comes from (registered on the app by ``studio.cli``)."""

from __future__ import annotations

import typer
from rich.markup import escape
from rich.table import Table

from ..errors import StudioError
from ..workspace import Workspace
from .common import console, workspace_of


def _origin(ws: Workspace, kind: str, name: str) -> str:
    """'workspace' or 'built-in', with the shadowing noted (``Workspace.named``)."""
    origin = ws.named(kind)[name][0]
    if origin == "workspace" and name in ws.named(kind, only="built-in"):
        return "workspace (shadows the built-in)"
    return origin


def _loaded(ws: Workspace, kind: str, load, t: Table, style: str = "red"):
    """(name, origin, what ``load(name)`` gives) for each entry of ``kind`` that loads; one that does
    not gets a row of ``t`` with its origin and its error in the last column instead."""
    blanks = len(t.columns) - 3
    for name in ws.named(kind):
        origin = _origin(ws, kind, name)
        try:
            item = load(name, workspace=ws)
        except StudioError as exc:  # e.g. a robot whose URDF package is not installed
            t.add_row(name, origin, *[""] * blanks, f"[{style}]{escape(str(exc))}[/]")
            continue
        yield name, origin, item


def objects(ctx: typer.Context) -> None:
    """List the object library."""
    from ..objects.model import load_object

    t = Table(title="objects (the library's objects/ and the workspace's)")
    for col in ("name", "from", "faces", "mass [kg]", "extents [m]", "parts"):
        t.add_column(escape(col))
    for name, origin, o in _loaded(workspace_of(ctx), "objects", load_object, t):
        t.add_row(name, origin, str(len(o.mesh.faces)), f"{o.mass:.2f}",
                  " × ".join(f"{e:.3f}" for e in o.mesh.extents), ", ".join(f"{p.name} ({p.role})" for p in o.parts))
    console.print(t)


def robots(ctx: typer.Context) -> None:
    """List the robots: arms, DoF, TCP frames and grippers."""
    from ..robots import load_robot

    t = Table(title="robots (robots/<name>/robot.yaml, the library's and the workspace's)")
    for col in ("robot", "from", "kind", "arm", "DoF", "TCP frame", "gripper", "TCP at home [m]", "note"):
        t.add_column(escape(col))
    for name, origin, r in _loaded(workspace_of(ctx), "robots", load_robot, t, style="yellow"):
        for arm in r.arms:
            a = r.arm_info(arm)
            p = r.fk(arm, a.home)[:3, 3]
            t.add_row(name, origin, r.spec.kind, arm, str(a.dof), a.tcp_frame, a.gripper.name,
                      " ".join(f"{v:+.3f}" for v in p), r.spec.description[:40])
    console.print(t)


def scenes(ctx: typer.Context) -> None:
    """List the scenes: robot, table, objects and the human receiver."""
    from ..world.scene import load_scene

    t = Table(title="scenes (configs/scenes/*.yaml and the workspace's scenes/*.yaml, scenes/*/scene.yaml)")
    for col in ("scene", "from", "robot", "objects", "human", "handover region centre [m]"):
        t.add_column(escape(col), overflow="fold")
    for name, origin, sc in _loaded(workspace_of(ctx), "scenes", load_scene, t):
        h = sc.human
        for w in sc.warnings:
            console.print(f"[yellow]warning:[/] scene {name!r}: {escape(w)}", soft_wrap=True)
        t.add_row(name, origin, sc.robot.name, ", ".join(o.name for o in sc.objects),
                  f"{h.height:.2f} m, {h.handedness}-handed at ({h.position[0]:.2f}, {h.position[1]:.2f})",
                  " ".join(f"{v:+.3f}" for v in h.region.center))
    console.print(t)


COMMANDS = {"objects": objects, "robots": robots, "scenes": scenes}
