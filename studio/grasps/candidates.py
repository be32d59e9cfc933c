"""``compute_grasps``: from an object and a parallel gripper to collision-free grasp candidates.

Pipeline (each stage recorded in the funnel): planar facets → antipodal facet pairs with overlap
→ ray-cast pairs on curved parts → merged sites → pad contact re-measured along the closing axis →
hand rotations → support plane → object collision (samples, then exact BVH where ambiguous).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from types import SimpleNamespace

import numpy as np

from ..budget import Budget
from ..config import GripperSpec, PlannerConfig, load_gripper, load_planner_config
from ..geometry import make_T
from ..objects.model import ObjectModel, load_object
from .funnel import Funnel
from .hand import box_geometry, exact_check, hand_rotations, object_check, openings, support_check
from .sites import Sites, facet_pair_sites, measure_pads, merge_sites, ray_pair_sites, select_sites, site_regions

REJECT_REASONS = ("support plane", "object collision", "not evaluated (cap)")


@dataclass(frozen=True)
class GraspCandidates:
    """N collision-free grasps of one object, in the object frame.

    Ts_object_tcp (N, 4, 4); widths (N,) [m]; contacts (N, 2, 3) and normals (N, 2, 3) (outward);
    facet_ids (N, 2) (-1 for ray-cast sites); site_ids (N,); angles (N,) [rad] about the closing axis;
    backoff (N,) [m]; overlap (N,) [m^2]; parallel_err (N,) [rad]; free_fraction (N,) share of the
    site's rotations that are collision-free; openings (N,) pre-grasp opening [m].
    ``rejected``: poses that died at the rotation stage — Ts (M, 4, 4), site_ids (M,), reasons (M,)
    indexing ``REJECT_REASONS``. ``support_plane``: (normal (3,), offset) or None.
    """

    object_name: str
    gripper: GripperSpec
    Ts_object_tcp: np.ndarray
    widths: np.ndarray
    contacts: np.ndarray
    normals: np.ndarray
    facet_ids: np.ndarray
    site_ids: np.ndarray
    angles: np.ndarray
    backoff: np.ndarray
    overlap: np.ndarray
    parallel_err: np.ndarray
    free_fraction: np.ndarray
    openings: np.ndarray
    sites: Sites
    funnel: Funnel
    rejected_Ts: np.ndarray
    rejected_site_ids: np.ndarray
    rejected_reasons: np.ndarray
    support_plane: tuple | None
    timing: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.widths)


def support_plane_at_rest(obj: ObjectModel, T_world_object: np.ndarray | None = None,
                          table_z: float | None = None) -> tuple[np.ndarray, float]:
    """The table plane in the object frame as (normal n (3,), offset h0): free space is n·x >= h0.

    Defaults: the object as placed by ``T_world_object`` (identity) resting on a table at its
    lowest point.
    """
    T = np.eye(4) if T_world_object is None else np.asarray(T_world_object, float)
    n = T[:3, :3].T @ np.array([0.0, 0, 1])
    heights = obj.mesh.vertices @ n
    if table_z is None:
        return n, float(heights.min())
    return n, float(table_z - T[2, 3])


SUPPORT_CHUNK = 8192  # [sites] tested at a time against the support (~70 MB of rotations and corners)


def site_clears_support(s: dict, g: GripperSpec, plane, cfg, budget: Budget | None = None) -> np.ndarray:
    """Per raw site (bool (S,)): does any hand rotation (with back-off) clear the support plane?

    The analytic support test of the rotation stage, run before the site cap so that the cap
    keeps sites the hand can reach on a table (on a flat tool, the ones closing across its width).
    SUPPORT_CHUNK sites at a time (each site's answer is its own).
    """
    S = len(s["w"])
    if plane is None or S == 0:
        return np.ones(S, bool)
    out = np.zeros(S, bool)
    for a in range(0, S, SUPPORT_CHUNK):
        sl = slice(a, a + SUPPORT_CHUNK)
        probe = SimpleNamespace(axes=s["y"][sl], centres=s["c"][sl], widths=s["w"][sl])
        R, _ = hand_rotations(probe, cfg.rotation_step_deg, -np.asarray(plane[0], float))
        centres, half = box_geometry(g, openings(probe, g))
        ok, _ = support_check(R, probe, centres, half, plane, cfg)
        out[sl] = ok.any(axis=1)
        if budget is not None:
            budget.check("site support")
    return out


def compute_grasps(obj, gripper: GripperSpec | str | None = None, *, config: PlannerConfig | None = None,
                   support: tuple[np.ndarray, float] | str | None = "rest", seed: int = 0,
                   budget: Budget | None = None) -> GraspCandidates:
    """Grasp candidates of ``obj`` (name, path or ObjectModel) for a parallel gripper.

    ``support``: "rest" (the table under the object as modelled), None (mid-air, no table) or an
    explicit plane (normal, offset) in the object frame. ``budget``: the time it may take and the
    stop signal it watches (default ``Budget.of(config.grasps)``); past it ``OutOfTime`` or
    ``Stopping``, and ``TooCostly`` for a mesh whose pairs or sites are over their limits. One search
    runs on an object at a time (its lock, waited for within the budget).
    """
    t_start = time.perf_counter()
    config = config or load_planner_config()
    obj = load_object(obj, config=config)
    g = load_gripper(gripper or config.default_gripper) if not isinstance(gripper, GripperSpec) else gripper
    budget = budget or Budget.of(config.grasps)
    with budget.holding(obj.lock, f"the grasp search running on {obj.name!r}"):
        return _compute(obj, g, config, support, seed, budget, t_start)


def _compute(obj: ObjectModel, g: GripperSpec, config: PlannerConfig, support, seed: int, budget: Budget,
             t_start: float) -> GraspCandidates:
    cfg = config.grasps
    plane = support_plane_at_rest(obj) if support == "rest" else support
    timing = {}
    funnel = Funnel()
    t = time.perf_counter()
    raw_f, funnel, face_facet, paired = facet_pair_sites(obj, g, cfg, funnel, budget)
    raw_r, funnel = ray_pair_sites(obj, g, cfg, funnel, face_facet, paired, plane, budget,
                                   sum(len(r["w"]) for r in raw_f))
    timing["sites"] = time.perf_counter() - t
    t = time.perf_counter()
    merged, n_raw = merge_sites(raw_f + raw_r, cfg)
    n_merged = len(merged["w"])
    funnel = funnel.add("site merge", "sites", n_raw, n_merged, near_duplicates=n_raw - n_merged)
    budget.check("site merge")
    clear = site_clears_support(merged, g, plane, cfg, budget)
    merged = select_sites(merged, clear, cfg.max_sites, seed, site_regions(obj, merged))
    funnel = funnel.add("site support", "sites", n_merged, len(merged["w"]),
                        no_rotation_clears_the_support=int((~clear).sum()),
                        over_max_sites=int(clear.sum()) - len(merged["w"]))
    sites, funnel = measure_pads(obj, g, cfg, merged, funnel, budget)
    timing["pads"] = time.perf_counter() - t
    t = time.perf_counter()
    R, angles = hand_rotations(sites, cfg.rotation_step_deg, None if plane is None else -np.asarray(plane[0], float))
    S, K = R.shape[:2]
    opening = openings(sites, g)
    centres, half = box_geometry(g, opening)
    sup_ok, backoff = support_check(R, sites, centres, half, plane, cfg)
    hit, near = object_check(obj, R, sites, opening, g, backoff, sup_ok, cfg)
    budget.check("hand rotations")
    tcp = sites.centres[:, None, :] - backoff[..., None] * R[..., :, 2]
    free = sup_ok & ~hit
    timing["hand"] = time.perf_counter() - t
    t = time.perf_counter()
    # cap: round-robin over sites so that every site is represented
    ss, kk = np.nonzero(free)  # row-major: ss is sorted
    rank = np.arange(len(ss)) - np.searchsorted(ss, ss)  # position of each pose within its site
    order = np.lexsort((ss, rank))[: cfg.max_candidates]
    capped = np.zeros((S, K), bool)
    capped[ss, kk] = True
    chosen = np.zeros((S, K), bool)
    chosen[ss[order], kk[order]] = True
    capped &= ~chosen
    exact_hit = np.zeros((S, K), bool)
    if cfg.exact_collision_check:
        amb = chosen & near
        ai, ak = np.nonzero(amb)
        if len(ai):
            Ts_amb = make_T(R[ai, ak], tcp[ai, ak])
            exact_hit[ai, ak] = exact_check(obj, Ts_amb, opening[ai], g, budget)
    final = chosen & ~exact_hit
    timing["exact"] = time.perf_counter() - t
    funnel = funnel.add("hand rotations", "poses", S * K, int(free.sum() - (exact_hit.sum())),
                        support_plane=int((~sup_ok).sum()), object_collision=int(hit.sum() + exact_hit.sum()))
    funnel = funnel.add("candidate cap", "poses", int(free.sum() - exact_hit.sum()), int(final.sum()),
                        over_max_candidates=int(capped.sum()))
    fs, fk = np.nonzero(final)
    free_frac = free.mean(axis=1)
    rej = ~final
    rs, rk = np.nonzero(rej)
    reasons = np.where(~sup_ok[rs, rk], 0, np.where(hit[rs, rk] | exact_hit[rs, rk], 1, 2))
    timing["total"] = time.perf_counter() - t_start
    return GraspCandidates(
        object_name=obj.name, gripper=g, Ts_object_tcp=make_T(R[fs, fk], tcp[fs, fk]),
        widths=sites.widths[fs], contacts=sites.contacts[fs], normals=sites.normals[fs],
        facet_ids=sites.facet_ids[fs], site_ids=fs, angles=angles[fk], backoff=backoff[fs, fk],
        overlap=sites.overlap[fs], parallel_err=sites.parallel_err[fs], free_fraction=free_frac[fs],
        openings=opening[fs], sites=sites, funnel=funnel, rejected_Ts=make_T(R[rs, rk], tcp[rs, rk]),
        rejected_site_ids=rs, rejected_reasons=reasons, support_plane=plane, timing=timing)
