"""Small rigid-body helpers. Poses are 4x4 ``T_a_b`` (frame b in frame a); batches are (N, 4, 4).

Quaternions are wxyz everywhere in the studio.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def unit(v: np.ndarray, axis: int = -1) -> np.ndarray:
    """Normalise vectors along ``axis``; zero vectors stay zero."""
    v = np.asarray(v, dtype=float)
    n = np.linalg.norm(v, axis=axis, keepdims=True)
    return np.divide(v, n, out=np.zeros_like(v), where=n > 0)


def make_T(R: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Stack rotations (..., 3, 3) and positions (..., 3) into poses (..., 4, 4)."""
    R = np.asarray(R, dtype=float)
    p = np.asarray(p, dtype=float)
    T = np.zeros(R.shape[:-2] + (4, 4))
    T[..., :3, :3] = R
    T[..., :3, 3] = p
    T[..., 3, 3] = 1.0
    return T


def transform_points(T: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Apply one pose (4, 4) to points (N, 3)."""
    return pts @ T[:3, :3].T + T[:3, 3]


def rotation_about(axis: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """Rodrigues: rotations (K, 3, 3) about one unit ``axis`` by ``angles`` (K,) [rad]."""
    a = unit(np.asarray(axis, dtype=float))
    angles = np.atleast_1d(np.asarray(angles, dtype=float))
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    s, c = np.sin(angles)[:, None, None], np.cos(angles)[:, None, None]
    return np.eye(3) + s * K + (1 - c) * (K @ K)


def rpy_to_matrix(rpy) -> np.ndarray:
    """Extrinsic x-y-z roll/pitch/yaw [rad] to a rotation matrix (R = Rz @ Ry @ Rx)."""
    r, p, y = (float(v) for v in rpy)
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def matrix_to_rpy(R) -> tuple[float, float, float]:
    """The inverse of ``rpy_to_matrix``: (roll, pitch, yaw) [rad] of a rotation matrix (3, 3)."""
    R = np.asarray(R, float)
    return (float(np.arctan2(R[2, 1], R[2, 2])), float(-np.arcsin(np.clip(R[2, 0], -1.0, 1.0))),
            float(np.arctan2(R[1, 0], R[0, 0])))


def any_perpendicular(v: np.ndarray) -> np.ndarray:
    """Unit vectors (N, 3) perpendicular to each row of ``v`` (N, 3), chosen deterministically."""
    v = unit(np.atleast_2d(v))
    helper = np.where(np.abs(v[:, [0]]) < 0.9, [[1.0, 0, 0]], [[0, 1.0, 0]])
    return unit(np.cross(v, helper))


def frames_from_axis(y_axes: np.ndarray, x_hint: np.ndarray | None = None) -> np.ndarray:
    """Rotations (N, 3, 3) whose y column is ``y_axes`` (N, 3); x is ``x_hint`` made orthogonal."""
    y = unit(np.atleast_2d(y_axes))
    x = any_perpendicular(y) if x_hint is None else unit(
        np.atleast_2d(x_hint) - np.sum(np.atleast_2d(x_hint) * y, axis=1, keepdims=True) * y)
    z = np.cross(x, y)
    return np.stack([x, y, z], axis=-1)


def quat_wxyz_from_matrix(R: np.ndarray) -> np.ndarray:
    """Rotation (3, 3) to a unit quaternion wxyz with w >= 0."""
    from scipy.spatial.transform import Rotation

    x, y, z, w = Rotation.from_matrix(R).as_quat()
    q = np.array([w, x, y, z])
    return q if q[0] >= 0 else -q


def matrix_from_quat_wxyz(q) -> np.ndarray:
    """Unit quaternion wxyz to a rotation (3, 3)."""
    from scipy.spatial.transform import Rotation

    w, x, y, z = (float(v) for v in q)
    return Rotation.from_quat([x, y, z, w]).as_matrix()


def points_in_obb(pts: np.ndarray, T_frame_box: np.ndarray, size: np.ndarray,
                  inflate: float = 0.0) -> np.ndarray:
    """Mask (N,) of points (N, 3) inside the oriented box (pose (4, 4), full ``size`` (3,))."""
    local = (pts - T_frame_box[:3, 3]) @ T_frame_box[:3, :3]
    return np.all(np.abs(local) <= np.asarray(size) / 2 + inflate, axis=1)


def obb_overlap(cA: np.ndarray, RA: np.ndarray, hA: np.ndarray, cB: np.ndarray, RB: np.ndarray,
                hB: np.ndarray) -> np.ndarray:
    """Separating-axis test of N boxes A against boxes B; True (N,) where the pair overlaps.

    cA (N, 3) centres, RA (N, 3, 3) rotations (columns = box axes), hA (N, 3) half sizes; B is
    either one box — cB (3,), RB (3, 3), hB (3,) — or N boxes paired with A's, shapes as for A.
    """
    N = len(cA)
    cB = np.broadcast_to(cB, (N, 3))
    RB = np.broadcast_to(RB, (N, 3, 3))
    hB = np.broadcast_to(hB, (N, 3))
    # bounding spheres first: most pairs are far apart, and only the rest need the 15 axes
    out = np.zeros(N, bool)
    near = np.linalg.norm(cB - cA, axis=1) <= np.linalg.norm(hA, axis=1) + np.linalg.norm(hB, axis=1)
    if not near.any():
        return out
    cA, RA, hA, cB, RB, hB = cA[near], RA[near], hA[near], cB[near], RB[near], hB[near]
    n = len(cA)
    a = np.transpose(RA, (0, 2, 1))  # (n, 3 axes, 3)
    b = np.transpose(RB, (0, 2, 1))
    cross = np.cross(a[:, :, None, :], b[:, None, :, :]).reshape(n, 9, 3)
    axes = np.concatenate([a, b, cross], axis=1)  # (n, 15, 3)
    norm = np.linalg.norm(axes, axis=2)
    valid = norm > 1e-9
    axes = axes / np.where(valid, norm, 1.0)[..., None]
    dist = np.abs(axes @ (cB - cA)[:, :, None])[..., 0]  # (n, 15)
    ra = (np.abs(axes @ RA) @ hA[:, :, None])[..., 0]  # axis k against A's axis i: axes[k] . RA[:, i]
    rb = (np.abs(axes @ RB) @ hB[:, :, None])[..., 0]
    out[near] = ~(valid & (dist > ra + rb)).any(axis=1)
    return out


def point_obb_distance(pts: np.ndarray, c: np.ndarray, R: np.ndarray, h: np.ndarray) -> np.ndarray:
    """Distances (N,) from points (N, 3) to the solid box (centre c, rotation R, half sizes h); 0 inside."""
    local = np.abs((np.atleast_2d(pts) - c) @ R)
    return np.linalg.norm(np.maximum(local - h, 0.0), axis=1)


@dataclass(frozen=True)
class Box:
    """An oriented box: centre (3,), rotation R (3, 3), full size (3,), in the world."""

    name: str
    center: np.ndarray
    R: np.ndarray
    size: np.ndarray

    @property
    def T(self) -> np.ndarray:
        return make_T(self.R, self.center)


RIGID_TOL = 1e-6  # [1] |RᵀR − I| entries and the last row's: the IK's own test, so the edge refuses what the core would
WORKSPACE_LIMIT = 20.0  # [m] |x|, |y|, |z| of any pose or point a request or a stored file gives (the person's bound)
DOCUMENT_LIMIT = 2 * WORKSPACE_LIMIT  # [m] of any pose a plan document records: what a robot or a person within
#   WORKSPACE_LIMIT reaches from there (a handover region in front of a person at the edge lies beyond it)


def pose_problems(Ts, limit: float = WORKSPACE_LIMIT) -> list[tuple[int, str]]:
    """[(index, why)] of the poses in ``Ts`` (4, 4) or (N, 4, 4) that are not rigid transforms
    within the studio's limits: finite, a rotation (orthonormal within ``RIGID_TOL``, det +1), a
    last row 0 0 0 1, a translation within ±``limit`` m (``WORKSPACE_LIMIT``). [] when all are."""
    T = np.asarray(Ts, dtype=float)
    T = T.reshape(1, 4, 4) if T.shape == (4, 4) else T
    if T.ndim != 3 or T.shape[1:] != (4, 4):
        return [(0, "it must be a 4x4 matrix")]
    out: dict[int, str] = {}
    with np.errstate(all="ignore"):
        finite = np.isfinite(T).all(axis=(1, 2))
        R = np.where(finite[:, None, None], T[:, :3, :3], 0.0)
        skew = np.abs(np.swapaxes(R, 1, 2) @ R - np.eye(3)).max(axis=(1, 2))
        row = np.abs(np.where(finite[:, None], T[:, 3], 0.0) - [0, 0, 0, 1]).max(axis=1)
        far = np.abs(np.where(finite[:, None], T[:, :3, 3], 0.0)).max(axis=1)
        det = np.linalg.det(R)
    for i in np.flatnonzero(~finite | (skew > RIGID_TOL) | (det <= 0) | (row > RIGID_TOL) | (far > limit)):
        out[int(i)] = ("its numbers must be finite" if not finite[i] else
                       f"its rotation must be orthonormal within {RIGID_TOL:g} (|RᵀR − I| is {skew[i]:.2g})"
                       if skew[i] > RIGID_TOL else "its rotation must have det +1 (it is a reflection)" if det[i] <= 0
                       else "its last row must be 0 0 0 1" if row[i] > RIGID_TOL else
                       f"its translation must be within ±{limit:g} m")
    return sorted(out.items())


def pose_problem(T) -> str:
    """Why ``T`` (4, 4) is not a rigid transform within the studio's limits (``pose_problems``); '' when it is."""
    bad = pose_problems(T)
    return bad[0][1] if bad else ""
