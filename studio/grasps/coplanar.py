"""Duplicated and overlapping coplanar facets merged into one, before facets are paired.

A mesh that repeats its geometry (the same faces twice, instanced copies stacked in one place, a
face split into overlapping pieces) gives ``planar_facets`` one facet per copy: N copies of a box
are 6N facets and (3N)^2 antipodal pairs with the same overlap. Facets on one plane (normals within
``coplanar_merge_deg``, offsets within ``coplanar_merge_distance``) whose outlines overlap by more
than that distance are one facet here. Facets that only touch, or lie apart on one plane (the
instances of a flat grid, two feet of a stool), stay apart, so a mesh without duplicated geometry
keeps its facets and their numbers.

Near-linear: plane cells hashed by normal and offset (a KD-tree links neighbouring cells, each
with at most 80 neighbours), then per plane one union of the members' outlines shrunk by the
distance (GEOS, n log n); a member belongs to the part of the union that holds it.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import scipy.sparse as sp
import shapely
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from ..budget import Budget
from ..config import GraspConfig
from ..geometry import any_perpendicular, unit
from .prep import Facets


def facet_faces(fac: Facets) -> tuple[np.ndarray, np.ndarray]:
    """(order (F_kept,), start (K + 1,)): the faces of facet k are ``order[start[k]:start[k + 1]]``,
    ascending (as ``np.flatnonzero(fac.labels == k)``), without a pass over every face per facet."""
    order = np.argsort(fac.labels, kind="stable")
    order = order[fac.labels[order] >= 0]
    start = np.searchsorted(fac.labels[order], np.arange(len(fac.areas) + 1))
    return order, start


def _plane_groups(fac: Facets, cfg: GraspConfig) -> np.ndarray:
    """(K,) a plane group per facet: cells of the merge tolerances, neighbouring cells joined."""
    offsets = np.einsum("ij,ij->i", fac.normals, fac.centroids)
    key = np.column_stack([fac.normals / np.radians(cfg.coplanar_merge_deg), offsets / cfg.coplanar_merge_distance])
    cells, inv = np.unique(np.floor(key).astype(np.int64), axis=0, return_inverse=True)
    pairs = cKDTree(cells.astype(float)).query_pairs(1.0, p=np.inf, output_type="ndarray")
    g = sp.coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(cells),) * 2)
    _, comp = connected_components(g, directed=False)
    return comp[inv.ravel()]


def _clusters(tri: np.ndarray, order: np.ndarray, start: np.ndarray, members: np.ndarray, normal: np.ndarray,
              eps: float) -> np.ndarray:
    """(M,) a cluster label per member facet of one plane (the lowest member's index in ``members``
    for every member of a cluster). Each member's triangles, projected on the plane and shrunk by
    ``eps``, are united (GEOS); members whose shrunk triangles fall in one part of the union overlap
    by more than 2 eps (facets that only touch fall apart once shrunk)."""
    M = len(members)
    counts = start[members + 1] - start[members]
    faces = np.concatenate([order[start[k]:start[k + 1]] for k in members])
    owner = np.repeat(np.arange(M), counts)
    u = any_perpendicular(normal[None])[0]
    t = tri[faces] @ np.stack([u, np.cross(normal, u)], axis=1)  # (T, 3, 2)
    shrunk = shapely.buffer(shapely.polygons(np.concatenate([t, t[:, :1]], axis=1)), -eps)
    alive = ~shapely.is_empty(shrunk)
    label = np.arange(M)
    if len(np.unique(owner[alive])) < 2:
        return label
    parts = shapely.get_parts(shapely.union_all(shrunk[alive]))
    where, part = shapely.STRtree(parts).query(shapely.point_on_surface(shrunk[alive]), predicate="within")
    # members and parts as one graph: a member joins the parts its triangles lie in
    g = sp.coo_matrix((np.ones(len(where)), (owner[alive][where], M + part)), shape=(M + len(parts),) * 2)
    _, comp = connected_components(g, directed=False)
    low = np.full(comp.max() + 1, M)
    np.minimum.at(low, comp[:M], np.arange(M))
    return low[comp[:M]]


def _exact_copies(fac: Facets, members: np.ndarray) -> np.ndarray:
    """(M,) for members of one plane: the lowest member index with the same centroid, normal and
    area (to 0.1 um, 1e-6, 1e-12 m^2): repeated faces, caught without any geometry."""
    key = np.column_stack([np.round(fac.centroids[members] / 1e-7), np.round(fac.normals[members] * 1e6),
                           np.round(fac.areas[members] / 1e-12)]).astype(np.int64)
    _, first, inv = np.unique(key, axis=0, return_index=True, return_inverse=True)
    return first[inv.ravel()]


def merge_coplanar(fac: Facets, triangles: np.ndarray, cfg: GraspConfig, budget: Budget) -> tuple[Facets, int]:
    """``fac`` with each cluster of overlapping coplanar facets merged into its lowest-numbered
    member (numbers kept in order), and how many facets were merged away. ``triangles``: the
    mesh's (F, 3, 3). Unchanged (the same object) when no facets overlap."""
    K = len(fac.areas)
    if K < 2:
        return fac, 0
    group = _plane_groups(fac, cfg)
    budget.check("merging coplanar facets")
    shared = np.flatnonzero(np.bincount(group)[group] > 1)
    if not len(shared):
        return fac, 0
    order, start = facet_faces(fac)
    rep = np.arange(K)  # each facet's representative: the lowest member of its cluster
    by_group = shared[np.argsort(group[shared], kind="stable")]
    for members in np.split(by_group, np.flatnonzero(np.diff(group[by_group])) + 1):
        budget.check("merging coplanar facets")
        normal = unit(np.sum(fac.normals[members] * fac.areas[members, None], axis=0))
        copy = _exact_copies(fac, members)
        first = np.unique(copy)  # one of each set of exact copies goes on to the overlap test
        label = _clusters(triangles, order, start, members[first], normal, cfg.coplanar_merge_distance)
        low = members[first][label]  # (members are ascending: the lowest member of each cluster)
        rep[members] = low[np.searchsorted(first, copy)]
    if np.all(rep == np.arange(K)):
        return fac, 0
    return _merged(fac, rep, triangles, order, start), int(K - len(np.unique(rep)))


