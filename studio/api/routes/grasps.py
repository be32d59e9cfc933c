"""``POST /grasps``: an object's grasp candidates for a gripper, ranked by GC5."""

from __future__ import annotations

from fastapi import APIRouter

from ...budget import Budget
from ...config import load_gripper
from ...errors import StudioError
from ...gc5 import score_grasps
from ...grasps import compute_grasps
from ...grasps.document import grasps_document
from ...serving.uploads import NAME_RE
from ..deps import JSON_BODY, ConfigDep, SettingsDep, StoppingDep, StoreDep
from ..documents import GraspsOut
from ..problems import responses
from ..schemas import GraspRequest

router = APIRouter(tags=["grasps"])


def _safe_name(name: str, what: str) -> str:
    if not NAME_RE.fullmatch(name or ""):
        raise StudioError(f"invalid {what} name {str(name)[:64]!r}: use a-z, 0-9, '_' or '-'")
    return name


@router.post("/grasps", dependencies=JSON_BODY, responses=responses(404, 413, 415, 422, 500, 503))
def grasps(req: GraspRequest, store: StoreDep, config: ConfigDep, settings: SettingsDep,
           stopping: StoppingDep) -> GraspsOut:
    """Grasp candidates of an object for a gripper, ranked by GC5 (five scores each, the
    weighted total, feasibility and reason), with the funnel of the site search. The search has a
    budget (``grasps.time_limit``; 503 with Retry-After past it, or when the server stops) and
    limits known before it allocates (422 naming ``grasps.max_facet_pairs`` / ``max_raw_sites``).
    Searches on different objects run at once; on one object, one after the other."""
    obj = store.load(req.object)
    gripper = load_gripper(_safe_name(req.gripper or config.default_gripper, "gripper"), store.workspace)
    zones = store.zones(req.object) if req.human_zones is None else [z.zone() for z in req.human_zones]
    budget = Budget.of(config.grasps, stop=stopping)
    cands = compute_grasps(obj, gripper, config=config, support=None if req.mid_air else "rest", budget=budget)
    with budget.holding(obj.lock, f"the grasp search running on {obj.name!r}"):  # (GC5's caches)
        scored = score_grasps(obj, cands, zones=[z.as_part() for z in zones], config=config,
                              weights=req.weights.model_dump() if req.weights else None)
    top = min(req.top or settings.max_grasp_rows, settings.max_grasp_rows)
    return GraspsOut(**grasps_document(obj, scored, top=top, include_infeasible=req.include_infeasible))
