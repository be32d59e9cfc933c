"""Grasp sites: analytic boxes, the funnel, rigid-transform and unit invariance, real-scan variants."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import trimesh
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

import studio
from studio import compute_grasps, load_gripper, load_object
from studio.objects.meshgen import scan_like
from studio.objects.model import list_objects

from .conftest import write_object


def _grid_count(a, b, r_pad, g):
    """Sites of the paper's grid on an a x b overlap: centroid grid, eroded by the pad radius."""
    def n(L):
        return 2 * int(np.floor((L / 2 - r_pad) / g + 1e-9)) + 1
    return n(a) * n(b)


def test_box_of_known_size_gives_exactly_the_expected_widths_and_sites(tmp_path, box_mesh, exact_config):
    box_mesh(0.04, 0.06, 0.2).export(tmp_path / "box.ply")
    o = load_object(tmp_path / "box.ply")
    c = compute_grasps(o, config=exact_config, support=None)
    g = load_gripper("parallel_85")
    r_pad = 0.5 * min(g.finger.size[0], g.pad_length)
    spacing = exact_config.grasps.site_grid_spacing
    widths, counts = np.unique(np.round(c.sites.widths, 9), return_counts=True)
    np.testing.assert_allclose(widths, [0.04, 0.06], atol=1e-9)
    # width 0.04 closes across x: overlap is the 0.06 x 0.2 face; width 0.06: the 0.04 x 0.2 face
    assert counts.tolist() == [_grid_count(0.06, 0.2, r_pad, spacing), _grid_count(0.04, 0.2, r_pad, spacing)]
    for axis, w in ((0, 0.04), (1, 0.06)):
        sel = np.isclose(c.sites.widths, w)
        assert np.allclose(np.abs(c.sites.axes[sel, axis]), 1.0)
        np.testing.assert_allclose(np.abs(c.sites.contacts[sel][:, :, axis]), w / 2, atol=1e-9)
    assert c.funnel["facet pairs"].died["width outside opening"] == 1  # the 0.2 m pair
    # every candidate's fingers close on the two contacts along its TCP y axis
    y = c.Ts_object_tcp[:, :3, 1]
    d = c.contacts[:, 1] - c.contacts[:, 0]
    np.testing.assert_allclose(np.abs(np.einsum("ij,ij->i", y, d)), c.widths, atol=1e-9)


def test_object_wider_than_the_gripper_gives_no_candidates_and_a_funnel_that_says_so(tmp_path, box_mesh):
    box_mesh(0.1, 0.12, 0.15).export(tmp_path / "crate.ply")
    c = compute_grasps(load_object(tmp_path / "crate.ply"))
    assert len(c) == 0
    assert c.funnel["facet pairs"].survived == 0
    assert c.funnel["facet pairs"].died["width outside opening"] == 3
    assert c.funnel["surface samples"].survived == 0
    assert "surface samples" in c.funnel.summary() or "facet pairs" in c.funnel.summary()


def _random_pose(seed):
    rng = np.random.default_rng(seed)
    T = np.eye(4)
    T[:3, :3] = Rotation.random(random_state=seed).as_matrix()
    T[:3, 3] = rng.uniform(-0.5, 0.5, 3)
    return T


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(seed=st.integers(0, 10_000), scale=st.sampled_from([("m", 1.0), ("cm", 100.0), ("mm", 1000.0)]))
def test_rigid_transforms_and_units_move_the_sites_accordingly(tmp_path_factory, exact_config, seed, scale):
    base = trimesh.creation.box([0.03, 0.05, 0.12])
    ref = compute_grasps(studio.load_object(_write(tmp_path_factory, base, "m", 1.0)),
                         config=exact_config, support=None)
    T = _random_pose(seed)
    moved = base.copy()
    moved.apply_transform(T)
    units, k = scale
    moved.apply_scale(k)
    c = compute_grasps(load_object(_write(tmp_path_factory, moved, units, k)), config=exact_config, support=None)
    assert len(c.sites) == len(ref.sites)
    np.testing.assert_allclose(np.sort(c.sites.widths), np.sort(ref.sites.widths), atol=1e-7)
    for w in np.unique(np.round(ref.sites.widths, 6)):  # match within each width (= each facet pair)
        a = np.isclose(ref.sites.widths, w, atol=1e-6)
        b = np.isclose(c.sites.widths, w, atol=1e-6)
        expected = ref.sites.centres[a] @ T[:3, :3].T + T[:3, 3]
        d, k = cKDTree(c.sites.centres[b]).query(expected)
        assert d.max() < 1e-6
        ax = ref.sites.axes[a] @ T[:3, :3].T  # axes rotate with the object (up to the finger swap)
        assert np.allclose(np.abs(np.einsum("ij,ij->i", ax, c.sites.axes[b][k])), 1, atol=1e-6)


def _write(factory, mesh, units, k):
    folder = factory.mktemp("obj")
    return write_object(folder, mesh, name="box", units=units)


