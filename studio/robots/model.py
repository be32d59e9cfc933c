"""``Robot``: kinematics (pinocchio), collision geometry (coal) and IK of a robot definition.

The full model holds only the arms' joints (URDF joints outside the arms are locked). Each arm also
gets its own chain model for IK and a TCP frame ``tcp_<arm>``. Poses are in the world frame: the
robot's root sits at ``base`` (4×4) in the world.

Thread safety: pinocchio Data is per thread (``threading.local``); the models are read-only.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..config import GripperSpec, load_gripper
from ..errors import ConfigError, UnknownNameError
from ..paths import data_root
from .dh import joint_placements, link_segments
from .ik import DLSSolver, IKResult
from .spec import RobotSpec, ShapeSpec, read_robot_spec


_EYE3 = np.eye(3)


def _det3(R: np.ndarray) -> float:
    (a, b, c), (d, e, f), (g, h, i) = R.tolist()
    return a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)


def robots_dir() -> Path:
    return data_root() / "robots"


def robot_names() -> list[str]:
    return sorted(p.parent.name for p in robots_dir().glob("*/robot.yaml"))


@dataclass(frozen=True)
class ArmInfo:
    """One arm: joint names, indices into the full q (n,), limits (n,) [rad, rad/s, rad/s^2],
    home (n,), gripper, TCP frame name, links that collide."""

    name: str
    joints: tuple[str, ...]
    idx: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    home: np.ndarray
    gripper: GripperSpec
    tcp_frame: str

    @property
    def dof(self) -> int:
        return len(self.joints)


class Robot:
    """A loaded robot. ``arms`` names its arms; q vectors per arm follow ``arm_info(arm).joints``."""

    def __init__(self, spec: RobotSpec, folder: Path, model: pin.Model, arms: dict[str, ArmInfo],
                 shapes: list, base: np.ndarray | None = None, meta: dict | None = None):
        self.spec, self.folder, self.name = spec, folder, spec.name
        self.model = model
        self._arms = arms
        self.arms = tuple(arms)
        self.shapes = shapes  # [(name, parent joint id, SE3 placement, coal geometry, group)]
        self.base = spec.base.matrix() if base is None else np.asarray(base, float)
        self._base_inv = np.linalg.inv(self.base)
        self.meta = meta or {}
        self._local = threading.local()
        self._solvers: dict[str, tuple] = {}
        self._self_pairs: dict = {}  # CollisionChecker's self pairs and home contacts, once per robot
        self._solver_lock = threading.Lock()
        self._collision = None

    # ---- basics -------------------------------------------------------------------------------
    def arm_info(self, arm: str) -> ArmInfo:
        if arm not in self._arms:
            raise UnknownNameError(f"arm of {self.name}", arm, self.arms)
        return self._arms[arm]

    def joint_limits(self, arm: str) -> tuple[np.ndarray, np.ndarray]:
        a = self.arm_info(arm)
        return a.lower.copy(), a.upper.copy()

    def home(self, arm: str | None = None) -> np.ndarray:
        """An arm's home q, or the full home configuration (nq,) when ``arm`` is None."""
        if arm is not None:
            return self.arm_info(arm).home.copy()
        q = pin.neutral(self.model)
        for a in self._arms.values():
            q[a.idx] = a.home
        return q

    @property
    def nq(self) -> int:
        return self.model.nq

    def full_q(self, **arm_q) -> np.ndarray:
        """The full configuration with the given arms' q (arm=q) and the others at home."""
        q = self.home()
        for arm, v in arm_q.items():
            q[self.arm_info(arm).idx] = np.asarray(v, float)
        return q

    def with_base(self, T_world_root: np.ndarray) -> "Robot":
        """The same robot placed at another base pose (shares models and IK tables)."""
        r = Robot(self.spec, self.folder, self.model, self._arms, self.shapes, T_world_root, self.meta)
        r._solvers = self._solvers
        r._self_pairs = self._self_pairs  # (self collisions do not depend on the base pose)
        return r

    def _data(self):
        d = getattr(self._local, "data", None)
        if d is None:
            d = self._local.data = self.model.createData()
        return d

    def _check_q(self, arm: str, q) -> np.ndarray:
        a = self.arm_info(arm)
        q = np.asarray(q, float).ravel()
        if q.shape != (a.dof,):
            raise ConfigError(f"arm {arm!r} of {self.name} has {a.dof} joints; got {q.size} values")
        if not np.isfinite(q).all():
            raise ConfigError(f"arm {arm!r}: joint values must be finite")
        return q

    # ---- kinematics ---------------------------------------------------------------------------
    def fk(self, arm: str, q) -> np.ndarray:
        """T_world_tcp (4, 4) of ``arm`` at its joint values q (n,)."""
        a = self.arm_info(arm)
        qf = self.home()
        qf[a.idx] = self._check_q(arm, q)
        return self.fk_full(qf)[arm]

    def fk_full(self, q_full) -> dict[str, np.ndarray]:
        """T_world_tcp (4, 4) of every arm at a full configuration (nq,)."""
        d = self._data()
        pin.forwardKinematics(self.model, d, np.asarray(q_full, float))
        out = {}
        for name, a in self._arms.items():
            M = pin.updateFramePlacement(self.model, d, self.model.getFrameId(a.tcp_frame))
            out[name] = self.base @ M.homogeneous
        return out

    def link_poses(self, q_full) -> dict[str, np.ndarray]:
        """World poses (4, 4) of every collision shape at a full configuration (for drawing)."""
        d = self._data()
        pin.forwardKinematics(self.model, d, np.asarray(q_full, float))
        return {name: self.base @ (d.oMi[j] * M).homogeneous for name, j, M, _, _ in self.shapes}

    def jacobian(self, arm: str, q) -> np.ndarray:
        """The TCP's geometric Jacobian (6, n) in the world frame (linear rows first), d(v, ω)/dq."""
        a = self.arm_info(arm)
        qf = self.home()
        qf[a.idx] = self._check_q(arm, q)
        d = self._data()
        fid = self.model.getFrameId(a.tcp_frame)
        pin.computeJointJacobians(self.model, d, qf)
        pin.updateFramePlacements(self.model, d)
        J = pin.getFrameJacobian(self.model, d, fid, pin.LOCAL_WORLD_ALIGNED)[:, a.idx]
        R = self.base[:3, :3]
        return np.vstack([R @ J[:3], R @ J[3:]])

    # ---- inverse kinematics -------------------------------------------------------------------
    def _solver(self, arm: str):
        with self._solver_lock:
            if arm not in self._solvers:
                a = self.arm_info(arm)
                other = [self.model.getJointId(n) for b in self._arms.values() if b.name != arm for n in b.joints]
                m = pin.buildReducedModel(self.model, other, self.home()) if other else self.model
                fid = m.getFrameId(a.tcp_frame)
                self._solvers[arm] = (m, fid, DLSSolver(m, fid, a.lower, a.upper))
            return self._solvers[arm]

    def reach_sphere(self, arm: str) -> tuple[np.ndarray, float]:
        """(centre (3,) world, radius [m]): every TCP position of ``arm`` lies in this ball — the
        first joint's origin and the largest TCP distance over the IK seed table (+2 %)."""
        m, fid, solver = self._solver(arm)
        key = ("reach", arm)
        if key not in self._solvers:
            d = m.createData()
            pin.forwardKinematics(m, d, solver.table.q[0])
            c = d.oMi[1].translation.copy()
            r = float(np.linalg.norm(solver.table.feats[:, :3] - c, axis=1).max()) * 1.02
            self._solvers[key] = (c, r)
        c, r = self._solvers[key]
        return self.base[:3, :3] @ c + self.base[:3, 3], r

    def ik(self, arm: str, T_world_tcp, q_seed=None, timeout: float = 0.005, tol: float = 1e-5,
           posture=None, posture_gain: float = 0.0, max_iters: int | None = None) -> IKResult:
        """Joint values that put the TCP of ``arm`` at ``T_world_tcp`` (4, 4).

        Never raises for an unreachable pose: ``success=False`` with the best q found and a reason.
        ``q_seed`` warm-starts (default: mid-limits); restarts run until ``timeout`` [s] or, when
        given, ``max_iters`` iterations over all seeds (a budget that does not depend on the machine).
        """
        T = np.asarray(T_world_tcp, float)
        if T.shape != (4, 4) or not np.isfinite(T).all():
            raise ConfigError("T_world_tcp must be a finite 4x4 matrix")
        Rm = T[:3, :3]
        if np.abs(Rm.T @ Rm - _EYE3).max() > 1e-6 or _det3(Rm) < 0:
            raise ConfigError("T_world_tcp's rotation part is not a rotation matrix (orthonormal, det +1)")
        entry = self._solvers.get(arm)  # the hot path takes no lock once built
        if entry is None:
            entry = self._solver(arm)
            self.reach_sphere(arm)
        m, fid, solver = entry
        c, r = self._solvers[("reach", arm)]  # root frame
        T_root = self._base_inv @ T
        dc = T_root[:3, 3] - c
        dist = float(np.sqrt(dc @ dc))
        if dist > r:
            q0 = self.home(arm) if q_seed is None else self._check_q(arm, q_seed)
            return IKResult(q0, False, dist - r, np.inf, 0, 0,
                            f"out of reach: the target is {dist:.3f} m from the arm's first joint, "
                            f"its reach is {r:.3f} m")
        target = pin.SE3(T_root[:3, :3], T_root[:3, 3])
        seed = None if q_seed is None else self._check_q(arm, q_seed)
        key = f"ik_{arm}"
        d = getattr(self._local, key, None)
        if d is None:
            d = m.createData()
            setattr(self._local, key, d)
        return solver.solve(target, seed, timeout, tol, posture, posture_gain, data=d, max_iters=max_iters)

    # ---- collision ----------------------------------------------------------------------------
    def collision(self):
        """The robot's self-collision checker (built once)."""
        from .collision import CollisionChecker

        if self._collision is None:
            self._collision = CollisionChecker(self, [])
        return self._collision

    def self_collisions(self, q_full) -> list[tuple[str, str]]:
        """Pairs of robot parts in contact at a full configuration (allowed pairs excluded)."""
        return self.collision().colliding_pairs(q_full)

    def describe(self) -> dict:
        return {"name": self.name, "kind": self.spec.kind, "description": self.spec.description,
                "arms": {n: {"dof": a.dof, "joints": list(a.joints), "tcp_frame": a.tcp_frame,
                             "gripper": a.gripper.name,
                             "lower": a.lower.round(4).tolist(), "upper": a.upper.round(4).tolist()}
                         for n, a in self._arms.items()}}


