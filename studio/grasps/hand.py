"""Hand poses about each site's closing axis and their collision tests.

TCP frame: y = closing axis, z = approach (palm → fingertips). For each site the hand is rotated
about y at a fixed interval. Tests, cheapest first: the support plane (analytic, with a small
back-off along -z allowed), then the object (surface samples inside the gripper boxes: a certain
collision), then an exact BVH check for the poses that the samples leave ambiguous.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from ..budget import Budget
from ..config import GraspConfig, GripperSpec
from ..geometry import any_perpendicular, frames_from_axis, rotation_about
from ..objects.model import ObjectModel
from .prep import fcl_object, surface_samples
from .sites import Sites

_CORNERS = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)


def hand_rotations(sites, step_deg: float, down: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Rotations (S, K, 3, 3) of the TCP frame for K angles (K,) [rad] about each site's axis.

    With ``down`` (3,) (into the support plane), angle 0 is the approach closest to straight down,
    so the top-down grasp a flat tool on a table needs is always among the rotations.
    """
    K = max(1, int(round(360.0 / step_deg)))
    angles = np.arange(K) * (2 * np.pi / K)
    y = sites.axes
    hint = None
    if down is not None:
        hint = np.cross(y, np.asarray(down, float))  # x = y × z with z = down
        weak = np.linalg.norm(hint, axis=1) < 1e-6
        hint[weak] = any_perpendicular(y[weak]) if weak.any() else hint[weak]
    R0 = frames_from_axis(y, hint)  # (S, 3, 3), columns x, y, z
    Ry = rotation_about(np.array([0, 1, 0], float), angles)  # (K, 3, 3)
    return np.matmul(R0[:, None], Ry[None]), angles


def openings(sites: Sites, gripper: GripperSpec) -> np.ndarray:
    """Pre-grasp opening (S,) [m]: the width plus the clearance per side, capped at the stroke."""
    return np.minimum(sites.widths + 2 * gripper.clearance, gripper.max_opening)


def box_geometry(gripper: GripperSpec, opening: np.ndarray):
    """Per-site boxes in the TCP frame: centres (S, 3, 3) (finger -y, finger +y, palm), half sizes (3, 3)."""
    c0, size = gripper.boxes(0.0)
    centres = np.repeat(c0[None], len(opening), axis=0)
    centres[:, 0, 1] -= opening / 2
    centres[:, 1, 1] += opening / 2
    return centres, size / 2


def support_check(R: np.ndarray, sites: Sites, centres: np.ndarray, half: np.ndarray,
                  plane: tuple[np.ndarray, float] | None, cfg: GraspConfig):
    """Heights of the gripper above the support plane ``n·x = h0`` (object frame).

    Returns (ok (S, K), backoff (S, K) [m]): the hand may back off along -z up to ``max_backoff``.
    """
    S, K = R.shape[:2]
    if plane is None:
        return np.ones((S, K), bool), np.zeros((S, K))
    n, h0 = plane
    corners = (centres[:, :, None, :] + _CORNERS[None, None] * half[None, :, None, :]).reshape(S, 24, 3)
    n_local = np.tensordot(R, np.asarray(n, float), axes=([2], [0]))  # (S, K, 3): n in each TCP frame
    h = np.matmul(n_local, corners.transpose(0, 2, 1)).min(axis=2) + (sites.centres @ n - h0)[:, None]
    need = cfg.support_clearance - h
    dz = -n_local[..., 2]  # height gained per metre of back-off
    with np.errstate(divide="ignore", invalid="ignore"):
        b = np.where(need <= 0, 0.0, np.where(dz > 1e-6, need / dz, np.inf))
    ok = b <= cfg.max_backoff
    return ok, np.where(ok, b, 0.0)


