"""Suggested parts (``studio.objects.suggest``) on shapes whose answer is known by construction, and the box
overlap the bench measures them with."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from studio.objects.model import ObjectModel
from studio.objects.suggest import box_iou, suggest_parts


def model(mesh: trimesh.Trimesh, name="thing") -> ObjectModel:
    return ObjectModel(name=name, mesh=mesh, mass=0.2, up=np.array([0, 0, 1.0]), front=np.array([1.0, 0, 0]))


def iou_with(s, centre, size) -> float:
    return box_iou([(s.center, s.size, s.R)], [(np.asarray(centre, float), np.asarray(size, float), np.eye(3))])


def test_box_iou_is_the_overlap_of_the_boxes():
    a = (np.zeros(3), np.array([0.1, 0.1, 0.1]), np.eye(3))
    assert box_iou([a], [a]) == pytest.approx(1.0)
    shifted = (np.array([0.05, 0, 0]), np.array([0.1, 0.1, 0.1]), np.eye(3))  # half of each overlaps
    assert box_iou([a], [shifted]) == pytest.approx(1 / 3, abs=0.01)
    far = (np.array([1.0, 0, 0]), np.array([0.1, 0.1, 0.1]), np.eye(3))
    assert box_iou([a], [far]) == 0.0
    # a part of two boxes is one region: the union
    left = (np.array([-0.025, 0, 0]), np.array([0.05, 0.1, 0.1]), np.eye(3))
    right = (np.array([0.025, 0, 0]), np.array([0.05, 0.1, 0.1]), np.eye(3))
    assert box_iou([a], [left, right]) == pytest.approx(1.0, abs=0.01)


def _screwdriver() -> trimesh.Trimesh:
    """A 100 mm handle (a 24 mm round bar) from x = 0 to 0.1, a 6 mm shaft to 0.18, a flat 1.5 mm tip to 0.2."""
    handle = trimesh.creation.cylinder(radius=0.012, height=0.1, sections=32)
    handle.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0]))
    handle.apply_translation([0.05, 0, 0])
    shaft = trimesh.creation.cylinder(radius=0.003, height=0.08, sections=16)
    shaft.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0]))
    shaft.apply_translation([0.14, 0, 0])
    tip = trimesh.creation.box([0.02, 0.006, 0.0015])
    tip.apply_translation([0.19, 0, 0])
    return trimesh.util.concatenate([handle, shaft, tip])


def test_a_tool_gets_its_handle_at_the_round_end_and_a_hazard_at_the_thin_end():
    s = {x.role: x for x in suggest_parts(model(_screwdriver()))}
    assert iou_with(s["receiver"], [0.0333, 0, 0], [0.0667, 0.024, 0.024]) > 0.6  # the handle's end third
    assert s["hazard"].center[0] > 0.15  # the business end: the far third, where the tip is
    assert "robot" in s and 0.066 < s["robot"].center[0] < 0.134


def _cup(with_handle: bool) -> trimesh.Trimesh:
    """A 80 mm cup (outer radius 40 mm, 3 mm wall, 5 mm floor), open at the top; optionally a
    loop on its +x side (a torus of 25 mm radius standing upright, 40 mm high)."""
    wall = trimesh.creation.annulus(r_min=0.037, r_max=0.04, height=0.08, sections=48)
    wall.apply_translation([0, 0, 0.04])
    floor = trimesh.creation.cylinder(radius=0.037, height=0.005, sections=48)
    floor.apply_translation([0, 0, 0.0025])
    parts = [wall, floor]
    if with_handle:
        loop = trimesh.creation.torus(major_radius=0.02, minor_radius=0.005)
        loop.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))
        loop.apply_translation([0.055, 0, 0.045])
        parts.append(loop)
    return trimesh.util.concatenate(parts)


def test_an_open_cup_gets_an_opening_over_its_inside():
    s = [x for x in suggest_parts(model(_cup(False))) if x.role == "functional"]
    assert len(s) == 1 and s[0].name == "opening"
    inside = ([0, 0, 0.0425], [0.074, 0.074, 0.075])  # floor (5 mm) to rim (80 mm), inside the wall
    assert iou_with(s[0], *inside) > 0.6
    assert not [x for x in suggest_parts(model(_cup(False))) if x.role == "receiver"]  # no loop, no handle


def test_a_mug_gets_its_loop_as_the_receiver_handle():
    s = {x.role: x for x in suggest_parts(model(_cup(True)))}
    h = s["receiver"]
    assert h.name == "handle" and h.center[0] > 0.045  # on the loop's side, outside the wall
    assert iou_with(h, [0.06, 0, 0.045], [0.04, 0.01, 0.05]) > 0.3  # the loop outside the wall
    assert "functional" in s


def test_a_closed_standing_box_gets_its_top_and_a_flat_slab_gets_nothing():
    (top,) = suggest_parts(model(trimesh.creation.box([0.06, 0.04, 0.12])))  # a carton standing
    assert top.role == "functional" and iou_with(top, [0, 0, 0.054], [0.06, 0.04, 0.012]) > 0.8
    assert suggest_parts(model(trimesh.creation.box([0.1, 0.1, 0.01]))) == []  # a tile: no rule fits
