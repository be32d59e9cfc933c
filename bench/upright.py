#!/usr/bin/env python
"""Upright through the joint-space search: projection against rejection (issue 14, item 1).

When a carry or an exchange cannot go straight, RRT-Connect searches the arm's joint space, and a
keep-upright object adds a constraint (its up axis within ``handover.upright_tol_deg`` of vertical)
that most of the joint space breaks. Two ways to search under it (``motion.constrained_search``):

- ``rejection``: nodes and edges that tilt the object are refused like colliding ones;
- ``projection``: every new node is first projected onto the constraint by Gauss-Newton steps on
  the up axis's height (``etiquette.UprightCheck.project``), as CBiRRT does.

Measured on the planner's own queries: every keep-upright object of the library and of the YCB
development set is planned (humanoid and Baxter, direct and forced H2G2), and each constrained
search the planner starts is run on the spot both ways, with the same check, seed and the full
iteration budget: solved or not, iterations, time, path length. Then every plan again with each
setting, end to end, each setting in a fresh process of its own: both start with empty caches (in
this process the first part has built the grasp candidates under the default setting, projection,
and a rejection config misses them). Asserts nothing.

    .venv/bin/python bench/upright.py [--robots humanoid,baxter] [--modes direct,h2g2] [--seeds 3] [--no-searches]
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
from fresh_process import run_fresh  # noqa: E402  (bench/ is on the path of a bench script)
from rich.console import Console  # noqa: E402
from rich.markup import escape  # noqa: E402
from rich.progress import track  # noqa: E402
from rich.table import Table  # noqa: E402

import studio  # noqa: E402
from studio.config import load_planner_config  # noqa: E402
from studio.datasets.ycb import ycb_objects  # noqa: E402
from studio.planner import moves, plan_handover  # noqa: E402
from studio.planner.motion import rrt_path  # noqa: E402

METHODS = ("rejection", "projection")


def upright_objects() -> list[tuple[str, str]]:
    """(label, planner argument) of every keep-upright object: library, then the YCB dev set."""
    out = [(n, n) for n in studio.list_objects() if studio.load_object(n).keep_upright]
    out += [(f"ycb/{n}", str(p)) for n, p in sorted(ycb_objects().items()) if studio.load_object(str(p)).keep_upright]
    return out


class Recorder:
    """Wraps ``moves.rrt_path``: a search with a projection available is run both ways at once (the
    checks are re-posed between searches, so a search can only be repeated where it happens)."""

    def __init__(self, seeds: int):
        self.rows: list[dict] = []
        self.seeds = seeds

    def __call__(self, qa, qb, lo, hi, check, seed=0, max_iter=1500, mc=None, coarse=True, project=None):
        proj = getattr(check, "project", None)
        if proj is None:
            return rrt_path(qa, qb, lo, hi, check, seed=seed, max_iter=max_iter, mc=mc, coarse=coarse)
        row = {"budget": max_iter}
        for method in METHODS:
            runs = []
            for s in range(self.seeds):
                t = time.perf_counter()
                r = rrt_path(qa, qb, lo, hi, check, seed=seed + s, max_iter=max_iter, mc=mc,
                             project=proj if method == "projection" else None)
                dt = time.perf_counter() - t
                length = float(np.abs(np.diff(r.q, axis=0)).sum()) if r.ok else None
                runs.append((r.ok, r.iterations, dt, length))
            row[method] = runs
        self.rows.append(row)
        return rrt_path(qa, qb, lo, hi, check, seed=seed, max_iter=max_iter, mc=mc, coarse=coarse, project=project)


def end_to_end(method: str, robots: str, modes: str) -> dict:
    """In a fresh process: every case planned with ``motion.constrained_search = method``."""
    base = load_planner_config()
    cfg = base.model_copy(update={"motion": base.motion.model_copy(update={"constrained_search": method})})
    ok, times = 0, []
    for _label, arg, robot, mode in _cases(robots, modes):
        s = time.perf_counter()
        p = plan_handover(arg, robot, "default", mode=mode, config=cfg)
        times.append(time.perf_counter() - s)
        ok += p.ok
    return {"ok": ok, "times": times}


def _cases(robots: str, modes: str) -> list[tuple[str, str, str, str]]:
    objs = upright_objects()
    return [(label, arg, r, m) for r in robots.split(",") for m in modes.split(",") for label, arg in objs]


def main(argv=None) -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--robots", default="humanoid,baxter")
    ap.add_argument("--modes", default="direct,h2g2")
    ap.add_argument("--seeds", type=int, default=3, help="seeds per recorded search and method")
    ap.add_argument("--no-searches", action="store_true", help="only the end-to-end plans")
    ap.add_argument("--e2e", choices=METHODS, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.e2e:
        print(json.dumps(end_to_end(args.e2e, args.robots, args.modes)))
        return
    console = Console(width=150)
    cases = _cases(args.robots, args.modes)

    if not args.no_searches:
        searches(cases, args, console)
    # 2. the plans end to end with each setting, each in a fresh process (both cold at the start)
    t2 = Table(title="plans of the keep-upright objects end to end, each setting in a fresh process")
    for col in ("method", "planned", "median time [s]", "total [s]"):
        t2.add_column(escape(col), justify="right" if col != "method" else "left")
    for method in track(METHODS, description="planning end to end (a fresh process per setting)", console=console):
        out, why = run_fresh(__file__, "--e2e", method, "--robots", args.robots, "--modes", args.modes)
        if out is None:
            raise RuntimeError(f"the {method} plans failed: {why}")
        t2.add_row(method, f"{out['ok']}/{len(cases)}", f"{statistics.median(out['times']):.2f}",
                   f"{sum(out['times']):.1f}")
    console.print(t2)


def searches(cases, args, console) -> None:
    """1. the planner's constrained searches, each run both ways."""
    rec = Recorder(args.seeds)
    real = moves.rrt_path
    moves.rrt_path = rec
    try:
        for _label, arg, robot, mode in track(cases, description="recording the constrained searches", console=console):
            plan_handover(arg, robot, "default", mode=mode)
    finally:
        moves.rrt_path = real
    t = Table(title=f"bench/upright.py — {len(rec.rows)} constrained RRT-Connect searches of the planner × "
                    f"{args.seeds} seeds, {platform.node()} ({os.cpu_count()} cores), {time.strftime('%Y-%m-%d')}")
    for col in ("method", "solved", "median iterations (solved)", "median time [s] (solved)",
                "time per search [s] (all)", "median path length [rad] (solved)"):
        t.add_column(escape(col), justify="right" if col != "method" else "left")
    for method in METHODS:
        runs = [x for row in rec.rows for x in row[method]]
        ok = [x for x in runs if x[0]]

        def med(v):
            return f"{statistics.median(v):.3f}" if v else ""
        t.add_row(method, f"{len(ok)}/{len(runs)}", med([x[1] for x in ok]), med([x[2] for x in ok]),
                  f"{sum(x[2] for x in runs) / max(1, len(runs)):.3f}", med([x[3] for x in ok]))
    console.print(t)
    both = sum(all(x[0] for x in row["projection"]) and not any(x[0] for x in row["rejection"]) for row in rec.rows)
    console.print(f"searches solved by projection on every seed and by rejection on none: {both} of {len(rec.rows)}")
    common = [(p, r) for row in rec.rows for p, r in zip(row["projection"], row["rejection"]) if p[0] and r[0]]
    if common:  # the same search and seed solved both ways: path quality and cost like for like
        console.print(f"solved both ways ({len(common)} search-seed pairs): median path length projection "
                      f"{statistics.median([p[3] for p, _ in common]):.2f} rad, rejection "
                      f"{statistics.median([r[3] for _, r in common]):.2f} rad; median time "
                      f"{statistics.median([p[2] for p, _ in common]):.3f} s vs "
                      f"{statistics.median([r[2] for _, r in common]):.3f} s")


if __name__ == "__main__":
    main()
