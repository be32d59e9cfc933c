"""Object loading: the library, bare meshes, units, and every bad input with its error."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh
import yaml

import studio
from studio import AnnotationError, MeshError, PathEscapeError, StudioError, UnknownNameError, list_objects, load_object
from studio.config import load_planner_config
from studio.objects.model import save_annotation
from studio.world.human import make_zone

from .conftest import write_object

REQUIRED = {"hammer", "mug", "kitchen_knife", "scissors", "book", "tv_remote", "soda_can", "bottle",
            "screwdriver", "cup"}


def test_library_has_the_everyday_objects_with_parts():
    names = set(list_objects())
    assert REQUIRED <= names and len(names) >= 10
    for name in names:
        o = load_object(name)
        assert o.mesh.is_watertight, name
        assert 0.01 < o.mass < 2.0
        assert np.isclose(np.linalg.norm(o.up), 1) and np.isclose(np.linalg.norm(o.front), 1)
        assert abs(o.mesh.bounds[0, 2]) < 1e-9, f"{name} must rest on z = 0"
        assert max(o.mesh.extents) < 0.4
        for p in o.parts:  # every annotated part touches the object
            assert p.contains(o.mesh.sample(4000, seed=0), inflate=0.003).any(), (name, p.name)
    knife = load_object("kitchen_knife")
    roles = {p.name: p.role for p in knife.parts}
    assert roles["handle"] == "receiver" and roles["blade"] == "hazard"
    assert load_object("mug").keep_upright and load_object("book").face_receiver == "front"


def test_unknown_library_name_lists_the_valid_ones():
    with pytest.raises(UnknownNameError) as e:
        load_object("teapot")
    assert "teapot" in str(e.value) and "mug" in str(e.value) and "hammer" in str(e.value)


def test_bare_mesh_gets_defaults_and_units_convert_once(tmp_path, box_mesh):
    m = box_mesh()
    m.apply_scale(1000.0)  # millimetres
    path = tmp_path / "brick.stl"
    m.export(path)
    o = load_object(path, units="mm")
    assert o.name == "brick" and o.parts == ()
    np.testing.assert_allclose(o.up, [0, 0, 1])
    np.testing.assert_allclose(sorted(o.mesh.extents), [0.04, 0.06, 0.2], atol=1e-9)
    y = write_object(tmp_path / "mm", m, name="brick", units="mm")
    np.testing.assert_allclose(load_object(y).mesh.extents, o.mesh.extents, atol=1e-12)


@pytest.mark.parametrize("patch, message", [
    ({"colour": "red"}, "colour: unknown key"),
    ({"parts": [{"name": "h", "role": "handle", "center": [0, 0, 0], "size": [0.01] * 3}]}, "receiver"),
    ({"units": "inch"}, "'m', 'cm' or 'mm'"),
    ({"parts": [{"name": "h", "role": "hazard", "center": [0, 0, 0], "size": [0.01, 0, 0.01]}]},
     "parts.0.size.1: Input should be greater than or equal to 0.0001"),
    ({"axes": {"up": [0, 0, 0]}}, "non-zero"),
    ({"mass": float("nan")}, "mass"),
])
def test_bad_annotations_say_what_is_valid(tmp_path, box_mesh, patch, message):
    y = write_object(tmp_path, box_mesh(), **patch)
    with pytest.raises(AnnotationError) as e:
        load_object(y)
    assert message in str(e.value)


def test_missing_mesh_and_mesh_outside_the_folder(tmp_path, box_mesh):
    y = write_object(tmp_path / "a", box_mesh())
    doc = yaml.safe_load(y.read_text())
    doc["mesh"] = "nothere.stl"
    y.write_text(yaml.safe_dump(doc))
    with pytest.raises(MeshError, match="not found"):
        load_object(y)
    box_mesh().export(tmp_path / "outside.stl")
    doc["mesh"] = "../outside.stl"
    y.write_text(yaml.safe_dump(doc))
    with pytest.raises(PathEscapeError, match="outside"):
        load_object(y)


def _obj_text(verts, faces, head=""):
    lines = [head] + [f"v {' '.join(map(str, v))}" for v in verts] + [f"f {' '.join(str(i + 1) for i in f)}" for f in faces]
    return "\n".join(lines) + "\n"


TET = np.array([[0, 0, 0], [0.05, 0, 0], [0, 0.05, 0], [0, 0, 0.05]], float)
TET_F = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])


def test_empty_nonfinite_and_bad_index_meshes(tmp_path):
    (tmp_path / "empty.obj").write_text("# nothing\n")
    with pytest.raises(MeshError, match="empty"):
        load_object(tmp_path / "empty.obj")
    v = TET.copy()
    v[2, 1] = np.nan
    (tmp_path / "nan.obj").write_text(_obj_text(v, TET_F))
    with pytest.raises(MeshError):
        load_object(tmp_path / "nan.obj")
    from studio.objects.meshio import validate_arrays
    with pytest.raises(MeshError, match="not finite"):
        validate_arrays(v, TET_F)
    with pytest.raises(MeshError, match=r"indices must lie in \[0, 3\]"):
        validate_arrays(TET, np.array([[0, 1, 7]]))
    with pytest.raises(MeshError, match="empty"):
        validate_arrays(np.zeros((0, 3)), np.zeros((0, 3), int))
    (tmp_path / "zero.stl").write_bytes(b"")
    with pytest.raises(MeshError, match="empty"):
        load_object(tmp_path / "zero.stl")
    (tmp_path / "junk.ply").write_bytes(b"ply\nformat nonsense\n\x00\x01")
    with pytest.raises(MeshError):
        load_object(tmp_path / "junk.ply")


def test_face_cap_is_configurable(tmp_path):
    m = trimesh.creation.icosphere(subdivisions=3, radius=0.03)  # 1280 faces
    path = tmp_path / "ball.ply"
    m.export(path)
    cfg = load_planner_config(limits={"max_faces": 1000})
    with pytest.raises(MeshError, match="1280 faces is over the limit of 1000"):
        load_object(path, config=cfg)
    assert len(load_object(path).mesh.faces) == 1280


def test_obj_mtllib_outside_the_folder_is_never_opened(tmp_path):
    secret = tmp_path / "secret.mtl"
    secret.write_text("newmtl x\nKd 1 0 0\n")
    folder = tmp_path / "model"
    folder.mkdir()
    for ref in ("../secret.mtl", str(secret)):
        (folder / "m.obj").write_text(_obj_text(TET, TET_F, head=f"mtllib {ref}\nusemtl x"))
        opened = []

        def hook(event, args):
            if event == "open" and args and str(args[0]).endswith("secret.mtl"):
                opened.append(args[0])  # noqa: B023  (any hook appends to this iteration's list)
        sys.addaudithook(hook)
        o = load_object(folder / "m.obj")
        assert not opened, f"opened {opened}"
        assert len(o.mesh.faces) == 4
        assert any("secret.mtl" in w for w in o.warnings)


def test_gltf_uri_outside_the_folder_is_refused(tmp_path):
    m = trimesh.creation.box([0.05, 0.05, 0.05])
    export = trimesh.exchange.gltf.export_gltf(trimesh.Scene(m))
    folder = tmp_path / "g"
    folder.mkdir()
    import json
    gltf = json.loads(export["model.gltf"])
    names = [b["uri"] for b in gltf["buffers"]]
    for n in names:  # the buffers sit outside the folder
        (tmp_path / n).write_bytes(export[n])
    gltf["buffers"] = [{**b, "uri": f"../{b['uri']}"} for b in gltf["buffers"]]
    (folder / "model.gltf").write_text(json.dumps(gltf))
    with pytest.raises(StudioError):
        load_object(folder / "model.gltf")
    gltf["buffers"] = [{**b, "uri": n} for b, n in zip(gltf["buffers"], names)]  # inside: loads
    for n in names:
        (folder / n).write_bytes(export[n])
    (folder / "model.gltf").write_text(json.dumps(gltf))
    assert len(load_object(folder / "model.gltf").mesh.faces) == 12


def test_zones_are_saved_into_the_annotation_and_read_back(tmp_path):
    import shutil
    shutil.copytree(Path(studio.__file__).parent.parent / "objects" / "mug", tmp_path / "mug")
    mug = load_object(tmp_path / "mug" / "object.yaml")
    zone = make_zone("zone_1", [0.0, -0.041, 0.05], [0.03, 0.01, 0.03])
    save_annotation(mug, [zone])
    again = load_object(tmp_path / "mug" / "object.yaml")
    z = [p for p in again.parts if p.name == "zone_1"][0]
    assert z.role == "receiver"
    np.testing.assert_allclose(z.center, [0.0, -0.041, 0.05])
    with pytest.raises(AnnotationError, match="unique"):
        save_annotation(again, [zone])


@pytest.mark.parametrize("mesh, words", [
    (trimesh.Trimesh([[0, 0, 0], [0.1, 0, 0], [0, 0.1, 0]], [[0, 1, 2]], process=False), "at least 4"),
    (trimesh.creation.box([0.1, 0.1, 0.1]).apply_scale([1, 1, 0]), "flat"),  # a box squashed to zero thickness
    (trimesh.creation.box([0.2, 0.1, 1e-5]), "flat"),
    (trimesh.creation.icosphere(radius=5.0), "outside 5 mm..2 m"),  # a 10 m sphere
    (trimesh.creation.box([5.0, 0.01, 0.01]), "outside 5 mm..2 m"),  # a 5 m needle
    (trimesh.creation.box([0.002, 0.002, 0.002]), "outside 5 mm..2 m"),
])
def test_degenerate_geometry_is_refused_with_what_is_wrong(tmp_path, mesh, words):
    """A single triangle, a flat mesh, a 10 m sphere, a 5 m needle, a 2 mm crumb: none is a hand-held
    object; each is refused with the reason (a flat one would stall the resting-pose search)."""
    path = tmp_path / "thing.stl"
    mesh.export(path)
    with pytest.raises(MeshError, match=words):
        load_object(path)


def test_the_geometry_limits_are_configurable(tmp_path):
    path = tmp_path / "long.stl"
    trimesh.creation.box([2.5, 0.05, 0.05]).export(path)  # a 2.5 m pole
    base = load_planner_config()
    wider = load_planner_config(limits={**base.limits.model_dump(), "max_extent": 3.0})
    assert max(load_object(path, config=wider).mesh.extents) == pytest.approx(2.5)
