"""Where an object is placed when the scene does not say: a spot on the table that the robot's
arms reach, for the robot and the object's size; or a spot the user names (``on_table``).

A 12 cm library model fits anywhere near the table's edge, but a 0.3 m spatula laid there leaves
its handle beyond the shoulders' reach: the default spot is the table's near half, centred, while
the arms reach most of the object's grasps there, else the nearest spot where they reach nearly
the most (counted with the planner's own grasp candidates and reach pre-test).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import trimesh

from ..budget import Budget
from ..config import PlacementConfig, PlannerConfig, load_planner_config
from ..errors import StudioError
from ..geometry import make_T, rotation_about
from ..objects.model import ObjectModel

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from ..geometry import Box
    from .scene import Scene

# the search's steps and shares: ``PlannerConfig.placement`` (configs/planner.yaml)
_PC = PlacementConfig()


def default_pose(scene: Scene, obj: ObjectModel, config: PlannerConfig | None = None, seed: int = 0,
                 budget: Budget | None = None) -> np.ndarray:
    """T_world_object (4, 4) at the scene's default spot for its robot: resting on the table top,
    upright (as modelled) when keep_upright, else in its most stable resting pose; on the table's
    near half, centred, as it lies, unless the arms reach clearly more of its grasps elsewhere or
    turned a quarter about the vertical (``reachable``; a long tool pointing away from the robot):
    then at the nearest spot, least turned, where they reach nearly the most. ``budget``: the
    search's time (default ``grasps.time_limit``, "the resting-pose search"), grasp searches included."""
    config = config or load_planner_config()
    budget = budget or Budget.of(config.grasps, what="the resting-pose search")
    pc = config.placement
    t = _table(scene)
    top, rest = _table_top(t), _rest_R(obj, pc.max_hull_faces)
    base = t.center[:2] + t.R[:2, :2] @ np.array([-t.size[0] / 4, 0.0])
    options = []  # (rotation, spots (S, 2) with the base spot first, reachable counts (S,))
    for yaw in pc.yaws_deg:
        R = rotation_about(np.array([0, 0, 1.0]), np.radians(yaw))[0] @ rest
        spots = np.vstack([base[None], _spots_on_table(t, obj, R, pc.grid_step)])
        options.append((R, spots, reachable(scene, obj, R, spots, config, seed, budget)))
    best = max(int(n.max()) for _, _, n in options)
    if best == 0 or options[0][2][0] >= pc.keep_base * best:
        return _resting_at(obj, rest, base, top)
    for R, spots, n in options:  # least turned first
        good = np.flatnonzero(n >= pc.near_best * best)
        if len(good):
            return _resting_at(obj, R, spots[good[np.argmin(np.linalg.norm(spots[good] - base, axis=1))]], top)
    return _resting_at(obj, rest, base, top)  # (not reached: the best option has a good spot)


def reachable(scene: Scene, obj: ObjectModel, R: np.ndarray, spots: np.ndarray, config: PlannerConfig,
              seed: int = 0, budget: Budget | None = None) -> np.ndarray:
    """(S,) for the object resting with rotation R at each spot (S, 2): how many of its grasp
    candidates at rest the worst arm passes the planner's reach pre-test for (within
    ``reach_margin`` of its reach sphere, approached from its side). The candidates are the
    planner's own (``grasp_policy.cached_grasps``: the same cache), computed once: at rest on the
    table they do not depend on where on the table the object lies."""
    from ..planner.grasp_policy import cached_grasps, table_plane
    from ..planner.moves import reach_pretest

    hc, robot = config.handover, scene.robot
    T0 = _resting_at(obj, R, spots[0], _table_top(_table(scene)))
    plane = table_plane(scene, obj, T0)
    worst = np.full(len(spots), np.iinfo(np.int64).max)
    for arm in robot.arms:
        c = cached_grasps(obj, robot.arm_info(arm).gripper, plane, config, seed, budget=budget)
        P = c.Ts_object_tcp[:, :3, 3] @ R.T + T0[:3, 3]  # (N, 3) at spots[0]
        Z = c.Ts_object_tcp[:, :3, 2] @ R.T  # approach axes, the same at every spot
        n = np.zeros(len(spots), np.int64)
        for k in range(0, len(spots), 256):  # (256, N, 3) at a time
            shift = np.zeros((len(spots[k:k + 256]), 1, 3))
            shift[:, 0, :2] = spots[k:k + 256] - spots[0]
            n[k:k + 256] = reach_pretest(robot, hc, arm, P[None] + shift, Z[None]).sum(axis=1)
            if budget is not None:
                budget.check("spots on the table")
        worst = np.minimum(worst, n)
    return worst


def on_table(scene: Scene, obj: ObjectModel, x: float, y: float, yaw_deg: float = 0.0) -> np.ndarray:
    """T_world_object (4, 4) resting on the table top with its bounding-box centre over world (x, y),
    turned ``yaw_deg`` about the vertical from its resting rotation. Refuses a spot off the table."""
    t = _table(scene)
    R = rotation_about(np.array([0, 0, 1.0]), np.radians(yaw_deg))[0] @ _rest_R(obj)
    local = t.R[:2, :2].T @ (np.array([x, y], float) - t.center[:2])
    if np.any(np.abs(local) > t.size[:2] / 2):
        lo, hi = t.center[:2] - t.size[:2] / 2, t.center[:2] + t.size[:2] / 2
        raise StudioError(f"({x:.3f}, {y:.3f}) m is not on the table: its top spans x {lo[0]:.2f}..{hi[0]:.2f} m, "
                          f"y {lo[1]:.2f}..{hi[1]:.2f} m (world frame)")
    return _resting_at(obj, R, np.array([x, y], float), _table_top(t))


