"""The plan JSON document: a pydantic model (its JSON Schema is in ``docs/plan.schema.json``),
written atomically with no NaN, loaded back, and judged by the referee (``planner.referee``).

Poses are 4×4 nested lists in metres in the world frame unless the name says otherwise; segment
times ``t`` are seconds from the plan's start; ``q`` holds the segment arm's joints in the order of
``robot.arms[arm]``; the other arms hold their last commanded values (initially home).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Optional

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from ..errors import ConfigError, format_pydantic_error
from ..schema import F, Vec3

if TYPE_CHECKING:
    import os

    from numpy.typing import ArrayLike

    from .handover import HandoverPlan

SCHEMA_VERSION = "1.4"  # 1.4: the request the plan answers; 1.3: the robot's content sha256; 1.2: the scene and
#                         the robot base named; 1.1: typed funnel stages and failures
READABLE = ("1.1", "1.2", "1.3", "1.4")  # as read: a 1.0 document is upgraded to 1.1; 1.1 names no scene and no robot base
Mat4 = Annotated[list[Annotated[list[F], Field(min_length=4, max_length=4)]], Field(min_length=4, max_length=4)]


class _M(BaseModel):
    """Like ``schema.Strict`` but not frozen: a loaded document may be amended before it is stored."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


class ObjectDoc(_M):
    name: str
    T_world_object_initial: Mat4


class RobotDoc(_M):
    """The robot, its joints per arm, where it stands: T_world_base (None before 1.2), and its files'
    content sha256 ('' before 1.3)."""

    name: str
    arms: dict[str, list[str]]
    T_world_base: Optional[Mat4] = None
    sha256: str = ""


class SceneDoc(_M):
    """The scene the plan was made in: its name and its file's sha256 ('' for an in-memory scene)."""

    name: str
    sha256: str = ""


class ZoneDoc(_M):
    """A human grasp zone of the request (``world.zones.Zone.to_dict``): a box (size, full extents
    [m]) or a sphere (radius [m]), in the object frame."""

    name: str
    shape: str
    center: Vec3
    rpy: Vec3 = (0.0, 0.0, 0.0)
    size: Optional[Vec3] = None
    radius: Optional[F] = None


class RequestDoc(_M):
    """What was asked (``world.request.PlanRequest``): the object as it was named, the robot (None:
    the scene's), the scene, mode, seed, where the object lies (a pose or a spot on the table,
    x y [m] yaw [deg]), the person (floor x y [m], facing [deg]), the zones (None: the object's
    stored ones), config overrides. The rest of the document pins what these resolved to."""

    object: str
    robot: Optional[str] = None
    scene: str = "default"
    mode: str = "auto"
    seed: int = 0
    T_world_object: Optional[Mat4] = None
    at: Optional[Annotated[list[F], Field(min_length=2, max_length=3)]] = None
    human_xy: Optional[Annotated[list[F], Field(min_length=2, max_length=2)]] = None
    human_facing_deg: Optional[F] = None
    zones: Optional[list[ZoneDoc]] = None
    config: dict[str, dict[str, Any]] = {}


class HumanDoc(_M):
    T_world_human: Mat4
    hand_position: Vec3


class Scores(_M):
    shape: F
    collision: F
    functionality: F
    safety: F
    manners: F
    total: F


class GraspDoc(_M):
    arm: str
    role: str
    T_object_tcp: Mat4
    width: F
    contacts_object: Annotated[list[Vec3], Field(min_length=2, max_length=2)]
    scores: Scores


class HumanGraspDoc(_M):
    point_object: Optional[Vec3] = None


class CountDoc(_M):
    id: str
    label: str
    n: int


class FailureDoc(_M):
    """A typed failure (``planner.failures``): its kind, the step, the arm, what was found, where
    in the plan (context), and the whole message."""

    kind: str
    stage: str
    arm: str
    detail: str
    context: str = ""
    message: str


