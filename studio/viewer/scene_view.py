"""Drawing the world on one browser's scene: lights, floor, table, obstacles, the neighbouring
objects, the planned object, the person and the robot. Handles are kept and moved in place."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..robots.shapes import gripper_shapes
from .context import SessionContext, wxyz, yaw_R
from .geometry import ARM_COLOURS
from .stage import Stage


class SceneView:
    """The scene tree ``/table``, ``/obstacles/*``, ``/objects/*``, ``/object``, ``/human/*``; the
    robot is a ``RobotView`` (``robot``). ``on_object_click(event)`` gets clicks on the object."""

    def __init__(self, ctx: SessionContext, stage: Stage, robot_meshes, on_object_click: Callable):
        self.ctx, self.stage = ctx, stage
        self.on_object_click = on_object_click
        self.robot = RobotView(ctx, robot_meshes)
        self._lit = False
        self.object_node = None
        self._drawn: set[str] = set()  # the /obstacles/* and /objects/* nodes on the scene now
        self.followers: list[Callable[[np.ndarray], None]] = []  # called with T_world_object (4, 4)

    def draw(self) -> None:
        """Everything but the robot, from the stage."""
        sc, s = self.ctx.scene, self.stage.base_scene
        self._light()
        now = {f"/obstacles/{n}" for n in [b.name for b in s.obstacles] + list(s.mesh_obstacles)}
        now |= {f"/objects/{o.name}" for o in s.objects}
        for gone in sorted(self._drawn - now):  # the previous scene's (another scene was chosen)
            sc.remove_by_name(gone)
        self._drawn = now
        if s.table is not None:
            t = s.table
            sc.add_box("/table", color=(190, 170, 140), dimensions=tuple(t.size), position=tuple(t.center),
                       wxyz=wxyz(t.R))
        else:
            sc.remove_by_name("/table")
        for b in s.obstacles:
            sc.add_box(f"/obstacles/{b.name}", color=(150, 150, 150), dimensions=tuple(b.size),
                       position=tuple(b.center), wxyz=wxyz(b.R))
        for name, (mesh, T) in s.mesh_obstacles.items():
            sc.add_mesh_simple(f"/obstacles/{name}", vertices=np.asarray(mesh.vertices, np.float32),
                               faces=np.asarray(mesh.faces, np.uint32), color=(150, 150, 150),
                               position=tuple(T[:3, 3]), wxyz=wxyz(T[:3, :3]))
        self._draw_neighbours()
        self.draw_object(self.stage.T_obj)
        self.draw_human()

    def _light(self) -> None:
        if self._lit:
            return
        sc = self.ctx.scene
        sc.set_up_direction("+z")
        sc.configure_environment_map(hdri=None)  # no HDRI: nothing fetched, fast in software GL
        sc.configure_default_lights(False)
        sc.add_light_ambient("/lights/ambient", intensity=1.6)
        # three.js directional lights shine from their position towards the origin
        sc.add_light_directional("/lights/key", intensity=1.8, cast_shadow=False, position=(1.0, -0.8, 2.5))
        sc.add_light_directional("/lights/fill", intensity=0.7, cast_shadow=False, position=(-1.0, 1.0, 1.5))
        sc.add_grid("/floor", width=4, height=4, cell_size=0.25, position=(0.5, 0, 0))
        self._lit = True

    def _draw_neighbours(self) -> None:
        """The scene's other objects; the planned one is drawn at its own pose (``/object``)."""
        sc = self.ctx.scene
        kept = {o.name: o for o in self.stage.neighbours()}
        for o in self.stage.base_scene.objects:
            if o.name not in kept:
                sc.remove_by_name(f"/objects/{o.name}")
        for name, o in kept.items():
            m, T = o.model.mesh, o.T_world_object
            sc.add_mesh_simple(f"/objects/{name}", m.vertices, m.faces, color=(170, 170, 190),
                               position=T[:3, 3], wxyz=wxyz(T[:3, :3]))

    def draw_object(self, T: np.ndarray) -> None:
        m = self.stage.obj.mesh
        h = self.ctx.scene.add_mesh_simple("/object", m.vertices, m.faces, color=(240, 160, 60),
                                           position=T[:3, 3], wxyz=wxyz(T[:3, :3]))
        h.on_click(lambda ev: self.ctx.guard(lambda: self.on_object_click(ev)))
        self.object_node = h

    def place_object(self, T: np.ndarray) -> None:
        """Move the drawn object (the replay carries it) without redrawing it; what rides on the
        object (``followers``: the zones) moves with it."""
        if self.object_node is not None:
            self.object_node.position, self.object_node.wxyz = T[:3, 3], wxyz(T[:3, :3])
        for follow in self.followers:
            follow(T)

    def at_start(self) -> None:
        """The robot at home and the object where it lies: no plan is shown."""
        self.robot.draw(self.stage.robot, self.stage.robot.home())
        self.place_object(self.stage.T_obj)

    def draw_human(self) -> None:
        h = self.stage.human()
        sc, H, R = self.ctx.scene, h.height, yaw_R(h.facing)
        torso = (0.52 * H, 0.82 * H)
        sc.add_box("/human/torso", color=(90, 130, 190), dimensions=(0.20, 0.36, torso[1] - torso[0]),
                   position=h.position + [0, 0, sum(torso) / 2], wxyz=wxyz(R), opacity=0.6)
        sc.add_box("/human/legs", color=(70, 80, 100), dimensions=(0.16, 0.30, torso[0]),
                   position=h.position + [0, 0, torso[0] / 2], wxyz=wxyz(R), opacity=0.6)
        sc.add_icosphere("/human/head", radius=0.095, color=(230, 200, 170), position=h.position + [0, 0, 0.92 * H],
                         opacity=0.8)
        for k, sh in enumerate(h.shoulders):  # upper arms hanging, forearm of the receiving side reaching out
            sc.add_icosphere(f"/human/shoulder{k}", radius=0.05, color=(90, 130, 190), position=sh, opacity=0.6)
        sc.add_icosphere("/human/hand", radius=0.04, color=(230, 180, 150), position=h.hand)
        r = h.region
        sc.add_box("/human/region", color=(60, 200, 120), dimensions=tuple(r.size), position=tuple(r.center),
                   wxyz=wxyz(r.R), wireframe=True)
        sc.add_label("/human/label", "handover region", position=r.center + [0, 0, r.size[2] / 2 + 0.03])


class RobotView:
    """The robot's link meshes (``/robot/<shape>``) and, per arm, a TCP frame ``/robot/tcp_<arm>``
    carrying the gripper's boxes. ``q`` (nq,) is the configuration drawn."""

    def __init__(self, ctx: SessionContext, robot_meshes):
        self.ctx, self._robot_meshes = ctx, robot_meshes
        self.robot = None
        self.q: np.ndarray | None = None
        self._links: list[tuple[str, object]] = []
        self._grippers: dict = {}

    def draw(self, robot, q, openings: dict | None = None) -> None:
        """``robot`` at ``q`` (nq,), gripper openings {arm: m} (absent arms fully open)."""
        if self.robot is None or robot.name != self.robot.name:
            self._build(robot)
        self.robot = robot
        openings = openings or {}
        poses, tcps = robot.link_poses(q), robot.fk_full(q)
        with self.ctx.client.atomic():
            for name, h in self._links:
                T = poses[name]
                h.position, h.wxyz = T[:3, 3], wxyz(T[:3, :3])
            for a, (frame, boxes) in self._grippers.items():
                g, T = robot.arm_info(a).gripper, tcps[a]
                frame.position, frame.wxyz = T[:3, 3], wxyz(T[:3, :3])
                for name, Tb, _ in gripper_shapes(g, openings.get(a, g.max_opening)):
                    boxes[name].position = Tb[:3, 3]
        self.q = np.asarray(q, float).copy()

    def _build(self, robot) -> None:
        sc = self.ctx.scene
        for _, h in self._links:
            h.remove()
        for frame, _ in self._grippers.values():
            frame.remove()
        arms = list(robot.arms)
        self._links = []
        for name, mesh, group in self._robot_meshes(robot):
            colour = ARM_COLOURS.get(arms.index(group), (120, 120, 120)) if group in arms else (200, 200, 205)
            self._links.append((name, sc.add_mesh_simple(f"/robot/{name}", mesh.vertices, mesh.faces, color=colour)))
        self._grippers = {}
        for a in arms:  # the gripper: a TCP frame with its three boxes as children (moved together)
            frame = sc.add_frame(f"/robot/tcp_{a}", show_axes=False)
            boxes = {name: sc.add_box(f"/robot/tcp_{a}/{name}", color=(60, 60, 60), dimensions=size, position=T[:3, 3])
                     for name, T, size in gripper_shapes(robot.arm_info(a).gripper)}
            self._grippers[a] = (frame, boxes)