def _merged(fac: Facets, rep: np.ndarray, triangles: np.ndarray, order: np.ndarray, start: np.ndarray) -> Facets:
    """The facets with every member replaced by its representative ``rep`` (K,), renumbered in order."""
    keep = np.unique(rep)
    new = np.searchsorted(keep, rep)  # (K,) the new number of each old facet
    normals, cents = fac.normals[keep].copy(), fac.centroids[keep].copy()
    areas, radii = fac.areas[keep].copy(), fac.radii[keep].copy()
    by_new = np.argsort(new, kind="stable")
    first = np.searchsorted(new[by_new], np.arange(len(keep) + 1))
    for k2 in np.flatnonzero(np.diff(first) > 1):  # (a facet merged with none keeps its numbers bit for bit)
        olds = by_new[first[k2]:first[k2 + 1]]
        w = fac.areas[olds, None]
        normals[k2] = unit(np.sum(fac.normals[olds] * w, axis=0))
        cents[k2] = np.sum(fac.centroids[olds] * w, axis=0) / max(float(w.sum()), 1e-15)
        t = triangles[np.concatenate([order[start[k]:start[k + 1]] for k in olds])]
        u = any_perpendicular(normals[k2][None])[0]
        t2 = t @ np.stack([u, np.cross(normals[k2], u)], axis=1)
        tris = shapely.polygons(np.concatenate([t2, t2[:, :1]], axis=1))
        areas[k2] = shapely.union_all(shapely.buffer(tris, 1e-7)).area  # the union: copies count once
        radii[k2] = float(np.linalg.norm(t.reshape(-1, 3) - cents[k2], axis=1).max())
    labels = np.where(fac.labels >= 0, new[np.maximum(fac.labels, 0)], -1)
    return replace(fac, labels=labels, normals=normals, centroids=cents, areas=areas, radii=radii)
