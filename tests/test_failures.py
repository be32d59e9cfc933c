"""Typed planning failures: statuses come from kinds, the most informative failure leads, and a
presentation whose IK does not converge is an IK failure, not an unreachable pose."""

from __future__ import annotations

import numpy as np
import pytest

from studio.planner.failures import KINDS, SEVERITY, STATUSES, Failure, plan_status, rank


def test_every_kind_maps_to_a_status_and_a_readable_cause():
    for kind, (status, label) in KINDS.items():
        f = Failure(kind, "lift", "left", "details")
        assert f.status == status and status in STATUSES
        assert f.cause == f"lift: {label}" and f.message == "left: lift: details"
    with pytest.raises(ValueError, match="valid: no_grasp"):
        Failure("bad_luck", "lift")


def test_rank_puts_the_furthest_failure_first_and_the_latest_among_equals():
    a = Failure("no_ik", "pick", "left", "1")
    b = Failure("collision", "lift", "left", "2")
    c = Failure("no_ik", "presentation", "left", "3")
    d = Failure("no_path", "move", "left", "4")  # status 'collision', like b, and later
    assert rank([a, b, c, d]) == (d, b, c, a)
    assert rank([]) == ()


def test_in_h2g2_every_failure_is_a_failed_regrasp_and_its_kind_says_why():
    f = Failure("no_path", "move", "left")
    assert plan_status(f, "direct") == "collision"
    assert plan_status(f, "h2g2") == "regrasp_fail" and f.kind == "no_path"
    assert plan_status(None, "h2g2") == "ok"


def test_a_placed_failure_keeps_its_kind_and_says_where():
    f = Failure("joint_jump", "approach", "right", "joint jump of 0.4 rad").at(context="hand 2 (right)")
    assert f.kind == "joint_jump" and f.status == "ik_fail"
    assert f.message == "hand 2 (right): approach: joint jump of 0.4 rad"
    assert f.cause == "hand 2 (right): approach: joint jump"  # the funnel's cause: no numbers, so causes add up


@pytest.fixture(scope="module")
def ctx():
    from studio.config import load_planner_config
    from studio.planner.context import PlanContext
    from studio.world.scene import load_scene

    sc = load_scene("default")
    so = sc.object("mug")
    return PlanContext(sc, sc.robot, so.name, so.model, so.T_world_object, (), load_planner_config(), 0)


def test_a_presentation_whose_ik_does_not_converge_is_ik_fail_not_unreachable(ctx):
    """Inside the reach sphere (so not 'out of reach') but no IK solution: the message ends 'the pose
    may be unreachable', which a string match used to report as status 'unreachable'."""
    from studio.planner.moves import present
    from studio.planner.presentation import orientations

    robot, arm = ctx.robot, ctx.robot.arms[0]
    c, r = robot.reach_sphere(arm)
    p = c + np.array([0.0, 0.0, 0.6])  # straight above the shoulder, inside the sphere: no IK solution
    ori = orientations(ctx.obj, ctx.d_world)[0]
    T_obj_tcp = np.eye(4)
    check = ctx.arm_check(ctx.base_ck, arm, robot.home())
    shown, fail = present(ctx, arm, ori, p[None], T_obj_tcp, robot.home(arm), check)
    assert shown is None
    assert fail.kind == "no_ik" and fail.status == "ik_fail", fail
    assert "unreachable" in fail.detail  # the solver's own words, no longer parsed
    far = c + np.array([r + 0.2, 0.0, 0.0])
    _, fail = present(ctx, arm, ori, far[None], T_obj_tcp, robot.home(arm), check)
    assert fail.kind == "out_of_reach" and fail.status == "unreachable"


def test_a_failed_plan_keeps_every_failure_with_the_reported_one_first():
    from studio.planner import plan_handover

    p = plan_handover("kitchen_knife", mode="direct")  # the knife lies against the hammer
    assert p.status == "collision"
    assert p.failures and p.reason == p.failures[0].message
    sev = [SEVERITY[f.status] for f in p.failures]
    assert sev == sorted(sev, reverse=True)
    stage = p.stage("direct")
    assert stage.name.startswith("Direct") and stage.count("candidates_all_arms") == stage.entered
    assert sum(stage.died.values()) >= len(stage.failures) > 0
    assert all(f.cause in stage.died for f in stage.failures)


def test_a_one_arm_robot_in_auto_mode_reports_why_direct_failed():
    """H2G2 needs two hands: auto mode on a one-arm robot reports the direct failure itself."""
    from studio.planner import plan_handover

    p = plan_handover("kitchen_knife", "panda", mode="auto")  # the Panda's grasps of it are out of its reach
    direct = plan_handover("kitchen_knife", "panda", mode="direct")
    assert not p.ok and p.mode == "direct" and (p.status, p.reason) == (direct.status, direct.reason)
    assert p.status == "unreachable"
    assert "one arm" in p.mode_rule and "H2G2" not in p.reason
    assert p.reason == p.failures[0].message
    forced = plan_handover("kitchen_knife", "panda", mode="h2g2")
    assert forced.status == "regrasp_fail" and forced.failures[0].kind == "one_arm"


def test_an_object_no_hand_can_grasp_reports_why_in_auto_mode(tmp_path):
    """A 0.2 m crate: no candidate for any hand, so H2G2 (whose first hand picks from the table)
    cannot help; auto mode reports the direct failure with the grasp funnel's reason."""
    import trimesh

    from studio.planner import plan_handover
    from tests.conftest import write_object

    path = write_object(tmp_path / "crate", trimesh.creation.box([0.2, 0.2, 0.2]), name="crate", mass=0.5)
    p = plan_handover(str(path), mode="auto")
    assert (p.status, p.mode) == ("no_grasp", "direct") and "no hand has a grasp candidate" in p.mode_rule
    assert "85 mm stroke" in p.reason and "width outside opening" in p.reason


def test_forced_h2g2_on_an_object_too_wide_for_the_gripper_says_so(tmp_path):
    """A 12 cm cube has no grasp for an 85 mm stroke: H2G2's first hand has nothing to pick, and
    the reason says that, not that no grasp is reachable."""
    import trimesh

    from studio.planner import plan_handover
    from tests.conftest import write_object

    path = write_object(tmp_path / "crate", trimesh.creation.box([0.12, 0.12, 0.12]), name="crate")
    p = plan_handover(str(path), "humanoid", mode="h2g2")
    assert p.status == "regrasp_fail"
    assert "no grasp candidate at rest for the parallel_85 gripper (85 mm stroke)" in p.reason, p.reason
    assert p.failures[0].kind == "no_grasp"
