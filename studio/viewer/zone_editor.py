"""The Human zones folder: in zone mode a click on the object marks where the person takes it
(a sphere or a box in the object frame, of the size the slider gives); zones are listed, resized,
deleted and saved with the object (``zones/<object>.json`` in the data folder), where the API's
plans find them too."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..errors import StudioError
from ..world.zones import Zone
from .context import SessionContext, wxyz
from .stage import Stage


class ZoneEditor:
    """``zones`` (the session's, not yet saved); ``on_mode(on)`` when zone mode toggles,
    ``on_change()`` when the zones change (a plan made without them is stale)."""

    def __init__(self, ctx: SessionContext, stage: Stage, on_mode: Callable[[bool], None],
                 on_change: Callable[[], None]):
        self.ctx, self.stage = ctx, stage
        self.on_mode, self.on_change = on_mode, on_change
        self.zones: list[Zone] = []
        self._drawn: list[str] = []
        self._handles: dict = {}  # zone name -> its scene handle
        gui, on = ctx.gui, ctx.on
        with gui.add_folder("Human zones"):
            self.cb_zone = gui.add_checkbox("Zone mode (click the object)", False)
            self.dd_zone_shape = gui.add_dropdown("Zone shape", ("box", "sphere"), initial_value="sphere")
            self.sl_zone_size = gui.add_slider("Zone size [cm]", 0.5, 10.0, 0.5, 2.5,
                                               hint="the size of the next zone you mark")
            self.dd_zones = gui.add_dropdown("Zones", ("(none)",), initial_value="(none)")
            self.bt_zone_resize = gui.add_button("Resize zone to the size above")
            self.bt_zone_del = gui.add_button("Delete zone")
            self.bt_zone_save = gui.add_button("Save zones to the object")
        self.cb_zone.on_update(on(lambda: self.on_mode(self.cb_zone.value)))
        self.bt_zone_resize.on_click(on(self._resize))
        self.bt_zone_del.on_click(on(self._delete))
        self.bt_zone_save.on_click(on(self._save))

    def load(self) -> None:
        """The object's saved zones."""
        self.zones = self.stage.store.zones(self.stage.object_name)
        self.draw()

    def on_object_click(self, ev) -> None:
        if not self.cb_zone.value:
            return
        p = self.hit_point(ev.ray_origin, ev.ray_direction)
        if p is not None:
            self.add(p)

    def hit_point(self, origin, direction) -> np.ndarray | None:
        """Where a world ray first meets the object's surface, in the object frame (3,), or None."""
        Tinv = np.linalg.inv(self.stage.T_obj)
        o = Tinv[:3, :3] @ np.asarray(origin, float) + Tinv[:3, 3]
        d = Tinv[:3, :3] @ np.asarray(direction, float)
        locs, _, _ = self.stage.obj.mesh.ray.intersects_location([o], [d / np.linalg.norm(d)], multiple_hits=False)
        if not len(locs):
            return None
        return locs[np.argmin(np.linalg.norm(locs - o, axis=1))]

    def add(self, p_object) -> None:
        """A zone of the chosen shape and size centred at ``p_object`` (3,) [m, object frame]."""
        names = {z.name for z in self.zones}
        k = 1
        while f"zone{k}" in names:
            k += 1
        z = self._sized(Zone(f"zone{k}", self.dd_zone_shape.value, tuple(float(v) for v in p_object)))
        self.zones.append(z)
        self.draw()
        self.dd_zones.value = z.name
        self.on_change()

    def _sized(self, z: Zone) -> Zone:
        """``z`` at the slider's size: a cube's edge, or a sphere's diameter."""
        size = float(self.sl_zone_size.value) / 100
        box = z.shape == "box"
        return Zone(z.name, z.shape, z.center, size=(size, size, size) if box else (0.0, 0.0, 0.0),
                    radius=0.0 if box else size / 2, rpy=z.rpy)

    def _resize(self) -> None:
        """The zone chosen in the list takes the slider's size (the slider alone sets the next zone's)."""
        if self.dd_zones.value not in {z.name for z in self.zones}:
            raise StudioError("no zone to resize: mark one on the object first (zone mode)")
        out = [self._sized(z) if z.name == self.dd_zones.value else z for z in self.zones]
        if out != self.zones:
            self.zones = out
            self.draw()
            self.on_change()

    def _delete(self) -> None:
        self.zones = [z for z in self.zones if z.name != self.dd_zones.value]
        self.draw()
        self.on_change()

    def _save(self) -> None:
        self.stage.store.set_zones(self.stage.object_name, self.zones)
        self.ctx.notify("Saved", f"{len(self.zones)} zone(s) saved with {self.stage.object_name}; "
                                 "plans and the API use them")

    def draw(self) -> None:
        """The zones at the object's pose (``/zones/<name>``) and their list."""
        sc, T = self.ctx.scene, self.stage.T_obj
        for name in self._drawn:
            sc.remove_by_name(f"/zones/{name}")
        self._handles = {}
        for z in self.zones:
            p = T[:3, :3] @ np.asarray(z.center) + T[:3, 3]
            if z.shape == "sphere":
                h = sc.add_icosphere(f"/zones/{z.name}", radius=z.radius, color=(0, 200, 255), position=p, opacity=0.5)
            else:
                h = sc.add_box(f"/zones/{z.name}", color=(0, 200, 255), dimensions=z.size, position=p,
                               wxyz=wxyz(T[:3, :3]), opacity=0.5)
            self._handles[z.name] = h
        self._drawn = [z.name for z in self.zones]
        self.dd_zones.options = self._drawn or ["(none)"]

    def place(self, T: np.ndarray) -> None:
        """Move the drawn zones with the object to ``T`` (4, 4) T_world_object (a replay carries it)."""
        for z in self.zones:
            h = self._handles.get(z.name)
            if h is not None:
                h.position = T[:3, :3] @ np.asarray(z.center) + T[:3, 3]
                if z.shape == "box":
                    h.wxyz = wxyz(T[:3, :3])
