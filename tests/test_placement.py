"""Placement: the default spot suits the robot and the object's size, a spot can be named, and a
pick beyond reach says by how much and which way to move the object."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from typer.testing import CliRunner

from studio import load_object
from studio.cli import app
from studio.cli import join_at as _join_at
from studio.config import load_planner_config
from studio.errors import StudioError
from studio.planner.moves import reach_pretest
from studio.world.placement import _rest_R, default_pose, on_table, reachable
from studio.world.scene import load_scene


@pytest.fixture(scope="module")
def scene():
    return load_scene("default")


def _bar(tmp_path, length, axis=0):
    size = [0.03, 0.03, 0.025]
    size[axis] = length
    trimesh.creation.box(size).export(tmp_path / f"bar_{length}_{axis}.stl")
    return load_object(tmp_path / f"bar_{length}_{axis}.stl")


def _spot(scene):
    t = scene.table
    return t.center[:2] + t.R[:2, :2] @ np.array([-t.size[0] / 4, 0.0])


def _centre(obj, T):
    return T[:3, :3] @ obj.mesh.bounds.mean(axis=0) + T[:3, 3]


def test_a_small_object_stays_at_the_near_half_centre_where_long_arms_reach_it(scene, tmp_path):
    from studio.robots import load_robot
    from studio.world.scene import scene_with_robot

    baxter = scene_with_robot(scene, load_robot("baxter"))
    o = _bar(tmp_path, 0.08)
    T = default_pose(baxter, o)
    assert np.allclose(_centre(o, T)[:2], _spot(scene), atol=1e-9)
    top = scene.table.center[2] + scene.table.size[2] / 2
    assert (o.mesh.vertices @ T[:3, :3].T + T[:3, 3])[:, 2].min() == pytest.approx(top, abs=1e-9)


def test_the_humanoid_gets_a_small_object_nearer_where_its_wrists_reach_the_top_down_grasps(scene, tmp_path):
    """At the near-half centre (x 0.425 m) the humanoid's wrist, 0.14 m above a top-down grasp, is
    beyond its reach (IK agrees: a top-down TCP at 0.76 m height solves up to x ≈ 0.43 m only)."""
    o = _bar(tmp_path, 0.08)
    T = default_pose(scene, o)
    cfg = load_planner_config()
    at_base = reachable(scene, o, _rest_R(o), _spot(scene)[None], cfg)[0]
    there = reachable(scene, o, T[:3, :3], _centre(o, T)[None, :2], cfg)[0]
    assert _centre(o, T)[0] < _spot(scene)[0] and there > at_base
    robot, arm = scene.robot, scene.robot.arms[0]
    Td = np.eye(4)
    Td[:3, :3] = np.diag([1.0, -1.0, -1.0])  # approach straight down
    for x, solvable in ((0.40, True), (0.46, False)):
        Td[:3, 3] = [x, 0.0, 0.76]
        wrist_in = bool(reach_pretest(robot, cfg.handover, arm, Td[:3, 3], Td[:3, 2]))
        solved = any(robot.ik(arm, Td, q_seed=q, max_iters=200, timeout=10.0).success for q in robot.nearest_seeds(arm, Td, 20))
        assert wrist_in == solved == solvable, (x, wrist_in, solved)


def test_a_long_tool_pointing_away_is_turned_and_moved_where_both_arms_reach_more_of_it(scene, tmp_path):
    o = _bar(tmp_path, 0.4, axis=0)  # 0.4 m along x: away from the robot at the default spot
    T = default_pose(scene, o)
    cfg = load_planner_config()
    at_base = reachable(scene, o, _rest_R(o), _spot(scene)[None], cfg)[0]
    chosen = reachable(scene, o, T[:3, :3], _centre(o, T)[None, :2], cfg)[0]
    assert chosen > at_base
    assert abs(T[:3, :3][:, 0] @ [0, 1, 0]) > 0.99  # its length now runs across, in front of the robot
    t = scene.table
    local = t.R[:2, :2].T @ (_centre(o, T)[:2] - t.center[:2])
    assert np.all(np.abs(local) <= t.size[:2] / 2)


def test_a_named_spot_puts_the_object_there_and_refuses_one_off_the_table(scene, tmp_path):
    o = _bar(tmp_path, 0.1)
    T = on_table(scene, o, 0.45, 0.1, 90)
    assert np.allclose(_centre(o, T)[:2], [0.45, 0.1], atol=1e-9)
    assert np.allclose(T[:3, :3] @ [1, 0, 0], [0, 1, 0], atol=1e-9)
    with pytest.raises(StudioError, match="not on the table: its top spans"):
        on_table(scene, o, 2.0, 0.0)


def test_hstudio_plan_at_places_the_object_and_takes_separate_numbers(tmp_path):
    assert _join_at(["plan", "mug", "--at", "0.4", "-0.1", "30", "-o", "p.json"]) == \
        ["plan", "mug", "--at", "0.4 -0.1 30", "-o", "p.json"]
    assert _join_at(["plan", "mug", "--at", "0.4,0.1"]) == ["plan", "mug", "--at", "0.4,0.1"]
    from studio.planner.plan_json import load_plan

    out = tmp_path / "p.json"
    r = CliRunner().invoke(app, ["plan", "soda_can", "--at", "0.42 -0.05", "--mode", "direct", "-o", str(out)])
    assert out.exists(), r.output
    T = np.asarray(load_plan(out).object.T_world_object_initial)
    o = load_object("soda_can")
    assert np.allclose(_centre(o, T)[:2], [0.42, -0.05], atol=1e-6)
    r = CliRunner().invoke(app, ["plan", "soda_can", "--at", "0.4"])
    assert r.exit_code == 2 and "two or three numbers" in r.output


def test_a_pick_beyond_reach_names_the_arm_the_distance_the_reach_and_the_way(scene, tmp_path):
    from studio.planner import plan_handover
    from studio.world.scene import scene_with

    o = _bar(tmp_path, 0.1)
    T = on_table(scene, o, 0.78, 0.0)  # the table's far edge
    sc = scene_with(scene, object_name=o.name, object_model=o, T_world_object=T)
    p = plan_handover(o.name, None, sc, mode="direct")
    assert p.status == "unreachable"
    import re

    m = re.search(r"the nearest grasp is (\d\.\d\d) m from the (\w+) shoulder, reach (\d\.\d\d) m: move the object "
                  r"(\d+) cm towards the \w+ shoulder", p.reason)
    assert m, p.reason
    d, arm, reach, cm = float(m[1]), m[2], float(m[3]), int(m[4])
    assert arm in sc.robot.arms and d > reach
    assert cm >= 1 and abs(cm - (d - reach) * 100) <= 1.5  # (d and reach are printed rounded to 1 cm)
    assert abs(reach - 0.98 * sc.robot.reach_sphere(arm)[1]) < 0.006
