"""Validate before store: every number of every file the studio keeps (object.yaml with parts, mass and
axes; scene.yaml; robot.yaml; a robot's gripper; zones) is held to the ranges the planner accepts
(``studio.schema``) before it is written. Through a real server on loopback: a poisoned value (1e308,
-1e308, a denormal 1e-320 size, "nan", a negative size, a huge list) is a 422 naming the field and what
is valid, and nothing is written; values at the edges are kept, read back and planned with (each plan
job ends ``done``). The studio's own write paths (scene editor, annotation editor, ``robot init``)
refuse the same values and write nothing."""

from __future__ import annotations

import copy
import io
import zipfile
from pathlib import Path

import httpx
import pytest
import trimesh
import yaml

from studio.errors import AnnotationError, ConfigError
from tests.loopback import api_server
from tests.waiting import wait_job

pytestmark = pytest.mark.slow  # (a real uvicorn server and plan jobs)

API = "/api/v1"
ROOT = Path(__file__).resolve().parents[1]
HUMANOID = yaml.safe_load((ROOT / "robots" / "humanoid" / "robot.yaml").read_text())
SCENE = yaml.safe_load((ROOT / "configs" / "scenes" / "default.yaml").read_text())
GRIPPER = yaml.safe_load((ROOT / "configs" / "grippers" / "parallel_85.yaml").read_text())
PART = {"name": "grip", "role": "receiver", "center": [0.0, 0.0, 0.02], "size": [0.03, 0.03, 0.03]}
ANNOTATION = {"name": "crate", "mesh": "crate.stl", "mass": 0.3, "parts": [PART]}


class _NoAliases(yaml.SafeDumper):
    """Every value written out in full: the studio refuses YAML anchors and aliases."""

    def ignore_aliases(self, data):
        return True


def _dump(doc) -> str:
    return yaml.dump(doc, Dumper=_NoAliases)


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    """``hstudio api``'s app on loopback: its data folder is the workspace (uploaded robots and scenes live there)."""
    data = tmp_path_factory.mktemp("limits") / "data"
    with api_server(data, queue_size=8) as base:
        yield f"{base}{API}", data


def patched(doc: dict, path: str, value) -> dict:
    """``doc`` (copied) with the value at ``path`` ('a.b.0.c': keys and list indices) replaced."""
    out = copy.deepcopy(doc)
    *head, last = path.split(".")
    node = out
    for k in head:
        node = node[int(k)] if isinstance(node, list) else node[k]
    node[int(last) if isinstance(node, list) else last] = value
    return out


def zip_of(members: dict[str, str]) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        for name, text in members.items():
            z.writestr(name, text)
    return buf.getvalue()


def files_under(data: Path) -> list[str]:
    return sorted(str(p.relative_to(data)) for sub in ("objects", "robots", "scenes", "zones")
                  if (data / sub).is_dir() for p in (data / sub).rglob("*"))


def crate_stl() -> bytes:
    return trimesh.creation.box([0.05, 0.06, 0.07]).export(file_type="stl")


def upload_robot(url: str, doc: dict, gripper: dict | None = None) -> httpx.Response:
    members = {"bot/robot.yaml": _dump(doc)}
    if gripper is not None:
        members["bot/grip.yaml"] = _dump(gripper)
    return httpx.post(f"{url}/robots", files={"archive": ("bot.zip", zip_of(members), "application/zip")}, timeout=120)


def upload_scene(url: str, doc: dict) -> httpx.Response:
    return httpx.post(f"{url}/scenes", files={"archive": ("scene.yaml", _dump(doc).encode(), "text/yaml")},
                      timeout=120)


def upload_object(url: str, doc: dict) -> httpx.Response:
    return httpx.post(f"{url}/objects", files={"mesh": ("crate.stl", crate_stl()),
                                                "annotation": ("object.yaml", _dump(doc).encode())},
                      timeout=120)


