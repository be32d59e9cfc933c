"""Presentation poses: how the object is held out to the person (paper §3.1 etiquette).

Upright when ``keep_upright``; the receiver part (handle) toward the receiving hand; hazards away;
``front`` toward the person when ``face_receiver`` is set — all carried by one object-frame
direction ``d`` (object → receiver, ``human.default_direction``) and the object's ``up``. Each
candidate orientation maps ``d`` onto the horizontal direction to the receiving hand; upright
objects keep ``up`` vertical and vary the yaw a little, others turn about ``d`` and prefer ``up``
vertical (a book stays readable).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..geometry import any_perpendicular, make_T, rotation_about, unit
from ..objects.model import ObjectModel
from ..world.human import default_direction

if TYPE_CHECKING:
    from ..world.person import Human


@dataclass(frozen=True)
class Presentation:
    """R_world_object (3, 3); direction_obj / up_obj (3,): the receiver direction and world up in
    the object frame (GC5's presentation inputs); etiquette in [0, 1] (1: up exactly vertical and d
    exactly toward the hand); label."""

    R_world_object: np.ndarray
    direction_obj: np.ndarray
    up_obj: np.ndarray
    etiquette: float
    label: str


def _frame(primary: np.ndarray, secondary: np.ndarray) -> np.ndarray:
    """Columns (a, b, a × b): a = primary, b = secondary made orthogonal to it."""
    a = unit(primary)
    b = secondary - (secondary @ a) * a
    if np.linalg.norm(b) < 1e-6:
        b = any_perpendicular(a[None])[0]
    b = unit(b)
    return np.column_stack([a, b, np.cross(a, b)])


def orientations(obj: ObjectModel, d_world: np.ndarray) -> list[Presentation]:
    """Candidate orientations, most polite first, for presenting towards d_world (3,) horizontal."""
    d_obj = unit(default_direction(obj))
    u_obj = unit(obj.up)
    z = np.array([0, 0, 1.0])
    d_world = unit(np.array([d_world[0], d_world[1], 0.0]))
    out = []
    if obj.keep_upright:
        for yaw in (0, 25, -25, 50, -50):
            dw = rotation_about(z, np.radians(yaw))[0] @ d_world
            R = _frame(z, dw) @ _frame(u_obj, d_obj).T  # up -> z exactly, d -> dw in the horizontal
            out.append(_make(R, d_world, u_obj, f"upright, yaw {yaw:+d}°", yaw))
    else:
        base = _frame(d_world, z) @ _frame(d_obj, u_obj).T  # d -> d_world exactly, up as vertical as can be
        for roll in (0, 45, -45, 90, -90, 135, -135, 180):
            R = rotation_about(d_world, np.radians(roll))[0] @ base
            out.append(_make(R, d_world, u_obj, f"roll {roll:+d}° about the receiver direction"))
    out.sort(key=lambda p: -p.etiquette)
    return out


def _make(R: np.ndarray, d_world: np.ndarray, u_obj: np.ndarray, label: str, yaw_deg: float = 0.0) -> Presentation:
    """Etiquette: how vertical the object's up ends (a book readable), less for a turned yaw."""
    z = np.array([0, 0, 1.0])
    upright = 0.5 + 0.5 * float((R @ u_obj) @ z)
    return Presentation(R, R.T @ d_world, R.T @ z, upright * (1 - abs(yaw_deg) / 180.0), label)


def positions(human: Human, n_side: int = 1) -> np.ndarray:
    """Points (P, 3) in the handover region, its centre first, then a grid (n_side per half axis)."""
    r = human.region
    pts = [r.center]
    half = r.size / 2
    for fx in np.linspace(-0.5, 0.5, 2 * n_side + 1):
        for fy in np.linspace(-0.6, 0.6, 2 * n_side + 1):
            for fz in np.linspace(-0.5, 0.5, 2 * n_side + 1):
                if fx == fy == fz == 0:
                    continue
                pts.append(r.center + r.R @ (np.array([fx, fy, fz]) * half))
    pts = np.array(pts)
    order = np.argsort(np.linalg.norm(pts - r.center, axis=1), kind="stable")
    return pts[order]


def object_pose(obj: ObjectModel, R: np.ndarray, position: np.ndarray) -> np.ndarray:
    """T_world_object placing the object's bounding-box centre at ``position`` with rotation R."""
    c = obj.mesh.bounds.mean(axis=0)
    return make_T(R, np.asarray(position, float) - R @ c)
