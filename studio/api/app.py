"""The REST API: a thin shell over the planner core (objects, grasps, plan jobs, export/import).

``create_app(settings)`` builds the FastAPI app; ``hstudio api`` serves it with uvicorn on
127.0.0.1. The routes live in ``routes/`` (one router per resource), their dependencies in
``deps.py``, their models in ``schemas.py`` and ``documents.py``. Every route translates between
JSON and the core's functions; nothing here plans. Errors are RFC 9457 problem+json
(``problems.py``). See docs/api.md.
"""

from __future__ import annotations

import threading
from contextlib import asynccontextmanager

from fastapi import FastAPI
from fastapi.middleware.cors import CORSMiddleware

from .. import __version__
from ..errors import StudioError
from ..serving.access import Access, is_loopback
from ..serving.services import Services, build_services
from ..workspace import Workspace
from .guard import Guard
from .problems import PROBLEM, BodyLimit, CatchAll, FolderMask, install
from .routes import PREFIX, catalog, grasps, health, objects, pages, plans, zones
from .settings import Settings

API_ROUTERS = (health, objects, zones, catalog, grasps, plans)
DESCRIPTION = ("Grasp sites with GC5 scores, and direct or H2G2 robot-to-human handover plans. "
               "Errors are RFC 9457 problem+json. See docs/api.md.")


@asynccontextmanager
async def lifespan(app: FastAPI):
    app.state.services.jobs()  # unfinished jobs of an earlier run start again now, not on the first request
    yield
    app.state.stopping.set()  # (grasp searches still running end now)
    app.state.services.jobs.shutdown()


def services_for(settings: Settings, workspace: Workspace | None = None, *, data_is_workspace: bool = False) -> Services:
    """The services of an API with these settings: its data folder, the planner config with the
    settings' input limits, the job pool's size and time limit (``serving.services``)."""
    return build_services(settings.data_dir, workspace=workspace, max_faces=settings.max_faces,
                          max_file_bytes=settings.max_body_bytes, workers=settings.workers,
                          queue_size=settings.queue_size, job_timeout=settings.job_timeout,
                          data_is_workspace=data_is_workspace, grasp_time_limit=settings.grasp_time_limit)


def access_of(settings: Settings, peers: tuple[int, ...] = ()) -> Access:
    """Who may use a server with these settings (``serving.access``); a server bound to a
    non-loopback address without a token is refused here, before it can listen."""
    if not is_loopback(settings.host) and not settings.token:
        raise StudioError(f"binding {settings.host!r} makes the server reachable from the network: it needs an "
                          "access token (hstudio generates and prints one; or --token / HSTUDIO_TOKEN)")
    return Access(bind=settings.host, token=settings.token, hosts=tuple(settings.allowed_hosts),
                  origins=tuple(settings.cors_origins), peers=peers)


def create_app(settings: Settings | None = None, services: Services | None = None) -> FastAPI:
    """The API app over ``services`` (built once where the process starts; default: from
    ``settings``, the workspace from the environment). The job pool starts with the app's lifespan."""
    settings = settings or Settings()
    access = access_of(settings)
    services = services or services_for(settings)
    app = FastAPI(title="Handover Studio API", version=__version__, lifespan=lifespan, docs_url=None,
                  description=DESCRIPTION)
    install(app)
    app.add_middleware(CatchAll)
    if settings.cors_origins:
        app.add_middleware(CORSMiddleware, allow_origins=settings.cors_origins, allow_methods=["*"], allow_headers=["*"])
    app.add_middleware(BodyLimit, limit=settings.max_body_bytes)
    app.add_middleware(Guard)  # (outermost: Host, token, Origin before anything is read)
    app.state.settings, app.state.services, app.state.access = settings, services, access
    app.state.store, app.state.jobs_factory = services.store, services.jobs  # (the routes' dependencies)
    app.state.mask = FolderMask.of(**services.folders)  # the server's folders no answer shows
    # set when the server stops: a grasp search in flight ends (503) instead of holding the server up
    # (http.StoppingServer sets it as soon as it is told to stop; the lifespan's end at the latest)
    app.state.stopping = threading.Event()
    for module in API_ROUTERS:
        app.include_router(module.router, prefix=PREFIX)
    pages.mount_static(app)
    app.include_router(pages.router)
    return app


__all__ = ["create_app", "access_of", "services_for", "Settings", "PROBLEM"]
