"""Human grasp zones: the parts of an object a user marks for the person's hand (a box or a sphere in
the object frame), kept per object in the data folder (``serving.store``) and read by GC5 as
receiver parts."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import StudioError
from ..objects.model import Part
from ..schema import MAX_ANGLE, MAX_EXTENT, MAX_OBJECT, MIN_EXTENT

ZONE_SHAPES = ("box", "sphere")


@dataclass(frozen=True)
class Zone:
    """A human grasp zone in the object frame: a box (size (3,) full extents) or a sphere (radius)."""

    name: str
    shape: str
    center: tuple
    size: tuple = (0.0, 0.0, 0.0)
    radius: float = 0.0
    rpy: tuple = (0.0, 0.0, 0.0)

    def as_part(self) -> Part:
        """GC5 reads zones as boxes; a sphere counts as its bounding cube."""
        from ..geometry import rpy_to_matrix

        size = np.full(3, 2 * self.radius) if self.shape == "sphere" else np.asarray(self.size, float)
        return Part(self.name, "receiver", np.asarray(self.center, float), size, rpy_to_matrix(self.rpy))

    def to_dict(self) -> dict:
        d: dict[str, Any] = {"name": self.name, "shape": self.shape, "center": [float(c) for c in self.center],
             "rpy": [float(a) for a in self.rpy]}
        if self.shape == "sphere":
            d["radius"] = float(self.radius)
        else:
            d["size"] = [float(s) for s in self.size]
        return d

    @staticmethod
    def from_dict(d: dict) -> Zone:
        shape = d.get("shape", "box")
        if shape not in ZONE_SHAPES:
            raise StudioError(f"zone {d.get('name')!r}: unknown shape {shape!r}; valid: {', '.join(ZONE_SHAPES)}")
        vals = [*d["center"], *d.get("size", (0, 0, 0)), d.get("radius", 0.0), *d.get("rpy", (0, 0, 0))]
        if not np.all(np.isfinite(np.asarray(vals, float))):
            raise StudioError(f"zone {d.get('name')!r}: every number must be finite")
        if shape == "sphere" and not MIN_EXTENT <= d.get("radius", 0) <= MAX_EXTENT:
            raise StudioError(f"zone {d.get('name')!r}: radius: a sphere needs a radius of {MIN_EXTENT:g}..{MAX_EXTENT:g} m")
        if shape == "box" and not (len(d.get("size", ())) == 3
                                   and MIN_EXTENT <= min(d["size"]) and max(d["size"]) <= MAX_EXTENT):
            raise StudioError(f"zone {d.get('name')!r}: size: a box needs size [x, y, z], each {MIN_EXTENT:g}.."
                              f"{MAX_EXTENT:g} m")
        if len(d["center"]) != 3 or np.abs(np.asarray(d["center"], float)).max() > MAX_OBJECT:
            raise StudioError(f"zone {d.get('name')!r}: center: three coordinates within ±{MAX_OBJECT:g} m (the object frame)")
        if len(d.get("rpy", (0, 0, 0))) != 3 or np.abs(np.asarray(d.get("rpy", (0, 0, 0)), float)).max() > MAX_ANGLE:
            raise StudioError(f"zone {d.get('name')!r}: rpy: three angles within ±{MAX_ANGLE:g} rad")
        return Zone(str(d["name"]), shape, tuple(map(float, d["center"])), tuple(map(float, d.get("size", (0, 0, 0)))),
                    float(d.get("radius", 0.0)), tuple(map(float, d.get("rpy", (0, 0, 0)))))


def zone_dict(part: Part) -> dict:
    """A receiver part (object frame) as the box zone dict a plan request records."""
    from ..geometry import matrix_to_rpy

    return Zone(part.name, "box", tuple(float(c) for c in part.center), tuple(float(s) for s in part.size),
                rpy=tuple(float(a) for a in matrix_to_rpy(part.R))).to_dict()
