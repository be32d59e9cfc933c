"""Inverse kinematics: damped least squares (the paper's Jacobian pseudo-inverse) with joint limits,
step control, warm starts and restarts inside a time budget.

What makes it fast and reliable (measured, see ``bench/ik.py``):
- restart seeds come from a table of 20,000 FK samples of the arm (uniform over the joint ranges),
  the 16 nearest to the target pose first (position, plus 0.3 m per radian of orientation), then
  uniform random ones;
- joint limits by pinning: a joint whose step would cross its limit is held at the limit and the
  step re-solved for the others (plain clamping stalls);
- steps are scaled so that no joint moves more than 0.5 rad per iteration;
- a seed is abandoned when its error has not halved within a few iterations;
- an optional null-space posture term pulls towards a preferred configuration.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from math import sqrt

import numpy as np
import pinocchio as pin
from scipy.linalg.lapack import dposv
from scipy.spatial import cKDTree


@dataclass(frozen=True)
class IKResult:
    """q (n,) joint values (the best found when not successful); success within tolerance;
    pos_err [m] and rot_err [rad] of the returned q; iterations over all seeds; restarts (seeds
    tried beyond the first); reason: '' on success, else why it failed; time [s]."""

    q: np.ndarray
    success: bool
    pos_err: float
    rot_err: float
    iterations: int
    restarts: int = 0
    reason: str = ""
    time: float = 0.0


ROT_WEIGHT = 0.3  # metres per radian when comparing poses for seeding
SEED_SPREAD = 1.0  # share of each joint range the seed table is drawn from (centred)


class SeedTable:
    """FK samples of one arm: joint values (M, n) and pose features for a nearest-pose lookup."""

    def __init__(self, model, frame_id: int, lower: np.ndarray, upper: np.ndarray, size: int = 4000,
                 seed: int = 0):
        rng = np.random.default_rng(seed)
        mid, span = (lower + upper) / 2, (upper - lower)
        self.q = mid + SEED_SPREAD * (rng.random((size, len(lower))) - 0.5) * span
        data = model.createData()
        feats = np.empty((size, 12))
        for k, q in enumerate(self.q):
            pin.forwardKinematics(model, data, q)
            M = pin.updateFramePlacement(model, data, frame_id)
            feats[k, :3] = M.translation
            feats[k, 3:] = ROT_WEIGHT * M.rotation.ravel()
        self.feats = feats
        self.tree = cKDTree(feats)

    def nearest(self, M: pin.SE3, k: int) -> np.ndarray:
        f = np.concatenate([M.translation, ROT_WEIGHT * M.rotation.ravel()])
        _, idx = self.tree.query(f, k=k)
        return self.q[np.atleast_1d(idx)]


class DLSSolver:
    """IK for one arm's chain (a pinocchio model holding only the arm's joints)."""

    def __init__(self, model, frame_id: int, lower, upper, table_size: int = 20000, n_near: int = 16):
        self.model, self.fid = model, frame_id
        self.lower, self.upper = np.asarray(lower, float), np.asarray(upper, float)
        self.n = len(self.lower)
        self.table = SeedTable(model, frame_id, self.lower, self.upper, table_size)
        self.n_near = n_near
        self.stall, self.max_step, self.use_jlog, self.pin_below = 4, 0.5, False, np.inf
        self.rng = np.random.default_rng(1)

    def solve(self, target: pin.SE3, q_seed=None, timeout: float = 0.005, tol: float = 1e-5,
              posture=None, posture_gain: float = 0.0, data=None, max_seed_iters: int = 60) -> IKResult:
        t0 = time.perf_counter()
        deadline = t0 + timeout
        m, fid, lo, hi = self.model, self.fid, self.lower, self.upper
        data = data if data is not None else m.createData()
        q0 = (lo + hi) / 2 if q_seed is None else np.clip(np.asarray(q_seed, float), lo, hi)
        near = None
        best_q, best_err, best_pe, best_re = q0.copy(), np.inf, np.inf, np.inf
        iters = 0
        seed_no = 0
        lam2 = 1e-8
        eye6 = np.eye(6)
        while True:
            if seed_no == 0:
                q = q0.copy()
            elif seed_no <= self.n_near:
                if near is None:
                    near = self.table.nearest(target, self.n_near)
                q = near[seed_no - 1].copy()
            else:
                q = lo + self.rng.random(self.n) * (hi - lo)
            seed_no += 1
            err_ref = np.inf
            since = 0
            for _ in range(max_seed_iters):
                pin.forwardKinematics(m, data, q)
                M = pin.updateFramePlacement(m, data, fid)
                dM = M.actInv(target)
                e = pin.log6(dM).vector
                dp = target.translation - M.translation
                pe = sqrt(dp @ dp)
                w = e[3:]
                re = sqrt(w @ w)
                iters += 1
                err = pe + ROT_WEIGHT * re
                if err < best_err:
                    best_q, best_err, best_pe, best_re = q.copy(), err, pe, re
                if pe <= tol and re <= tol:
                    return IKResult(q.copy(), True, pe, re, iters, seed_no - 1, "", time.perf_counter() - t0)
                if err < 0.5 * err_ref:
                    err_ref, since = err, 0
                else:
                    since += 1
                    if since >= self.stall:
                        break
                J = pin.computeFrameJacobian(m, data, q, fid, pin.LOCAL)
                if self.use_jlog:
                    J = pin.Jlog6(dM.inverse()) @ J
                dq = _dls(J, e, lam2, eye6)
                if posture is not None and posture_gain > 0:
                    dq += _nullspace(J, posture_gain * (np.asarray(posture) - q), lam2, eye6)
                step = np.abs(dq).max()
                if step > self.max_step:
                    dq *= self.max_step / step
                qn = q + dq
                bad = (qn < lo) | (qn > hi)
                if bad.any() and err < self.pin_below:
                    qn = _pin_limits(J, e, q, qn, bad, lo, hi, lam2, eye6)
                q = qn
                if time.perf_counter() > deadline:
                    break
            if time.perf_counter() > deadline:
                return IKResult(best_q, False, best_pe, best_re, iters, seed_no - 1,
                                f"no solution within {timeout * 1e3:.1f} ms (best: {best_pe * 1e3:.2f} mm, "
                                f"{np.degrees(best_re):.2f}°); the pose may be out of reach", time.perf_counter() - t0)


def _dls(J, e, lam2, eye6):
    A = J @ J.T
    A += lam2 * eye6
    _, x, info = dposv(A, e)
    if info != 0:
        x = np.linalg.lstsq(A, e, rcond=None)[0]
    return J.T @ x


def _nullspace(J, v, lam2, eye6):
    """Project a joint-space velocity v onto the null space of J (damped)."""
    return v - _dls(J, J @ v, lam2, eye6)


def _pin_limits(J, e, q, qn, bad, lo, hi, lam2, eye6):
    """Hold the joints that would cross a limit at it and re-solve the step for the others."""
    fixed = bad.copy()
    for _ in range(3):
        target = np.clip(qn, lo, hi)
        dq_fixed = np.where(fixed, target - q, 0.0)
        free = ~fixed
        if not free.any():
            return target
        Jf = J[:, free]
        r = e - J[:, fixed] @ dq_fixed[fixed]
        A = Jf @ Jf.T + lam2 * eye6
        _, x, info = dposv(A, r)
        if info != 0:
            x = np.linalg.lstsq(A, r, rcond=None)[0]
        dq = dq_fixed.copy()
        dq[free] = Jf.T @ x
        step = np.abs(dq).max()
        if step > 0.5:
            dq *= 0.5 / step
        qn = q + dq
        more = ((qn < lo) | (qn > hi)) & free
        if not more.any():
            return np.clip(qn, lo, hi)
        fixed |= more
    return np.clip(qn, lo, hi)
