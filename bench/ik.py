#!/usr/bin/env python
"""IK benchmark, TRAC-IK protocol: per arm, 10,000 random reachable targets (FK of uniform random q
within the limits), tolerance 1e-5, seed midway between the limits, 5 ms timeout, times including
failures. Prints success rate, mean and median, and the arm's DoF against its URDF chain's; asserts nothing.

Reference (published): TRAC-IK 99.70 % at 0.38 ms mean on Panda; KDL 61.8 %, 2.1 ms.
Target: >= 99.8 % on every arm at a mean <= 0.5 ms, judged on the mean with the cold set-up (the
arm's first solve, which builds its seed table) counted in; the plain mean and median are of the
warm solves after it.

    .venv/bin/python bench/ik.py [--n 10000] [--arms humanoid:left,panda:arm]
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import platform  # noqa: E402
import time  # noqa: E402

from rich.console import Console  # noqa: E402
from rich.markup import escape  # noqa: E402
from rich.progress import Progress  # noqa: E402
from rich.table import Table  # noqa: E402

from studio.robots.bench import DEFAULT_ARMS, ik_benchmark, machine_speed  # noqa: E402


def _cold_mean(r) -> float:
    """[ms] the mean per target with the arm's set-up (its cold first solve, the seed table) spread over them."""
    return r.mean_ms + 1e3 * r.setup_s / r.n


def main(argv=None) -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=10_000)
    ap.add_argument("--arms", default=",".join(f"{r}:{a}" for r, a in DEFAULT_ARMS))
    args = ap.parse_args(argv)
    arms = [tuple(x.split(":")) for x in args.arms.split(",")]
    console = Console(width=150)
    speed = machine_speed()
    console.print(f"machine speed: {speed:.3f} s for 3M Python additions (lower is faster)")
    rows = []
    with Progress(console=console) as progress:
        for robot, arm in arms:
            task = progress.add_task(f"{robot}:{arm}", total=args.n)
            rows.append(ik_benchmark(robot, arm, args.n, advance=lambda: progress.advance(task)))  # noqa: B023
    t = Table(title=f"bench/ik.py — {platform.node()} ({os.cpu_count()} cores), one thread, {time.strftime('%Y-%m-%d')}")
    for col in ("robot", "arm", "DoF", "URDF DoF", "targets", "success", "mean incl. cold set-up [ms]",
                "warm mean [ms]", "warm median [ms]", "p99 [ms]", "set-up (cold) [s]"):
        t.add_column(escape(col), justify="left" if col in ("robot", "arm") else "right")
    for r in rows:
        style = "red" if r.success < 0.998 or _cold_mean(r) > 0.5 or r.source_dof != r.dof else None
        t.add_row(r.robot, r.arm, str(r.dof), str(r.source_dof), str(r.n), f"{100 * r.success:.2f} %",
                  f"{_cold_mean(r):.3f}", f"{r.mean_ms:.3f}", f"{r.median_ms:.3f}", f"{r.p99_ms:.2f}", f"{r.setup_s:.2f}",
                  style=style)
    console.print(t)
    for r in rows:
        if r.source_dof != r.dof:
            console.print(f"[red]{r.robot}:{r.arm} plans {r.dof} joints of the {r.source_dof} on its URDF chain "
                          "(a joint locked as shared by both arms, or dropped)[/]")
    worst = min(rows, key=lambda r: r.success)
    console.print(f"target >= 99.8 % at mean <= 0.5 ms (the mean with the cold set-up counted in): lowest success "
                  f"{100 * worst.success:.2f} % ({worst.robot}:{worst.arm}), highest mean "
                  f"{max(_cold_mean(r) for r in rows):.3f} ms (warm only: {max(r.mean_ms for r in rows):.3f} ms)")


if __name__ == "__main__":
    main()
