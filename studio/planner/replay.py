"""A plan JSON replayed for the referee (``planner.referee``): the robot at the plan's base (named,
or for an old plan the one its first sample implies), its well-formed segments as arrays (and why
the others are not), the scene rebuilt from the plan and the object model, the presented pose."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..errors import UnknownNameError
from .etiquette import held_segments
from .plan_json import PlanDoc, plan_scene

if TYPE_CHECKING:
    from collections.abc import Mapping, Sequence

    from ..config import PlannerConfig
    from ..objects import ObjectModel
    from ..robots.model import Robot
    from ..scene import Scene


@dataclass(frozen=True)
class Seg:
    k: int
    kind: str
    arm: str
    t: np.ndarray  # (N,) [s]
    q: np.ndarray  # (N, dof) [rad]
    T: np.ndarray  # (N, 4, 4) T_world_tcp
    gripper: np.ndarray  # (N,) [m]

    @property
    def at(self) -> str:
        return f"segment {self.k} ({self.kind}, {self.arm})"


@dataclass(frozen=True)
class Replay:
    """What the checks share: the document and config, the robot at the plan's base (named, or for
    an old plan the one its first sample implies), the well-formed segments (and why the others are
    not), the rebuilt scene and the object model (or why there is none), the presented pose."""

    doc: PlanDoc
    config: PlannerConfig
    robot: Robot
    base: np.ndarray | None
    segs: tuple
    malformed: tuple
    scene: Scene | None
    scene_why: str
    model: ObjectModel | None
    model_why: str
    presented: np.ndarray | None  # T_world_object (4, 4) where the motion leaves the object

    @property
    def doc_segments(self) -> list:
        return [self.doc.segments[s.k] for s in self.segs]


def replay(doc: PlanDoc, config: PlannerConfig | None = None, objects: Mapping[str, ObjectModel] | None = None) -> Replay:
    from ..config import load_planner_config
    from ..robots import load_named_robot

    config = config or load_planner_config()
    try:
        robot = load_named_robot(doc.robot.name)  # (a name, never a path: a plan must not open files)
    except UnknownNameError as exc:  # say what the plan needs, not only what there is
        made = f" (content sha256 {doc.robot.sha256[:12]})" if doc.robot.sha256 else ""
        exc.args = (f"{exc.args[0]}. The plan was made with robot {doc.robot.name!r}{made}: put its folder in "
                    "your workspace (hstudio --workspace DIR, docs/robots.md)",)
        raise
    segs, malformed = segments(doc, robot)
    base = None if doc.robot.T_world_base is None else np.asarray(doc.robot.T_world_base, float)
    at = base if base is not None else recovered_base(robot, segs)
    scene, model, scene_why, model_why = plan_scene(doc, objects, config)
    presented = None
    for s, holder, T_tcp_obj in held_segments([doc.segments[s.k] for s in segs], doc.grasps):
        if s.arm == holder:
            presented = np.asarray(s.T_world_tcp[-1], float) @ T_tcp_obj
    return Replay(doc, config, robot.with_base(robot.base if at is None else at), base, tuple(segs),
                   tuple(malformed), scene, scene_why, model, model_why, presented)


def segments(doc: PlanDoc, robot: Robot) -> tuple[list[Seg], list[str]]:
    segs, bad = [], []
    for k, s in enumerate(doc.segments):
        T, t = np.asarray(s.T_world_tcp, float).reshape(-1, 4, 4), np.asarray(s.t, float)
        q = np.asarray(s.q, float) if len({len(v) for v in s.q}) <= 1 else np.zeros(0)
        if s.arm not in robot.arms:
            bad.append(f"segment {k} ({s.kind}): unknown arm {s.arm!r}; {robot.name}'s: {', '.join(robot.arms)}")
        elif not (len(q) == len(T) == len(t) == len(s.gripper) > 0):
            bad.append(f"segment {k} ({s.kind}): t, q, gripper and T_world_tcp differ in length or are empty")
        elif q.ndim != 2 or q.shape[1] != robot.arm_info(s.arm).dof:
            bad.append(f"segment {k} ({s.kind}): q has {q.shape[-1]} joints; {s.arm} has {robot.arm_info(s.arm).dof}")
        else:
            segs.append(Seg(k, s.kind, s.arm, t, q, T, np.asarray(s.gripper, float)))
    return segs, bad


def recovered_base(robot: Robot, segs: Sequence[Seg]) -> np.ndarray | None:
    """T_world_base implied by the first sample: T_world_tcp @ T_tcp_base."""
    if not segs:
        return None
    s = segs[0]
    return s.T[0] @ np.linalg.inv(robot.fk(s.arm, s.q[0])) @ robot.base
