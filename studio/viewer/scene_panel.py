"""The Scene folder: the robot, the scene and the object (a library one or an uploaded mesh with
its object.yaml), and the drag handles that move the person and the object on the table."""

from __future__ import annotations

from collections.abc import Callable
from contextlib import contextmanager

import numpy as np
import viser.transforms as vtf

from ..errors import StudioError
from .context import SessionContext, wxyz, yaw_R
from .stage import Stage


class ScenePanel:
    """``robots``: name -> None, or why it cannot load here (not offered). Changes the ``stage``,
    then says what changed: ``on_robot()`` (a new robot, at home),
    ``on_object()`` (a new object or annotation), ``on_object_moved()``, ``on_human_moved()``."""

    def __init__(self, ctx: SessionContext, stage: Stage, *, robots: dict, scene_names: list[str],
                 on_robot: Callable[[], None], on_object: Callable[[], None],
                 on_object_moved: Callable[[], None], on_human_moved: Callable[[], None]):
        self.ctx, self.stage = ctx, stage
        self.on_robot, self.on_object = on_robot, on_object
        self.on_object_moved, self.on_human_moved = on_object_moved, on_human_moved
        self._uploaded: str | None = None  # the last uploaded mesh's object name
        self._reverting = False  # the dropdowns are being put back after a failed choice
        gui, on = ctx.gui, ctx.on
        with gui.add_folder("Scene"):
            offered = [n for n, why in robots.items() if why is None]
            self.dd_robot = gui.add_dropdown("Robot", offered, initial_value=stage.robot.name)
            hidden = {n: why for n, why in robots.items() if why is not None}
            if hidden:  # said once, where the robot would be
                gui.add_markdown(f"<small>not offered (cannot load here): {', '.join(hidden)} — "
                                 f"{next(iter(hidden.values()))[:160]}</small>")
            self.dd_scene = gui.add_dropdown("Scene", scene_names, initial_value=stage.scene_name)
            self.dd_object = gui.add_dropdown("Object", stage.store.object_names(), initial_value=stage.object_name)
            self.up_mesh = gui.add_upload_button("Upload mesh", icon=None, hint="STL, OBJ, PLY, OFF, GLB, glTF, 3MF")
            self.up_yaml = gui.add_upload_button("Upload object.yaml", hint="annotation for the last uploaded mesh")
            self.cb_drag = gui.add_checkbox("Drag person and object", False)
            self.md_scene = gui.add_markdown("")
        self.dd_robot.on_update(on(self._robot))
        self.dd_scene.on_update(on(self._scene))
        self.dd_object.on_update(on(lambda: self.set_object(self.dd_object.value)))
        self.up_mesh.on_upload(on(self._upload_mesh))
        self.up_yaml.on_upload(on(self._upload_yaml))
        self.cb_drag.on_update(on(self._drag_toggle))

    # ---- choices ------------------------------------------------------------------------------
    def set_object(self, name: str) -> None:
        if self._reverting:
            return
        with self._or_revert():
            self.stage.set_object(name)
        self.object_set()

    def object_set(self) -> None:
        """Describe the stage's object (and the scene's warnings: a body part in the table) and say
        it is new."""
        o = self.stage.obj
        aside = self.stage.set_aside()
        hint = ("\n\nNo parts yet: upload its **object.yaml** (handle, blade, opening… docs/objects.md) so that "
                "grasps leave the person's side free" if not o.parts and self.stage.store.is_uploaded(o.name) else "")
        self.md_scene.content = (f"**{o.name}**: {len(o.mesh.faces)} faces, {o.mass:.2f} kg"
                                 + (", keep upright" if o.keep_upright else "") + hint
                                 + (f"\n\nSet aside to make room for it: {', '.join(aside)}" if aside else "")
                                 + "".join(f"\n\n⚠ {w}" for w in (*o.warnings, *self.stage.base_scene.warnings)))
        self.on_object()

    def _robot(self) -> None:
        from ..robots import load_robot

        if self._reverting:
            return
        with self._or_revert():
            robot = load_robot(self.dd_robot.value, self.stage.store.workspace)
        self.stage.set_robot(robot)
        self.on_robot()

    def _scene(self) -> None:
        """Another scene: its robot (unless the dropdown already names it), then the object in it."""
        if self._reverting:
            return
        with self._or_revert():
            self.stage.set_scene(self.dd_scene.value)
        self.dd_robot.value = self.stage.robot.name
        self._robot()
        self.set_object(self.stage.object_name)

    def choose_scene(self, name: str) -> None:
        """Scene ``name`` on the stage, read from its file again even if it is the one chosen."""
        if self.dd_scene.value == name:
            self._scene()
        else:
            self.dd_scene.value = name

    @contextmanager
    def _or_revert(self):
        """A choice that cannot be loaded puts the dropdowns back to what the stage has (and the
        error is told): a dropdown never names a robot, scene or object that is not drawn."""
        try:
            yield
        except Exception:
            self._reverting = True
            try:
                self.dd_robot.value, self.dd_scene.value = self.stage.robot.name, self.stage.scene_name
                self.dd_object.value = self.stage.object_name
            finally:
                self._reverting = False
            raise

    def _upload_mesh(self) -> None:
        f = self.up_mesh.value
        obj = self.stage.store.upload_object(f.content, f.name, None, name=self.stage.unique_name(f.name))
        self._uploaded = obj.name
        self.dd_object.options = self.stage.store.object_names()
        self.dd_object.value = obj.name
        aside = self.stage.set_aside()
        self.ctx.notify("Uploaded", f"{obj.name}: {len(obj.mesh.faces)} faces, placed at the table's free spot"
                        + (f" ({', '.join(aside)} set aside to make room)" if aside else "")
                        + ". Next: upload its object.yaml to say which part is the handle.")

    def _upload_yaml(self) -> None:
        if self._uploaded is None:
            raise StudioError("upload the mesh first; the object.yaml then annotates it")
        try:
            text = self.up_yaml.value.content.decode("utf-8")
        except UnicodeDecodeError:
            raise StudioError("object.yaml must be UTF-8 text") from None
        # checked before it replaces the old one; the upload takes the name the object.yaml gives
        obj = self.stage.store.annotate(self._uploaded, text, take_name=True)
        self._uploaded = obj.name
        self.dd_object.options = self.stage.store.object_names()
        if self.dd_object.value != obj.name:
            self.dd_object.value = obj.name
        else:
            self.set_object(obj.name)
        self.ctx.notify("Annotated", f"{obj.name}: {len(obj.parts)} parts")

    def adopt(self, doc) -> None:
        """Put the stage where ``doc`` (a PlanDoc) was planned — its scene, robot and object, the
        object at its initial pose, the person where the plan has them — through the dropdowns, as a
        user would; a StudioError says which of them this studio does not have."""
        scene = doc.scene.name if doc.scene is not None else None
        if scene is not None and scene != self.stage.scene_name:
            if scene not in self.dd_scene.options:
                raise StudioError(f"the plan was made in scene {scene!r}, which this studio does not have "
                                  f"(scenes: {', '.join(self.dd_scene.options)}); put its file in the workspace")
            self.dd_scene.value = scene  # its callback loads it (and its robot)
        want = doc.robot.name
        if want != self.stage.robot.name:
            if want not in self.dd_robot.options:
                raise StudioError(f"the plan is for robot {want!r}, which this studio does not have "
                                  f"(robots: {', '.join(self.dd_robot.options)})")
            self.dd_robot.value = want
            if self.stage.robot.name != want:  # it could not be loaded (and the user was told why)
                raise StudioError(f"the plan is for {want!r}, which cannot be loaded here: {self.ctx.last_error}")
        name = doc.object.name
        if name not in (self.stage.object_name, self.stage.planned_name):
            if name not in self.stage.store.object_names():
                raise StudioError(f"the plan's object {name!r} is not in this studio's library, workspace or "
                                  "uploads; upload its mesh and object.yaml first")
            self.dd_object.value = name
            if self.stage.object_name != name:
                raise StudioError(f"the plan's object {name!r} cannot be loaded here: {self.ctx.last_error}")
        T = np.asarray(doc.object.T_world_object_initial, float)
        if not np.allclose(T, self.stage.T_obj, atol=1e-9):
            self.stage.move_object(T)
            self.on_object_moved()
        Th = np.asarray(doc.human.T_world_human, float)
        h = self.stage.human()
        if not (np.allclose(Th[:2, 3], h.position[:2], atol=1e-9) and np.allclose(Th[:3, 0], h.facing, atol=1e-9)):
            self.move_human(Th[:2, 3], float(np.degrees(np.arctan2(Th[1, 0], Th[0, 0]))))

    # ---- direct manipulation ------------------------------------------------------------------
    def _drag_toggle(self) -> None:
        """Transform controls on the person (slide on the floor, turn) and the object (slide, turn)."""
        sc = self.ctx.scene
        if not self.cb_drag.value:
            sc.remove_by_name("/drag/human")
            sc.remove_by_name("/drag/object")
            return
        h, T = self.stage.human(), self.stage.T_obj
        th = sc.add_transform_controls("/drag/human", scale=0.4, position=h.position + [0, 0, 0.05],
                                       wxyz=wxyz(yaw_R(h.facing)), active_axes=(True, True, False),
                                       disable_rotations=False)
        th.on_update(lambda _: self.ctx.guard(lambda: self.move_human(th.position[:2], _yaw_deg(th.wxyz))))
        to = sc.add_transform_controls("/drag/object", scale=0.2, position=T[:3, 3], wxyz=wxyz(T[:3, :3]),
                                       active_axes=(True, True, False))
        to.on_update(lambda _: self.ctx.guard(lambda: self.move_object(to.position, to.wxyz)))

    def move_human(self, xy, facing_deg: float) -> None:
        """The person stands at ``xy`` (2,) [m] facing ``facing_deg`` (yaw)."""
        self.stage.move_human(xy, facing_deg)
        self.on_human_moved()

    def move_object(self, position, wxyz_) -> None:
        """The object's mesh frame at ``position`` (3,) [m], turned by the quaternion ``wxyz_`` (4,)."""
        T = np.eye(4)
        T[:3, :3] = vtf.SO3(np.asarray(wxyz_, float)).as_matrix()
        T[:3, 3] = position
        self.stage.move_object(T)
        self.on_object_moved()


def _yaw_deg(q_wxyz) -> float:
    R = vtf.SO3(np.asarray(q_wxyz, float)).as_matrix()
    return float(np.degrees(np.arctan2(R[1, 0], R[0, 0])))
