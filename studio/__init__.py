"""Handover Studio: plan polite, safe robot-to-human handovers (Lee & Jang, GC5 and H2G2)."""

from .config import GripperSpec, PlannerConfig, load_gripper, load_planner_config
from .errors import AnnotationError, ConfigError, MeshError, PathEscapeError, StudioError, UnknownNameError
from .grasps import GraspCandidates, compute_grasps
from .objects.model import ObjectModel, Part, list_objects, load_object

__version__ = "0.1.0"

_LAZY = {"load_robot": ("studio.robots", "load_robot"), "robot_names": ("studio.robots", "robot_names"),
         "Robot": ("studio.robots", "Robot"), "IKResult": ("studio.robots", "IKResult"),
         "load_scene": ("studio.world.scene", "load_scene"), "scene_names": ("studio.world.scene", "scene_names"),
         "can_reach": ("studio.world.reach", "can_reach"), "reachability_map": ("studio.world.reach", "reachability_map"),
         "plan_handover": ("studio.planner", "plan_handover"), "HandoverPlan": ("studio.planner", "HandoverPlan"),
         "load_plan": ("studio.planner.plan_json", "load_plan"), "write_plan": ("studio.planner.plan_json", "write_plan")}


def __getattr__(name):  # robots and scenes import pinocchio: load them on first use
    if name in _LAZY:
        import importlib

        mod, attr = _LAZY[name]
        return getattr(importlib.import_module(mod), attr)
    raise AttributeError(f"module 'studio' has no attribute {name!r}")

__all__ = ["GripperSpec", "PlannerConfig", "load_gripper", "load_planner_config", "AnnotationError",
           "ConfigError", "MeshError", "PathEscapeError", "StudioError", "UnknownNameError",
           "GraspCandidates", "compute_grasps", "ObjectModel", "Part", "list_objects", "load_object",
           *_LAZY]