BOT = {**HUMANOID, "name": "poisoned_bot"}
ROW = HUMANOID["arms"]["left"]["dh"][0]
ROBOT_CASES = [  # (path, value, what the 422 must say besides the path)
    ("base.xyz.0", 1e308, "less than or equal to 20"),
    ("base.xyz.1", -1e308, "greater than or equal to -20"),
    ("body.head.0.radius", 1e-320, "greater than or equal to 0.0001"),
    ("body.base.0.size.2", -0.8, "greater than or equal to 0.0001"),
    ("arms.left.dh.0.d", "nan", "finite number"),
    ("arms.left.mount.rpy.0", 1e308, "less than or equal to 7"),
    ("arms.left.dh", [ROW] * 300, "at most 256"),
]


@pytest.mark.parametrize("path, value, words", ROBOT_CASES, ids=[c[0] + "=" + str(c[1])[:8] for c in ROBOT_CASES])
def test_a_poisoned_robot_is_refused_naming_the_field_and_nothing_is_kept(server, path, value, words):
    url, data = server
    before = files_under(data)
    r = upload_robot(url, patched(BOT, path, value))
    assert r.status_code == 422, r.text
    detail = r.json()["detail"]
    assert path in detail and words in detail, detail
    assert files_under(data) == before
    assert "poisoned_bot" not in httpx.get(f"{url}/robots").json()


GRIPPER_CASES = [("max_opening", 1e308, "less than or equal to 10"), ("finger.size.0", 1e-320, "0.0001"),
                 ("payload", "nan", "finite number"), ("clearance", -0.01, "greater than or equal to 0")]


@pytest.mark.parametrize("path, value, words", GRIPPER_CASES, ids=[c[0] for c in GRIPPER_CASES])
def test_a_robot_whose_gripper_is_poisoned_is_refused(server, path, value, words):
    url, data = server
    before = files_under(data)
    doc = patched(patched(BOT, "arms.left.gripper", "grip.yaml"), "arms.right.gripper", "grip.yaml")
    r = upload_robot(url, doc, patched(GRIPPER, path, value))
    assert r.status_code == 422, r.text
    assert path in r.json()["detail"] and words in r.json()["detail"], r.json()["detail"]
    assert files_under(data) == before


SCENE_DOC = {**SCENE, "name": "poisoned_scene"}
SCENE_CASES = [
    ("table.center.0", 1e308, "less than or equal to 20"),
    ("table.size.1", 1e-320, "greater than or equal to 0.0001"),
    ("table.height", -0.72, "greater than or equal to 0.0001"),
    ("human.position.0", "nan", "finite number"),
    ("human.facing", -1e308, "greater than or equal to -360"),
    ("obstacles.0.box.0", 1e-320, "greater than or equal to 0.0001"),
    ("robot.base.xyz.2", -1e308, "greater than or equal to -20"),
    ("objects.0.xy.1", 1e308, "less than or equal to 20"),
    ("objects", [SCENE["objects"][0]] * 300, "at most 256"),
]


@pytest.mark.parametrize("path, value, words", SCENE_CASES, ids=[c[0] + "=" + str(c[1])[:8] for c in SCENE_CASES])
def test_a_poisoned_scene_is_refused_naming_the_field_and_nothing_is_kept(server, path, value, words):
    url, data = server
    before = files_under(data)
    r = upload_scene(url, patched(SCENE_DOC, path, value))
    assert r.status_code == 422, r.text
    assert path in r.json()["detail"] and words in r.json()["detail"], r.json()["detail"]
    assert files_under(data) == before
    assert "poisoned_scene" not in httpx.get(f"{url}/scenes").json()


OBJECT_CASES = [
    ("parts.0.size.0", 1e-320, "greater than or equal to 0.0001"),
    ("parts.0.size.2", -0.01, "greater than or equal to 0.0001"),
    ("parts.0.center.0", 1e308, "less than or equal to 10"),
    ("parts.0.center.1", -1e308, "greater than or equal to -10"),
    ("parts.0.rpy", [0, "nan", 0], "finite number"),
    ("mass", 1e308, "less than or equal to 1000"),
    ("axes", {"up": [1e308, 0, 0]}, "within ±1000"),
    ("parts", [PART] * 300, "at most 256"),
]


