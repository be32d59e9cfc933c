"""``hstudio grasps``, ``ik``, ``bench ik``, ``plan``, ``validate``: the planner's commands."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer
from rich.markup import escape
from rich.table import Table

from ..errors import ConfigError, StudioError
from .common import console, fail, figure, warn_scene, workspace_of


def grasps(
    ctx: typer.Context,
    obj: str = typer.Argument("mug", help="library name, object.yaml or mesh file"),
    gripper: Optional[str] = typer.Option(None, help="gripper name in configs/grippers or a YAML path"),
    config: Optional[Path] = typer.Option(None, help="planner config YAML (default configs/planner.yaml)"),
    top: int = typer.Option(15, min=1, help="rows to print"),
    json_out: Optional[Path] = typer.Option(None, "--json", help="write candidates, scores and funnel here"),
    mid_air: bool = typer.Option(False, "--mid-air", help="no table under the object (H2G2's mid-air copy)"),
    show_infeasible: bool = typer.Option(False, "--infeasible", help="print infeasible grasps too"),
) -> None:
    """Compute grasp sites of OBJECT, score them with GC5 and print the ranking and the funnel."""
    from ..config import load_gripper, load_planner_config
    from ..gc5 import score_grasps
    from ..grasps import compute_grasps
    from ..grasps.document import grasps_document, write_json
    from ..objects.model import load_object

    try:
        cfg = load_planner_config(config)
        ws = workspace_of(ctx)
        o = load_object(obj, config=cfg, workspace=ws)
        g = load_gripper(gripper or cfg.default_gripper, ws)
        with console.status(f"computing grasps of {o.name} ({len(o.mesh.faces)} faces)…"):
            cands = compute_grasps(o, g, config=cfg, support=None if mid_air else "rest")
            scored = score_grasps(o, cands, config=cfg)
    except StudioError as exc:
        fail(exc)
    for w in o.warnings:
        console.print(f"[yellow]warning:[/] {w}")
    n_feas = int(scored.feasible.sum())
    t = Table(title=f"{o.name}: {len(cands)} collision-free candidates, {n_feas} GC5-feasible "
                    f"({g.name}, {cands.timing['total'] * 1000:.0f} ms)")
    for col in ("#", "site", "w (mm)", "total", "shape", "coll", "func", "safety", "manners", "reason"):
        t.add_column(escape(col), justify="right" if col != "reason" else "left", overflow="fold")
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
        f.add_column(escape(col))
    for s in cands.funnel.stages:
        f.add_row(s.name, f"{s.entered} {s.unit}", str(s.survived),
                  ", ".join(f"{v} {k}" for k, v in s.died.items()))
    console.print(f)
    if json_out:
        write_json(json_out, grasps_document(o, scored))
        console.print(f"wrote {json_out}")


def ik(
    ctx: typer.Context,
    robot: str = typer.Argument(..., help="robot name or robot.yaml"),
    arm: str = typer.Argument(..., help="arm name (see hstudio robots)"),
    x: float = typer.Argument(...), y: float = typer.Argument(...), z: float = typer.Argument(...),
    qw: float = typer.Argument(...), qx: float = typer.Argument(...), qy: float = typer.Argument(...),
    qz: float = typer.Argument(...),
    timeout: float = typer.Option(0.05, help="time budget [s]"),
) -> None:
    """Solve IK for the TCP of ARM at position x y z [m] and orientation quaternion qw qx qy qz (world)."""
    import numpy as np

    from ..geometry import make_T, matrix_from_quat_wxyz
    from ..robots import load_robot

    try:
        r = load_robot(robot, workspace_of(ctx))
        q = np.array([qw, qx, qy, qz], float)
        if not np.isfinite(q).all() or np.linalg.norm(q) < 1e-9:
            raise StudioError("the quaternion qw qx qy qz must be finite and non-zero")
        T = make_T(matrix_from_quat_wxyz(q / np.linalg.norm(q)), np.array([x, y, z]))
        res = r.ik(arm, T, timeout=timeout)
    except StudioError as exc:
        fail(exc)
    a = r.arm_info(arm)
    state = "[green]solved[/]" if res.success else "[red]not solved[/]"
    if np.isfinite(res.rot_err):
        console.print(f"{state} in {res.time * 1e3:.2f} ms, {res.iterations} iterations, {res.restarts} restarts; "
                      f"position error {res.pos_err * 1e3:.4f} mm, rotation error {np.degrees(res.rot_err):.4f}°")
    else:
        console.print(f"{state}: {res.reason}")
        raise typer.Exit(1)
    t = Table(title=f"{r.name} {arm}")
    for col in ("joint", "q [rad]", "q [deg]", "lower", "upper"):
        t.add_column(escape(col), justify="right", min_width=9, no_wrap=True)
    for n, v, lo, hi in zip(a.joints, res.q, a.lower, a.upper):
        t.add_row(n, f"{v:+.5f}", f"{np.degrees(v):+.2f}", f"{lo:+.3f}", f"{hi:+.3f}")
    console.print(t)
    if not res.success:
        console.print(f"[yellow]why:[/] {res.reason}")
        raise typer.Exit(1)




bench_app = typer.Typer(help="Benchmarks (figures printed, nothing asserted).", no_args_is_help=True)


def bench_ik(n: int = typer.Option(10_000, help="targets per arm"),
             arms: Optional[str] = typer.Option(None, help="robot:arm,... (default: humanoid both arms, panda, baxter left)")) -> None:
    """The IK benchmark (TRAC-IK protocol), as bench/ik.py."""
    import runpy

    script = Path(__file__).resolve().parents[2] / "bench" / "ik.py"
    argv = ["--n", str(n)] + (["--arms", arms] if arms else [])
    if script.is_file():
        import sys

        sys.argv = [str(script), *argv]
        runpy.run_path(str(script), run_name="__main__")
    else:
        fail(StudioError(f"bench/ik.py not found next to the package ({script})"))


def plan(
    ctx: typer.Context,
    obj: str = typer.Argument("mug", help="scene object name, library name, object.yaml or mesh file"),
    robot: Optional[str] = typer.Option(None, help="robot name (default: the scene's)"),
    scene: str = typer.Option("default", help="scene name or YAML"),
    mode: str = typer.Option("auto", help="auto | direct | h2g2"),
    seed: int = typer.Option(0, help="random seed (plans are deterministic per seed)"),
    out: Optional[Path] = typer.Option(None, "-o", "--out", help="write the plan JSON here"),
    timing: bool = typer.Option(False, "--timing", help="put how long each stage took into the written JSON "
                                "(without: the same bytes for the same inputs and seed)"),
    at: Optional[str] = typer.Option(None, "--at", metavar="X Y [YAW]",
                                     help="put the object on the table at world X Y [m], turned YAW [deg] from its "
                                          "resting pose (also X,Y[,YAW])"),
) -> None:
    """Plan the handover of OBJECT: grasp(s), presentation, the six-segment (or H2G2) motion."""
    from ..planner import plan_world
    from ..planner.plan_json import write_plan
    from ..world.builder import build_world
    from ..world.request import PlanRequest

    try:
        request = PlanRequest(object=obj, robot=robot, scene=scene, mode=mode, seed=seed,
                              at=None if at is None else table_spot(at))
        with console.status(f"loading {obj} and the scene…"):
            world = build_world(request, workspace=workspace_of(ctx))
        warn_scene(world.scene)
        with console.status(f"planning the handover of {obj} ({mode})…"):
            p = plan_world(world)
    except StudioError as exc:
        fail(exc)
    colour = "green" if p.ok else "red"
    console.print(f"[bold]{p.object_name}[/] by {p.robot_name}: mode [bold]{p.mode}[/], status [{colour}]{p.status}[/]"
                  + (f" — {p.reason}" if p.reason else ""))
    console.print(f"rule: {p.mode_rule}")
    if p.grasps:
        t = Table(title="grasps used")
        for col in ("arm", "role", "w (mm)", "total", "shape", "coll", "func", "safety", "manners"):
            t.add_column(escape(col), justify="left" if col in ("arm", "role") else "right")
        for g in p.grasps:
            sc = g.scores
            t.add_row(g.arm, g.role, f"{g.width * 1000:.1f}", f"{sc['total']:.3f}", f"{sc['shape']:.2f}",
                      f"{sc['collision']:.2f}", f"{sc['functionality']:.2f}", f"{sc['safety']:.2f}", f"{sc['manners']:.2f}")
        console.print(t)
    if p.segments:
        t = Table(title=f"segments ({p.duration:.2f} s)")
        for col in ("#", "segment", "arm", "planner", "samples", "start [s]", "duration [s]"):
            t.add_column(escape(col), justify="left" if col in ("segment", "arm", "planner") else "right")
        for k, s in enumerate(p.segments):
            t.add_row(str(k), s.kind, s.arm, s.planner, str(len(s.t)), f"{s.t[0]:.2f}", f"{s.t[-1] - s.t[0]:.2f}")
        console.print(t)
    f = Table(title="funnel")
    for col in ("stage", "counts", "died because"):
        f.add_column(col, overflow="fold")
    for st in p.funnel:
        f.add_row(st.name, " → ".join(f"{c.n} {c.label}" for c in st.counts),
                  ", ".join(f"{v} {k}" for k, v in st.died.items()))
    console.print(f)
    if p.failures:
        console.print(f"[yellow]failures met:[/] {len(p.failures)}; the reported one first: {p.failures[0].message}")
    console.print("timing: " + ", ".join(f"{k} {v:.3f} s" for k, v in p.timing.items()))
    if out:
        write_plan(out, p, include_timing=timing)  # without: the same bytes for the same inputs and seed
        console.print(f"wrote {out}")
    if not p.ok:
        raise typer.Exit(1)


def validate(ctx: typer.Context, path: Path = typer.Argument(..., help="a plan JSON written by hstudio plan or the API"),
             config: Optional[Path] = typer.Option(None, help="planner config YAML (default configs/planner.yaml)"),
             obj: Optional[Path] = typer.Option(None, "--object", help="the object.yaml or mesh the plan was made "
                                                "from, when it is not in the library (a scan)")
             ) -> None:
    """Referee a plan JSON: the schema, its status, the robot and base it names, FK replay, time,
    joint steps, continuity, position and velocity limits, a collision re-check against its scene,
    and the etiquette. Prints every check with its figure; exits 0 only when all pass."""
    from ..config import load_planner_config
    from ..objects.model import list_objects, load_object
    from ..planner.plan_json import load_plan
    from ..planner.referee import referee

    try:
        doc = load_plan(path)
        cfg = load_planner_config(config)
        objects = None
        if obj is not None:
            model = load_object(obj, config=cfg, workspace=workspace_of(ctx))
            if model.name != doc.object.name:
                raise StudioError(f"{path} is a plan of {doc.object.name!r}; --object {obj} is {model.name!r}")
            objects = {model.name: model}.get
        verdict = referee(doc, cfg, objects, workspace_of(ctx))
    except StudioError as exc:
        fail(exc)
    t = Table(title=f"{escape(str(path))}: {doc.object.name} by {doc.robot.name}, {doc.mode}, "
                    f"{len(doc.segments)} segments")
    for col in ("check", "", "figure", "limit"):
        t.add_column(col, no_wrap=True)
    t.add_column("detail")
    for c in verdict.checks:
        t.add_row(escape(c.name), "[green]ok[/]" if c.ok else "[bold red]FAIL[/]", escape(figure(c.figure)),
                  escape(c.limit), escape(c.detail))
    console.print(t)
    if verdict.ok:
        console.print(f"[green]ok[/]: all {len(verdict.checks)} checks passed")
        return
    console.print(f"[red]not ok[/]: {len(verdict.failed)} of {len(verdict.checks)} checks failed "
                  f"in {escape(str(path))}:")
    for c in verdict.failed:
        console.print(f"  - {escape(c.message)}", soft_wrap=True)
    if obj is None and doc.object.name not in list_objects(workspace=workspace_of(ctx)):
        console.print(f"(the plan's object {doc.object.name!r} is not in the library: give the file it was made "
                      f"from with --object PATH)", soft_wrap=True)
    raise typer.Exit(1)




def table_spot(at: str) -> tuple[float, ...]:
    """``--at``'s X Y [YAW] (spaces or commas) as numbers, or ConfigError saying what it takes."""
    try:
        vals = tuple(float(v) for v in at.replace(",", " ").split())
    except ValueError:
        vals = ()
    if len(vals) not in (2, 3):
        raise ConfigError(f"--at takes X Y [YAW]: two or three numbers (metres, degrees), got {at!r}")
    return vals


COMMANDS = {"grasps": grasps, "ik": ik, "plan": plan, "validate": validate}
BENCH_COMMANDS = {"ik": bench_ik}
