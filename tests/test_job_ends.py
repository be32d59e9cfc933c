"""Every accepted job ends ``done``, or ``error`` with its reason (a time limit: status ``timeout``):
deleting (or renaming) an object, a robot or a scene that a queued or running job needs is refused
with a 409 naming the jobs, so the job never ends "unknown object"; a MemoryError in a worker ends its
job with a reason naming memory; the temporaries of a killed upload are never listed. Through a real
server on loopback."""

from __future__ import annotations

import io
import os
import time
import zipfile
from pathlib import Path

import httpx
import pytest
import trimesh
import yaml

from studio.serving.jobs import PlanJobs, run_plan_job
from studio.serving.store import DataStore
from tests.loopback import api_server
from tests.waiting import wait_job

pytestmark = pytest.mark.slow  # (a real uvicorn server, plan jobs in worker processes)

API = "/api/v1"
ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def server(tmp_path):
    """``hstudio api``'s app on loopback with one plan worker; its data folder is the workspace."""
    data = tmp_path / "data"
    with api_server(data, queue_size=8) as base:
        yield f"{base}{API}", data


def _zip(members: dict[str, str]) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        for name, text in members.items():
            z.writestr(name, text)
    return buf.getvalue()


def _submit(url: str, body: dict) -> str:
    r = httpx.post(f"{url}/plans", json=body, timeout=60)
    assert r.status_code == 202, r.text
    return r.json()["id"]


def test_deleting_what_a_queued_or_running_job_needs_is_refused_naming_the_jobs(server):
    url, data = server
    box = trimesh.creation.box([0.05, 0.06, 0.07]).export(file_type="stl")
    assert httpx.post(f"{url}/objects", files={"mesh": ("crate.stl", box)}, data={"name": "crate"},
                      timeout=60).status_code == 201
    robot = {**yaml.safe_load((ROOT / "robots/humanoid/robot.yaml").read_text()), "name": "bot2"}
    r = httpx.post(f"{url}/robots", files={"archive": ("bot2.zip", _zip({"bot2/robot.yaml": yaml.safe_dump(robot)}))},
                   timeout=60)
    assert r.status_code == 201, r.text
    scene = {**yaml.safe_load((ROOT / "configs/scenes/default.yaml").read_text()), "name": "scene2"}
    scene["robot"] = {**scene["robot"], "name": "bot2"}  # the scene's robot: a job of the scene needs it too
    r = httpx.post(f"{url}/scenes", files={"archive": ("scene2.yaml", yaml.safe_dump(scene).encode())}, timeout=60)
    assert r.status_code == 201, r.text

    blocker = _submit(url, {"object": "hammer", "mode": "h2g2"})  # (holds the one worker: the rest wait queued)
    crate = _submit(url, {"object": "crate", "mode": "direct"})
    by_robot = _submit(url, {"object": "mug", "robot": "bot2", "mode": "direct"})
    by_scene = _submit(url, {"object": "mug", "scene": "scene2", "mode": "direct"})
    for path, needing in (("objects/crate", [crate]), ("robots/bot2", [by_robot, by_scene]),
                          ("scenes/scene2", [by_scene])):
        r = httpx.delete(f"{url}/{path}")
        assert r.status_code == 409 and r.headers["content-type"].startswith("application/problem+json"), r.text
        detail = r.json()["detail"]
        assert all(j in detail for j in needing) and "queued or running" in detail, detail
        assert blocker not in detail
    assert (data / "objects/crate/object.yaml").is_file() and (data / "robots/bot2/robot.yaml").is_file()
    assert (data / "scenes/scene2/scene.yaml").is_file()
    with httpx.Client(timeout=30) as c:
        recs = {j: wait_job(c, f"{url}/plans/{j}", timeout=600) for j in (blocker, crate, by_robot, by_scene)}
    assert all(rec["state"] == "done" and not rec.get("error") for rec in recs.values()), recs  # none "unknown object"
    for path in ("objects/crate", "scenes/scene2", "robots/bot2"):  # nothing needs them now
        assert httpx.delete(f"{url}/{path}").status_code == 204, path
    assert "crate" not in [o["name"] for o in httpx.get(f"{url}/objects").json()]


def test_a_killed_uploads_temporaries_are_never_listed(server):
    """What a killed object upload (``objects/.<name>.<ns>.tmp/``) and a killed robot upload
    (``robots/.upload-*.tmp/``) leave before the next restart cleans them is never an object or a robot."""
    url, data = server
    tmp = data / "objects" / f".crate.{time.time_ns()}.tmp"
    tmp.mkdir(parents=True)
    trimesh.creation.box([0.05, 0.06, 0.07]).export(tmp / "mesh.stl")
    (tmp / "object.yaml").write_text(yaml.safe_dump({"name": "crate", "mesh": "mesh.stl"}))
    robot_tmp = data / "robots" / f".upload-{time.time_ns()}-{os.getpid()}.tmp"
    robot_tmp.mkdir(parents=True)
    (robot_tmp / "robot.yaml").write_text((ROOT / "robots/humanoid/robot.yaml").read_text())
    names = [o["name"] for o in httpx.get(f"{url}/objects").json()]
    assert "mug" in names and not [n for n in names if n.startswith(".") or "tmp" in n], names
    assert not [n for n in httpx.get(f"{url}/robots").json() if n.startswith(".")]
    assert httpx.get(f"{url}/objects/{tmp.name}").status_code == 404
    r = httpx.post(f"{url}/plans", json={"object": tmp.name, "mode": "direct"})
    assert r.status_code == 404 and ".tmp" not in r.json()["detail"].split("valid:")[1], r.text  # not among the valid


def _oom_or_plan(root: str, job_id: str, request: dict, workspace=None) -> dict:
    """A worker's job: for object 'oom' a real MemoryError (an allocation of an exbibyte), else the plan."""
    if request["object"] == "oom":
        return {"size": len(bytearray(1 << 60))}
    return run_plan_job(root, job_id, request, workspace)


def test_a_memory_error_in_a_worker_fails_its_job_naming_memory_and_the_worker_plans_on(tmp_path):
    store = DataStore(tmp_path)
    (tmp_path / "objects" / "oom").mkdir(parents=True)  # (a name submit accepts)
    trimesh.creation.box([0.05, 0.06, 0.07]).export(tmp_path / "objects" / "oom" / "mesh.stl")
    (tmp_path / "objects" / "oom" / "object.yaml").write_text(yaml.safe_dump({"name": "oom", "mesh": "mesh.stl"}))
    jobs = PlanJobs(store, workers=1, queue_size=2, timeout=120, task=_oom_or_plan)
    try:
        rec = jobs.wait(jobs.submit({"object": "oom", "mode": "direct", "seed": 0}), 120)
        assert rec["state"] == "error" and "out of memory" in rec["error"] and "MemoryError" in rec["error"], rec
        assert "internal error" not in rec["error"]
        ok = jobs.wait(jobs.submit({"object": "mug", "mode": "direct", "seed": 0}), 120)
        assert ok["state"] == "done" and ok["status"] == "ok"
    finally:
        jobs.shutdown()
