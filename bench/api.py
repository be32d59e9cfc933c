#!/usr/bin/env python
"""REST API latency under load: a real uvicorn server on loopback with 2 plan workers, a burst of
8 direct plan jobs, /health polled every 20 ms until every job is done. Prints the median and p99
of /health and the burst's wall time; asserts nothing. Target: /health p99 < 100 ms.

    .venv/bin/python bench/api.py [--runs 2]
"""

from __future__ import annotations

import argparse
import platform
import socket
import statistics
import tempfile
import threading
import time
from concurrent.futures import ThreadPoolExecutor

import httpx
import numpy as np
import uvicorn
from rich.console import Console

from studio.api import Settings, create_app

API = "/api/v1"
OBJECTS = ["mug", "cup", "book", "hammer", "scissors", "tv_remote", "mug", "cup"]


def _serve(data_dir: str):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    app = create_app(Settings(data_dir=data_dir, workers=2, queue_size=8))
    srv = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning"))
    th = threading.Thread(target=srv.run, daemon=True)
    th.start()
    while not srv.started:
        time.sleep(0.05)
    return srv, th, f"http://127.0.0.1:{port}"


def burst(url: str) -> tuple[list[float], float, int]:
    """(/health latencies [s], burst wall time [s], jobs done) for one burst of plan jobs."""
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
    done = 0
    with httpx.Client(timeout=10) as c:
        for _ in range(2400):  # at most 4 minutes
            states = [c.get(f"{url}{API}/plans/{i}").json()["state"] for i in ids]
            done = sum(s == "done" for s in states)
            if all(s in ("done", "error") for s in states):
                break
            time.sleep(0.1)
    stop.set()
    th.join(timeout=5)
    return lat, time.perf_counter() - t0, done


def main(argv=None) -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=2)
    args = ap.parse_args(argv)
    console = Console()
    console.print(f"bench/api.py — {platform.node()}, {time.strftime('%Y-%m-%d')}: 2 workers, a burst of "
                  f"{len(OBJECTS)} direct plans, /health every 20 ms")
    with tempfile.TemporaryDirectory() as d:
        srv, th, url = _serve(d)
        for k in range(args.runs):
            lat, wall, done = burst(url)
            console.print(f"run {k + 1} ({'cold' if k == 0 else 'warm'} workers): {done}/{len(OBJECTS)} jobs done in "
                          f"{wall:.1f} s; /health over {len(lat)} polls: median {statistics.median(lat) * 1000:.1f} ms, "
                          f"p99 {float(np.percentile(lat, 99)) * 1000:.1f} ms (target < 100 ms)")
        srv.should_exit = True
        th.join(timeout=30)


if __name__ == "__main__":
    main()
