"""Parts proposed from the geometry alone, for the user to accept or edit (the studio's annotation
mode, *Suggest parts*). Three shapes are read; each proposal says which rule made it:

- **a long thing** (its oriented box at least 2.5× longer than wide): the cross-section profile along
  the long axis — the width and the thickness of each of 24 slices. The handle is the end third
  whose slices are most like a hand's grip (both extents between 8 and 45 mm, the thinner at least a
  quarter of the wider, steady along the run); the other end third is the business end: a hazard
  when it is thin (a blade, tines, a tip: under 6 mm thick somewhere), else functional. The robot is
  offered the middle (a ``robot`` part) when the handle and the business end leave one;
- **an upright container**: rays cast down from above that go more than a fifth of its height
  deep, into a space walled in on most sides, mark an opening; the proposal is a ``functional`` box
  over what is inside, floor to rim. A standing thing (at least 0.6× as tall as wide) with no such
  cavity gets a ``functional`` slab over its top tenth (a lid, a cap, a spout);
- **a protruding loop** (a mug's or a pitcher's handle): points of a horizontal slice that lie
  more than 1.3× the slice's median radius out from its middle, on one side; the proposal is a
  ``receiver`` box around them.

Nothing here is tuned to one object; ``bench/suggest.py`` measures the proposals against the
hand annotations of the real-scan development set (box overlap).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .model import ObjectModel

SLICES = 24
SAMPLES = 6000  # surface points the profiles are read from
GRIP = (0.008, 0.045)  # [m] a hand's grip: both extents of a handle's cross-section within this
THIN = 0.006  # [m] a business end thinner than this somewhere is a hazard (blade, tines, tip)


@dataclass(frozen=True)
class Suggestion:
    """A proposed part: name, role, centre (3,), size (3,), R (3, 3) in the object frame, and the rule."""

    name: str
    role: str
    center: np.ndarray
    size: np.ndarray
    R: np.ndarray
    why: str


def suggest_parts(obj: ObjectModel) -> list[Suggestion]:
    """Proposals for ``obj`` (see the module docstring); [] when no rule applies."""
    if len(obj.mesh.faces) < 4 or obj.mesh.area <= 0:
        return []
    import trimesh

    # points spread evenly over the surface (a scan's vertices are dense, a CAD model's are not)
    v = np.asarray(trimesh.sample.sample_surface(obj.mesh, SAMPLES, seed=0)[0], float)
    obb = obj.mesh.bounding_box_oriented
    T, ext = np.asarray(obb.primitive.transform, float), np.asarray(obb.primitive.extents, float)
    order = np.argsort(-ext)
    R = T[:3, :3][:, order].copy()  # columns: long, middle, short axes
    if np.linalg.det(R) < 0:
        R[:, 2] *= -1  # a right-handed frame (a part's rotation)
    ext = ext[order]
    if ext[0] >= 2.5 * ext[1]:
        return _long_thing(obj.mesh, v, R, T[:3, 3])
    out = _opening(obj, v) or _top(obj, v)
    out += _loop(obj, v)
    return out


def _box(pts: np.ndarray, R: np.ndarray, pad: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """(centre (3,), size (3,)) of the box with axes R around object-frame points (N, 3)."""
    local = pts @ R
    lo, hi = local.min(axis=0) - pad, local.max(axis=0) + pad
    return R @ ((lo + hi) / 2), np.maximum(hi - lo, 1e-3)


def _sheet(mesh, pts: np.ndarray, R: np.ndarray, n: int = 9) -> tuple[float, float]:
    """(median thickness of the material [m], share of rays that miss it) over an n × n grid of rays
    along the short axis ``R[:, 2]`` through the box of ``pts`` (N, 3): a blade or tines are thin
    material, prongs leave gaps."""
    local = pts @ R
    lo, hi = local.min(axis=0), local.max(axis=0)
    g0, g1 = np.meshgrid(np.linspace(lo[0], hi[0], n + 2)[1:-1], np.linspace(lo[1], hi[1], n + 2)[1:-1])
    starts = np.column_stack([g0.ravel(), g1.ravel(), np.full(g0.size, lo[2] - 0.01)]) @ R.T
    dirs = np.tile(R[:, 2], (len(starts), 1))
    locs, rays, _ = mesh.ray.intersects_location(starts, dirs, multiple_hits=True)
    if not len(rays):
        return np.inf, 1.0
    depth = (locs - starts[rays]) @ R[:, 2]
    thick = []
    for r in np.unique(rays):
        d = np.sort(depth[rays == r])
        if len(d) >= 2:
            thick.append(d[1] - d[0])
    misses = 1.0 - len(np.unique(rays)) / len(starts)
    return (float(np.median(thick)) if thick else np.inf), float(misses)


def _long_thing(mesh, v: np.ndarray, R: np.ndarray, origin: np.ndarray) -> list[Suggestion]:
    local = (v - origin) @ R
    s = local[:, 0]
    edges = np.linspace(s.min(), s.max(), SLICES + 1)
    k = np.clip(np.searchsorted(edges, s, side="right") - 1, 0, SLICES - 1)
    width, thick = np.zeros(SLICES), np.zeros(SLICES)
    for b in range(SLICES):
        q = local[k == b]
        if len(q):
            width[b] = np.ptp(q[:, 1])
            thick[b] = np.ptp(q[:, 2])
    third = SLICES // 3
    ends = {"low": np.arange(0, third), "high": np.arange(SLICES - third, SLICES)}

    def grip(bins):
        w, t = width[bins], thick[bins]
        big, small = np.maximum(w, t), np.minimum(w, t)
        ok = (small >= GRIP[0]) & (big <= GRIP[1]) & (small >= 0.25 * big)
        steady = 1.0 - min(1.0, float(np.std(big) / max(np.mean(big), 1e-9)))
        return float(ok.mean()) + 0.5 * steady

    handle = max(ends, key=lambda e: grip(ends[e]))
    business = "high" if handle == "low" else "low"
    out = []
    if grip(ends[handle]) >= 0.5:
        c, size = _box(v[np.isin(k, ends[handle])], R, pad=0.002)
        out.append(Suggestion("handle", "receiver", c, size, R, "the end third most like a hand's grip"))
    bins = ends[business]
    pts = v[np.isin(k, bins)]
    sheet, gaps = _sheet(mesh, pts, R)
    extent = float(np.ptp(pts @ R[:, 2]))
    if sheet < THIN and (extent < 2.5 * sheet or gaps > 0.25):
        role, label, why = "hazard", "blade", "a flat sheet or prongs thinner than 6 mm: a blade, tines"
    elif float(np.median(width[bins])) < 0.5 * float(np.median(width[ends[handle]])):
        role, label, why = "hazard", "tip", "less than half the handle's width: a shaft and its tip"
    else:
        role, label, why = "functional", "head", ("a curved sheet (a bowl)" if sheet < THIN else "not thin")
    c, size = _box(pts, R, pad=0.002)
    out.append(Suggestion(label, role, c, size, R, f"the other end third: {why}"))
    middle = np.setdiff1d(np.arange(SLICES), np.concatenate([ends["low"], ends["high"]]))
    if len(middle) and np.isin(k, middle).any():
        c, size = _box(v[np.isin(k, middle)], R, pad=0.002)
        out.append(Suggestion("middle", "robot", c, size, R, "the middle third, between the handle and the business end"))
    return out


def _opening(obj: ObjectModel, v: np.ndarray) -> list[Suggestion]:
    up = obj.up / np.linalg.norm(obj.up)
    R = _frame(up)
    local = v @ R
    lo, hi = local.min(axis=0), local.max(axis=0)
    height = hi[2] - lo[2]
    if height < 0.01:
        return []
    n = 21
    gx, gy = np.meshgrid(np.linspace(lo[0], hi[0], n + 2)[1:-1], np.linspace(lo[1], hi[1], n + 2)[1:-1])
    starts = np.column_stack([gx.ravel(), gy.ravel(), np.full(gx.size, hi[2] + 0.01)]) @ R.T
    dirs = np.tile(-up, (len(starts), 1))
    locs, ray_ids, _ = obj.mesh.ray.intersects_location(starts, dirs, multiple_hits=False)
    if not len(ray_ids):
        return []
    depth = np.full(len(starts), np.nan)
    depth[ray_ids] = (hi[2] + 0.01) - (locs @ R)[:, 2]
    cavity = _deep_patch(np.nan_to_num(depth, nan=-1.0).reshape(n, n), 0.2 * height + 0.01)
    if cavity is None or not _walled(obj.mesh, starts[cavity.ravel()], depth[cavity.ravel()], R):
        return []
    deep = np.flatnonzero(cavity.ravel())
    p = (starts[deep] @ R)[:, :2]
    cxy, half = (p.min(axis=0) + p.max(axis=0)) / 2, (p.max(axis=0) - p.min(axis=0)) / 2 + (hi[:2] - lo[:2]) / (2 * n)
    floor = hi[2] + 0.01 - float(np.median(depth[deep]))  # where the deep rays stop: the cavity's floor
    centre = R @ np.array([cxy[0], cxy[1], (floor + hi[2]) / 2])
    return [Suggestion("opening", "functional", centre, np.array([2 * half[0], 2 * half[1], hi[2] - floor]), R,
                       "rays from above go more than a fifth of its height deep, into a walled space: what is "
                       "inside, floor to rim")]


def _top(obj: ObjectModel, v: np.ndarray) -> list[Suggestion]:
    """A standing container with no open cavity (a closed can, a bottle, a carton): its top — a
    lid, a cap, a spout — is where the contents come out: a ``functional`` slab over the top tenth
    of its height, the footprint of its points there. Only for things at least 0.6× as tall as
    they are wide (not a plate, a lid, a tool lying flat)."""
    R = _frame(obj.up / np.linalg.norm(obj.up))
    local = v @ R
    lo, hi = local.min(axis=0), local.max(axis=0)
    height = hi[2] - lo[2]
    if height < 0.6 * float(np.max(hi[:2] - lo[:2])):
        return []
    top = local[local[:, 2] >= hi[2] - 0.1 * height]
    c_lo, c_hi = top.min(axis=0), top.max(axis=0)
    c_lo[2] = hi[2] - 0.1 * height
    return [Suggestion("top", "functional", R @ ((c_lo + c_hi) / 2), np.maximum(c_hi - c_lo, 1e-3), R,
                       "a standing container's top tenth (a lid, a cap, a spout): its contents come out there")]


def _deep_patch(depth: np.ndarray, deep_min: float) -> np.ndarray | None:
    """The largest 4-connected patch of a grid of ray depths (n, n; -1 where a ray missed) deeper
    than ``deep_min``, as a mask; None when it is smaller than 4 rays."""
    from scipy import ndimage

    labels, count = ndimage.label(depth > deep_min)
    if not count:
        return None
    sizes = ndimage.sum(np.ones_like(depth), labels, index=np.arange(1, count + 1))
    mask = labels == 1 + int(np.argmax(sizes))
    return mask if mask.sum() >= 4 else None


def _walled(mesh, starts: np.ndarray, depth: np.ndarray, R: np.ndarray, k: int = 8) -> bool:
    """Whether the space the deep rays went down is walled in: from half-way down each of (up to 30
    of) them, rays in ``k`` horizontal directions meet the object in at least 3 of 4 cases (a cup's
    inside; a step or a ledge lets most of them out)."""
    pick = np.linspace(0, len(starts) - 1, min(30, len(starts))).astype(int)
    inside = starts[pick] - R[:, 2] * (depth[pick, None] / 2)
    ang = np.linspace(0, 2 * np.pi, k, endpoint=False)
    dirs = np.column_stack([np.cos(ang), np.sin(ang), np.zeros(k)]) @ R.T
    origins = np.repeat(inside, k, axis=0)
    _, rays, _ = mesh.ray.intersects_location(origins, np.tile(dirs, (len(inside), 1)), multiple_hits=False)
    return len(np.unique(rays)) >= 0.75 * len(origins)


def _loop(obj: ObjectModel, v: np.ndarray) -> list[Suggestion]:
    up = obj.up / np.linalg.norm(obj.up)
    R = _frame(up)
    local = v @ R
    z = local[:, 2]
    zlo, zhi = z.min(), z.max()
    k = np.clip(((z - zlo) / max(zhi - zlo, 1e-9) * 12).astype(int), 0, 11)
    out_pts = []
    for b in range(12):
        q = local[k == b]
        if len(q) < 12:
            continue
        mid = np.median(q[:, :2], axis=0)
        r = np.linalg.norm(q[:, :2] - mid, axis=1)
        far = r > 1.3 * np.percentile(r, 75)  # (a box's corners stay within it: a loop stands out)
        if far.any():
            out_pts.append(q[far])
    if not out_pts:
        return []
    P = np.concatenate(out_pts)
    P = P[P[:, 2] > zlo + 0.15 * (zhi - zlo)]  # not the foot
    if len(P) < 20:
        return []
    body = np.median(local[:, :2], axis=0)
    d = P[:, :2] - body
    ang = np.arctan2(d[:, 1], d[:, 0])
    def span(a0):  # how tall the far points within 45° of direction a0 stand: a loop spans its height
        m = np.abs(np.angle(np.exp(1j * (ang - a0)))) < np.pi / 4
        return np.ptp(P[m, 2]) if m.sum() >= 20 else 0.0

    main = max(np.linspace(-np.pi, np.pi, 16, endpoint=False), key=span)
    side = np.abs(np.angle(np.exp(1j * (ang - main)))) < np.pi / 4  # the tallest cluster: the loop's side
    if side.sum() < 20 or side.sum() < 0.35 * len(P) or np.ptp(P[side, 2]) < 0.25 * (zhi - zlo):
        return []  # far points all around (a flange, a rim) or a short bump: not a loop
    c, size = _box(P[side] @ R.T, R, pad=0.003)
    return [Suggestion("handle", "receiver", c, size, R,
                       "points out beyond 1.3× the body's radius on one side: a protruding loop")]


def _frame(up: np.ndarray) -> np.ndarray:
    """(3, 3) columns x, y, z = up, x horizontal."""
    x = np.cross([0.0, 1.0, 0.0], up) if abs(up[1]) < 0.9 else np.cross(up, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(up, x), up])


def box_iou(a: list, b: list, n: int = 60000, seed: int = 0) -> float:
    """Overlap (intersection over union) of two regions, each a union of oriented boxes (centre (3,),
    size (3,), R (3, 3)) — a part of several boxes is one region — by sampling ``n`` points in the
    box around both (Monte Carlo)."""
    def corners(box):
        c, size, R = box
        h = np.asarray(size, float) / 2
        return np.array([c + np.asarray(R) @ (h * [sx, sy, sz]) for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])

    def inside(p, boxes):
        m = np.zeros(len(p), bool)
        for c, size, R in boxes:
            m |= np.all(np.abs((p - c) @ np.asarray(R)) <= np.asarray(size) / 2 + 1e-12, axis=1)
        return m

    allc = np.concatenate([corners(x) for x in (*a, *b)])
    lo, hi = allc.min(axis=0), allc.max(axis=0)
    p = np.random.default_rng(seed).uniform(lo, hi, (n, 3))
    ia, ib = inside(p, a), inside(p, b)
    union = int((ia | ib).sum())
    return float((ia & ib).sum() / union) if union else 0.0