def object_check(obj: ObjectModel, R: np.ndarray, sites: Sites, opening: np.ndarray,
                 gripper: GripperSpec, backoff: np.ndarray, mask: np.ndarray, cfg: GraspConfig):
    """Sample-based object test for the poses in ``mask`` (S, K), all rotations of a site at once.

    Surface samples are expressed in each site's frame and rasterised into images of the plane
    normal to the closing axis (split by the palm's and the fingers' slabs along y); a rotation of
    the hand is then a fixed pixel mask, so every (site, rotation, back-off) test is one sparse
    matrix product. Returns (hit (S, K): samples certainly inside a box; near (S, K): samples
    within 1.5 spacings of a box but none certainly inside — ambiguous, for the exact check).
    """
    S, K = mask.shape
    hit = np.zeros((S, K), bool)
    near = np.zeros((S, K), bool)
    if not mask.any():
        return hit, near
    spacing = collision_spacing(obj, cfg)
    smp = surface_samples(obj, spacing, cfg.normal_smoothing_rings, seed=2, max_angle_deg=cfg.smooth_max_angle_deg)
    raster = _raster(gripper, K, cfg, spacing)
    level = np.clip(np.ceil(backoff / raster.step - 1e-9).astype(int), 0, raster.L - 1)
    backoff[...] = level * raster.step  # the hand backs off by whole raster steps
    active = np.flatnonzero(mask.any(axis=1))
    # every sample in every active site's frame at once (chunked to bound memory); ordered by site
    P = smp.points.astype(np.float32)
    qs, pis = [], []
    chunk = max(1, int(4e6 // max(len(P), 1)))
    for a in range(0, len(active), chunk):
        sl = active[a:a + chunk]
        q = np.matmul(P[None] - sites.centres[sl, None].astype(np.float32), R[sl, 0].astype(np.float32))
        near_ = np.einsum("smj,smj->sm", q, q) <= raster.reach ** 2
        si, mi = np.nonzero(near_)
        qs.append(q[si, mi])
        pis.append(si + a)
    q = np.concatenate(qs)
    pi = np.concatenate(pis)
    imgs = raster.images(q, pi, opening[active], len(active))  # 4 x (P, n)
    inner = raster.inner @ imgs[0] + raster.f_inner @ imgs[1]  # (L*K, n)
    outer = raster.outer @ imgs[2] + raster.f_outer @ imgs[3]
    lk = level[active] * K + np.arange(K)[None]  # (n, K) row index into the masks
    cols = np.arange(len(active))[:, None]
    hit[active] = inner[lk, cols] > 0
    near[active] = (outer[lk, cols] > 0) & ~hit[active]
    return hit & mask, near & mask


def collision_spacing(obj: ObjectModel, cfg: GraspConfig) -> float:
    """Sample spacing [m] of the collision pre-test: the configured one, widened on large objects
    so that at most ``max_collision_samples`` points are used (ambiguity goes to the exact check)."""
    return max(cfg.collision_sample_spacing, float(np.sqrt(obj.mesh.area / cfg.max_collision_samples)))


@lru_cache(maxsize=32)
def _raster(g: GripperSpec, K: int, cfg: GraspConfig, spacing: float) -> _Raster:
    """The masks depend only on the gripper, the rotation count, the config and the spacing: build once."""
    return _Raster(g, K, cfg, spacing)


class _Raster:
    """Pixel masks of the palm and finger rectangles for every rotation and back-off level."""

    def __init__(self, g: GripperSpec, K: int, cfg: GraspConfig, spacing: float):
        import scipy.sparse as sp

        self.g, self.K = g, K
        self.px = spacing * 0.8
        self.step = 0.002
        self.L = int(np.floor(cfg.max_backoff / self.step + 1e-9)) + 1
        self.pad = 1.5 * spacing
        self.shrink = 0.0005
        c, size = g.boxes(0.0)
        half = size / 2
        self.palm = (half[2, 0], c[2, 2] - half[2, 2], c[2, 2] + half[2, 2], half[2, 1])
        self.finger = (half[0, 0], c[0, 2] - half[0, 2], c[0, 2] + half[0, 2], 2 * half[0, 1])
        reach = float(np.hypot(max(self.palm[0], self.finger[0]), min(self.palm[1], self.finger[1]))) \
            + cfg.max_backoff + self.pad
        ymax = max(self.palm[3], g.max_opening / 2 + self.finger[3]) + self.pad
        self.reach = float(np.sqrt(2 * reach**2 + ymax**2))  # 3-D radius that holds the images' points
        self.n = int(np.ceil(2 * reach / self.px)) + 1
        self.lo = -self.n * self.px / 2
        u = self.lo + (np.arange(self.n) + 0.5) * self.px
        UX, UZ = [a.ravel() for a in np.meshgrid(u, u, indexing="ij")]
        th = np.arange(K) * (2 * np.pi / K)
        b = np.arange(self.L) * self.step
        xr = np.cos(th)[None, :, None] * UX - np.sin(th)[None, :, None] * UZ  # (1, K, P)
        zr = np.sin(th)[None, :, None] * UX + np.cos(th)[None, :, None] * UZ + b[:, None, None]  # (L, K, P)
        diag = self.px * np.sqrt(2) / 2

        def rect(hx, z0, z1, grow):
            m = (np.abs(xr) <= hx + grow) & (zr >= z0 - grow) & (zr <= z1 + grow)
            return sp.csr_matrix(m.reshape(self.L * K, -1).astype(np.float32))

        self.inner = rect(*self.palm[:3], -(self.shrink + diag))
        self.outer = rect(*self.palm[:3], self.pad + diag)
        self.f_inner = rect(*self.finger[:3], -(self.shrink + diag))
        self.f_outer = rect(*self.finger[:3], self.pad + diag)

    def images(self, q: np.ndarray, site: np.ndarray, opening: np.ndarray, n: int) -> list[np.ndarray]:
        """Occupancy images, each (P, n) float32, of site-frame points q (L, 3) of sites ``site``
        (L,): palm inner slab, finger inner slab, palm outer slab, finger outer slab."""
        ix = np.floor((q[:, 0] - np.float32(self.lo)) * np.float32(1 / self.px)).astype(np.int64)
        iz = np.floor((q[:, 2] - np.float32(self.lo)) * np.float32(1 / self.px)).astype(np.int64)
        ok = (ix >= 0) & (ix < self.n) & (iz >= 0) & (iz < self.n)
        flat = (ix * self.n + iz) * n + site
        ay = np.abs(q[:, 1])
        o = opening[site] / 2
        hy, t = self.palm[3], self.finger[3]
        slabs = [ay <= hy - self.shrink,
                 (ay >= o + self.shrink) & (ay <= o + t - self.shrink),
                 ay <= hy + self.pad,
                 (ay >= o - self.pad) & (ay <= o + t + self.pad)]
        out = []
        for slab in slabs:
            img = np.zeros(self.n * self.n * n, np.float32)
            img[flat[ok & slab]] = 1.0
            out.append(img.reshape(self.n * self.n, n))
        return out


def exact_check(obj: ObjectModel, Ts: np.ndarray, openings_: np.ndarray, gripper: GripperSpec,
                budget: Budget | None = None) -> np.ndarray:
    """Exact gripper-vs-mesh collision (python-fcl) for poses Ts (N, 4, 4); returns colliding (N,).
    ``budget`` is checked every 64 poses."""
    import fcl

    target = fcl_object(obj)
    out = np.zeros(len(Ts), bool)
    req = fcl.CollisionRequest()
    cache: dict[float, list] = {}
    for n, (T, o) in enumerate(zip(Ts, openings_)):
        if budget is not None and n % 64 == 0:
            budget.check("exact collision check")
        boxes = cache.get(float(o))
        if boxes is None:
            c, size = gripper.boxes(float(o))
            boxes = cache[float(o)] = [(fcl.CollisionObject(fcl.Box(*sz)), ci) for ci, sz in zip(c, size)]
        for geom, ci in boxes:
            geom.setTransform(fcl.Transform(T[:3, :3], T[:3, :3] @ ci + T[:3, 3]))
            if fcl.collide(geom, target, req, fcl.CollisionResult()):
                out[n] = True
                break
    return out
