"""``plan_handover``: from an object on the table to a checked robot motion that hands it over.

Direct mode (paper §4): one hand picks the object and presents it, in six segments — ``move``
(above the object), ``approach`` (down to it, gripper open), ``decide_grasp_site`` (onto the
site), ``grip``, ``lift``, ``handover``. A grasp must be collision-free and reachable at the pick
(table and neighbours), along its approach, and at the presentation pose, where GC5 is scored with
the presentation direction.

H2G2 (paper §3.2): hand 1 picks the object and carries it to a mid-air pose (GC5 without
functionality and manners), hand 2 takes it there with a grasp that satisfies all of GC5 at the
presentation, hand 1 lets go and backs off, hand 2 hands it over. Pairs whose hands collide are
filtered first with box tests in the object frame, then with the full robot check.

Expected failures are statuses with reasons (``STATUSES``), never exceptions.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np

from ..config import PlannerConfig, load_planner_config
from ..errors import StudioError
from ..gc5 import TERMS, score_grasps
from ..geometry import make_T, obb_overlap, unit
from ..grasps import compute_grasps
from ..grasps.candidates import support_plane_at_rest
from ..objects import ObjectModel, load_object
from .motion import IK_SAFETY, Segment, cartesian_path, interpolate_poses, joint_path, rrt_path, time_parameterize
from .presentation import object_pose, orientations, positions

STATUSES = ("ok", "no_grasp", "ik_fail", "collision", "regrasp_fail", "unreachable")
MODES = ("auto", "direct", "h2g2")
PRE_GRASP = 0.10  # m: the move segment ends this far back along the approach axis
NEAR = 0.02  # m: approach ends here, decide_grasp_site covers the last stretch
LIFT = 0.10  # m: straight up after the grip
RETREAT = 0.10  # m: H2G2's first hand backs off this far after letting go
MAX_DIRECT_TRIALS = 40  # (grasp, orientation) pairs tried in full per arm
MOTION_COST = 0.05  # direct rank: per radian the gripper turns, home -> pick -> presentation
MAX_SET = 40  # H2G2: best grasps of each set taken into the pair search
MAX_PICK = 40  # H2G2: grasps of set 1 found reachable at the pick (3x as many tried at most)
MAX_PAIR_TRIES = 40  # hand-2 IK attempts per mid-air pose (counts, not seconds: plans stay deterministic)
MAX_FINISH_TRIES = 3  # pairs per mid-air pose taken through the full exchange
MIDAIR_SCALE_MAX = 1.3  # long arms: mid-air poses also at up to this many times the humanoid's distances
# IK budgets in iterations over all seeds, not seconds: the same answer on a slow or a busy machine.
# In plans, 99 % of the solutions take <= 28 iterations and all but a few <= 60; a failure costs
# the whole budget (~1.7 ms at 60), and most IK calls in an H2G2 search fail.
IK_ITERS = 60
IK_ITERS_SET1 = 40  # set 1 at the pick: many candidates, the first reachable MAX_PICK are enough
RRT_BUDGETS = (300, 1500)  # RRT-Connect iterations: a quick pass, then (only if a search ran out) a full one
BENT_PICK = 0.5  # H2G2 pair rank: the cost of a pick whose move is not a straight joint line from home


@dataclass(frozen=True)
class UsedGrasp:
    """A grasp used by the plan: arm; T_object_tcp (4, 4); width [m]; contacts (2, 3) object frame;
    scores {shape, collision, functionality, safety, manners, total}; role ('pick', 'present',
    'pick_and_present')."""

    arm: str
    T_object_tcp: np.ndarray
    width: float
    contacts: np.ndarray
    scores: dict
    role: str


@dataclass(frozen=True)
class HandoverPlan:
    """The result of ``plan_handover``. Poses are 4×4 in the world frame unless named otherwise.

    status in STATUSES; reason ('' when ok); mode 'direct' | 'h2g2' (the mode tried last when not
    ok); mode_rule: why that mode; segments in execution order, ``t`` absolute from the plan's start;
    funnel: list of {stage, entered, survived, died: {reason: count}} (H2G2: per mid-air pose);
    human_grasp_point_object (3,) the receiver's site C.
    """

    status: str
    reason: str
    mode: str
    mode_rule: str
    seed: int
    object_name: str
    T_world_object_initial: np.ndarray
    robot_name: str
    arm_joints: dict
    T_world_human: np.ndarray
    hand_position: np.ndarray
    grasps: tuple = ()
    human_grasp_point_object: np.ndarray | None = None
    T_world_object_handover: np.ndarray | None = None
    T_world_object_midair: np.ndarray | None = None
    segments: tuple = ()
    funnel: tuple = ()
    timing: dict = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    @property
    def duration(self) -> float:
        return float(self.segments[-1].t[-1]) if self.segments else 0.0


# ---- set-up -------------------------------------------------------------------------------------
def default_pose(scene, obj: ObjectModel) -> np.ndarray:
    """T_world_object at the scene's default spot: the table's near half, centred, resting on the
    top — upright (as modelled) when keep_upright, else in its most stable resting pose."""
    if scene.table is None:
        raise StudioError("the scene has no table to place the object on; add it to the scene's objects")
    t = scene.table
    top = t.center[2] + t.size[2] / 2
    xy = t.center[:2] + t.R[:2, :2] @ np.array([-t.size[0] / 4, 0.0])
    R = np.eye(3)
    if not obj.keep_upright:
        if "stable_R" not in obj.cache:  # ~0.2 s (trimesh's topple graph): once per object
            try:
                poses, probs = obj.mesh.compute_stable_poses(n_samples=1, threshold=0.0)
                obj.cache["stable_R"] = poses[int(np.argmax(probs))][:3, :3] if len(poses) else np.eye(3)
            except Exception:  # noqa: BLE001 - keep the modelled pose
                obj.cache["stable_R"] = np.eye(3)
        R = obj.cache["stable_R"]
    zmin = float((obj.mesh.vertices @ R.T)[:, 2].min())
    c = obj.mesh.bounds.mean(axis=0)
    p = np.array([xy[0], xy[1], top - zmin])
    p[:2] -= (R @ c)[:2]
    return make_T(R, p)


def _coal_mesh(obj: ObjectModel):
    from ..scene import _coal_bvh

    geo = obj.cache.get("coal_bvh")
    if geo is None:
        geo = obj.cache["coal_bvh"] = _coal_bvh(obj.mesh)
    return geo


class _Ctx:
    """What one planning call shares: scene, robot, object, checkers, timing and the funnel."""

    def __init__(self, scene, robot, name, obj, T_obj, zones, config, seed):
        from ..robots.collision import CollisionChecker

        self.scene, self.robot, self.name, self.obj, self.T_obj = scene, robot, name, obj, T_obj
        self.zones, self.config, self.seed = list(zones or ()), config, seed
        self.timing: dict[str, float] = {}
        self.funnel: list[dict] = []
        self.world_all = scene.world_shapes()
        self.world_wo = scene.world_shapes(exclude=(name,))
        self.base_ck = CollisionChecker(robot, [])
        self.pick_ck = CollisionChecker(robot, self.world_all, self_pairs_from=self.base_ck)
        self._carry: dict = {}
        self.memo: dict = {}  # results reused within this call (see _pick_segments)
        self.rrt_iters, self.rrt_exhausted = RRT_BUDGETS[-1], False  # see _passes
        self.escalate = False  # H2G2's exchange: a search that runs out goes on to the full budget at once
        self.rrt_exhaust_count, self.exhausted_at, self.retry = 0, set(), None
        self.geo = _coal_mesh(obj)
        table_top = scene.table.center[2] + scene.table.size[2] / 2 if scene.table is not None else None
        self.plane = support_plane_at_rest(obj, T_obj, table_top) if table_top is not None else None
        h = scene.human
        self.d_world = unit(np.array([*(h.position[:2] - h.region.center[:2]), 0.0]))

    def tick(self, key, t0):
        self.timing[key] = self.timing.get(key, 0.0) + time.perf_counter() - t0

    def carry(self, arm: str, T_tcp_obj, ignore=("table",), both_hands=False):
        """Checker with the object held by ``arm`` (world without it)."""
        from ..robots.collision import CollisionChecker

        key = (arm, tuple(ignore), both_hands)
        if key not in self._carry:
            self._carry[key] = CollisionChecker(self.robot, self.world_wo, attached=(
                arm, self.name, self.geo, T_tcp_obj, tuple(ignore), both_hands), self_pairs_from=self.base_ck)
        ck = self._carry[key]
        ck.set_attached_pose(T_tcp_obj)
        return ck

    def grasps(self, gripper, support):
        """Grasp candidates at rest on the table ('table') or mid-air (None), cached on the object."""
        plane = None if support is None or self.plane is None else \
            (tuple(np.round(self.plane[0], 9)), round(float(self.plane[1]), 9))
        key = ("plan_grasps", gripper, plane, self.config, self.seed)
        if key not in self.obj.cache:
            t0 = time.perf_counter()
            self.obj.cache[key] = compute_grasps(self.obj, gripper, config=self.config,
                                                 support=None if support is None else self.plane, seed=self.seed)
            self.tick("grasps", t0)
        return self.obj.cache[key]


def _check_fn(ctx, ck, arm, q_full, opening=None):
    """``check(q_arm) -> ''|reason`` for arm moving with the others at q_full."""
    idx = ctx.robot.arm_info(arm).idx
    qf = np.array(q_full, float)
    if opening is not None:
        ck.set_gripper_opening(arm, opening)

    def check(q):
        qf[idx] = q
        if ck.in_collision(qf):
            pairs = ck.colliding_pairs(qf)  # the names cost ~20 checks: only for reasons
            return "collision " + ", ".join(f"{a} ~ {b}" for a, b in pairs[:2])
        return ""

    def fast(q):
        qf[idx] = q
        return "collision" if ck.in_collision(qf) else ""

    def first(Q):
        """Index of the first arm configuration of Q (N, n) in collision, -1 if none (one batch call)."""
        Qf = np.repeat(qf[None], len(Q), axis=0)
        Qf[:, idx] = Q
        return ck.first_collision(Qf)

    check.fast = fast  # searches (RRT, straight joint paths) test many states and only need yes/no
    check.first = first
    return check


def _ik_free(ctx, arm, T, seed_q, check, iters=None, tries=3, name=True):
    """IK for T collision-free under ``check``: warm-started from seed_q, then from ``tries`` other
    seeds spread over the arm's seed-table poses nearest T (other IK branches: elbow out, …).
    (q, '') or (None, why); ``name=False``: a collision is reported as just 'collision' (naming
    the pairs costs ~20 checks, worth it only for a reason someone reads)."""
    robot = ctx.robot
    iters = iters or IK_ITERS
    fast = getattr(check, "fast", check)  # yes/no per solution; the colliding pairs are named once, at the end
    res = robot.ik(arm, T, q_seed=seed_q, timeout=IK_SAFETY, max_iters=iters)
    if not res.success:
        why, hit = "IK: " + res.reason, None
        if "out of reach" in why:
            return None, why
    elif not fast(res.q):
        return res.q, ""
    else:
        why, hit = "", res.q
    for q0 in _table_seeds(ctx, arm, T, tries):
        res = robot.ik(arm, T, q_seed=q0, timeout=IK_SAFETY, max_iters=iters)
        if res.success:
            if not fast(res.q):
                return res.q, ""
            hit = res.q
    return None, ((check(hit) if name else "collision") if hit is not None else why)


def _reach_pick(ctx, arm, T_pick, check, tries=3, iters=None):
    """(q_pick, q_pre, why, straight) for a grasp at rest: IK at the pick and at the pre-grasp PRE_GRASP back
    from it, both collision-free under ``check``. IK branches are tried from home, then from ``tries``
    seed-table poses near the pick; the first branch whose pre-grasp lies on a free straight joint
    line from home wins, else the first branch found. (A branch that is far round, a shoulder turned
    160°, is often unreachable from home at all: every pose that used it paid a failed RRT search.)
    ``straight``: the pre-grasp is on such a line (no search needed for ``move``)."""
    robot = ctx.robot
    qh = robot.home(arm)
    T_pre = _backed(T_pick, PRE_GRASP)
    first, why, hit = None, "", None
    fast = getattr(check, "fast", check)  # the colliding pairs are named once, for the reason only
    for q0 in [qh, *_table_seeds(ctx, arm, T_pick, tries)]:
        res = robot.ik(arm, T_pick, q_seed=q0, timeout=IK_SAFETY, max_iters=iters or IK_ITERS)
        if not res.success:
            why = why or "IK: " + res.reason
            if "out of reach" in res.reason:
                break
            continue
        if fast(res.q):
            if not why:  # the first failure is the one reported; its pairs are named at the end
                why, hit = "collision", res.q
            continue
        q_pre, w = _ik_free(ctx, arm, T_pre, res.q, check, tries=0)
        if q_pre is None:
            why = f"the pre-grasp pose {PRE_GRASP * 100:.0f} cm back: {w}"
            continue
        if joint_path(qh, q_pre, check).ok:
            return res.q, q_pre, "", True
        first = first or (res.q, q_pre)
    if first is not None:
        return first[0], first[1], "", False
    return None, None, (check(hit) if why == "collision" else why), False


def _table_seeds(ctx, arm, T, n):
    """n joint vectors from the arm's IK seed table whose poses are near T, spread over the 48 nearest."""
    if n <= 0:
        return []
    import pinocchio as pin

    _, _, solver = ctx.robot._solver(arm)
    Tr = ctx.robot._base_inv @ T
    near = solver.table.nearest(pin.SE3(Tr[:3, :3], Tr[:3, 3]), 48)[0]
    return list(near[:: max(1, len(near) // n)][:n])


def _arm_ok(robot, arm, Ts: np.ndarray, slack: float = -0.1) -> np.ndarray:
    """(N,) cheap pre-test of TCP poses Ts (N, 4, 4) for ``arm``: within its reach sphere and
    approached from the arm's side (the approach axis does not point back at its shoulder)."""
    c, r = robot.reach_sphere(arm)
    d = Ts[:, :3, 3] - c
    dist = np.linalg.norm(d, axis=1)
    facing = np.einsum("nj,nj->n", Ts[:, :3, 2], d) / np.maximum(dist, 1e-9)
    return (dist <= 0.98 * r) & (facing > slack)


def _present(ctx, arm, ori, pos, T_obj_tcp, q_seed, check, tries=0):
    """The first presentation position (in ``pos`` order) at which ``arm`` holds the object in
    orientation ``ori`` collision-free: (q, T_world_object, '') or (None, None, why), why as found
    at the first position (the region's centre). One IK per position, warm-started from q_seed
    (the solver restarts from its seed table by itself): over every plan of bench/plan.py, a
    further seed-table start found 1 presentation in 1,980 tries and doubled the cost of a failure."""
    why = "no presentation position reachable"
    for k, p in enumerate(pos):
        T_o = object_pose(ctx.obj, ori.R_world_object, p)
        q, w = _ik_free(ctx, arm, T_o @ T_obj_tcp, q_seed, check, tries=tries, name=k == 0)
        if q is not None:
            return q, T_o, ""
        if k == 0:
            why = w
    return None, None, why


def _backed(T, dist):
    """T moved back along its approach axis (−z) by dist."""
    out = T.copy()
    out[:3, 3] -= dist * T[:3, 2]
    return out


def _raised(T, dz):
    out = T.copy()
    out[2, 3] += dz
    return out


def _segment(ctx, kind, arm, qs, opening, t0, planner):
    a = ctx.robot.arm_info(arm)
    t = time_parameterize(qs, a.velocity, a.acceleration) + t0
    robot = ctx.robot
    Ts = np.array([robot.fk(arm, q) for q in qs])
    grip = np.broadcast_to(np.asarray(opening, float), (len(qs),)).copy() if np.ndim(opening) == 0 else np.asarray(opening)
    return Segment(kind, arm, t, np.asarray(qs), grip, Ts, planner)


def _hold(robot, kind, arm, q, g_from, g_to, t0, duration=0.5, n=6):
    """The arm stays at q while its gripper goes from g_from to g_to [m] (grip, release)."""
    return Segment(kind, arm, t0 + np.linspace(0, duration, n), np.repeat(q[None], n, axis=0),
                   np.linspace(g_from, g_to, n), np.repeat(robot.fk(arm, q)[None], n, axis=0), "hold")


def _connect(ctx, arm, qa, qb, check, cart=None, free_end=False):
    """A path from qa to qb: Cartesian between the given poses when ``cart`` = (Ta, Tb), else/then
    straight in joint space, then RRTConnect. ``free_end``: the last segment of an arm (nothing
    was checked against qb but qb itself), so a free Cartesian path that reaches Tb on another IK
    branch beats a joint-space search."""
    r_cart = None
    if cart is not None:
        r = cartesian_path(ctx.robot, arm, interpolate_poses(*cart), qa, check)
        if r.ok and np.abs(r.q[-1] - qb).max() < 1e-3:
            return r
        # a Cartesian path that ends on another IK branch is not used where later checks (the other
        # hand's, the next segment's) were made against qb
        r_cart = r if r.ok and free_end else None
    r = joint_path(qa, qb, check)
    if r.ok:
        return r
    if r_cart is not None:
        return r_cart  # (a wrist turned the other way round: 4 of the TV remote's 5 blocked handovers)
    lo, hi = ctx.robot.joint_limits(arm)
    r = rrt_path(qa, qb, lo, hi, check, seed=ctx.seed, max_iter=ctx.rrt_iters)
    if not r.ok and r.iterations >= ctx.rrt_iters and ctx.escalate and ctx.rrt_iters < RRT_BUDGETS[-1]:
        # (same seed: the first rrt_iters iterations repeat, then it goes on); a failure now is final
        # for this exchange: no second pass is owed to it
        return rrt_path(qa, qb, lo, hi, check, seed=ctx.seed, max_iter=RRT_BUDGETS[-1])
    if not r.ok and r.iterations >= ctx.rrt_iters:
        ctx.rrt_exhausted = True
        ctx.rrt_exhaust_count += 1
    return r


def _passes(ctx, search, name) -> dict:
    """Run a mode's search with a small RRT-Connect budget first, then, only when it failed and some
    search ran out of iterations, again with the full budget. 90 % of the joint paths that the
    fallback finds at all take < 200 iterations (median 22), while each failed search costs the full
    budget; most failures are final ones (a goal the arm cannot reach from home), so they are paid
    cheaply first. Same seed, same result: a search that succeeds within the small budget returns the
    same path under the large one. In H2G2 the full pass revisits only the mid-air poses where a
    search ran out (the others failed for good), and set 1 is computed once. The funnel reports the
    last pass for each pose."""
    start = len(ctx.funnel)
    out = None
    for k, budget in enumerate(RRT_BUDGETS):
        ctx.rrt_iters, ctx.rrt_exhausted = budget, False
        t0 = time.perf_counter()
        out = search(ctx)
        if out["ok"] or not ctx.rrt_exhausted or k == len(RRT_BUDGETS) - 1:
            return out
        ctx.tick(f"{name}: quick pass (RRT-Connect {budget} iterations)", t0)
        if ctx.exhausted_at:  # H2G2: only the mid-air poses where a search ran out are tried again
            ctx.retry = set(ctx.exhausted_at)
            names = {_pose_stage(*key) for key in ctx.retry}
            ctx.funnel[start:] = [f for f in ctx.funnel[start:] if f["stage"] not in names]
            ctx.exhausted_at = set()
        else:
            del ctx.funnel[start:]
        ctx.memo = {key: v for key, v in ctx.memo.items() if v[0] is not None}  # failed picks are retried
    return out


def _pose_stage(a1, a2, m) -> str:
    return f"h2g2 {a1}->{a2} mid-air pose {m}"


def _scores(scored, i):
    return {**{t: float(scored.terms[i, k]) for k, t in enumerate(TERMS)}, "total": float(scored.total[i])}


# ---- direct -------------------------------------------------------------------------------------
def _direct(ctx) -> dict:
    """Try single-arm plans; returns {'ok': bool, 'status', 'reason', ...plan fields}."""
    robot = ctx.robot
    t0 = time.perf_counter()
    oris = orientations(ctx.obj, ctx.d_world)
    pos = positions(ctx.scene.human)
    best_fail = ("no_grasp", "no grasp candidate")
    # counts are summed over the arms tried (each arm has its own gripper's candidates)
    counts = {"candidates_all_arms": 0, "gc5_feasible_reachable": 0, "pick": 0, "lift": 0, "present": 0, "motion": 0}
    died: dict[str, int] = {}
    arms = sorted(robot.arms, key=lambda a: np.linalg.norm(robot.reach_sphere(a)[0] - ctx.T_obj[:3, 3]))
    for arm in arms:
        g = robot.arm_info(arm).gripper
        cands = ctx.grasps(g, "table")
        counts["candidates_all_arms"] += len(cands)
        if not len(cands):
            died["no collision-free grasp at rest"] = died.get("no collision-free grasp at rest", 0) + 1
            continue
        t1 = time.perf_counter()
        scored = [score_grasps(ctx.obj, cands, direction=p.direction_obj, up=p.up_obj, zones=ctx.zones,
                               config=ctx.config) for p in oris[:4]]
        ctx.tick("gc5", t1)
        # (total + etiquette − motion cost, grasp, orientation) over every feasible combination, best first
        trials = []
        Ts_pick = ctx.T_obj @ cands.Ts_object_tcp
        pick_ok = _arm_ok(robot, arm, Ts_pick)
        turn_pick = _turn(robot.fk(arm, robot.home(arm))[:3, :3], Ts_pick[:, :3, :3])
        for j, s in enumerate(scored):
            T_o = object_pose(ctx.obj, oris[j].R_world_object, pos[0])
            Ts_hand = T_o @ cands.Ts_object_tcp
            ok = s.feasible & pick_ok & _arm_ok(robot, arm, Ts_hand)
            # motion cost: how far the gripper turns, from home to the pick and on to the presentation
            cost = MOTION_COST * (turn_pick + _turn(Ts_pick[:, :3, :3], Ts_hand[:, :3, :3]))
            rank = s.total + 0.2 * oris[j].etiquette - cost
            trials.extend((float(rank[i]), int(i), j) for i in np.flatnonzero(ok))
        counts["gc5_feasible_reachable"] += len({i for _, i, _ in trials})
        if not trials:
            if not any(sc_.feasible.any() for sc_ in scored):
                reasons = sorted(set(scored[0].reasons) - {""})
                best_fail = _worse(best_fail, ("no_grasp", "no grasp satisfies GC5 at the presentation: "
                                               + "; ".join(reasons[:3])))
            else:
                best_fail = _worse(best_fail, ("unreachable", f"{arm}: no GC5-feasible grasp is within the arm's "
                                               "reach at both the pick and the presentation"))
            continue
        trials.sort(key=lambda x: (-x[0], x[1], x[2]))
        q_home = robot.home()
        untried = len({i for _, i, _ in trials} - {i for _, i, _ in trials[:MAX_DIRECT_TRIALS]})
        if untried:
            key = f"not tried (beyond the best {MAX_DIRECT_TRIALS} grasp-orientation pairs of the arm)"
            died[key] = died.get(key, 0) + untried
        for _, i, j in trials[:MAX_DIRECT_TRIALS]:
            out = _try_direct(ctx, arm, cands, scored[j], i, oris[j], pos, q_home, counts, died)
            if out["ok"]:
                ctx.tick("direct", t0)
                ctx.funnel.append(_stage("direct", counts, died))
                return out
            best_fail = _worse(best_fail, (out["status"], out["reason"]))
    ctx.tick("direct", t0)
    ctx.funnel.append(_stage("direct", counts, died))
    return {"ok": False, "status": best_fail[0], "reason": best_fail[1]}


def _turn(Ra: np.ndarray, Rb: np.ndarray) -> np.ndarray:
    """(N,) rotation angles [rad] from Ra (3, 3) or (N, 3, 3) to Rb (N, 3, 3)."""
    tr = np.einsum("...ij,...ij->...", np.broadcast_to(Ra, Rb.shape), Rb)  # trace(Ra^T Rb)
    return np.arccos(np.clip((tr - 1) / 2, -1.0, 1.0))


_SEVERITY = {"no_grasp": 0, "unreachable": 1, "ik_fail": 2, "collision": 3, "regrasp_fail": 4}


def _worse(a, b):
    """Keep the failure that got furthest (collision after IK after reach…)."""
    return b if _SEVERITY.get(b[0], 0) >= _SEVERITY.get(a[0], 0) else a


def _stage(name, counts, died):
    keys = list(counts)
    return {"stage": name, "counts": dict(counts), "entered": counts[keys[0]], "survived": counts[keys[-1]],
            "died": dict(died)}


def _try_direct(ctx, arm, cands, scored, i, ori, pos, q_home, counts, died):
    T_obj_tcp = cands.Ts_object_tcp[i]
    opening = float(cands.openings[i])
    width = float(cands.widths[i])
    T_pick = ctx.T_obj @ T_obj_tcp
    chk_open = _check_fn(ctx, ctx.pick_ck, arm, q_home, opening)
    q_pick, q_pre, why, _ = _reach_pick(ctx, arm, T_pick, chk_open)
    if q_pick is None:
        if why.startswith("the pre-grasp"):
            key = "pre-grasp blocked"
        else:
            key = "pick out of reach" if "out of reach" in why else ("pick in collision" if "collision" in why
                                                                     else "pick: no IK")
            why = f"the pick pose: {why}"
        died[key] = died.get(key, 0) + 1
        return {"ok": False, "status": "unreachable" if "reach" in key else ("collision" if "collision" in why else "ik_fail"),
                "reason": f"{arm}: {why}"}
    counts["pick"] += 1
    T_pre = _backed(T_pick, PRE_GRASP)
    T_tcp_obj = np.linalg.inv(T_obj_tcp)
    lift_ck = ctx.carry(arm, T_tcp_obj, ignore=("table",))
    chk_lift = _check_fn(ctx, lift_ck, arm, q_home, width)
    T_lift = _raised(T_pick, LIFT)
    q_lift, why = _ik_free(ctx, arm, T_lift, q_pick, chk_lift)
    if q_lift is None:
        died["lift blocked"] = died.get("lift blocked", 0) + 1
        return {"ok": False, "status": "collision" if "collision" in why else "ik_fail",
                "reason": f"{arm}: lifting {LIFT * 100:.0f} cm: {why}"}
    counts["lift"] += 1
    carry_ck = ctx.carry(arm, T_tcp_obj, ignore=())
    chk_carry = _check_fn(ctx, carry_ck, arm, q_home, width)
    q_hand, T_hand, why = _present(ctx, arm, ori, pos, T_obj_tcp, q_lift, chk_carry)
    if q_hand is None:
        died["presentation unreachable"] = died.get("presentation unreachable", 0) + 1
        return {"ok": False, "status": "unreachable" if "reach" in why else ("collision" if "collision" in why else "ik_fail"),
                "reason": f"{arm}: presenting {ori.label}: {why}"}
    counts["present"] += 1
    segs, why = _direct_segments(ctx, arm, q_home, q_pre, q_pick, q_lift, q_hand, T_pre, T_pick, T_lift,
                                 T_hand @ T_obj_tcp, opening, width, chk_open, chk_lift, chk_carry, free_end=True)
    if segs is None:
        died["motion blocked"] = died.get("motion blocked", 0) + 1
        return {"ok": False, "status": "collision" if "collision" in why else "ik_fail", "reason": f"{arm}: {why}"}
    counts["motion"] += 1
    T_hand = _held_at_end(ctx, segs[-1], T_obj_tcp)
    C = scored.human.C[i]
    used = UsedGrasp(arm, T_obj_tcp, width, cands.contacts[i], _scores(scored, i), "pick_and_present")
    return {"ok": True, "status": "ok", "reason": "", "grasps": (used,), "segments": segs,
            "T_world_object_handover": T_hand, "human_grasp_point_object": C}


def _direct_segments(ctx, arm, q_home, q_pre, q_pick, q_lift, q_hand, T_pre, T_pick, T_lift, T_hand_tcp,
                     opening, width, chk_open, chk_lift, chk_carry, free_end=False):
    """The six segments of one arm: the pick part (cached per grasp, see ``_pick_segments``), then
    the carry to ``q_hand`` (``free_end``: or to wherever a free Cartesian path reaches T_hand_tcp,
    see ``_connect``)."""
    t1 = time.perf_counter()
    segs, why = _pick_segments(ctx, arm, q_home, q_pre, q_pick, q_lift, T_pre, T_pick, opening, width,
                               chk_open, chk_lift)
    if segs is None:
        ctx.tick("motion", t1)
        return None, why
    robot = ctx.robot
    q_end = segs[-1].q[-1]
    r = _connect(ctx, arm, q_end, q_hand, chk_carry, (robot.fk(arm, q_end), T_hand_tcp), free_end)
    ctx.tick("motion", t1)
    if not r.ok:
        return None, f"handover: {r.reason}"
    return (*segs, _segment(ctx, "handover", arm, r.q, width, segs[-1].t[-1], r.planner)), ""


def _held_at_end(ctx, seg, T_obj_tcp):
    """The object's pose at the end of the handover segment, where FK puts it: the presentation
    target within the IK tolerance (1e-5), and exactly what the plan's replay shows, also when the
    segment ended on another IK branch than the presentation's (``_connect``'s free end)."""
    return ctx.robot.fk(seg.arm, seg.q[-1]) @ np.linalg.inv(T_obj_tcp)


def _pick_key(arm, T_pick, q_pre, q_pick, q_lift, opening, width):
    return ("pick", arm, T_pick.tobytes(), q_pre.tobytes(), q_pick.tobytes(), q_lift.tobytes(), opening, width)


def _pick_segments(ctx, arm, q_home, q_pre, q_pick, q_lift, T_pre, T_pick, opening, width, chk_open, chk_lift):
    """move, approach, decide_grasp_site, grip and lift for one grasp at rest. They depend only on
    the grasp and its IK solutions, not on where the object goes next, so they are computed once per
    planning call and reused by every presentation and mid-air pose that uses the grasp — a blocked
    pick fails once, not once per pose. Same inputs, same seed: the same result as recomputing."""
    key = _pick_key(arm, T_pick, q_pre, q_pick, q_lift, opening, width)
    if key in ctx.memo:
        return ctx.memo[key]
    escalate, ctx.escalate = ctx.escalate, False  # a pick's searches that run out wait for the full pass
    try:
        return _pick_segments_search(ctx, key, arm, q_home, q_pre, q_pick, q_lift, T_pre, T_pick, opening, width,
                                     chk_open, chk_lift)
    finally:
        ctx.escalate = escalate


def _pick_segments_search(ctx, key, arm, q_home, q_pre, q_pick, q_lift, T_pre, T_pick, opening, width, chk_open,
                          chk_lift):
    """``_pick_segments``' work, its result stored in ``ctx.memo[key]``."""
    robot = ctx.robot
    qh = q_home[robot.arm_info(arm).idx]
    segs, t = [], 0.0
    T_near = _backed(T_pick, NEAR)
    plan = [("move", qh, q_pre, None), ("approach", q_pre, None, (T_pre, T_near)),
            ("decide_grasp_site", None, q_pick, (T_near, T_pick))]
    q_cur = qh
    out = None
    for kind, qa, qb, cart in plan:
        qa = q_cur if qa is None else qa
        if qb is None:  # approach: Cartesian to the near pose, joints follow
            r = cartesian_path(robot, arm, interpolate_poses(*cart), qa, chk_open)
        else:
            r = _connect(ctx, arm, qa, qb, chk_open, cart)
        if not r.ok:
            out = (None, f"{kind}: {r.reason}")
            break
        seg = _segment(ctx, kind, arm, r.q, opening, t, r.planner)
        segs.append(seg)
        t = seg.t[-1]
        q_cur = r.q[-1]
    if out is None:
        seg = _hold(robot, "grip", arm, q_cur, opening, width, t)
        segs.append(seg)
        t = seg.t[-1]
        r = cartesian_path(robot, arm, interpolate_poses(robot.fk(arm, q_cur), _raised(robot.fk(arm, q_cur), LIFT)),
                           q_cur, chk_lift)
        if not r.ok:  # the warm-started IK drifted to a blocked branch: go to the checked lift pose instead
            r2 = joint_path(q_cur, q_lift, chk_lift)
            r = r2 if r2.ok else r
        if not r.ok:
            out = (None, f"lift: {r.reason}")
        else:
            segs.append(_segment(ctx, "lift", arm, r.q, width, t, r.planner))
            out = (tuple(segs), "")
    ctx.memo[key] = out
    return out


# ---- H2G2 ---------------------------------------------------------------------------------------
def midair_poses(ctx) -> list[np.ndarray]:
    """Mid-air object poses between the arms: on the robot's midline 0.36–0.44 m ahead of and
    0.05–0.15 m below the shoulders (where a two-arm reachability map of the humanoid peaks), in four
    object orientations (as at rest, turned 90° about z, x and y); for longer arms (Baxter) also
    1.3× further ahead, where their hands meet without folding against the body."""
    robot = ctx.robot
    centres = np.array([robot.reach_sphere(a)[0] for a in robot.arms])
    mid = centres.mean(axis=0)
    fwd = robot.base[:3, 0]
    rest_R = ctx.T_obj[:3, :3]
    Rx = np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0.0]])
    Ry = np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0.0]])
    out = []
    Rz = np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1.0]])
    # longer arms meet further out (Baxter's 1.4 m reach sphere): scaled from the humanoid's 0.73 m
    scale = float(np.clip(np.mean([robot.reach_sphere(a)[1] for a in robot.arms]) / 0.734, 1.0, MIDAIR_SCALE_MAX))
    for sc in ((1.0,) if scale < 1.1 else (1.0, scale)):  # (the humanoid itself is at 1.0005)
        for f, dz in ((0.40, -0.10), (0.36, -0.15), (0.44, -0.05)):
            p = mid + f * sc * fwd + np.array([0, 0, dz])
            for R in (rest_R, Rz @ rest_R, Rx @ rest_R, Ry @ rest_R):
                out.append(object_pose(ctx.obj, R, p))
    return out


