"""The human grasp site (paper §3.1, Fig. 3b): the A/B/C construction along robot → receiver.

From the robot's grasp site ``P_ic``, along the presentation direction ``d`` (object → receiver, in
the object frame): ``MAX`` is the object's extreme on the robot side, the robot's site is
``A = (P_ic + MAX) / 2``, ``B`` is the extreme nearest the human and the human's site is
``C = (A + B) / 2``, moved onto the surface. Where receiver parts or user-marked zones exist, C lies
in them — where a hand can close around it: at least a finger's width (``human.finger_width``) from
every hazard and functional part and that deep inside the region along its length, not on the
boundary a handle shares with a blade or a shaft.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..config import PlannerConfig, load_planner_config
from ..geometry import point_obb_distance, unit
from ..grasps.prep import ray_hits, smoothed_normals, surface_samples
from ..objects.model import ObjectModel, Part


@dataclass(frozen=True)
class HumanGraspSites:
    """N constructions in the object frame: P (N, 3) robot grasp sites, MAX, A, B (N, 3), C (N, 3)
    on the surface, ``zone`` (N,) name of the receiver part or user zone holding C ('' if none),
    ``direction`` (3,) the unit presentation direction used."""

    P: np.ndarray
    MAX: np.ndarray
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    zone: np.ndarray
    direction: np.ndarray


def default_direction(obj: ObjectModel) -> np.ndarray:
    """Presentation direction (object → receiver) implied by the annotation.

    Receiver parts point to the person; else ``front`` when ``face_receiver`` is set; else hazards
    point away; else ``front``.
    """
    com = obj.center_of_mass
    rec = obj.parts_with_role("receiver")
    if rec:
        return unit(np.mean([p.center for p in rec], axis=0) - com)
    if obj.face_receiver == "front":
        return obj.front
    haz = obj.parts_with_role("hazard")
    if haz:
        d = unit(com - np.mean([p.center for p in haz], axis=0))
        if np.linalg.norm(d) > 0:
            return d
    return obj.front


def human_grasp_sites(obj: ObjectModel, P: np.ndarray, direction: np.ndarray | None = None,
                      zones: Sequence[Part] = (), config: PlannerConfig | None = None) -> HumanGraspSites:
    """Vectorised A/B/C construction for robot grasp sites P (N, 3) (object frame); C is snapped to
    surface samples ``config.human.snap_spacing`` apart."""
    config = config or load_planner_config()
    P = np.atleast_2d(np.asarray(P, float))
    d = unit(np.asarray(direction if direction is not None else default_direction(obj), float))
    N = len(P)
    angle = config.grasps.smooth_max_angle_deg
    nrm = smoothed_normals(obj, 2, angle)
    origins = np.vstack([P, P])
    dirs = np.vstack([np.tile(-d, (N, 1)), np.tile(d, (N, 1))])
    ray, t, _, _ = ray_hits(obj, origins, dirs, nrm)
    far = np.full(2 * N, np.nan)
    if len(ray):
        tmax = np.full(2 * N, -np.inf)
        np.maximum.at(tmax, ray, t)
        far = np.where(np.isfinite(tmax) & (tmax > 0), tmax, np.nan)
    proj = obj.mesh.vertices @ d
    t_back = np.where(np.isnan(far[:N]), P @ d - proj.min(), far[:N])
    t_fwd = np.where(np.isnan(far[N:]), proj.max() - P @ d, far[N:])
    MAX = P - t_back[:, None] * d
    B = P + t_fwd[:, None] * d
    A = 0.5 * (P + MAX)
    C0 = 0.5 * (A + B)
    smp = surface_samples(obj, config.human.snap_spacing, 2, seed=3, max_angle_deg=angle)
    avoid = list(obj.parts_with_role("hazard")) + list(obj.parts_with_role("functional"))
    C, zone = _snap(smp, C0, list(obj.parts_with_role("receiver")) + list(zones), avoid,
                    config.human.finger_width)
    return HumanGraspSites(P, MAX, A, B, C, zone, d)


def box_distance(part: Part, pts: np.ndarray) -> np.ndarray:
    """(N,) Euclidean distance [m] from object-frame points (N, 3) to the part's box (0 inside)."""
    return point_obb_distance(pts, part.center, part.R, part.size / 2)


