"""What one browser plans, without drawing it: the scene and its robot, the object and where it
lies, where the person stands. The planner's view of it (``planning_scene``) is built the way the
plan jobs build theirs from a request, so the grasps the studio shows and the plan it asks for
start from the same scene."""

from __future__ import annotations

import re
from collections.abc import Callable

import numpy as np

from ..objects.model import ObjectModel
from ..serving.store import DataStore
from ..world.person import Human
from ..world.scene import Scene, SceneObject, scene_with, scene_with_robot
from ..world.zones import Zone
from .context import fresh_name


class Stage:
    """The session's model. ``T_obj`` (4, 4) is T_world_object of the planned object; ``human_xy``
    (2,) and ``human_facing`` [deg] override the scene's person when set (None: the scene's)."""

    def __init__(self, store: DataStore, scenes: Callable[[str], Scene], object_name: str):
        self.store, self._scenes = store, scenes
        self.scene_name = "default"
        self.base_scene: Scene = scenes(self.scene_name)
        self.edited = False  # the scene was edited here and not saved
        self.human_xy: list[float] | None = None
        self.human_facing: float | None = None
        self.set_object(object_name)

    @property
    def robot(self):
        return self.base_scene.robot

    # ---- changes ------------------------------------------------------------------------------
    def set_scene(self, name: str) -> None:
        self.base_scene = self._scenes(name)  # first: a scene that does not load changes nothing
        self.scene_name = name
        self.edited = False

    def edit(self, spec, folder) -> None:
        """The scene as ``spec`` (a SceneSpec, paths relative to ``folder``) has it — built and
        checked as a file would be (a StudioError changes nothing) — with the robot on the stage and
        the object where it now lies. Plans need it saved first (``edited``)."""
        from ..world.scene import build_scene

        scene = build_scene(spec, folder, self.base_scene.source, self.store.workspace)
        if scene.robot.name != self.robot.name:
            scene = scene_with_robot(scene, self.robot)
        self.base_scene, self.edited = scene, True
        self.set_object(self.object_name)

    def set_robot(self, robot) -> None:
        """Put ``robot`` where the scene puts its own."""
        self.base_scene = scene_with_robot(self._scenes(self.scene_name), robot)

    def set_object(self, name: str) -> None:
        """Load ``name``; it lies where the scene has it, else at the scene's default spot."""
        from ..world.placement import default_pose

        self.obj: ObjectModel = self.store.load(name)
        self.object_name = name
        self.in_scene = any(o.name == name for o in self.base_scene.objects)
        self.T_obj: np.ndarray = (self.base_scene.object(name).T_world_object if self.in_scene
                                  else default_pose(self.base_scene, self.obj))

    def move_object(self, T_world_object: np.ndarray) -> None:
        self.T_obj = np.asarray(T_world_object, float)

    def move_human(self, xy, facing_deg: float) -> None:
        self.human_xy, self.human_facing = [float(v) for v in xy], float(facing_deg)

    # ---- views --------------------------------------------------------------------------------
    @property
    def planned_name(self) -> str:
        """The object's name in the planning scene (a library object added to it goes by its model's)."""
        return self.object_name if self.in_scene else self.obj.name

    def planning_scene(self) -> Scene:
        """The scene as the planner gets it: the person moved, the object at ``T_obj`` (scene
        objects it would overlap removed), by the world builder's steps, as a plan job's world is built."""
        from ..world.builder import with_object, with_person

        sc = with_person(self.base_scene, self.human_xy, self.human_facing)
        return with_object(sc, self.object_name if self.in_scene else self.obj.name, self.store.config,
                           model=None if self.in_scene else self.obj, T_world_object=self.T_obj)[0]

    def human(self) -> Human:
        return scene_with(self.base_scene, human_xy=self.human_xy, human_facing_deg=self.human_facing).human

    def neighbours(self) -> list[SceneObject]:
        """The scene objects that stay next to the planned one."""
        return [o for o in self.planning_scene().objects if o.name != self.planned_name]

    def set_aside(self) -> list[str]:
        """The scene objects the planned one displaced: they overlap where it lies, so the planning
        scene leaves them out (said to the user, never silent)."""
        kept = {o.name for o in self.planning_scene().objects}
        return [o.name for o in self.base_scene.objects if o.name not in kept and o.name != self.planned_name]

    def plan_request(self, mode: str, zones: list[Zone]) -> dict:
        """The plan job's request (what the REST API takes too)."""
        return {"object": self.object_name, "robot": self.robot.name, "scene": self.scene_name,
                "mode": mode, "seed": 0, "human_zones": [z.to_dict() for z in zones],
                "T_world_object": self.T_obj.tolist(),
                "human": None if self.human_xy is None else {"xy": self.human_xy, "facing_deg": self.human_facing}}

    def unique_name(self, filename: str) -> str:
        """A free object name made from an uploaded file's name."""
        base = re.sub(r"[^a-z0-9_-]", "_", filename.rsplit(".", 1)[0].lower())[:50].strip("_-") or "upload"
        if not base[0].isalnum():
            base = "u" + base
        return fresh_name(base, set(self.store.object_names()), "_")
