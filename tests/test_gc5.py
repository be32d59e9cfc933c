"""GC5 scores, hard constraints with reasons, and the human grasp site (A/B/C)."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from studio import compute_grasps, load_object
from studio.config import load_planner_config
from studio.errors import ConfigError, UnknownNameError
from studio.gc5 import TERMS, score_grasps
from studio.world.human import default_direction, human_grasp_site, make_zone
from tests.conftest import write_object


@pytest.fixture(scope="module")
def knife():
    o = load_object("kitchen_knife")
    c = compute_grasps(o, support=None)  # mid-air: grasps on the handle and on the blade
    return o, c, score_grasps(o, c)


def test_terms_lie_in_unit_interval_with_a_breakdown(knife):
    _, c, s = knife
    assert s.terms.shape == (len(c), 5)
    assert np.all((s.terms >= 0) & (s.terms <= 1)) and np.all((s.total >= 0) & (s.total <= 1))
    for k in s.breakdown.values():
        assert np.all((k >= 0) & (k <= 1))
    assert {k.split(".")[0] for k in s.breakdown} == set(TERMS)


def test_knife_handle_grasps_are_infeasible_when_the_handle_is_the_receiver(knife):
    o, c, s = knife
    handle = [p for p in o.parts if p.name == "handle"][0]
    on_handle = handle.contains(c.contacts[:, 0]) | handle.contains(c.contacts[:, 1])
    assert on_handle.sum() > 10
    assert not s.feasible[on_handle].any()
    assert all("receiver part 'handle'" in r for r in s.reasons[on_handle])
    assert s.feasible.sum() > 0  # the blade can still be held in mid-air (H2G2's second hand)


def test_a_mugs_opening_is_never_gripped():
    o = load_object("mug")
    c = compute_grasps(o, support=None)
    s = score_grasps(o, c)
    r = np.linalg.norm(c.contacts[..., :2], axis=2)  # radial distance of each contact
    inside = ((r < 0.039) & (c.contacts[..., 2] > 0.006)).any(axis=1)  # a finger in the cavity
    assert inside.sum() > 0, "the mug's wall should produce inner-wall candidates"
    assert not s.feasible[inside].any()
    assert set(s.reasons[inside]) <= {"fingers on functional part 'opening'",
                                      "fingers on receiver part 'handle'"}


def test_weights_rerank_and_excluded_terms_drop_their_constraints(knife):
    o, c, s = knife
    shape_only = s.reweighted({"shape": 1, "collision": 0, "functionality": 0, "safety": 0, "manners": 0})
    np.testing.assert_allclose(shape_only.total, s.term("shape"))
    first_hand = score_grasps(o, c, exclude=("functionality", "manners"))
    assert first_hand.feasible.sum() > s.feasible.sum()  # handle grasps allowed for H2G2 set 1
    with pytest.raises(UnknownNameError, match="valid: collision, functionality"):
        score_grasps(o, c, exclude=("beauty",))
    with pytest.raises(ConfigError, match="shape, collision, functionality, safety, manners"):
        s.reweighted([1.0, 2.0])
    cfg = load_planner_config(gc5={"weights": {"safety": 3.0}})
    assert score_grasps(o, c, config=cfg).weights[3] == 3.0


def test_safety_depends_on_the_presentation_direction(knife):
    o, c, _ = knife
    toward_handle = score_grasps(o, c, direction=default_direction(o))
    toward_blade = score_grasps(o, c, direction=-default_direction(o))
    assert toward_handle.breakdown["safety.hazard_away"][0] > 0.9
    assert toward_blade.breakdown["safety.hazard_away"][0] < 0.1


def test_human_site_abc_construction_on_a_bar(tmp_path):
    L = 0.2
    trimesh.creation.box([L, 0.03, 0.03]).export(tmp_path / "bar.ply")
    o = load_object(tmp_path / "bar.ply")
    h = human_grasp_site(o, [0.0, 0, 0], direction=[1, 0, 0])
    np.testing.assert_allclose(h["MAX"], [-L / 2, 0, 0], atol=1e-9)
    np.testing.assert_allclose(h["A"], [-L / 4, 0, 0], atol=1e-9)
    np.testing.assert_allclose(h["B"], [L / 2, 0, 0], atol=1e-9)
    assert abs(h["C"][0] - L / 8) < 0.004  # C = (A + B) / 2, moved onto the surface
    assert abs(np.abs(h["C"][1:]).max() - 0.015) < 1e-6


def test_human_site_lies_in_receiver_zones_and_zones_forbid_robot_fingers(tmp_path):
    trimesh.creation.box([0.2, 0.03, 0.03]).export(tmp_path / "bar.ply")
    o = load_object(tmp_path / "bar.ply")
    zone = make_zone("zone_1", [0.07, 0, 0], [0.05, 0.04, 0.04])
    h = human_grasp_site(o, [-0.05, 0, 0], direction=[1, 0, 0], zones=[zone])
    assert zone.contains(h["C"][None], inflate=0.002)[0] and h["zone"] == "zone_1"
    c = compute_grasps(o, support=None)
    s = score_grasps(o, c, zones=[zone], direction=[1, 0, 0])
    touching = zone.contains(c.contacts[:, 0]) | zone.contains(c.contacts[:, 1])
    assert touching.any() and not s.feasible[touching].any()
    assert "fingers on human zone 'zone_1'" in set(s.reasons)
    assert s.feasible.any()


def _tool(tmp_path):
    """A 0.2 m bar along x: a receiver handle [-0.1, 0] touching a hazard shaft [0, 0.1]."""
    path = write_object(tmp_path / "tool", trimesh.creation.box([0.2, 0.03, 0.03]), name="tool", parts=[
        {"name": "handle", "role": "receiver", "center": [-0.05, 0, 0], "size": [0.1, 0.03, 0.03]},
        {"name": "shaft", "role": "hazard", "center": [0.05, 0, 0], "size": [0.1, 0.03, 0.03]}])
    return load_object(path)


def test_the_receivers_site_is_inside_the_handle_a_finger_clear_of_the_touching_shaft(tmp_path):
    """Robot grasps all along the bar, presented handle first: C = (A + B) / 2 falls near or on the
    boundary the two boxes share for grasps near the tip; C must still lie inside the handle, at least
    a finger's width from the shaft and from the handle's far end."""
    from studio.world.human import box_distance, human_grasp_sites

    o = _tool(tmp_path)
    handle, shaft = [p for p in o.parts if p.name == "handle"][0], [p for p in o.parts if p.name == "shaft"][0]
    P = np.column_stack([np.linspace(-0.09, 0.09, 19), np.zeros(19), np.full(19, 0.015)])
    h = human_grasp_sites(o, P, direction=[-1.0, 0, 0])
    width = load_planner_config().human.finger_width
    assert handle.contains(h.C, inflate=0.002).all() and set(h.zone) == {"handle"}
    assert (box_distance(shaft, h.C) >= width - 1e-9).all(), box_distance(shaft, h.C)
    assert (h.C[:, 0] >= -0.1 + width - 1e-9).all()  # not at the handle's far end either
    near_tip = P[:, 0] > 0.05  # their C0 = (A + B) / 2 lies within a finger of the shared boundary
    assert near_tip.any() and (np.abs(0.5 * (h.A + h.B)[near_tip, 0]) < width).all()


def test_a_tool_held_mid_air_keeps_grasps_whose_receiver_site_is_off_the_hazard(tmp_path):
    o = _tool(tmp_path)
    c = compute_grasps(o, support=None)
    s = score_grasps(o, c, direction=[-1.0, 0, 0])
    assert "receiver's grasp site C on hazard part 'shaft'" not in set(s.reasons)
    assert s.feasible.any()