# ---- building ---------------------------------------------------------------------------------
def _se3(T: np.ndarray) -> pin.SE3:
    return pin.SE3(np.asarray(T[:3, :3], float), np.asarray(T[:3, 3], float))


def _frame_with_z(z: np.ndarray) -> np.ndarray:
    """A rotation (3, 3) whose z column is the unit vector z (capsules lie along their z)."""
    from ..geometry import any_perpendicular

    x = any_perpendicular(z[None])[0]
    return np.column_stack([x, np.cross(z, x), z])


def coal_shape(s: ShapeSpec):
    import coal

    if s.shape == "box":
        return coal.Box(*s.size)
    if s.shape == "sphere":
        return coal.Sphere(s.radius)
    if s.shape == "capsule":
        return coal.Capsule(s.radius, s.length)
    return coal.Cylinder(s.radius, s.length)


def gripper_shapes(g: GripperSpec, opening: float | None = None) -> list[tuple[str, np.ndarray, tuple]]:
    """The gripper's boxes in the TCP frame: (name, pose (4, 4), full size (3,)); open at ``opening``
    (default: fully open)."""
    c, size = g.boxes(g.max_opening if opening is None else opening)
    out = []
    for name, ci, si in zip(("finger_a", "finger_b", "palm"), c, size):
        T = np.eye(4)
        T[:3, 3] = ci
        out.append((name, T, tuple(float(v) for v in si)))
    return out


