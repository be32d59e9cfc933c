"""Etiquette through the whole motion: how the held object is carried, sample by sample.

An upright cup that lay on its side at the mid-air regrasp has spilled: ``keep_upright`` holds from
the grip to the end of the handover. The planner's checks (``UprightCheck``) and the plan's
referee (``carried_tilts``) use the same definition: the angle between the object's ``up`` axis
in the world and the vertical, at most ``handover.upright_tol_deg``.
"""

from __future__ import annotations

import numpy as np


def tilt_deg(R_world_object: np.ndarray, up_object: np.ndarray) -> np.ndarray:
    """(N,) angles [deg] between the object's up (3,) and world +z, for rotations (N, 3, 3) or (3, 3)."""
    up = np.asarray(up_object, float)
    up = up / np.linalg.norm(up)
    z = np.einsum("...ij,j->...i", np.asarray(R_world_object, float), up)[..., 2]
    return np.degrees(np.arccos(np.clip(z, -1.0, 1.0)))


def held_segments(segments, grasps):
    """[(segment, arm holding the object, T_tcp_object (4, 4))] for every segment during which a hand
    holds it: from the first grip to the end, the holder changing at a release (the other hand,
    which gripped it before). Works on plan Segments and on plan JSON SegmentDocs alike."""
    T_tcp_obj = {g.arm: np.linalg.inv(np.asarray(g.T_object_tcp, float)) for g in grasps}
    holder, out = None, []
    for s in segments:
        if s.kind == "grip":
            holder = s.arm
        elif s.kind == "release":
            holder = next((a for a in T_tcp_obj if a != s.arm), None)
        if holder is not None and holder in T_tcp_obj:
            out.append((s, holder, T_tcp_obj[holder]))
    return out


def carried_tilts(segments, grasps, up_object) -> list[tuple[str, float]]:
    """[(segment kind, largest tilt [deg] of the held object over the segment)] from the grip on:
    the object moves with the hand holding it; a segment of the other arm leaves it where it is."""
    out, last = [], None
    for s, holder, T in held_segments(segments, grasps):
        if s.arm == holder:
            R = np.asarray(s.T_world_tcp, float)[:, :3, :3] @ T[:3, :3]
            last = float(tilt_deg(R, up_object).max())
        if last is not None:
            out.append((s.kind, last))
    return out


class UprightCheck:
    """Wraps an arm check (``context.ArmCheck``): a configuration also fails when the object the
    arm holds (T_tcp_object (4, 4)) tilts more than ``tol_deg`` from upright. Same interface:
    ``check(q) -> '' | reason``, ``fast(q)``, ``first(Q)``."""

    def __init__(self, robot, arm: str, inner, T_tcp_object: np.ndarray, up_object, tol_deg: float):
        self.robot, self.arm, self.inner = robot, arm, inner
        u = np.asarray(up_object, float)
        self.u_tcp = T_tcp_object[:3, :3] @ (u / np.linalg.norm(u))  # the object's up in the TCP frame
        self.cos_max, self.tol = float(np.cos(np.radians(tol_deg))), tol_deg
        self.constraint = f"upright (within {tol_deg:.0f}°)"
        self.last_kind = "collision"

    def tilted(self, q) -> bool:
        return float((self.robot.fk(self.arm, q)[:3, :3] @ self.u_tcp)[2]) < self.cos_max

    def __call__(self, q) -> str:
        if self.tilted(q):
            tilt = np.degrees(np.arccos(np.clip((self.robot.fk(self.arm, q)[:3, :3] @ self.u_tcp)[2], -1, 1)))
            self.last_kind = "tilt"
            return f"the object tilted {tilt:.0f}° from upright (at most {self.tol:.0f}°)"
        self.last_kind = "collision"
        return self.inner(q)

    def fast(self, q) -> str:
        return "tilted" if self.tilted(q) else self.inner.fast(q)

    def first(self, Q) -> int:
        k = self.inner.first(Q)
        end = len(Q) if k < 0 else k
        for i in range(end):
            if self.tilted(Q[i]):
                return i
        return k
