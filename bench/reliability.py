#!/usr/bin/env python
"""Reliability figures behind docs/reliability.md, against real servers on loopback. Prints; asserts
nothing.

- **Planning cost by face count**: icospheres of 5k..327k faces (a 7 x 11 cm egg) planned direct on
  the default scene in a fresh process each: seconds in all and in setup (load, resting pose,
  grasp candidates). The face cap (500k) must keep a plan far inside the job limit (120 s).
- **Uploads at once**: N concurrent uploads of one large OBJ (327k faces) to a fresh `hstudio api`:
  the server's peak and idle RSS (sampled every 50 ms) and the time to answer them all.
- **Job limit**: the 327k-face egg (~8.5 s to plan) on a fresh `hstudio api --job-timeout 3`: when
  it is reported as timeout (from submit), in which stage, and that the next job plans.
- **SIGTERM**: `hstudio api` with a job running: seconds until the server and all its workers are gone.
- **Degenerate meshes** (issue 26; ``studio.objects.meshgen.degenerate_meshes``): each family's grasp
  search (at rest) and resting-pose search in a fresh process under a memory cap (RLIMIT_AS,
  ``--cap-gb``) and a wall-clock cap (``--cap-s``): seconds, peak RSS, outcome. ``--before TREE`` runs
  the same worker on an earlier checkout of the project (``git archive <rev> | tar -x -C TREE``) for
  the before -> after figures; capped, so an old quadratic or endless search is a row, not an OOM.
- **Hostile inputs** (issue 26) against a fresh `hstudio api`: six billion-laughs YAML uploads at once
  (object.yaml, robot.yaml, scene) while /health is polled (answers, slowest /health); a robot zip
  whose headers lie (300 MB behind a claimed 1 KB: answer, time, the server's RSS before and after);
  a state-changing request with another site's Origin; SIGTERM with a plan job, a grasp search on an
  instanced grid and an upload in flight (seconds until the server and its workers are gone).

    .venv/bin/python bench/reliability.py [--uploads 8] [--faces 5120,20480,81920,327680]
    .venv/bin/python bench/reliability.py --only degenerate [--before /tmp/base] [--cap-gb 6] [--cap-s 300]
    .venv/bin/python bench/reliability.py --only hostile
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import httpx
from rich.console import Console
from rich.progress import track
from rich.table import Table

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
from studio.robots.bench import machine_speed  # noqa: E402

API = "/api/v1"
PLAN_ONE = """
import json, sys, time
t = time.perf_counter()
from studio.planner import plan_handover
p = plan_handover(sys.argv[1], mode="direct")
print(json.dumps({"status": p.status, "total": time.perf_counter() - t, "setup": p.timing.get("setup", 0.0)}))
"""


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _egg(folder: Path, subdivisions: int) -> tuple[Path, int]:
    import trimesh

    m = trimesh.creation.icosphere(subdivisions=subdivisions, radius=0.035)
    m.apply_scale([1, 1, 1.6])
    folder.mkdir(parents=True, exist_ok=True)
    m.export(folder / "mesh.stl")
    (folder / "object.yaml").write_text(f"name: egg{len(m.faces)}\nmesh: mesh.stl\nunits: m\n")
    return folder / "object.yaml", len(m.faces)


def planning_cost(faces: list[int], tmp: Path) -> list[dict]:
    sub = {20 * 4 ** k: k for k in range(9)}
    rows = []
    for n in track(faces, description="planning by face count"):
        path, got = _egg(tmp / f"egg{n}", sub[n])
        out = subprocess.run([sys.executable, "-c", PLAN_ONE, str(path)], capture_output=True, text=True, cwd=ROOT,
                             env={**os.environ, "OMP_NUM_THREADS": "1"})
        rows.append({"faces": got, **json.loads(out.stdout.strip().splitlines()[-1])})
    return rows


class Server:
    """A fresh `hstudio api` on a free port and a new data folder."""

    def __init__(self, *flags: str):
        self.port, self.data = _free_port(), tempfile.mkdtemp(prefix="hstudio-rel-")
        env = {k: v for k, v in os.environ.items() if k != "HSTUDIO_WORKSPACE"}
        self.proc = subprocess.Popen([sys.executable, "-m", "studio.cli", "api", "--port", str(self.port),
                                      "--data-dir", self.data, *flags], cwd=ROOT, env=env,
                                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
        self.url = f"http://127.0.0.1:{self.port}{API}"
        t_end = time.monotonic() + 60
        while True:
            try:
                httpx.get(f"{self.url}/health", timeout=1)
                return
            except httpx.HTTPError:
                if time.monotonic() > t_end:
                    raise RuntimeError("the API did not start") from None
                time.sleep(0.1)

    def rss_mb(self) -> float:
        for line in open(f"/proc/{self.proc.pid}/status"):
            if line.startswith("VmRSS"):
                return int(line.split()[1]) / 1024
        return 0.0

    def stop(self) -> None:
        self.proc.terminate()
        self.proc.wait(30)


def uploads_at_once(n: int, tmp: Path) -> dict:
    import numpy as np
    import trimesh

    m = trimesh.creation.icosphere(subdivisions=7, radius=0.05)
    lines = ["v %.17f %.17f %.17f" % tuple(p) for p in m.vertices + 1e-9]  # noqa: UP031  (OBJ text)
    lines += ["vn %.17f %.17f %.17f" % tuple(p) for p in m.vertex_normals]  # noqa: UP031  (OBJ text)
    lines += ["f %d//%d %d//%d %d//%d" % (a, a, b, b, c, c) for a, b, c in np.asarray(m.faces) + 1]  # noqa: UP031  (OBJ text)
    data = ("\n".join(lines) + "\n").encode()
    srv = Server()
    try:
        idle, peak, codes, stop = srv.rss_mb(), [0.0], [], threading.Event()

        def sample():
            while not stop.is_set():
                peak.append(srv.rss_mb())
                time.sleep(0.05)

        def up(i):
            r = httpx.post(f"{srv.url}/objects", files={"mesh": (f"ball{i}.obj", data)}, data={"name": f"ball{i}"},
                           timeout=600)
            codes.append(r.status_code)

        sampler = threading.Thread(target=sample)
        sampler.start()
        t0 = time.perf_counter()
        threads = [threading.Thread(target=up, args=(i,)) for i in range(n)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        wall = time.perf_counter() - t0
        stop.set()
        sampler.join()
        time.sleep(1.0)
        return {"n": n, "mb": len(data) / 1e6, "faces": len(m.faces), "idle": idle, "peak": max(peak),
                "after": srv.rss_mb(), "wall": wall, "codes": sorted(codes)}
    finally:
        srv.stop()


def job_limit(tmp: Path, limit: float = 3.0) -> dict:
    """A plan that takes longer than ``limit`` (the 327k-face egg, ~8.5 s) on a server with that
    job limit, then an ordinary one on the same server (served by the replaced worker)."""
    srv = Server("--job-timeout", str(limit), "--workers", "1")
    try:
        path, _ = _egg(tmp / "slow", 7)
        r = httpx.post(f"{srv.url}/objects", files={"mesh": ("slow.stl", (path.parent / "mesh.stl").read_bytes())},
                       data={"name": "slow"}, timeout=300)
        assert r.status_code == 201, r.text

        def run(body):
            t0 = time.perf_counter()
            jid = httpx.post(f"{srv.url}/plans", json=body).json()["id"]
            while (rec := httpx.get(f"{srv.url}/plans/{jid}").json())["state"] not in ("done", "error"):
                time.sleep(0.02)
            return rec, time.perf_counter() - t0

        slow, t_slow = run({"object": "slow", "mode": "direct"})
        nxt, t_next = run({"object": "book", "mode": "direct"})
        return {"limit": limit, "status": slow.get("status"), "stage": slow.get("stage"), "stopped": t_slow,
                "next": nxt.get("status") or nxt.get("error"), "next_s": t_next}
    finally:
        srv.stop()


def _descendants(pid: int) -> set[int]:
    out = subprocess.run(["ps", "-o", "pid=", "--ppid", str(pid)], capture_output=True, text=True).stdout.split()
    kids = {int(p) for p in out}
    for k in list(kids):
        kids |= _descendants(k)
    return kids


def sigterm() -> dict:
    srv = Server("--workers", "2")
    httpx.post(f"{srv.url}/plans", json={"object": "mug", "mode": "h2g2"})
    time.sleep(1.5)
    procs = _descendants(srv.proc.pid) | {srv.proc.pid}
    t0 = time.perf_counter()
    srv.proc.terminate()
    while any(Path(f"/proc/{p}").exists() and "zombie" not in Path(f"/proc/{p}/status").read_text().lower()
              for p in procs if Path(f"/proc/{p}/status").exists()):
        if time.perf_counter() - t0 > 30:
            break
        time.sleep(0.02)
    gone = time.perf_counter() - t0
    srv.proc.wait(5)
    return {"processes": len(procs), "gone": gone}


DEGENERATE_ONE = """
import json, resource, sys, time
from pathlib import Path
sys.path.insert(0, sys.argv[1])
from studio.objects.model import load_object
obj = load_object(Path(sys.argv[3]))
out = {"faces": len(obj.mesh.faces)}
t = time.perf_counter()
try:
    if sys.argv[2] == "grasps":
        from studio.grasps import compute_grasps
        out["outcome"] = f"{len(compute_grasps(obj))} candidates"
    else:
        from studio.world.placement import resting_rotation
        resting_rotation(obj)
        out["outcome"] = "resting pose found"