def test_table_blocks_grasps_from_below_and_midair_frees_them():
    at_rest = compute_grasps("kitchen_knife")
    mid_air = compute_grasps("kitchen_knife", support=None)
    n, h0 = at_rest.support_plane
    g = at_rest.gripper
    from studio.grasps.hand import box_geometry
    centres, half = box_geometry(g, at_rest.openings)
    corners = np.array([[a, b, c] for a in (-1, 1) for b in (-1, 1) for c in (-1, 1)])
    R, p = at_rest.Ts_object_tcp[:, :3, :3], at_rest.Ts_object_tcp[:, :3, 3]
    for box in range(3):
        pts = centres[:, box, None] + corners[None] * half[box]
        world = np.einsum("nij,nkj->nki", R, pts) + p[:, None]
        assert (world @ n - h0).min() >= 0.002 - 1e-9  # support_clearance
    assert len(mid_air) > len(at_rest) and at_rest.funnel["hand rotations"].died["support plane"] > 0


@pytest.mark.slow
@pytest.mark.parametrize("name", list_objects())
def test_scan_like_variants_still_give_50_candidates_on_the_table(name):
    o = load_object(name)
    scan = scan_like(o.mesh, faces=20_000, seed=1)  # the benchmark uses seed 0
    assert not scan.is_watertight and 16_000 <= len(scan.faces) <= 24_000
    c = compute_grasps(replace(o, mesh=scan, cache={}))
    assert len(c) >= 50, c.funnel.to_list()
    # re-measured contacts lie on the scan's surface
    d = np.abs(trimesh.proximity.signed_distance(scan, c.contacts[:40].reshape(-1, 3)))
    assert np.median(d) < 0.002


def test_candidates_are_collision_free_by_an_exact_check():
    import fcl

    from studio.grasps.prep import fcl_object

    o = load_object("mug")
    c = compute_grasps(o)
    g = c.gripper
    target = fcl_object(o)
    for T, opening in zip(c.Ts_object_tcp[::5], c.openings[::5]):
        centres, sizes = g.boxes(float(opening))
        for ci, sz in zip(centres, sizes):
            box = fcl.CollisionObject(fcl.Box(*sz), fcl.Transform(T[:3, :3], T[:3, :3] @ ci + T[:3, 3]))
            assert not fcl.collide(box, target, fcl.CollisionRequest(), fcl.CollisionResult())


def test_shares_are_as_even_as_the_groups_allow():
    from studio.grasps.sites import _shares

    assert _shares([1000], 200) == [200]
    assert _shares([3000, 20, 500, 5], 200) == [88, 20, 87, 5]  # the small groups whole, the rest split
    assert _shares([100, 100, 100], 200) == [67, 67, 66]
    for sizes in ([7, 900, 33], [1, 1, 500], [250, 250]):
        sh = _shares(sizes, 200)
        assert sum(sh) == 200 and all(0 <= a <= n for a, n in zip(sh, sizes))


def test_a_small_robot_part_on_a_large_body_keeps_its_sites_under_the_cap(tmp_path):
    """A 30 cm cylinder whose robot part is a 2 cm band at one end: a plain random cap of 60 sites
    would leave the band about 60 × 2/30 ≈ 4; shared out by region it gets its even share."""
    from studio import load_object
    from studio.config import load_planner_config
    from studio.grasps import compute_grasps
    from tests.conftest import write_object

    mesh = trimesh.creation.cylinder(radius=0.02, height=0.30, sections=48)
    path = write_object(tmp_path / "rod", mesh, name="rod", parts=[
        {"name": "band", "role": "robot", "center": [0, 0, 0.14], "size": [0.05, 0.05, 0.02]},
        {"name": "grip", "role": "receiver", "center": [0, 0, -0.05], "size": [0.05, 0.05, 0.16]}])
    obj = load_object(path)
    base = load_planner_config()
    cfg = load_planner_config(grasps={**base.grasps.model_dump(), "max_sites": 60})
    c = compute_grasps(obj, config=cfg, support=None)
    band = obj.parts_with_role("robot")[0]
    on_band = {tuple(np.round(t[:3, 3], 6)) for t, k in zip(c.Ts_object_tcp, band.contains(c.contacts[:, 0]))
               if k}
    assert len(on_band) >= 60 // 3 - 2, len(on_band)  # three regions: band, grip, the rest


def test_a_presentation_is_polite_only_with_the_receiver_toward_the_hand_and_hazards_away(tmp_path):
    from studio import load_object
    from studio.planner.etiquette import facing_angles, impolite
    from tests.conftest import write_object

    path = write_object(tmp_path / "tool", trimesh.creation.box([0.2, 0.02, 0.02]), name="tool", parts=[
        {"name": "handle", "role": "receiver", "center": [0.06, 0, 0], "size": [0.08, 0.02, 0.02]},
        {"name": "blade", "role": "hazard", "center": [-0.06, 0, 0], "size": [0.08, 0.02, 0.02]}])
    obj = load_object(path)
    hand = np.array([1.0, 0.0, 0.0])
    T = np.eye(4)  # handle (+x) toward the hand at +x
    rec, haz = facing_angles(T, obj, hand)
    assert rec == pytest.approx(0, abs=1) and haz == pytest.approx(180, abs=1) and impolite(T, obj, hand) == ""
    T[:3, :3] = np.diag([-1.0, -1.0, 1.0])  # turned round: the blade toward the hand
    assert "receiver part points 180°" in impolite(T, obj, hand)
    T[:3, :3] = np.array([[0, -1.0, 0], [1.0, 0, 0], [0, 0, 1.0]])  # across: both at 90°
    assert "receiver" in impolite(T, obj, hand)
