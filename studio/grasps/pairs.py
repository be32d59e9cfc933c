"""Which facet pairs go on to the overlap test, and how the others are counted in the funnel.

A pair (i, j) of wide facets goes on when its normals are nearly opposite (``antipodal_tol_deg``),
the distance between them along the closing axis is within the gripper's opening, and their
projected discs meet (the paper's tests, unchanged). Up to ``all_pairs_facets`` facets every pair
is tested, in chunks (memory bounded), and counted by cause as before. Past it, the pairs are
found by a spatial search, output-sensitive instead of quadratic: a pair that can pass has
``|c_j - c_i|^2 <= max_opening^2 + (r_i + r_j)^2`` (Pythagoras on its width and its discs) and
``|n_i + n_j| <= sqrt(2 - 2 cos tol)``, so per class of facet radius (powers of two) one KD-tree
over (centroid, lambda * normal) answers a ball query per facet with exactly those pairs and a few
more (tested as above); the opposite-normal pairs are counted by a dual-tree count on the normals;
pairs counted but not listed are "too far apart". The number listed is counted first
(``return_length``) and refused past ``max_facet_pairs``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from ..budget import Budget
from ..config import GraspConfig, GripperSpec
from ..geometry import unit
from .prep import Facets

CHUNK = 1 << 20  # [pairs] tested at a time (~100 MB of temporaries)


@dataclass(frozen=True)
class Pairs:
    """Facet pairs for the overlap test: i, j (P,) facet numbers (i < j, ascending as all pairs are
    listed), y (P, 3) closing axes, d (P,) widths [m]; ``entered`` all pairs, ``died`` {cause: n}
    before the overlap test, ``tested``: pairs the overlap test answers for (failing it or the
    projected discs)."""

    i: np.ndarray
    j: np.ndarray
    y: np.ndarray
    d: np.ndarray
    entered: int
    tested: int
    died: dict = field(default_factory=dict)


def _test(fac: Facets, i: np.ndarray, j: np.ndarray, gripper: GripperSpec, cos_tol: float):
    """The paper's tests on pairs (i, j): (opp (P,), within (among opp), meet (among within), y, d)."""
    opp = np.einsum("ij,ij->i", fac.normals[i], fac.normals[j]) < -cos_tol
    i, j = i[opp], j[opp]
    y = unit(fac.normals[j] - fac.normals[i])
    d = np.einsum("ij,ij->i", fac.centroids[j] - fac.centroids[i], y)
    within = (d >= gripper.min_opening) & (d <= gripper.max_opening)
    i, j, y, d = i[within], j[within], y[within], d[within]
    sep = fac.centroids[j] - fac.centroids[i]
    sep -= np.einsum("ij,ij->i", sep, y)[:, None] * y
    meet = np.linalg.norm(sep, axis=1) <= fac.radii[i] + fac.radii[j]
    return opp, within, meet, (i[meet], j[meet], y[meet], d[meet])


def facet_pairs(fac: Facets, idx: np.ndarray, gripper: GripperSpec, cfg: GraspConfig, budget: Budget) -> Pairs:
    """The pairs of the facets ``idx`` (ascending) that go on to the overlap test."""
    K = len(idx)
    if K <= cfg.all_pairs_facets:
        return _all_pairs(fac, idx, gripper, cfg, budget)
    return _near_pairs(fac, idx, gripper, cfg, budget)


def _concat(parts: list, n: int) -> tuple[np.ndarray, ...]:
    if not parts:
        return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros((0, 3)), np.zeros(0)
    return tuple(np.concatenate([p[k] for p in parts]) for k in range(n))


