"""Robots and scenes uploaded to the REST API as a zip (``studio.serving.bundles``): kept in the workspace,
listed and planned with by name; every archive member and every path a robot.yaml or scene names
confined to the upload; bombs refused before inflating; nothing kept from an upload that fails."""

from __future__ import annotations

import io
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
import trimesh
import yaml
from fastapi.testclient import TestClient

from studio.api import Settings, create_app
from tests.test_api import assert_problem
from tests.test_robot_import import write_twin
from tests.waiting import wait_job

API = "/api/v1"
HSTUDIO = [str(Path(sys.executable).parent / "hstudio")]


def zip_folder(folder: Path, top: str = "", extra: dict | None = None) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        for p in sorted(folder.rglob("*")):
            if p.is_file():
                z.write(p, top + str(p.relative_to(folder)))
        for name, data in (extra or {}).items():
            z.writestr(name, data)
    return buf.getvalue()


def zip_of(members: dict) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        for name, data in members.items():
            z.writestr(name, data)
    return buf.getvalue()


@pytest.fixture(scope="module")
def drafted(tmp_path_factory) -> Path:
    """The twin robot's folder as ``hstudio robot init`` writes it from a URDF outside any package
    (robot.yaml, the URDF copy, meshes/)."""
    tmp = tmp_path_factory.mktemp("draft")
    urdf = write_twin(tmp / "src")
    r = subprocess.run([*HSTUDIO, "--workspace", str(tmp / "ws"), "robot", "init", str(urdf)],
                       capture_output=True, text=True) if (tmp / "ws").mkdir() is None else None
    assert r.returncode == 0, r.stderr + r.stdout
    return tmp / "ws" / "robots" / "twin"


@pytest.fixture
def client(tmp_path, monkeypatch):
    """An API whose data folder is the workspace (as ``hstudio api`` sets it)."""
    data = tmp_path / "data"
    monkeypatch.setenv("HSTUDIO_WORKSPACE", str(data))
    with TestClient(create_app(Settings(data_dir=data, workers=1, queue_size=4, max_faces=2000))) as c:
        c.data = data
        yield c


def upload(c, kind: str, data: bytes, filename: str = "bundle.zip", **form):
    return c.post(f"{API}/{kind}", files={"archive": (filename, data, "application/zip")}, data=form)


def leftovers(c) -> list[str]:
    return sorted(str(p.relative_to(c.data)) for sub in ("robots", "scenes") if (c.data / sub).is_dir()
                  for p in (c.data / sub).iterdir())


def test_a_drafted_robot_uploaded_as_a_zip_is_listed_described_and_deleted(client, drafted):
    before = client.get(f"{API}/robots").json()
    r = upload(client, "robots", zip_folder(drafted, "twin/", {"twin/CMakeLists.txt": "project(twin)"}),
               "twin.zip", name="twin_b")
    assert r.status_code == 201, r.text
    body = r.json()
    assert body["robot"]["name"] == "twin_b" and [a["dof"] for a in body["robot"]["arms"].values()] == [7, 7]
    assert "robot.yaml" in body["files"] and "twin.urdf" in body["files"]
    assert any(f.startswith("meshes/") for f in body["files"])
    assert body["skipped"] == ["twin/CMakeLists.txt"]  # not a robot file: left out, and said
    assert client.get(f"{API}/robots").json() == sorted(before + ["twin_b"])
    got = client.get(body["links"]["self"]).json()
    assert got["arms"]["left"]["gripper"]["max_opening"] == pytest.approx(0.09, abs=1e-6)  # the measured fingers
    assert yaml.safe_load((client.data / "robots/twin_b/robot.yaml").read_text())["name"] == "twin_b"
    assert not (client.data / "robots/twin_b/CMakeLists.txt").exists()
    # the same name again, a built-in's name: 409, nothing written
    assert_problem(upload(client, "robots", zip_folder(drafted), name="twin_b"), 409)
    assert_problem(upload(client, "robots", zip_folder(drafted), name="humanoid"), 409)
    assert_problem(upload(client, "robots", zip_folder(drafted), name="twin_b\n"), 422)  # not a second 'twin_b'
    assert leftovers(client) == ["robots/twin_b"]
    assert client.delete(f"{API}/robots/twin_b").status_code == 204
    assert client.get(f"{API}/robots").json() == before and leftovers(client) == []
    assert_problem(client.delete(f"{API}/robots/twin_b"), 404)
    assert_problem(client.delete(f"{API}/robots/humanoid"), 409)


