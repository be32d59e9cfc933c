"""Self-collision and robot–world checks on pinocchio's GeometryModel (coal underneath).

One ``GeometryModel`` holds the robot's shapes (capsules, boxes, convex hulls of URDF meshes, the
grippers' boxes) and the world's (table, obstacles, objects). Pairs are chosen once:
- self pairs: shapes on different, non-adjacent joints of different groups or of one arm; pairs in
  ``allow_contact`` and pairs already touching at home are left out (``home_contacts`` lists them);
- world pairs: every arm shape (and attached objects) against every world shape.
``pin.computeCollisions`` then loops over the pairs in C++; ``first_collision`` checks a batch of
configurations in one call (``pin.computeCollisionsInParallel`` on a broad-phase pool, one thread):
~18 µs per free configuration against ~30 µs one call at a time from Python.
"""

from __future__ import annotations

import threading
from types import SimpleNamespace

import numpy as np
import pinocchio as pin

from .shapes import gripper_shapes, se3


class CollisionChecker:
    """Collision queries for a robot in a world. ``world``: [(name, coal geometry, T_world (4, 4))].

    ``attached``: (arm, name, coal geometry, T_tcp_object (4, 4), ignore_world names) — an object
    held by ``arm``: it moves with the TCP and is checked against the world (except the ignored
    names), the body and the other arms. ``self_pairs_from``: a checker of the same robot whose
    self pairs are reused (skips the pair selection and the home test).
    """

    def __init__(self, robot, world: list, check_home: bool = True, attached=None, self_pairs_from=None):
        self.robot = robot
        model = robot.model
        gm = pin.GeometryModel()
        self.groups = []
        self.names = []
        for name, joint, placement, geo, group in robot.shapes:
            gm.addGeometryObject(pin.GeometryObject(name, int(joint), placement, geo))
            self.groups.append(group)
            self.names.append(name)
        self.n_robot = len(self.names)
        root_T_world = np.linalg.inv(robot.base)
        self.world_index = {}
        for name, geo, T in world:
            gid = gm.addGeometryObject(pin.GeometryObject(f"world/{name}", 0, se3(root_T_world @ T), geo))
            self.world_index[name] = gid
            self.groups.append("world")
            self.names.append(f"world/{name}")
        self.attached_id = None
        if attached is not None:
            arm, name, geo, T_tcp_obj, self.attached_ignore = attached[:5]
            self.attached_both = bool(attached[5]) if len(attached) > 5 else False
            self.attached_arm = arm
            f = model.frames[model.getFrameId(robot.arm_info(arm).tcp_frame)]
            self._tcp_placement = f.placement
            self.attached_id = gm.addGeometryObject(pin.GeometryObject(
                f"attached/{name}", int(f.parentJoint), f.placement * se3(T_tcp_obj), geo))
            self.groups.append("attached")
            self.names.append(f"attached/{name}")
        self.gm = gm
        if self_pairs_from is None:  # the robot keeps what an earlier checker selected (~0.1 s)
            self_pairs_from = getattr(robot, "_self_pairs", {}).get(check_home)
        if self_pairs_from is not None:
            self.home_contacts = list(self_pairs_from.home_contacts)
            self.self_pairs = list(self_pairs_from.self_pairs)
            self._finish_pairs(list(self.self_pairs))
            return
        allow = [tuple(p) for p in robot.spec.allow_contact]

        def allowed(a, b):
            return any((a.startswith(x) and b.startswith(y)) or (a.startswith(y) and b.startswith(x))
                       for x, y in allow)

        parents = model.parents
        joints = [g.parentJoint for g in gm.geometryObjects]

        def adjacent(i, j):
            a, b = joints[i], joints[j]
            return a == b or parents[a] == b or parents[b] == a

        pairs = []
        for i in range(self.n_robot):
            for j in range(i + 1, self.n_robot):
                gi, gj = self.groups[i], self.groups[j]
                if gi == "body" and gj == "body":
                    continue
                if adjacent(i, j) or allowed(self.names[i], self.names[j]):
                    continue
                pairs.append((i, j))
        self.home_contacts: list[tuple[str, str]] = []
        if check_home and pairs:
            touching = self._colliding(robot.home(), pairs)
            self.home_contacts = [(self.names[i], self.names[j]) for i, j in touching]
            pairs = [p for p in pairs if p not in set(touching)]
        self.self_pairs = list(pairs)
        self._finish_pairs(pairs)
        if hasattr(robot, "_self_pairs"):  # the lists only, not this checker's world geometry
            robot._self_pairs[check_home] = SimpleNamespace(self_pairs=list(self.self_pairs),
                                                            home_contacts=list(self.home_contacts))

    def _finish_pairs(self, pairs):
        n_world_end = len(self.names) - (1 if self.attached_id is not None else 0)
        for i in range(self.n_robot):
            if self.groups[i] == "body":
                continue
            for j in range(self.n_robot, n_world_end):
                pairs.append((i, j))
        if self.attached_id is not None:
            a = self.attached_id
            for j in range(self.n_robot, n_world_end):
                if self.names[j][len("world/"):] not in self.attached_ignore:
                    pairs.append((j, a))
            for i in range(self.n_robot):
                g = self.groups[i]
                if g == "body" or (not self.attached_both and g not in ("attached", self.attached_arm)):
                    pairs.append((i, a))
        self._set_pairs(pairs)
        self._local = threading.local()
        # geometry id -> version of its last new placement; pools re-sync the ids newer than theirs
        self._moved: dict[int, int] = {}
        self._placed = 0

    def set_gripper_opening(self, arm: str, opening: float) -> None:
        """Place ``arm``'s finger boxes at ``opening`` [m] (the model starts fully open)."""
        model = self.robot.model
        info = self.robot.arm_info(arm)
        f = model.frames[model.getFrameId(info.tcp_frame)]
        for name, T, _ in gripper_shapes(info.gripper, float(opening)):
            gid = self.gm.getGeometryId(f"{arm}/gripper/{name}")
            self.gm.geometryObjects[gid].placement = f.placement * se3(T)
            self._placed_anew(gid)

    def set_attached_pose(self, T_tcp_obj) -> None:
        """Move the held object within the hand (a different grasp)."""
        # read at every check (updateGeometryPlacements and the broad phase's update): no rebuild
        self.gm.geometryObjects[self.attached_id].placement = self._tcp_placement * se3(T_tcp_obj)
        self._placed_anew(self.attached_id)

    def _set_pairs(self, pairs):
        self.gm.removeAllCollisionPairs()
        for i, j in pairs:
            self.gm.addCollisionPair(pin.CollisionPair(i, j))
        self.pairs = list(pairs)
        self._gd_version = getattr(self, "_gd_version", 0) + 1

    def _geom_data(self):
        loc = getattr(self, "_local", None)
        if loc is None:
            return pin.GeometryData(self.gm)
        if getattr(loc, "version", None) != self._gd_version:
            loc.gd = pin.GeometryData(self.gm)
            loc.data = self.robot.model.createData()
            # broad phase (a dynamic AABB tree) over the same active pairs: ~8x faster than the pair loop
            loc.mgr = pin.BroadPhaseManager_DynamicAABBTreeCollisionManager(self.robot.model, self.gm, loc.gd)
            loc.version = self._gd_version
        return loc.gd

    def _colliding(self, q, pairs) -> list[tuple[int, int]]:
        gm = self.gm
        gm.removeAllCollisionPairs()
        for i, j in pairs:
            gm.addCollisionPair(pin.CollisionPair(i, j))
        gd = pin.GeometryData(gm)
        d = self.robot.model.createData()
        pin.computeCollisions(self.robot.model, d, gm, gd, np.asarray(q, float), False)
        return [pairs[k] for k, r in enumerate(gd.collisionResults) if r.isCollision()]

    def in_collision(self, q_full) -> bool:
        """Any self or world collision at the full configuration (nq,)."""
        self._geom_data()
        loc = self._local
        return bool(pin.computeCollisions(self.robot.model, loc.data, loc.mgr, np.asarray(q_full, float), True))

    def first_collision(self, Q_full) -> int:
        """Index of the first configuration of the batch Q_full (N, nq) in collision, -1 if none.
        One C++ call that stops at the first collision."""
        Q = np.asarray(Q_full, float)
        if not len(Q):
            return -1
        pool = self._pool()
        res = pin.computeCollisionsInParallel(1, pool, np.asfortranarray(Q.T), True, True)
        res = np.asarray(res, bool)
        return int(np.argmax(res)) if res.any() else -1

    def _placed_anew(self, gid: int) -> None:
        self._placed += 1
        self._moved[gid] = self._placed

    def _pool(self):
        """This thread's broad-phase pool, with the shapes placed anew since its last use synced."""
        self._geom_data()
        loc = self._local
        if getattr(loc, "pool_version", None) != self._gd_version:
            loc.pool = pin.BroadPhaseManagerPool_DynamicAABBTreeCollisionManager(self.robot.model, self.gm, 1)
            loc.pool_version, loc.pool_placed = self._gd_version, self._placed
        elif loc.pool_placed != self._placed:
            since = loc.pool_placed
            loc.pool.sync(self.gm, [gid for gid, v in self._moved.items() if v > since])
            loc.pool_placed = self._placed
        return loc.pool

    def colliding_pairs(self, q_full) -> list[tuple[str, str]]:
        """Names of every colliding pair at the full configuration."""
        gd = self._geom_data()
        pin.computeCollisions(self.robot.model, self._local.data, self.gm, gd, np.asarray(q_full, float), False)
        return [(self.names[p.first], self.names[p.second])
                for p, r in zip(self.gm.collisionPairs, gd.collisionResults) if r.isCollision()]
