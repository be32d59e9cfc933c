"""Scenes, the human receiver, reachability, and the robot/scene/ik CLI commands."""

from __future__ import annotations

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from studio.cli import app
from studio.errors import ConfigError, PathEscapeError, StudioError, UnknownNameError
from studio.geometry import make_T
from studio.world.reach import can_reach, reachability_map
from studio.world.scene import load_scene


def _write(tmp_path, **over):
    doc = {"name": "t", "robot": {"name": "humanoid"}, "table": {"center": [0.55, 0], "size": [0.5, 1.2], "height": 0.72},
           "objects": [{"object": "mug", "xy": [0.42, 0.2]}], "human": {"position": [1.0, 0.0], "facing": 180}}
    doc.update(over)
    p = tmp_path / "scene.yaml"
    p.write_text(yaml.safe_dump(doc))
    return p


def test_default_scene_has_robot_table_objects_and_a_person_across():
    sc = load_scene("default")
    assert sc.robot.name == "humanoid" and len(sc.objects) >= 4 and sc.table is not None
    top = sc.table.center[2] + sc.table.size[2] / 2
    for o in sc.objects:  # every object rests on the table top
        z = (o.model.mesh.vertices @ o.T_world_object[:3, :3].T + o.T_world_object[:3, 3])[:, 2]
        assert abs(z.min() - top) < 1e-9
    h = sc.human
    assert h.position[0] > sc.table.center[0] + sc.table.size[0] / 2  # across the table
    # the handover region: in front of the chest, around elbow height, within the person's reach
    r = sc.handover_region
    assert (r.center - h.position) @ h.facing > 0.2
    assert abs(r.center[2] - h.elbow_height) < 0.1 * h.height
    assert h.within_reach(r.center[None])[0]
    # a right-handed person facing -x has their right hand on +y
    assert h.hand[1] > h.position[1]


def test_left_handed_person_mirrors_the_hand(tmp_path):
    right = load_scene(_write(tmp_path, human={"position": [1.0, 0.0], "facing": 180, "handedness": "right"}))
    left = load_scene(_write(tmp_path, human={"position": [1.0, 0.0], "facing": 180, "handedness": "left"}))
    assert right.human.hand[1] == pytest.approx(-left.human.hand[1])
    taller = load_scene(_write(tmp_path, human={"position": [1.0, 0.0], "facing": 180, "height": 1.95}))
    assert taller.human.region.center[2] > right.human.region.center[2]


def test_scene_errors_say_what_is_valid(tmp_path):
    with pytest.raises(ConfigError, match="unknown key.*valid keys"):
        load_scene(_write(tmp_path, lights=3))
    with pytest.raises(UnknownNameError, match="unknown object 'teapot'.*mug"):
        load_scene(_write(tmp_path, objects=[{"object": "teapot", "xy": [0.4, 0]}]))
    with pytest.raises(UnknownNameError, match="unknown robot 'r2d2'.*humanoid"):
        load_scene(_write(tmp_path, robot={"name": "r2d2"}))
    with pytest.raises(StudioError, match="inside the table"):
        load_scene(_write(tmp_path, objects=[{"object": "mug", "pose": {"xyz": [0.5, 0, 0.70]}}]))
    with pytest.raises(ConfigError, match="exactly one of 'xy'"):
        load_scene(_write(tmp_path, objects=[{"object": "mug"}]))
    with pytest.raises(ConfigError, match="duplicate name"):
        load_scene(_write(tmp_path, objects=[{"object": "mug", "xy": [0.4, 0]}, {"object": "mug", "xy": [0.5, 0]}]))
    with pytest.raises(PathEscapeError):
        load_scene(_write(tmp_path, obstacles=[{"name": "x", "mesh": "../../etc/passwd"}]))
    with pytest.raises(UnknownNameError, match="valid: default"):
        load_scene("kitchen_9")
    # an object floating above the table is fine
    sc = load_scene(_write(tmp_path, objects=[{"object": "mug", "pose": {"xyz": [0.5, 0, 0.9]}}]))
    assert sc.objects[0].T_world_object[2, 3] == pytest.approx(0.9)


def test_can_reach_reports_statuses():
    sc = load_scene("default")
    robot = sc.robot
    ok = can_reach(sc, "left", robot.fk("left", robot.home("left")))
    assert ok.status == "reachable" and ok.ok
    far = can_reach(sc, "left", make_T(np.eye(3), [1.5, 0, 1.0]))
    assert far.status == "no_ik" and "out of reach" in far.reason and far.reason.startswith("no IK solution")
    # fingers pointing down into the table top, TCP 3 cm under the surface
    down = np.column_stack([[0, 1, 0], [1, 0, 0], [0, 0, -1.0]])  # x = y × z, approach down
    into = can_reach(sc, "left", make_T(down, [0.40, 0.35, 0.69]))
    assert into.status == "collision" and into.reason.startswith("in collision")
    assert any("world/table" in a or "world/table" in b for a, b in into.pairs)


def test_reachability_map_of_the_handover_region():
    sc = load_scene("default")
    r = sc.handover_region
    half = np.abs(r.R) @ (r.size / 2)
    m = reachability_map(sc, "left", region=(r.center - half, r.center + half), spacing=0.08)
    assert m.ok.shape == (len(m.points), len(m.orientations))
    assert m.ok.any()  # the robot's left arm reaches into the person's handover region
    assert not (m.ok & ~m.ik_ok).any()  # collision-free implies IK succeeded
    d = m.to_dict()
    assert len(d["points"]) == len(d["fraction"]) == len(m.points)