class StageDoc(_M):
    """A funnel stage: human-readable name and causes (``died``), a stable id, counts in order
    (the first entered, the last survived), the failures met (most informative first), times [s]."""

    id: str
    name: str
    unit: str
    entered: int
    survived: int
    died: dict[str, int]
    counts: list[CountDoc] = []
    failures: list[FailureDoc] = []
    time: Optional[F] = None
    pair_search_time: Optional[F] = None


class SegmentDoc(_M):
    kind: str
    arm: str
    planner: str
    t: list[F]
    q: list[list[F]]
    gripper: list[F]
    T_world_tcp: list[Mat4]


class PlanDoc(_M):
    schema_version: str = SCHEMA_VERSION
    status: str
    reason: str
    mode: str
    mode_rule: str
    seed: int
    object: ObjectDoc
    robot: RobotDoc
    scene: Optional[SceneDoc] = None
    request: Optional[RequestDoc] = None
    human: HumanDoc
    grasps: list[GraspDoc]
    human_grasp: HumanGraspDoc
    T_world_object_handover: Optional[Mat4] = None
    T_world_object_midair: Optional[Mat4] = None
    segments: list[SegmentDoc]
    funnel: list[StageDoc]
    failures: list[FailureDoc] = []
    timing: dict[str, F]
    versions: dict[str, str]

    @model_validator(mode="before")
    @classmethod
    def _upgrade(cls, raw: Any) -> Any:
        """A 1.0 document's funnel ({stage, counts: {id: n}, entered, survived, died}) as 1.1 stages
        (it is then a 1.1 document; 1.1 is read as it is: its scene and robot base are None)."""
        if isinstance(raw, dict) and raw.get("schema_version") == "1.0" and isinstance(raw.get("funnel"), list):
            raw = {**raw, "schema_version": "1.1", "funnel": [_stage_1_0(f) for f in raw["funnel"]]}
        return raw


def _stage_1_0(f: Any) -> Any:
    if not isinstance(f, dict) or "stage" not in f:
        return f
    counts = f.get("counts") if isinstance(f.get("counts"), dict) else {}
    out = {k: v for k, v in f.items() if k in ("entered", "survived", "died", "time", "pair_search_time")}
    return {**out, "id": f["stage"], "name": f["stage"], "unit": "grasps",
            "counts": [{"id": k, "label": k.replace("_", " "), "n": v} for k, v in counts.items()]}


def _r(a: ArrayLike, nd: int = 9) -> Any:
    return np.round(np.asarray(a, float), nd).tolist()


def _clean(x: Any) -> Any:
    """JSON-safe: numpy scalars and arrays to lists, NaN/inf to None."""
    if isinstance(x, dict):
        return {str(k): _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, np.ndarray):
        return _clean(x.tolist())
    if isinstance(x, (np.floating, float)):
        v = float(x)
        return round(v, 9) if np.isfinite(v) else None
    if isinstance(x, (np.integer,)):
        return int(x)
    return x


