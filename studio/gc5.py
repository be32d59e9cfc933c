"""GC5 — the five grasp constraints as scored terms in [0, 1] with a per-term breakdown.

shape (parallelism, pad overlap, width margin, distance from the centre of mass), collision (free
rotations, table clearance, centred contacts), functionality (fingers off receiver/functional parts
and user zones; robot-preferred parts), safety (hazards away from the receiver, the receiver's site
never on a hazard, the robot hand behind it), manners (presented politely: not from below, palm on
the robot side, room for the receiver's hand, front uncovered, containers held from the side).
Violations of hard constraints make a grasp infeasible and carry a reason.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Literal, get_args

import numpy as np

from .config import PlannerConfig, Weights, load_planner_config, validate_model
from .errors import ConfigError, UnknownNameError
from .geometry import obb_overlap, point_obb_distance, unit
from .grasps.candidates import GraspCandidates
from .grasps.hand import box_geometry
from .grasps.sites import pad_radius
from .objects.model import ObjectModel, Part
from .world.human import HumanGraspSites, default_direction, human_grasp_sites

TERMS = ("shape", "collision", "functionality", "safety", "manners")
# why a hard constraint refuses a grasp, as a code beside the prose of ``ScoredGrasps.reasons``
RejectCode = Literal["over_payload", "fingers_on_receiver", "fingers_on_functional", "fingers_on_zone",
                     "receiver_site_on_hazard"]
REJECT_CODES: tuple[RejectCode, ...] = get_args(RejectCode)


@dataclass(frozen=True)
class ScoredGrasps:
    """GC5 scores of N candidates. terms (N, 5) in ``TERMS`` order; total (N,) weighted mean of the
    included terms; feasible (N,); reasons (N,) '' or why infeasible, for a person; codes (N,) ''
    or the ``RejectCode`` of that reason, and reject_parts (N,) the part or zone it names ('' when
    none); breakdown: sub-term -> (N,); order (N,) ranking (feasible first, by total); direction
    (3,), up (3,) presentation frame."""

    candidates: GraspCandidates
    terms: np.ndarray
    total: np.ndarray
    feasible: np.ndarray
    reasons: np.ndarray
    breakdown: dict
    weights: np.ndarray
    included: tuple[str, ...]
    human: HumanGraspSites
    direction: np.ndarray
    up: np.ndarray
    order: np.ndarray = field(default=None)
    codes: np.ndarray = field(default=None)
    reject_parts: np.ndarray = field(default=None)

    def __len__(self) -> int:
        return len(self.total)

    def term(self, name: str) -> np.ndarray:
        return self.terms[:, TERMS.index(name)]

    def reweighted(self, weights: Weights | dict | Sequence[float]) -> ScoredGrasps:
        """Same scores under new weights: new totals and ranking, nothing recomputed."""
        w = _weights_array(weights)
        total = _total(self.terms, w, self.included)
        return replace(self, weights=w, total=total, order=_rank(total, self.feasible))

    def refusing(self, mask: np.ndarray, why: str, code: RejectCode, part: str = "") -> ScoredGrasps:
        """The same scores with the grasps in ``mask`` (N,) infeasible too (reason ``why``, its
        ``code`` and ``part``, where they had none)."""
        new = mask & (self.reasons == "")
        reasons = np.where(new, why, self.reasons)
        feasible = reasons == ""
        return replace(self, reasons=reasons, feasible=feasible, order=_rank(self.total, feasible),
                       codes=np.where(new, code, self.codes), reject_parts=np.where(new, part, self.reject_parts))

    def top(self, n: int) -> np.ndarray:
        """Indices of the n best feasible grasps."""
        return self.order[: min(n, int(self.feasible.sum()))]


def _weights_array(weights) -> np.ndarray:
    if weights is None:
        return Weights().as_array()
    if isinstance(weights, Weights):
        return weights.as_array()
    if isinstance(weights, dict):
        return validate_model(Weights, weights, "GC5 weights", f"valid: {', '.join(TERMS)}").as_array()
    w = np.asarray(weights, float)
    if w.shape != (5,) or np.any(w < 0) or not np.all(np.isfinite(w)) or w.sum() <= 0:
        raise ConfigError(f"GC5 weights must be 5 finite non-negative numbers, not all 0, in the order "
                          f"{', '.join(TERMS)} (or a mapping of those names); got {w.tolist()}")
    return w


def _total(terms, w, included) -> np.ndarray:
    m = np.array([t in included for t in TERMS], float) * w
    return terms @ m / max(m.sum(), 1e-12)


def _rank(total, feasible) -> np.ndarray:
    return np.lexsort((-total, ~feasible))


def score_grasps(obj: ObjectModel, cands: GraspCandidates, *, direction=None, up=None,
                 zones: Sequence[Part] = (), weights=None, config: PlannerConfig | None = None,
                 exclude: Sequence[str] = ()) -> ScoredGrasps:
    """Score candidates with GC5.

    ``direction`` (3,): object → receiver in the object frame at presentation (default from the
    annotation); ``up`` (3,): the object's up at presentation (default ``obj.up``); ``zones``: user
    human-grasp zones; ``exclude``: terms left out of the total and of the hard constraints (H2G2's
    first hand ignores functionality and manners).
    """
    config = config or load_planner_config()
    bad = [t for t in exclude if t not in TERMS]
    if bad:
        raise UnknownNameError("GC5 term", ", ".join(bad), TERMS)
    w = _weights_array(weights if weights is not None else config.gc5.weights)
    d = unit(np.asarray(direction, float)) if direction is not None else default_direction(obj)
    u = unit(np.asarray(up, float)) if up is not None else obj.up
    N = len(cands)
    T = cands.Ts_object_tcp
    tcp, z = T[:, :3, 3], T[:, :3, 2]
    human = human_grasp_sites(obj, tcp, d, zones, config=config) if N else None
    ctx = _Ctx(obj, cands, config, d, u, tcp, z, human, list(zones))
    parts = [ctx.shape(), ctx.collision(), ctx.functionality(), ctx.safety(), ctx.manners()]
    terms = np.column_stack([p[0] for p in parts]) if N else np.zeros((0, 5))
    breakdown = {k: v for p in parts for k, v in p[1].items()}
    included = tuple(t for t in TERMS if t not in exclude)
    reasons, codes, names = (np.full(N, "", dtype=object) for _ in range(3))
    for name, (_, _, hard) in zip(TERMS, parts):
        if name not in included:
            continue
        for mask, code, part, why in hard:
            new = mask & (reasons == "")
            reasons, codes, names = np.where(new, why, reasons), np.where(new, code, codes), np.where(new, part, names)
    feasible = reasons == ""
    total = _total(terms, w, included)
    return ScoredGrasps(cands, terms, total, feasible, reasons, breakdown, w, included, human, d, u,
                        _rank(total, feasible), codes, names)


def contacts_on(obj: ObjectModel, cands: GraspCandidates,
                roles: Sequence[str]) -> tuple[np.ndarray, str, RejectCode, str]:
    """((N,) where a finger contact of a candidate lies inside a part of one of ``roles``, the reason
    naming the part most of them touch): the test the plan's referee makes of every grasp. H2G2's first
    hand, scored without the functionality term, may hold the receiver part that the presenting
    hand leaves free, but not touch a functional one."""
    hit, why, most, code, name = np.zeros(len(cands), bool), "", 0, "fingers_on_functional", ""
    for part in obj.parts_with_role(*roles):
        h = part.contains(cands.contacts[:, 0]) | part.contains(cands.contacts[:, 1])
        if h.sum() > most:  # the reason names the part most of them touch
            why, most, name = f"fingers on {part.role} part '{part.name}'", int(h.sum()), part.name
            code = "fingers_on_receiver" if part.role == "receiver" else "fingers_on_functional"
        hit |= h
    return hit, why, code, name


class _Ctx:
    """Shared inputs of the five terms; each method returns (score (N,), breakdown, hard list)."""

    def __init__(self, obj, cands, config, d, u, tcp, z, human, zones):
        self.obj, self.c, self.cfg, self.d, self.u = obj, cands, config, d, u
        self.tcp, self.z, self.human, self.zones = tcp, z, human, zones
        self.N = len(cands)
        g = cands.gripper
        centres, half = box_geometry(g, cands.widths)
        R = cands.Ts_object_tcp[:, :3, :3]
        self.finger_c = np.einsum("nij,nkj->nki", R, centres[:, :2]) + tcp[:, None]  # (N, 2, 3)
        self.finger_h = half[0]
        self.R = R

    @staticmethod
    def _mean(sub: dict) -> np.ndarray:
        return np.mean(np.column_stack(list(sub.values())), axis=1)

    def shape(self):
        c, g, gc = self.c, self.c.gripper, self.cfg.grasps
        r = pad_radius(g)
        span = g.max_opening - g.min_opening
        diag = float(np.linalg.norm(self.obj.mesh.extents))
        sub = {
            "shape.parallel": np.clip(1 - c.parallel_err / np.radians(gc.antipodal_tol_deg), 0, 1),
            "shape.overlap": np.clip(c.overlap / (np.pi * r * r), 0, 1),
            "shape.width_margin": np.clip(np.minimum(c.widths - g.min_opening, g.max_opening - c.widths)
                                          / (0.25 * span), 0, 1),
            "shape.com": 1 - np.clip(np.linalg.norm(self.tcp - self.obj.center_of_mass, axis=1)
                                     / (0.5 * diag), 0, 1),
        }
        heavy = np.full(self.N, self.obj.mass > g.payload)
        hard = [(heavy, "over_payload", "",
                 f"object mass {self.obj.mass:.2f} kg is over the gripper payload {g.payload:.2f} kg")]
        return self._mean(sub), sub, hard

    def collision(self):
        c, gc = self.c, self.cfg.grasps
        sub = {"collision.free_rotations": c.free_fraction,
               "collision.centred_contact": 1 - np.clip(c.backoff / max(gc.max_backoff, 1e-9), 0, 1)}
        if c.support_plane is not None:
            n, h0 = c.support_plane
            heights = self.finger_c @ n - h0  # finger centres above the table
            lowest = heights.min(axis=1) - np.abs(self.R.transpose(0, 2, 1) @ n) @ self.finger_h
            sub["collision.table_clearance"] = np.clip(lowest / self.cfg.gc5.clearance_scale, 0, 1)
        return self._mean(sub), sub, []

    def fingers_on(self, part) -> np.ndarray:
        """(N,) a finger box overlaps ``part`` grown by ``gc5.part_margin``."""
        margin = self.cfg.gc5.part_margin
        hit = np.zeros(self.N, bool)
        for f in range(2):
            hit |= obb_overlap(self.finger_c[:, f], self.R, np.tile(self.finger_h, (self.N, 1)),
                               part.center, part.R, part.size / 2 + margin)
        return hit

    def _regions(self, roles):
        regions = [(p, p.role) for p in self.obj.parts if p.role in roles]
        return regions + [(z, "zone") for z in self.zones]

    def functionality(self):
        margin = self.cfg.gc5.part_margin
        hard, clear = [], []
        for part, role in self._regions(("receiver", "functional")):
            hit = self.fingers_on(part)
            label = "human zone" if role == "zone" else f"{role} part"
            code = "fingers_on_zone" if role == "zone" else f"fingers_on_{role}"
            hard.append((hit, code, part.name, f"fingers on {label} '{part.name}'"))
            dist = np.min([point_obb_distance(self.c.contacts[:, k], part.center, part.R, part.size / 2)
                           for k in range(2)], axis=0)
            clear.append(dist)
        sub = {}
        if clear:
            sub["functionality.clearance"] = np.clip(np.min(clear, axis=0) / self.cfg.gc5.clearance_scale, 0, 1)
        robot = self.obj.parts_with_role("robot")
        if robot:
            on = np.zeros(self.N, bool)
            for p in robot:
                on |= p.contains(self.c.contacts[:, 0], margin) | p.contains(self.c.contacts[:, 1], margin)
            sub["functionality.robot_part"] = np.where(on, 1.0, 0.5)
        if not sub:
            sub["functionality.no_parts"] = np.ones(self.N)
        return self._mean(sub), sub, hard

    def safety(self):
        com, d = self.obj.center_of_mass, self.d
        haz = self.obj.parts_with_role("hazard")
        C = self.human.C if self.N else np.zeros((0, 3))
        sub, hard = {}, []
        if haz:
            away = np.mean([(1 - unit(p.center - com) @ d) / 2 for p in haz])
            sub["safety.hazard_away"] = np.full(self.N, away)
            dist = np.min([point_obb_distance(C, p.center, p.R, p.size / 2) for p in haz], axis=0)
            sub["safety.receiver_site_clear"] = np.clip(dist / self.cfg.gc5.clearance_scale, 0, 1)
            for p in haz:
                hard.append((p.contains(C, self.cfg.gc5.part_margin), "receiver_site_on_hazard", p.name,
                             f"receiver's grasp site C on hazard part '{p.name}'"))
        extent = float(np.ptp(self.obj.mesh.vertices @ d)) or 1.0
        sub["safety.hand_behind"] = np.clip(0.5 + np.einsum("ij,j->i", C - self.tcp, d) / extent, 0, 1)
        return self._mean(sub), sub, hard

    def manners(self):
        z, u, d = self.z, self.u, self.d
        C = self.human.C if self.N else np.zeros((0, 3))
        room = np.linalg.norm(C - self.tcp, axis=1) / self.cfg.gc5.hand_room  # [1] of the room a hand needs
        sub = {"manners.not_from_below": 1 - np.clip(z @ u, 0, 1),
               "manners.palm_on_robot_side": (1 + z @ d) / 2,
               "manners.room_for_hand": np.clip(room, 0, 1)}
        if self.obj.face_receiver == "front":
            on_front = np.clip(np.einsum("nkj,j->nk", self.c.normals, self.obj.front), 0, 1).max(axis=1)
            sub["manners.front_uncovered"] = 1 - on_front
        if self.obj.keep_upright:
            sub["manners.side_hold"] = 1 - np.abs(z @ u)
        return self._mean(sub), sub, []
