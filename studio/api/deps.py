"""The routes' dependencies, as ``Annotated`` aliases over ``app.state`` (set by ``create_app`` from
the process's ``Services``): the settings, the data store, the planner config, the plan worker pool,
the server's stop event, and the media-type checks of request bodies."""

from __future__ import annotations

import threading
from typing import Annotated, Optional

from fastapi import Depends, Request

from ..config import PlannerConfig
from ..serving.jobs import PlanJobs
from ..serving.store import DataStore
from .problems import ApiError
from .settings import Settings


async def _settings(request: Request) -> Settings:
    return request.app.state.settings


async def _store(request: Request) -> DataStore:
    return request.app.state.store


async def _config(request: Request) -> PlannerConfig:
    return request.app.state.store.config


def _jobs(request: Request) -> PlanJobs:  # sync: starting the pool must not block the event loop
    return request.app.state.jobs_factory()


async def _running_jobs(request: Request) -> Optional[PlanJobs]:
    return request.app.state.jobs_factory.started()


async def _stopping(request: Request) -> threading.Event:
    return request.app.state.stopping


SettingsDep = Annotated[Settings, Depends(_settings)]
StoreDep = Annotated[DataStore, Depends(_store)]
ConfigDep = Annotated[PlannerConfig, Depends(_config)]
JobsDep = Annotated[PlanJobs, Depends(_jobs)]
RunningJobsDep = Annotated[Optional[PlanJobs], Depends(_running_jobs)]
StoppingDep = Annotated[threading.Event, Depends(_stopping)]


def _media_type(request: Request) -> str:
    return request.headers.get("content-type", "").split(";")[0].strip().lower()


async def json_body(request: Request) -> None:
    ct = _media_type(request)
    if ct != "application/json":
        raise ApiError(415, f"send the body as application/json (got {ct[:60] or 'no content type'!r})")


async def multipart(request: Request) -> None:
    ct = _media_type(request)
    if ct != "multipart/form-data":
        field = "an 'archive' (zip) file" if request.url.path.rstrip("/").endswith(("/robots", "/scenes")) else "a 'mesh' file"
        raise ApiError(415, f"upload as multipart/form-data with {field} (got {ct[:60] or 'no content type'!r})")


JSON_BODY = [Depends(json_body)]  # route ``dependencies=``: the body must be JSON…
MULTIPART = [Depends(multipart)]  # …or multipart/form-data
