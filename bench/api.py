#!/usr/bin/env python
"""REST API latency under load: a real uvicorn server on loopback with 2 plan workers, a burst of
8 direct plan jobs, /health polled every 20 ms until every job is done. Prints the median and p99
of /health, the burst's wall time and the jobs' planning times; asserts nothing.
Target: /health p99 < 100 ms, judged on the truly cold burst.

Every server is a fresh process (``--serve``: ``create_app`` + uvicorn, a new data folder and a new
worker pool), so no server or worker has planned anything before its first burst:

- **truly cold**: the burst goes to a server just started. Its workers start with the first job
  (the pool starts them on demand): the imports, the pool's warm-up (``serving.jobs._warm``: the
  default scene, its robot's IK seed tables) and every per-object cache (grasps, BVHs, the resting
  pose) are paid inside the burst, as a new server's first users meet it. The target's figure.
- **cold after the pool's warm-up**: another fresh server whose two workers were started and ran
  the warm-up before the burst (the bench starts them), but have planned nothing: object caches empty.
- **warm**: further bursts (``--runs`` - 1) on the truly cold server, the same 8 objects again.

    .venv/bin/python bench/api.py [--runs 2]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
API = "/api/v1"
OBJECTS = ["mug", "cup", "book", "hammer", "scissors", "tv_remote", "mug", "cup"]


def serve(port: int, data_dir: str, warm_pool: bool) -> None:
    """In a fresh process: the API on ``port`` over a new data folder, uvicorn in this thread. With
    ``warm_pool`` both workers are started (and warmed up by the pool's initializer) before the
    ready line; else they start on the first job. Prints one JSON line when ready; SIGTERM stops it."""
    import uvicorn

    from studio.api import Settings, create_app

    app = create_app(Settings(data_dir=data_dir, workers=2, queue_size=8))
    srv = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning"))

    def ready() -> None:
        while not srv.started:
            time.sleep(0.05)
        t = time.perf_counter()
        if warm_pool:
            slots = app.state.services.jobs()._pool._slots  # the pool the lifespan started, no worker yet
            ths = [threading.Thread(target=s._spawn) for s in slots]
            for th in ths:
                th.start()
            for th in ths:
                th.join()
        print(json.dumps({"ready": True, "warm_up_s": time.perf_counter() - t}), flush=True)

    threading.Thread(target=ready, daemon=True).start()
    srv.run()


class Server:
    """``serve`` in a fresh interpreter on a free port and a new data folder."""

    def __init__(self, warm_pool: bool):
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            port = s.getsockname()[1]
        self.data = tempfile.mkdtemp(prefix="hstudio-bench-api-")
        self.url = f"http://127.0.0.1:{port}"
        t = time.perf_counter()
        self.proc = subprocess.Popen([sys.executable, __file__, "--serve", str(port), self.data,
                                      "warm" if warm_pool else "lazy"], cwd=ROOT, stdout=subprocess.PIPE, text=True,
                                     env={k: v for k, v in os.environ.items() if k != "HSTUDIO_WORKSPACE"})
        line = self.proc.stdout.readline()
        if not line.startswith("{"):
            self.stop()
            raise RuntimeError("the API server did not start")
        self.start_s = time.perf_counter() - t
        self.warm_up_s = json.loads(line)["warm_up_s"]

    def stop(self) -> None:
        self.proc.terminate()
        try:
            self.proc.wait(30)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(5)


def burst(url: str) -> tuple[list[float], float, int, list[float]]:
    """(/health latencies [s], burst wall time [s], jobs done, the jobs' planning times [s]) for one burst."""
    from concurrent.futures import ThreadPoolExecutor

    import httpx

    lat: list[float] = []
    stop = threading.Event()

    def poll():
        with httpx.Client(timeout=10) as c:
            while not stop.is_set():
                t = time.perf_counter()
                c.get(f"{url}{API}/health")
                lat.append(time.perf_counter() - t)
                time.sleep(0.02)

    th = threading.Thread(target=poll, daemon=True)
    t0 = time.perf_counter()
    th.start()
    with ThreadPoolExecutor(len(OBJECTS)) as ex:
        ids = [r.json()["id"] for r in ex.map(lambda o: httpx.post(f"{url}{API}/plans", json={
            "object": o, "mode": "direct"}, timeout=30), OBJECTS)]
    done, recs = 0, []
    with httpx.Client(timeout=10) as c:
        for _ in range(2400):  # at most 4 minutes
            recs = [c.get(f"{url}{API}/plans/{i}").json() for i in ids]
            done = sum(r["state"] == "done" for r in recs)
            if all(r["state"] in ("done", "error") for r in recs):
                break
            time.sleep(0.1)
    wall = time.perf_counter() - t0
    stop.set()
    th.join(timeout=5)
    totals = [((r.get("timing") or {}).get("timing") or {}).get("total") for r in recs]
    plan_s = [float(x) for x in totals if x is not None]
    return lat, wall, done, plan_s


def report(console, label: str, figures) -> float:
    import numpy as np

    lat, wall, done, plan_s = figures
    p99 = float(np.percentile(lat, 99)) * 1000
    jobs = (f"; the jobs' planning time median {statistics.median(plan_s):.2f} s, max {max(plan_s):.2f} s"
            if plan_s else "")
    console.print(f"{label}: {done}/{len(OBJECTS)} jobs done in {wall:.1f} s{jobs}; /health over {len(lat)} polls: "
                  f"median {statistics.median(lat) * 1000:.1f} ms, p99 {p99:.1f} ms (target < 100 ms)")
    return p99


def main(argv=None) -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=2, help="bursts on the truly cold server (the first cold, the rest warm)")
    ap.add_argument("--serve", nargs=3, metavar=("PORT", "DATA", "POOL"), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.serve:
        serve(int(args.serve[0]), args.serve[1], args.serve[2] == "warm")
        return
    from rich.console import Console

    from studio.robots.bench import machine_speed

    console = Console(width=160)
    console.print(f"bench/api.py — {platform.node()} ({os.cpu_count()} cores), {time.strftime('%Y-%m-%d')}: 2 workers, "
                  f"a burst of {len(OBJECTS)} direct plans, /health every 20 ms; a fresh server process per kind; "
                  f"machine speed {machine_speed():.3f} s for 3M Python additions")
    srv = Server(warm_pool=False)
    try:
        console.print(f"truly cold server: up in {srv.start_s:.1f} s; its workers start with the first job")
        cold = report(console, "run 1 (truly cold: fresh server and workers, warm-up and caches inside the burst)",
                      burst(srv.url))
        for k in range(1, args.runs):
            report(console, f"run {k + 1} (warm workers: the same server again)", burst(srv.url))
    finally:
        srv.stop()
    srv = Server(warm_pool=True)
    try:
        console.print(f"second fresh server: up in {srv.start_s:.1f} s, of which {srv.warm_up_s:.1f} s starting both "
                      f"workers and their warm-up (default scene, IK seed tables); nothing planned")
        report(console, "cold after the pool's warm-up (object caches empty)", burst(srv.url))
    finally:
        srv.stop()
    console.print(f"target /health p99 < 100 ms on the truly cold burst: {'met' if cold < 100 else 'missed'} "
                  f"({cold:.1f} ms); machine speed after {machine_speed():.3f} s")


if __name__ == "__main__":
    main()