def test_a_robot_zip_without_a_top_folder_keeps_its_own_name(client, drafted):
    r = upload(client, "robots", zip_folder(drafted))
    assert r.status_code == 201, r.text
    assert r.json()["robot"]["name"] == "twin" and "twin" in client.get(f"{API}/robots").json()


@pytest.mark.parametrize("members, words", [
    ({"../robot.yaml": "name: x"}, "points outside the archive"),
    ({"/etc/robot.yaml": "name: x"}, "points outside the archive"),
    ({"a\\..\\robot.yaml": "name: x"}, "points outside the archive"),
    ({"x/model.urdf": "<robot/>"}, "no robot.yaml in the archive"),
    ({"a/robot.yaml": "name: a", "b/robot.yaml": "name: b"}, "upload one robot per zip"),
])
def test_archive_members_outside_the_zip_are_refused(client, members, words):
    r = upload(client, "robots", zip_of(members))
    assert_problem(r, 422)
    assert words in r.json()["detail"], r.json()
    assert leftovers(client) == []


def test_a_symbolic_link_in_the_zip_is_refused(client, drafted):
    buf = io.BytesIO(zip_folder(drafted))
    with zipfile.ZipFile(buf, "a") as z:
        info = zipfile.ZipInfo("meshes/link.stl")
        info.external_attr = (0o120777 << 16)  # a symlink, as `zip -y` stores it
        z.writestr(info, "/etc/passwd")
    r = upload(client, "robots", buf.getvalue())
    assert_problem(r, 422)
    assert "symbolic link" in r.json()["detail"] and leftovers(client) == []


def test_an_archive_bomb_is_refused_before_it_is_inflated(client):
    r = upload(client, "robots", zip_of({"robot.yaml": "name: x\n", "meshes/big.stl": b"\0" * 30_000_000}))
    assert_problem(r, 422)
    assert "would inflate" in r.json()["detail"] and leftovers(client) == []


def _with_yaml(folder: Path, tmp: Path, **change) -> bytes:
    out = tmp / "edited"
    if out.exists():
        import shutil

        shutil.rmtree(out)
    import shutil

    shutil.copytree(folder, out)
    doc = yaml.safe_load((out / "robot.yaml").read_text())
    for k, v in change.items():
        doc[k] = v(doc[k]) if callable(v) else v
    (out / "robot.yaml").write_text(yaml.safe_dump(doc))
    return zip_folder(out)


@pytest.mark.parametrize("change, status, words", [
    ({"urdf": lambda u: {**u, "path": "../../../../etc/passwd"}}, 422, "outside the uploaded bundle"),
    ({"urdf": lambda u: {**u, "path": "/etc/hostname"}}, 422, "outside the uploaded bundle"),
    ({"urdf": lambda u: {"package": "example-robot-data", "path": "../../../../etc/hostname",
                         "package_root": "../../.."}}, 422, "package_root '../../..' is outside the package"),
    ({"arms": lambda a: {k: {**v, "home": [0.0, 0.1]} for k, v in a.items()}}, 422, "home has 2 values for 7 joints"),
])
def test_a_robot_that_names_files_outside_itself_or_does_not_load_is_refused_and_nothing_is_kept(
        client, drafted, tmp_path, change, status, words):
    r = upload(client, "robots", _with_yaml(drafted, tmp_path, **change))
    assert_problem(r, status)
    detail = r.json()["detail"]
    assert words in detail, detail
    assert str(client.data) not in detail  # the server's folders are not disclosed
    assert leftovers(client) == [] and "twin" not in client.get(f"{API}/robots").json()


def test_a_mesh_over_the_face_cap_is_refused(client, drafted, tmp_path):
    import shutil

    out = tmp_path / "big"
    shutil.copytree(drafted, out)
    mesh = next((out / "meshes").glob("*.obj"))
    trimesh.creation.icosphere(subdivisions=4).export(mesh)  # 5120 faces; the cap here is 2000
    r = upload(client, "robots", zip_folder(out))
    assert_problem(r, 422)
    assert "5120 faces" in r.json()["detail"] and leftovers(client) == []


