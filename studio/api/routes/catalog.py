"""What plans are made with, read-only: the robots (arms, joints, limits, home, TCP, gripper) and
the scenes (table, obstacles, objects, receiver), by name."""

from __future__ import annotations

from fastapi import APIRouter

from ...report import robot_document, scene_document
from ...robots import load_robot, robot_names
from ...scene import load_scene, scene_names
from ..documents import RobotOut, SceneOut
from ..problems import responses
from . import require_known

router = APIRouter()


@router.get("/robots", tags=["robots"], responses=responses(500))
def list_robots() -> list[str]:
    return robot_names()


@router.get("/scenes", tags=["scenes"], responses=responses(500))
def list_scenes() -> list[str]:
    return scene_names()


@router.get("/robots/{name}", tags=["robots"], responses=responses(404, 422, 500))
def get_robot(name: str) -> RobotOut:
    """Arms, joints, limits, home pose, TCP and gripper of a robot (by name only: no robot files)."""
    return RobotOut(**robot_document(load_robot(require_known("robot", name, robot_names()))))


@router.get("/scenes/{name}", tags=["scenes"], responses=responses(404, 422, 500))
def get_scene(name: str) -> SceneOut:
    """Table, obstacles, objects and the receiver of a scene (by name only: no scene files)."""
    return SceneOut(**scene_document(load_scene(require_known("scene", name, scene_names()))))
