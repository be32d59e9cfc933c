"""The API's shared pydantic pieces: the number types, the request bodies (``ZoneIn``,
``GraspRequest``, ``PlanRequest``), and the small responses (``Health``, ``ObjectSummary``,
``ZonesOut``, ``JobOut``, ``PlanSchema``).

Every model derives from ``studio.schema.Strict`` (unknown keys and NaN refused). Request bodies add
strict types: ``true`` is no integer and ``"3"`` no number. Vectors are lists here, not
``studio.schema.Vec3``'s tuples: FastAPI validates bodies from parsed JSON, where strict mode refuses
a list for a tuple. The plan inside a job is ``studio.planner.plan_json.PlanDoc`` itself.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal, Optional, Union

from pydantic import ConfigDict, Field, field_validator

from ..planner.plan_json import PlanDoc
from ..schema import Angle, Coord, Degrees, Extent, F, Strict, WorldCoord
from ..serving.jobs import JobState, JobStatus
from ..world.zones import Zone

Vec3 = Annotated[list[F], Field(min_length=3, max_length=3)]
Mat3 = Annotated[list[Vec3], Field(min_length=3, max_length=3)]
Mat4 = Annotated[list[Annotated[list[F], Field(min_length=4, max_length=4)]], Field(min_length=4, max_length=4)]
Label = Annotated[str, Field(min_length=1, max_length=64)]  # a name in a request (checked where it is used)
# Extent, Coord, Angle, WorldCoord, Degrees: studio.schema's ranges, the ones every stored file is held to
Weight = Annotated[float, Field(ge=0, le=1000, allow_inf_nan=False)]


class Body(Strict):
    """A request body: Strict, and no type coercion."""

    model_config = ConfigDict(strict=True)


# ---- request bodies ---------------------------------------------------------------------------
class ZoneIn(Body):
    """A human grasp zone in the object frame [m]: a box (size) or a sphere (radius)."""

    name: Label
    shape: Literal["box", "sphere"] = "box"
    center: Annotated[list[Coord], Field(min_length=3, max_length=3)]
    size: Optional[Annotated[list[Extent], Field(min_length=3, max_length=3)]] = None
    radius: Optional[Extent] = None
    rpy: Annotated[list[Angle], Field(min_length=3, max_length=3)] = [0.0, 0.0, 0.0]

    def zone(self) -> Zone:
        return Zone.from_dict(self.model_dump(exclude_none=True))


Zones = Annotated[list[ZoneIn], Field(max_length=64)]


class ZonesIn(Body):
    zones: Zones


class Weights(Body):
    shape: Weight = 1.0
    collision: Weight = 1.0
    functionality: Weight = 1.0
    safety: Weight = 1.0
    manners: Weight = 1.0


class GraspRequest(Body):
    object: Label
    gripper: Optional[Label] = None
    weights: Optional[Weights] = None
    mid_air: bool = False
    top: Optional[Annotated[int, Field(ge=1, le=100_000)]] = None
    include_infeasible: bool = True
    human_zones: Optional[Zones] = None


class HumanPose(Body):
    xy: Optional[Annotated[list[WorldCoord], Field(min_length=2, max_length=2)]] = None
    facing_deg: Optional[Degrees] = None


class PlanRequest(Body):
    object: Label
    robot: Optional[Label] = None
    scene: Label = "default"
    mode: Literal["auto", "direct", "h2g2"] = "auto"
    human_zones: Optional[Zones] = None
    seed: Annotated[int, Field(ge=0, le=2**31 - 1)] = 0
    T_world_object: Optional[Mat4] = Field(
        None, description="where the object is (4x4, metres); default: its scene pose or the default spot")
    human: Optional[HumanPose] = Field(None, description="move the receiver (default: the scene's)")

    @field_validator("T_world_object")
    @classmethod
    def _a_pose(cls, T):
        """A rigid pose within the studio's limits (``geometry.pose_problem``: the tolerance the
        planner's IK holds a pose to), refused at submit, not in the job."""
        from ..geometry import pose_problem

        why = "" if T is None else pose_problem(T)
        if why:
            raise ValueError(f"it must be a rigid transform within limits: {why}")
        return T

    def job_request(self) -> dict:
        """The request as a plan job stores it (``studio.serving.jobs.plan_request`` reads it): zones as dicts."""
        body = self.model_dump()
        if self.human_zones is not None:
            body["human_zones"] = [z.zone().to_dict() for z in self.human_zones]
        return body


# ---- responses --------------------------------------------------------------------------------
class Health(Strict):
    status: str
    version: str
    jobs_pending: int
    workers: int


class ObjectSummary(Strict):
    name: str
    source: Literal["library", "upload"]


class BoxZone(Strict):
    """A stored box zone (``studio.serving.store.Zone.to_dict``): size [m] full extents."""

    name: str
    shape: Literal["box"]
    center: Vec3
    rpy: Vec3
    size: Vec3


class SphereZone(Strict):
    """A stored sphere zone (``studio.serving.store.Zone.to_dict``): radius [m]."""

    name: str
    shape: Literal["sphere"]
    center: Vec3
    rpy: Vec3
    radius: float


ZoneOut = Annotated[Union[BoxZone, SphereZone], Field(discriminator="shape")]


def zones_out(zones: list[Zone]) -> list[dict]:
    """Zones as the responses carry them (validated by ``ZoneOut``)."""
    return [z.to_dict() for z in zones]


class ZonesOut(Strict):
    object: str
    zones: list[ZoneOut]
    stored: str = Field("", description="where these zones are kept: always the server's data folder, never "
                        "a library object's files (a library object's zones are the data folder's own copy)")


class JobOut(Strict):
    """A plan job; ``plan`` is the plan JSON document when it is done and asked for."""

    id: str
    state: JobState
    created: Optional[float] = None
    finished: Optional[float] = None
    request: Optional[dict[str, Any]] = Field(None, description="the PlanRequest as stored, or {imported: true}")
    status: Optional[JobStatus] = Field(None, description="the plan's status, or 'timeout' when the job was stopped "
                                        "at its time limit")
    reason: Optional[str] = None
    mode: Optional[str] = None
    error: Optional[str] = None
    stage: Optional[str] = Field(None, description="where a running job is; where a job stopped at its time "
                                 "limit was (status 'timeout')")
    timing: Optional[dict[str, Any]] = Field(None, description="how long the stages took [s]: kept here, "
                                             "not in the plan document (export ?timing=true adds them)")
    links: dict[str, str] = {}
    plan: Optional[PlanDoc] = None


class PlanSchema(Strict):
    """A JSON Schema (draft 2020-12) of an object, as pydantic writes it."""

    model_config = ConfigDict(extra="allow")

    defs: dict[str, Any] = Field(default_factory=dict, alias="$defs")
    properties: dict[str, Any]
    required: list[str]
    title: str
    type: Literal["object"]
