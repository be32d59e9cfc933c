"""Etiquette through the whole motion: a keep_upright object stays upright from the grip to the end
of the handover, in both modes, by the same definition the plan's referee uses."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from studio import load_object
from studio.config import load_planner_config
from studio.planner import plan_handover
from studio.planner.etiquette import UprightCheck, carried_tilts, tilt_deg
from tests.conftest import write_object

TOL = load_planner_config().handover.upright_tol_deg


@pytest.mark.parametrize("name,robot,mode", [("mug", "humanoid", "direct"), ("mug", "humanoid", "h2g2"),
                                             ("cup", "humanoid", "direct"), ("cup", "baxter", "h2g2")])
def test_a_cup_is_carried_upright_from_the_grip_to_the_end_of_the_handover(name, robot, mode):
    p = plan_handover(name, robot, mode=mode)
    assert p.ok, p.reason
    tilts = carried_tilts(p.segments, p.grasps, load_object(name).up)
    kinds = [k for k, _ in tilts]
    assert kinds[0] == "grip" and kinds[-1] == "handover" and ("transfer" in kinds) == (mode == "h2g2")
    assert max(t for _, t in tilts) <= TOL + 1e-6, tilts


def test_the_carried_tilt_is_measured_on_the_object_not_the_gripper():
    R = np.stack([np.eye(3), trimesh.transformations.rotation_matrix(np.radians(40), [1, 0, 0])[:3, :3]])
    assert np.allclose(tilt_deg(R, [0, 0, 1]), [0, 40])
    assert np.allclose(tilt_deg(R, [0, 1, 0]), [90, 50])


class Free:
    """An arm check that refuses nothing (the constraint alone is under test)."""

    last_kind = "collision"
    constraint = ""  # (motion.SampleCheck: nothing held beside collisions)

    def __call__(self, q):
        return ""

    def fast(self, q):
        return ""

    def first(self, Q):
        return -1


def _upright_at_home(robot, arm):
    """(UprightCheck, T_tcp_object): the object upright (its frame = world axes) at the arm's home."""
    T_tcp_obj = np.eye(4)
    T_tcp_obj[:3, :3] = robot.fk(arm, robot.home(arm))[:3, :3].T
    return UprightCheck(robot, arm, Free(), T_tcp_obj, [0, 0, 1], TOL), T_tcp_obj


def test_the_upright_check_refuses_a_tilted_hold_with_its_own_kind():
    from studio.world.scene import load_scene

    sc = load_scene("default")
    robot, arm = sc.robot, sc.robot.arms[0]

    q = robot.home(arm)
    ck, T_tcp_obj = _upright_at_home(robot, arm)
    assert ck(q) == "" and ck.fast(q) == ""
    lo, hi = robot.joint_limits(arm)
    wrist = q.copy()
    wrist[-2] = np.clip(q[-2] + 1.2, lo[-2], hi[-2])  # a wrist joint turned ~70°
    assert tilt_deg(robot.fk(arm, wrist)[:3, :3] @ T_tcp_obj[:3, :3], [0, 0, 1])[()] > TOL
    assert "tilted" in ck(wrist) and ck.last_kind == "tilt"
    assert ck.first(np.stack([q, q, wrist, q])) == 2


def test_projection_brings_a_tilted_hold_back_within_the_tolerance_nearby():
    from studio.world.scene import load_scene

    robot = load_scene("default").robot
    arm = robot.arms[0]
    ck, T_tcp_obj = _upright_at_home(robot, arm)
    lo, hi = robot.joint_limits(arm)
    q0 = robot.home(arm)
    assert ck.project(q0) is q0  # already upright: untouched
    rng = np.random.default_rng(3)
    moved, tilts = 0, []
    for _ in range(40):
        q = (q0 + rng.uniform(-0.6, 0.6, len(q0))).clip(lo, hi)
        before = tilt_deg(robot.fk(arm, q)[:3, :3] @ T_tcp_obj[:3, :3], [0, 0, 1])[()]
        p = ck.project(q)
        if before > TOL and p is not None:
            after = tilt_deg(robot.fk(arm, p)[:3, :3] @ T_tcp_obj[:3, :3], [0, 0, 1])[()]
            tilts.append(after)
            assert after <= TOL and ck(p) == ""
            assert np.all(p >= lo - 1e-12) and np.all(p <= hi + 1e-12)
            assert np.abs(p - q).max() < np.abs(q - q0).max() + 0.5  # near q, not back to some far pose
            moved += 1
    assert moved >= 20, moved  # most tilted samples project
    upside_down = T_tcp_obj.copy()
    upside_down[:3, :3] = T_tcp_obj[:3, :3] @ np.diag([1.0, -1.0, -1.0])
    flipped = UprightCheck(robot, arm, Free(), upside_down, [0, 0, 1], TOL)
    assert flipped.project(q0) is None  # 180° off: no gradient to follow, no answer


