"""Grasp sites (paper §3.1): antipodal facet pairs, ray-cast pairs on curved parts, pad measurement.

A site is a centre ``c`` (3,), a closing axis ``y`` (3,) pointing from contact 1 to contact 2, and a
width ``w`` [m]: contact 1 at ``c - w/2 y`` with outward normal ~ ``-y``, contact 2 at ``c + w/2 y``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..budget import Budget
from ..config import GraspConfig, GripperSpec
from ..geometry import any_perpendicular, point_obb_distance, unit
from ..objects.model import ObjectModel
from .facets import _raw, facet_pair_sites, pad_radius
from .funnel import Funnel
from .prep import ray_hits, smoothed_normals, surface_samples

__all__ = ["Sites", "facet_pair_sites", "pad_radius", "ray_pair_sites", "merge_sites", "select_sites",
           "site_regions", "measure_pads"]


@dataclass(frozen=True)
class Sites:
    """S grasp sites. centres (S, 3), axes (S, 3), widths (S,), facet_ids (S, 2) (-1: ray site),
    contacts (S, 2, 3), normals (S, 2, 3) outward, overlap (S,) [m^2], parallel_err (S,) [rad],
    source (S,) 0 = facet pair, 1 = ray pair."""

    centres: np.ndarray
    axes: np.ndarray
    widths: np.ndarray
    facet_ids: np.ndarray
    contacts: np.ndarray
    normals: np.ndarray
    overlap: np.ndarray
    parallel_err: np.ndarray
    source: np.ndarray

    def __len__(self) -> int:
        return len(self.centres)


def ray_pair_sites(obj: ObjectModel, gripper: GripperSpec, cfg: GraspConfig, funnel: Funnel,
                   face_facet: np.ndarray, paired_facets: np.ndarray, plane=None, budget: Budget | None = None,
                   n_before: int = 0):
    """Curved parts: surface samples cast along the inward normal; exits with opposite normals.

    With ``rays_on_paired_facets`` off, samples on facets that already formed a facet-pair site are
    skipped. On a support plane (normal, offset), when little of the surface faces sideways (under
    ``cfg.side_share_for_dense``: a flat tool lying down) that part is also sampled at a third of the
    spacing: the hand closes parallel to a table, so a flat tool's narrow sides carry its grasps.
    """
    rings, angle = cfg.normal_smoothing_rings, cfg.smooth_max_angle_deg
    smp = surface_samples(obj, cfg.surface_sample_spacing, rings, seed=1, max_angle_deg=angle)
    nrm = smoothed_normals(obj, rings, angle)
    pts, nn, faces = smp.points, smp.normals, smp.faces
    side_share = 1.0 if plane is None else float(np.mean(np.abs(nn @ np.asarray(plane[0], float)) < 0.5))
    if side_share < cfg.side_share_for_dense:
        dense = surface_samples(obj, cfg.surface_sample_spacing / 3, rings, seed=3, max_angle_deg=angle)
        side = np.abs(dense.normals @ np.asarray(plane[0], float)) < 0.5
        pts = np.vstack([pts, dense.points[side]])
        nn = np.vstack([nn, dense.normals[side]])
        faces = np.concatenate([faces, dense.faces[side]])
    n_samples = len(pts)
    covered = np.zeros(len(pts), bool) if cfg.rays_on_paired_facets else \
        np.isin(face_facet[faces], paired_facets) & (face_facet[faces] >= 0)
    pts, nn = pts[~covered], nn[~covered]
    origins = pts + 1e-4 * nn
    dirs = -nn
    budget = budget or Budget.of(cfg)
    budget.check("surface samples")
    ray, t, facing, _ = ray_hits(obj, origins, dirs, nrm)
    budget.check("ray-cast sites")
    exit_ok = facing > np.cos(np.radians(cfg.antipodal_tol_deg))
    reach = (t >= max(gripper.min_opening, 1e-4)) & (t <= gripper.max_opening)
    keep = exit_ok & reach
    budget.allow("raw grasp sites", n_before + int(keep.sum()), cfg.max_raw_sites, "grasps.max_raw_sites",
                 "the mesh's layers give too many ray exits within the opening")
    ray, t = ray[keep], t[keep] - 1e-4
    p = pts[ray]
    y = dirs[ray]
    n_with = len(np.unique(ray))
    funnel = funnel.add("surface samples", "samples", n_samples, n_with,
                        on_facets_paired_already=int(covered.sum()),
                        no_opposite_exit_within_opening=len(pts) - n_with)
    return [_raw(p + 0.5 * t[:, None] * y, y, t, -np.ones((len(t), 2)), 1)], funnel


def merge_sites(raw: list[dict], cfg: GraspConfig) -> tuple[dict, int]:
    """Merge near-duplicate sites (same place within ``site_merge_distance``, same axis).

    Returns (sites with facet sites first, then ray sites; count before merging).
    """
    if not raw:
        return _raw(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0), np.zeros((0, 2)), 0), 0
    s = {k: np.concatenate([r[k] for r in raw]) for k in raw[0]}
    n0 = len(s["w"])
    # canonical axis sign: the largest |component| positive (swap the contact order with it)
    flip = np.take_along_axis(s["y"], np.abs(s["y"]).argmax(1)[:, None], 1)[:, 0] < 0
    s["y"][flip] *= -1
    s["f"][flip] = s["f"][flip][:, ::-1]
    key = np.column_stack([np.floor(s["c"] / cfg.site_merge_distance), np.round(s["y"] * 4)]).astype(np.int64)
    _, first = np.unique(key, axis=0, return_index=True)
    first = np.sort(first)
    # facet sites first (the paper's sites), then ray sites
    first = first[np.argsort(s["s"][first], kind="stable")]
    return {k: v[first] for k, v in s.items()}, n0


def select_sites(s: dict, keep: np.ndarray, max_sites: int, seed: int = 0, region: np.ndarray | None = None) -> dict:
    """The sites in ``keep`` (bool per site), capped at ``max_sites``: shared out over the
    ``region``s (int per site, see ``site_regions``) as evenly as they allow (``_shares``), and
    within a region facet sites first, then a seeded random choice of ray sites (order
    preserved). One region: the plain cap."""
    idx = np.flatnonzero(keep)
    if len(idx) > max_sites:
        region = np.zeros(len(keep), int) if region is None else np.asarray(region)
        groups = [idx[region[idx] == r] for r in np.unique(region[idx])]
        quota = _shares([len(g) for g in groups], max_sites)
        chosen = []
        for k, (g, n) in enumerate(zip(groups, quota)):
            fac = g[s["s"][g] == 0][:n]
            rest = g[s["s"][g] != 0]
            room = n - len(fac)
            rng = np.random.default_rng(seed + k)  # (one region: the draw of a cap without regions)
            chosen += [fac, np.sort(rng.choice(rest, size=room, replace=False)) if room > 0 else rest[:0]]
        idx = np.sort(np.concatenate(chosen))
        idx = idx[np.argsort(s["s"][idx], kind="stable")]
    return {k: v[idx] for k, v in s.items()}


def _shares(sizes: list[int], total: int) -> list[int]:
    """Shares of ``total`` for groups of ``sizes`` (sum > total): as even as the groups allow
    (water-filling: what a small group leaves goes to the others)."""
    share, left = [0] * len(sizes), total
    open_ = [k for k, n in enumerate(sizes) if n > 0]
    while left > 0 and open_:
        each = max(1, left // len(open_))
        for k in list(open_):
            add = min(each, sizes[k] - share[k], left)
            share[k] += add
            left -= add
            if share[k] >= sizes[k]:
                open_.remove(k)
            if left == 0:
                break
    return share


def site_regions(obj, s: dict) -> np.ndarray:
    """(S,) the region of each site (centres ``c`` (S, 3), axes ``y``, widths ``w``): 1 + the index
    of the first annotated part name (the boxes of one name are one part: a bowl's opening) that
    one of its contacts (c ± w/2 along y) lies in, 0 for none. A capped site list shares itself
    out over the regions, so that a small part on a large body (the rim a bowl is held by, a
    spoon's neck) keeps its sites."""
    c, y, w = np.asarray(s["c"]), np.asarray(s["y"]), np.asarray(s["w"])
    contacts = np.concatenate([c - y * w[:, None] / 2, c + y * w[:, None] / 2])  # (2S, 3)
    names = list(dict.fromkeys(p.name for p in obj.parts))
    region = np.zeros(len(c), int)
    for part in obj.parts:
        inside = (point_obb_distance(contacts, part.center, part.R, part.size / 2) <= 0).reshape(2, -1).any(axis=0)
        region[inside & (region == 0)] = names.index(part.name) + 1
    return region


def _pad_disc(r: float) -> np.ndarray:
    """37 points (G, 2) on three rings over a pad's disc of radius r."""
    disc = [np.zeros((1, 2))]
    for ring, n_ring in ((1, 6), (2, 12), (3, 18)):
        a = np.arange(n_ring) * 2 * np.pi / n_ring + ring * 0.3
        disc.append(np.column_stack([np.cos(a), np.sin(a)]) * r * ring / 3)
    return np.vstack(disc)


def _cast_pads(obj, gripper, cfg, nrm, disc, c, y, w):
    """Cast the pad disc of each site (c (S, 3), axis y (S, 3), width w (S,)) both ways along y.

    Returns a dict of per-site arrays: support (S, G), t1/t2 (S, G) outermost hit distances,
    valid1/valid2 (S, G), faces f1/f2 (S,) of the centre rays, offsets (S, G, 3), origins (S, G, 3).
    """
    S, G = len(c), len(disc)
    u = any_perpendicular(y)
    v = np.cross(y, u)
    offs = disc[None, :, 0, None] * u[:, None] + disc[None, :, 1, None] * v[:, None]  # (S, G, 3)
    o = (c[:, None] + offs).reshape(-1, 3)
    yy = np.repeat(y, G, axis=0)
    origins = np.vstack([o, o])
    dirs = np.vstack([-yy, yy])
    reach = np.tile(np.repeat(w / 2 + gripper.clearance + cfg.contact_tol, G), 2)
    ray, t, facing, tri = ray_hits(obj, origins, dirs, nrm)
    inr = (t > -1e-6) & (t <= reach[ray])
    ray, t, facing, tri = ray[inr], t[inr], facing[inr], tri[inr]
    R = len(origins)
    tmax = np.full(R, -np.inf)
    np.maximum.at(tmax, ray, t)
    outer = np.isclose(t, tmax[ray])
    best_face = -np.ones(R, int)
    best_face[ray[outer]] = tri[outer]
    best_facing = np.full(R, -1.0)
    best_facing[ray[outer]] = facing[outer]
    # a pad rests on bumps: a ray supports it where the surface faces it within cfg.pad_facing_deg;
    # the antipodal test uses the patch's mean normal (measure_pads)
    valid = (best_face >= 0) & (best_facing > np.cos(np.radians(cfg.pad_facing_deg)))
    t1, t2 = tmax[:R // 2].reshape(S, G), tmax[R // 2:].reshape(S, G)
    v1, v2 = valid[:R // 2].reshape(S, G), valid[R // 2:].reshape(S, G)
    centre_ok = v1[:, 0] & v2[:, 0]
    with np.errstate(invalid="ignore"):
        flat = (np.abs(t1 - t1[:, [0]]) <= cfg.contact_tol) & (np.abs(t2 - t2[:, [0]]) <= cfg.contact_tol)
    support = v1 & v2 & flat & centre_ok[:, None]
    fn = nrm[np.maximum(best_face, 0)]
    n1 = unit(np.einsum("sg,sgj->sj", support, fn[:R // 2].reshape(S, G, 3)))
    n2 = unit(np.einsum("sg,sgj->sj", support, fn[R // 2:].reshape(S, G, 3)))
    return {"support": support, "t1": t1, "t2": t2, "centre_ok": centre_ok, "n1": n1, "n2": n2,
            "offs": offs, "origins": o.reshape(S, G, 3)}


def measure_pads(obj: ObjectModel, gripper: GripperSpec, cfg: GraspConfig, s: dict,
                 funnel: Funnel, budget: Budget | None = None) -> tuple[Sites, Funnel]:
    """Re-measure each site's contacts by casting along the closing axis over the pad's disc.

    Rejects sites over holes, edges and stray fragments; measures the supported pad area, the true
    width and the contact normals. A site whose supported rays are off-centre (a ray site near the
    edge of a thin blade or rim) is moved to their centroid and measured again; the better of the
    two placements is kept.
    """
    nrm = smoothed_normals(obj, cfg.normal_smoothing_rings, cfg.smooth_max_angle_deg)
    S = len(s["w"])
    r = pad_radius(gripper)
    disc = _pad_disc(r)
    y = s["y"]
    m = _cast_pads(obj, gripper, cfg, nrm, disc, s["c"], y, s["w"])
    if budget is not None:
        budget.check("pad contact")
    frac = m["support"].mean(axis=1)
    # second placement: centred on the supported part of the disc, axis along the mean of the two
    # contact normals (a ray site's axis is one noisy sample normal)
    cnt = m["support"].sum(axis=1)
    shift = np.einsum("sg,sgj->sj", m["support"], m["offs"]) / np.maximum(cnt, 1)[:, None]
    y2 = unit(m["n2"] - m["n1"])
    y2 = np.where((np.einsum("ij,ij->i", y2, y) > np.cos(np.radians(cfg.antipodal_tol_deg)))[:, None], y2, y)
    turn = np.einsum("ij,ij->i", y2, y) < np.cos(np.radians(2.0))
    off_centre = np.linalg.norm(shift, axis=1) > 0.1 * r
    k = np.flatnonzero(m["centre_ok"] & (frac < 0.95) & (turn | off_centre))
    if len(k):
        oc = m["origins"][k, 0] + shift[k]
        c2 = oc + 0.5 * (m["t2"][k, 0] - m["t1"][k, 0])[:, None] * y[k]
        m2 = _cast_pads(obj, gripper, cfg, nrm, disc, c2, y2[k], s["w"][k])
        better = m2["support"].mean(axis=1) > frac[k]
        kb = k[better]
        for key in m:
            m[key][kb] = m2[key][better]
        y = y.copy()
        y[kb] = y2[kb]
    support, t1, t2 = m["support"], m["t1"], m["t2"]
    centre_ok = m["centre_ok"]
    overlap = support.mean(axis=1) * np.pi * r * r
    big = overlap >= cfg.min_pad_area
    width = np.where(support, t1, -np.inf).max(1) + np.where(support, t2, -np.inf).max(1)
    width_ok = (width >= gripper.min_opening) & (width <= gripper.max_opening)
    n1, n2 = m["n1"], m["n2"]
    par = np.arccos(np.clip(-np.einsum("ij,ij->i", n1, n2), -1, 1))
    par_ok = par <= np.radians(cfg.antipodal_tol_deg)
    ok = centre_ok & big & width_ok & par_ok
    funnel = funnel.add("pad contact", "sites", S, int(ok.sum()),
                        no_contact_along_closing_axis=int((~centre_ok).sum()),
                        pad_support_too_small=int((centre_ok & ~big).sum()),
                        width_outside_opening=int((centre_ok & big & ~width_ok).sum()),
                        normals_not_opposite=int((centre_ok & big & width_ok & ~par_ok).sum()))
    k = np.flatnonzero(ok)
    oc = m["origins"][k, 0]
    c1 = oc - t1[k, 0, None] * y[k]
    c2 = oc + t2[k, 0, None] * y[k]
    sites = Sites(centres=0.5 * (c1 + c2), axes=y[k], widths=width[k], facet_ids=s["f"][k],
                  contacts=np.stack([c1, c2], axis=1), normals=np.stack([n1[k], n2[k]], axis=1),
                  overlap=overlap[k], parallel_err=par[k], source=s["s"][k])
    return sites, funnel