@pytest.mark.parametrize("path, value, words", OBJECT_CASES, ids=[c[0] + "=" + str(c[1])[:8] for c in OBJECT_CASES])
def test_a_poisoned_object_yaml_is_refused_naming_the_field_and_nothing_is_kept(server, path, value, words):
    url, data = server
    before = files_under(data)
    r = upload_object(url, patched({**ANNOTATION, "name": "poisoned_obj"}, path, value))
    assert r.status_code == 422, r.text
    detail = r.json()["detail"]
    assert path.split(".")[0] in detail and words in detail, detail
    assert files_under(data) == before
    assert "poisoned_obj" not in [o["name"] for o in httpx.get(f"{url}/objects").json()]


@pytest.mark.parametrize("zone, words", [({"center": [1e308, 0, 0], "size": [0.02] * 3}, "less than or equal to 10"),
                                         ({"center": [0, 0, 0], "size": [1e-320, 0.02, 0.02]}, "0.0001"),
                                         ({"center": [0, 0, 0], "shape": "sphere", "radius": -1.0}, "0.0001")])
def test_a_poisoned_zone_is_refused_and_the_zones_are_kept(server, zone, words):
    url, data = server
    before = httpx.get(f"{url}/objects/mug/zones").json()["zones"]
    r = httpx.put(f"{url}/objects/mug/zones", json={"zones": [{"name": "z", **zone}]})
    assert r.status_code == 422 and words in r.text, r.text
    assert httpx.get(f"{url}/objects/mug/zones").json()["zones"] == before


def test_a_file_poisoned_by_hand_reads_as_a_422_naming_the_field(server):
    """A robot.yaml put in the workspace by hand with a 1e308 base: reading it says what is wrong (before: a 500)."""
    url, data = server
    folder = data / "robots" / "handmade_bot"
    folder.mkdir(parents=True)
    try:
        (folder / "robot.yaml").write_text(_dump(patched({**HUMANOID, "name": "handmade_bot"},
                                                                  "base.xyz.0", 1e308)))
        r = httpx.get(f"{url}/robots/handmade_bot")
        assert r.status_code == 422 and "base.xyz.0" in r.json()["detail"], r.text
        assert httpx.get(f"{url}/robots").status_code == 200
    finally:
        (folder / "robot.yaml").unlink()
        folder.rmdir()


def _plan(url: str, body: dict) -> dict:
    r = httpx.post(f"{url}/plans", json=body, timeout=60)
    assert r.status_code == 202, r.text
    with httpx.Client(timeout=30) as c:
        return wait_job(c, f"{url}/plans/{r.json()['id']}", timeout=300)


def test_values_at_the_edges_are_kept_read_back_and_planned_with(server):
    """A robot, a gripper, a scene and an object.yaml whose numbers sit at the edges of their ranges are
    kept; every later read serves them and each plan job with them ends done (a status with its reason)."""
    url, data = server
    edge_grip = {**GRIPPER, "name": "edge_grip", "payload": 1000.0, "clearance": 0.0}
    bot = patched(patched({**HUMANOID, "name": "edge_bot"}, "body.head.0.radius", 1e-4), "base.xyz", [20.0, -20.0, 0.0])
    bot = patched(patched(bot, "arms.left.gripper", "grip.yaml"), "arms.right.gripper", "grip.yaml")
    r = upload_robot(url, patched(bot, "body.base.0.pose.rpy", [7.0, -7.0, 0.0]), edge_grip)
    assert r.status_code == 201, r.text
    scene = patched(patched({**SCENE, "name": "edge_scene"}, "human.facing", -360.0), "human.position", [20.0, 0.0])
    assert upload_scene(url, patched(scene, "obstacles.0.box", [1e-4, 1e-4, 1e-4])).status_code == 201
    part = {**PART, "size": [1e-4, 1e-4, 1e-4], "rpy": [7.0, -7.0, 0.0]}
    assert upload_object(url, {**ANNOTATION, "name": "edge_obj", "mass": 1000.0, "parts": [part]}).status_code == 201
    for path in ("robots/edge_bot", "scenes/edge_scene", "objects/edge_obj", "robots", "scenes", "objects"):
        got = httpx.get(f"{url}/{path}", timeout=60)
        assert got.status_code == 200, (path, got.text)
    assert httpx.get(f"{url}/robots/edge_bot").json()["arms"]
    for body in ({"object": "mug", "robot": "edge_bot", "mode": "direct"},
                 {"object": "mug", "scene": "edge_scene", "mode": "direct"},
                 {"object": "edge_obj", "mode": "direct"}):
        rec = _plan(url, body)
        assert rec["state"] == "done" and rec["status"] and not rec.get("error"), (body, rec.get("error"), rec)


