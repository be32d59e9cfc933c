"""Editing a scene as its user would on the table: objects placed, moved and removed, the person
moved, the robot swapped; kept as a scene file of the workspace (``scenes/<name>/scene.yaml``, its
obstacle meshes copied beside it). Every edit goes through the scene format (``SceneSpec``) and
``build_scene``, so an edit the file could not hold — an object through another, one in the
table — is refused with the loader's own message and changes nothing."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import yaml

from ..config import read_yaml_mapping, validate_model
from ..errors import ConfigError, StudioError
from ..fileio import atomic_write_text
from ..geometry import make_T, matrix_to_rpy
from ..serving.uploads import check_name
from ..workspace import Workspace, named, workspace_dir
from .scene import Scene, is_path
from .scene_spec import SceneSpec


def spec_of(scene: Scene) -> tuple[SceneSpec, Path]:
    """The scene's spec as its file has it, and the folder its relative paths start from."""
    if scene.source is None:
        raise StudioError(f"scene {scene.name!r} has no file to edit")
    path = Path(scene.source)
    return _spec(read_yaml_mapping(path, "scene"), path), path.parent


def _spec(data: dict, source="the edited scene") -> SceneSpec:
    """``data`` as a scene spec, or ConfigError naming each field that is out of its range (what a
    scene file may hold: ``studio.schema``'s ranges) — an edit is refused before it is applied or saved."""
    return validate_model(SceneSpec, data, source, f"valid keys: {', '.join(SceneSpec.model_fields)}")


def _pose(T: np.ndarray) -> dict:
    return {"xyz": [round(float(v), 6) for v in T[:3, 3]], "rpy": [round(v, 6) for v in matrix_to_rpy(T[:3, :3])]}


def instance_names(scene: Scene) -> list[str]:
    """The names of the scene's objects, in its spec's order (``build_scene`` keeps it)."""
    return [o.name for o in scene.objects]


def with_object(spec: SceneSpec, names: list[str], instance: str, ref: str | None,
                T_world_object: np.ndarray) -> SceneSpec:
    """``spec`` (whose objects are named ``names``, in order) with object ``instance`` at
    ``T_world_object`` (4, 4): the entry of that name moved (``ref`` None keeps what it loads), or a
    new entry loading ``ref`` (a name or an object.yaml path)."""
    objects = [o.model_dump(exclude_none=True) for o in spec.objects]
    pose = _pose(np.asarray(T_world_object, float))
    if instance in names:
        k = names.index(instance)
        objects[k] = {"name": instance, "object": ref or objects[k]["object"], "pose": pose}
    else:
        objects.append({"name": instance, "object": ref or instance, "pose": pose})
    return _spec({**spec.model_dump(exclude_none=True), "objects": objects})


def without_object(spec: SceneSpec, names: list[str], instance: str) -> SceneSpec:
    if instance not in names:
        raise StudioError(f"the scene has no object {instance!r}")
    objects = [o.model_dump(exclude_none=True) for o, n in zip(spec.objects, names) if n != instance]
    return _spec({**spec.model_dump(exclude_none=True), "objects": objects})


def with_person(spec: SceneSpec, xy, facing_deg: float) -> SceneSpec:
    human = {**spec.human.model_dump(), "position": [float(xy[0]), float(xy[1])], "facing": float(facing_deg)}
    return _spec({**spec.model_dump(exclude_none=True), "human": human})


def with_robot(spec: SceneSpec, robot) -> SceneSpec:
    """The robot (a loaded ``Robot``) where it stands now (its base pose)."""
    return _spec({**spec.model_dump(exclude_none=True),
                  "robot": {"name": robot.name, "base": _pose(np.asarray(robot.base, float))}})


