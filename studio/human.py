"""The human grasp site (paper §3.1, Fig. 3b): the A/B/C construction along robot → receiver.

From the robot's grasp site ``P_ic``, along the presentation direction ``d`` (object → receiver, in
the object frame): ``MAX`` is the object's extreme on the robot side, the robot's site is
``A = (P_ic + MAX) / 2``, ``B`` is the extreme nearest the human and the human's site is
``C = (A + B) / 2``, moved onto the surface. Where receiver parts or user-marked zones exist, C lies
in them.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .config import PlannerConfig, load_planner_config
from .geometry import unit
from .grasps.prep import ray_hits, smoothed_normals, surface_samples
from .objects import ObjectModel, Part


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
    C, zone = _snap(smp, C0, list(obj.parts_with_role("receiver")) + list(zones))
    return HumanGraspSites(P, MAX, A, B, C, zone, d)


def _snap(smp, C0: np.ndarray, regions: list[Part]) -> tuple[np.ndarray, np.ndarray]:
    """C0 (N, 3) moved to the nearest surface sample (of ``smp``), inside the regions when any."""
    names = np.full(len(C0), "", dtype=object)
    if not regions:
        _, k = smp.tree.query(C0)
        return smp.points[k], names
    inside = np.zeros(len(smp.points), bool)
    owner = np.full(len(smp.points), -1)
    for r, part in enumerate(regions):
        m = part.contains(smp.points, inflate=0.002) & (owner < 0)
        owner[m] = r
        inside |= m
    if not inside.any():  # zones off the surface: the sample nearest each zone's centre
        centres = np.array([p.center for p in regions])
        _, k = smp.tree.query(centres)
        best = np.argmin(np.linalg.norm(C0[:, None] - centres[None], axis=2), axis=1)
        names[:] = [regions[b].name for b in best]
        return smp.points[k[best]], names
    idx = np.flatnonzero(inside)
    from scipy.spatial import cKDTree

    _, k = cKDTree(smp.points[idx]).query(C0)
    chosen = idx[k]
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
    from .geometry import rpy_to_matrix

    size = np.asarray(size, float)
    if size.shape != (3,) or np.any(size <= 0) or not np.all(np.isfinite(size)):
        from .errors import StudioError

        raise StudioError(f"zone {name!r}: size must be three positive finite numbers [m], got {size.tolist()}")
    return Part(name, "receiver", np.asarray(center, float), size, rpy_to_matrix(rpy))
