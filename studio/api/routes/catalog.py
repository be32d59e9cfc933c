"""What plans are made with: the robots (arms, joints, limits, home, TCP, gripper) and the scenes
(table, obstacles, objects, receiver), by name; robots and scenes uploaded as a zip into the
workspace (``studio.serving.bundles``), and deleted from it."""

from __future__ import annotations

from typing import Annotated, Optional

from fastapi import APIRouter, File, Form, Response, UploadFile

from ...grasps.document import robot_document, scene_document
from ...objects.meshio import parse_slot
from ...robots import load_robot, robot_names
from ...serving import bundles
from ...world.scene import load_scene, scene_names
from ..deps import MULTIPART, StoreDep
from ..documents import RobotOut, RobotUploadOut, SceneOut, SceneUploadOut
from ..problems import responses
from . import PREFIX, require_known

router = APIRouter()
UPLOAD_ERRORS = responses(409, 413, 415, 422, 500, 503)


@router.get("/robots", tags=["robots"], responses=responses(500))
def list_robots(store: StoreDep) -> list[str]:
    """The built-in robots and the workspace's, by name (a workspace robot shadows a built-in one)."""
    return robot_names(store.workspace)


@router.get("/scenes", tags=["scenes"], responses=responses(500))
def list_scenes(store: StoreDep) -> list[str]:
    """The built-in scenes and the workspace's, by name."""
    return scene_names(store.workspace)


@router.get("/robots/{name}", tags=["robots"], responses=responses(404, 422, 500))
def get_robot(name: str, store: StoreDep) -> RobotOut:
    """Arms, joints, limits, home pose, TCP and gripper of a robot (by name only: no robot files)."""
    ws = store.workspace
    return RobotOut(**robot_document(load_robot(require_known("robot", name, robot_names(ws)), ws)))


@router.get("/scenes/{name}", tags=["scenes"], responses=responses(404, 422, 500))
def get_scene(name: str, store: StoreDep) -> SceneOut:
    """Table, obstacles, objects and the receiver of a scene (by name only: no scene files)."""
    ws = store.workspace
    return SceneOut(**scene_document(load_scene(require_known("scene", name, scene_names(ws)), ws)))


@router.post("/robots", tags=["robots"], status_code=201, dependencies=MULTIPART, responses=UPLOAD_ERRORS)
def upload_robot(store: StoreDep,
                 archive: Annotated[UploadFile, File(description="a zip of the robot's folder: robot.yaml, URDF, meshes")],
                 name: Annotated[Optional[str], Form(max_length=64)] = None) -> RobotUploadOut:
    """Add a robot to the workspace from a zip of its folder (robot.yaml with its URDF, SRDF and
    meshes, as ``hstudio robot init`` writes it). The zip is checked before anything is inflated,
    every member and every path the robot.yaml names must stay inside it, meshes are parsed under
    the face cap, and the robot must load; only then is it kept, under ``name`` (default: its
    robot.yaml's)."""
    with parse_slot():  # (the body waits its turn spooled to disk, not in memory)
        b = bundles.unpack(archive.file.read(), archive.filename or "upload", "robots", name, store.config, store.workspace)
    return RobotUploadOut(robot=RobotOut(**robot_document(load_robot(b.name, store.workspace))), files=list(b.kept),
                          skipped=list(b.skipped), links={"self": f"{PREFIX}/robots/{b.name}"})


@router.post("/scenes", tags=["scenes"], status_code=201, dependencies=MULTIPART, responses=UPLOAD_ERRORS)
def upload_scene(store: StoreDep,
                 archive: Annotated[UploadFile, File(description="a zip of scene.yaml and its meshes, or the bare scene YAML")],
                 name: Annotated[Optional[str], Form(max_length=64)] = None) -> SceneUploadOut:
    """Add a scene to the workspace: a zip of its scene file (``scene.yaml``, or the only ``.yaml`` at
    the zip's top) with the meshes of its obstacles, or the bare YAML. Checked as robots are; the
    scene must load (robot, objects, placements, overlaps) before it is kept under ``name``
    (default: its file's ``name:``)."""
    with parse_slot():  # (the body waits its turn spooled to disk, not in memory)
        b = bundles.unpack(archive.file.read(), archive.filename or "upload", "scenes", name, store.config, store.workspace)
    return SceneUploadOut(scene=SceneOut(**scene_document(load_scene(b.name, store.workspace))), files=list(b.kept),
                          skipped=list(b.skipped), links={"self": f"{PREFIX}/scenes/{b.name}"})


@router.delete("/robots/{name}", tags=["robots"], status_code=204, responses=responses(404, 409, 500))
def delete_robot(name: str, store: StoreDep) -> Response:
    """Remove a robot from the workspace (built-in robots cannot be removed; 409 naming the plan jobs
    while queued or running ones need it)."""
    store.delete_bundle("robots", name)
    return Response(status_code=204)


@router.delete("/scenes/{name}", tags=["scenes"], status_code=204, responses=responses(404, 409, 500))
def delete_scene(name: str, store: StoreDep) -> Response:
    """Remove a scene from the workspace (built-in scenes cannot be removed; 409 naming the plan jobs
    while queued or running ones need it)."""
    store.delete_bundle("scenes", name)
    return Response(status_code=204)
