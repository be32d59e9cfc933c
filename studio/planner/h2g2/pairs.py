"""H2G2's pair ranking: which (set 1, set 2) grasp pairs can share the object at mid-air, best first.

Pairs whose grippers overlap are dropped with box tests in the object frame (hand 1 closed on the
object, hand 2 open), vectorised; the rest are ranked by both scores, by how far apart the two hands
hold it (the arms crowd less) and, last among equals, picks whose move needs a joint-space search.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ...geometry import obb_overlap
from ...grasps.hand import box_geometry

if TYPE_CHECKING:
    from collections.abc import Sequence

    from ...config import GripperSpec
    from ...grasps import GraspCandidates
    from ..context import PlanContext
    from .sets import HandOrder, Held, Taker


def gripper_clash(c1: GraspCandidates, i1: np.ndarray, g1: GripperSpec, c2: GraspCandidates, i2: np.ndarray,
                  g2: GripperSpec) -> np.ndarray:
    """(n1, n2) True where the two grippers' boxes overlap in the object frame (hand 1 closed at
    its width, hand 2 open), vectorised SAT tests."""

    def boxes(c: GraspCandidates, idx: np.ndarray, g: GripperSpec, opening: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        centres, half = box_geometry(g, opening)  # (n, 3, 3) TCP frame, (3, 3)
        T = c.Ts_object_tcp[idx]
        world = np.einsum("nij,nkj->nki", T[:, :3, :3], centres) + T[:, None, :3, 3]
        return world, T[:, :3, :3], half

    w1, R1, h1 = boxes(c1, i1, g1, c1.widths[i1])
    w2, R2, h2 = boxes(c2, i2, g2, c2.openings[i2])
    n1, n2 = len(i1), len(i2)
    clash = np.zeros((n1, n2), bool)
    for a in range(3):
        for b in range(3):
            # batch: every (n1, n2) pair of box a of hand 1 against box b of hand 2
            ca = np.repeat(w1[:, a], n2, axis=0)
            Ra = np.repeat(R1, n2, axis=0)
            cb = np.tile(w2[:, b], (n1, 1))
            Rb = np.tile(R2, (n1, 1, 1))
            clash |= obb_overlap(ca, Ra, np.broadcast_to(h1[a], (len(ca), 3)), cb, Rb, h2[b]).reshape(n1, n2)
    return clash


def pair_order(ctx: PlanContext, o: HandOrder, held: Sequence[Held], takers: Sequence[Taker], straight: dict) -> np.ndarray:
    """Flat indices into the (len(held), len(takers)) pair grid, best first (stable)."""
    hc = ctx.hc
    i1s = np.array([h.pick.i for h in held])
    i2s = np.array([t.i for t in takers], int)
    p1 = o.c1.Ts_object_tcp[i1s][:, :3, 3]
    p2 = o.c2.Ts_object_tcp[i2s][:, :3, 3]
    sep = np.linalg.norm(p1[:, None] - p2[None], axis=2)
    bent = np.array([not straight.get(int(i), True) for i in i1s], float)
    rank = o.s1.total[i1s][:, None] + np.array([t.score for t in takers])[None] \
        + hc.pair_separation_weight * np.minimum(sep, hc.pair_separation_cap) - hc.bent_pick * bent[:, None]
    return np.argsort(-rank, axis=None, kind="stable")