def _add_gripper(shapes, model, arm: str, g: GripperSpec):
    import coal

    f = model.frames[model.getFrameId(f"tcp_{arm}")]
    for name, T, size in gripper_shapes(g):
        shapes.append((f"{arm}/gripper/{name}", f.parentJoint, f.placement * _se3(T), coal.Box(*size), arm))


def build_dh(spec: RobotSpec, folder: Path) -> Robot:
    import coal

    model = pin.Model()
    model.name = spec.name
    arms, shapes = {}, []
    for body, lst in spec.body.items():
        for k, s in enumerate(lst):
            shapes.append((f"body/{body}/{k}", 0, _se3(s.pose.matrix()), coal_shape(s), "body"))
    for arm_name, arm in spec.arms.items():
        P, flange = joint_placements(arm)
        segs = link_segments(arm)
        parent = 0
        names = []
        for k, (row, Pk) in enumerate(zip(arm.dh, P), start=1):
            jname = f"{arm_name}_j{k}"
            parent = model.addJoint(parent, pin.JointModelRZ(), _se3(Pk), jname,
                                    np.array([100.0]), np.array([row.velocity]), np.array([row.lower]),
                                    np.array([row.upper]))
            model.addJointFrame(parent, -1)
            names.append(jname)
            seg = segs[k - 1]
            L = float(np.linalg.norm(seg))
            if row.radius > 0 and L > 1e-6:
                R = _frame_with_z(seg / L)
                shapes.append((f"{arm_name}/link{k}", parent, pin.SE3(R, seg / 2), coal.Capsule(row.radius, L), arm_name))
        flange_T = flange @ arm.tcp.matrix()
        fid_parent = model.getFrameId(names[-1])
        model.addFrame(pin.Frame(f"tcp_{arm_name}", parent, fid_parent, _se3(flange_T), pin.FrameType.OP_FRAME))
        for k, s in enumerate(arm.hand):
            shapes.append((f"{arm_name}/hand/{k}", parent, _se3(flange @ s.pose.matrix()), coal_shape(s), arm_name))
        lower = np.array([r.lower for r in arm.dh])
        upper = np.array([r.upper for r in arm.dh])
        idx = np.array([model.joints[model.getJointId(n)].idx_q for n in names])
        home = np.clip(np.array(arm.home, float), lower, upper) if arm.home else (lower + upper) / 2
        g = load_gripper(arm.gripper)
        arms[arm_name] = ArmInfo(arm_name, tuple(names), idx, lower, upper,
                                 np.array([r.velocity for r in arm.dh]), np.array([r.acceleration for r in arm.dh]),
                                 home, g, f"tcp_{arm_name}")
    for arm_name in spec.arms:
        _add_gripper(shapes, model, arm_name, arms[arm_name].gripper)
    return Robot(spec, folder, model, arms, shapes)