def free_spot(scene: Scene, model, step: float = 0.04) -> np.ndarray:
    """T_world_object (4, 4) resting upright (as modelled), unturned, on the table where its box is
    clear of every other object's and obstacle's box: the spot nearest the table's near-half centre.
    StudioError when the table has no such spot."""
    t = scene.table
    if t is None:
        raise StudioError("the scene has no table to put the object on; give it a pose in the scene file")
    v = np.asarray(model.mesh.vertices, float)
    lo, hi = v.min(axis=0), v.max(axis=0)
    half_obj = (hi - lo)[:2] / 2
    boxes = []
    for o in scene.objects:
        w = np.asarray(o.model.mesh.vertices, float) @ o.T_world_object[:3, :3].T + o.T_world_object[:3, 3]
        boxes.append((w[:, :2].min(axis=0), w[:, :2].max(axis=0)))
    for b in scene.obstacles:
        ext = np.abs(b.R[:2, :2]) @ (b.size[:2] / 2)
        boxes.append((b.center[:2] - ext, b.center[:2] + ext))
    for m, T in scene.mesh_obstacles.values():
        w = np.asarray(m.vertices, float) @ T[:3, :3].T + T[:3, 3]
        boxes.append((w[:, :2].min(axis=0), w[:, :2].max(axis=0)))
    half_t = t.size[:2] / 2 - half_obj - 0.01
    if np.any(half_t < 0):
        raise StudioError(f"{model.name} is larger than the table top")
    gx, gy = (np.arange(-h, h + 1e-9, step) for h in half_t)
    local = np.array([(x, y) for x in gx for y in gy])
    world = t.center[:2] + local @ t.R[:2, :2].T
    near = t.center[:2] + t.R[:2, :2] @ np.array([-t.size[0] / 4, 0.0])
    centre_off = (lo + hi)[:2] / 2  # the box's centre in the mesh frame
    for c in world[np.argsort(np.linalg.norm(world - near, axis=1))]:  # the object's box centred at c
        if all(np.any(c + half_obj + 0.005 <= a) or np.any(c - half_obj - 0.005 >= b) for a, b in boxes):
            top = float(t.center[2] + t.size[2] / 2)
            return make_T(np.eye(3), np.array([c[0] - centre_off[0], c[1] - centre_off[1], top - lo[2]]))
    raise StudioError(f"no free spot on the table for {model.name}: move or remove an object first")


def save_scene(spec: SceneSpec, folder: Path, name: str, overwrite: bool = False,
               workspace: Workspace | None = None) -> Path:
    """Write ``spec`` as the workspace's ``scenes/<name>/scene.yaml`` (atomically), with the obstacle
    meshes it names copied beside it and objects by path made absolute. Refuses a built-in scene's
    name, and a workspace scene's unless ``overwrite``. Returns the file."""
    ws = workspace_dir(workspace)
    if ws is None:
        raise ConfigError("no workspace to save the scene in: start the studio with --workspace DIR")
    check_name(name, "scene name")
    if name in named("scenes", only="built-in", workspace=workspace):
        raise StudioError(f"{name!r} is a built-in scene; save under another name")
    target = ws / "scenes" / name
    if name in named("scenes", only="workspace", workspace=workspace) and not overwrite:
        raise StudioError(f"the workspace has a scene {name!r} already; choose another name or overwrite it")
    data = spec.model_dump(exclude_none=True)
    data["name"] = name
    _spec(data, f"scene {name!r}")  # every number within the ranges a scene file may hold, before anything is written
    target.mkdir(parents=True, exist_ok=True)
    for ob in data.get("obstacles", []):
        if ob.get("mesh"):
            src = (Path(folder) / ob["mesh"]).resolve()
            dst = target / ob["mesh"]
            if src != dst.resolve():
                dst.parent.mkdir(parents=True, exist_ok=True)
                shutil.copyfile(src, dst)
    for o in data.get("objects", []):
        ref = o["object"]
        if is_path(ref) and not Path(ref).is_absolute():
            o["object"] = str((Path(folder) / ref).resolve())
    atomic_write_text(target / "scene.yaml", "# saved by the studio's scene editor (docs/scenes.md)\n"
                      + yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=110))
    return target / "scene.yaml"
