"""Scenes (``configs/scenes/*.yaml``; the format is ``studio.world.scene_spec``, documented in
``docs/scenes.md``): the table, obstacles, objects at rest, the robot at its base pose and the human
receiver, loaded into a ``Scene``.

From the human's position, facing, height and handedness follow the receiving hand, the shoulders
and a comfortable handover region: in front of the chest, around elbow height, within the person's
reach (anthropometric ratios of body height). ``Scene.handover_region`` is that box; what the robot
can reach of it is for ``studio.world.reach``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..config import read_yaml_mapping, validate_model
from ..errors import ConfigError, StudioError, UnknownNameError
from ..geometry import Box, make_T, rpy_to_matrix, transform_points
from ..objects.model import ObjectModel, load_object
from ..workspace import Workspace, configs_dir, inside, named
from .person import Human, make_human
from .scene_spec import HumanSpec, SceneObjectSpec, SceneSpec

if TYPE_CHECKING:
    from ..robots.model import Robot


@dataclass(frozen=True)
class SceneObject:
    """An object instance: its model and the pose of its mesh frame in the world (4, 4)."""

    name: str
    model: ObjectModel
    T_world_object: np.ndarray


@dataclass(frozen=True, eq=False)
class Scene:
    """A loaded scene. ``robot`` is placed at its base pose; ``table`` and ``obstacles`` are Boxes
    (mesh obstacles: ``mesh_obstacles`` name → (trimesh, T_world (4, 4)))."""

    name: str
    description: str
    robot: Robot
    table: Box | None
    obstacles: tuple
    mesh_obstacles: dict
    objects: tuple
    human: Human
    source: Path | None = None
    cache: dict = field(default_factory=dict, repr=False, compare=False)

    @property
    def handover_region(self) -> Box:
        return self.human.region

    @property
    def warnings(self) -> tuple[str, ...]:
        """What is wrong with the scene but does not stop a plan: the robot's own body (torso,
        pedestal: parts no arm moves, so no plan checks them) inside the table or an obstacle at
        home, by how much. Computed once per scene."""
        if "warnings" not in self.cache:
            self.cache["warnings"] = tuple(_body_overlaps(self))
        return self.cache["warnings"]

    def object(self, name: str) -> SceneObject:
        for o in self.objects:
            if o.name == name:
                return o
        raise UnknownNameError("scene object", name, [o.name for o in self.objects])

    def world_shapes(self, exclude: tuple[str, ...] = ()) -> list:
        """[(name, coal geometry, T_world (4, 4))] of the table, obstacles and objects."""
        import coal

        out = []
        if self.table is not None and "table" not in exclude:
            out.append(("table", coal.Box(*self.table.size), self.table.T))
        for b in self.obstacles:
            if b.name not in exclude:
                out.append((b.name, coal.Box(*b.size), b.T))
        for name, (mesh, T) in self.mesh_obstacles.items():
            if name not in exclude:
                out.append((name, _coal_bvh(mesh), T))
        for o in self.objects:
            if o.name not in exclude:
                out.append((o.name, object_bvh(o.model), o.T_world_object))
        return out

    def checker(self):
        """Robot self- and robot–world collision checks for this scene (built once)."""
        from ..robots.collision import CollisionChecker

        if "checker" not in self.cache:
            self.cache["checker"] = CollisionChecker(self.robot, self.world_shapes())
        return self.cache["checker"]


def object_bvh(model: ObjectModel):
    """The coal BVH (OBBRSS) of an object's mesh in its object frame, built once per model and kept
    on ``model.cache["coal_bvh"]``: what the robot's collision checks use for objects."""
    geo = model.cache.get("coal_bvh")
    if geo is None:
        geo = model.cache["coal_bvh"] = _coal_bvh(model.mesh)
    return geo


def _coal_bvh(mesh):
    import coal

    bvh = coal.BVHModelOBBRSS()
    bvh.beginModel(len(mesh.faces), len(mesh.vertices))
    V = coal.StdVec_Vec3s()
    for v in np.asarray(mesh.vertices, float):
        V.append(v)
    T = coal.StdVec_Triangle()
    for a, b, c in np.asarray(mesh.faces, int):
        T.append(coal.Triangle(int(a), int(b), int(c)))
    bvh.addSubModel(V, T)
    bvh.endModel()
    return bvh


