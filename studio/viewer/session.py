"""One browser's studio session: its own scene, selection, zones, plan and timeline.

Everything is drawn on the client's own scene and GUI (``client.scene``, ``client.gui``), so several
browsers never see each other's state. Planning goes through the shared job pool: a browser that
disconnects mid-plan loses nothing — the plan finishes, is stored, and can be opened again.
"""

from __future__ import annotations

import json
import threading
import time

import numpy as np
import viser
import viser.transforms as vtf

from ..errors import StudioError
from ..gc5 import TERMS
from ..store import Zone
from .geometry import (ARM_COLOURS, REASON_COLOURS, Replay, gripper_mesh, legend_html, marker_boxes,
                       ray_hits_boxes, reasons_html, viridis)

COLOUR_BY = ("total", *TERMS)
MODES = ("auto", "direct", "h2g2")


def _wxyz(R) -> np.ndarray:
    return vtf.SO3.from_matrix(np.asarray(R, float)).wxyz


class Session:
    """A client's state and GUI. Attributes the tests read: ``object_name``, ``T_obj``, ``scored``,
    ``shown`` (candidate indices drawn as markers), ``selected``, ``zones``, ``doc`` (the plan),
    ``replay``, ``t``, ``q`` (the robot's drawn configuration), ``job_id``, ``status``."""

    def __init__(self, studio, client: viser.ClientHandle):
        self.studio, self.client = studio, client
        self.store = studio.store
        self.lock = threading.RLock()
        self.scene_name = "default"
        self.base_scene = studio.scene(self.scene_name)
        self.robot = self.base_scene.robot
        self.object_name = studio.default_object
        self.human_xy, self.human_facing = None, None
        self.scored = self.cands = None
        self.shown = np.zeros(0, int)
        self.selected: int | None = None
        self.zones: list[Zone] = []
        self.doc = self.replay = None
        self.job_id: str | None = None
        self.status = "ready"
        self.t = 0.0
        self.q = self.robot.home()
        self.playing = False
        self.last_error = ""  # the last refusal shown to the user
        self._handles: dict = {}
        self._robot_nodes: list = []
        self._marker_T = np.zeros((0, 4, 4))
        self._uploaded: tuple[bytes, str] | None = None
        self._build_gui()
        client.camera.position = (0.95, -1.35, 1.55)
        client.camera.look_at = (0.45, 0.02, 0.9)
        client.camera.up_direction = (0.0, 0.0, 1.0)
        self._set_object(self.object_name)
        self._draw_static()
        self._draw_robot(self.q, {})

    # ---- GUI ----------------------------------------------------------------------------------
    def _build_gui(self):
        gui = self.client.gui
        gui.configure_theme(control_width="large")
        self.md_title = gui.add_markdown("**Handover Studio** — grasp sites scored by GC5, direct and H2G2 handovers")
        with gui.add_folder("Scene"):
            self.dd_robot = gui.add_dropdown("Robot", self.studio.robot_names(), initial_value=self.robot.name)
            self.dd_scene = gui.add_dropdown("Scene", self.studio.scene_names(), initial_value=self.scene_name)
            self.dd_object = gui.add_dropdown("Object", self.store.object_names(), initial_value=self.object_name)
            self.up_mesh = gui.add_upload_button("Upload mesh", icon=None, hint="STL, OBJ, PLY, OFF, GLB, glTF, 3MF")
            self.up_yaml = gui.add_upload_button("Upload object.yaml", hint="annotation for the last uploaded mesh")
            self.cb_drag = gui.add_checkbox("Drag person and object", False)
            self.md_scene = gui.add_markdown("")
        with gui.add_folder("Grasps"):
            self.bt_grasps = gui.add_button("Compute grasps", color="blue")
            self.dd_colour = gui.add_dropdown("Colour by", COLOUR_BY, initial_value="total")
            self.sl_top = gui.add_slider("Top N", 1, 500, 1, 40)
            self.cb_infeasible = gui.add_checkbox("Show infeasible", False)
            self.cb_keep = gui.add_checkbox("Keep them with a plan", False,
                                            hint="grasp markers stay (at the start pose) while a plan is shown")
            self.sl_w = {t: gui.add_slider(f"w {t}", 0.0, 3.0, 0.1, 1.0) for t in TERMS}
            self.html_legend = gui.add_html("")
            self.md_grasp = gui.add_markdown("")
            self.md_funnel = gui.add_markdown("")
        with gui.add_folder("Human zones"):
            self.cb_zone = gui.add_checkbox("Zone mode (click the object)", False)
            self.dd_zone_shape = gui.add_dropdown("Zone shape", ("box", "sphere"), initial_value="sphere")
            self.sl_zone_size = gui.add_slider("Zone size [cm]", 0.5, 10.0, 0.5, 2.5)
            self.dd_zones = gui.add_dropdown("Zones", ("(none)",), initial_value="(none)")
            self.bt_zone_del = gui.add_button("Delete zone")
            self.bt_zone_save = gui.add_button("Save zones to the object")
        with gui.add_folder("Plan"):
            self.dd_mode = gui.add_dropdown("Mode", MODES, initial_value="auto")
            self.bt_plan = gui.add_button("Plan", color="green")
            self.pb = gui.add_progress_bar(0.0, visible=False, animated=True)
            self.md_plan = gui.add_markdown("")
            self.sl_t = gui.add_slider("Time [s]", 0.0, 1.0, 0.01, 0.0, disabled=True)
            self.bt_play = gui.add_button("Play", disabled=True)
            self.dd_seg = gui.add_dropdown("Segment", ("(all)",), initial_value="(all)")
            self.bt_export = gui.add_button("Export plan JSON", disabled=True)
            self.up_plan = gui.add_upload_button("Import plan JSON", mime_type="application/json")
            self.dd_stored = gui.add_dropdown("Stored plans", ("(none)",), initial_value="(none)")
            self.bt_open = gui.add_button("Open stored plan")
        self._refresh_stored()
        # callbacks
        self.dd_robot.on_update(lambda _: self._guard(self._on_robot))
        self.dd_scene.on_update(lambda _: self._guard(self._on_scene))
        self.dd_object.on_update(lambda _: self._guard(lambda: self._set_object(self.dd_object.value)))
        self.up_mesh.on_upload(lambda _: self._guard(self._on_upload_mesh))
        self.up_yaml.on_upload(lambda _: self._guard(self._on_upload_yaml))
        self.cb_drag.on_update(lambda _: self._guard(self._on_drag_toggle))
        self.bt_grasps.on_click(lambda _: self._guard(self.compute_grasps))
        for w in (self.dd_colour, self.sl_top, self.cb_infeasible, self.cb_keep):
            w.on_update(lambda _: self._guard(self._draw_markers))
        for s in self.sl_w.values():
            s.on_update(lambda _: self._guard(self._reweight))
        self.cb_zone.on_update(lambda _: self._guard(self._on_zone_mode))
        self.sl_zone_size.on_update(lambda _: self._guard(self._resize_zone))
        self.bt_zone_del.on_click(lambda _: self._guard(self._delete_zone))
        self.bt_zone_save.on_click(lambda _: self._guard(self._save_zones))
        self.bt_plan.on_click(lambda _: self._guard(self.plan))
        self._t_from_code = False
        self.sl_t.on_update(lambda _: None if self._t_from_code else
                            self._guard(lambda: self.set_time(self.sl_t.value, from_slider=True)))
        self.bt_play.on_click(lambda _: self._guard(self._toggle_play))
        self.dd_seg.on_update(lambda _: self._guard(self._on_segment))
        self.bt_export.on_click(lambda _: self._guard(self.export))
        self.up_plan.on_upload(lambda _: self._guard(self._on_import))
        self.bt_open.on_click(lambda _: self._guard(self._open_stored))

    def _guard(self, fn):
        """Run a callback; bad input becomes a notification, never a dead session."""
        try:
            with self.lock:
                fn()
        except StudioError as exc:
            self.last_error = str(exc)
            self.notify("Not possible", str(exc), error=True)
        except Exception as exc:  # noqa: BLE001 - a bug: say so, keep the session alive
            self.notify("Internal error", f"{type(exc).__name__}: {exc}"[:400], error=True)
            raise

    def notify(self, title, body, error=False):
        self.client.add_notification(title, body[:600], color="red" if error else "blue", auto_close_seconds=8.0)

    # ---- scene --------------------------------------------------------------------------------
    def _set_object(self, name: str):
        from ..planner.handover import default_pose

        self.obj = self.store.load(name)
        self.object_name = name
        self._in_scene = any(o.name == name for o in self.base_scene.objects)
        self.T_obj = self.base_scene.object(name).T_world_object if self._in_scene else default_pose(self.base_scene, self.obj)
        self.zones = self.store.zones(name)
        self.scored = self.cands = None
        self.selected = None
        self.shown = np.zeros(0, int)
        self._clear_plan()
        self._draw_static()
        self._draw_markers()
        self._draw_zones()
        self.md_grasp.content = ""
        self.md_funnel.content = ""
        self.md_scene.content = (f"**{self.obj.name}**: {len(self.obj.mesh.faces)} faces, {self.obj.mass:.2f} kg"
                                 + (", keep upright" if self.obj.keep_upright else "")
                                 + "".join(f"\n\n⚠ {w}" for w in self.obj.warnings))

    def _on_robot(self):
        from ..robots import load_robot

        from ..scene import scene_with_robot

        self.base_scene = scene_with_robot(self.studio.scene(self.scene_name), load_robot(self.dd_robot.value))
        self.robot = self.base_scene.robot
        self.q = self.robot.home()
        self._clear_plan()
        self._draw_static()
        self._draw_robot(self.q, {})

    def _on_scene(self):
        self.scene_name = self.dd_scene.value
        self.base_scene = self.studio.scene(self.scene_name)
        self.dd_robot.value = self.base_scene.robot.name
        self._on_robot()
        self._set_object(self.object_name)

    def _on_upload_mesh(self):
        f = self.up_mesh.value
        obj = self.store.upload_object(f.content, f.name, None, name=_unique(self.store, f.name))
        self._uploaded = (f.content, f.name, obj.name)
        self.dd_object.options = self.store.object_names()
        self.dd_object.value = obj.name
        self.notify("Uploaded", f"{obj.name}: {len(obj.mesh.faces)} faces")

    def _on_upload_yaml(self):
        if self._uploaded is None:
            raise StudioError("upload the mesh first; the object.yaml then annotates it")
        name = self._uploaded[2]
        try:
            text = self.up_yaml.value.content.decode("utf-8")
        except UnicodeDecodeError:
            raise StudioError("object.yaml must be UTF-8 text") from None
        obj = self.store.annotate(name, text)  # checked before it replaces the old one
        self._set_object(obj.name)
        self.notify("Annotated", f"{obj.name}: {len(obj.parts)} parts")

    def _draw_static(self):
        sc = self.client.scene
        s = self.base_scene
        if "static" not in self._handles:
            sc.set_up_direction("+z")
            sc.configure_environment_map(hdri=None)  # no HDRI: nothing fetched, fast in software GL
            sc.configure_default_lights(False)
            sc.add_light_ambient("/lights/ambient", intensity=1.6)
            # three.js directional lights shine from their position towards the origin
            sc.add_light_directional("/lights/key", intensity=1.8, cast_shadow=False, position=(1.0, -0.8, 2.5))
            sc.add_light_directional("/lights/fill", intensity=0.7, cast_shadow=False, position=(-1.0, 1.0, 1.5))
            sc.add_grid("/floor", width=4, height=4, cell_size=0.25, position=(0.5, 0, 0))
            self._handles["static"] = True
        if s.table is not None:
            t = s.table
            sc.add_box("/table", color=(190, 170, 140), dimensions=tuple(t.size), position=tuple(t.center),
                       wxyz=_wxyz(t.R))
        for b in s.obstacles:
            sc.add_box(f"/obstacles/{b.name}", color=(150, 150, 150), dimensions=tuple(b.size),
                       position=tuple(b.center), wxyz=_wxyz(b.R))
        shown = {self.object_name} | ({self.obj.name} if not self._in_scene else set())
        for o in s.objects:  # neighbours; the planned one is drawn below at its own pose
            if o.name in shown or not self._kept(o):
                sc.remove_by_name(f"/objects/{o.name}")
                continue
            m = o.model.mesh
            sc.add_mesh_simple(f"/objects/{o.name}", m.vertices, m.faces, color=(170, 170, 190),
                               position=o.T_world_object[:3, 3], wxyz=_wxyz(o.T_world_object[:3, :3]))
        self._draw_object(self.T_obj)
        self._draw_human()

    def _kept(self, o) -> bool:
        from ..scene import _overlap_xy

        return self._in_scene or not _overlap_xy(o, self.obj, self.T_obj)

    def _draw_object(self, T, ghost_name=None):
        m = self.obj.mesh
        h = self.client.scene.add_mesh_simple("/object", m.vertices, m.faces, color=(240, 160, 60),
                                              position=T[:3, 3], wxyz=_wxyz(T[:3, :3]))
        h.on_click(lambda ev: self._guard(lambda: self._on_object_click(ev)))
        self._handles["object"] = h

    def _draw_human(self):
        from ..scene import scene_with

        h = scene_with(self.base_scene, human_xy=self.human_xy, human_facing_deg=self.human_facing).human
        sc = self.client.scene
        yaw_R = np.column_stack([h.facing, np.cross([0, 0, 1.0], h.facing), [0, 0, 1.0]])
        H = h.height
        torso = (0.52 * H, 0.82 * H)
        sc.add_box("/human/torso", color=(90, 130, 190), dimensions=(0.20, 0.36, torso[1] - torso[0]),
                   position=h.position + [0, 0, sum(torso) / 2], wxyz=_wxyz(yaw_R), opacity=0.6)
        sc.add_box("/human/legs", color=(70, 80, 100), dimensions=(0.16, 0.30, torso[0]),
                   position=h.position + [0, 0, torso[0] / 2], wxyz=_wxyz(yaw_R), opacity=0.6)
        sc.add_icosphere("/human/head", radius=0.095, color=(230, 200, 170), position=h.position + [0, 0, 0.92 * H],
                         opacity=0.8)
        for k, sh in enumerate(h.shoulders):  # upper arms hanging, forearm of the receiving side reaching out
            sc.add_icosphere(f"/human/shoulder{k}", radius=0.05, color=(90, 130, 190), position=sh, opacity=0.6)
        sc.add_icosphere("/human/hand", radius=0.04, color=(230, 180, 150), position=h.hand)
        r = h.region
        sc.add_box("/human/region", color=(60, 200, 120), dimensions=tuple(r.size), position=tuple(r.center),
                   wxyz=_wxyz(r.R), wireframe=True)
        sc.add_label("/human/label", "handover region", position=r.center + [0, 0, r.size[2] / 2 + 0.03])
        self._human = h

    # ---- robot --------------------------------------------------------------------------------
    def _draw_robot(self, q, openings):
        sc = self.client.scene
        r = self.robot
        key = r.name
        if self._handles.get("robot_key") != key:
            for n in self._robot_nodes:
                n.remove()
            self._robot_nodes = []
            meshes = self.studio.robot_meshes(r)
            self._robot_names = []
            for name, mesh, group in meshes:
                colour = ARM_COLOURS.get(list(r.arms).index(group), (120, 120, 120)) if group in r.arms else (200, 200, 205)
                h = sc.add_mesh_simple(f"/robot/{name}", mesh.vertices, mesh.faces, color=colour)
                self._robot_nodes.append(h)
                self._robot_names.append(name)
            self._grippers = {}
            from ..robots.model import gripper_shapes

            for a in r.arms:  # the gripper: a TCP frame with its three boxes as children (moved together)
                g = r.arm_info(a).gripper
                frame = sc.add_frame(f"/robot/tcp_{a}", show_axes=False)
                boxes = {}
                for name, T, size in gripper_shapes(g):
                    boxes[name] = sc.add_box(f"/robot/tcp_{a}/{name}", color=(60, 60, 60), dimensions=size,
                                             position=T[:3, 3])
                self._robot_nodes.append(frame)
                self._grippers[a] = (frame, boxes)
            self._handles["robot_key"] = key
        poses = r.link_poses(q)
        with self.client.atomic():
            for name, h in zip(self._robot_names, self._robot_nodes):
                T = poses[name]
                h.position, h.wxyz = T[:3, 3], _wxyz(T[:3, :3])
            tcps = r.fk_full(q)
            from ..robots.model import gripper_shapes

            for a in r.arms:
                g = r.arm_info(a).gripper
                frame, boxes = self._grippers[a]
                T = tcps[a]
                frame.position, frame.wxyz = T[:3, 3], _wxyz(T[:3, :3])
                for name, Tb, _ in gripper_shapes(g, openings.get(a, g.max_opening)):
                    boxes[name].position = Tb[:3, 3]
        self.q = np.asarray(q, float).copy()

    # ---- grasps -------------------------------------------------------------------------------
    def compute_grasps(self):
        from ..gc5 import score_grasps
        from ..grasps import compute_grasps

        g = self.robot.arm_info(self.robot.arms[0]).gripper
        t0 = time.perf_counter()
        self.cands = compute_grasps(self.obj, g, config=self.store.config, support="rest")
        self.scored = score_grasps(self.obj, self.cands, zones=[z.as_part() for z in self.zones],
                                   config=self.store.config, weights=self._weights())
        dt = time.perf_counter() - t0
        self.selected = None
        self._draw_markers()
        f = self.cands.funnel
        rows = "\n".join(f"| {s.name} | {s.entered} | {s.survived} | "
                         + ", ".join(f"{v} {k}" for k, v in s.died.items()) + " |" for s in f.stages)
        self.md_funnel.content = (f"{len(self.cands)} candidates, {int(self.scored.feasible.sum())} GC5-feasible "
                                  f"({dt * 1000:.0f} ms)\n\n| stage | in | out | died |\n|---|---|---|---|\n{rows}")

    def _weights(self) -> dict:
        w = {t: float(self.sl_w[t].value) for t in TERMS}
        if sum(w.values()) <= 0:
            w = {t: 1.0 for t in TERMS}
        return w

    def _reweight(self):
        if self.scored is not None:
            self.scored = self.scored.reweighted(self._weights())
            self._draw_markers()

    def _draw_markers(self):
        sc = self.client.scene
        sc.remove_by_name("/grasps/markers")
        sc.remove_by_name("/grasps/rejected")
        if self.scored is None:
            self.html_legend.content = ""
            self.shown = np.zeros(0, int)
            return
        s, c = self.scored, self.cands
        term = self.dd_colour.value
        vals = s.total if term == "total" else s.term(term)
        n_feas = int(s.feasible.sum())
        top = s.order[: min(int(self.sl_top.value), n_feas)]
        shown = list(top)
        colours = list(viridis(_norm(vals[top], vals[s.feasible])))
        legend = legend_html(f"{term} (feasible)", *_range(vals[s.feasible]))
        if self.cb_infeasible.value:
            bad = s.order[n_feas:]
            reasons = sorted(set(s.reasons[bad]))
            counts = {}
            for k, rsn in enumerate(reasons):
                col = REASON_COLOURS[k % len(REASON_COLOURS)]
                idx = [i for i in bad if s.reasons[i] == rsn]
                shown += idx
                colours += [col] * len(idx)
                counts[rsn or "infeasible"] = (len(idx), col)
            legend += reasons_html(counts)
            self._draw_rejected(counts)
        self.shown = np.asarray(shown, int)
        self.html_legend.content = legend
        if not len(self.shown):
            return
        g = c.gripper
        m = gripper_mesh(g, float(np.median(c.openings)), slim=True)
        T = self.T_obj @ c.Ts_object_tcp[self.shown]
        self._marker_T = T
        h = sc.add_batched_meshes_simple("/grasps/markers", m.vertices, m.faces,
                                         batched_wxyzs=np.array([_wxyz(R) for R in T[:, :3, :3]]),
                                         batched_positions=T[:, :3, 3],
                                         batched_colors=np.asarray(colours, np.uint8))
        h.on_click(lambda ev: self._guard(lambda: self._on_marker_click(ev)))
        h.visible = (self.doc is None or self.cb_keep.value) and not self.cb_zone.value  # a plan hides them
        self._handles["markers"] = h
        self.html_legend.visible = True

    def _draw_rejected(self, counts):
        c = self.cands
        if not len(c.rejected_Ts):
            return
        from ..grasps.candidates import REJECT_REASONS

        m = gripper_mesh(c.gripper, slim=True)
        T = self.T_obj @ c.rejected_Ts[:500]
        cols = []
        for k in c.rejected_reasons[:500]:
            name = f"rejected: {REJECT_REASONS[int(k)]}"
            if name not in counts:
                counts[name] = (0, REASON_COLOURS[(len(counts) + 3) % len(REASON_COLOURS)])
            n, col = counts[name]
            counts[name] = (n + 1, col)
            cols.append(col)
        self.client.scene.add_batched_meshes_simple(
            "/grasps/rejected", m.vertices, m.faces, batched_wxyzs=np.array([_wxyz(R) for R in T[:, :3, :3]]),
            batched_positions=T[:, :3, 3], batched_colors=np.asarray(cols, np.uint8),
            batched_opacities=np.full(len(T), 0.35))

    def _on_marker_click(self, ev):
        if self.cb_zone.value:
            return
        i = ev.instance_index
        if i is None:  # older clients: find the marker the ray hits first
            c, h = marker_boxes(self.cands.gripper, float(np.median(self.cands.openings)))
            d = ray_hits_boxes(ev.ray_origin, ev.ray_direction, self._marker_T, c, h)
            if not np.isfinite(d).any():
                return
            i = int(np.argmin(d))
        self.select(int(self.shown[i]))

    def select(self, i: int):
        """Show candidate i's scores, width and reasons, and draw the gripper at its pose."""
        s, c = self.scored, self.cands
        self.selected = int(i)
        terms = " · ".join(f"{t} **{s.terms[i, k]:.2f}**" for k, t in enumerate(TERMS))
        reason = s.reasons[i] or "feasible"
        rank = int(np.flatnonzero(s.order == i)[0]) + 1
        self.md_grasp.content = (f"**Grasp {i}** (rank {rank}) — total **{s.total[i]:.3f}**\n\n{terms}\n\n"
                                 f"width {c.widths[i] * 1000:.1f} mm · site {int(c.site_ids[i])} · {reason}")
        T = self.T_obj @ c.Ts_object_tcp[i]
        m = gripper_mesh(c.gripper, float(c.openings[i]))
        self.client.scene.add_mesh_simple("/grasps/selected", m.vertices, m.faces, color=(255, 40, 40),
                                          position=T[:3, 3], wxyz=_wxyz(T[:3, :3]))

    # ---- zones --------------------------------------------------------------------------------
    def _on_zone_mode(self):
        on = self.cb_zone.value
        if "markers" in self._handles:
            self._handles["markers"].visible = not on

    def _on_object_click(self, ev):
        if not self.cb_zone.value:
            return
        p = self.hit_point(ev.ray_origin, ev.ray_direction)
        if p is None:
            return
        self.add_zone(p)

    def hit_point(self, origin, direction):
        """Where a world ray first meets the object's surface, in the object frame (or None)."""
        Tinv = np.linalg.inv(self.T_obj)
        o = Tinv[:3, :3] @ np.asarray(origin, float) + Tinv[:3, 3]
        d = Tinv[:3, :3] @ np.asarray(direction, float)
        locs, _, _ = self.obj.mesh.ray.intersects_location([o], [d / np.linalg.norm(d)], multiple_hits=False)
        if not len(locs):
            return None
        return locs[np.argmin(np.linalg.norm(locs - o, axis=1))]

    def add_zone(self, p_object):
        size = float(self.sl_zone_size.value) / 100
        names = {z.name for z in self.zones}
        k = 1
        while f"zone{k}" in names:
            k += 1
        shape = self.dd_zone_shape.value
        z = Zone(f"zone{k}", shape, tuple(float(v) for v in p_object), size=(size, size, size) if shape == "box" else
                 (0.0, 0.0, 0.0), radius=size / 2 if shape == "sphere" else 0.0)
        self.zones.append(z)
        self._draw_zones()
        self.dd_zones.value = z.name
        self._clear_plan()

    def _draw_zones(self):
        sc = self.client.scene
        for name in list(self._handles.get("zones", [])):
            sc.remove_by_name(f"/zones/{name}")
        for z in self.zones:
            p = self.T_obj[:3, :3] @ np.asarray(z.center) + self.T_obj[:3, 3]
            if z.shape == "sphere":
                sc.add_icosphere(f"/zones/{z.name}", radius=z.radius, color=(0, 200, 255), position=p, opacity=0.5)
            else:
                sc.add_box(f"/zones/{z.name}", color=(0, 200, 255), dimensions=z.size, position=p,
                           wxyz=_wxyz(self.T_obj[:3, :3]), opacity=0.5)
        self._handles["zones"] = [z.name for z in self.zones]
        self.dd_zones.options = [z.name for z in self.zones] or ["(none)"]

    def _resize_zone(self):
        """The size slider resizes the zone selected in the list (and sets the size of new ones)."""
        size = float(self.sl_zone_size.value) / 100
        out = []
        for z in self.zones:
            if z.name == self.dd_zones.value:
                z = Zone(z.name, z.shape, z.center, size=(size, size, size) if z.shape == "box" else (0.0, 0.0, 0.0),
                         radius=size / 2 if z.shape == "sphere" else 0.0, rpy=z.rpy)
            out.append(z)
        if out != self.zones:
            self.zones = out
            self._draw_zones()
            self._clear_plan()

    def _delete_zone(self):
        self.zones = [z for z in self.zones if z.name != self.dd_zones.value]
        self._draw_zones()
        self._clear_plan()

    def _save_zones(self):
        self.store.set_zones(self.object_name, self.zones)
        self.notify("Saved", f"{len(self.zones)} zone(s) saved with {self.object_name}; plans and the API use them")

    # ---- direct manipulation ------------------------------------------------------------------
    def _on_drag_toggle(self):
        sc = self.client.scene
        if not self.cb_drag.value:
            sc.remove_by_name("/drag/human")
            sc.remove_by_name("/drag/object")
            return
        h = self._human
        th = sc.add_transform_controls("/drag/human", scale=0.4, position=h.position + [0, 0, 0.05],
                                       wxyz=_wxyz(np.column_stack([h.facing, np.cross([0, 0, 1.0], h.facing), [0, 0, 1.0]])),
                                       active_axes=(True, True, False), disable_rotations=False)
        th.on_update(lambda _: self._guard(lambda: self.move_human(th.position[:2], _yaw_deg(th.wxyz))))
        to = sc.add_transform_controls("/drag/object", scale=0.2, position=self.T_obj[:3, 3],
                                       wxyz=_wxyz(self.T_obj[:3, :3]), active_axes=(True, True, False))
        to.on_update(lambda _: self._guard(lambda: self.move_object(to.position, to.wxyz)))

    def move_human(self, xy, facing_deg):
        self.human_xy, self.human_facing = [float(v) for v in xy], float(facing_deg)
        self._draw_human()
        self._clear_plan()

    def move_object(self, position, wxyz):
        T = np.eye(4)
        T[:3, :3] = vtf.SO3(np.asarray(wxyz, float)).as_matrix()
        T[:3, 3] = position
        self.T_obj = T
        self._draw_object(T)
        self._draw_zones()
        self._draw_markers()
        self._clear_plan()

    # ---- planning -----------------------------------------------------------------------------
    def plan_request(self) -> dict:
        return {"object": self.object_name, "robot": self.robot.name, "scene": self.scene_name,
                "mode": self.dd_mode.value, "seed": 0, "human_zones": [z.to_dict() for z in self.zones],
                "T_world_object": self.T_obj.tolist(),
                "human": None if self.human_xy is None else {"xy": self.human_xy, "facing_deg": self.human_facing}}

    def plan(self):
        """Submit a plan job (the shared pool) and follow it in the background."""
        if self.status == "planning":
            raise StudioError("a plan is running for this browser; wait for it")
        self.job_id = self.studio.jobs().submit(self.plan_request())
        self.status = "planning"
        self.bt_plan.disabled = True
        self.pb.visible, self.pb.value = True, 5.0
        self.md_plan.content = f"planning ({self.dd_mode.value})… job `{self.job_id[:8]}`"
        threading.Thread(target=self._follow, args=(self.job_id,), daemon=True).start()

    def _follow(self, job_id):
        t0 = time.monotonic()
        while True:
            rec = self.store.read_job(job_id)
            if rec["state"] in ("done", "error"):
                break
            if self.studio.closed(self.client):
                return  # the browser left; the job goes on and its plan is stored
            self.pb.value = min(95.0, 5 + 90 * (1 - np.exp(-(time.monotonic() - t0) / 4)))
            time.sleep(0.1)
        with self.lock:
            self.pb.visible = False
            self.bt_plan.disabled = False
            self.status = "ready"
            if rec["state"] == "error":
                self.md_plan.content = f"**error**: {rec.get('error')}"
                return
            self._refresh_stored()
            self.load_plan_text(self.store.plan_text(job_id))

    def load_plan_text(self, text: str):
        from ..planner.plan_json import load_plan, validate_plan

        doc = load_plan(text)
        if doc.robot.name != self.robot.name:
            self.dd_robot.value = doc.robot.name  # its callback (_on_robot) swaps the robot
            if self.robot.name != doc.robot.name:  # the callback could not load it (and said why)
                raise StudioError(f"the plan is for {doc.robot.name!r}, which cannot be loaded here: {self.last_error}")
        problems = validate_plan(doc)
        self.doc = doc
        self.replay = Replay(doc, self.robot) if doc.segments else None
        funnel = "\n".join(f"- {f['stage']}: " + ", ".join(f"{k} {v}" for k, v in f.get("counts", {}).items())
                           + ("; died: " + ", ".join(f"{v} {k}" for k, v in f["died"].items()) if f.get("died") else "")
                           for f in doc.funnel[:14])
        colour = "green" if doc.status == "ok" else "red"
        self.md_plan.content = (f"mode **{doc.mode}**, status <span style='color:{colour}'>**{doc.status}**</span>"
                                + (f" — {doc.reason}" if doc.reason else "") + f"\n\n_{doc.mode_rule}_"
                                + (f"\n\n⚠ replay: {'; '.join(problems[:3])}" if problems else "")
                                + f"\n\n**funnel**\n{funnel}")
        sc = self.client.scene
        sc.remove_by_name("/plan")
        self._show_candidates(False)  # the grasp markers sit at the start pose: hidden while a plan is shown
        if self.replay is None:
            self.sl_t.disabled = self.bt_play.disabled = True
            self.bt_export.disabled = False
            return
        pts, cols = [], []
        for s in doc.segments:
            P = np.asarray(s.T_world_tcp)[:, :3, 3]
            if len(P) > 1:
                pts.append(np.stack([P[:-1], P[1:]], axis=1))
                cols.append(np.tile(ARM_COLOURS.get(list(self.robot.arms).index(s.arm), (0, 0, 0)), (len(P) - 1, 2, 1)))
        if pts:
            sc.add_line_segments("/plan/tcp_path", np.concatenate(pts), np.concatenate(cols).astype(np.uint8),
                                 thickness=0.004)
        m = self.obj.mesh if self.obj.name == doc.object.name else None
        for key, T in (("midair", doc.T_world_object_midair), ("handover", doc.T_world_object_handover)):
            if T is not None and m is not None:
                T = np.asarray(T)
                sc.add_mesh_simple(f"/plan/ghost_{key}", m.vertices, m.faces, color=(255, 255, 255), opacity=0.35,
                                   position=T[:3, 3], wxyz=_wxyz(T[:3, :3]))
        self.sl_t.max = max(round(self.replay.duration, 2), 0.01)
        self.sl_t.disabled = self.bt_play.disabled = self.bt_export.disabled = False
        self.dd_seg.options = ["(all)"] + [f"{k}: {s.kind} ({s.arm})" for k, s in enumerate(doc.segments)]
        self.set_time(0.0)

    def set_time(self, t: float, from_slider: bool = False):
        if self.replay is None:
            return
        self.t = float(np.clip(t, 0, self.replay.duration))
        q, openings, T_obj, k = self.replay.at(self.t)
        self._draw_robot(q, openings)
        h = self._handles.get("object")
        if h is not None:
            h.position, h.wxyz = T_obj[:3, 3], _wxyz(T_obj[:3, :3])
        self.current_segment = k
        if not from_slider:
            self._t_from_code = True
            try:
                self.sl_t.value = round(self.t, 2)
            finally:
                self._t_from_code = False

    def _toggle_play(self):
        if self.playing:
            self.playing = False
            self.bt_play.label = "Play"
            return
        self.playing = True
        self.bt_play.label = "Pause"
        threading.Thread(target=self._play, daemon=True).start()

    def _play(self):
        start_wall, start_t = time.monotonic(), self.t if self.t < self.replay.duration - 1e-3 else 0.0
        end = self._seg_end()
        while self.playing and not self.studio.closed(self.client):
            t = start_t + (time.monotonic() - start_wall)
            with self.lock:
                self.set_time(min(t, end))
            if t >= end:
                break
            time.sleep(1 / 30)
        self.playing = False
        self.bt_play.label = "Play"

    def _seg_end(self):
        v = self.dd_seg.value
        if v == "(all)" or self.doc is None:
            return self.replay.duration
        return float(self.doc.segments[int(v.split(":")[0])].t[-1])

    def _on_segment(self):
        v = self.dd_seg.value
        if v != "(all)" and self.doc is not None:
            self.set_time(float(self.doc.segments[int(v.split(":")[0])].t[0]))

    def _show_candidates(self, on: bool):
        on = on or self.cb_keep.value
        for key in ("markers",):
            h = self._handles.get(key)
            if h is not None:
                h.visible = on and not (hasattr(self, "cb_zone") and self.cb_zone.value)
        if not on:
            self.client.scene.remove_by_name("/grasps/selected")
            self.client.scene.remove_by_name("/grasps/rejected")

    def _clear_plan(self):
        had_plan = self.doc is not None
        self.doc = self.replay = None
        self.playing = False
        self.client.scene.remove_by_name("/plan")
        if had_plan:
            self._show_candidates(True)
        if hasattr(self, "sl_t"):
            self.sl_t.disabled = self.bt_play.disabled = self.bt_export.disabled = True
            self.md_plan.content = ""
            self.dd_seg.options = ["(all)"]

    def export(self):
        if self.doc is None:
            raise StudioError("no plan to export: plan first, or import one")
        self.client.send_file_download(f"plan-{self.doc.object.name}-{self.doc.mode}.json",
                                       (self.doc.model_dump_json(indent=1) + "\n").encode(), save_immediately=True)

    def _on_import(self):
        f = self.up_plan.value
        try:
            text = f.content.decode("utf-8")
            json.loads(text)
        except (UnicodeDecodeError, ValueError):
            raise StudioError(f"{f.name}: not a JSON file") from None
        self.load_plan_text(text)
        self.notify("Imported", f"{f.name}: {self.doc.status}, {len(self.doc.segments)} segments")

    def _refresh_stored(self):
        recs = [r for r in self.store.jobs() if r.get("state") == "done"][:50]
        opts = [f"{r['id'][:8]} {(r.get('request') or {}).get('object', 'imported')} {r.get('status') or ''}" for r in recs]
        self._stored_ids = [r["id"] for r in recs]
        self.dd_stored.options = opts or ["(none)"]

    def _open_stored(self):
        self._refresh_stored()
        v = self.dd_stored.value
        if v == "(none)":
            raise StudioError("no stored plan yet")
        jid = next(i for i in self._stored_ids if i.startswith(v.split()[0]))
        self.load_plan_text(self.store.plan_text(jid))


def _norm(v, ref):
    lo, hi = _range(ref)
    return (np.asarray(v, float) - lo) / max(hi - lo, 1e-9)


def _range(v):
    v = np.asarray(v, float)
    return (float(v.min()), float(v.max())) if len(v) else (0.0, 1.0)


def _yaw_deg(wxyz) -> float:
    R = vtf.SO3(np.asarray(wxyz, float)).as_matrix()
    return float(np.degrees(np.arctan2(R[1, 0], R[0, 0])))


def _unique(store, filename: str) -> str:
    import re

    base = re.sub(r"[^a-z0-9_-]", "_", filename.rsplit(".", 1)[0].lower())[:50].strip("_-") or "upload"
    if not base[0].isalnum():
        base = "u" + base
    names = set(store.object_names())
    name, k = base, 2
    while name in names:
        name, k = f"{base}_{k}", k + 1
    return name
