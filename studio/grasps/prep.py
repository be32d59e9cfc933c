"""Per-object structures for grasp planning, built once and cached on the ``ObjectModel``.

Smoothed normals, planar facets, surface samples (with a KD-tree), the ray caster and the exact
collision BVH. Each is built lazily on first use and kept in ``obj.cache`` (``cached``: under the object's lock).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from ..config import load_planner_config
from ..geometry import unit
from ..objects.model import ObjectModel


@dataclass(frozen=True)
class Facets:
    """Planar facets: ``labels`` (F_faces,) facet id per face or -1; per facet (K rows): ``normals``
    (K, 3) area-weighted unit normals, ``centroids`` (K, 3), ``areas`` (K,) [m^2]."""

    labels: np.ndarray
    normals: np.ndarray
    centroids: np.ndarray
    areas: np.ndarray
    radii: np.ndarray  # (K,) max distance of a facet vertex from its centroid [m]


@dataclass(frozen=True)
class Samples:
    """Surface samples: ``points`` (M, 3), outward unit ``normals`` (M, 3), ``faces`` (M,), KD-tree."""

    points: np.ndarray
    normals: np.ndarray
    faces: np.ndarray
    tree: cKDTree
    spacing: float


def cached(obj: ObjectModel, key, build):
    """``obj.cache[key]``, built by ``build()`` on first use while holding the object's lock (two
    threads never build one object's structures at once; other objects' are not held up)."""
    hit = obj.cache.get(key)
    if hit is not None:
        return hit
    with obj.lock:
        if key not in obj.cache:
            obj.cache[key] = build()
        return obj.cache[key]


def _smooth_angle(max_angle_deg: float | None) -> float:
    """[deg] the given smoothing angle, or the planner config's ``grasps.smooth_max_angle_deg``."""
    return load_planner_config().grasps.smooth_max_angle_deg if max_angle_deg is None else float(max_angle_deg)


def face_adjacency_matrix(obj: ObjectModel, max_angle_deg: float | None = None) -> sp.csr_matrix:
    """Sparse (F, F) adjacency over edges whose two faces differ by less than ``max_angle_deg``
    (default ``grasps.smooth_max_angle_deg``): normals are never averaged across real edges."""
    angle = _smooth_angle(max_angle_deg)

    def build():
        adj = obj.mesh.face_adjacency
        fn = obj.mesh.face_normals
        adj = adj[np.einsum("ij,ij->i", fn[adj[:, 0]], fn[adj[:, 1]]) > np.cos(np.radians(angle))]
        n = len(obj.mesh.faces)
        data = np.ones(len(adj) * 2)
        rows = np.concatenate([adj[:, 0], adj[:, 1]])
        cols = np.concatenate([adj[:, 1], adj[:, 0]])
        return sp.csr_matrix((data, (rows, cols)), shape=(n, n))
    return cached(obj, ("adjacency", angle), build)


def smoothed_normals(obj: ObjectModel, rings: int, max_angle_deg: float | None = None) -> np.ndarray:
    """Face normals (F, 3) averaged, area-weighted, over ``rings`` rings of edge neighbours (across
    edges gentler than ``max_angle_deg``, see ``face_adjacency_matrix``)."""
    angle = _smooth_angle(max_angle_deg)

    def build():
        m = obj.mesh
        n = m.face_normals * m.area_faces[:, None]
        A = face_adjacency_matrix(obj, angle)
        for _ in range(rings):
            n = n + A @ n
        out = unit(n)
        bad = np.linalg.norm(out, axis=1) < 0.5
        out[bad] = m.face_normals[bad]
        return out
    return cached(obj, ("normals", rings, angle), build)