def scenes_dir() -> Path:
    return configs_dir() / "scenes"


def scene_names(workspace: Workspace | None = None) -> list[str]:
    """The scenes of the built-in library and the workspace (``Workspace.named``)."""
    return list(named("scenes", workspace=workspace))


def load_scene(name_or_path="default", workspace: Workspace | None = None) -> Scene:
    """A scene by name (``configs/scenes/<name>.yaml``) or path. Raises ``StudioError`` subclasses
    for unknown keys, unknown robots or objects, and objects placed inside the table."""
    s = str(name_or_path)
    p = Path(s)
    if p.suffix in (".yaml", ".yml"):
        path = p
    else:
        entry = named("scenes", workspace=workspace).get(s)
        if entry is None:
            raise UnknownNameError("scene", s, scene_names(workspace))
        path = entry[1]
    raw = read_yaml_mapping(path, "scene")
    spec = validate_model(SceneSpec, raw, path,
                          f"valid keys: {', '.join(SceneSpec.model_fields)}; objects: "
                          f"{', '.join(SceneObjectSpec.model_fields)}; human: {', '.join(HumanSpec.model_fields)}")
    return build_scene(spec, path.parent, path, workspace)


def build_scene(spec: SceneSpec, folder: Path, source: Path | None = None, workspace: Workspace | None = None) -> Scene:
    from ..robots import load_robot, robot_names

    robot_ref = spec.robot.name
    if Path(robot_ref).suffix:  # a robot.yaml path: relative to the scene file's folder
        robot_ref = str(Path(robot_ref) if Path(robot_ref).is_absolute() else Path(folder) / robot_ref)
    elif robot_ref not in robot_names(workspace):
        raise UnknownNameError("robot", spec.robot.name, robot_names(workspace))
    robot = load_robot(robot_ref, workspace=workspace).with_base(spec.robot.base.matrix())
    table = None
    if spec.table is not None:
        t = spec.table
        R = rpy_to_matrix((0, 0, t.yaw))
        table = Box("table", np.array([t.center[0], t.center[1], t.height / 2]), R,
                    np.array([t.size[0], t.size[1], t.height]))
    obstacles, meshes = [], {}
    names = {"table"}
    for ob in spec.obstacles:
        if ob.name in names:
            raise ConfigError(f"scene {spec.name}: duplicate name {ob.name!r}")
        names.add(ob.name)
        T = ob.pose.matrix()
        if (ob.box is None) == (ob.mesh is None):
            raise ConfigError(f"scene {spec.name}: obstacle {ob.name!r} needs exactly one of 'box' or 'mesh'")
        if ob.box is not None:
            obstacles.append(Box(ob.name, T[:3, 3], T[:3, :3], np.asarray(ob.box, float)))
        elif ob.mesh is not None:  # (exactly one of the two, checked above)
            from ..objects.meshio import read_mesh_file

            mp = folder / ob.mesh
            if not inside(mp, folder):
                from ..errors import PathEscapeError

                raise PathEscapeError(f"scene {spec.name}: obstacle mesh {ob.mesh!r} is outside the scene's folder")
            from ..config import load_planner_config

            limits = load_planner_config().limits
            mesh, _ = read_mesh_file(mp, folder, max_faces=limits.max_faces, max_bytes=limits.max_file_bytes)
            meshes[ob.name] = (mesh, T)
    objects = []
    for os_ in spec.objects:
        ref = os_.object  # a library name, or a path relative to the scene file's folder
        obj = load_object(ref if Path(ref).is_absolute() or not is_path(ref) else Path(folder) / ref, workspace=workspace)
        name = os_.name or obj.name
        if name in names:
            raise ConfigError(f"scene {spec.name}: duplicate name {name!r} (give objects distinct 'name's)")
        names.add(name)
        if (os_.xy is None) == (os_.pose is None):
            raise ConfigError(f"scene {spec.name}: object {name!r} needs exactly one of 'xy' (resting on the "
                              "table) or 'pose'")
        if os_.xy is not None:
            if table is None:
                raise ConfigError(f"scene {spec.name}: object {name!r} is placed by 'xy' on the table, "
                                  "but the scene has no table; give a 'pose'")
            R = rpy_to_matrix((0, 0, os_.yaw))
            zmin = float((obj.mesh.vertices @ R.T)[:, 2].min())
            T = make_T(R, np.array([os_.xy[0], os_.xy[1], table.size[2] - zmin]))
        elif os_.pose is not None:  # (exactly one of the two, checked above)
            T = os_.pose.matrix()
        _check_placement(spec.name, name, obj, T, table)
        objects.append(SceneObject(name, obj, T))
    _check_overlaps(spec.name, objects, obstacles, meshes)
    human = make_human(spec.human)
    return Scene(spec.name, spec.description, robot, table, tuple(obstacles), meshes, tuple(objects), human, source)


