"""Where an object is placed when the scene does not say: the scene's default spot."""

from __future__ import annotations

import numpy as np

from ..errors import StudioError
from ..geometry import make_T
from ..objects import ObjectModel


def default_pose(scene, obj: ObjectModel) -> np.ndarray:
    """T_world_object at the scene's default spot: the table's near half, centred, resting on the
    top — upright (as modelled) when keep_upright, else in its most stable resting pose."""
    if scene.table is None:
        raise StudioError("the scene has no table to place the object on; add it to the scene's objects")
    t = scene.table
    top = t.center[2] + t.size[2] / 2
    xy = t.center[:2] + t.R[:2, :2] @ np.array([-t.size[0] / 4, 0.0])
    R = np.eye(3) if obj.keep_upright else resting_rotation(obj)
    zmin = float((obj.mesh.vertices @ R.T)[:, 2].min())
    c = obj.mesh.bounds.mean(axis=0)
    p = np.array([xy[0], xy[1], top - zmin])
    p[:2] -= (R @ c)[:2]
    return make_T(R, p)


def resting_rotation(obj: ObjectModel) -> np.ndarray:
    """(3, 3) the object's most stable resting rotation (trimesh's topple graph, ~0.2 s: computed
    once per object), or the identity when there is none."""
    if "stable_R" not in obj.cache:
        try:
            poses, probs = obj.mesh.compute_stable_poses(n_samples=1, threshold=0.0)
            obj.cache["stable_R"] = poses[int(np.argmax(probs))][:3, :3] if len(poses) else np.eye(3)
        except Exception:  # noqa: BLE001 - keep the modelled pose
            obj.cache["stable_R"] = np.eye(3)
    return obj.cache["stable_R"]