def length_depth(part: Part, pts: np.ndarray) -> np.ndarray:
    """(N,) how far [m] points lie inside the part's box along its longest axis (negative: beyond)."""
    k = int(np.argmax(part.size))
    return part.size[k] / 2 - np.abs((np.atleast_2d(pts) - part.center) @ part.R[:, k])


def _clear_of(points: np.ndarray, avoid: Sequence[Part], width: float) -> np.ndarray:
    """(N,) points at least ``width`` [m] from every part box of ``avoid``."""
    clear = np.ones(len(points), bool)
    for part in avoid:
        clear &= box_distance(part, points) >= width
    return clear


def _eligible(points: np.ndarray, owner: np.ndarray, regions: Sequence[Part], avoid: Sequence[Part],
              width: float) -> list[np.ndarray]:
    """Masks over ``points``, strictest first: in a region, clear of ``avoid`` by ``width`` and that
    deep along the region's length (at most half of it); in a region and clear; in a region."""
    inside = owner >= 0
    clear = _clear_of(points, avoid, width)
    deep = np.zeros(len(points), bool)
    for r, part in enumerate(regions):
        m = owner == r
        deep[m] = length_depth(part, points[m]) >= min(width, float(np.max(part.size)) / 4)
    return [inside & clear & deep, inside & clear, inside]


def _snap(smp, C0: np.ndarray, regions: Sequence[Part], avoid: Sequence[Part] = (),
          width: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """C0 (N, 3) moved to the nearest surface sample (of ``smp``): inside the regions when any,
    preferring samples a hand can close around (``_eligible``); without regions, clear of ``avoid``
    by ``width`` where the surface allows."""
    from scipy.spatial import cKDTree

    names = np.full(len(C0), "", dtype=object)
    owner = np.full(len(smp.points), -1)
    for r, part in enumerate(regions):
        owner[part.contains(smp.points, inflate=0.002) & (owner < 0)] = r
    if regions and not (owner >= 0).any():  # zones off the surface: the sample nearest each zone's centre
        centres = np.array([p.center for p in regions])
        _, k = smp.tree.query(centres)
        best = np.argmin(np.linalg.norm(C0[:, None] - centres[None], axis=2), axis=1)
        names[:] = [regions[b].name for b in best]
        return smp.points[k[best]], names
    if regions:
        masks = _eligible(smp.points, owner, regions, avoid, width)
    else:
        masks = [_clear_of(smp.points, avoid, width)]
    idx = next((np.flatnonzero(m) for m in masks if m.any()), None)
    if idx is None:  # nothing is clear of the parts to avoid: the nearest sample
        _, k = smp.tree.query(C0)
        return smp.points[k], names
    _, k = cKDTree(smp.points[idx]).query(C0)
    chosen = idx[k]
    if regions:
        names[:] = [regions[o].name for o in owner[chosen]]
    return smp.points[chosen], names


def human_grasp_site(obj: ObjectModel, P_ic, direction=None, zones: Sequence[Part] = (),
                     config: PlannerConfig | None = None) -> dict:
    """One construction: a dict of A, B, C, MAX (3,) and the zone name. ``P_ic`` may be a 4x4 pose."""
    P_ic = np.asarray(P_ic, float)
    P_ic = P_ic[:3, 3] if P_ic.shape == (4, 4) else P_ic
    h = human_grasp_sites(obj, P_ic[None], direction, zones, config)
    return {"P": h.P[0], "MAX": h.MAX[0], "A": h.A[0], "B": h.B[0], "C": h.C[0], "zone": h.zone[0],
            "direction": h.direction}


def make_zone(name: str, center, size=(0.03, 0.03, 0.03), rpy=(0.0, 0.0, 0.0)) -> Part:
    """A user-marked human grasp zone: an oriented box in the object frame, saved as a receiver part."""
    from ..geometry import rpy_to_matrix

    size = np.asarray(size, float)
    if size.shape != (3,) or np.any(size <= 0) or not np.all(np.isfinite(size)):
        from ..errors import StudioError

        raise StudioError(f"zone {name!r}: size must be three positive finite numbers [m], got {size.tolist()}")
    return Part(name, "receiver", np.asarray(center, float), size, rpy_to_matrix(rpy))
