#!/usr/bin/env python
"""Batch planning throughput (`hstudio batch`'s executors): the real-scan development set (16 YCB
scans) x humanoid and Baxter x auto and H2G2 = 64 plans, planned serially in one process, on the
local pool of 2 workers, and on a local Ray of 2 actors, each into a fresh output folder. For each:
plans per minute, the cold start (from the call to the first finished plan: process or Ray start,
imports, the first object's caches), the median plan time of a task, and the status counts; then
what a cluster would take by the measured per-task time. Prints; asserts nothing.

    .venv/bin/python bench/batch.py [--executors serial,local,ray] [--workers 2]
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

from rich.console import Console
from rich.table import Table

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from studio.batch.executors import ray_available, run_batch  # noqa: E402
from studio.batch.tasks import Output, tasks_from  # noqa: E402
from studio.datasets.ycb import ycb_objects  # noqa: E402
from studio.robots.bench import machine_speed  # noqa: E402


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--executors", default="serial,local,ray")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    console = Console(width=120)
    console.print(f"{platform.node()}: {os.cpu_count()} cores; machine speed {machine_speed():.3f} s for 3M Python "
                  "additions (lower is faster)")
    folder = Path(next(iter(ycb_objects().values()))).parent.parent
    tasks = tasks_from(folder, robots=("humanoid", "baxter"), modes=("auto", "h2g2"))
    console.print(f"{len(tasks)} tasks: {len({t.object for t in tasks})} scans of {folder} x humanoid, baxter x auto, h2g2")
    t = Table(title="batch planning throughput")
    for c in ("executor", "workers", "wall [s]", "plans/min", "cold start [s]", "median task [s]", "statuses"):
        t.add_column(c, justify="right")
    per_task, serial_rows = None, None
    for ex in args.executors.split(","):
        if ex == "ray" and not ray_available():
            console.print("[yellow]ray skipped: not installed (pip install -e '.[ray]')")
            continue
        out = Path(tempfile.mkdtemp(prefix=f"hstudio-batch-{ex}-"))
        t0, first = time.perf_counter(), []
        s = run_batch(tasks, out, executor=ex, workers=args.workers,
                      on_done=lambda _i: first.append(time.perf_counter() - t0) if not first else None)  # noqa: B023
        rows = Output(out).read_rows(tasks)
        med = statistics.median(r["plan_time"] for r in rows)
        per_task = per_task or med
        serial_rows = serial_rows or rows
        statuses = ", ".join(f"{k} {n}" for k, n in Counter(r["status"] for r in rows).most_common())
        t.add_row(ex, str(s["workers"]), f"{s['wall']:.1f}", f"{60 * len(rows) / s['wall']:.1f}",
                  f"{first[0]:.1f}" if first else "—", f"{med:.2f}", statuses)
    console.print(t)
    if serial_rows:
        groups: dict[str, float] = {}
        for r in serial_rows:
            groups[r["object"]] = groups.get(r["object"], 0.0) + r["plan_time"]
        total, longest = sum(groups.values()), max(groups.values())
        mean = total / len(serial_rows)
        console.print(f"measured: {total:.1f} s of planning in all, mean {mean:.2f} s a task, the longest object "
                      f"{longest:.1f} s (its 4 tasks run in one worker)")
        for n in (16, 64):
            here = max(total / n, longest)
            ycb = max(312 * mean / n, 4 * mean)
            console.print(f"on {n} cores: these 64 in ~{here:.0f} s; the 78 YCB scans x 2 robots x 2 modes (312) in "
                          f"~{ycb:.0f} s; each plus a cold start of ~5 s (Ray's)")


if __name__ == "__main__":
    main()