def _all_pairs(fac, idx, gripper, cfg, budget) -> Pairs:
    """Every pair, in the order of ``np.triu_indices``, CHUNK pairs at a time."""
    K = len(idx)
    cos_tol = np.cos(np.radians(cfg.antipodal_tol_deg))
    n_opp = n_within = n_kept = 0
    kept = []
    a = 0
    while a < K - 1:
        rows_left = K - 1 - np.arange(a, K - 1)  # pairs per row
        b = a + max(1, int(np.searchsorted(np.cumsum(rows_left), CHUNK, side="right")))
        rows = np.arange(a, min(b, K - 1))
        n = K - 1 - rows
        ii = np.repeat(rows, n)
        jj = np.arange(int(n.sum())) - np.repeat(np.cumsum(n) - n, n) + np.repeat(rows + 1, n)
        opp, within, meet, out = _test(fac, idx[ii], idx[jj], gripper, cos_tol)
        n_opp, n_within, n_kept = n_opp + int(opp.sum()), n_within + int(within.sum()), n_kept + int(meet.sum())
        budget.allow("facet pairs whose projected discs meet", n_kept, cfg.max_facet_pairs, "grasps.max_facet_pairs",
                     "the mesh repeats or overlays its faces too often")
        kept.append(out)
        budget.check("facet pairs")
        a = int(rows[-1]) + 1
    i, j, y, d = _concat(kept, 4)
    n_pairs = K * (K - 1) // 2
    return Pairs(i, j, y, d, n_pairs, n_within, {"normals_not_opposite": n_pairs - n_opp,
                                                  "width_outside_opening": n_opp - n_within})


def _near_pairs(fac, idx, gripper, cfg, budget) -> Pairs:
    """The pairs near each other with nearly opposite normals, by radius class (see the module)."""
    K = len(idx)
    cos_tol = np.cos(np.radians(cfg.antipodal_tol_deg))
    eta = float(np.sqrt(max(2 - 2 * cos_tol, 0.0)))
    c, n, r = fac.centroids[idx], fac.normals[idx], fac.radii[idx]
    w = float(gripper.max_opening)
    cls = np.floor(np.log2(np.maximum(r, 1e-9))).astype(np.int64)
    plans = []
    for q in np.unique(cls):
        members = np.flatnonzero(cls == q)
        R = float(r[members].max())
        rho = float(np.hypot(w, 2 * R))
        lam = rho / max(eta, 1e-9)
        tree = cKDTree(np.hstack([c[members], lam * n[members]]))
        query = np.hstack([c, -lam * n])
        radius = np.sqrt(w ** 2 + (r + R) ** 2 + rho ** 2) * (1 + 1e-9) + 1e-12
        plans.append((members, tree, query, radius))
    listed = sum(int(t.query_ball_point(qy, rad, return_length=True).sum()) for _, t, qy, rad in plans) // 2
    budget.allow("facet pairs near each other", listed, cfg.max_facet_pairs, "grasps.max_facet_pairs",
                 "the mesh holds too many facets close together with opposite normals")
    budget.check("facet pairs (spatial search)")
    ii_all, jj_all = [], []
    step = max(1, CHUNK // max(1, 2 * listed // K + 1))
    for members, tree, query, radius in plans:
        for a in range(0, K, step):
            hits = tree.query_ball_point(query[a:a + step], radius[a:a + step])
            lens = np.fromiter((len(h) for h in hits), np.int64, len(hits))
            ii = np.repeat(np.arange(a, a + len(hits)), lens)
            jj = members[np.fromiter((x for h in hits for x in h), np.int64, int(lens.sum()))]
            ii_all.append(ii[jj > ii])
            jj_all.append(jj[jj > ii])
            budget.check("facet pairs (spatial search)")
    ii, jj = np.concatenate(ii_all), np.concatenate(jj_all)
    order = np.lexsort((jj, ii))
    ii, jj = ii[order], jj[order]
    dc = c[jj] - c[ii]
    near = np.einsum("ij,ij->i", dc, dc) <= w ** 2 + (r[ii] + r[jj]) ** 2
    opp, within, meet, (i, j, y, d) = _test(fac, idx[ii[near]], idx[jj[near]], gripper, cos_tol)
    budget.check("facet pairs (counting)")
    n_pairs = K * (K - 1) // 2
    # ordered pairs (i, j), i != j, counted twice; copies of one normal weigh as many (a tree of copies
    # cannot split them: its leaves would compare every pair)
    un, mult = np.unique(n, axis=0, return_counts=True)
    w8 = mult.astype(float)
    n_opp = int(round(cKDTree(un).count_neighbors(cKDTree(-un), eta, weights=(w8, w8)))) // 2
    n_opp = max(n_opp, int(opp.sum()))
    return Pairs(i, j, y, d, n_pairs, int(within.sum()),
                 {"normals_not_opposite": n_pairs - n_opp, "too_far_apart": n_opp - int(opp.sum()),
                  "width_outside_opening": int(opp.sum()) - int(within.sum())})
