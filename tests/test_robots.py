"""Robots: DH and URDF models, Jacobians, IK, collision, and bad robot files."""

from __future__ import annotations

import time

import numpy as np
import pytest
import yaml

from studio.errors import ConfigError, PathEscapeError, StudioError, UnknownNameError
from studio.geometry import make_T, rpy_to_matrix
from studio.robots import load_robot
from studio.robots.build import build_dh
from studio.robots.dh import dh_chain
from studio.robots.spec import RobotSpec


def _random_q(robot, arm, n, seed=0):
    lo, hi = robot.joint_limits(arm)
    return lo + np.random.default_rng(seed).random((n, len(lo))) * (hi - lo)


@pytest.mark.parametrize("arm", ["left", "right"])
def test_dh_fk_equals_the_direct_product_of_dh_matrices(arm):
    r = load_robot("humanoid")
    spec = r.spec.arms[arm]
    for q in _random_q(r, arm, 200):
        np.testing.assert_allclose(r.fk(arm, q), r.base @ dh_chain(spec, q), atol=1e-12, rtol=0)


PANDA_MDH = [  # Franka's published modified-DH table: a_{i-1}, d_i, alpha_{i-1}
    (0.0, 0.333, 0.0), (0.0, 0.0, -np.pi / 2), (0.0, 0.316, np.pi / 2), (0.0825, 0.0, np.pi / 2),
    (-0.0825, 0.384, -np.pi / 2), (0.0, 0.0, np.pi / 2), (0.088, 0.0, np.pi / 2)]


def test_pandas_published_modified_dh_table_agrees_with_its_urdf(tmp_path):
    urdf = load_robot("panda")
    lo, hi = urdf.joint_limits("arm")
    tcp = urdf.spec.arms["arm"].tcp
    spec = RobotSpec.model_validate({
        "name": "panda_dh", "kind": "dh",
        "arms": {"arm": {"gripper": "parallel_panda", "convention": "modified",
                         "mount": {"xyz": [0, 0, 0]}, "flange": {"xyz": [0, 0, 0.107]},
                         "tcp": tcp.model_dump(),
                         "dh": [{"a": a, "d": d, "alpha": al, "lower": float(lw), "upper": float(u)}
                                for (a, d, al), lw, u in zip(PANDA_MDH, lo, hi)]}}})
    dh = build_dh(spec, tmp_path)
    for q in _random_q(urdf, "arm", 200, seed=1):
        np.testing.assert_allclose(dh.fk("arm", q), urdf.fk("arm", q), atol=1e-9, rtol=0)


@pytest.mark.parametrize("name,arm", [("humanoid", "left"), ("panda", "arm"), ("baxter", "right")])
def test_jacobian_matches_finite_differences(name, arm):
    r = load_robot(name)
    h = 1e-7
    for q in _random_q(r, arm, 10, seed=2):
        J = r.jacobian(arm, q)
        T0 = r.fk(arm, q)
        num = np.zeros_like(J)
        for k in range(len(q)):
            dq = np.zeros(len(q))
            dq[k] = h
            T1 = r.fk(arm, q + dq)
            num[:3, k] = (T1[:3, 3] - T0[:3, 3]) / h
            W = (T1[:3, :3] @ T0[:3, :3].T - np.eye(3)) / h  # ≈ [ω]×
            num[3:, k] = [W[2, 1], W[0, 2], W[1, 0]]
        np.testing.assert_allclose(J, num, atol=2e-6)


@pytest.mark.parametrize("name,arm", [("humanoid", "left"), ("humanoid", "right"), ("panda", "arm"),
                                      ("baxter", "left")])
def test_ik_round_trips_on_random_reachable_poses(name, arm):
    r = load_robot(name)
    lo, hi = r.joint_limits(arm)
    qs = _random_q(r, arm, 150, seed=3)
    solved = 0
    for q in qs:
        T = r.fk(arm, q)
        res = r.ik(arm, T, q_seed=(lo + hi) / 2, timeout=2.0, max_iters=400)  # a count, not a deadline
        if res.success:
            solved += 1
            T2 = r.fk(arm, res.q)
            assert np.linalg.norm(T2[:3, 3] - T[:3, 3]) <= 1.5e-5
            assert np.all(res.q >= lo - 1e-12) and np.all(res.q <= hi + 1e-12)
    assert solved >= 148  # the benchmark measures the rate; here: it essentially always converges


def test_ik_warm_start_converges_in_few_iterations():
    r = load_robot("humanoid")
    q = r.home("left")
    T = r.fk("left", q)
    T[:3, 3] += [0.01, 0.0, 0.005]
    res = r.ik("left", T, q_seed=q, timeout=0.5)  # about iterations, not time: no deadline on a busy CI
    assert res.success and res.restarts == 0 and res.iterations <= 6
    assert np.abs(res.q - q).max() < 0.1  # no joint jump


