"""The paper's grasp sites on planar facets: antipodal pairs whose projections overlap, with a grid of
sites over large overlaps.

Facets come from ``prep.planar_facets``, duplicated and overlapping coplanar ones merged
(``coplanar``); the pairs that can overlap are found by ``pairs.facet_pairs`` (all pairs while few,
a spatial search past ``all_pairs_facets``); each is then intersected as polygons (shapely). Every
loop watches the search's ``Budget``; raw sites are counted before a grid is built.
"""

from __future__ import annotations

import numpy as np
import shapely
import shapely.affinity

from ..budget import Budget
from ..config import GraspConfig, GripperSpec
from ..geometry import any_perpendicular, unit
from ..objects.model import ObjectModel
from .coplanar import facet_faces, merge_coplanar
from .funnel import Funnel
from .pairs import facet_pairs
from .prep import Facets, cached, planar_facets


def pad_radius(gripper: GripperSpec) -> float:
    return 0.5 * min(gripper.finger.size[0], gripper.pad_length)


def _raw(c, y, w, fid, src):
    return {"c": np.asarray(c, float).reshape(-1, 3), "y": np.asarray(y, float).reshape(-1, 3),
            "w": np.asarray(w, float).ravel(), "f": np.asarray(fid, int).reshape(-1, 2),
            "s": np.full(len(np.asarray(w).ravel()), src, int)}


def merged_facets(obj: ObjectModel, cfg: GraspConfig, budget: Budget) -> tuple[Facets, int]:
    """The object's planar facets with overlapping coplanar ones merged, and how many were merged
    away (built once per object and config)."""
    def build():
        fac = planar_facets(obj, cfg.facet_angle_tol_deg, cfg.normal_smoothing_rings, cfg.min_facet_area,
                            cfg.smooth_max_angle_deg)
        budget.check("planar facets")
        return merge_coplanar(fac, obj.mesh.triangles, cfg, budget)
    key = ("merged_facets", cfg.facet_angle_tol_deg, cfg.normal_smoothing_rings, cfg.min_facet_area,
           cfg.smooth_max_angle_deg, cfg.coplanar_merge_deg, cfg.coplanar_merge_distance)
    return cached(obj, key, build)


def facet_pair_sites(obj: ObjectModel, gripper: GripperSpec, cfg: GraspConfig, funnel: Funnel, budget: Budget):
    """The paper's method on planar facets, with a grid of sites over large overlaps."""
    fac, n_merged = merged_facets(obj, cfg, budget)
    r_pad = pad_radius(gripper)
    # a facet narrower than half a pad is a strip of a curved surface: the ray pairs cover those
    wide = fac.areas / np.maximum(2 * fac.radii, 1e-9) >= 0.5 * r_pad
    idx = np.flatnonzero(wide)
    funnel = funnel.add("facets", "facets", len(fac.areas) + n_merged, len(idx), duplicated_or_overlapping=n_merged,
                        narrower_than_half_a_pad=len(fac.areas) - len(idx))
    pairs = facet_pairs(fac, idx, gripper, cfg, budget)
    sites, n_overlap, n_sites = [], 0, 0
    used = []
    for a, b, ya, da in zip(pairs.i, pairs.j, pairs.y, pairs.d):
        budget.check("facet pairs (overlaps)")
        out = _pair_overlap(obj, fac, a, b, ya, cfg, r_pad, budget, n_sites)
        if out is not None:
            used += [a, b]
            n_overlap += 1
            n_sites += len(out)
            sites.append(_raw(out, np.tile(ya, (len(out), 1)), np.full(len(out), da),
                              np.tile([a, b], (len(out), 1)), 0))
    funnel = funnel.add("facet pairs", "pairs", pairs.entered, n_overlap, **pairs.died,
                        overlap_too_small=pairs.tested - n_overlap)
    return sites, funnel, fac.labels, np.unique(np.array(used, int))


