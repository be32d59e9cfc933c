"""Request -> world, once: the robot where it stands, the scene, the person, the object where it
lies, the zones — the world the planner plans in.

``build_world(request)`` is what every entry point calls (the CLI, the job pool, batch, the library
call ``plan_handover``, the studio); the referee's replay rebuilds a plan's world with the same
steps (``scene_for``, ``with_robot``, ``with_person``, ``with_object``), by name only: a plan never
makes the studio open a file it names.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ..config import PlannerConfig, load_planner_config
from ..errors import UnknownNameError
from ..objects.model import ObjectModel, Part, load_object
from ..serving import progress
from ..workspace import Workspace
from .placement import default_pose, on_table
from .request import PlanRequest
from .scene import Scene, load_scene, scene_names, scene_with, scene_with_robot
from .zones import Zone

if TYPE_CHECKING:
    from ..robots import Robot


@dataclass(frozen=True)
class World:
    """What the planner plans in. scene: with the robot at its base, the person, and the object
    under ``object_name`` at ``T_world_object`` (4, 4); model: the object; zones: the receiver
    zones (object frame); config: the planner config; request: what was asked."""

    request: PlanRequest
    scene: Scene
    object_name: str
    model: ObjectModel
    T_world_object: np.ndarray
    zones: tuple[Part, ...]
    config: PlannerConfig

    @property
    def robot(self) -> Robot:
        return self.scene.robot


def planner_config(request: PlanRequest, config: PlannerConfig | None = None) -> PlannerConfig:
    """The planner config (``config`` or the effective default) with the request's overrides."""
    config = config or load_planner_config()
    if not request.config:
        return config
    from ..config import validate_model

    data = config.model_dump()
    for section, values in request.config.items():
        if section not in data or not isinstance(data[section], dict) or not isinstance(values, dict):
            raise UnknownNameError("planner config section", str(section),
                                   [k for k, v in data.items() if isinstance(v, dict)])
        data[section] = {**data[section], **values}
    return validate_model(PlannerConfig, data, "the plan request's config")


def scene_for(request: PlanRequest, scene: Scene | None = None, *, names_only: bool = False,
              workspace: Workspace | None = None) -> Scene:
    """The request's scene: ``scene`` when given (an in-memory one), else loaded by name or path
    (``names_only``: by a name of the library or workspace only)."""
    if scene is not None:
        return scene
    if names_only and request.scene not in scene_names(workspace):
        raise UnknownNameError("scene", request.scene, scene_names(workspace))
    return load_scene(request.scene or "default", workspace)


def with_robot(sc: Scene, robot: Robot | str | None, *, names_only: bool = False,
               workspace: Workspace | None = None) -> Scene:
    """The scene with ``robot`` (a Robot, or a name or robot.yaml) where the scene puts its robot;
    None: the scene's own."""
    if robot is None:
        return sc
    if isinstance(robot, str):
        from ..robots import load_named_robot, load_robot

        robot = load_named_robot(robot, workspace) if names_only else load_robot(robot, workspace)
    return scene_with_robot(sc, robot)


def with_person(sc: Scene, xy: Sequence[float] | None, facing_deg: float | None) -> Scene:
    """The scene with the person moved (floor position (2,), facing [deg]); both None: as it is."""
    if xy is None and facing_deg is None:
        return sc
    return scene_with(sc, human_xy=xy, human_facing_deg=facing_deg)


def with_object(sc: Scene, ref: str | ObjectModel, config: PlannerConfig, *, model: ObjectModel | None = None,
                T_world_object: Any = None, at: Sequence[float] | None = None,
                name: str | None = None, workspace: Workspace | None = None) -> tuple[Scene, str, ObjectModel, np.ndarray]:
    """(scene, name, model, T_world_object (4, 4)) with the object placed.

    ``ref`` a scene object's name keeps its model (and its pose, unless one is given); another
    object (``model``, else ``load_object(ref)``) is added under ``name`` (default its model's
    name) at the pose given, at the spot ``at`` (x, y[, yaw]) on the table, or at the default spot
    — then, when a scene object has that name, as ``<name>_planned``. Scene objects it would
    overlap are removed (``scene.scene_with``)."""
    in_scene = model is None and isinstance(ref, str) and any(o.name == ref for o in sc.objects)
    placed = T_world_object is not None or at is not None
    if in_scene:
        so = sc.object(str(ref))
        if not placed:
            return sc, so.name, so.model, so.T_world_object
        model, name = so.model, so.name
    else:
        model = model or load_object(ref, config=config, workspace=workspace)
        name = name or model.name
    if placed:
        T = T_world_object if T_world_object is not None else on_table(sc, model, *(at or ()))
        sc = scene_with(sc, object_name=name, object_model=model, T_world_object=T)
        so = sc.object(name)  # (a scene object of that name keeps its model: the scene's)
        return sc, so.name, so.model, so.T_world_object
    if any(o.name == name for o in sc.objects):
        name = f"{name}_planned"
    progress.stage("resting pose on the table")
    T = default_pose(sc, model, config)
    return scene_with(sc, object_name=name, object_model=model, T_world_object=T), name, model, T


def zone_parts(zones: Sequence[dict] | None) -> tuple[Part, ...]:
    """Zone dicts (``Zone.to_dict``) as the receiver parts GC5 reads."""
    return tuple(Zone.from_dict(z).as_part() for z in zones or ())


def build_world(request: PlanRequest, *, config: PlannerConfig | None = None, scene: Scene | None = None,
                robot: Robot | None = None, model: ObjectModel | None = None,
                resolve: Callable[[str], str] | None = None, stored_zones: Callable[[str], list[Zone]] | None = None,
                parts: Sequence[Part] | None = None, workspace: Workspace | None = None) -> World:
    """The world of ``request``. In-memory stand-ins for the library API: ``scene`` (a Scene),
    ``robot`` (a Robot), ``model`` (an ObjectModel), ``parts`` (zones as Parts). A data folder
    gives ``resolve`` (an upload's name -> its object.yaml) and ``stored_zones`` (the object's
    zones, used when the request gives none); ``workspace`` where names are looked up (default: the
    environment's)."""
    config = planner_config(request, config)
    sc = with_robot(scene_for(request, scene, workspace=workspace), robot if robot is not None else request.robot,
                    workspace=workspace)
    sc = with_person(sc, request.human_xy, request.human_facing_deg)
    ref = request.object if resolve is None else resolve(request.object)
    in_scene = model is None and any(o.name == request.object for o in sc.objects)
    T = None if request.T_world_object is None else np.asarray(request.T_world_object, float)
    sc, name, obj, T_obj = with_object(sc, request.object if in_scene else ref, config, model=model,
                                       T_world_object=T, at=request.at, workspace=workspace)
    if parts is not None:
        zones = tuple(parts)
    elif request.zones is not None:
        zones = zone_parts(request.zones)
    else:
        zones = tuple(z.as_part() for z in (stored_zones(request.object) if stored_zones else ()))
    return World(request, sc, name, obj, T_obj, zones, config)
