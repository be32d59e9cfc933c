"""Which grasps an arm can use on an object where it lies: the one policy of the planner and the
studio's *Compute grasps*.

Candidates are computed for the arm's own gripper with the table plane under the object at its
actual pose (or none, mid-air), cached on the object per (gripper, plane, config, seed); GC5 is
scored with the first (most polite) presentation orientation toward the person.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..config import PlannerConfig, load_planner_config
from ..gc5 import ScoredGrasps, score_grasps
from ..geometry import unit
from ..grasps import GraspCandidates, compute_grasps, support_plane_at_rest
from ..serving import progress
from .presentation import orientations

if TYPE_CHECKING:
    from collections.abc import Iterable
    from typing import Any

    from ..budget import Budget
    from ..config import GripperSpec
    from ..objects.model import ObjectModel
    from ..robots.model import Robot
    from ..world.scene import Scene
    from .presentation import Presentation


@dataclass(frozen=True)
class ArmGrasps:
    """arm; candidates for its gripper; scored: GC5 at the first presentation orientation toward
    the person (``orientation``, its label)."""

    arm: str
    candidates: GraspCandidates
    scored: ScoredGrasps
    orientation: str


def table_plane(scene: Scene, obj: ObjectModel, T_world_object: np.ndarray) -> tuple[np.ndarray, float] | None:
    """The scene's table top in the object frame as (normal (3,), offset), or None without a table."""
    if scene.table is None:
        return None
    table_top = scene.table.center[2] + scene.table.size[2] / 2
    return support_plane_at_rest(obj, T_world_object, table_top)


def cached_grasps(obj: ObjectModel, gripper: GripperSpec, plane: tuple[np.ndarray, float] | None, config: PlannerConfig,
                  seed: int, timing: dict | None = None, budget: Budget | None = None) -> GraspCandidates:
    """Candidates of ``obj`` for ``gripper`` on the support ``plane`` (None: mid-air), computed once
    per object, gripper, plane, config and seed (``obj.cache``); the time spent goes to
    ``timing['grasps']``. ``budget``: see ``compute_grasps`` (its own by default)."""
    key_plane = None if plane is None else (tuple(np.round(plane[0], 9)), round(float(plane[1]), 9))
    key = ("plan_grasps", gripper, key_plane, config, seed)
    if key not in obj.cache:
        progress.stage(f"grasp candidates ({getattr(gripper, 'name', gripper)})")
        t0 = time.perf_counter()
        obj.cache[key] = compute_grasps(obj, gripper, config=config, support=plane, seed=seed, budget=budget)
        if timing is not None:
            timing["grasps"] = timing.get("grasps", 0.0) + time.perf_counter() - t0
    return obj.cache[key]


def toward_person(scene: Scene) -> np.ndarray:
    """(3,) the horizontal world direction from the handover region to the person."""
    h = scene.human
    return unit(np.array([*(h.position[:2] - h.region.center[:2]), 0.0]))


def arms_by_distance(robot: Robot, p_world: np.ndarray) -> list[str]:
    """The robot's arms, the one whose shoulder is nearest ``p_world`` first (the planner's order)."""
    return sorted(robot.arms, key=lambda a: np.linalg.norm(robot.reach_sphere(a)[0] - p_world))


def default_arm(scene: Scene, object_name: str) -> str:
    """The arm the planner tries first for the scene's object: the nearest."""
    return arms_by_distance(scene.robot, scene.object(object_name).T_world_object[:3, 3])[0]


def arm_grasps(scene: Scene, object_name: str, arm: str, *, zones: Iterable = (), config: PlannerConfig | None = None,
               seed: int = 0, weights: Any = None) -> ArmGrasps:
    """The grasps ``arm`` can use on the scene's object where it lies, scored with GC5 at the first
    presentation orientation (zones: ``ObjectPart``s the robot must leave free)."""
    config = config or load_planner_config()
    so = scene.object(object_name)
    gripper = scene.robot.arm_info(arm).gripper
    cands = cached_grasps(so.model, gripper, table_plane(scene, so.model, so.T_world_object), config, seed)
    scored, ori = first_presentation_scores(scene, so.model, cands, zones=zones, config=config, weights=weights)
    return ArmGrasps(arm, cands, scored, ori.label)


def first_presentation_scores(scene: Scene, model: ObjectModel, cands: GraspCandidates, *, zones: Iterable = (),
                              config: PlannerConfig | None = None, weights: Any = None
                              ) -> tuple[ScoredGrasps, Presentation]:
    """(ScoredGrasps, the orientation): ``cands`` of ``model`` scored with GC5 at the first
    presentation orientation toward the scene's person (``arm_grasps``; the studio rescoring the
    same candidates against an annotation being edited)."""
    ori = orientations(model, toward_person(scene))[0]
    return score_grasps(model, cands, direction=ori.direction_obj, up=ori.up_obj, zones=list(zones),
                        config=config or load_planner_config(), weights=weights), ori