def lab_zip(tmp_path: Path, **change) -> bytes:
    """A scene 'lab': the humanoid, the default table, a 10 × 30 × 30 cm shelf as an STL obstacle
    beside the table, the mug and the book on the table."""
    shelf = tmp_path / "shelf.stl"
    trimesh.creation.box((0.1, 0.3, 0.3)).export(shelf)
    doc = {"name": "lab", "robot": {"name": "humanoid"},
           "obstacles": [{"name": "shelf", "mesh": "meshes/shelf.stl", "pose": {"xyz": [0.7, 0.45, 0.87]}}],
           "objects": [{"object": "mug", "xy": [0.45, 0.1]}, {"object": "book", "xy": [0.6, -0.2]}], **change}
    return zip_of({"lab/scene.yaml": yaml.safe_dump(doc), "lab/meshes/shelf.stl": shelf.read_bytes()})


@pytest.mark.slow
def test_an_uploaded_scene_with_a_mesh_obstacle_is_listed_and_planned_in(client, tmp_path):
    r = upload(client, "scenes", lab_zip(tmp_path), "lab.zip")
    assert r.status_code == 201, r.text
    scene = r.json()["scene"]
    assert scene["name"] == "lab" and r.json()["files"] == ["meshes/shelf.stl", "scene.yaml"]
    (shelf,) = scene["mesh_obstacles"]
    assert shelf["faces"] == 12 and shelf["bounds"] == [[-0.05, -0.15, -0.15], [0.05, 0.15, 0.15]]
    assert shelf["T_world_mesh"][2][3] == pytest.approx(0.87)
    assert "lab" in client.get(f"{API}/scenes").json()
    assert (client.data / "scenes/lab/scene.yaml").is_file()
    j = client.post(f"{API}/plans", json={"object": "mug", "scene": "lab", "mode": "direct"}).json()
    j = wait_job(client, f"{API}/plans/{j['id']}")
    assert j["state"] == "done" and j["plan"]["scene"]["name"] == "lab", j
    assert client.delete(f"{API}/scenes/lab").status_code == 204 and leftovers(client) == []


def test_a_bare_scene_yaml_is_an_upload_too(client):
    doc = {"name": "bare", "objects": [{"object": "mug", "xy": [0.45, 0.1]}]}
    r = upload(client, "scenes", yaml.safe_dump(doc).encode(), "bare.yaml")
    assert r.status_code == 201, r.text
    assert r.json()["scene"]["objects"][0]["model"] == "mug" and "bare" in client.get(f"{API}/scenes").json()


@pytest.mark.parametrize("change, words", [
    ({"obstacles": [{"name": "x", "mesh": "../../../../etc/passwd"}]}, "outside the uploaded bundle"),
    ({"robot": {"name": "../../robots/humanoid/robot.yaml"}}, "outside the uploaded bundle"),
    ({"objects": [{"object": "/etc/hostname.yaml", "xy": [0.45, 0.1]}]}, "outside the uploaded bundle"),
    ({"objects": [{"object": "mug", "xy": [0.45, 0.1]}, {"object": "mug", "xy": [0.46, 0.1]}]}, "duplicate name"),
    ({"robot": {"name": "r2d2"}}, "unknown robot 'r2d2'"),
])
def test_a_scene_that_names_files_outside_itself_or_does_not_load_is_refused(client, tmp_path, change, words):
    r = upload(client, "scenes", lab_zip(tmp_path, **change))
    assert_problem(r, 422)
    assert words in r.json()["detail"], r.json()
    assert leftovers(client) == []


def test_uploads_need_multipart_with_an_archive(client):
    r = client.post(f"{API}/robots", json={"robot": "x"})
    assert_problem(r, 415)
    assert "'archive' (zip)" in r.json()["detail"]
    assert_problem(upload(client, "robots", b"name: x\n", "robot.yaml"), 422)  # a robot is always a zip


def test_a_robot_from_an_installed_description_package_needs_only_its_robot_yaml(client):
    """Panda's robot.yaml names its URDF inside example-robot-data: the zip holds the robot.yaml alone,
    and the robot it makes is Panda's (same joints, same TCP at home) under the new name."""
    from tests.test_workspace import REPO

    doc = yaml.safe_load((REPO / "robots/panda/robot.yaml").read_text())
    r = upload(client, "robots", zip_of({"robot.yaml": yaml.safe_dump({**doc, "name": "my_panda"})}))
    assert r.status_code == 201, r.text
    mine, theirs = r.json()["robot"], client.get(f"{API}/robots/panda").json()
    assert r.json()["files"] == ["robot.yaml"] and mine["name"] == "my_panda"
    assert mine["arms"]["arm"]["joints"] == theirs["arms"]["arm"]["joints"]
    assert mine["arms"]["arm"]["T_world_tcp_home"] == theirs["arms"]["arm"]["T_world_tcp_home"]