def is_path(ref: str) -> bool:
    """Whether a scene's ``object`` (or robot) reference is a path (else a library or workspace name)."""
    return "/" in ref or "\\" in ref or Path(ref).suffix != ""


def _body_overlaps(scene: Scene) -> list[str]:
    """Messages for the robot's body parts (group 'body') that overlap the table or an obstacle with
    the arms at home (coal contacts; the depth where coal gives one)."""
    import coal

    robot = scene.robot
    poses = robot.link_poses(robot.home())
    req = coal.CollisionRequest()
    req.enable_contact = True
    world = scene.world_shapes(exclude=tuple(o.name for o in scene.objects))
    out = []
    for name, _, _, geom, group in robot.shapes:
        if group != "body":
            continue
        for wn, wg, Tw in world:
            res = coal.CollisionResult()
            if coal.collide(geom, _transform(poses[name]), wg, _transform(Tw), req, res):
                depth = max((abs(c.penetration_depth) for c in res.getContacts()), default=0.0)
                out.append(f"{robot.name}'s body part {name.split('/')[0]!r} is {depth * 1e3:.0f} mm inside the "
                           f"{wn!r} (body parts are not checked while planning: move the robot's base or the {wn})")
    return out


def _check_overlaps(scene: str, objects, obstacles, meshes) -> None:
    """Refuse objects whose surfaces cross each other's or a mesh obstacle's (coal collisions
    between their BVHs: the object's own mesh, not a box around it), or that reach more than 1 mm
    into a box obstacle (its vertices, analytically: an object may rest on a box)."""
    import coal

    shapes = [(o.name, object_bvh(o.model), o.T_world_object) for o in objects]
    mesh_shapes = [(n, _coal_bvh(m), T) for n, (m, T) in meshes.items()]  # (each BVH built once)
    req, res = coal.CollisionRequest(), coal.CollisionResult()

    def clash(ga, Ta, gb, Tb) -> bool:
        res.clear()
        return bool(coal.collide(ga, _transform(Ta), gb, _transform(Tb), req, res))

    for i, (na, ga, Ta) in enumerate(shapes):
        for nb, gb, Tb in shapes[i + 1:] + mesh_shapes:
            if clash(ga, Ta, gb, Tb):
                raise StudioError(f"scene {scene}: object {na!r} overlaps {nb!r} (their surfaces cross); move one "
                                  "of them: objects in a scene may not interpenetrate")
        v = transform_points(Ta, objects[i].model.mesh.vertices)
        for b in obstacles:
            depth = (b.size / 2 - np.abs((v - b.center) @ b.R)).min(axis=1).max()  # deepest vertex inside
            if depth > 1e-3:
                raise StudioError(f"scene {scene}: object {na!r} reaches {depth * 1e3:.0f} mm into the obstacle "
                                  f"{b.name!r}; move it (it may rest on the box, not sink into it)")


def _transform(T: np.ndarray):
    import coal

    return coal.Transform3s(np.asarray(T[:3, :3], float), np.asarray(T[:3, 3], float))