def test_unreachable_poses_fail_within_the_budget_without_raising():
    r = load_robot("humanoid")
    far = make_T(np.eye(3), [2.0, 0.0, 1.0])
    res = r.ik("left", far, timeout=0.005)
    assert not res.success and res.out_of_reach and "out of reach" in res.reason
    # within the reach sphere, but at the shoulder's centre: the folded arm stays >= 11 mm away
    c, _ = r.reach_sphere("left")
    back = make_T(rpy_to_matrix((0, np.pi / 2, 0)), c)
    t = time.perf_counter()
    res = r.ik("left", back, timeout=0.005)
    elapsed = time.perf_counter() - t
    assert not res.success and not res.out_of_reach and res.reason and res.q.shape == (7,)
    assert elapsed < 0.005 + 0.05  # returns once the budget is spent (generous slack for a busy CI)


def test_an_iteration_budget_gives_the_same_answer_whatever_the_clock():
    r = load_robot("humanoid")
    c, _ = r.reach_sphere("left")
    back = make_T(rpy_to_matrix((0, np.pi / 2, 0)), c)  # unreachable: spends the whole budget
    a = r.ik("left", back, timeout=10.0, max_iters=60)
    b = r.ik("left", back, timeout=10.0, max_iters=60)
    assert not a.success and a.iterations == 60 and "60 iterations" in a.reason
    np.testing.assert_array_equal(a.q, b.q)  # no clock in the answer: the same best q both times
    lo, hi = r.joint_limits("left")
    solved = 0
    for q in _random_q(r, "left", 30, seed=3):  # reachable poses are still solved within it
        res = r.ik("left", r.fk("left", q), q_seed=(lo + hi) / 2, timeout=10.0, max_iters=400)
        assert res.iterations <= 400
        solved += res.success
    assert solved >= 28


def test_bad_ik_inputs_are_clear_errors():
    r = load_robot("humanoid")
    with pytest.raises(ConfigError, match="rotation"):
        r.ik("left", np.diag([2.0, 1, 1, 1]))
    with pytest.raises(UnknownNameError, match="valid: left, right"):
        r.ik("arm", np.eye(4))
    with pytest.raises(ConfigError, match="has 7 joints"):
        r.fk("left", np.zeros(6))


def test_self_collision_in_a_folded_arm_and_not_at_home():
    r = load_robot("humanoid")
    assert r.self_collisions(r.home()) == []
    assert r.collision().home_contacts == []  # no pair had to be dropped
    folded = r.full_q(left=[1.57, -0.4, 0.0, -2.4, 0.0, 0.0, 0.0])  # forearm folded into the chest
    pairs = r.self_collisions(folded)
    assert any("torso" in a or "torso" in b for a, b in pairs), pairs
    assert r.collision().in_collision(folded) and not r.collision().in_collision(r.home())


def test_a_batch_collision_check_agrees_with_one_by_one_checks_after_every_change():
    from studio.objects.model import load_object
    from studio.robots.collision import CollisionChecker
    from studio.world.scene import load_scene, object_bvh

    sc = load_scene("default")
    r = sc.robot
    mug = load_object("mug")
    ck = CollisionChecker(r, sc.world_shapes(), attached=("left", "mug", object_bvh(mug), np.eye(4), ("table",)))
    rng = np.random.default_rng(7)
    lo, hi = r.model.lowerPositionLimit, r.model.upperPositionLimit
    Q = np.clip(r.home() + (rng.random((300, r.nq)) - 0.5) * (hi - lo) * 0.3, lo, hi)
    seen = set()
    for step in range(6):  # the pool must follow new gripper openings and a new grasp of the object
        if step:
            ck.set_gripper_opening("left" if step % 2 else "right", 0.02 * step)
            ck.set_attached_pose(make_T(rpy_to_matrix((0.3 * step, 0, 0)), [0, 0, 0.02 * step]))
        one_by_one = np.array([ck.in_collision(q) for q in Q])
        assert 0.05 < one_by_one.mean() < 0.95  # a mix of free and colliding states
        for a in range(0, 300, 25):
            want = int(np.argmax(one_by_one[a:])) if one_by_one[a:].any() else -1
            assert ck.first_collision(Q[a:]) == want
            seen.add(want)
        free = Q[~one_by_one][:20]
        assert ck.first_collision(free) == -1
    assert len(seen) >= 3 and ck.first_collision(Q[:0]) == -1  # not the same index every time


