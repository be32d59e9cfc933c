#!/usr/bin/env python
"""Grasp-site benchmark: per object, faces, candidates, feasible, median time of 5 runs.

Runs the library objects and their 20k-face scan-like variants (noise 0.4 mm, 3 holes), at rest on
the table and in mid-air. Prints figures; asserts nothing. Times are after loading; 'cold' includes
building the per-object caches (normals, samples, BVH), 'median' is the median of 5 warm runs.

    .venv/bin/python bench/grasps.py [--runs 5] [--objects mug,book]
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):  # one core, as the target says
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import platform
import statistics
import time
from dataclasses import replace

from rich.console import Console
from rich.markup import escape
from rich.progress import track
from rich.table import Table

import studio
from studio.gc5 import score_grasps
from studio.objects.meshgen import scan_like


def run(obj, runs: int, support):
    t = time.perf_counter()
    c = studio.compute_grasps(obj, support=support)
    cold = time.perf_counter() - t
    times = []
    for _ in range(runs):
        t = time.perf_counter()
        c = studio.compute_grasps(obj, support=support)
        times.append(time.perf_counter() - t)
    s = score_grasps(obj, c)
    return len(obj.mesh.faces), len(c), int(s.feasible.sum()), cold, statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--objects", default=",".join(studio.list_objects()))
    args = ap.parse_args()
    names = args.objects.split(",")
    console = Console(width=120)
    rows = []
    for name in track(names, description="benchmarking", console=console):
        o = studio.load_object(name)
        scan = replace(o, mesh=scan_like(o.mesh, faces=20_000, seed=0), cache={})
        for label, obj in (("library", o), ("scan 20k", scan)):
            for where, support in (("table", "rest"), ("mid-air", None)):
                rows.append((name, label, where, *run(obj, args.runs, support)))
    t = Table(title=f"bench/grasps.py — {platform.node()} ({os.cpu_count()} cores), one process, "
                    f"{time.strftime('%Y-%m-%d')}")
    for col in ("object", "mesh", "support", "faces", "candidates", "feasible", "cold [s]", "median [s]"):
        t.add_column(escape(col), justify="left" if col in ("object", "mesh", "support") else "right")
    for name, label, where, faces, n, feas, cold, med in rows:
        style = "red" if (label == "scan 20k" and med > 0.3) or n < 50 else None
        t.add_row(name, label, where, str(faces), str(n), str(feas), f"{cold:.3f}", f"{med:.3f}", style=style)
    console.print(t)
    scans = [r for r in rows if r[1] == "scan 20k"]
    console.print(f"scan 20k: median of medians {statistics.median(r[7] for r in scans):.3f} s, "
                  f"max {max(r[7] for r in scans):.3f} s; objects with < 50 candidates: "
                  + (", ".join(f"{r[0]} ({r[1]}, {r[2]}: {r[4]})" for r in rows if r[4] < 50) or "none"))


if __name__ == "__main__":
    main()
