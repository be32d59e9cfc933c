"""The receiver's body: from where a person stands, which way they face, their height and
handedness follow the shoulders, the chest, the receiving hand's comfortable position, the reach and
the handover region (in front of the chest, around elbow height, towards the receiving side), by
anthropometric ratios of body height."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..config import ANTHROPOMETRY
from ..geometry import Box
from .scene_spec import HumanSpec


@dataclass(frozen=True)
class Human:
    """The receiver. position (3,) feet on the floor; facing (3,) unit, horizontal; height [m];
    handedness; derived: shoulders (2, 3) [right, left], chest (3,), elbow_height [m], hand (3,)
    the receiving hand's comfortable position, reach [m] shoulder to grip; region: the handover box."""

    position: np.ndarray
    facing: np.ndarray
    height: float
    handedness: str
    shoulders: np.ndarray
    chest: np.ndarray
    elbow_height: float
    hand: np.ndarray
    reach: float
    region: Box

    @property
    def receiving_shoulder(self) -> np.ndarray:
        return self.shoulders[0 if self.handedness == "right" else 1]

    def within_reach(self, points: np.ndarray) -> np.ndarray:
        """(N,) whether points (N, 3) are within the receiving arm's reach and in front of the body."""
        p = np.atleast_2d(points)
        d = np.linalg.norm(p - self.receiving_shoulder, axis=1)
        ahead = (p - self.position) @ self.facing
        return (d <= self.reach) & (ahead > 0.1)


def make_human(spec: HumanSpec) -> Human:
    H = spec.height
    yaw = np.radians(spec.facing)
    f = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    left = np.array([-f[1], f[0], 0.0])
    base = np.array([spec.position[0], spec.position[1], 0.0])
    up = np.array([0, 0, 1.0])
    a = ANTHROPOMETRY
    sh_r = base + a.shoulder_height * H * up - a.shoulder_half_width * H * left
    sh_l = base + a.shoulder_height * H * up + a.shoulder_half_width * H * left
    side = -1.0 if spec.handedness == "right" else 1.0
    elbow = a.elbow_height * H
    chest = base + a.chest_height * H * up
    # the receiving hand, forearm forward at elbow height: ~0.35 m ahead, a little to its side
    hand = base + 0.20 * H * f + 0.05 * H * side * left + elbow * up
    # the handover region: in front of the chest beyond the resting hand (the person reaches out a
    # little and takes the part nearest them), around elbow height, towards the receiving side
    centre = base + 0.27 * H * f + 0.04 * H * side * left + (elbow + 0.02 * H) * up
    R = np.column_stack([f, left, up])
    size = np.array([0.10 * H, 0.20 * H, 0.14 * H])
    return Human(base, f, H, spec.handedness, np.array([sh_r, sh_l]), chest, elbow, hand,
                 a.arm_reach * H, Box("handover_region", centre, R, size))