@pytest.mark.parametrize("name", ["panda", "baxter"])
def test_urdf_robots_are_collision_free_at_home(name):
    r = load_robot(name)
    assert r.self_collisions(r.home()) == []


def _write_urdf_robot(folder, mesh_uri):
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "arm.urdf").write_text(f"""<robot name="toy">
  <link name="base"/>
  <link name="l1"><collision><geometry><mesh filename="{mesh_uri}"/></geometry></collision></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>""")
    doc = {"name": "toy", "kind": "urdf", "urdf": {"path": "arm.urdf"},
           "arms": {"arm": {"base": "base", "tip": "l1", "collision_links": ["l1"]}}}
    (folder / "robot.yaml").write_text(yaml.safe_dump(doc))
    return folder / "robot.yaml"


@pytest.mark.parametrize("uri", ["../secret.stl", "file:///etc/passwd", "package://toy/../../secret.stl"])
def test_urdf_mesh_paths_may_not_escape_the_robot_folder(tmp_path, uri):
    import trimesh

    trimesh.creation.box([0.1, 0.1, 0.1]).export(tmp_path / "secret.stl")
    path = _write_urdf_robot(tmp_path / "toy", uri)
    with pytest.raises(PathEscapeError, match="outside the robot's package folder"):
        load_robot(path)


@pytest.mark.parametrize("fmt", ["stl", "dae", "obj"])
def test_urdf_mesh_inside_the_folder_becomes_a_convex_hull(tmp_path, fmt):
    """STL, COLLADA (pycollada, in the robots extra) and OBJ link meshes all load."""
    import trimesh

    folder = tmp_path / "toy"
    folder.mkdir()
    trimesh.creation.box([0.1, 0.1, 0.1]).export(folder / f"l1.{fmt}")
    r = load_robot(_write_urdf_robot(folder, f"l1.{fmt}"))
    assert r.arms == ("arm",) and any(name.startswith("l1/") for name, *_ in r.shapes)
    hull = next(geom for name, _, _, geom, _ in r.shapes if name.startswith("l1/"))
    pts = np.array([hull.point(k) for k in range(hull.num_points)])
    assert np.allclose(pts.max(axis=0) - pts.min(axis=0), 0.1)  # the 10 cm cube itself


def test_bad_robot_files_say_what_is_valid(tmp_path):
    p = tmp_path / "robot.yaml"
    p.write_text(yaml.safe_dump({"name": "x", "kind": "dh", "arms": {"a": {"mount": {}, "dh": [], "wings": 2}}}))
    with pytest.raises(ConfigError, match="unknown key.*valid keys"):
        load_robot(p)
    p.write_text(yaml.safe_dump({"name": "x", "kind": "dh", "arms": {"a": {"mount": {}, "dh": [
        {"lower": 1.0, "upper": -1.0}]}}}))
    with pytest.raises(ConfigError, match="must be < upper"):
        load_robot(p)
    with pytest.raises(UnknownNameError, match="humanoid"):
        load_robot("r2d2")
    with pytest.raises(StudioError):
        load_robot(tmp_path / "missing.yaml")


def test_self_pairs_are_selected_once_per_robot_and_shared_by_its_placements():
    from studio.robots.collision import CollisionChecker

    robot = load_robot("baxter")
    moved = robot.with_base(make_T(rpy_to_matrix([0, 0, 0.7]), [0.3, -0.2, 0.1]))
    first = CollisionChecker(moved, [])
    robot._self_pairs.clear()  # select afresh: the shared answer must equal a fresh one
    fresh = CollisionChecker(robot, [])
    again = CollisionChecker(moved, [])
    assert fresh.self_pairs == first.self_pairs == again.self_pairs and fresh.self_pairs
    assert fresh.home_contacts == first.home_contacts == again.home_contacts
    assert moved._self_pairs is robot._self_pairs and robot._self_pairs[True].self_pairs == fresh.self_pairs
    assert not again.in_collision(robot.home())  # home's own contacts are left out, as for a fresh checker


def test_nearest_seeds_are_the_seed_tables_nearest_poses():
    import pinocchio as pin

    r = load_robot("humanoid").with_base(make_T(rpy_to_matrix((0, 0, 0.3)), [0.1, -0.2, 0.05]))
    r.warm_ik("left")
    T = r.fk("left", r.home("left"))
    seeds = r.nearest_seeds("left", T, 5)
    assert seeds.shape == (5, r.arm_info("left").dof)
    _, _, solver = r._solver("left")
    Tr = np.linalg.inv(r.base) @ T
    want = solver.table.nearest(pin.SE3(Tr[:3, :3], Tr[:3, 3]), 5)[0]
    np.testing.assert_allclose(seeds, want)
    dist = [np.linalg.norm(r.fk("left", q)[:3, 3] - T[:3, 3]) for q in seeds]
    assert dist[0] < 0.2  # the nearest entry is near the target (the table is ~0.1 m coarse)


