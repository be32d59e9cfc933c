"""Reachability: can an arm put its TCP at a pose without collision, and a sampled map of a scene.

``can_reach`` is the planner's query: IK (warm-started when a seed is given), then the full-body
collision check with the other arms at their configuration. It returns a status, never raises for
an unreachable pose. ``reachability_map`` samples a box of positions (default: the table top and
the handover region) × a set of TCP orientations and records which are reachable: data the studio
draws as a cloud.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from ..geometry import make_T, unit

ReachStatus = Literal["reachable", "no_ik", "collision"]
STATUSES: tuple[ReachStatus, ...] = ("reachable", "no_ik", "collision")


@dataclass(frozen=True)
class ReachResult:
    """status in STATUSES (a code: 'no_ik' no IK solution, 'collision' the solutions collide); q (n,)
    the arm's joints (best found when unreachable); reason: '' or why, for a person to read; pairs:
    colliding (part, part) names when in collision."""

    status: ReachStatus
    q: np.ndarray
    reason: str = ""
    pairs: tuple = ()

    @property
    def ok(self) -> bool:
        return self.status == "reachable"


def can_reach(scene, arm: str, T_world_tcp, q_seed=None, q_others=None, timeout: float = 0.005,
              checker=None, attempts: int = 4) -> ReachResult:
    """Whether ``arm`` of ``scene.robot`` reaches T_world_tcp (4, 4) collision-free.

    IK from ``q_seed`` (default: the arm's home) first; when that solution collides, up to
    ``attempts`` - 1 more IK solutions from other seeds (the arm's seed table nearest the pose).
    ``q_others``: full configuration (nq,) for the other arms (default: home).
    """
    robot = scene.robot
    T = np.asarray(T_world_tcp, float)
    ck = checker if checker is not None else scene.checker()
    q_full = robot.home() if q_others is None else np.array(q_others, float)
    idx = robot.arm_info(arm).idx
    seeds = [robot.home(arm) if q_seed is None else np.asarray(q_seed, float)]
    first = None
    k = 0
    while k < len(seeds) and k < attempts:
        res = robot.ik(arm, T, q_seed=seeds[k], timeout=timeout)
        k += 1
        if not res.success:
            if first is None:
                first = ReachResult("no_ik", res.q, f"no IK solution: {res.reason}" if res.reason else "no IK solution")
            if res.out_of_reach:
                break
        else:
            q_full[idx] = res.q
            if not ck.in_collision(q_full):
                return ReachResult("reachable", res.q)
            if first is None or first.status == "no_ik":
                pairs = tuple(ck.colliding_pairs(q_full))
                shown = ", ".join(f"{a} ~ {b}" for a, b in pairs[:3])
                first = ReachResult("collision", res.q, f"in collision: {shown}", pairs)
        if k == 1 and attempts > 1:  # more seeds: the table's poses nearest the target
            seeds.extend(robot.nearest_seeds(arm, T, attempts - 1))
    return first


def tcp_orientations(kind: str = "handover") -> np.ndarray:
    """Rotations (O, 3, 3) tried at each map point. TCP z = approach, y = closing axis.

    'handover': approach forward (+x), forward-down 45°, down, and ±45° sideways, fingers level;
    'grasp': approach straight down, at four turns about the vertical.
    """
    out = []
    if kind == "grasp":
        for yaw in np.radians([0, 45, 90, 135]):
            z = np.array([0, 0, -1.0])
            y = np.array([-np.sin(yaw), np.cos(yaw), 0.0])
            out.append(np.column_stack([np.cross(y, z), y, z]))
        return np.array(out)
    for z in ([1, 0, 0], [1, 0, -1], [0, 0, -1], [1, 1, 0], [1, -1, 0], [1, 1, -1], [1, -1, -1]):
        z = unit(np.array(z, float))
        y = np.cross([0, 0, 1.0], z)
        y = unit(y) if np.linalg.norm(y) > 1e-9 else np.array([0, 1.0, 0])
        out.append(np.column_stack([np.cross(y, z), y, z]))
    return np.array(out)


@dataclass(frozen=True)
class ReachMap:
    """points (P, 3) world positions; orientations (O, 3, 3); ok (P, O) reachable collision-free;
    ik_ok (P, O) IK alone succeeded; fraction (P,) share of orientations reachable; arm."""

    arm: str
    points: np.ndarray
    orientations: np.ndarray
    ok: np.ndarray
    ik_ok: np.ndarray

    @property
    def fraction(self) -> np.ndarray:
        return self.ok.mean(axis=1)

    def to_dict(self) -> dict:
        return {"arm": self.arm, "points": self.points.round(4).tolist(), "fraction": self.fraction.round(4).tolist(),
                "orientations": self.orientations.round(6).tolist(), "ok": self.ok.astype(int).tolist()}


def default_region(scene) -> tuple[np.ndarray, np.ndarray]:
    """(lo (3,), hi (3,)): a box covering the table top (up to 0.25 m above) and the handover region."""
    boxes = []
    if scene.table is not None:
        t = scene.table
        top = t.center[2] + t.size[2] / 2
        half = np.abs(t.R) @ (t.size / 2)
        boxes.append((np.r_[t.center[:2] - half[:2], top + 0.02], np.r_[t.center[:2] + half[:2], top + 0.25]))
    r = scene.handover_region
    half = np.abs(r.R) @ (r.size / 2)
    boxes.append((r.center - half, r.center + half))
    lo = np.min([b[0] for b in boxes], axis=0)
    hi = np.max([b[1] for b in boxes], axis=0)
    return lo, hi


def reachability_map(scene, arm: str, region=None, spacing: float = 0.08, orientations=None,
                     timeout: float = 0.002) -> ReachMap:
    """Sample ``region`` ((lo, hi) box, default ``default_region``) every ``spacing`` metres and try
    each orientation; points are visited in a serpentine order, each IK warm-started from its
    neighbour's solution."""
    lo, hi = default_region(scene) if region is None else (np.asarray(region[0], float), np.asarray(region[1], float))
    axes = [np.arange(lo[k], hi[k] + 1e-9, spacing) for k in range(3)]
    pts = []
    for i, x in enumerate(axes[0]):
        ys = axes[1] if i % 2 == 0 else axes[1][::-1]
        for j, y in enumerate(ys):
            zs = axes[2] if (i * len(ys) + j) % 2 == 0 else axes[2][::-1]
            pts.extend([x, y, z] for z in zs)
    pts = np.array(pts).reshape(-1, 3)
    Rs = tcp_orientations() if orientations is None else np.asarray(orientations, float)
    ok = np.zeros((len(pts), len(Rs)), bool)
    ik_ok = np.zeros_like(ok)
    ck = scene.checker()
    seeds = [None] * len(Rs)
    for p, x in enumerate(pts):
        for o, R in enumerate(Rs):
            r = can_reach(scene, arm, make_T(R, x), q_seed=seeds[o], timeout=timeout, checker=ck)
            ik_ok[p, o] = r.status != "no_ik"
            ok[p, o] = r.ok
            if ik_ok[p, o]:
                seeds[o] = r.q
    return ReachMap(arm, pts, Rs, ok, ik_ok)
