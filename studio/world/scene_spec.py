"""The ``configs/scenes/*.yaml`` format (documented in ``docs/scenes.md``), validated by pydantic.

``studio.world.scene`` builds a ``Scene`` from a ``SceneSpec``. Lengths in metres, angles in radians
except ``human.facing`` (degrees), poses as ``{xyz, rpy}`` (``studio.schema.PoseSpec``).
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field

from ..schema import F, Pos, PoseSpec, Strict


class RobotPlacement(Strict):
    name: str = "humanoid"
    base: PoseSpec = PoseSpec()


class TableSpec(Strict):
    center: tuple[F, F] = (0.55, 0.0)  # [m] of the top, on the floor plane
    size: tuple[Pos, Pos] = (0.5, 1.2)  # [m] top extents along its x and y
    height: Pos = 0.72  # [m] top above the floor
    yaw: F = 0.0  # [rad]


class ObstacleSpec(Strict):
    name: str = Field(min_length=1)
    box: tuple[Pos, Pos, Pos] | None = None  # [m] full extents
    mesh: str | None = None  # path relative to the scene file (never outside its folder)
    pose: PoseSpec = PoseSpec()


class SceneObjectSpec(Strict):
    name: str | None = None  # instance name; default the object's name
    object: str = Field(min_length=1)  # library name, or a path to an object.yaml / mesh
    xy: tuple[F, F] | None = None  # [m] on the table top: x, y; z follows from resting on it
    yaw: F = 0.0  # [rad]
    pose: PoseSpec | None = None  # or a full pose (the mesh frame in the world)


class HumanSpec(Strict):
    position: tuple[F, F] = (1.0, 0.0)  # [m] on the floor
    facing: F = 180.0  # [deg] yaw the person faces (180: towards -x)
    height: Annotated[float, Field(ge=1.0, le=2.2, allow_inf_nan=False)] = 1.75  # [m]
    handedness: Literal["right", "left"] = "right"


class SceneSpec(Strict):
    name: str = Field(min_length=1)
    description: str = ""
    robot: RobotPlacement = RobotPlacement()
    table: TableSpec | None = TableSpec()
    obstacles: list[ObstacleSpec] = []
    objects: list[SceneObjectSpec] = []
    human: HumanSpec = HumanSpec()