def _facet_polygon(obj: ObjectModel, fac: Facets, k: int, U: np.ndarray):
    """Facet k's outline projected onto the plane with basis U (3, 2) (along the pair's axis).

    The outline is built once per facet in its own plane (cached on the object); each pair maps it
    with the affine map between the two planes, which is exact for a planar facet.
    """
    polys = obj.cache.setdefault(("facet_polygons", id(fac)), {})
    if k not in polys:
        order, start = cached(obj, ("facet_faces", id(fac)), lambda: facet_faces(fac))
        Uk = np.stack([any_perpendicular(fac.normals[k][None])[0], np.zeros(3)], axis=1)
        Uk[:, 1] = np.cross(fac.normals[k], Uk[:, 0])
        polys[k] = (_outline(obj.mesh.triangles[order[start[k]:start[k + 1]]] @ Uk, fac.areas[k]), Uk)
    poly, Uk = polys[k]
    # p = uv_k Uk^T + (c·n) n on the facet's plane, so p U = uv_k (Uk^T U) + (c·n)(n U)
    M = Uk.T @ U
    off = float(fac.centroids[k] @ fac.normals[k]) * (fac.normals[k] @ U)
    return shapely.affinity.affine_transform(poly, [M[0, 0], M[1, 0], M[0, 1], M[1, 1], off[0], off[1]])


def _outline(tri: np.ndarray, area: float):
    """A polygon covering triangles tri (T, 3, 2) in their plane."""
    pts = shapely.MultiPoint(tri.reshape(-1, 2))
    hull = pts.convex_hull
    if hull.area > 0 and area / hull.area >= 0.85:  # convex (scan noise adds ~10 % area)
        return hull
    if len(tri) > 64:  # large non-convex facet: a concave hull of its vertices
        return shapely.concave_hull(pts, ratio=0.03).buffer(0)
    polys = shapely.polygons(np.concatenate([tri, tri[:, :1]], axis=1))
    return shapely.union_all(shapely.buffer(polys, 1e-5)).buffer(0)


def _pair_overlap(obj, fac, a, b, y, cfg: GraspConfig, r_pad: float, budget: Budget, n_sites: int):
    """Site centres (n, 3) on the overlap of facets a and b projected along y, or None. ``n_sites``
    raw sites are listed already: the grid is counted against ``max_raw_sites`` before it is built."""
    u = any_perpendicular(y[None])[0]
    U = np.stack([u, np.cross(y, u)], axis=1)  # (3, 2) plane basis
    pa, pb = _facet_polygon(obj, fac, a, U), _facet_polygon(obj, fac, b, U)
    ov = pa.intersection(pb)
    if ov.is_empty or ov.area < cfg.min_overlap_area:
        return None
    mid = 0.5 * (fac.centroids[a] + fac.centroids[b]) @ y
    pts = [np.array(ov.centroid.coords[0]) if ov.contains(ov.centroid) else
           np.array(ov.representative_point().coords[0])]
    # grid aligned with the overlap's minimum rotated rectangle; erode by the pad radius, or by
    # less for narrow overlaps so that a long strip still gets a row of sites
    rect = np.array(ov.minimum_rotated_rectangle.exterior.coords)[:4]
    e1, e2 = rect[1] - rect[0], rect[2] - rect[1]
    short = min(np.linalg.norm(e1), np.linalg.norm(e2))
    inner = ov.buffer(-min(r_pad, 0.45 * short))
    if not inner.is_empty and inner.area > 0:
        a1, a2 = unit(e1), unit(e2)
        c0 = pts[0]
        ext = np.abs((np.array(inner.exterior.coords if inner.geom_type == "Polygon" else
                               shapely.get_coordinates(inner)) - c0) @ np.stack([a1, a2], 1)).max(0)
        g = cfg.site_grid_spacing
        n1, n2 = (2 * np.floor(e / g) + 1 for e in ext)
        budget.allow("raw grasp sites", n_sites + 1 + int(n1 * n2), cfg.max_raw_sites, "grasps.max_raw_sites",
                     "the facets' overlaps are too large for the site grid (grasps.site_grid_spacing)")
        k1 = np.arange(-np.floor(ext[0] / g), np.floor(ext[0] / g) + 1)
        k2 = np.arange(-np.floor(ext[1] / g), np.floor(ext[1] / g) + 1)
        K1, K2 = np.meshgrid(k1, k2)
        grid = c0 + g * (K1.ravel()[:, None] * a1 + K2.ravel()[:, None] * a2)
        grid = grid[shapely.contains_xy(inner, grid[:, 0], grid[:, 1])]
        grid = grid[np.linalg.norm(grid - c0, axis=1) > 1e-9]
        pts.extend(grid)
    uv = np.array(pts)
    return uv @ U.T + mid * y
