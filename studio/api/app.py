"""The REST API: a thin shell over the planner core (objects, grasps, plan jobs, export/import).

``create_app(settings)`` builds the FastAPI app; ``hstudio api`` serves it with uvicorn on
127.0.0.1. Every route translates between JSON and the core's functions; nothing here plans.
Errors are RFC 9457 problem+json (``problems.py``). See docs/api.md.
"""

from __future__ import annotations

import json
import threading
from contextlib import asynccontextmanager
from typing import Annotated, Literal, Optional

from fastapi import Body, Depends, FastAPI, File, Form, Request, Response, UploadFile
from fastapi.middleware.cors import CORSMiddleware
from fastapi.responses import FileResponse
from pydantic import BaseModel, ConfigDict, Field

from .. import __version__
from ..errors import StudioError
from ..store import NAME_RE, UPLOAD_SUFFIXES, DataStore, Zone
from .problems import PROBLEM, ApiError, BodyLimit, install, responses
from .settings import Settings

PREFIX = "/api/v1"
Finite = Annotated[float, Field(allow_inf_nan=False)]
Vec3 = Annotated[list[Finite], Field(min_length=3, max_length=3)]
Name = Annotated[str, Field(min_length=1, max_length=64, pattern=NAME_RE.pattern)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)


class ZoneIn(_Strict):
    """A human grasp zone in the object frame [m]: a box (size) or a sphere (radius)."""

    name: Annotated[str, Field(min_length=1, max_length=64)]
    shape: Literal["box", "sphere"] = "box"
    center: Vec3
    size: Optional[Annotated[list[Annotated[float, Field(gt=0, le=10, allow_inf_nan=False)]],
                             Field(min_length=3, max_length=3)]] = None
    radius: Optional[Annotated[float, Field(gt=0, le=10, allow_inf_nan=False)]] = None
    rpy: Vec3 = [0.0, 0.0, 0.0]

    def zone(self) -> Zone:
        return Zone.from_dict(self.model_dump(exclude_none=True))


class ZonesIn(_Strict):
    zones: Annotated[list[ZoneIn], Field(max_length=64)]


class Weights(_Strict):
    shape: Annotated[float, Field(ge=0, le=1000, allow_inf_nan=False)] = 1.0
    collision: Annotated[float, Field(ge=0, le=1000, allow_inf_nan=False)] = 1.0
    functionality: Annotated[float, Field(ge=0, le=1000, allow_inf_nan=False)] = 1.0
    safety: Annotated[float, Field(ge=0, le=1000, allow_inf_nan=False)] = 1.0
    manners: Annotated[float, Field(ge=0, le=1000, allow_inf_nan=False)] = 1.0


class GraspRequest(_Strict):
    object: Annotated[str, Field(min_length=1, max_length=64)]
    gripper: Optional[Annotated[str, Field(min_length=1, max_length=64)]] = None
    weights: Optional[Weights] = None
    mid_air: bool = False
    top: Optional[Annotated[int, Field(ge=1, le=100_000)]] = None
    include_infeasible: bool = True
    human_zones: Optional[Annotated[list[ZoneIn], Field(max_length=64)]] = None


class HumanPose(_Strict):
    xy: Optional[Annotated[list[Annotated[float, Field(ge=-20, le=20, allow_inf_nan=False)]],
                           Field(min_length=2, max_length=2)]] = None
    facing_deg: Optional[Annotated[float, Field(ge=-360, le=360, allow_inf_nan=False)]] = None


class PlanRequest(_Strict):
    object: Annotated[str, Field(min_length=1, max_length=64)]
    robot: Optional[Annotated[str, Field(min_length=1, max_length=64)]] = None
    scene: Annotated[str, Field(min_length=1, max_length=64)] = "default"
    mode: Literal["auto", "direct", "h2g2"] = "auto"
    human_zones: Optional[Annotated[list[ZoneIn], Field(max_length=64)]] = None
    seed: Annotated[int, Field(ge=0, le=2**31 - 1)] = 0
    T_world_object: Optional[Annotated[list[Annotated[list[Finite], Field(min_length=4, max_length=4)]],
                                       Field(min_length=4, max_length=4)]] = Field(
        None, description="where the object is (4x4, metres); default: its scene pose or the default spot")
    human: Optional[HumanPose] = Field(None, description="move the receiver (default: the scene's)")