# ---- the studio's own write paths ---------------------------------------------------------------------
def test_the_scene_editor_refuses_an_out_of_range_edit_and_saves_nothing(tmp_path):
    from studio.workspace import Workspace
    from studio.world import scene_edit
    from studio.world.scene import load_scene

    ws = Workspace.from_env().with_user(tmp_path / "ws")
    spec, folder = scene_edit.spec_of(load_scene("default", ws))
    with pytest.raises(ConfigError, match=r"human.position.0.*less than or equal to 20"):
        scene_edit.with_person(spec, (1e308, 0.0), 180.0)
    with pytest.raises(ConfigError, match=r"facing.*360"):
        scene_edit.with_person(spec, (1.0, 0.0), 1e308)
    poisoned = spec.model_copy(update={"human": spec.human.model_copy(update={"position": (1e308, 0.0)})})
    with pytest.raises(ConfigError, match=r"human.position.0"):  # (a spec made without validation)
        scene_edit.save_scene(poisoned, folder, "mine", workspace=ws)
    assert not (tmp_path / "ws" / "scenes").exists()
    assert scene_edit.save_scene(scene_edit.with_person(spec, (20.0, 0.0), -360.0), folder, "mine", workspace=ws)
    assert load_scene("mine", ws).human is not None


def test_the_annotation_editor_refuses_a_denormal_part_and_keeps_the_file(tmp_path):
    import numpy as np

    from studio.objects.annotate import save_to_workspace
    from studio.objects.model import Part, load_object, save_annotation
    from tests.conftest import write_object

    path = write_object(tmp_path / "obj", trimesh.creation.box([0.05, 0.06, 0.07]), name="crate")
    before = path.read_text()
    obj = load_object(path)
    tiny = Part("tiny", "receiver", np.zeros(3), np.array([1e-320, 0.01, 0.01]), np.eye(3))
    with pytest.raises(AnnotationError, match=r"parts.0.size.0.*0.0001"):
        save_annotation(obj, [tiny])
    assert path.read_text() == before
    far = Part("far", "hazard", np.array([1e308, 0.0, 0.0]), np.full(3, 0.01), np.eye(3))
    bad = load_object(path).__class__(**{**{f: getattr(obj, f) for f in ("name", "mesh", "mass", "up", "front")},
                                        "parts": (far,), "folder": obj.folder, "mesh_file": obj.mesh_file})
    with pytest.raises(AnnotationError, match=r"parts.0.center.0"):
        save_to_workspace(bad, tmp_path / "ws")
    assert not (tmp_path / "ws" / "objects").exists()  # nothing written, not even the mesh copy


def test_robot_init_writes_nothing_it_could_not_read_back(tmp_path):
    from studio.robots.draft import Draft, write_draft

    d = Draft(name="drafted", yaml=patched({**HUMANOID, "name": "drafted"}, "base.xyz.0", 1e308))
    with pytest.raises(ConfigError, match=r"base.xyz.0.*less than or equal to 20"):
        write_draft(d, tmp_path / "robots" / "drafted")
    assert not (tmp_path / "robots").exists()