def build_urdf(spec: RobotSpec, folder: Path) -> Robot:
    import coal

    from .urdf import collision_shapes, package_folder

    src = spec.urdf
    if src.package:
        pkg = package_folder(src.package)
        urdf_path = (pkg / src.path).resolve()
        root = (pkg / (src.package_root or "")).resolve()
        packages = {src.package: pkg}
    else:
        urdf_path = (folder / src.path).resolve()
        root = (folder / (src.package_root or "")).resolve()
        packages = {folder.name: folder}
    from ..paths import inside

    if not inside(urdf_path, root):
        from ..errors import PathEscapeError

        raise PathEscapeError(f"{spec.name}: urdf path {src.path!r} is outside the package folder {root}")
    if not urdf_path.is_file():
        raise ConfigError(f"{spec.name}: URDF not found: {urdf_path}")
    full = pin.buildModelFromXML(urdf_path.read_text())
    # the joints on each arm's chain, base -> tip
    arm_joints = {}
    for arm_name, arm in spec.arms.items():
        for link in (arm.base, arm.tip):
            if not full.existFrame(link):
                links = sorted({f.name for f in full.frames if f.type == pin.FrameType.BODY})
                raise UnknownNameError(f"link of {spec.name}", link, links)
        jb = full.frames[full.getFrameId(arm.base)].parentJoint
        j = full.frames[full.getFrameId(arm.tip)].parentJoint
        chain = []
        while j != jb and j != 0:
            chain.append(j)
            j = full.parents[j]
        if j != jb:
            raise ConfigError(f"{spec.name}: arm {arm_name!r}: link {arm.tip!r} is not below {arm.base!r}")
        arm_joints[arm_name] = [full.names[j] for j in reversed(chain) if full.joints[j].nq == 1]
    keep = {n for v in arm_joints.values() for n in v}
    q_ref = pin.neutral(full)
    lock_ids = []
    for j in range(1, full.njoints):
        name = full.names[j]
        if name in keep:
            continue
        lock_ids.append(j)
        if full.joints[j].nq == 1:
            iq = full.joints[j].idx_q
            v = spec.lock.get(name, 0.0)
            q_ref[iq] = np.clip(v, full.lowerPositionLimit[iq], full.upperPositionLimit[iq])
    unknown = set(spec.lock) - {full.names[j] for j in range(1, full.njoints)}
    if unknown:
        raise UnknownNameError(f"joint of {spec.name}", sorted(unknown)[0], list(full.names)[1:])
    model = pin.buildReducedModel(full, lock_ids, q_ref)
    model.name = spec.name
    arms = {}
    link_groups: dict[str, str] = {}
    for arm_name, arm in spec.arms.items():
        names = arm_joints[arm_name]
        tip = model.frames[model.getFrameId(arm.tip)]
        model.addFrame(pin.Frame(f"tcp_{arm_name}", tip.parentJoint, model.getFrameId(arm.tip),
                                 tip.placement * _se3(arm.tcp.matrix()), pin.FrameType.OP_FRAME))
        ids = [model.getJointId(n) for n in names]
        idx = np.array([model.joints[j].idx_q for j in ids])
        lower, upper = model.lowerPositionLimit[idx].copy(), model.upperPositionLimit[idx].copy()
        vel = model.velocityLimit[[model.joints[j].idx_v for j in ids]].copy()
        home = np.clip(np.array(arm.home, float), lower, upper) if arm.home else (lower + upper) / 2
        if arm.home is not None and len(arm.home) != len(names):
            raise ConfigError(f"{spec.name}: arm {arm_name!r}: home has {len(arm.home)} values for "
                              f"{len(names)} joints ({', '.join(names)})")
        g = load_gripper(arm.gripper)
        arms[arm_name] = ArmInfo(arm_name, tuple(names), idx, lower, upper, vel, np.full(len(names), arm.acceleration),
                                 home, g, f"tcp_{arm_name}")
        for link in arm.collision_links or []:
            link_groups[link] = arm_name
    for link in spec.body_links:
        link_groups.setdefault(link, "body")
    for link in list(link_groups) + list(spec.shapes):
        if not model.existFrame(link):
            links = sorted({f.name for f in model.frames if f.type == pin.FrameType.BODY})
            raise UnknownNameError(f"link of {spec.name}", link, links)
    shapes = []
    display: dict = {}  # shape name -> (vertices, faces) of the URDF mesh, for drawing
    from_urdf = collision_shapes(urdf_path, set(link_groups) - set(spec.shapes), packages, root)
    for s in from_urdf:
        f = model.frames[model.getFrameId(s.link)]
        if s.kind == "box":
            geo = coal.Box(*s.params)
        elif s.kind == "sphere":
            geo = coal.Sphere(*s.params)
        elif s.kind == "cylinder":
            geo = coal.Cylinder(*s.params)
        else:
            pts = coal.StdVec_Vec3s()
            for v in s.params[0]:
                pts.append(np.asarray(v, float))
            geo = coal.Convex.convexHull(pts, False, None)
        k = sum(1 for x in shapes if x[0].startswith(s.link + "/"))
        shapes.append((f"{s.link}/{k}", f.parentJoint, f.placement * _se3(s.origin), geo, link_groups[s.link]))
        if s.display is not None:
            display[f"{s.link}/{k}"] = s.display
    for link, lst in spec.shapes.items():
        f = model.frames[model.getFrameId(link)]
        for k, s in enumerate(lst):
            shapes.append((f"{link}/{k}", f.parentJoint, f.placement * _se3(s.pose.matrix()), coal_shape(s),
                           link_groups.get(link, "body")))
    for arm_name in spec.arms:
        _add_gripper(shapes, model, arm_name, arms[arm_name].gripper)
    if src.srdf:
        import xml.etree.ElementTree as ET

        srdf_path = ((pkg if src.package else folder) / src.srdf).resolve()
        if not inside(srdf_path, root):
            from ..errors import PathEscapeError

            raise PathEscapeError(f"{spec.name}: srdf path {src.srdf!r} is outside the package folder {root}")
        pairs = [(f"{e.get('link1')}/", f"{e.get('link2')}/")
                 for e in ET.parse(srdf_path).getroot().iter("disable_collisions")]
        spec = spec.model_copy(update={"allow_contact": list(spec.allow_contact) + pairs})
    return Robot(spec, folder, model, arms, shapes, meta={"urdf": str(urdf_path), "display": display})


_CACHE: dict[str, Robot] = {}
_CACHE_LOCK = threading.Lock()


def load_robot(name_or_path) -> Robot:
    """A robot by library name (``robots/<name>/robot.yaml``) or by a path to a robot.yaml.

    Library robots are built once per process and shared (IK seed tables included).
    """
    p = Path(str(name_or_path))
    if p.suffix in (".yaml", ".yml") or p.is_file():
        path = p.resolve()
    elif str(name_or_path) in robot_names():
        path = robots_dir() / str(name_or_path) / "robot.yaml"
    else:
        raise UnknownNameError("robot", str(name_or_path), robot_names())
    key = str(path)
    with _CACHE_LOCK:
        if key in _CACHE:
            return _CACHE[key]
    spec = read_robot_spec(path)
    robot = build_dh(spec, path.parent) if spec.kind == "dh" else build_urdf(spec, path.parent)
    with _CACHE_LOCK:
        _CACHE[key] = robot
    return robot
