"""Mid-air object poses for the regrasp, between the robot's arms."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..etiquette import hazard_toward
from ..presentation import object_pose

if TYPE_CHECKING:
    from ..context import PlanContext

_RX = np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0.0]])
_RY = np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0.0]])
_RZ = np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1.0]])


def midair_poses(ctx: PlanContext) -> list[np.ndarray]:
    """T_world_object (4, 4) candidates: on the robot's midline 0.36–0.44 m ahead of and 0.05–0.15 m
    below the shoulders, in four object orientations (as at rest, turned 90° about z, x and y — a
    keep_upright object in the four that keep it upright: as at rest and turned 90°, 180° and 270°
    about z); for
    longer arms (Baxter) also up to ``midair_scale_max`` times further ahead, where their hands meet
    without folding against the body. Poses from which a hazard part would point at the person
    within ``handover.hazard_distance`` are left out (hand 2's handover starts there)."""
    robot = ctx.robot
    mid = np.array([robot.reach_sphere(a)[0] for a in robot.arms]).mean(axis=0)
    fwd = robot.base[:3, 0]
    rest_R = ctx.T_obj[:3, :3]
    reach = np.mean([robot.reach_sphere(a)[1] for a in robot.arms])
    scale = float(np.clip(reach / ctx.hc.midair_reference_reach, 1.0, ctx.hc.midair_scale_max))
    out = []
    hazards = bool(ctx.obj.parts_with_role("hazard"))
    for sc in ((1.0,) if scale < 1.1 else (1.0, scale)):  # (the humanoid itself is at 1.0005)
        for f, dz in ctx.hc.midair_spots:
            p = mid + f * sc * fwd + np.array([0, 0, dz])
            turns = (rest_R, _RZ @ rest_R, _RZ @ _RZ @ rest_R, _RZ.T @ rest_R) if ctx.obj.keep_upright else \
                (rest_R, _RZ @ rest_R, _RX @ rest_R, _RY @ rest_R)
            for R in turns:
                T = object_pose(ctx.obj, R, p)
                # the handover starts here: no hazard may point at the person from within reach of them
                if not (hazards and hazard_toward(T, ctx.obj, ctx.scene.human, ctx.hc.hazard_distance)[0]):
                    out.append(T)
    return out
