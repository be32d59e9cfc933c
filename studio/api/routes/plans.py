"""Plan jobs (``/plans``): submit, list, poll, export and import plan JSON documents, and the plan
JSON Schema. Planning runs in the worker pool (``studio.serving.jobs``); nothing here plans."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Body, Response

from ...planner.plan_json import PlanDoc
from ...robots import robot_names
from ...serving.jobs import JOB_STATUSES
from ...serving.store import DataStore
from ...world.scene import scene_names
from ..deps import JSON_BODY, JobsDep, StoreDep
from ..problems import ApiError, responses
from ..schemas import JobOut, PlanRequest, PlanSchema
from . import PREFIX, require_known

router = APIRouter(tags=["plans"])
RECORD = ("state", "created", "finished", "request", "status", "reason", "mode", "error", "timing", "stage")
PLAN_FILE: dict[int | str, dict[str, Any]] = {200: {"content": {"application/json": {}}, "description": "the plan JSON document"}}


def job_out(store: DataStore, rec: dict, with_plan: bool = False) -> JobOut:
    """A job record as the API shows it: links, and the plan when it is done and ``with_plan``."""
    jid = rec["id"]
    links = {"self": f"{PREFIX}/plans/{jid}"}
    plan = None
    if rec.get("state") == "done":
        links.update(export=f"{PREFIX}/plans/{jid}/export", report=f"/plans/{jid}")
        if with_plan:
            plan = PlanDoc.model_validate_json(store.plan_text(jid))
    keep = {k: rec.get(k) for k in RECORD}
    if plan is not None:
        keep.update(status=plan.status, reason=plan.reason, mode=plan.mode)
    if keep.get("status") not in JOB_STATUSES:  # (an imported document's own word is not a status)
        keep["status"] = None
    return JobOut(id=jid, links=links, plan=plan, **keep)


@router.post("/plans", status_code=202, dependencies=JSON_BODY,
             responses=responses(404, 413, 415, 422, 429, 500, 503))
def submit_plan(req: PlanRequest, response: Response, store: StoreDep, jobs: JobsDep) -> JobOut:
    """Queue a handover plan; poll ``GET /plans/{id}``. Past the queue bound: 429 with Retry-After."""
    if req.robot is not None:
        require_known("robot", req.robot, robot_names(store.workspace))
    require_known("scene", req.scene, scene_names(store.workspace))
    jid = jobs.submit(req.job_request())
    response.headers["Location"] = f"{PREFIX}/plans/{jid}"
    return job_out(store, store.read_job(jid))


@router.get("/plans", responses=responses(500))
def list_plans(store: StoreDep) -> list[JobOut]:
    """Every plan job, newest first (without the plan bodies)."""
    return [job_out(store, r) for r in store.jobs()]


@router.get("/plans/{plan_id}", responses=responses(404, 500))
def get_plan(plan_id: str, store: StoreDep) -> JobOut:
    """The job's state; when done, the plan (the plan JSON document) too."""
    return job_out(store, store.read_job(plan_id), with_plan=True)


@router.get("/plans/{plan_id}/export", response_model=PlanDoc, responses={**PLAN_FILE, **responses(404, 409, 422, 500)})
def export_plan(plan_id: str, store: StoreDep, timing: bool = False) -> Response:
    """The plan JSON as a download (what ``hstudio validate`` and ``POST /plans/import`` read): the
    same bytes for the same request and seed on any server. ``?timing=true`` adds how long each
    stage took (kept in the job record, not in the document)."""
    from ...planner.plan_json import with_timing

    rec = store.read_job(plan_id)
    if rec["state"] != "done":
        raise ApiError(409, f"plan {plan_id} is {rec['state']}: export works once it is done")
    text = store.plan_text(plan_id)
    if timing and rec.get("timing"):
        text = with_timing(text, rec["timing"])
    return Response(text, media_type="application/json",
                    headers={"Content-Disposition": f'attachment; filename="plan-{plan_id}.json"'})


@router.post("/plans/import", status_code=201, dependencies=JSON_BODY, responses=responses(413, 415, 422, 500))
def import_plan(doc: Annotated[dict[str, Any], Body(description="a plan JSON document (GET /schema/plan)")],
                store: StoreDep) -> JobOut:
    """Store a plan JSON made elsewhere so it can be replayed, reported and exported. It is
    validated against the schema (an unknown major version is refused) and judged by the referee
    of ``hstudio validate``: a plan that fails a check is refused (422) with the failed checks; a
    failed plan is stored with its status. Every refusal is a 422 that names the field or the check
    and what is valid: a robot, scene or object the document names that this studio does not have is
    the document's problem here, not a missing resource."""
    from ...errors import UnknownNameError
    from ...planner.plan_json import parse_plan

    parse_plan(doc)  # (each bad field named before the store reads the document)
    try:
        rec = store.import_plan(doc)
    except UnknownNameError as exc:
        raise ApiError(422, f"the plan names {exc.kind} {exc.name!r}, which this studio does not have: {exc}") from None
    return job_out(store, rec)


@router.get("/schema/plan", responses=responses(500))
def plan_schema() -> PlanSchema:
    """The plan JSON Schema (also in docs/plan.schema.json)."""
    return PlanSchema.model_validate(PlanDoc.model_json_schema())
