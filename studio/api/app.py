"""The REST API: a thin shell over the planner core (objects, grasps, plan jobs, export/import).

``create_app(settings)`` builds the FastAPI app; ``hstudio api`` serves it with uvicorn on
127.0.0.1. The routes live in ``routes/`` (one router per resource), their dependencies in
``deps.py``, their models in ``schemas.py`` and ``documents.py``. Every route translates between
JSON and the core's functions; nothing here plans. Errors are RFC 9457 problem+json
(``problems.py``). See docs/api.md.
"""

from __future__ import annotations

import os
import threading
from contextlib import asynccontextmanager

from fastapi import FastAPI
from fastapi.middleware.cors import CORSMiddleware

from .. import __version__
from ..config import load_planner_config
from ..serving.store import DataStore
from .deps import JobPool
from .problems import PROBLEM, BodyLimit, CatchAll, hide_folders, install
from .routes import PREFIX, catalog, grasps, health, objects, pages, plans, zones
from .settings import Settings

API_ROUTERS = (health, objects, zones, catalog, grasps, plans)
DESCRIPTION = ("Grasp sites with GC5 scores, and direct or H2G2 robot-to-human handover plans. "
               "Errors are RFC 9457 problem+json. See docs/api.md.")


@asynccontextmanager
async def lifespan(app: FastAPI):
    app.state.jobs_factory()  # unfinished jobs of an earlier run start again now, not on the first request
    yield
    app.state.jobs_factory.shutdown()


def _store(settings: Settings) -> DataStore:
    """The data folder, with the planner config's limits set from the settings."""
    config = load_planner_config()
    config = config.model_copy(update={"limits": config.limits.model_copy(update={
        "max_faces": settings.max_faces, "max_file_bytes": settings.max_body_bytes})})
    return DataStore(settings.data_dir, config)


def create_app(settings: Settings | None = None) -> FastAPI:
    """The API app. Its store and its worker pool start with the app's lifespan."""
    settings = settings or Settings()
    app = FastAPI(title="Handover Studio API", version=__version__, lifespan=lifespan, docs_url=None,
                  description=DESCRIPTION)
    install(app)
    app.add_middleware(CatchAll)
    if settings.cors_origins:
        app.add_middleware(CORSMiddleware, allow_origins=settings.cors_origins, allow_methods=["*"], allow_headers=["*"])
    app.add_middleware(BodyLimit, limit=settings.max_body_bytes)
    app.state.settings, app.state.store = settings, _store(settings)
    hide_folders(data=settings.data_dir, workspace=os.environ.get("HSTUDIO_WORKSPACE"))
    app.state.jobs_factory = JobPool(app.state.store, settings, app.state)
    app.state.grasp_lock = threading.Lock()  # object caches (BVHs, samples) are built by one thread at a time
    for module in API_ROUTERS:
        app.include_router(module.router, prefix=PREFIX)
    pages.mount_static(app)
    app.include_router(pages.router)
    return app


__all__ = ["create_app", "Settings", "PROBLEM"]