def test_a_urdf_arm_with_a_home_of_the_wrong_length_says_so(tmp_path):
    """The count and the joints' names, not numpy's broadcasting error, from load, plan and ik."""
    from typer.testing import CliRunner

    from studio.cli import app
    from tests.conftest import said

    folder = tmp_path / "toy3"
    folder.mkdir()
    links = "".join(f'<link name="l{k}"/>' for k in range(1, 4))
    joints = "".join(f'<joint name="j{k}" type="revolute"><parent link="{"base" if k == 1 else f"l{k - 1}"}"/>'
                     f'<child link="l{k}"/><origin xyz="0 0 0.2"/><axis xyz="0 1 0"/>'
                     f'<limit lower="-2" upper="2" effort="1" velocity="1"/></joint>' for k in range(1, 4))
    (folder / "arm.urdf").write_text(f'<robot name="toy3"><link name="base"/>{links}{joints}</robot>')
    path = folder / "robot.yaml"
    path.write_text(yaml.safe_dump({"name": "toy3", "kind": "urdf", "urdf": {"path": "arm.urdf"},
                                    "arms": {"arm": {"base": "base", "tip": "l3", "home": [0.1, 0.2]}}}))
    with pytest.raises(ConfigError, match=r"arm 'arm': home has 2 values for 3 joints \(j1, j2, j3\)"):
        load_robot(path)
    for cmd in (["ik", str(path), "arm", "0.1", "0", "0.5", "1", "0", "0", "0"], ["plan", "mug", "--robot", str(path)]):
        r = CliRunner().invoke(app, cmd)
        assert r.exit_code == 2 and "home has 2 values for 3 joints" in said(r), r.output


def test_continuous_joints_are_kept_as_bounded_angles_and_can_be_locked(tmp_path):
    """A forearm roll and a wrist roll given as URDF 'continuous' joints: the arm keeps all its
    joints (none silently dropped), each within ±π, IK reaches a pose that needs them, and a
    continuous joint off the arms is locked at its lock value."""
    folder = tmp_path / "rolls"
    folder.mkdir()
    kinds = ["revolute", "continuous", "revolute", "continuous", "continuous"]
    axes = ["0 1 0", "0 0 1", "0 1 0", "0 0 1", "0 0 1"]
    links = "".join(f'<link name="l{k}"/>' for k in range(1, 6))
    joints = "".join(
        f'<joint name="j{k}" type="{kinds[k - 1]}"><parent link="{"base" if k == 1 else f"l{k - 1}"}"/>'
        f'<child link="l{k}"/><origin xyz="0 0 {0.2 if k < 5 else 0.0}"/><axis xyz="{axes[k - 1]}"/>'
        + ('<limit lower="-2" upper="2" effort="1" velocity="1"/>' if kinds[k - 1] == "revolute"
           else '<limit effort="1" velocity="2"/>' if k != 4 else "") + '</joint>' for k in range(1, 6))
    (folder / "arm.urdf").write_text(f'<robot name="rolls"><link name="base"/>{links}{joints}'
                                     f'<link name="side"/><joint name="spin" type="continuous"><parent link="base"/>'
                                     f'<child link="side"/><axis xyz="0 0 1"/></joint></robot>')
    path = folder / "robot.yaml"
    path.write_text(yaml.safe_dump({"name": "rolls", "kind": "urdf", "urdf": {"path": "arm.urdf"}, "lock": {"spin": 0.5},
                                    "arms": {"arm": {"base": "base", "tip": "l5", "home": [0.3, 0.2, 0.4, 0.1, 0.0]}}}))
    r = load_robot(path)
    a = r.arm_info("arm")
    assert a.joints == ("j1", "j2", "j3", "j4", "j5") and a.dof == 5
    lo, hi = r.joint_limits("arm")
    assert lo[1] == pytest.approx(-np.pi) and hi[4] == pytest.approx(np.pi) and hi[0] == pytest.approx(2.0)
    assert a.velocity[1] == pytest.approx(2.0) and a.velocity[3] > 0  # (j4 had no limit: the default)
    assert r.meta["continuous"] == ("j2", "j4", "j5", "spin")
    q = np.array([0.4, 1.2, -0.6, -2.5, 0.7])
    T = r.fk("arm", q)
    res = r.ik("arm", T, max_iters=400, timeout=10.0)
    assert res.success and np.allclose(r.fk("arm", res.q), T, atol=1e-4)
