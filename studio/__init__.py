"""Handover Studio: plan polite, safe robot-to-human handovers (Lee & Jang, GC5 and H2G2)."""

from .config import GripperSpec, PlannerConfig, load_gripper, load_planner_config
from .errors import (AnnotationError, ConfigError, MeshError, PathEscapeError, StudioError,
                     UnknownNameError)
from .grasps import GraspCandidates, compute_grasps
from .objects import ObjectModel, Part, list_objects, load_object

__version__ = "0.1.0"

__all__ = ["GripperSpec", "PlannerConfig", "load_gripper", "load_planner_config", "AnnotationError",
           "ConfigError", "MeshError", "PathEscapeError", "StudioError", "UnknownNameError",
           "GraspCandidates", "compute_grasps", "ObjectModel", "Part", "list_objects", "load_object"]
