"""What ``hstudio robot init`` decides once its draft robot loads (``studio.robots.draft`` writes the
draft from the URDF alone): the height that stands the robot on the floor, a self-collision-free
home with the hand hanging below the shoulder, and a TCP guessed from the hand's geometry."""

from __future__ import annotations

import numpy as np


def stand_on_floor(robot) -> tuple[float, float]:
    """(the root's height that puts the robot's lowest collision geometry on the floor at home, the
    height of its lowest arm's first joint then): from the built robot's shapes' boxes."""
    import pinocchio as pin

    data = robot.model.createData()
    q = robot.home()
    pin.forwardKinematics(robot.model, data, q)
    zmin = np.inf
    for _, joint, placement, geo, _ in robot.shapes:
        geo.computeLocalAABB()
        lo, hi = np.asarray(geo.aabb_local.min_), np.asarray(geo.aabb_local.max_)
        C = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
        M = data.oMi[joint] * placement
        zmin = min(zmin, float((C @ M.rotation.T + M.translation)[:, 2].min()))
    shoulders = []
    for arm in robot.arms:
        j = robot.model.getJointId(robot.arm_info(arm).joints[0])
        shoulders.append(float(data.oMi[j].translation[2]))
    return -zmin, min(shoulders) - zmin


def rest_pose(robot, arm: str, seed: int = 0, n: int = 4000) -> np.ndarray:
    """A home for ``arm`` when the SRDF gives none: of ``n`` joint vectors drawn within its limits
    (seeded), the self-collision-free one (the other arms at their home) whose TCP is nearest a spot
    0.05 m in front of its first joint, 0.35 m below it and 0.12 m out to its side (hanging by the
    body, clear of a table in front), pointing ahead."""
    a = robot.arm_info(arm)
    rng = np.random.default_rng(seed)
    Q = a.lower + (a.upper - a.lower) * rng.uniform(0.05, 0.95, (n, a.dof))
    T0 = robot.fk(arm, a.home)
    import pinocchio as pin

    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, robot.home())
    shoulder = robot.base[:3, :3] @ data.oMi[robot.model.getJointId(a.joints[0])].translation + robot.base[:3, 3]
    side = np.sign((robot.base[:3, :3].T @ (T0[:3, 3] - robot.base[:3, 3]))[1]) if len(robot.arms) > 1 else 0.0
    fwd, left, up = robot.base[:3, 0], robot.base[:3, 1], robot.base[:3, 2]
    target = shoulder + 0.05 * fwd - 0.35 * up + 0.12 * side * left
    poses = np.array([robot.fk(arm, q) for q in Q])
    score = np.linalg.norm(poses[:, :3, 3] - target, axis=1) + 0.1 * (1 - poses[:, :3, 2] @ fwd)
    ck = robot.collision()
    for k in np.argsort(score)[:400]:
        if not ck.in_collision(robot.full_q(**{arm: Q[k]})):
            return Q[k]
    return a.home


def hand_tcp(robot, arm: str) -> np.ndarray | None:
    """A TCP guess (4, 4) in the tip link's frame for an arm without fingers to measure: z from the
    last joint towards the centre of the hand's collision geometry, the TCP 2 cm inside the hand's
    far end along z, y along the hand's thinnest extent across z. None when the hand has no geometry."""
    import pinocchio as pin

    a = robot.arm_info(arm)
    tip = robot.model.frames[robot.model.getFrameId(a.tcp_frame)]
    joint = tip.parentJoint
    T_j_tip = robot.model.frames[tip.parentFrame].placement if tip.parentFrame else pin.SE3.Identity()
    pts = []
    for name, j, placement, geo, _ in robot.shapes:
        if j != joint or "/gripper/" in name:
            continue
        geo.computeLocalAABB()
        lo, hi = np.asarray(geo.aabb_local.min_), np.asarray(geo.aabb_local.max_)
        C = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
        M = T_j_tip.inverse() * placement
        pts.append(C @ M.rotation.T + M.translation)
    if not pts:
        return None
    P = np.vstack(pts)
    c = P.mean(0)
    if np.linalg.norm(c) < 0.01:
        return None
    z = c / np.linalg.norm(c)
    from ..geometry import any_perpendicular

    x0 = any_perpendicular(z[None])[0]
    axes = [np.cos(t) * x0 + np.sin(t) * np.cross(z, x0) for t in np.linspace(0, np.pi, 12, endpoint=False)]
    y = min(axes, key=lambda v: np.ptp(P @ v))
    T = np.eye(4)
    T[:3, :3] = np.column_stack([np.cross(y, z), y, z])
    T[:3, 3] = z * max(float((P @ z).max()) - 0.02, 0.0)
    return T