runner = CliRunner()


def test_cli_robots_scenes_and_ik():
    r = runner.invoke(app, ["robots"])
    assert r.exit_code == 0 and "humanoid" in r.output and "tcp_left" in r.output and "panda" in r.output
    r = runner.invoke(app, ["scenes"])
    assert r.exit_code == 0 and "default" in r.output and "right-handed" in r.output
    r = runner.invoke(app, ["ik", "humanoid", "left", "0.45", "0.2", "0.95", "0.7071", "0", "0.7071", "0"])
    assert r.exit_code == 0, r.output
    assert "solved" in r.output and "left_j7" in r.output
    r = runner.invoke(app, ["ik", "humanoid", "left", "2", "0", "1", "1", "0", "0", "0"])
    assert r.exit_code == 1 and "out of reach" in r.output
    r = runner.invoke(app, ["ik", "humanoid", "leg", "0.4", "0", "1", "1", "0", "0", "0"])
    assert r.exit_code == 2 and "valid: left, right" in r.output
    r = runner.invoke(app, ["ik", "humanoid", "left", "0.4", "0", "1", "0", "0", "0", "0"])
    assert r.exit_code == 2 and "quaternion" in r.output


def test_a_mesh_obstacle_loads_and_the_planner_goes_around_it(tmp_path):
    """A wall given as an STL next to the scene file: it is in the collision world (a hand put into
    it collides) and a plan made in the scene never touches it."""
    import trimesh

    from studio.planner import plan_handover
    from studio.robots.collision import CollisionChecker

    trimesh.creation.box([0.04, 0.30, 0.30]).export(tmp_path / "wall.stl")
    sc = load_scene(_write(tmp_path, obstacles=[{"name": "wall", "mesh": "wall.stl",
                                                 "pose": {"xyz": [0.45, 0.45, 0.87]}}]))
    assert "wall" in [n for n, _, _ in sc.world_shapes()]
    robot, arm = sc.robot, "left"
    world = CollisionChecker(robot, sc.world_shapes(exclude=("mug",)))
    T = make_T(np.diag([1.0, -1.0, -1.0]), [0.45, 0.45, 0.87])  # the hand in the wall
    res = robot.ik(arm, T, max_iters=300, timeout=10.0)  # iterations decide; the wall clock must not (a loaded machine)
    assert res.success and world.in_collision(robot.full_q(**{arm: res.q}))
    p = plan_handover("mug", scene=sc, mode="direct")
    assert p.ok, p.reason
    q = robot.home()
    for s in p.segments:
        for qa in s.q:
            q[robot.arm_info(s.arm).idx] = qa
            assert not [pair for pair in world.colliding_pairs(q) if "wall" in pair], s.kind


def test_objects_that_overlap_each_other_or_sink_into_an_obstacle_are_refused(tmp_path):
    with pytest.raises(StudioError, match="'mug' overlaps 'mug_2'"):
        load_scene(_write(tmp_path, objects=[{"object": "mug", "xy": [0.42, 0.2]},
                                             {"object": "mug", "name": "mug_2", "xy": [0.44, 0.2]}]))
    with pytest.raises(StudioError, match="mm into the obstacle 'crate'"):
        load_scene(_write(tmp_path, obstacles=[{"name": "crate", "box": [0.2, 0.2, 0.1],
                                                "pose": {"xyz": [0.42, 0.2, 0.77]}}]))
    # resting on the box is fine
    sc = load_scene(_write(tmp_path, obstacles=[{"name": "crate", "box": [0.2, 0.2, 0.1],
                                                 "pose": {"xyz": [0.42, 0.2, 0.77]}}],
                           objects=[{"object": "mug", "pose": {"xyz": [0.42, 0.2, 0.82]}}]))
    assert sc.objects[0].name == "mug"


def test_a_robot_body_inside_the_table_is_reported(tmp_path):
    """Baxter's pedestal (its wheeled base reaches 0.42 m in front of its root) stands 120 mm inside a
    table whose near edge is 0.30 m in front of the root: no plan checks body parts, so the scene says
    so (and the CLI prints it before planning). Baxter's own base, 0.13 m back, and the humanoid's
    body are clear of the default table."""
    from studio.robots import load_robot
    from studio.world.scene import scene_with_robot

    assert load_scene("default").warnings == ()
    assert scene_with_robot(load_scene("default"), load_robot("baxter")).warnings == ()
    at_origin = _write(tmp_path, robot={"name": "baxter", "base": {"xyz": [0, 0, 0.93]}})
    w = load_scene(at_origin).warnings
    assert len(w) == 1 and "'pedestal' is 120 mm inside the 'table'" in w[0]
    r = CliRunner().invoke(app, ["plan", "mug", "--scene", str(at_origin)])
    assert "warning:" in r.output and "pedestal" in r.output
    sc = load_scene(_write(tmp_path, obstacles=[{"name": "crate", "box": [0.3, 0.3, 0.3],
                                                 "pose": {"xyz": [0.1, 0.0, 0.6]}}]))  # into the humanoid's base
    assert any("inside the 'crate'" in x for x in sc.warnings)
