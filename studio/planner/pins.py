"""What a plan pins about the object and the grippers it was made with: content hashes of them as
loaded (``PlanDoc.object.sha256``, ``RobotDoc.grippers``), which the referee checks against the
object and grippers the plan names here (``planner.plan_checks``)."""

from __future__ import annotations

import json
from typing import TYPE_CHECKING

import numpy as np

from .plan_json import GripperPin

if TYPE_CHECKING:
    from ..config import GripperSpec
    from ..objects.model import ObjectModel
    from ..robots.model import Robot


def object_sha256(model: ObjectModel) -> str:
    """The sha256 (hex) of what a plan depends on in an object, as loaded: its mesh (vertices [m]
    and faces), mass, axes, etiquette and parts — not its name or where its files are (a plan
    relabelled to another object, or made with another object of that name, is told apart)."""
    import hashlib

    h = hashlib.sha256()
    for a in (model.mesh.vertices, model.up, model.front, [model.mass]):
        h.update(np.ascontiguousarray(np.round(np.asarray(a, float), 9)).tobytes())
    h.update(np.ascontiguousarray(np.asarray(model.mesh.faces, np.int64)).tobytes())
    h.update(json.dumps([bool(model.keep_upright), model.face_receiver]).encode())
    for p in model.parts:
        h.update(json.dumps([p.name, p.role]).encode())
        h.update(np.round(np.concatenate([p.center, p.size, np.ravel(p.R)]).astype(float), 9).tobytes())
    return h.hexdigest()


def gripper_sha256(gripper: GripperSpec) -> str:
    """The sha256 (hex) of a gripper as read (the same bytes ``robots.build.content_sha256`` hashes)."""
    import hashlib

    return hashlib.sha256(gripper.model_dump_json().encode()).hexdigest()


def gripper_pins(robot: Robot) -> dict[str, GripperPin]:
    """Each arm's gripper pin (``RobotDoc.grippers``)."""
    return {a: GripperPin(name=robot.arm_info(a).gripper.name, sha256=gripper_sha256(robot.arm_info(a).gripper))
            for a in robot.arms}
