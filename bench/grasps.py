#!/usr/bin/env python
"""Grasp-site benchmark: per object, faces, candidates, feasible, the cold time and the warm median.

Runs the library objects and their 20k-face scan-like variants (noise 0.4 mm, 3 holes), at rest on
the table and in mid-air. Prints figures; asserts nothing.

Every object × mesh × support is measured in a fresh Python process of its own, so nothing is
shared between rows (the table run and the mid-air run of an object do not share caches):

- **cold (fresh process)**: the first ``compute_grasps`` in that process, caches empty (the
  per-object normals, samples, BVH, and the process-wide ones such as the gripper rasters); the
  imports and loading the object (and making its scan variant) are timed apart, not in it;
- **warm median**: the median of ``--runs`` further calls in the same process, which reuse them.

The target (<= 0.3 s per 20k-face object on one core) is judged on the cold figure.

    .venv/bin/python bench/grasps.py [--runs 5] [--objects mug,book] [--meshes library,scan] [--supports table,mid-air]
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):  # one core, as the target says
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402

from fresh_process import run_fresh  # noqa: E402  (bench/ is on the path of a bench script)

MESHES = {"library": "library", "scan": "scan 20k"}
SUPPORTS = {"table": "rest", "mid-air": None}
TARGET = 0.3  # [s] per 20k-face object, one core


def worker(name: str, mesh: str, where: str, runs: int) -> dict:
    """One object × mesh × support in this (fresh) process: import, load, the cold call, ``runs`` warm ones."""
    t = time.perf_counter()
    from dataclasses import replace

    import studio
    from studio.gc5 import score_grasps
    from studio.objects.meshgen import scan_like
    t_import = time.perf_counter() - t
    t = time.perf_counter()
    obj = studio.load_object(name)
    if mesh == "scan":
        obj = replace(obj, mesh=scan_like(obj.mesh, faces=20_000, seed=0), cache={})
    t_load = time.perf_counter() - t
    support = SUPPORTS[where]
    t = time.perf_counter()
    c = studio.compute_grasps(obj, support=support)
    cold = time.perf_counter() - t
    times = []
    for _ in range(runs):
        t = time.perf_counter()
        again = studio.compute_grasps(obj, support=support)
        times.append(time.perf_counter() - t)
        assert len(again) == len(c), "a warm run differs from the cold one"
    s = score_grasps(obj, c)
    return dict(object=name, mesh=MESHES[mesh], support=where, faces=len(obj.mesh.faces), candidates=len(c),
                feasible=int(s.feasible.sum()), import_s=t_import, load_s=t_load, cold_s=cold,
                warm_s=statistics.median(times) if times else None)


def run_worker(name: str, mesh: str, where: str, runs: int) -> dict:
    """``worker`` in a fresh interpreter."""
    out, why = run_fresh(__file__, "--worker", name, mesh, where, "--runs", str(runs))
    if out is None:
        raise RuntimeError(f"{name} {mesh} {where}: {why}")
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=5, help="warm runs after the cold one, in the same process")
    ap.add_argument("--objects", default="")
    ap.add_argument("--meshes", default="library,scan")
    ap.add_argument("--supports", default="table,mid-air")
    ap.add_argument("--worker", nargs=3, metavar=("OBJECT", "MESH", "SUPPORT"), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        print(json.dumps(worker(*args.worker, args.runs)))
        return

    from rich.console import Console
    from rich.markup import escape
    from rich.progress import track
    from rich.table import Table

    import studio
    from studio.robots.bench import machine_speed

    names = args.objects.split(",") if args.objects else studio.list_objects()
    jobs = [(n, m, w) for n in names for m in args.meshes.split(",") for w in args.supports.split(",")]
    console = Console(width=130)
    console.print(f"machine speed: {machine_speed():.3f} s for 3M Python additions (lower is faster)")
    rows = [run_worker(*j, args.runs) for j in track(jobs, description="benchmarking (a fresh process each)",
                                                     console=console)]
    t = Table(title=f"bench/grasps.py — {platform.node()} ({os.cpu_count()} cores), one thread, a fresh process "
                    f"per row, {time.strftime('%Y-%m-%d')}, warm median of {args.runs}")
    for col in ("object", "mesh", "support", "faces", "candidates", "feasible", "cold (fresh process) [s]",
                "warm median [s]"):
        t.add_column(escape(col), justify="left" if col in ("object", "mesh", "support") else "right")
    for r in rows:
        style = "red" if (r["mesh"] == "scan 20k" and r["cold_s"] > TARGET) or r["candidates"] < 50 else None
        t.add_row(r["object"], r["mesh"], r["support"], str(r["faces"]), str(r["candidates"]), str(r["feasible"]),
                  f"{r['cold_s']:.3f}", "" if r["warm_s"] is None else f"{r['warm_s']:.3f}", style=style)
    console.print(t)
    scans = [r for r in rows if r["mesh"] == "scan 20k"]
    if scans:
        worst = max(scans, key=lambda r: r["cold_s"])
        warm = [r["warm_s"] for r in scans if r["warm_s"] is not None]
        console.print(f"scan 20k, cold (fresh process; the target's figure): median {statistics.median(r['cold_s'] for r in scans):.3f} s, "
                      f"max {worst['cold_s']:.3f} s ({worst['object']}, {worst['support']}); "
                      f"{sum(r['cold_s'] <= TARGET for r in scans)} of {len(scans)} within {TARGET} s")
        if warm:
            console.print(f"scan 20k, warm: median of medians {statistics.median(warm):.3f} s, max {max(warm):.3f} s")
    console.print("objects with < 50 candidates: "
                  + (", ".join(f"{r['object']} ({r['mesh']}, {r['support']}: {r['candidates']})"
                               for r in rows if r["candidates"] < 50) or "none"))
    console.print(f"not in the cold time: imports median {statistics.median(r['import_s'] for r in rows):.2f} s; "
                  f"loading the object (and making the scan variant) median {statistics.median(r['load_s'] for r in rows):.2f} s")
    console.print(f"machine speed after: {machine_speed():.3f} s")


if __name__ == "__main__":
    main()