def test_a_projected_search_finds_upright_paths_that_rejection_misses():
    """Free space but for the constraint: upright holds all over the arm's joint space, the straight
    joint line between home and each tilting the object on the way."""
    from studio.planner.motion import joint_path, rrt_path
    from studio.world.scene import load_scene

    robot = load_scene("default").robot
    arm = robot.arms[0]
    ck, T_tcp_obj = _upright_at_home(robot, arm)
    lo, hi = robot.joint_limits(arm)
    qa, rng = robot.home(arm), np.random.default_rng(0)
    goals = []
    while len(goals) < 8:
        qb = ck.project(lo + rng.random(len(qa)) * (hi - lo))
        if qb is not None and not joint_path(qa, qb, ck).ok:
            goals.append(qb)
    solved = {}
    for method in ("projection", "rejection"):
        solved[method] = 0
        for qb in goals:
            r = rrt_path(qa, qb, lo, hi, ck, seed=1, max_iter=300, project=ck.project if method == "projection" else None)
            if not r.ok:
                assert r.kind == "no_path" and "upright" in r.reason, r.reason
                continue
            R = np.array([robot.fk(arm, q)[:3, :3] for q in r.q]) @ T_tcp_obj[:3, :3]
            assert tilt_deg(R, [0, 0, 1]).max() <= TOL
            assert np.allclose(r.q[0], qa) and np.allclose(r.q[-1], qb)
            solved[method] += 1
    assert solved["projection"] == len(goals) and solved["rejection"] < len(goals), solved


def test_h2g2_mid_air_poses_keep_an_upright_object_upright():
    from studio.planner.context import PlanContext
    from studio.planner.h2g2.poses import midair_poses
    from studio.world.scene import load_scene

    sc = load_scene("default")
    so = sc.object("mug")
    ctx = PlanContext(sc, sc.robot, so.name, so.model, so.T_world_object, (), load_planner_config(), 0)
    poses = midair_poses(ctx)
    assert len(poses) >= 8 and max(tilt_deg(T[:3, :3], so.model.up) for T in poses) < 1e-6


def test_a_keep_upright_object_modelled_lying_down_is_placed_standing(tmp_path):
    from studio.world.placement import default_pose
    from studio.world.scene import load_scene

    cyl = trimesh.creation.cylinder(radius=0.04, height=0.12)
    cyl.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))  # its axis along -y
    o = load_object(write_object(tmp_path / "jar", cyl, name="jar", axes={"up": [0, -1, 0]},
                                 etiquette={"keep_upright": True}))
    T = default_pose(load_scene("default"), o)
    assert tilt_deg(T[:3, :3], o.up)[()] < 1e-6


def test_a_blade_near_the_person_may_not_point_at_them(tmp_path):
    """Analytic: a bar whose +x half is a blade, 0.3 m in front of the person's chest."""
    from studio.planner.etiquette import hazard_toward
    from studio.world.scene import load_scene

    human = load_scene("default").human
    o = load_object(write_object(tmp_path / "blade", trimesh.creation.box([0.2, 0.02, 0.02]), name="blade", parts=[
        {"name": "blade", "role": "hazard", "center": [0.05, 0, 0], "size": [0.1, 0.02, 0.02]}]))
    chest = np.asarray(human.position, float) + [0, 0, 1.3]
    toward = np.asarray(human.facing, float) * -1  # from the person out to the robot's side
    T = np.eye(4)
    T[:3, 3] = chest + 0.3 * toward + [0, 0.01, 0]
    R_at = np.column_stack([-toward, np.cross([0, 0, 1.0], -toward), [0, 0, 1.0]])  # +x (the blade) at the person
    T_at, T_away = T.copy(), T.copy()
    T_at[:3, :3], T_away[:3, :3] = R_at, R_at @ np.diag([-1.0, -1.0, 1.0])
    far = T_at.copy()
    far[:3, 3] = chest + 1.0 * toward
    assert hazard_toward(np.stack([T_at, T_away, far]), o, human, 0.5).tolist() == [True, False, False]


def test_the_knifes_blade_never_points_at_the_person_during_the_handover():
    from studio.planner.etiquette import hazard_toward
    from studio.world.scene import load_scene

    human = load_scene("default").human
    obj = load_object("kitchen_knife")
    for robot in ("humanoid", "baxter"):
        p = plan_handover("kitchen_knife", robot, mode="h2g2")
        assert p.ok, p.reason
        s = p.segments[-1]
        Ts = np.asarray(s.T_world_tcp) @ np.linalg.inv(p.grasps[-1].T_object_tcp)
        assert s.kind == "handover" and not hazard_toward(Ts, obj, human, 0.5).any()
        assert not hazard_toward(p.T_world_object_midair, obj, human, 0.5)[0]  # where its handover starts
