"""Robot collision shapes: robot.yaml primitives as coal geometry, the gripper's boxes, poses as SE3.

Shared by the robot builders (``build``), the collision checker and the studio's drawing.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin

from ..config import GripperSpec, load_gripper
from ..errors import ConfigError, PathEscapeError
from ..workspace import Workspace, inside
from .spec import ShapeSpec


def se3(T) -> pin.SE3:
    """A pose (4, 4) as pinocchio's SE3."""
    T = np.asarray(T, float)
    return pin.SE3(T[:3, :3].copy(), T[:3, 3].copy())


def frame_with_z(z: np.ndarray) -> np.ndarray:
    """A rotation (3, 3) whose z column is the unit vector z (capsules lie along their z)."""
    from ..geometry import any_perpendicular

    x = any_perpendicular(z[None])[0]
    return np.column_stack([x, np.cross(z, x), z])


def coal_shape(s: ShapeSpec):
    """The coal geometry of a robot.yaml collision primitive."""
    import coal

    if s.shape == "box":
        return coal.Box(*s.size)
    if s.shape == "sphere":
        return coal.Sphere(s.radius)
    if s.shape == "capsule":
        return coal.Capsule(s.radius, s.length)
    return coal.Cylinder(s.radius, s.length)


def gripper_shapes(g: GripperSpec, opening: float | None = None) -> list[tuple[str, np.ndarray, tuple]]:
    """The gripper's boxes in the TCP frame: (name, pose (4, 4), full size (3,)); open at ``opening``
    (default: fully open)."""
    c, size = g.boxes(g.max_opening if opening is None else opening)
    out = []
    for name, ci, si in zip(("finger_a", "finger_b", "palm"), c, size):
        T = np.eye(4)
        T[:3, 3] = ci
        out.append((name, T, tuple(float(v) for v in si)))
    return out


def gripper_spec(name_or_path: str, folder: Path, workspace: Workspace | None = None) -> GripperSpec:
    """An arm's gripper: a name (the library's or the workspace's), or a YAML path relative to the
    robot.yaml's folder and inside it."""
    if Path(name_or_path).suffix.lower() not in (".yaml", ".yml"):
        return load_gripper(name_or_path, workspace)
    p = Path(name_or_path)
    p = p if p.is_absolute() else Path(folder) / p
    if not inside(p, folder):
        raise PathEscapeError(f"gripper {name_or_path!r} lies outside the robot's folder {folder}")
    if not p.is_file():
        raise ConfigError(f"gripper file not found: {p} (a path is relative to the robot.yaml's folder)")
    return load_gripper(p, workspace)


def add_gripper(shapes, model, arm: str, g: GripperSpec):
    import coal

    f = model.frames[model.getFrameId(f"tcp_{arm}")]
    for name, T, size in gripper_shapes(g):
        shapes.append((f"{arm}/gripper/{name}", f.parentJoint, f.placement * se3(T), coal.Box(*size), arm))
