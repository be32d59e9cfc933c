#!/usr/bin/env python
"""Robots the studio does not ship: TIAGo Pro, Kinova (Jaco 2, 6 DoF) and Romeo from example-robot-data,
each drafted by `hstudio robot init` into a fresh workspace, placed for the default scene (TIAGo Pro
backed off 0.1 m, Kinova mounted at the table's height; Romeo as drafted, 0.2 m towards the table),
then: the IK bench (DoF against the URDF's chain), and one auto plan per library object, each plan
checked by the referee. Prints the figures; asserts nothing.

    .venv/bin/python bench/robots.py [--n 2000] [--objects mug,book]
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import platform  # noqa: E402
import shutil  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from collections import Counter  # noqa: E402
from pathlib import Path  # noqa: E402

import yaml  # noqa: E402
from rich.console import Console  # noqa: E402
from rich.progress import track  # noqa: E402
from rich.table import Table  # noqa: E402

ROBOTS = {  # URDF, SRDF (inside example-robot-data's robots/), base xyz for the default scene
    "tiago_pro": ("tiago_pro_description/robots/tiago_pro.urdf", None, [-0.1, 0.0, 0.0]),
    "kinova": ("kinova_description/robots/kinova.urdf", "kinova_description/srdf/kinova.srdf", [0.1, 0.0, 0.72]),
    "romeo": ("romeo_description/urdf/romeo_small.urdf", "romeo_description/srdf/romeo.srdf", None),
}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=2000, help="IK targets per arm")
    ap.add_argument("--objects", default=None)
    args = ap.parse_args(argv)
    console = Console(width=150)
    ws = Path(tempfile.mkdtemp(prefix="hstudio-robots-"))
    os.environ["HSTUDIO_WORKSPACE"] = str(ws)
    import studio
    from studio.config import yaml_load
    from studio.planner import plan_handover
    from studio.planner.plan_json import plan_document
    from studio.planner.referee import referee
    from studio.robots.bench import ik_benchmark, machine_speed
    from studio.robots.urdf import package_folder

    console.print(f"machine speed: {machine_speed():.3f} s for 3M Python additions (lower is faster)")
    share = package_folder("example-robot-data") / "robots"
    hstudio = str(Path(sys.executable).parent / "hstudio")
    for name, (urdf, srdf, base) in ROBOTS.items():
        t = time.perf_counter()
        cmd = [hstudio, "robot", "init", str(share / urdf), "--name", name] + (["--srdf", str(share / srdf)] if srdf else [])
        subprocess.run(cmd, check=True, capture_output=True, text=True)
        p = ws / "robots" / name / "robot.yaml"
        doc = yaml_load(p.read_text(), source=str(p))
        doc["base"]["xyz"] = base or [0.2, 0.0, doc["base"]["xyz"][2]]
        p.write_text(yaml.safe_dump(doc, sort_keys=False))
        console.print(f"{name}: drafted by robot init in {time.perf_counter() - t:.1f} s")
    objects = args.objects.split(",") if args.objects else studio.list_objects()
    ik_rows, plan_rows = [], {}
    for name in ROBOTS:
        robot = studio.load_robot(name)
        for arm in robot.arms:
            ik_rows.append(ik_benchmark(name, arm, args.n))
    for name in ROBOTS:
        for obj in track(objects, description=f"{name}: planning", console=console):
            t = time.perf_counter()
            p = plan_handover(obj, name, mode="auto", seed=0)
            dt = time.perf_counter() - t
            checks = referee(plan_document(p)).ok if p.ok else None
            plan_rows.setdefault(name, []).append((obj, p.status, p.mode, dt, checks, p.reason))
    day = time.strftime("%Y-%m-%d")
    t = Table(title=f"bench/robots.py: IK — {platform.node()} ({os.cpu_count()} cores), {day}")
    for col in ("robot", "arm", "DoF", "URDF DoF", "targets", "success", "mean [ms]", "p99 [ms]"):
        t.add_column(col)
    for r in ik_rows:
        t.add_row(r.robot, r.arm, str(r.dof), str(r.source_dof), str(r.n), f"{100 * r.success:.2f} %",
                  f"{r.mean_ms:.3f}", f"{r.p99_ms:.2f}", style="red" if r.dof != r.source_dof else None)
    console.print(t)
    t = Table(title=f"bench/robots.py: auto plans of the {len(objects)} library objects on the default scene")
    for col in ("robot", "ok", "direct / h2g2", "referee", "median time [s]", "max [s]", "failures (status ×n)"):
        t.add_column(col, overflow="fold")
    for name, rows in plan_rows.items():
        ok = [r for r in rows if r[1] == "ok"]
        modes = Counter(r[2] for r in ok)
        passed = sum(1 for r in ok if r[4])
        fails = Counter(r[1] for r in rows if r[1] != "ok")
        t.add_row(name, f"{len(ok)}/{len(rows)}", f"{modes.get('direct', 0)} / {modes.get('h2g2', 0)}",
                  f"{passed}/{len(ok)} pass", f"{statistics.median(r[3] for r in rows):.2f}",
                  f"{max(r[3] for r in rows):.2f}", ", ".join(f"{k} ×{v}" for k, v in fails.most_common()))
    console.print(t)
    for name, rows in plan_rows.items():
        for obj, status, _mode, _dt, _checks, reason in rows:
            if status != "ok":
                console.print(f"  {name} {obj}: {status} — {reason[:120]}", soft_wrap=True)
    shutil.rmtree(ws, ignore_errors=True)


if __name__ == "__main__":
    main()