def versions() -> dict[str, str]:
    from importlib import metadata

    from .. import __version__

    out = {"handover_studio": __version__}
    for dist in ("numpy", "trimesh", "pin", "coal", "toppra"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            pass
    return out


def plan_document(plan: HandoverPlan, include_timing: bool = True) -> PlanDoc:
    """The plan as a validated PlanDoc. ``include_timing=False`` leaves wall-clock times out (for
    byte-identical output across runs)."""
    g = [GraspDoc(arm=u.arm, role=u.role, T_object_tcp=_r(u.T_object_tcp), width=round(float(u.width), 9),
                  contacts_object=_r(u.contacts), scores=Scores(**{k: round(float(v), 9) for k, v in u.scores.items()}))
         for u in plan.grasps]
    segs = [SegmentDoc(kind=s.kind, arm=s.arm, planner=s.planner, t=_r(s.t), q=_r(s.q), gripper=_r(s.gripper),
                       T_world_tcp=_r(s.T_world_tcp)) for s in plan.segments]
    return PlanDoc(
        status=plan.status, reason=plan.reason, mode=plan.mode, mode_rule=plan.mode_rule, seed=int(plan.seed),
        object=ObjectDoc(name=plan.object_name, T_world_object_initial=_r(plan.T_world_object_initial)),
        robot=RobotDoc(name=plan.robot_name, arms=plan.arm_joints,
                       T_world_base=None if plan.T_world_base is None else _r(plan.T_world_base),
                       sha256=plan.robot_sha256),
        scene=SceneDoc(name=plan.scene_name, sha256=plan.scene_sha256),
        request=None if plan.request is None else RequestDoc.model_validate(_clean(plan.request.to_dict())),
        human=HumanDoc(T_world_human=_r(plan.T_world_human), hand_position=_r(plan.hand_position)),
        grasps=g,
        human_grasp=HumanGraspDoc(point_object=None if plan.human_grasp_point_object is None
                                  else _r(plan.human_grasp_point_object)),
        T_world_object_handover=None if plan.T_world_object_handover is None else _r(plan.T_world_object_handover),
        T_world_object_midair=None if plan.T_world_object_midair is None else _r(plan.T_world_object_midair),
        segments=segs,
        funnel=[StageDoc.model_validate(_clean(f.to_dict(include_timing))) for f in plan.funnel],
        failures=[FailureDoc(**f.to_dict()) for f in plan.failures],
        timing={k: round(float(v), 6) for k, v in plan.timing.items()} if include_timing else {},
        versions=versions())


def with_timing(text: str, timing: dict) -> str:
    """A plan document (JSON text written without timing) with the wall-clock part a job recorded
    (``jobs.plan_timing``) put back: its ``timing`` and each funnel stage's ``time`` and
    ``pair_search_time``."""
    doc = PlanDoc.model_validate_json(text)
    stages = list(timing.get("funnel", []))
    stages += [{}] * (len(doc.funnel) - len(stages))
    funnel = [f.model_copy(update=t) for f, t in zip(doc.funnel, stages)]
    return doc.model_copy(update={"timing": dict(timing.get("timing", {})), "funnel": funnel}).model_dump_json(indent=1) + "\n"


def plan_json(plan: HandoverPlan, include_timing: bool = True) -> str:
    return plan_document(plan, include_timing).model_dump_json(indent=1)


def write_plan(path: str | os.PathLike, plan: HandoverPlan, include_timing: bool = True) -> Path:
    """Write the plan JSON atomically (temp file, fsync, rename)."""
    from ..fileio import atomic_write_text

    path = Path(path)
    atomic_write_text(path, plan_json(plan, include_timing) + "\n")
    return path


def load_plan(path_or_text: str | os.PathLike) -> PlanDoc:
    """A plan JSON (path or text) back as a PlanDoc; bad documents raise ConfigError saying what."""
    text = str(path_or_text)
    p = Path(text) if len(text) < 4096 and not text.lstrip().startswith("{") else None
    src = text
    if p is not None:
        try:
            src = p.read_text()
        except FileNotFoundError:
            raise ConfigError(f"plan file not found: {p}") from None
    try:
        raw = json.loads(src)
    except json.JSONDecodeError as e:
        raise ConfigError(f"{p or 'plan'}: not valid JSON: {e}") from None
    try:
        return PlanDoc.model_validate(raw)
    except ValidationError as e:
        raise ConfigError(format_pydantic_error(str(p or "plan"), e)) from None


def file_sha256(path: str | os.PathLike | None) -> str:
    """The sha256 (hex) of a file's bytes; '' when there is no file (an in-memory scene)."""
    import hashlib

    p = Path(path) if path else None
    return hashlib.sha256(p.read_bytes()).hexdigest() if p is not None and p.is_file() else ""
