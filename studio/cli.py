"""``hstudio``: the command-line shell over the planner core."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer
from rich.console import Console
from rich.table import Table

from .errors import StudioError

app = typer.Typer(help="Handover Studio: plan polite, safe robot-to-human handovers.", no_args_is_help=True,
                  add_completion=False)
console = Console(width=max(Console().width, 110))


def _fail(exc: Exception) -> None:
    console.print(f"[bold red]error:[/] {exc}")
    raise typer.Exit(2)


@app.command()
def objects() -> None:
    """List the object library."""
    from .objects import list_objects, load_object

    t = Table(title="object library")
    for col in ("name", "faces", "mass [kg]", "extents [m]", "parts"):
        t.add_column(col)
    for name in list_objects():
        o = load_object(name)
        t.add_row(name, str(len(o.mesh.faces)), f"{o.mass:.2f}", " × ".join(f"{e:.3f}" for e in o.mesh.extents),
                  ", ".join(f"{p.name} ({p.role})" for p in o.parts))
    console.print(t)


@app.command()
def grasps(
    obj: str = typer.Argument("mug", help="library name, object.yaml or mesh file"),
    gripper: Optional[str] = typer.Option(None, help="gripper name in configs/grippers or a YAML path"),
    config: Optional[Path] = typer.Option(None, help="planner config YAML (default configs/planner.yaml)"),
    top: int = typer.Option(15, min=1, help="rows to print"),
    json_out: Optional[Path] = typer.Option(None, "--json", help="write candidates, scores and funnel here"),
    mid_air: bool = typer.Option(False, "--mid-air", help="no table under the object (H2G2's mid-air copy)"),
    show_infeasible: bool = typer.Option(False, "--infeasible", help="print infeasible grasps too"),
) -> None:
    """Compute grasp sites of OBJECT, score them with GC5 and print the ranking and the funnel."""
    from .config import load_gripper, load_planner_config
    from .gc5 import score_grasps
    from .grasps import compute_grasps
    from .objects import load_object
    from .report import grasps_document, write_json

    try:
        cfg = load_planner_config(config)
        o = load_object(obj, config=cfg)
        g = load_gripper(gripper or cfg.default_gripper)
        with console.status(f"computing grasps of {o.name} ({len(o.mesh.faces)} faces)…"):
            cands = compute_grasps(o, g, config=cfg, support=None if mid_air else "rest")
            scored = score_grasps(o, cands, config=cfg)
    except StudioError as exc:
        _fail(exc)
    for w in o.warnings:
        console.print(f"[yellow]warning:[/] {w}")
    n_feas = int(scored.feasible.sum())
    t = Table(title=f"{o.name}: {len(cands)} collision-free candidates, {n_feas} GC5-feasible "
                    f"({g.name}, {cands.timing['total'] * 1000:.0f} ms)")
    for col in ("#", "site", "w (mm)", "total", "shape", "coll", "func", "safety", "manners", "reason"):
        t.add_column(col, justify="right" if col != "reason" else "left", overflow="fold")
    rows = scored.order if show_infeasible else scored.order[:n_feas]
    for rank, i in enumerate(rows[:top], start=1):
        style = None if scored.feasible[i] else "dim"
        t.add_row(str(rank), str(int(cands.site_ids[i])), f"{cands.widths[i] * 1000:.1f}",
                  f"{scored.total[i]:.3f}", *(f"{v:.2f}" for v in scored.terms[i]),
                  str(scored.reasons[i]) or "ok", style=style)
    console.print(t)
    if n_feas == 0:
        console.print("[bold yellow]no GC5-feasible grasp:[/] "
                      + (", ".join(sorted(set(scored.reasons))) if len(cands) else cands.funnel.summary()))
    f = Table(title="funnel")
    for col in ("stage", "entered", "survived", "died because"):
        f.add_column(col)
    for s in cands.funnel.stages:
        f.add_row(s.name, f"{s.entered} {s.unit}", str(s.survived),
                  ", ".join(f"{v} {k}" for k, v in s.died.items()))
    console.print(f)
    if json_out:
        write_json(json_out, grasps_document(o, scored))
        console.print(f"wrote {json_out}")


@app.command()
def version() -> None:
    """Print the version."""
    from . import __version__

    console.print(__version__)


if __name__ == "__main__":
    app()
