"""``plan_handover``: from an object on the table to a checked robot motion that hands it over.

The thin caller on top of the stages: it places the object, builds the planning context, applies
the payload rule, runs direct mode (``direct``) and/or H2G2 (``h2g2``) in two search passes, and
assembles the ``HandoverPlan``. Expected failures are statuses with reasons (``STATUSES``), each
from a typed ``Failure``, never exceptions.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ..config import PlannerConfig
from ..geometry import make_T
from ..objects.model import ObjectModel, Part
from ..serving import progress
from ..world.builder import World
from ..world.request import MODES, PlanRequest
from ..world.zones import zone_dict
from .context import PlanContext
from .direct import plan_direct
from .failures import STATUSES, Failure, plan_status
from .h2g2 import plan_h2g2
from .h2g2.search import pose_stage_id
from .outcome import Outcome, UsedGrasp

if TYPE_CHECKING:
    from collections.abc import Callable, Iterable

    from ..funnel import Stage
    from ..robots.model import Robot
    from ..world.scene import Scene

__all__ = ["MODES", "STATUSES", "HandoverPlan", "UsedGrasp", "plan_handover", "plan_world"]


@dataclass(frozen=True)
class HandoverPlan:
    """The result of ``plan_handover``. Poses are 4×4 in the world frame unless named otherwise.

    status in STATUSES; reason ('' when ok: the message of ``failures[0]``); mode 'direct' |
    'h2g2' (the mode tried last when not ok); mode_rule: why that mode; segments in execution
    order, ``t`` absolute from the plan's start; funnel: ``studio.funnel.Stage`` records (H2G2:
    one per mid-air pose, each with the failures met there); failures: when not ok, every
    ``Failure`` of the mode reported, most informative first; human_grasp_point_object (3,) the
    receiver's site C. What it was made with: scene_name and scene_sha256 (of the scene's file, ''
    for an in-memory scene), T_world_base (4, 4) the robot's base, robot_sha256 (its files'
    content, ``robots.build.content_sha256``), object_sha256 (``pins.object_sha256``),
    grippers {arm: {name, sha256}} (``pins.gripper_pins``).
    """

    status: str
    reason: str
    mode: str
    mode_rule: str
    seed: int
    object_name: str
    T_world_object_initial: np.ndarray
    robot_name: str
    arm_joints: dict
    T_world_human: np.ndarray
    hand_position: np.ndarray
    scene_name: str = ""
    scene_sha256: str = ""
    T_world_base: np.ndarray | None = None
    robot_sha256: str = ""
    object_sha256: str = ""
    grippers: dict = field(default_factory=dict)
    grasps: tuple = ()
    human_grasp_point_object: np.ndarray | None = None
    T_world_object_handover: np.ndarray | None = None
    T_world_object_midair: np.ndarray | None = None
    segments: tuple = ()
    funnel: tuple = ()
    failures: tuple = ()
    timing: dict = field(default_factory=dict)
    request: PlanRequest | None = None

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    @property
    def duration(self) -> float:
        return float(self.segments[-1].t[-1]) if self.segments else 0.0

    def stage(self, id_: str) -> Stage:
        """The funnel stage with this id (KeyError listing the ids)."""
        for s in self.funnel:
            if s.id == id_:
                return s
        raise KeyError(f"no funnel stage {id_!r}; stages: {', '.join(s.id for s in self.funnel)}")


def run_passes(ctx: PlanContext, search: Callable[[PlanContext], Outcome], name: str) -> Outcome:
    """Run a mode's search with a small RRT-Connect budget first, then, only when it failed and some
    search ran out of iterations, again with the full budget. 90 % of the joint paths that the
    fallback finds at all take < 200 iterations (median 22), while each failed search costs the full
    budget; most failures are final ones (a goal the arm cannot reach from home), so they are paid
    cheaply first. Same seed, same result: a search that succeeds within the small budget returns the
    same path under the large one. In H2G2 the full pass revisits only the mid-air poses where a
    search ran out (the others failed for good), and set 1 is computed once. The funnel reports the
    last pass for each pose."""
    b = ctx.budget
    start = len(ctx.funnel)
    out = None
    for k, budget in enumerate(b.budgets):
        b.iters, b.exhausted = budget, False
        progress.stage(f"{name} search ({budget} RRT-Connect iterations)")
        t0 = time.perf_counter()
        out = search(ctx)
        if out.ok or not b.exhausted or k == len(b.budgets) - 1:
            return out
        ctx.tick(f"{name}: quick pass (RRT-Connect {budget} iterations)", t0)
        if b.exhausted_at:  # H2G2: only the mid-air poses where a search ran out are tried again
            b.retry = set(b.exhausted_at)
            ids = {pose_stage_id(*key) for key in b.retry}
            ctx.funnel[start:] = [f for f in ctx.funnel[start:] if f.id not in ids]
            b.exhausted_at = set()
        else:
            del ctx.funnel[start:]
        ctx.memo = {key: v for key, v in ctx.memo.items() if v[0] is not None}  # failed picks are retried
    return out


def plan_handover(obj: str | os.PathLike | ObjectModel, robot: str | Robot | None = None,
                  scene: str | Scene | None = None, *, mode: str = "auto", human_zones: Iterable[Part] | None = None,
                  seed: int = 0, config: PlannerConfig | None = None) -> HandoverPlan:
    """Plan the handover of ``obj`` (a scene object's name, a library name, an object.yaml or a mesh
    path, or an ObjectModel) by ``robot`` (default: the scene's) in ``scene`` (default 'default').

    mode: 'direct', 'h2g2' or 'auto' (direct when a single grasp satisfies GC5 at the pick and the
    presentation, else H2G2). Deterministic for a given seed. Returns a HandoverPlan whose status
    says what happened; raises StudioError only for misuse (unknown names, bad files). The library
    call over ``PlanRequest`` -> ``world.builder.build_world`` -> ``plan_world``.
    """
    from ..robots import Robot
    from ..world.builder import build_world
    from ..world.scene import Scene

    t_start = time.perf_counter()
    model = obj if isinstance(obj, ObjectModel) else None
    request = PlanRequest(object=model.name if model is not None else os.fspath(obj),
                          robot=robot.name if isinstance(robot, Robot) else robot,
                          scene=scene.name if isinstance(scene, Scene) else (scene or "default"), mode=mode, seed=seed,
                          zones=None if human_zones is None else tuple(zone_dict(p) for p in human_zones))
    world = build_world(request, config=config, scene=scene if isinstance(scene, Scene) else None,
                        robot=robot if isinstance(robot, Robot) else None, model=model, parts=human_zones or ())
    return plan_world(world, t_start)


def plan_world(world: World, t_start: float | None = None) -> HandoverPlan:
    """Plan in ``world`` (``world.builder.build_world``): the payload rule, then direct mode and/or
    H2G2 as the request's mode says, each in two search passes."""
    t_start = time.perf_counter() if t_start is None else t_start
    sc, name, model, T_obj = world.scene, world.object_name, world.model, world.T_world_object
    mode, seed = world.request.mode, world.request.seed
    base = {**_identity(sc, name, T_obj, seed, model), "request": world.request}
    ctx = PlanContext(sc, sc.robot, name, model, T_obj, list(world.zones), world.config, seed)
    ctx.tick("setup", t_start)
    heavy = _too_heavy(sc.robot, model)
    if heavy is not None:
        return _plan(Outcome(heavy, failures=(heavy,)), "direct", "payload rule: too heavy for one hand", base, ctx,
                     t_start)
    direct_reason = ""
    if mode in ("auto", "direct"):
        out = run_passes(ctx, plan_direct, "direct")
        one_arm = len(sc.robot.arms) < 2
        no_candidates = ctx.funnel[-1].id == "direct" and ctx.funnel[-1].entered == 0
        if out.ok or mode == "direct" or one_arm or no_candidates:
            rule = ("forced: mode='direct'" if mode == "direct" else
                    "direct: a single grasp satisfies GC5 at the pick and at the presentation" if out.ok else
                    f"direct: {sc.robot.name} has one arm, so H2G2 (a regrasp with two hands) cannot help"
                    if one_arm else "direct: no hand has a grasp candidate at rest, so H2G2 (whose first hand "
                    "picks it from the table) cannot help")
            return _plan(out, "direct", rule, base, ctx, t_start)
        direct_reason = out.failure.message
    out = run_passes(ctx, plan_h2g2, "h2g2")
    rule = "forced: mode='h2g2'" if mode == "h2g2" else \
        f"h2g2: no direct grasp satisfies GC5 at both the pick and the presentation ({direct_reason})"
    return _plan(out, "h2g2", rule, base, ctx, t_start)


def _identity(sc: Scene, name: str, T_obj: np.ndarray, seed: int, model: ObjectModel) -> dict:
    """The plan's inputs: seed, object (its content's sha256) and its initial pose, robot, its
    joints, base and grippers, the person, the scene (name and its file's sha256)."""
    from .pins import gripper_pins, object_sha256
    from .plan_json import file_sha256

    rb, h = sc.robot, sc.human
    T_world_human = make_T(np.column_stack([h.facing, np.cross([0, 0, 1.0], h.facing), [0, 0, 1.0]]), h.position)
    return dict(seed=seed, object_name=name, T_world_object_initial=T_obj, robot_name=rb.name,
                arm_joints={a: list(rb.arm_info(a).joints) for a in rb.arms}, T_world_human=T_world_human,
                hand_position=h.hand, scene_name=sc.name, scene_sha256=file_sha256(sc.source),
                T_world_base=np.array(rb.base, float), robot_sha256=rb.meta.get("sha256", ""),
                object_sha256=object_sha256(model),
                grippers={a: p.model_dump() for a, p in gripper_pins(rb).items()})


def _too_heavy(robot: Robot, model: ObjectModel) -> Failure | None:
    """The payload rule: a Failure when the object is heavier than every gripper's payload."""
    if not all(model.mass > robot.arm_info(a).gripper.payload for a in robot.arms):
        return None
    g = robot.arm_info(robot.arms[0]).gripper
    return Failure("payload", "", "", f"the object ({model.mass:.2f} kg) is heavier than the gripper's payload "
                   f"({g.payload:.2f} kg)")


def _plan(out: Outcome, mode: str, rule: str, base: dict, ctx: PlanContext, t_start: float) -> HandoverPlan:
    plan = HandoverPlan(plan_status(out.failure, mode), "" if out.ok else out.failure.message, mode, rule, **base,
                        grasps=out.grasps, segments=out.segments, T_world_object_handover=out.T_world_object_handover,
                        T_world_object_midair=out.T_world_object_midair,
                        human_grasp_point_object=out.human_grasp_point_object, funnel=tuple(ctx.funnel),
                        failures=out.failures, timing=ctx.timing)
    plan.timing["total"] = time.perf_counter() - t_start
    return plan