def planar_facets(obj: ObjectModel, angle_tol_deg: float, rings: int, min_area: float,
                  max_angle_deg: float | None = None) -> Facets:
    """Cluster coplanar triangles into facets.

    Faces join across an edge when their smoothed normals differ by less than the tolerance; each
    connected group keeps the faces within the tolerance of its area-weighted mean normal. Groups
    whose kept area is below ``min_area`` or under 70 % of their area (curved patches) are dropped.
    ``max_angle_deg``: the normals' smoothing angle (``smoothed_normals``).
    """
    angle = _smooth_angle(max_angle_deg)

    def build():
        m = obj.mesh
        nrm = smoothed_normals(obj, rings, angle)
        cos_tol = np.cos(np.radians(angle_tol_deg))
        adj = m.face_adjacency
        ok = np.einsum("ij,ij->i", nrm[adj[:, 0]], nrm[adj[:, 1]]) > np.cos(np.radians(angle_tol_deg / 2))
        nf = len(m.faces)
        g = sp.csr_matrix((np.ones(int(ok.sum())), (adj[ok, 0], adj[ok, 1])), shape=(nf, nf))
        _, comp = connected_components(g, directed=False)
        area = m.area_faces
        k = comp.max() + 1
        mean = np.zeros((k, 3))
        np.add.at(mean, comp, nrm * area[:, None])
        mean = unit(mean)
        keep = np.einsum("ij,ij->i", nrm, mean[comp]) > cos_tol
        kept_area = np.bincount(comp, weights=area * keep, minlength=k)
        total_area = np.bincount(comp, weights=area, minlength=k)
        good = (kept_area >= min_area) & (kept_area >= 0.7 * total_area)
        remap = -np.ones(k, dtype=np.int64)
        remap[good] = np.arange(int(good.sum()))
        labels = np.where(keep, remap[comp], -1)
        K = int(good.sum())
        sel = labels >= 0
        areas = np.bincount(labels[sel], weights=area[sel], minlength=K)
        normals = np.zeros((K, 3))
        np.add.at(normals, labels[sel], m.face_normals[sel] * area[sel, None])
        cents = np.zeros((K, 3))
        np.add.at(cents, labels[sel], m.triangles_center[sel] * area[sel, None])
        cents = cents / np.maximum(areas, 1e-15)[:, None]
        radii = np.zeros(K)
        fl = np.repeat(labels[sel], 3)
        dist = np.linalg.norm(m.triangles[sel].reshape(-1, 3) - cents[fl], axis=1)
        np.maximum.at(radii, fl, dist)
        return Facets(labels, unit(normals), cents, areas, radii)
    return cached(obj, ("facets", angle_tol_deg, rings, min_area, angle), build)


def surface_samples(obj: ObjectModel, spacing: float, rings: int, seed: int = 0,
                    max_angle_deg: float | None = None) -> Samples:
    """About one sample per ``spacing``^2 of surface (capped at 60k), with smoothed normals
    (``rings``, ``max_angle_deg``: see ``smoothed_normals``)."""
    angle = _smooth_angle(max_angle_deg)

    def build():
        m = obj.mesh
        count = int(np.clip(m.area / spacing**2, 200, 60_000))
        rng = np.random.default_rng(seed)
        # stratified: area-proportional face choice, uniform barycentric points
        cdf = np.cumsum(m.area_faces)
        faces = np.searchsorted(cdf, rng.random(count) * cdf[-1]).clip(0, len(m.faces) - 1)
        r1, r2 = rng.random((2, count))
        s1 = np.sqrt(r1)
        tri = m.triangles[faces]
        pts = (1 - s1)[:, None] * tri[:, 0] + (s1 * (1 - r2))[:, None] * tri[:, 1] + (s1 * r2)[:, None] * tri[:, 2]
        nrm = smoothed_normals(obj, rings, angle)[faces]
        return Samples(pts, nrm, faces, cKDTree(pts), spacing)
    return cached(obj, ("samples", spacing, rings, seed, angle), build)


def ray_caster(obj: ObjectModel):
    """trimesh's ray intersector (Embree when available), built once."""
    return cached(obj, "rays", lambda: obj.mesh.ray)


def fcl_object(obj: ObjectModel):
    """An exact-collision BVH of the mesh (python-fcl), built once."""
    def build():
        import fcl

        bvh = fcl.BVHModel()
        bvh.beginModel(len(obj.mesh.vertices), len(obj.mesh.faces))
        bvh.addSubModel(np.asarray(obj.mesh.vertices, float), np.asarray(obj.mesh.faces, np.int32))
        bvh.endModel()
        return fcl.CollisionObject(bvh, fcl.Transform())
    return cached(obj, "fcl", build)


def ray_hits(obj: ObjectModel, origins: np.ndarray, directions: np.ndarray, face_normals: np.ndarray):
    """All hits of rays (R, 3): ``(ray_index (H,), distance t (H,), hit normal·direction (H,), face (H,))``.

    ``face_normals`` (F, 3) are the normals used for the facing value (smoothed ones on scans).
    """
    rc = ray_caster(obj)
    if len(origins) == 0:
        return np.zeros(0, int), np.zeros(0), np.zeros(0), np.zeros(0, int)
    locs, idx_ray, idx_tri = rc.intersects_location(origins, directions, multiple_hits=True)
    t = np.einsum("ij,ij->i", locs - origins[idx_ray], directions[idx_ray])
    facing = np.einsum("ij,ij->i", face_normals[idx_tri], directions[idx_ray])
    return idx_ray, t, facing, idx_tri
