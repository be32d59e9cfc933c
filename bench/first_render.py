#!/usr/bin/env python
"""First render of the 3D studio: a fresh `hstudio serve` (new data folder) and headless Chromium
(Debian's, software GL), as a new user's first tab meets it. For the first tab and for a second one:
the page connected, the scene's object in the browser's scene, and the first non-blank canvas, in
seconds from `page.goto`. Target: the first tab's render within 5 s. Prints; asserts nothing.

    .venv/bin/python bench/first_render.py [--runs 3]
"""

from __future__ import annotations

import argparse
import platform
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from io import BytesIO
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.table import Table

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from tests.browser import launch  # noqa: E402


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _tab(browser, url: str) -> dict:
    from PIL import Image

    page = browser.new_page(viewport={"width": 1400, "height": 900})
    t0 = time.perf_counter()
    page.goto(url)
    out = {}
    page.wait_for_function("() => !document.body.innerText.includes('Connecting')", timeout=120000)
    out["connected"] = time.perf_counter() - t0
    page.wait_for_function("() => !!(window.__viserMutable && window.__viserMutable.nodeRefFromName['/object'])",
                           timeout=120000)
    out["object in scene"] = time.perf_counter() - t0
    while time.perf_counter() - t0 < 120:
        png = page.locator("canvas").first.screenshot()
        if np.asarray(Image.open(BytesIO(png)).convert("L"), float).std() > 8:
            break
    out["first render"] = time.perf_counter() - t0
    page.close()
    return out


def one_run(pw) -> tuple[dict, dict, float]:
    data = Path(tempfile.mkdtemp(prefix="hstudio-bench-"))
    port, api_port = _free_port(), _free_port()
    t0 = time.perf_counter()
    proc = subprocess.Popen([str(Path(sys.executable).parent / "hstudio"), "serve", "--port", str(port),
                             "--api-port", str(api_port), "--data-dir", str(data)],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        for line in proc.stdout:
            if "Ctrl+C stops" in line:
                break
        ready = time.perf_counter() - t0
        browser = launch(pw)
        try:
            first = _tab(browser, f"http://127.0.0.1:{port}")
            second = _tab(browser, f"http://127.0.0.1:{port}")
        finally:
            browser.close()
    finally:
        proc.terminate()
        proc.wait(30)
    return first, second, ready


def main(argv=None) -> None:
    from playwright.sync_api import sync_playwright

    from studio.robots.bench import machine_speed

    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=3)
    args = ap.parse_args(argv)
    console = Console(width=120)
    console.print(f"machine speed: {machine_speed():.3f} s for 3M Python additions (lower is faster)")
    runs = []
    with sync_playwright() as pw:
        for _ in range(args.runs):
            runs.append(one_run(pw))
    t = Table(title=f"bench/first_render.py — {platform.node()} ({__import__('os').cpu_count()} cores), "
                    f"{time.strftime('%Y-%m-%d')}, headless Chromium, {args.runs} fresh servers: median (min–max) [s]")
    t.add_column("")
    for k in ("server ready", "connected", "object in scene", "first render"):
        t.add_column(k, justify="right")

    def cell(vals):
        return f"{statistics.median(vals):.2f} ({min(vals):.2f}–{max(vals):.2f})"

    for label, idx in (("first tab", 0), ("second tab", 1)):
        row = [cell([r[2] for r in runs]) if idx == 0 else ""]
        row += [cell([r[idx][k] for r in runs]) for k in ("connected", "object in scene", "first render")]
        t.add_row(label, *row)
    console.print(t)
    worst = max(r[0]["first render"] for r in runs)
    console.print(f"first tab's render within 5 s: {sum(r[0]['first render'] <= 5 for r in runs)}/{len(runs)} runs "
                  f"(worst {worst:.2f} s)")


if __name__ == "__main__":
    main()