except Exception as exc:  # a named limit is an outcome
    out["outcome"] = f"{type(exc).__name__}: {str(exc)[:90]}"
out["s"] = time.perf_counter() - t
out["peak_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print(json.dumps(out))
"""


def degenerate(tree: Path, cap_gb: float, cap_s: float) -> list[dict]:
    """Each degenerate family's grasp and resting-pose search with the code in ``tree``, in a fresh
    process capped at ``cap_gb`` GB of address space and ``cap_s`` s."""
    import resource

    from studio.objects.meshgen import degenerate_meshes

    def cap():
        resource.setrlimit(resource.RLIMIT_AS, (int(cap_gb * 2**30),) * 2)

    rows = []
    folder = Path(tempfile.mkdtemp(prefix="hstudio-degenerate-"))
    for name, (fn, data) in track(list(degenerate_meshes().items()), description=f"degenerate meshes ({tree.name})"):
        (folder / fn).write_bytes(data)
        for what in ("grasps", "rest"):
            arg = str(folder / fn)
            t0 = time.perf_counter()
            p = subprocess.Popen([sys.executable, "-c", DEGENERATE_ONE, str(tree), what, arg], stdout=subprocess.PIPE,
                                 stderr=subprocess.PIPE, text=True, cwd=tree, preexec_fn=cap,
                                 env={**os.environ, "OMP_NUM_THREADS": "1", "PYTHONPATH": str(tree)})
            try:
                stdout, stderr = p.communicate(timeout=cap_s)
                lines = [ln for ln in stdout.splitlines() if ln.startswith("{")]
                row = json.loads(lines[-1]) if lines else {
                    "outcome": "crashed: " + ((stderr.strip().splitlines() or ["no output"])[-1])[:90],
                    "s": time.perf_counter() - t0, "peak_mb": float("nan")}
            except subprocess.TimeoutExpired:
                peak = _peak_mb(p.pid)  # (read before it is stopped)
                p.kill()
                p.communicate()
                row = {"outcome": f"did not end in {cap_s:g} s (stopped)", "s": cap_s, "peak_mb": peak}
            rows.append({"family": name, "bytes": len(data), "search": what, **row})
    return rows


def _peak_mb(pid: int) -> float:
    """[MB] a live process's peak resident memory (VmHWM), NaN when it is gone."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024
    except OSError:
        pass
    return float("nan")


def _degenerate_table(console: Console, rows: list[dict], title: str) -> None:
    t = Table(title=title)
    for c in ("family", "file [KB]", "search", "time [s]", "peak RSS [MB]", "outcome"):
        t.add_column(c, justify="left" if c in ("family", "outcome", "search") else "right")
    for r in rows:
        t.add_row(r["family"], f"{r['bytes'] / 1024:.1f}", r["search"], f"{r['s']:.2f}", f"{r['peak_mb']:.0f}",
                  r["outcome"])
    console.print(t)


def _gone_after_sigterm(srv: Server) -> tuple[int, float]:
    procs = _descendants(srv.proc.pid) | {srv.proc.pid}
    t0 = time.perf_counter()
    srv.proc.terminate()
    while any(Path(f"/proc/{p}/status").exists() and "zombie" not in Path(f"/proc/{p}/status").read_text().lower()
              for p in procs if Path(f"/proc/{p}/status").exists()) and time.perf_counter() - t0 < 30:
        time.sleep(0.02)
    gone = time.perf_counter() - t0
    srv.proc.wait(5)
    return len(procs), gone


def hostile() -> dict:
    """The figures of the hostile-input promises (docs/reliability.md, issue 26)."""
    from concurrent.futures import ThreadPoolExecutor

    import trimesh

    from studio.objects.meshgen import degenerate_meshes
    from tests.test_archives import lying_zip
    from tests.test_safe_yaml import laughs

    out: dict = {}
    srv = Server()
    try:
        stl = trimesh.creation.box((0.04, 0.06, 0.2)).export(file_type="stl")
        sends = [lambda: httpx.post(f"{srv.url}/objects", timeout=120, files={
                     "mesh": ("box.stl", stl), "annotation": ("object.yaml", laughs().encode())}),
                 lambda: httpx.post(f"{srv.url}/robots", timeout=120, files={
                     "archive": ("r.zip", lying_zip({"robot.yaml": (laughs() + "kind: dh\n").encode()}, "x.txt", 10, 10))}),
                 lambda: httpx.post(f"{srv.url}/scenes", timeout=120, files={"archive": ("s.yaml", laughs().encode())})] * 2
        health, done = [], threading.Event()

        def poll():
            while not done.is_set():
                t = time.perf_counter()
                code = httpx.get(f"{srv.url}/health", timeout=60).status_code
                health.append((code, time.perf_counter() - t))

        poller = threading.Thread(target=poll)
        poller.start()
        t0 = time.perf_counter()
        with ThreadPoolExecutor(len(sends)) as ex:
            codes = [r.status_code for r in ex.map(lambda f: f(), sends)]
        out["laughs"] = {"codes": codes, "wall": time.perf_counter() - t0}
        done.set()
        poller.join()
        out["health"] = {"n": len(health), "codes": sorted({c for c, _ in health}), "slowest": max(s for _, s in health)}
        liar = lying_zip({"robot.yaml": b"name: liar\nkind: dh\n"}, "meshes/big.stl")
        rss0, t0 = srv.rss_mb(), time.perf_counter()
        r = httpx.post(f"{srv.url}/robots", files={"archive": ("lie.zip", liar)}, timeout=120)
        out["zip"] = {"code": r.status_code, "s": time.perf_counter() - t0, "rss0": rss0, "rss1": srv.rss_mb()}
        r = httpx.delete(f"{srv.url}/objects/nothing", headers={"Origin": "https://evil.example"})
        out["origin"] = r.status_code
    finally:
        srv.stop()
    srv = Server("--workers", "2")
    file_name, body = degenerate_meshes()["instanced_grid"]
    r = httpx.post(f"{srv.url}/objects", files={"mesh": (file_name, body)}, data={"name": "instanced_grid"}, timeout=120)
    name = r.json()["name"] if r.status_code == 201 else None
    httpx.post(f"{srv.url}/plans", json={"object": "mug", "mode": "h2g2"})
    flights = [threading.Thread(target=lambda: httpx.post(f"{srv.url}/grasps", json={"object": name}, timeout=120),
                                daemon=True)] if name else []
    for th in flights:
        th.start()
    time.sleep(1.5)  # (the job and the search are running)
    out["sigterm"] = _gone_after_sigterm(srv)
    return out


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--uploads", type=int, default=8)
    ap.add_argument("--faces", default="5120,20480,81920,327680")
    ap.add_argument("--only", choices=("all", "degenerate", "hostile"), default="all")
    ap.add_argument("--before", type=Path, help="an earlier checkout: the degenerate meshes' figures before")
    ap.add_argument("--cap-gb", type=float, default=6.0, help="address-space cap of each degenerate-mesh worker [GB]")
    ap.add_argument("--cap-s", type=float, default=300.0, help="wall-clock cap of each degenerate-mesh worker [s]")
    args = ap.parse_args(argv)
    console = Console(width=160)
    console.print(f"{platform.node()}: {os.cpu_count()} cores, Python {platform.python_version()}; machine speed "
                  f"{machine_speed():.3f} s for 3M Python additions (lower is faster)")
    if args.only in ("all", "hostile"):
        h = hostile()
        console.print(f"[bold]six billion-laughs uploads at once[/]: answers {h['laughs']['codes']} in "
                      f"{h['laughs']['wall']:.2f} s; /health polled {h['health']['n']} times meanwhile, answers "
                      f"{h['health']['codes']}, slowest {h['health']['slowest']:.2f} s")
        z = h["zip"]
        console.print(f"[bold]a robot zip whose headers lie[/] (300 MB behind 1 KB): {z['code']} in {z['s']:.3f} s; "
                      f"server RSS {z['rss0']:.0f} -> {z['rss1']:.0f} MB")
        console.print(f"[bold]DELETE with Origin: https://evil.example[/]: {h['origin']}")
        n, gone = h["sigterm"]
        console.print(f"[bold]SIGTERM[/] with a plan, a grasp search on an instanced grid and its upload's server: "
                      f"the server and its {n - 1} child processes gone in {gone:.2f} s")
        if args.only == "hostile":
            return
    if args.before is not None:
        _degenerate_table(console, degenerate(args.before.resolve(), args.cap_gb, args.cap_s),
                          f"degenerate meshes, before ({args.before}; caps {args.cap_gb:g} GB, {args.cap_s:g} s)")
    _degenerate_table(console, degenerate(ROOT, args.cap_gb, args.cap_s),
                      f"degenerate meshes (caps {args.cap_gb:g} GB, {args.cap_s:g} s; grasps.time_limit applies)")
    if args.only == "degenerate":
        return
    tmp = Path(tempfile.mkdtemp(prefix="hstudio-rel-"))
    t = Table(title="planning cost by face count (direct, default scene, fresh process)")
    for c in ("faces", "status", "total [s]", "setup [s]"):
        t.add_column(c, justify="right")
    for r in planning_cost([int(x) for x in args.faces.split(",")], tmp):
        t.add_row(f"{r['faces']:,}", r["status"], f"{r['total']:.2f}", f"{r['setup']:.2f}")
    console.print(t)
    u = uploads_at_once(args.uploads, tmp)
    console.print(f"[bold]{u['n']} uploads at once[/] of a {u['mb']:.0f} MB OBJ ({u['faces']:,} faces): answers "
                  f"{u['codes']} in {u['wall']:.1f} s; server RSS idle {u['idle']:.0f} MB, peak {u['peak']:.0f} MB, "
                  f"after {u['after']:.0f} MB")
    j = job_limit(tmp)
    console.print(f"[bold]job limit {j['limit']:g} s[/], a plan of ~8.5 s: status {j['status']!r} in stage {j['stage']!r}, reported "
                  f"{j['stopped']:.2f} s after submit; the next job: {j['next']!r} in {j['next_s']:.2f} s")
    s = sigterm()
    console.print(f"[bold]SIGTERM[/] with a plan running: the server and its {s['processes'] - 1} child "
                  f"processes (workers, forkserver) gone in {s['gone']:.2f} s")


if __name__ == "__main__":
    main()