def _table(scene: Scene) -> Box:
    if scene.table is None:
        raise StudioError("the scene has no table to place the object on; add it to the scene's objects")
    return scene.table


def _table_top(t: Box) -> float:
    return float(t.center[2] + t.size[2] / 2)


def _rest_R(obj: ObjectModel, max_hull_faces: int = _PC.max_hull_faces) -> np.ndarray:
    """A keep_upright object stands on its base (its ``up`` turned onto +z, the least rotation;
    the identity when up is +z); any other lies in its most stable resting pose."""
    return upright_rotation(obj.up) if obj.keep_upright else resting_rotation(obj, max_hull_faces)


def upright_rotation(up: ArrayLike) -> np.ndarray:
    """(3, 3) the smallest rotation that turns ``up`` (3,) onto world +z."""
    u = np.asarray(up, float) / np.linalg.norm(up)
    z = np.array([0, 0, 1.0])
    axis = np.cross(u, z)
    s, c = float(np.linalg.norm(axis)), float(u @ z)
    if s < 1e-12:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    return rotation_about(axis / s, np.arctan2(s, c))[0]


def _spots_on_table(t: Box, obj: ObjectModel, R: np.ndarray, step: float = _PC.grid_step) -> np.ndarray:
    """(S, 2) world xy on a ``step`` [m] grid over the table top where the object's footprint fits."""
    v = obj.mesh.vertices @ R.T
    half = (v[:, :2].max(axis=0) - v[:, :2].min(axis=0)) / 2
    room = t.size[:2] / 2 - half
    if np.any(room < 0):
        return np.zeros((0, 2))
    gx, gy = (np.arange(-room[k], room[k] + 1e-9, step) for k in range(2))
    local = np.stack(np.meshgrid(gx, gy, indexing="ij"), axis=-1).reshape(-1, 2)
    return t.center[:2] + local @ t.R[:2, :2].T


def _resting_at(obj: ObjectModel, R: np.ndarray, xy: np.ndarray, top: float) -> np.ndarray:
    zmin = float((obj.mesh.vertices @ R.T)[:, 2].min())
    c = obj.mesh.bounds.mean(axis=0)
    p = np.array([xy[0], xy[1], top - zmin])
    p[:2] -= (R @ c)[:2]
    return make_T(R, p)


def coarse_hull(hull: trimesh.Trimesh, max_faces: int = _PC.max_hull_faces) -> trimesh.Trimesh:
    """A convex hull of at most ``max_faces`` faces: the hull of one of ``hull``'s vertices per cell
    of a grid made coarser until it fits (inside the true hull, within a cell of it)."""
    n = 64
    while len(hull.faces) > max_faces and n >= 4:
        v = hull.vertices
        cell = float(np.ptp(v, axis=0).max()) / n
        _, first = np.unique(np.floor((v - v.min(axis=0)) / cell).astype(np.int64), axis=0, return_index=True)
        hull = trimesh.convex.convex_hull(v[np.sort(first)])
        n //= 2
    return hull


def resting_rotation(obj: ObjectModel, max_hull_faces: int = _PC.max_hull_faces) -> np.ndarray:
    """(3, 3) the object's most stable resting rotation (trimesh's topple graph over its convex hull,
    ~0.2 s, bounded by ``coarse_hull``: computed once per object), or the identity when there is none.

    trimesh draws the centre of mass until it lies strictly inside the hull, for ever when it never
    does (sigma 0): a mesh whose faces turn inconsistently or that is open has a "centre of mass"
    outside its hull (half of the 4096 ways to turn a box's 12 faces). Such a centre is replaced by
    the hull's own, which is always inside; a hull with no inside (flat) keeps the modelled pose."""
    if "stable_R" not in obj.cache:
        try:
            # (the mesh itself while its hull is small, as trimesh's method does; else a coarser hull)
            target = obj.mesh if len(obj.mesh.convex_hull.faces) <= max_hull_faces else \
                coarse_hull(obj.mesh.convex_hull, max_hull_faces)
            cvh = target.convex_hull
            com = _inside(cvh, obj.mesh.center_mass)
            com = com if com is not None else _inside(cvh, cvh.center_mass)
            poses, probs = (trimesh.poses.compute_stable_poses(target, center_mass=com, n_samples=1, threshold=0.0)
                            if com is not None else ((), ()))
            obj.cache["stable_R"] = poses[int(np.argmax(probs))][:3, :3] if len(poses) else np.eye(3)
        except Exception:  # noqa: BLE001 - keep the modelled pose
            obj.cache["stable_R"] = np.eye(3)
    return obj.cache["stable_R"]


def _inside(hull: trimesh.Trimesh, point) -> np.ndarray | None:
    """``point`` (3,) when it is finite and strictly inside ``hull`` (trimesh's own test), else None."""
    p = np.asarray(point, float)
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        return None
    ok = np.all(np.einsum("ij,ij->i", p - hull.triangles_center, hull.face_normals) < 0)
    return p if ok else None