def _check_placement(scene: str, name: str, obj: ObjectModel, T: np.ndarray, table: Box | None) -> None:
    v = transform_points(T, obj.mesh.vertices)
    if v[:, 2].min() < -1e-3:
        raise StudioError(f"scene {scene}: object {name!r} reaches {-v[:, 2].min() * 1e3:.0f} mm below the floor")
    if table is None:
        return
    local = (v - table.center) @ table.R
    half = table.size / 2
    inside_xy = (np.abs(local[:, 0]) <= half[0]) & (np.abs(local[:, 1]) <= half[1])
    depth = half[2] - local[:, 2]  # below the top
    pen = np.where(inside_xy & (depth > 0) & (local[:, 2] >= -half[2]), depth, 0.0).max()
    if pen > 1e-3:
        top = table.center[2] + half[2]
        raise StudioError(f"scene {scene}: object {name!r} is {pen * 1e3:.0f} mm inside the table; its lowest "
                          f"point must be at or above the top (z = {top:.3f} m), e.g. place it with 'xy' "
                          "to rest it on the table")


def scene_with_robot(scene: Scene, robot) -> Scene:
    """The scene with another robot, placed where the scene puts its own (the scene's base pose,
    corrected by the difference between the two robots' own base poses in their robot.yaml)."""
    from dataclasses import replace

    if robot.name == scene.robot.name and np.allclose(robot.base, scene.robot.base):
        return scene
    base = scene.robot.base @ np.linalg.inv(scene.robot.spec.base.matrix()) @ robot.spec.base.matrix()
    return replace(scene, robot=robot.with_base(base), cache={})


def scene_with(scene: Scene, *, human_xy=None, human_facing_deg: float | None = None,
               object_name: str | None = None, object_model: ObjectModel | None = None,
               T_world_object=None) -> Scene:
    """The scene with the person moved (floor position (2,), facing yaw [deg]) and/or one object
    placed at ``T_world_object`` (4, 4): a scene object of that name is moved; another object
    (``object_model``) is added under ``object_name``, and scene objects overlapping it are removed.
    The studio's drag handles and the API's pose overrides go through here."""
    from dataclasses import replace

    h = scene.human
    if human_xy is not None or human_facing_deg is not None:
        xy = h.position[:2] if human_xy is None else np.asarray(human_xy, float).reshape(2)
        yaw = float(np.degrees(np.arctan2(h.facing[1], h.facing[0]))) if human_facing_deg is None else float(human_facing_deg)
        if not (np.all(np.isfinite(xy)) and np.isfinite(yaw)):
            raise StudioError("the person's position and facing must be finite numbers")
        h = make_human(HumanSpec(position=(float(xy[0]), float(xy[1])), facing=yaw, height=h.height,
                                 handedness=h.handedness))
    objects = scene.objects
    if T_world_object is not None:
        T = np.asarray(T_world_object, float)
        if T.shape != (4, 4) or not np.all(np.isfinite(T)) or abs(np.linalg.det(T[:3, :3]) - 1) > 1e-3:
            raise StudioError("T_world_object must be a finite 4x4 rigid transform (rotation with det 1)")
        if any(o.name == object_name for o in objects):
            objects = tuple(SceneObject(o.name, o.model, T) if o.name == object_name else o for o in objects)
        else:
            if object_model is None or object_name is None:
                raise StudioError(f"{object_name!r} is not in the scene; give its name and model to add it")
            objects = tuple(o for o in objects if not _overlap_xy(o, object_model, T)) + \
                (SceneObject(object_name, object_model, T),)
    return replace(scene, human=h, objects=objects, cache={})


def _overlap_xy(o: SceneObject, model: ObjectModel, T: np.ndarray, margin: float = 0.02) -> bool:
    from ..geometry import transform_points

    a = transform_points(T, model.mesh.vertices)
    b = transform_points(o.T_world_object, o.model.mesh.vertices)
    lo, hi = np.maximum(a.min(0), b.min(0)), np.minimum(a.max(0), b.max(0))
    return bool(np.all(hi[:2] > lo[:2] - margin))
