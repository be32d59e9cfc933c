"""Geometry kernels checked against a well-kept library (coal, pinocchio's collision engine)."""

from __future__ import annotations

import coal
import numpy as np
from scipy.spatial.transform import Rotation

from studio.geometry import obb_overlap


def _coal_overlap(c1, R1, h1, c2, R2, h2) -> tuple[bool, float]:
    """Whether coal finds the two boxes overlapping, and their signed distance."""
    b1, b2 = coal.Box(*(2 * h1)), coal.Box(*(2 * h2))
    t1, t2 = coal.Transform3s(R1, c1), coal.Transform3s(R2, c2)
    req, res = coal.DistanceRequest(), coal.DistanceResult()
    d = coal.distance(b1, t1, b2, t2, req, res)
    return d <= 0, d


def test_box_overlap_agrees_with_coal_on_random_pairs():
    rng = np.random.default_rng(7)
    n = 3000
    # centres spread so that about a third of the pairs overlap; sizes from slivers to cubes
    cA, cB = rng.normal(size=(n, 3)) * 0.03, rng.normal(size=(n, 3)) * 0.03
    RA = Rotation.random(n, random_state=1).as_matrix()
    RB = Rotation.random(n, random_state=2).as_matrix()
    hA = rng.uniform(0.002, 0.05, (n, 3))
    hB = rng.uniform(0.002, 0.05, (n, 3))
    ours = obb_overlap(cA, RA, hA, cB, RB, hB)
    theirs, dist = zip(*(_coal_overlap(cA[k], RA[k], hA[k], cB[k], RB[k], hB[k]) for k in range(n)))
    clear = np.abs(dist) > 1e-6  # touching pairs may go either way
    assert 0.2 < np.mean(ours) < 0.6  # both outcomes well represented
    assert np.array_equal(ours[clear], np.array(theirs)[clear])


def test_box_overlap_against_one_box_and_far_pairs():
    rng = np.random.default_rng(3)
    n = 500
    c = rng.uniform(-0.2, 0.2, (n, 3))
    R = Rotation.random(n, random_state=4).as_matrix()
    h = rng.uniform(0.01, 0.04, (n, 3))
    one_c, one_R, one_h = np.zeros(3), np.eye(3), np.array([0.05, 0.02, 0.08])
    ours = obb_overlap(c, R, h, one_c, one_R, one_h)
    theirs = np.array([_coal_overlap(c[k], R[k], h[k], one_c, one_R, one_h)[0] for k in range(n)])
    assert ours.any() and not ours.all()
    assert np.array_equal(ours, theirs)
    # every pair farther apart than the two half-diagonals: nothing overlaps
    far = obb_overlap(c + 1.0, R, h, one_c, one_R, one_h)
    assert not far.any()
