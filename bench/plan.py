#!/usr/bin/env python
"""Handover-planning benchmark: every library object on the default scene, with the humanoid and
with Baxter, direct and forced H2G2. Prints status, median time of N runs and the funnel; asserts
nothing. Targets: a direct plan <= 1 s, an H2G2 plan <= 3 s, the pair search <= 0.5 s per mid-air pose.

    .venv/bin/python bench/plan.py [--runs 5] [--objects mug,book] [--robots humanoid,baxter]
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402

from rich.console import Console  # noqa: E402
from rich.markup import escape  # noqa: E402
from rich.progress import track  # noqa: E402
from rich.table import Table  # noqa: E402

import studio  # noqa: E402
from studio.planner import plan_handover  # noqa: E402
from studio.robots.bench import machine_speed  # noqa: E402


def funnel_summary(plan) -> str:
    """The funnel in one line: direct, the counts of its stage; H2G2, the mid-air poses tried and
    the counts at the last one (the pose that planned, when one did)."""
    direct = [f for f in plan.funnel if f.id == "direct"]
    if direct:
        return "→".join(str(c.n) for c in direct[-1].counts)
    poses = [f for f in plan.funnel if "mid-air pose" in f.id]
    if not poses:
        return "; ".join(f"{f.name}: {next(iter(f.died), '')}" for f in plan.funnel)[:60]
    last = next((f for f in poses if f.survived), poses[-1])
    keys = ("set1_pick", "set1_midair", "set2_gc5", "pairs_boxes", "pairs_robot", "pairs_present")
    return f"{len(poses)} poses; {last.id.split()[1]}: " + "→".join(str(last.count(k)) for k in keys)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--objects", default=",".join(studio.list_objects()))
    ap.add_argument("--robots", default="humanoid,baxter")
    ap.add_argument("--modes", default="direct,h2g2")
    args = ap.parse_args(argv)
    console = Console(width=170)
    speed = machine_speed()
    console.print(f"machine speed: {speed:.3f} s for 3M Python additions (lower is faster; this VM "
                  "ranges 0.18-0.5 s over a day)")
    jobs = [(o, r, m) for r in args.robots.split(",") for o in args.objects.split(",") for m in args.modes.split(",")]
    rows = []
    for obj, robot, mode in track(jobs, description="planning", console=console):
        times, plan = [], None
        for _ in range(args.runs):
            t = time.perf_counter()
            plan = plan_handover(obj, robot, "default", mode=mode)
            times.append(time.perf_counter() - t)
        poses = [f for f in plan.funnel if "mid-air pose" in f.id]
        pose = max((f.time or 0.0 for f in poses), default=None)
        search = max((f.pair_search_time or 0.0 for f in poses), default=None)
        rows.append((obj, robot, mode, plan, statistics.median(times), pose, min(times), search))
    t = Table(title=f"bench/plan.py — {platform.node()} ({os.cpu_count()} cores), one thread, "
                    f"{time.strftime('%Y-%m-%d')}, median of {args.runs}")
    for col in ("object", "robot", "mode", "status", "time [s]", "best [s]", "max per mid-air pose [s]",
                "max pair search [s]", "segments", "funnel", "reason"):
        t.add_column(escape(col), overflow="fold", justify="right" if "[s]" in col or col == "segments" else "left")
    for obj, robot, mode, p, med, pose, best, search in rows:
        target = 1.0 if mode == "direct" else 3.0
        style = "red" if (p.ok and med > target) else (None if p.ok else "yellow")
        t.add_row(obj, robot, mode, p.status, f"{med:.2f}", f"{best:.2f}", "" if pose is None else f"{pose:.2f}",
                  "" if search is None else f"{search:.2f}", str(len(p.segments)), funnel_summary(p), p.reason[:60],
                  style=style)
    console.print(t)
    console.print("funnel: direct = candidates (all arms) → GC5-feasible and in reach → pick → lift → "
                  "presentation → motion; H2G2 = poses tried; hand order: set 1 picked → set 1 at mid-air → "
                  "set 2 GC5 → pairs past the box test → hand 2 at mid-air → exchange planned")
    for mode, target in (("direct", 1.0), ("h2g2", 3.0)):
        ok = [r for r in rows if r[2] == mode and r[3].ok]
        n = len([r for r in rows if r[2] == mode])
        if n:
            within = sum(r[4] <= target for r in ok)
            best = sum(r[6] <= target for r in ok)
            console.print(f"{mode}: {len(ok)}/{n} planned; {within} of them within {target:.0f} s by the median, "
                          f"{best} by the best run; median "
                          f"{statistics.median([r[4] for r in ok]) if ok else float('nan'):.2f} s")
    poses = [r[5] for r in rows if r[5] is not None]
    searches = [r[7] for r in rows if r[7] is not None]
    if poses:
        console.print(f"mid-air poses: the longest took {max(poses):.2f} s with its exchange motions, "
                      f"{max(searches):.2f} s for the pair search alone; {sum(p <= 0.5 for p in searches)} of "
                      f"{len(searches)} H2G2 runs kept the pair search within 0.5 s at every pose "
                      f"({sum(p <= 0.5 for p in poses)} with the exchange motions)")
    console.print(f"machine speed after: {machine_speed():.3f} s")


if __name__ == "__main__":
    main()
