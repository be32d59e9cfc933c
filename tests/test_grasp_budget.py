"""Grasp work is bounded on any accepted mesh (issue 26): the degenerate families (instanced coplanar
facets, repeated faces, near-duplicate layers, meshes whose faces turn both ways) each end within the
search's budget with a result or a problem naming the limit, through a real ``hstudio api`` on
loopback, while the server's memory stays bounded; two searches on different objects run at once;
SIGTERM with a search in flight stops the server within 2 s. Timings live in bench/reliability.py."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import httpx
import numpy as np
import pytest

from studio.budget import Budget, OutOfTime, Stopping, TooCostly
from studio.config import load_planner_config
from studio.objects.meshgen import degenerate_meshes
from tests.waiting import wait_job, wait_until

API = "/api/v1"
BUDGET = 8.0  # [s] the test servers' grasp time limit (HSTUDIO_GRASP_TIME_LIMIT)
SLACK = 15.0  # [s] beyond the budget: answering, uploading and a loaded machine
MAX_RSS = 3 * 2**30  # [bytes] the server's peak resident memory across the corpus (before: OOM at 20.8 GB)
FAMILIES = degenerate_meshes()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Api:
    """A fresh ``hstudio api`` process on loopback with the test budget."""

    def __init__(self, data: Path):
        self.port = _free_port()
        env = {**{k: v for k, v in os.environ.items() if k != "HSTUDIO_WORKSPACE"},
               "HSTUDIO_GRASP_TIME_LIMIT": str(BUDGET)}
        hstudio = str(Path(sys.executable).parent / "hstudio")
        self.proc = subprocess.Popen([hstudio, "api", "--port", str(self.port), "--data-dir", str(data), "--workers", "1"],
                                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=data.parent, env=env)
        self.url = f"http://127.0.0.1:{self.port}{API}"
        wait_until(lambda: httpx.get(f"{self.url}/health", timeout=2).status_code == 200, timeout=120, interval=0.2,
                   ignore=(httpx.HTTPError,), what="hstudio api to answer /health")

    def status(self, key: str) -> int:
        """A /proc/<pid>/status figure in bytes (VmHWM: peak resident memory)."""
        for line in Path(f"/proc/{self.proc.pid}/status").read_text().splitlines():
            if line.startswith(key + ":"):
                return int(line.split()[1]) * 1024
        raise KeyError(key)

    def cpu(self) -> float:
        """[s] CPU time the server has used (user + system)."""
        fields = Path(f"/proc/{self.proc.pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")

    def upload(self, name: str) -> None:
        file_name, data = FAMILIES[name]
        r = httpx.post(f"{self.url}/objects", files={"mesh": (file_name, data)}, data={"name": name}, timeout=120)
        assert r.status_code == 201, r.text

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(30)


@pytest.fixture(scope="module")
def api(tmp_path_factory):
    srv = Api(tmp_path_factory.mktemp("budget") / "data")
    for name in FAMILIES:
        srv.upload(name)
    yield srv
    srv.stop()


def _ends_within_budget(r: httpx.Response, took: float) -> None:
    """A result, or a problem that names the limit and says what is valid."""
    assert took <= BUDGET + SLACK, took
    if r.status_code == 200:
        assert r.json()["funnel"], r.text
        return
    assert r.headers["content-type"].startswith("application/problem+json"), r.text
    detail = r.json()["detail"]
    if r.status_code == 503:
        assert f"{BUDGET:g} s (grasps.time_limit)" in detail and int(r.headers["retry-after"]) >= 1, detail
    else:
        assert r.status_code == 422 and "the limit is" in detail and "(grasps.max_" in detail, detail


@pytest.mark.slow
@pytest.mark.parametrize("name", list(FAMILIES))
@pytest.mark.parametrize("mid_air", [False, True])
def test_every_degenerate_family_ends_within_its_budget(api, name, mid_air):
    t0 = time.monotonic()
    r = httpx.post(f"{api.url}/grasps", json={"object": name, "mid_air": mid_air}, timeout=BUDGET + 2 * SLACK)
    _ends_within_budget(r, time.monotonic() - t0)
    assert api.status("VmHWM") < MAX_RSS  # the server's peak memory, so far in the module


@pytest.mark.slow
@pytest.mark.parametrize("name", ["cone_mixed_winding", "box_mixed_winding", "duplicate_faces"])
def test_plans_leave_the_resting_pose_stage(api, name):
    """A cone and a box whose faces turn both ways have a centre of mass outside their hull: the
    resting-pose search used to draw it for ever (trimesh's loop). Now the plan job ends."""
    r = httpx.post(f"{api.url}/plans", json={"object": name}, timeout=30)
    assert r.status_code == 202, r.text
    with httpx.Client() as c:
        rec = wait_job(c, f"{api.url}/plans/{r.json()['id']}", timeout=BUDGET + 120)
    assert rec["state"] == "done", rec
    assert rec["plan"]["status"] in ("ok", "no_grasp", "ik_fail", "collision", "regrasp_fail"), rec["plan"]["status"]


@pytest.mark.slow
def test_two_searches_on_different_objects_overlap(api):
    """A long search (thousands of instanced facets) does not hold a short one on another object:
    the mug's answer comes while the long one is still running (one global lock made it wait)."""
    done: dict[str, float] = {}

    def long_search():
        httpx.post(f"{api.url}/grasps", json={"object": "instanced_grid"}, timeout=BUDGET + 2 * SLACK)
        done["long"] = time.monotonic()

    cpu0 = api.cpu()
    th = threading.Thread(target=long_search)
    th.start()
    wait_until(lambda: api.cpu() > cpu0 + 1.0, timeout=60, interval=0.05, what="the long search to be under way")
    assert "long" not in done, "the long search ended before the short one was sent: it is not long enough"
    r = httpx.post(f"{api.url}/grasps", json={"object": "mug"}, timeout=BUDGET + 2 * SLACK)
    short_done = time.monotonic()
    th.join(BUDGET + 2 * SLACK)
    assert r.status_code == 200 and r.json()["candidates"] > 0, r.text
    assert short_done < done["long"], "the mug's search waited for the other one"


@pytest.mark.slow
def test_sigterm_stops_the_server_within_2_s_with_a_search_in_flight(tmp_path):
    srv = Api(tmp_path / "data")
    try:
        srv.upload("instanced_grid")
        answer: dict[str, object] = {}

        def search():
            try:
                answer["r"] = httpx.post(f"{srv.url}/grasps", json={"object": "instanced_grid"}, timeout=120)
            except httpx.HTTPError as exc:  # (a search past the grace period: its connection closes)
                answer["r"] = exc

        cpu0 = srv.cpu()
        th = threading.Thread(target=search)
        th.start()
        wait_until(lambda: srv.cpu() > cpu0 + 1.0, timeout=60, interval=0.05, what="the search to be under way")
        assert "r" not in answer
        t0 = time.monotonic()
        srv.proc.send_signal(signal.SIGTERM)
        srv.proc.wait(timeout=30)
        assert time.monotonic() - t0 <= 2.0
        th.join(30)
        r = answer["r"]
        if isinstance(r, httpx.Response):
            assert r.status_code == 503 and "the server is stopping" in r.json()["detail"], r.text
    finally:
        srv.stop()


def test_the_budget_names_its_limit_and_watches_the_stop_event():
    cfg = load_planner_config().grasps
    b = Budget(0.0)
    with pytest.raises(OutOfTime, match=r"time limit of 0 s \(grasps.time_limit\) in the test loop"):
        b.check("the test loop")
    stop = threading.Event()
    b = Budget.of(cfg, stop=stop)
    b.check("anywhere")  # within the time and not stopped: nothing
    stop.set()
    with pytest.raises(Stopping, match="the server is stopping"):
        b.check("the test loop")
    with pytest.raises(TooCostly, match=r"1,001 facet pairs: the limit is 1,000 \(grasps.max_facet_pairs\)"):
        Budget(None).allow("facet pairs", 1001, 1000, "grasps.max_facet_pairs")


def test_the_spatial_pair_search_finds_the_pairs_that_all_pairs_find():
    """Past ``all_pairs_facets`` the pairs come from KD-trees, not from every pair: on library
    objects the candidates are the same (the funnel then counts far pairs as 'too far apart')."""
    from studio.grasps import compute_grasps
    from studio.objects.model import load_object

    base = load_planner_config()
    spatial = load_planner_config(grasps={**base.grasps.model_dump(), "all_pairs_facets": 2})
    for name in ("book", "hammer", "tv_remote"):
        obj = load_object(name)
        a = compute_grasps(obj, config=base, support=None)
        b = compute_grasps(obj, config=spatial, support=None)
        assert len(a) > 0 and np.array_equal(a.Ts_object_tcp, b.Ts_object_tcp)
        assert np.array_equal(a.facet_ids, b.facet_ids)
        fa, fb = (next(s for s in c.funnel.stages if s.name == "facet pairs") for c in (a, b))
        assert (fa.entered, fa.survived) == (fb.entered, fb.survived)
        assert fa.died["normals not opposite"] == fb.died["normals not opposite"]


def test_overlapping_copies_are_one_facet_and_disjoint_coplanar_facets_stay_apart(tmp_path):
    from studio.budget import Budget as B
    from studio.grasps.facets import merged_facets
    from studio.objects.model import load_object

    cfg = load_planner_config().grasps
    for name, merged in (("near_duplicates", True), ("instanced_grid", False)):
        file_name, data = degenerate_meshes(instances=400)[name]
        (tmp_path / file_name).write_bytes(data)
        obj = load_object(tmp_path / file_name)
        fac, n = merged_facets(obj, cfg, B(None))
        if merged:  # 50 copies of a box 5 um apart: its 6 sides (each split in 2 triangles: 1 facet)
            assert n > 0 and len(fac.areas) == 6, (n, len(fac.areas))
        else:  # 400 boxes on a grid: 2400 facets, none merged
            assert n == 0 and len(fac.areas) == 2400, (n, len(fac.areas))
