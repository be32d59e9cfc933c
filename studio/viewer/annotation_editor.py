"""The Annotate folder: annotation mode on the stage's object — its part boxes drawn by role, each
moved and turned with a handle and resized with a corner handle, named and given a role; the object's
up and front turned with a handle; keep upright, mass and units; what each part does to the grasp
candidates, at once; and the object.yaml saved in the workspace (``studio.objects.annotate``)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..errors import StudioError
from ..objects import annotate
from ..objects.model import ROLES, UNITS
from .context import SessionContext, fresh_name, handle_T, wxyz
from .stage import Stage

ROLE_COLOURS = {"receiver": (40, 200, 90), "hazard": (230, 60, 50), "functional": (240, 180, 30),
                "robot": (70, 120, 240)}
NONE = "(none)"


class AnnotationEditor:
    """``draft`` (the edited ObjectModel, None outside annotation mode); ``on_changed(obj)`` when the
    draft changes (the grasps are scored against it), ``on_saved(name)`` after a save."""

    def __init__(self, ctx: SessionContext, stage: Stage, *, effects: Callable[[object], dict],
                 on_changed: Callable[[object], None], on_saved: Callable[[str], None]):
        self.ctx, self.stage = ctx, stage
        self._effects, self.on_changed, self.on_saved = effects, on_changed, on_saved
        self.draft = None
        self._quiet = False  # widgets being set from the draft: their callbacks do nothing
        self._nodes: list = []
        gui, on = ctx.gui, ctx.on
        with gui.add_folder("Annotate", expand_by_default=False):
            self.cb_mode = gui.add_checkbox("Annotation mode", False, hint="edit the object's parts and axes")
            self.dd_part = gui.add_dropdown("Part", (NONE,), initial_value=NONE)
            self.tx_name = gui.add_text("Part name", initial_value="")
            self.dd_role = gui.add_dropdown("Role", ROLES, initial_value="receiver")
            self.bt_add = gui.add_button("Add a part")
            self.bt_suggest = gui.add_button("Suggest parts", hint="proposed from the shape: accept, edit or delete them")
            self.bt_del = gui.add_button("Delete the part")
            self.cb_axes = gui.add_checkbox("Turn up and front (handle)", False)
            self.cb_upright = gui.add_checkbox("Keep upright", False)
            self.nb_mass = gui.add_number("Mass [kg]", 0.1, min=0.001, max=100.0, step=0.001)
            self.dd_units = gui.add_dropdown("Units of the mesh", tuple(UNITS), initial_value="m")
            self.md = gui.add_markdown("")
            self.bt_save = gui.add_button("Save object.yaml to the workspace", color="green")
        self.cb_mode.on_update(on(self._mode))
        self.dd_part.on_update(on(self._chosen))
        self.tx_name.on_update(on(self._rename))
        self.dd_role.on_update(on(self._set_role))
        self.bt_add.on_click(on(self.add_part))
        self.bt_suggest.on_click(on(self.suggest))
        self.bt_del.on_click(on(self.delete_part))
        self.cb_axes.on_update(on(self.draw))
        self.cb_upright.on_update(on(lambda: self.change(keep_upright=self.cb_upright.value)))
        self.nb_mass.on_update(on(lambda: self.change(mass=self.nb_mass.value)))
        self.dd_units.on_update(on(lambda: self.change(units=self.dd_units.value)))
        self.bt_save.on_click(on(self.save))

    # ---- the draft ----------------------------------------------------------------------------
    def _mode(self) -> None:
        if self.cb_mode.value:
            self.start()
        else:
            self.stop()

    def start(self) -> None:
        """Annotation mode on the stage's object: its annotation becomes the draft."""
        o = self.draft = self.stage.obj
        self._quiet = True
        try:
            self.cb_upright.value, self.nb_mass.value, self.dd_units.value = o.keep_upright, round(o.mass, 3), o.units
        finally:
            self._quiet = False
        self._list(o.parts[0].name if o.parts else NONE)
        self.draw()

    def stop(self) -> None:
        self.draft = None
        self._clear()
        self.md.content = ""

    def change(self, **edit) -> None:
        """The draft with ``edit`` (``annotate.edited``'s keywords): checked, drawn, scored."""
        if self.draft is None or self._quiet:
            return
        self.draft = annotate.edited(self.draft, **edit)
        self.on_changed(self.draft)
        self.draw()

    def _parts(self):
        return list(self.draft.parts)

    def _index(self) -> int | None:
        names = [p.name for p in self.draft.parts]
        return names.index(self.dd_part.value) if self.dd_part.value in names else None

    def _list(self, chosen: str) -> None:
        names = list(dict.fromkeys(p.name for p in self.draft.parts)) or [NONE]
        self.dd_part.options = names
        self.dd_part.value = chosen if chosen in names else names[0]
        self._chosen()

    def _chosen(self) -> None:
        k = None if self.draft is None else self._index()
        if k is not None:
            self._quiet = True
            try:
                self.tx_name.value, self.dd_role.value = self.draft.parts[k].name, self.draft.parts[k].role
            finally:
                self._quiet = False
        self.draw()

    def add_part(self) -> None:
        """A box a third of the object's extents at its middle, named after its role."""
        if self.draft is None:
            raise StudioError("turn on annotation mode first")
        lo, hi = self.draft.mesh.bounds
        role = self.dd_role.value
        name = fresh_name(role, {p.name for p in self.draft.parts})
        self.change(parts=self._parts() + [annotate.part(name, role, (lo + hi) / 2, (hi - lo) / 3)])
        self._list(name)

    def suggest(self) -> None:
        """The parts ``studio.objects.suggest`` proposes from the shape, added to the draft (names kept
        unique); each is then edited or deleted like any other, and the panel says which rule made it."""
        from ..objects.suggest import suggest_parts

        if self.draft is None:
            raise StudioError("turn on annotation mode first")
        found = suggest_parts(self.draft)
        if not found:
            raise StudioError("no part could be read from this shape: add them by hand")
        names, parts, said = {p.name for p in self.draft.parts}, self._parts(), []
        for sg in found:
            name = fresh_name(sg.name, names)
            names.add(name)
            parts.append(annotate.part(name, sg.role, sg.center, sg.size, R=sg.R))
            said.append(f"{name} ({sg.role}): {sg.why}")
        self.change(parts=parts)
        self._list(parts[-len(found)].name)
        self.ctx.notify("Suggested", "; ".join(said))

    def delete_part(self) -> None:
        k = self._index()
        if k is None:
            raise StudioError("no part chosen")
        parts = self._parts()
        parts.pop(k)
        self.change(parts=parts)
        self._list(NONE)

    def _replace(self, k: int, **fields) -> None:
        """Part ``k`` with ``fields`` (name, role, center, size, R) changed, checked by the format."""
        p = self.draft.parts[k]
        f = {"name": p.name, "role": p.role, "center": p.center, "size": p.size, "R": p.R, **fields}
        parts = self._parts()
        parts[k] = annotate.part(f["name"], f["role"], f["center"], f["size"], R=f["R"])
        self.change(parts=parts)

    def _rename(self) -> None:
        k = None if self.draft is None or self._quiet else self._index()
        name = self.tx_name.value.strip()
        if k is None or not name or name == self.draft.parts[k].name:
            return
        self._replace(k, name=name)
        self._list(name)

    def _set_role(self) -> None:
        k = None if self.draft is None or self._quiet else self._index()
        if k is not None and self.dd_role.value != self.draft.parts[k].role:
            self._replace(k, role=self.dd_role.value)

    # ---- drawing and handles ------------------------------------------------------------------
    def _clear(self) -> None:
        for h in self._nodes:
            h.remove()
        self._nodes = []

    def draw(self) -> None:
        """The draft's parts at the object's pose; handles on the chosen part and on the axes; what
        each part does to the candidates."""
        self._clear()
        if self.draft is None:
            return
        sc, T = self.ctx.scene, self.stage.T_obj
        k = self._index()
        for i, p in enumerate(self.draft.parts):
            c = T[:3, :3] @ p.center + T[:3, 3]
            self._nodes.append(sc.add_box(f"/annotate/part{i}", color=ROLE_COLOURS[p.role], dimensions=tuple(p.size),
                                          position=c, wxyz=wxyz(T[:3, :3] @ p.R), opacity=0.8 if i == k else 0.4))
        if k is not None:
            p = self.draft.parts[k]
            R = T[:3, :3] @ p.R
            c = T[:3, :3] @ p.center + T[:3, 3]
            move = sc.add_transform_controls("/annotate/move", scale=0.12, position=c, wxyz=wxyz(R), depth_test=False)
            move.on_update(lambda ev: self.ctx.guard(lambda: self._moved(k, move)) if _ended(ev) else None)
            corner = sc.add_transform_controls("/annotate/size", scale=0.05, position=c + R @ (p.size / 2),
                                               wxyz=wxyz(R), disable_rotations=True, depth_test=False)
            corner.on_update(lambda ev: self.ctx.guard(lambda: self._resized(k, corner)) if _ended(ev) else None)
            self._nodes += [move, corner]
        if self.cb_axes.value:
            Ro = np.column_stack([self.draft.front, np.cross(self.draft.up, self.draft.front), self.draft.up])
            axes = sc.add_transform_controls("/annotate/axes", scale=0.15, position=T[:3, 3],
                                             wxyz=wxyz(T[:3, :3] @ Ro), disable_axes=True, disable_sliders=True,
                                             depth_test=False)
            axes.on_update(lambda ev: self.ctx.guard(lambda: self._turned(axes)) if _ended(ev) else None)
            self._nodes.append(axes)
        self._say()

    def _in_object(self, h) -> tuple[np.ndarray, np.ndarray]:
        """A handle's pose in the object frame: (position (3,), rotation (3, 3))."""
        T_obj_h = np.linalg.inv(self.stage.T_obj) @ handle_T(h)
        return T_obj_h[:3, 3], T_obj_h[:3, :3]

    def _moved(self, k: int, h) -> None:
        c, R = self._in_object(h)
        self._replace(k, center=c, R=R)

    def _resized(self, k: int, h) -> None:
        """The corner handle sets the box's half-extents (the opposite corner moves the same: the box
        stays centred), at least 2 mm."""
        p = self.draft.parts[k]
        corner, _ = self._in_object(h)
        half = np.abs(p.R.T @ (corner - p.center))
        self._replace(k, size=np.maximum(2 * half, 0.002))

    def _turned(self, h) -> None:
        _, R = self._in_object(h)
        self.change(front=R[:, 0], up=R[:, 2])

    def _say(self) -> None:
        o = self.draft
        effects = self._effects(o)
        roles = {p.name: p.role for p in o.parts}
        rows = "\n".join(f"| {name} | {roles[name]} | {n} {what} |" for name, (n, what) in effects.items())
        self.md.content = (f"**{o.name}** (draft, not saved): {len(o.parts)} boxes, up {np.round(o.up, 2).tolist()}, "
                           f"front {np.round(o.front, 2).tolist()}, {o.mass:.3f} kg, {o.units}"
                           + (f"\n\n| part | role | candidates |\n|---|---|---|\n{rows}" if rows else
                              "\n\nCompute grasps to see what each part does to them." if o.parts else ""))

    # ---- saving ---------------------------------------------------------------------------------
    def save(self) -> None:
        if self.draft is None:
            raise StudioError("turn on annotation mode first")
        path = annotate.save_to_workspace(self.draft, self.stage.store.workspace.user)
        self.ctx.notify("Saved", f"{self.draft.name}: {path}")
        name = self.draft.name
        self.cb_mode.value = False
        self.on_saved(name)


def _ended(ev) -> bool:
    """A transform-control update that ends a drag (older viser sends no phase: every update)."""
    return getattr(ev, "phase", "end") == "end"
