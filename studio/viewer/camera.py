"""The View folder: a camera that frames what matters — the robot, the table and the person whatever
the robot's size, the object, or the selected grasp — always from the same side (in front of the
robot, to its right, from above), so that a view never comes as a surprise."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..errors import StudioError
from .context import SessionContext
from .stage import Stage

SIDE = np.array([0.5, -1.37, 0.65]) / np.linalg.norm([0.5, -1.37, 0.65])  # look-from direction, unit


def frame_points(points: np.ndarray, fov: float, aspect: float = 1.4, margin: float = 1.1) -> tuple:
    """(camera position (3,), look-at (3,)) that shows every point of ``points`` (N, 3) from ``SIDE``
    in a camera of vertical field of view ``fov`` [rad] and width/height ``aspect``: the look-at is
    the middle of their box and the distance fits their bounding sphere in the narrower angle."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    centre = (lo + hi) / 2
    radius = max(float(np.linalg.norm(points - centre, axis=1).max()), 0.05)
    half = min(fov / 2, np.arctan(np.tan(fov / 2) * aspect))
    return centre + SIDE * margin * radius / np.sin(half), centre


def _box_corners(lo, hi) -> np.ndarray:
    return np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])], float)


class CameraControls:
    """``frame_all()`` frames the robot at home, the table and the person; ``focus_object()`` and
    ``focus_grasp()`` the object and the selected grasp (``selected_tcp() -> (3,) | None``)."""

    def __init__(self, ctx: SessionContext, stage: Stage, robot_meshes, selected_tcp: Callable[[], object]):
        self.ctx, self.stage = ctx, stage
        self._robot_meshes, self._selected_tcp = robot_meshes, selected_tcp
        gui, on = ctx.gui, ctx.on
        with gui.add_folder("View"):
            self.bt_all = gui.add_button("Frame robot and person")
            self.bt_object = gui.add_button("Focus on the object")
            self.bt_grasp = gui.add_button("Focus on the grasp", hint="the grasp selected in Grasps")
        self.bt_all.on_click(on(self.frame_all))
        self.bt_object.on_click(on(self.focus_object))
        self.bt_grasp.on_click(on(self.focus_grasp))

    def scene_points(self) -> np.ndarray:
        """(N, 3) corners of the robot's links at home, the table and the person's body [m]."""
        robot = self.stage.robot
        poses, pts = robot.link_poses(robot.home()), []
        for name, mesh, _ in self._robot_meshes(robot):
            T = poses.get(name)
            if T is not None:
                pts.append(_box_corners(*mesh.bounds) @ T[:3, :3].T + T[:3, 3])
        t = self.stage.base_scene.table
        if t is not None:
            pts.append(_box_corners(t.center - t.size / 2, t.center + t.size / 2))
        h = self.stage.human()
        pts.append(_box_corners(h.position - [0.2, 0.2, 0.0], h.position + [0.2, 0.2, h.height]))
        return np.concatenate(pts)

    def look(self, position, look_at) -> None:
        cam = self.ctx.client.camera  # (viser moves look_at with the position: the position first)
        cam.up_direction = (0.0, 0.0, 1.0)
        cam.position = tuple(float(v) for v in position)
        cam.look_at = tuple(float(v) for v in look_at)

    def framing(self) -> tuple:
        """(position, look-at) of ``frame_all``."""
        return frame_points(self.scene_points(), float(self.ctx.client.camera.fov))

    def frame_all(self) -> None:
        self.look(*self.framing())

    def focus_object(self) -> None:
        """The object filling about a third of the view."""
        m, T = self.stage.obj.mesh, self.stage.T_obj
        pts = (T[:3, :3] @ _box_corners(*m.bounds).T).T + T[:3, 3]
        pos, at = frame_points(pts, float(self.ctx.client.camera.fov), margin=3.0)
        self.look(pos, at)

    def focus_grasp(self) -> None:
        p = self._selected_tcp()
        if p is None:
            raise StudioError("no grasp selected: Compute grasps, then click a marker")
        self.look(np.asarray(p) + SIDE * 0.35, p)