class Health(BaseModel):
    status: str
    version: str
    jobs_pending: int
    workers: int


class ObjectSummary(BaseModel):
    name: str
    source: Literal["library", "upload"]


class JobOut(BaseModel):
    id: str
    state: Literal["queued", "running", "done", "error"]
    created: Optional[float] = None
    finished: Optional[float] = None
    request: Optional[dict] = None
    status: Optional[str] = None
    reason: Optional[str] = None
    mode: Optional[str] = None
    error: Optional[str] = None
    links: dict[str, str] = {}
    plan: Optional[dict] = None


def create_app(settings: Settings | None = None) -> FastAPI:
    """The API app. Its store and its worker pool start with the app's lifespan."""
    from ..config import load_planner_config
    from ..jobs import PlanJobs

    settings = settings or Settings()
    config = load_planner_config()
    config = config.model_copy(update={"limits": config.limits.model_copy(update={
        "max_faces": settings.max_faces, "max_file_bytes": settings.max_body_bytes})})
    state: dict = {"store": DataStore(settings.data_dir, config)}
    grasp_lock = threading.Lock()  # object caches (BVHs, samples) are built by one thread at a time
    jobs_lock = threading.Lock()

    def jobs() -> PlanJobs:
        """The worker pool, started on first use (it also resumes the jobs a previous run left)."""
        with jobs_lock:
            if "jobs" not in state:
                state["jobs"] = app.state.jobs = PlanJobs(state["store"], settings.workers, settings.queue_size)
            return state["jobs"]

    @asynccontextmanager
    async def lifespan(app: FastAPI):
        jobs()  # unfinished jobs of an earlier run start again now, not on the first request
        yield
        with jobs_lock:
            if "jobs" in state:
                state.pop("jobs").shutdown()

    app = FastAPI(title="Handover Studio API", version=__version__, lifespan=lifespan, docs_url=None,
                  description="Grasp sites with GC5 scores, and direct or H2G2 robot-to-human handover plans. "
                              "Errors are RFC 9457 problem+json. See docs/api.md.")
    install(app)
    if settings.cors_origins:
        app.add_middleware(CORSMiddleware, allow_origins=settings.cors_origins, allow_methods=["*"], allow_headers=["*"])
    app.add_middleware(BodyLimit, limit=settings.max_body_bytes)
    app.state.settings, app.state.store, app.state.jobs_factory = settings, state["store"], jobs

    def store() -> DataStore:
        return state["store"]

    def json_body(request: Request):
        ct = request.headers.get("content-type", "").split(";")[0].strip().lower()
        if ct != "application/json":
            raise ApiError(415, f"send the body as application/json (got {ct[:60] or 'no content type'!r})")

    def multipart(request: Request):
        ct = request.headers.get("content-type", "").split(";")[0].strip().lower()
        if ct != "multipart/form-data":
            raise ApiError(415, f"upload as multipart/form-data with a 'mesh' file (got {ct[:60] or 'no content type'!r})")

    # ---- health ---------------------------------------------------------------------------------
    @app.get(f"{PREFIX}/health", response_model=Health, tags=["health"], responses=responses(500))
    async def health():
        """Liveness: answers at once even while plans run (they run in worker processes)."""
        j = state.get("jobs")  # never starts the pool: health stays instant
        return Health(status="ok", version=__version__, jobs_pending=j.pending() if j else 0,
                      workers=settings.workers)

    # ---- objects --------------------------------------------------------------------------------
    @app.get(f"{PREFIX}/objects", response_model=list[ObjectSummary], tags=["objects"], responses=responses(500))
    def list_objects_():
        """The library objects, then the uploads."""
        from ..objects import list_objects

        lib = list_objects()
        return [ObjectSummary(name=n, source="library") for n in lib] + \
               [ObjectSummary(name=n, source="upload") for n in store().uploaded_names()]

    @app.get(f"{PREFIX}/objects/{{name}}", tags=["objects"], responses=responses(404, 422, 500))
    def get_object(name: str) -> dict:
        """The object's annotation (object.yaml as JSON), mesh statistics and its human zones."""
        from ..report import object_document

        obj = store().load(name)
        return {**object_document(obj), "source": "upload" if store().is_uploaded(name) else "library",
                "zones": [z.to_dict() for z in store().zones(name)],
                "links": {"mesh": f"{PREFIX}/objects/{name}/mesh", "zones": f"{PREFIX}/objects/{name}/zones"}}

    @app.get(f"{PREFIX}/objects/{{name}}/mesh", tags=["objects"], response_class=FileResponse,
             responses={200: {"content": {"application/octet-stream": {}}, "description": "the mesh file"},
                        **responses(404, 422, 500)})
    def get_mesh(name: str):
        """Download the object's mesh file, as stored."""
        p = store().mesh_path(name)
        return FileResponse(p, media_type="application/octet-stream", filename=f"{name}{p.suffix}")

    @app.post(f"{PREFIX}/objects", status_code=201, tags=["objects"], dependencies=[Depends(multipart)],
              responses=responses(409, 413, 415, 422, 500))
    def upload_object(mesh: Annotated[UploadFile, File(description=f"mesh file: {', '.join(UPLOAD_SUFFIXES)}")],
                      annotation: Annotated[Optional[UploadFile], File(description="optional object.yaml")] = None,
                      name: Annotated[Optional[str], Form(max_length=64)] = None,
                      units: Annotated[Literal["m", "cm", "mm"], Form()] = "m") -> dict:
        """Upload a mesh (and optionally its object.yaml). It is parsed from bytes with no file
        resolver, validated (finite vertices, face indices in range, under the face cap, not an
        archive bomb) and kept in the data folder. The mesh's name in object.yaml is replaced by the
        stored file's."""
        from ..report import object_document

        suffix = (mesh.filename or "").rsplit(".", 1)[-1].lower() if "." in (mesh.filename or "") else ""
        if suffix not in UPLOAD_SUFFIXES:
            raise ApiError(415, f"unsupported mesh file {str(mesh.filename)[:80]!r}; valid suffixes: "
                                f"{', '.join(UPLOAD_SUFFIXES)}")
        data = mesh.file.read()
        text = None
        if annotation is not None:
            raw = annotation.file.read()
            try:
                text = raw.decode("utf-8")
            except UnicodeDecodeError:
                raise ApiError(422, "object.yaml must be UTF-8 text") from None
        obj = store().upload_object(data, mesh.filename, text, name=name, units=units)
        return {**object_document(obj), "source": "upload", "zones": [],
                "links": {"self": f"{PREFIX}/objects/{obj.name}", "mesh": f"{PREFIX}/objects/{obj.name}/mesh"}}

    @app.delete(f"{PREFIX}/objects/{{name}}", status_code=204, tags=["objects"], responses=responses(404, 409, 500))
    def delete_object(name: str):
        """Delete an uploaded object (library objects cannot be deleted)."""
        store().delete_object(name)
        return Response(status_code=204)

    @app.get(f"{PREFIX}/objects/{{name}}/zones", tags=["objects"], responses=responses(404, 500))
    def get_zones(name: str) -> dict:
        return {"object": name, "zones": [z.to_dict() for z in store().zones(name)]}

    @app.put(f"{PREFIX}/objects/{{name}}/zones", tags=["objects"], dependencies=[Depends(json_body)],
             responses=responses(404, 413, 415, 422, 500))
    def put_zones(name: str, body: ZonesIn) -> dict:
        """Replace the object's human grasp zones (object frame, metres). Plans and grasp scores
        use them when a request names none."""
        zones = store().set_zones(name, [z.zone() for z in body.zones])
        return {"object": name, "zones": [z.to_dict() for z in zones]}

    # ---- robots and scenes ----------------------------------------------------------------------
    @app.get(f"{PREFIX}/robots", tags=["robots"], responses=responses(500))
    def list_robots() -> list[str]:
        from ..robots import robot_names

        return robot_names()

    @app.get(f"{PREFIX}/robots/{{name}}", tags=["robots"], responses=responses(404, 422, 500))
    def get_robot(name: str) -> dict:
        """Arms, joints, limits, home pose, TCP and gripper of a robot."""
        from ..report import robot_document
        from ..robots import load_robot

        return robot_document(load_robot(name))

    @app.get(f"{PREFIX}/scenes", tags=["scenes"], responses=responses(500))
    def list_scenes() -> list[str]:
        from ..scene import scene_names

        return scene_names()

    @app.get(f"{PREFIX}/scenes/{{name}}", tags=["scenes"], responses=responses(404, 422, 500))
    def get_scene(name: str) -> dict:
        """Table, obstacles, objects and the receiver of a scene."""
        from ..report import scene_document
        from ..scene import load_scene, scene_names

        if name not in scene_names():
            from ..errors import UnknownNameError

            raise UnknownNameError("scene", name[:64], scene_names())
        return scene_document(load_scene(name))

    # ---- grasps ---------------------------------------------------------------------------------
    @app.post(f"{PREFIX}/grasps", tags=["grasps"], dependencies=[Depends(json_body)],
              responses=responses(404, 413, 415, 422, 500))
    def grasps(req: GraspRequest) -> dict:
        """Grasp candidates of an object for a gripper, ranked by GC5 (five scores each, the
        weighted total, feasibility and reason), with the funnel of the site search."""
        from ..config import load_gripper
        from ..gc5 import score_grasps
        from ..grasps import compute_grasps
        from ..report import grasps_document

        obj = store().load(req.object)
        gripper = load_gripper(_safe_name(req.gripper or config.default_gripper, "gripper"))
        zones = store().zones(req.object) if req.human_zones is None else [z.zone() for z in req.human_zones]
        with grasp_lock:
            cands = compute_grasps(obj, gripper, config=config, support=None if req.mid_air else "rest")
            scored = score_grasps(obj, cands, zones=[z.as_part() for z in zones], config=config,
                                  weights=req.weights.model_dump() if req.weights else None)
        top = min(req.top or settings.max_grasp_rows, settings.max_grasp_rows)
        return grasps_document(obj, scored, top=top, include_infeasible=req.include_infeasible)

    # ---- plans ----------------------------------------------------------------------------------
    def job_out(rec: dict, with_plan: bool) -> JobOut:
        jid = rec["id"]
        links = {"self": f"{PREFIX}/plans/{jid}"}
        plan = None
        if rec.get("state") == "done":
            links["export"] = f"{PREFIX}/plans/{jid}/export"
            links["report"] = f"/plans/{jid}"
            if with_plan:
                plan = json.loads(store().plan_text(jid))
        keep = {k: rec.get(k) for k in ("state", "created", "finished", "request", "status", "reason", "mode", "error")}
        if plan is not None:
            keep.update(status=plan["status"], reason=plan["reason"], mode=plan["mode"])
        return JobOut(id=jid, links=links, plan=plan, **keep)

    @app.post(f"{PREFIX}/plans", status_code=202, response_model=JobOut, tags=["plans"],
              dependencies=[Depends(json_body)], responses=responses(404, 413, 415, 422, 429, 500, 503))
    def submit_plan(req: PlanRequest, response: Response):
        """Queue a handover plan; poll ``GET /plans/{id}``. Past the queue bound: 429 with Retry-After."""
        from ..robots import robot_names
        from ..scene import scene_names

        if req.robot is not None and req.robot not in robot_names():
            from ..errors import UnknownNameError

            raise UnknownNameError("robot", req.robot, robot_names())
        if req.scene not in scene_names():
            from ..errors import UnknownNameError

            raise UnknownNameError("scene", req.scene, scene_names())
        body = req.model_dump()
        if req.human_zones is not None:
            body["human_zones"] = [z.zone().to_dict() for z in req.human_zones]
        jid = jobs().submit(body)
        response.headers["Location"] = f"{PREFIX}/plans/{jid}"
        return job_out(store().read_job(jid), False)

    @app.get(f"{PREFIX}/plans", response_model=list[JobOut], tags=["plans"], responses=responses(500))
    def list_plans():
        """Every plan job, newest first (without the plan bodies)."""
        return [job_out(r, False) for r in store().jobs()]

    @app.get(f"{PREFIX}/plans/{{plan_id}}", response_model=JobOut, tags=["plans"], responses=responses(404, 500))
    def get_plan(plan_id: str):
        """The job's state; when done, the plan (the plan JSON document) too."""
        return job_out(store().read_job(plan_id), True)

    @app.get(f"{PREFIX}/plans/{{plan_id}}/export", tags=["plans"],
             responses={200: {"content": {"application/json": {}}, "description": "the plan JSON document"},
                        **responses(404, 409, 500)})
    def export_plan(plan_id: str):
        """The plan JSON as a download (what ``hstudio validate`` and ``POST /plans/import`` read)."""
        rec = store().read_job(plan_id)
        if rec["state"] != "done":
            raise ApiError(409, f"plan {plan_id} is {rec['state']}: export works once it is done")
        return Response(store().plan_text(plan_id), media_type="application/json",
                        headers={"Content-Disposition": f'attachment; filename="plan-{plan_id}.json"'})

    @app.post(f"{PREFIX}/plans/import", status_code=201, response_model=JobOut, tags=["plans"],
              dependencies=[Depends(json_body)], responses=responses(413, 415, 422, 500))
    def import_plan(doc: Annotated[dict, Body(description="a plan JSON document (GET /schema/plan)")]):
        """Store a plan JSON made elsewhere (validated against the schema; an unknown major
        version is refused) so it can be replayed, reported and exported."""
        import time
        import uuid

        from ..planner.plan_json import SCHEMA_VERSION, load_plan, validate_plan

        ver = doc.get("schema_version")
        if not isinstance(ver, str):
            raise ApiError(422, f"the document has no schema_version; this studio reads {SCHEMA_VERSION}")
        if ver.split(".")[0] != SCHEMA_VERSION.split(".")[0]:
            raise ApiError(422, f"plan schema version {ver[:20]!r} is not supported: this studio reads major version "
                                f"{SCHEMA_VERSION.split('.')[0]} (schema {SCHEMA_VERSION}); export the plan again "
                                "with a matching studio")
        text = json.dumps(doc, allow_nan=False)
        parsed = load_plan(text)  # ConfigError (422) saying what is wrong
        problems = validate_plan(parsed)
        if problems:
            raise ApiError(422, "the plan does not replay: " + "; ".join(problems[:8]))
        jid = uuid.uuid4().hex
        from ..objects import atomic_write_text

        atomic_write_text(store().plan_path(jid), parsed.model_dump_json(indent=1) + "\n")
        store().write_job(jid, {"id": jid, "state": "done", "request": {"imported": True}, "created": time.time(),
                                "finished": time.time(), "status": parsed.status, "reason": parsed.reason,
                                "mode": parsed.mode})
        return job_out(store().read_job(jid), False)

    # ---- web pages (web/: no build step) -------------------------------------------------------
    from fastapi.responses import RedirectResponse
    from fastapi.staticfiles import StaticFiles

    from ..paths import data_root

    web = data_root() / "web"
    app.mount("/web", StaticFiles(directory=web), name="web")

    from pathlib import Path

    import fastapi_swagger
    from fastapi.openapi.docs import get_swagger_ui_html

    app.mount("/_swagger", StaticFiles(directory=Path(fastapi_swagger.__file__).parent / "resources"), name="swagger")

    @app.get("/docs", include_in_schema=False)
    def docs():
        """Swagger UI 5 from the installed fastapi-swagger package: nothing is fetched from a CDN."""
        return get_swagger_ui_html(openapi_url="/openapi.json", title="Handover Studio API",
                                   swagger_js_url="/_swagger/swagger-ui-bundle.js",
                                   swagger_css_url="/_swagger/swagger-ui.css",
                                   swagger_favicon_url="/favicon.ico")

    @app.get("/favicon.ico", include_in_schema=False)
    def favicon():
        return FileResponse(web / "favicon.svg", media_type="image/svg+xml")

    @app.get("/", include_in_schema=False)
    def landing():
        return FileResponse(web / "index.html", media_type="text/html")

    @app.get("/plans/{plan_id}", include_in_schema=False)
    def report(plan_id: str):
        store().read_job(plan_id)  # 404 for unknown ids
        return FileResponse(web / "report.html", media_type="text/html")

    @app.get("/studio", include_in_schema=False)
    def studio_link():
        url = getattr(app.state, "studio_url", None)
        if not url:
            raise ApiError(404, "the 3D studio is not running in this process: start it with `hstudio serve`")
        return RedirectResponse(url, status_code=307)

    @app.get(f"{PREFIX}/schema/plan", tags=["plans"], responses=responses(500))
    def plan_schema() -> dict:
        """The plan JSON Schema (also in docs/plan.schema.json)."""
        from ..planner.plan_json import PlanDoc

        return PlanDoc.model_json_schema()

    return app


def _safe_name(name: str, what: str) -> str:
    if not NAME_RE.match(name or ""):
        raise StudioError(f"invalid {what} name {str(name)[:64]!r}: use a-z, 0-9, '_' or '-'")
    return name


__all__ = ["create_app", "Settings", "PROBLEM"]
