"""``GET /health``."""

from __future__ import annotations

from fastapi import APIRouter

from ... import __version__
from ..deps import RunningJobsDep, SettingsDep
from ..problems import responses
from ..schemas import Health

router = APIRouter(tags=["health"])


@router.get("/health", responses=responses(500))
async def health(jobs: RunningJobsDep, settings: SettingsDep) -> Health:
    """Liveness: answers at once even while plans run (they run in worker processes)."""
    return Health(status="ok", version=__version__, jobs_pending=jobs.pending() if jobs else 0,
                  workers=settings.workers)
