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


def test_the_upright_check_refuses_a_tilted_hold_with_its_own_kind():
    from studio.scene import load_scene

    sc = load_scene("default")
    robot, arm = sc.robot, sc.robot.arms[0]

    class Free:
        last_kind = "collision"

        def __call__(self, q):
            return ""

        def fast(self, q):
            return ""

        def first(self, Q):
            return -1

    q = robot.home(arm)
    R_tcp = robot.fk(arm, q)[:3, :3]
    T_tcp_obj = np.eye(4)
    T_tcp_obj[:3, :3] = R_tcp.T  # the object upright (its frame = world axes) at home
    ck = UprightCheck(robot, arm, Free(), T_tcp_obj, [0, 0, 1], TOL)
    assert ck(q) == "" and ck.fast(q) == ""
    lo, hi = robot.joint_limits(arm)
    wrist = q.copy()
    wrist[-2] = np.clip(q[-2] + 1.2, lo[-2], hi[-2])  # a wrist joint turned ~70°
    assert tilt_deg(robot.fk(arm, wrist)[:3, :3] @ T_tcp_obj[:3, :3], [0, 0, 1])[()] > TOL
    assert "tilted" in ck(wrist) and ck.last_kind == "tilt"
    assert ck.first(np.stack([q, q, wrist, q])) == 2


def test_h2g2_mid_air_poses_keep_an_upright_object_upright():
    from studio.planner.context import PlanContext
    from studio.planner.h2g2.poses import midair_poses
    from studio.scene import load_scene

    sc = load_scene("default")
    so = sc.object("mug")
    ctx = PlanContext(sc, sc.robot, so.name, so.model, so.T_world_object, (), load_planner_config(), 0)
    poses = midair_poses(ctx)
    assert len(poses) >= 8 and max(tilt_deg(T[:3, :3], so.model.up) for T in poses) < 1e-6


def test_a_keep_upright_object_modelled_lying_down_is_placed_standing(tmp_path):
    from studio.planner.placement import default_pose
    from studio.scene import load_scene

    cyl = trimesh.creation.cylinder(radius=0.04, height=0.12)
    cyl.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))  # its axis along -y
    o = load_object(write_object(tmp_path / "jar", cyl, name="jar", axes={"up": [0, -1, 0]},
                                 etiquette={"keep_upright": True}))
    T = default_pose(load_scene("default"), o)
    assert tilt_deg(T[:3, :3], o.up)[()] < 1e-6


def test_a_blade_near_the_person_may_not_point_at_them(tmp_path):
    """Analytic: a bar whose +x half is a blade, 0.3 m in front of the person's chest."""
    from studio.planner.etiquette import hazard_toward
    from studio.scene import load_scene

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
    from studio.scene import load_scene

    human = load_scene("default").human
    obj = load_object("kitchen_knife")
    for robot in ("humanoid", "baxter"):
        p = plan_handover("kitchen_knife", robot, mode="h2g2")
        assert p.ok, p.reason
        s = p.segments[-1]
        Ts = np.asarray(s.T_world_tcp) @ np.linalg.inv(p.grasps[-1].T_object_tcp)
        assert s.kind == "handover" and not hazard_toward(Ts, obj, human, 0.5).any()
        assert not hazard_toward(p.T_world_object_midair, obj, human, 0.5)[0]  # where its handover starts
