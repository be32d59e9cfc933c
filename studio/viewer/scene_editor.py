"""The Edit scene folder: put objects on the table, move them with a handle, take them off, and
save the scene — its objects, the robot and the person where they are now — as a scene file of the
workspace, which the Scene dropdown (of this tab and of tabs opened later) then offers. The edits
are the format's own (``studio.world.scene_edit``): one the file could not hold is refused and changes
nothing."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..errors import StudioError
from ..world import scene_edit
from .context import SessionContext, fresh_name, handle_T, wxyz
from .stage import Stage

NONE = "(none)"


class SceneEditor:
    """``on_changed()`` when the stage's scene was edited; ``on_saved(name)`` when it was saved."""

    def __init__(self, ctx: SessionContext, stage: Stage, *, on_changed: Callable[[], None],
                 on_saved: Callable[[str], None]):
        self.ctx, self.stage = ctx, stage
        self.on_changed, self.on_saved = on_changed, on_saved
        self._handle = None
        self._edit = None  # (SceneSpec, folder) of the unsaved edits
        gui, on = ctx.gui, ctx.on
        with gui.add_folder("Edit scene", expand_by_default=False):
            self.dd_item = gui.add_dropdown("On the table", (NONE,), initial_value=NONE)
            self.cb_move = gui.add_checkbox("Move it (handle)", False)
            self.bt_remove = gui.add_button("Take it off the table")
            self.dd_add = gui.add_dropdown("Object to add", tuple(stage.store.object_names()))
            self.bt_add = gui.add_button("Put it on the table")
            self.tx_name = gui.add_text("Save as", initial_value=f"{stage.scene_name}_edited")
            self.bt_save = gui.add_button("Save the scene to the workspace")
            self.md = gui.add_markdown("")
        self.cb_move.on_update(on(self._move_toggle))
        self.dd_item.on_update(on(self._move_toggle))
        self.bt_remove.on_click(on(self.remove))
        self.bt_add.on_click(on(lambda: self.add(self.dd_add.value)))
        self.bt_save.on_click(on(lambda: self.save(self.tx_name.value)))
        self.refresh()

    # ---- what is listed -------------------------------------------------------------------------
    def refresh(self) -> None:
        """The scene's objects in the list; the edit state said."""
        names = [o.name for o in self.stage.base_scene.objects]
        keep = self.dd_item.value
        self.dd_item.options = names or [NONE]
        if keep in names:
            self.dd_item.value = keep
        self.dd_add.options = self.stage.store.object_names()
        self.md.content = ("**not saved**: plans need the scene saved" if self.stage.edited else "")
        self._move_toggle()

    def _spec(self):
        spec, folder = scene_edit.spec_of(self.stage.base_scene) if not self.stage.edited else self._edit
        return spec, folder

    def _apply(self, spec, folder) -> None:
        self.stage.edit(spec, folder)  # raises (the loader's message) before anything changes
        self._edit = (spec, folder)
        self.on_changed()
        self.refresh()

    # ---- edits ------------------------------------------------------------------------------------
    def add(self, object_name: str) -> None:
        """Put ``object_name`` on the table at a free spot, under a fresh instance name."""
        spec, folder = self._spec()
        model = self.stage.store.load(object_name)
        T = scene_edit.free_spot(self.stage.base_scene, model)
        inst = fresh_name(object_name, {o.name for o in self.stage.base_scene.objects}, "_")
        ref = (str(self.stage.store.object_ref(object_name)) if self.stage.store.is_uploaded(object_name)
               else object_name)
        self._apply(scene_edit.with_object(spec, self._names(), inst, ref, T), folder)
        self.dd_item.value = inst

    def remove(self) -> None:
        name = self.dd_item.value
        if name == NONE:
            raise StudioError("the table has nothing to take off")
        spec, folder = self._spec()
        self._apply(scene_edit.without_object(spec, self._names(), name), folder)

    def move(self, name: str, T_world_object: np.ndarray) -> None:
        """Object ``name`` of the scene to ``T_world_object`` (4, 4)."""
        spec, folder = self._spec()
        self._apply(scene_edit.with_object(spec, self._names(), name, None, T_world_object), folder)

    def _move_toggle(self) -> None:
        """A handle on the chosen object (slide on the table, turn about the vertical)."""
        if self._handle is not None:
            self._handle.remove()
            self._handle = None
        name = self.dd_item.value
        if not self.cb_move.value or name == NONE:
            return
        o = next((o for o in self.stage.base_scene.objects if o.name == name), None)
        if o is None:
            return
        T = o.T_world_object
        h = self.ctx.scene.add_transform_controls("/edit/handle", scale=0.2, position=T[:3, 3], wxyz=wxyz(T[:3, :3]),
                                                  active_axes=(True, True, False))
        h.on_update(lambda ev: self.ctx.guard(lambda: self._dragged(name, h)) if getattr(ev, "phase", "end") == "end"
                    else None)  # the scene is rebuilt when the drag ends, not at every step
        self._handle = h

    def _dragged(self, name: str, h) -> None:
        try:
            self.move(name, handle_T(h))
        except StudioError:
            self._move_toggle()  # the handle back where the object still is
            raise

    # ---- saving ---------------------------------------------------------------------------------
    def save(self, name: str) -> None:
        """The scene as it is now — objects, the robot where it stands, the person — as the
        workspace's ``scenes/<name>/scene.yaml``."""
        spec, folder = self._spec()
        spec = scene_edit.with_robot(spec, self.stage.robot)
        h = self.stage.human()
        spec = scene_edit.with_person(spec, h.position[:2], float(np.degrees(np.arctan2(h.facing[1], h.facing[0]))))
        if self.stage.in_scene:  # the planned object where it now lies (it may have been dragged)
            spec = scene_edit.with_object(spec, self._names(), self.stage.object_name, None, self.stage.T_obj)
        name = str(name).strip().lower()
        path = scene_edit.save_scene(spec, folder, name,
                                     overwrite=name == self.stage.scene_name and self.stage.scene_name != "default",
                                     workspace=self.stage.store.workspace)
        self.ctx.notify("Saved", f"scene {name!r}: {path}")
        self.on_saved(name)

    def _names(self) -> list[str]:
        return scene_edit.instance_names(self.stage.base_scene)