def _h2g2(ctx) -> dict:
    """Both hand orders (hand 1 picks, hand 2 presents) searched together: their mid-air poses are
    visited in turn, the nearest arm's first, so that an order whose poses all fail (the mug, whose
    nearer hand cannot be reached round by the other) does not hold up the one that works."""
    robot = ctx.robot
    if len(robot.arms) < 2:
        return {"ok": False, "status": "regrasp_fail", "reason": f"{robot.name} has one arm: H2G2 needs two"}
    t0 = time.perf_counter()
    arms = sorted(robot.arms, key=lambda a: np.linalg.norm(robot.reach_sphere(a)[0] - ctx.T_obj[:3, 3]))
    searches = [_h2g2_arms(ctx, a1, a2) for a1, a2 in ((arms[0], arms[1]), (arms[1], arms[0]))]
    best = None
    while searches:
        for g in list(searches):
            out = next(g)  # one mid-air pose of this order (None: it failed there), or its final answer
            if out is None:
                continue
            searches.remove(g)
            if out["ok"]:
                for other in searches:
                    other.close()
                ctx.tick("h2g2", t0)
                return out
            if best is None or out.get("progress", 0) > best.get("progress", 0):
                best = out
    ctx.tick("h2g2", t0)
    return best


def _h2g2_arms(ctx, a1, a2):
    """H2G2 with hand a1 picking and a2 presenting, as a generator: it yields None after each
    mid-air pose that failed and, last, the answer (a plan dict, ok or not)."""
    robot = ctx.robot
    g1, g2 = robot.arm_info(a1).gripper, robot.arm_info(a2).gripper
    c1 = ctx.grasps(g1, "table")
    c2 = ctx.grasps(g2, None)
    oris = orientations(ctx.obj, ctx.d_world)
    pos = positions(ctx.scene.human)
    q_home = robot.home()
    t1 = time.perf_counter()
    s1 = score_grasps(ctx.obj, c1, exclude=("functionality", "manners"), zones=ctx.zones, config=ctx.config)
    s2s = [score_grasps(ctx.obj, c2, direction=p.direction_obj, up=p.up_obj, zones=ctx.zones, config=ctx.config)
           for p in oris[:3]]
    ctx.tick("gc5", t1)
    # set 1 at the pick (independent of the mid-air pose): reachable pick, pre-grasp and lift
    t1 = time.perf_counter()
    cached = ctx.memo.get(("set1", a1))
    pick = [] if cached is None else list(cached[0])
    straight = {} if cached is None else cached[1]  # grasp -> its pre-grasp is a straight joint line from home
    ok1 = s1.feasible & _arm_ok(robot, a1, ctx.T_obj @ c1.Ts_object_tcp)
    attempts = 0
    for i in s1.order if cached is None else ():
        if not ok1[i]:
            continue
        if len(pick) >= MAX_PICK or attempts >= 3 * MAX_PICK:
            break
        attempts += 1
        T_pick = ctx.T_obj @ c1.Ts_object_tcp[i]
        chk = _check_fn(ctx, ctx.pick_ck, a1, q_home, float(c1.openings[i]))
        q_pick, q_pre, _, straight[int(i)] = _reach_pick(ctx, a1, T_pick, chk, tries=1, iters=IK_ITERS_SET1)
        if q_pick is None:
            continue
        lift_ck = ctx.carry(a1, np.linalg.inv(c1.Ts_object_tcp[i]), ignore=("table",))
        q_lift, _ = _ik_free(ctx, a1, _raised(T_pick, LIFT), q_pick, _check_fn(ctx, lift_ck, a1, q_home,
                                                                                  float(c1.widths[i])), tries=1,
                             name=False)
        if q_lift is None:
            continue
        pick.append((int(i), q_pre, q_pick, q_lift))
    ctx.memo[("set1", a1)] = (tuple(pick), straight)
    ctx.tick("h2g2 set 1 at the pick", t1)
    n1_feasible = int(s1.feasible.sum())
    if not pick:
        ctx.funnel.append({"stage": f"h2g2 {a1}->{a2} pick", "counts": {"set1_candidates": len(c1), "set1_gc5_without_functionality_manners": n1_feasible,
                           "set1_pick": 0}, "entered": len(c1), "survived": 0,
                           "died": {"no reachable, collision-free pick": 1}})
        yield {"ok": False, "status": "regrasp_fail", "progress": 0,
               "reason": f"hand 1 ({a1}) cannot pick the object: no grasp reachable and collision-free at rest"}
        return
    best = None
    # most promising mid-air poses first: how many of each set pass the cheap reach test there
    poses = midair_poses(ctx)
    pick_T = c1.Ts_object_tcp[[p[0] for p in pick]]
    feas2 = np.zeros(len(c2), bool)
    for s2 in s2s:
        feas2 |= s2.feasible
    promise = [min(int(_arm_ok(robot, a1, T @ pick_T).sum()), int(_arm_ok(robot, a2, T @ c2.Ts_object_tcp[feas2],
                                                                        slack=0.2).sum())) for T in poses]
    for m in sorted(range(len(poses)), key=lambda k: (-promise[k], k)):
        if ctx.retry is not None and (a1, a2, m) not in ctx.retry:
            continue  # the quick pass found this pose failing for good
        exhausted = ctx.rrt_exhaust_count
        T_mid = poses[m]
        tm = time.perf_counter()
        t_exchange = 0.0  # of which planning the exchange motions of compatible pairs
        st = {"set1_candidates": len(c1), "set1_gc5_without_functionality_manners": n1_feasible, "set1_pick": len(pick), "set1_midair": 0,
              "set2_candidates": len(c2), "set2_gc5": 0, "set2_midair": 0, "pairs_boxes": 0, "pairs_robot": 0,
              "pairs_present": 0}
        died = {}
        # set 1 at mid-air: hand 1 holds the object there
        mid1 = []
        pick = [p for p in pick if ctx.memo.get(_pick_key(a1, ctx.T_obj @ c1.Ts_object_tcp[p[0]], *p[1:],
                                                          float(c1.openings[p[0]]), float(c1.widths[p[0]])),
                                                (1,))[0] is not None]  # drop picks whose motion failed
        if not pick:
            ctx.funnel.append({"stage": _pose_stage(a1, a2, m), "counts": st, "entered": len(c1),
                               "survived": 0, "died": {"every pick's motion is blocked": 1},
                               **_pose_times(tm, t_exchange)})
            break
        for i, q_pre, q_pick, q_lift in pick:
            T_tcp_obj = np.linalg.inv(c1.Ts_object_tcp[i])
            ck = ctx.carry(a1, T_tcp_obj, ignore=())
            q, _ = _ik_free(ctx, a1, T_mid @ c1.Ts_object_tcp[i], q_lift, _check_fn(ctx, ck, a1, q_home,
                                                                                  float(c1.widths[i])), tries=1,
                            name=False)
            if q is not None:
                mid1.append((i, q_pre, q_pick, q_lift, q))
        st["set1_midair"] = len(mid1)
        if not mid1:
            died["hand 1 cannot hold it there"] = 1
            ctx.funnel.append({"stage": _pose_stage(a1, a2, m), "counts": st, "entered": len(c1), "survived": 0,
                               "died": died, **_pose_times(tm, t_exchange)})
            _note_exhausted(ctx, (a1, a2, m), exhausted)
            yield None
            continue
        # set 2: full GC5 at some presentation orientation, reachable at mid-air (object held by hand 1)
        cand2 = []
        reach2 = _arm_ok(robot, a2, T_mid @ c2.Ts_object_tcp, slack=0.2)
        for j, s2 in enumerate(s2s):
            T_o = object_pose(ctx.obj, oris[j].R_world_object, pos[0])
            ok2 = s2.feasible & reach2 & _arm_ok(robot, a2, T_o @ c2.Ts_object_tcp)
            for i2 in s2.order:
                if ok2[i2]:
                    cand2.append((float(s2.total[i2]) + 0.2 * oris[j].etiquette, int(i2), j))
        cand2.sort(key=lambda x: (-x[0], x[1], x[2]))
        seen, uniq = set(), []
        for c in cand2:
            if c[1] not in seen:
                seen.add(c[1])
                uniq.append(c)
        st["set2_gc5"] = len(uniq)
        # box test in the object frame: hand 1's gripper (closed on the object) vs hand 2's (open)
        i1s = np.array([x[0] for x in mid1])
        i2s = np.array([x[1] for x in uniq[:MAX_SET]], int)
        if not len(i2s):
            died["no grasp of hand 2 satisfies GC5"] = 1
            ctx.funnel.append({"stage": _pose_stage(a1, a2, m), "counts": st, "entered": len(c1), "survived": 0,
                               "died": died, **_pose_times(tm, t_exchange)})
            _note_exhausted(ctx, (a1, a2, m), exhausted)
            yield None
            continue
        clash = _gripper_clash(c1, i1s, g1, c2, i2s, g2)  # (n1, n2)
        st["pairs_boxes"] = int((~clash).sum())
        # rank pairs by both scores, and by how far apart the two hands hold it (arms crowd less)
        p1 = c1.Ts_object_tcp[i1s][:, :3, 3]
        p2 = c2.Ts_object_tcp[i2s][:, :3, 3]
        sep = np.linalg.norm(p1[:, None] - p2[None], axis=2)
        # and picks whose move needs a search last among equals: most such searches fail
        bent = np.array([not straight.get(int(i), True) for i in i1s], float)
        rank = s1.total[i1s][:, None] + np.array([x[0] for x in uniq[:MAX_SET]])[None] + 2.0 * np.minimum(sep, 0.15) \
            - BENT_PICK * bent[:, None]
        order = np.argsort(-rank, axis=None, kind="stable")
        found = None
        tries = finishes = 0
        for flat in order:
            a, b = np.unravel_index(flat, clash.shape)
            if clash[a, b]:
                continue
            i1, q_pre1, q_pick1, q_lift1, q_mid1 = mid1[a]
            _, i2, j = uniq[b]
            if ("present_fail", a2, i2, j) in ctx.memo:  # its presentation failed from another mid-air pose
                died["hand 2 cannot present it (seen before)"] = died.get("hand 2 cannot present it (seen before)", 0) + 1
                continue
            T_mid_tcp2 = T_mid @ c2.Ts_object_tcp[i2]
            # hand 2 at mid-air, hand 1 holding: the full robot check (arms, grippers, object)
            q_full = q_home.copy()
            q_full[robot.arm_info(a1).idx] = q_mid1
            ck1 = ctx.carry(a1, np.linalg.inv(c1.Ts_object_tcp[i1]), ignore=())
            chk2 = _check_fn(ctx, ck1, a2, q_full, float(c2.openings[i2]))
            tries += 1
            q2, why = _ik_free(ctx, a2, T_mid_tcp2, robot.home(a2), chk2, tries=2, name=False)
            if q2 is None:
                key2 = "hand 2 at mid-air: " + ("no IK" if why.startswith("IK") else "collision")
                died[key2] = died.get(key2, 0) + 1
                if tries >= MAX_PAIR_TRIES or (tries >= MAX_PAIR_TRIES // 3 and not st["pairs_robot"]):
                    break  # (the best third of the pairs all failed: hand 2 can hardly work at this pose)
                continue
            st["pairs_robot"] += 1
            cand = (i1, q_pre1, q_pick1, q_lift1, q_mid1, i2, j, q2)
            ctx.escalate = True  # a compatible pair: its exchange motion is worth the full search budget
            tx = time.perf_counter()
            try:
                out = _h2g2_finish(ctx, a1, a2, c1, c2, s1, s2s, oris, pos, T_mid, cand, q_home)
            finally:
                ctx.escalate = False
                t_exchange += time.perf_counter() - tx
            if out["ok"]:
                found = out
                break
            key3 = ":".join(out["reason"].split(":")[:2])[:60]
            died[key3] = died.get(key3, 0) + 1
            best = out
            finishes += 1
            if finishes >= MAX_FINISH_TRIES or tries >= MAX_PAIR_TRIES:
                break
        st["set2_midair"] = st["pairs_robot"]
        if found is None:
            died.setdefault("no collision-free pair", 1)
            ctx.funnel.append({"stage": _pose_stage(a1, a2, m), "counts": st, "entered": len(c1), "survived": 0,
                               "died": died, **_pose_times(tm, t_exchange)})
            _note_exhausted(ctx, (a1, a2, m), exhausted)
            yield None
            continue
        out = found
        st["pairs_present"] = 1
        ctx.funnel.append({"stage": _pose_stage(a1, a2, m), "counts": st, "entered": len(c1),
                           "survived": int(out["ok"]), "died": died, **_pose_times(tm, t_exchange)})
        if out["ok"]:
            out["T_world_object_midair"] = T_mid
            yield out
            return
    if best is not None:
        yield {**best, "progress": 3}  # a pair was found; the exchange failed
        return
    yield {"ok": False, "status": "regrasp_fail", "progress": 1,
           "reason": f"no mid-air pose has a compatible pair of grasps for {a1} -> {a2} (see the funnel)"}


def _pose_times(tm, t_exchange) -> dict:
    """A mid-air pose's funnel times [s]: all of it, and the pair search alone (sets at mid-air,
    box test, hand 2's IK), without planning the exchange motions of the pairs that passed."""
    total = time.perf_counter() - tm
    return {"time": total, "pair_search_time": total - t_exchange}


def _note_exhausted(ctx, key, count_before):
    """Remember a mid-air pose where an RRT-Connect search ran out of iterations (``_passes``)."""
    if ctx.rrt_exhaust_count > count_before:
        ctx.exhausted_at.add(key)


def _gripper_clash(c1, i1, g1, c2, i2, g2) -> np.ndarray:
    """(n1, n2) True where the two grippers' boxes overlap in the object frame (hand 1 closed at
    its width, hand 2 open), vectorised SAT tests."""
    from ..grasps.hand import box_geometry

    def boxes(c, idx, g, opening):
        centres, half = box_geometry(g, opening)  # (n, 3, 3) TCP frame, (3, 3)
        T = c.Ts_object_tcp[idx]
        world = np.einsum("nij,nkj->nki", T[:, :3, :3], centres) + T[:, None, :3, 3]
        return world, T[:, :3, :3], half

    w1, R1, h1 = boxes(c1, i1, g1, c1.widths[i1])
    w2, R2, h2 = boxes(c2, i2, g2, c2.openings[i2])
    n1, n2 = len(i1), len(i2)
    clash = np.zeros((n1, n2), bool)
    for a in range(3):
        for b in range(3):
            # batch: every (n1, n2) pair of box a of hand 1 against box b of hand 2
            ca = np.repeat(w1[:, a], n2, axis=0)
            Ra = np.repeat(R1, n2, axis=0)
            cb = np.tile(w2[:, b], (n1, 1))
            Rb = np.tile(R2, (n1, 1, 1))
            clash |= obb_overlap(ca, Ra, np.broadcast_to(h1[a], (len(ca), 3)), cb, Rb, h2[b]).reshape(n1, n2)
    return clash


def _h2g2_finish(ctx, a1, a2, c1, c2, s1, s2s, oris, pos, T_mid, found, q_home):
    robot = ctx.robot
    i1, q_pre1, q_pick1, q_lift1, q_mid1, i2, j, q_mid2 = found
    T1 = c1.Ts_object_tcp[i1]
    T2 = c2.Ts_object_tcp[i2]
    w1, o1 = float(c1.widths[i1]), float(c1.openings[i1])
    w2, o2 = float(c2.widths[i2]), float(c2.openings[i2])
    ori = oris[j]
    # presentation by hand 2 (hand 1 retreated)
    T_pick = ctx.T_obj @ T1
    q_full = q_home.copy()
    ck2 = ctx.carry(a2, np.linalg.inv(T2), ignore=())
    # hand 1's retreat pose at mid-air
    q_full_mid = q_home.copy()
    q_full_mid[robot.arm_info(a1).idx] = q_mid1
    q_full_mid[robot.arm_info(a2).idx] = q_mid2
    chk_ret = _check_fn(ctx, ck2, a1, q_full_mid, o1)
    ck2.set_attached_pose(np.linalg.inv(T2))
    q_ret = None
    T_held = T_mid @ T1
    shoulder = robot.reach_sphere(a1)[0]
    towards = unit(shoulder - T_held[:3, 3])
    retreats = [_backed(T_held, d) for d in (RETREAT, 0.06, 0.04)]
    for v in (np.array([0, 0, 1.0]), towards):  # straight up, or towards its own shoulder
        T = T_held.copy()
        T[:3, 3] += 0.08 * v
        retreats.append(T)
    for T_ret in retreats:
        q_ret, why = _ik_free(ctx, a1, T_ret, q_mid1, chk_ret, tries=2)
        if q_ret is not None:
            break
    retreat_home = q_ret is None  # no straight back-off: the retreat goes back to home in joint space
    if retreat_home:
        r0 = _connect(ctx, a1, q_mid1, robot.home(a1), chk_ret)
        if not r0.ok:
            return {"ok": False, "status": "regrasp_fail",
                    "reason": f"hand 1 ({a1}) cannot back off after the regrasp: {why}; to home: {r0.reason}"}
        q_ret = robot.home(a1)
    q_after = q_home.copy()
    q_after[robot.arm_info(a1).idx] = q_ret
    chk_present = _check_fn(ctx, ck2, a2, q_after, w2)
    q_hand, T_hand, why = _present(ctx, a2, ori, pos, T2, q_mid2, chk_present)
    if q_hand is None:
        # the presentation pose does not depend on the mid-air pose: other poses skip this grasp
        ctx.memo[("present_fail", a2, i2, j)] = (False,)  # (kept across passes: no search involved)
        return {"ok": False, "status": "regrasp_fail", "reason": f"hand 2 ({a2}) cannot present it ({ori.label}): {why}"}
    # the exchange at mid-air first (hand 2 comes in, hand 1 lets go and backs off): those checks
    # are cheap and fail often (a joint jump on hand 2's approach, a retreat that flips a wrist),
    # while hand 1's pick and transfer behind them may need joint-space searches
    t1 = time.perf_counter()
    carry1 = ctx.carry(a1, np.linalg.inv(T1), ignore=())
    chk_carry1 = _check_fn(ctx, carry1, a1, q_home, w1)  # (sets hand 1 closed on the object: it holds it)
    q_full = q_home.copy()
    q_full[robot.arm_info(a1).idx] = q_mid1
    chk2_open = _check_fn(ctx, carry1, a2, q_full, o2)
    T_mid2 = T_mid @ T2
    T_near2 = _backed(T_mid2, NEAR)
    q_pre2 = None
    for dist in (PRE_GRASP, 0.06, 0.04):
        T_pre2 = _backed(T_mid2, dist)
        q_pre2, why = _ik_free(ctx, a2, T_pre2, q_mid2, chk2_open, tries=2)
        if q_pre2 is not None:
            break
    if q_pre2 is None:
        ctx.tick("motion", t1)
        return {"ok": False, "status": "regrasp_fail", "reason": f"hand 2 ({a2}) pre-grasp at mid-air: {why}"}
    # hand 2's approach and decide_grasp_site now, its move from home (a search, maybe) after hand 1's
    r_app = cartesian_path(robot, a2, interpolate_poses(T_pre2, T_near2), q_pre2, chk2_open)
    r_dec = _connect(ctx, a2, r_app.q[-1], q_mid2, chk2_open, (T_near2, T_mid2)) if r_app.ok else None
    for kind, r in (("approach", r_app), ("decide_grasp_site", r_dec)):
        if not r.ok:
            ctx.tick("motion", t1)
            return {"ok": False, "status": "regrasp_fail", "reason": f"hand 2 ({a2}) {kind}: {r.reason}"}
    qg = r_dec.q[-1]
    q_full_mid[robot.arm_info(a2).idx] = qg
    chk_ret = _check_fn(ctx, ck2, a1, q_full_mid, o1)
    ck2.set_attached_pose(np.linalg.inv(T2))
    if retreat_home:
        r_ret = r0
    else:
        r_ret = cartesian_path(robot, a1, interpolate_poses(robot.fk(a1, q_mid1), T_ret), q_mid1, chk_ret)
    if not r_ret.ok:
        ctx.tick("motion", t1)
        return {"ok": False, "status": "regrasp_fail", "reason": f"hand 1 ({a1}) retreat: {r_ret.reason}"}
    ctx.tick("motion", t1)
    # hand 1: pick, lift and transfer to mid-air (hand 2 at home)
    chk_open1 = _check_fn(ctx, ctx.pick_ck, a1, q_home, o1)
    lift_ck = ctx.carry(a1, np.linalg.inv(T1), ignore=("table",))
    chk_lift1 = _check_fn(ctx, lift_ck, a1, q_home, w1)
    segs, why = _direct_segments(ctx, a1, q_home, q_pre1, q_pick1, q_lift1, q_mid1, _backed(T_pick, PRE_GRASP),
                                 T_pick, _raised(T_pick, LIFT), T_mid @ T1, o1, w1, chk_open1, chk_lift1, chk_carry1)
    if segs is None:
        return {"ok": False, "status": "regrasp_fail", "reason": f"hand 1 ({a1}): {why}"}
    t1 = time.perf_counter()
    segs = list(segs)
    segs[-1] = replace(segs[-1], kind="transfer")
    t = segs[-1].t[-1]
    r = _connect(ctx, a2, robot.home(a2), q_pre2, chk2_open)
    if not r.ok:
        ctx.tick("motion", t1)
        return {"ok": False, "status": "regrasp_fail", "reason": f"hand 2 ({a2}) move: {r.reason}"}
    for kind, r in (("move", r), ("approach", r_app), ("decide_grasp_site", r_dec)):
        seg = _segment(ctx, kind, a2, r.q, o2, t, r.planner)
        segs.append(seg)
        t = seg.t[-1]
    segs.append(_hold(robot, "grip", a2, qg, o2, w2, t))
    t = segs[-1].t[-1]
    segs.append(_hold(robot, "release", a1, q_mid1, w1, o1, t))
    t = segs[-1].t[-1]
    seg = _segment(ctx, "retreat", a1, r_ret.q, o1, t, r_ret.planner)
    segs.append(seg)
    t = seg.t[-1]
    q_after[robot.arm_info(a1).idx] = r_ret.q[-1]
    chk_present = _check_fn(ctx, ck2, a2, q_after, w2)
    r = _connect(ctx, a2, qg, q_hand, chk_present, (robot.fk(a2, qg), T_hand @ T2), free_end=True)
    if not r.ok:
        ctx.tick("motion", t1)
        return {"ok": False, "status": "regrasp_fail", "reason": f"hand 2 ({a2}) handover: {r.reason}"}
    segs.append(_segment(ctx, "handover", a2, r.q, w2, t, r.planner))
    T_hand = _held_at_end(ctx, segs[-1], T2)
    ctx.tick("motion", t1)
    s2 = s2s[j]
    used = (UsedGrasp(a1, T1, w1, c1.contacts[i1], _scores(s1, i1), "pick"),
            UsedGrasp(a2, T2, w2, c2.contacts[i2], _scores(s2, i2), "present"))
    return {"ok": True, "status": "ok", "reason": "", "grasps": used, "segments": tuple(segs),
            "T_world_object_handover": T_hand, "human_grasp_point_object": s2.human.C[i2]}


# ---- entry point --------------------------------------------------------------------------------
def plan_handover(obj, robot=None, scene=None, *, mode: str = "auto", human_zones=None, seed: int = 0,
                  config: PlannerConfig | None = None) -> HandoverPlan:
    """Plan the handover of ``obj`` (a scene object's name, a library name, an object.yaml or a mesh
    path, or an ObjectModel) by ``robot`` (default: the scene's) in ``scene`` (default 'default').

    mode: 'direct', 'h2g2' or 'auto' (direct when a single grasp satisfies GC5 at the pick and the
    presentation, else H2G2). Deterministic for a given seed. Returns a HandoverPlan whose status
    says what happened; raises StudioError only for misuse (unknown names, bad files).
    """
    from ..robots import Robot, load_robot
    from ..scene import Scene, load_scene, scene_with, scene_with_robot

    t_start = time.perf_counter()
    if mode not in MODES:
        raise StudioError(f"unknown mode {mode!r}; valid: {', '.join(MODES)}")
    config = config or load_planner_config()
    sc = scene if isinstance(scene, Scene) else load_scene(scene or "default")
    if robot is not None:
        sc = scene_with_robot(sc, robot if isinstance(robot, Robot) else load_robot(robot))
    rb = sc.robot
    name, model, T_obj = None, None, None
    if isinstance(obj, str) and any(o.name == obj for o in sc.objects):
        so = sc.object(obj)
        name, model, T_obj = so.name, so.model, so.T_world_object
    else:
        model = load_object(obj, config=config)
        name = model.name if not any(o.name == model.name for o in sc.objects) else f"{model.name}_planned"
        T_obj = default_pose(sc, model)
        sc = scene_with(sc, object_name=name, object_model=model, T_world_object=T_obj)
    h = sc.human
    T_world_human = make_T(np.column_stack([h.facing, np.cross([0, 0, 1.0], h.facing), [0, 0, 1.0]]), h.position)
    arm_joints = {a: list(rb.arm_info(a).joints) for a in rb.arms}
    base = dict(seed=seed, object_name=name, T_world_object_initial=T_obj, robot_name=rb.name,
                arm_joints=arm_joints, T_world_human=T_world_human, hand_position=h.hand)
    ctx = _Ctx(sc, rb, name, model, T_obj, human_zones, config, seed)
    ctx.tick("setup", t_start)
    heavy = [a for a in rb.arms if model.mass > rb.arm_info(a).gripper.payload]
    if len(heavy) == len(rb.arms):
        g = rb.arm_info(rb.arms[0]).gripper
        return _finish(HandoverPlan("no_grasp", f"the object ({model.mass:.2f} kg) is heavier than the gripper's "
                                    f"payload ({g.payload:.2f} kg)", "direct", "payload rule: too heavy for one hand",
                                    **base, funnel=tuple(ctx.funnel), timing=ctx.timing), t_start)
    if mode in ("auto", "direct"):
        out = _passes(ctx, _direct, "direct")
        if out["ok"] or mode == "direct":
            rule = ("forced: mode='direct'" if mode == "direct" else
                    "direct: a single grasp satisfies GC5 at the pick and at the presentation")
            return _finish(_plan(out, "direct", rule, base, ctx), t_start)
        direct_reason = out["reason"]
    out = _passes(ctx, _h2g2, "h2g2")
    rule = "forced: mode='h2g2'" if mode == "h2g2" else \
        f"h2g2: no direct grasp satisfies GC5 at both the pick and the presentation ({direct_reason})"
    return _finish(_plan(out, "h2g2", rule, base, ctx), t_start)


def _plan(out, mode, rule, base, ctx) -> HandoverPlan:
    fields = {k: out[k] for k in ("grasps", "segments", "T_world_object_handover", "T_world_object_midair",
                                  "human_grasp_point_object") if k in out}
    return HandoverPlan(out["status"], out.get("reason", ""), mode, rule, **base, **fields,
                        funnel=tuple(ctx.funnel), timing=ctx.timing)


def _finish(plan: HandoverPlan, t_start: float) -> HandoverPlan:
    plan.timing["total"] = time.perf_counter() - t_start
    return plan
