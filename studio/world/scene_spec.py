"""The ``configs/scenes/*.yaml`` format (documented in ``docs/scenes.md``), validated by pydantic.

``studio.world.scene`` builds a ``Scene`` from a ``SceneSpec``. Lengths in metres, angles in radians
except ``human.facing`` (degrees), poses as ``{xyz, rpy}`` (``studio.schema.PoseSpec``). Every number is
bounded by ``studio.schema``'s ranges (what the planner accepts), so a scene file that loads can be planned in.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field

from ..schema import MAX_LIST, Angle, Degrees, Extent, PoseSpec, Size3, Strict, WorldCoord


class RobotPlacement(Strict):
    name: str = "humanoid"
    base: PoseSpec = PoseSpec()


class TableSpec(Strict):
    center: tuple[WorldCoord, WorldCoord] = (0.55, 0.0)  # [m] of the top, on the floor plane
    size: tuple[Extent, Extent] = (0.5, 1.2)  # [m] top extents along its x and y
    height: Extent = 0.72  # [m] top above the floor
    yaw: Angle = 0.0  # [rad]


class ObstacleSpec(Strict):
    name: str = Field(min_length=1)
    box: Size3 | None = None  # [m] full extents
    mesh: str | None = None  # path relative to the scene file (never outside its folder)
    pose: PoseSpec = PoseSpec()


class SceneObjectSpec(Strict):
    name: str | None = None  # instance name; default the object's name
    object: str = Field(min_length=1)  # library name, or a path to an object.yaml / mesh
    xy: tuple[WorldCoord, WorldCoord] | None = None  # [m] on the table top: x, y; z follows from resting on it
    yaw: Angle = 0.0  # [rad]
    pose: PoseSpec | None = None  # or a full pose (the mesh frame in the world)


class HumanSpec(Strict):
    position: tuple[WorldCoord, WorldCoord] = (1.0, 0.0)  # [m] on the floor
    facing: Degrees = 180.0  # [deg] yaw the person faces (180: towards -x)
    height: Annotated[float, Field(ge=1.0, le=2.2, allow_inf_nan=False)] = 1.75  # [m]
    handedness: Literal["right", "left"] = "right"


class SceneSpec(Strict):
    name: str = Field(min_length=1)
    description: str = ""
    robot: RobotPlacement = RobotPlacement()
    table: TableSpec | None = TableSpec()
    obstacles: list[ObstacleSpec] = Field([], max_length=MAX_LIST)
    objects: list[SceneObjectSpec] = Field([], max_length=MAX_LIST)
    human: HumanSpec = HumanSpec()

