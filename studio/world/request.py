"""What a user asks the planner for, in one typed value: ``PlanRequest``.

Every entry point makes one — the CLI (``hstudio plan``, ``--at``), the job pool (the REST API's and
the studio's plan jobs), batch, the library call ``plan_handover`` — and ``world.builder`` turns it
into the world the planner plans in. A plan document records it (``request``), as plain JSON.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

from ..errors import StudioError

MODES = ("auto", "direct", "h2g2")


@dataclass(frozen=True)
class PlanRequest:
    """One plan request. Lengths [m], angles [deg].

    object: a scene object's name, a library or workspace name, an upload's name (resolved by the
    data folder), an object.yaml or a mesh path. robot: a robot name or robot.yaml (None: the
    scene's). scene: a scene name or scene.yaml. mode in ``MODES``; seed: plans are deterministic
    per seed. Where the object lies: ``T_world_object`` (4, 4) nested tuples in the world, or
    ``at`` (x, y[, yaw]) on the table, turned yaw [deg] from its resting pose; neither: a scene
    object's own pose, else the default spot. The person: ``human_xy`` (2,) on the floor and
    ``human_facing_deg`` (None: the scene's). zones: human grasp zones in the object frame as zone
    dicts (``world.zones.Zone.to_dict``), None: the object's stored ones (or none). config:
    overrides of the planner config, section -> {key: value} (``config.PlannerConfig``).
    """

    object: str
    robot: str | None = None
    scene: str = "default"
    mode: str = "auto"
    seed: int = 0
    T_world_object: tuple[tuple[float, ...], ...] | None = None
    at: tuple[float, ...] | None = None
    human_xy: tuple[float, float] | None = None
    human_facing_deg: float | None = None
    zones: tuple[dict[str, Any], ...] | None = None
    config: dict[str, dict[str, Any]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise StudioError(f"unknown mode {self.mode!r}; valid: {', '.join(MODES)}")
        if self.at is not None and len(self.at) not in (2, 3):
            raise StudioError(f"'at' takes x y [yaw]: two or three numbers (metres, degrees), got {self.at!r}")
        if self.T_world_object is not None and self.at is not None:
            raise StudioError("give the object's pose (T_world_object) or a spot on the table (at), not both")
        if self.human_xy is not None and len(self.human_xy) != 2:
            raise StudioError(f"the person's position is x y on the floor: two numbers, got {self.human_xy!r}")
        for v in (*(self.at or ()), *(self.human_xy or ()), *([] if self.human_facing_deg is None
                                                                 else [self.human_facing_deg])):
            if not math.isfinite(float(v)):
                raise StudioError("the object's spot and the person's position and facing must be finite numbers")

    @property
    def placed(self) -> bool:
        """True when the request says where the object lies (a pose or a spot on the table)."""
        return self.T_world_object is not None or self.at is not None

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON (lists for tuples); what a plan document records."""
        d = asdict(self)
        for k in ("T_world_object", "at", "human_xy", "zones"):
            if d[k] is not None:
                d[k] = [list(r) if isinstance(r, (tuple, list)) else r for r in d[k]]
        return d

    @staticmethod
    def from_dict(d: dict[str, Any]) -> PlanRequest:
        """A request from plain data (the REST API's job records, a plan document's ``request``,
        a batch task); unknown keys are refused with the valid ones."""
        known = set(PlanRequest.__dataclass_fields__)
        extra = sorted(set(d) - known)
        if extra:
            raise StudioError(f"unknown plan request keys {', '.join(extra)}; valid: {', '.join(sorted(known))}")
        if "object" not in d or not isinstance(d["object"], str):
            raise StudioError("a plan request names its object (a string)")
        T = d.get("T_world_object")
        return PlanRequest(
            object=d["object"], robot=d.get("robot"), scene=d.get("scene") or "default", mode=d.get("mode") or "auto",
            seed=int(d.get("seed") or 0),
            T_world_object=None if T is None else tuple(tuple(float(v) for v in r) for r in T),
            at=None if d.get("at") is None else tuple(float(v) for v in d["at"]),
            human_xy=None if d.get("human_xy") is None else (float(d["human_xy"][0]), float(d["human_xy"][1])),
            human_facing_deg=None if d.get("human_facing_deg") is None else float(d["human_facing_deg"]),
            zones=None if d.get("zones") is None else tuple(dict(z) for z in d["zones"]),
            config=dict(d.get("config") or {}))
