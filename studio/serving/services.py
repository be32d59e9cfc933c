"""The composition root's value: the services a serving process builds once, where it starts
(``hstudio api``, ``hstudio serve``, a test), and passes into the REST API app and the 3D studio —
the workspace, the planner config, the data folder (``DataStore``) and the plan-job pool. Nothing
deeper reads them from the environment or from module-level state."""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from pathlib import Path

from ..config import PlannerConfig, load_planner_config
from ..workspace import Workspace, current
from .jobs import PlanJobs
from .store import DataStore


class JobPool:
    """The plan worker pool, started on first use (it also resumes the jobs a previous run left).
    Calling it returns the running pool; the API and the studio share one."""

    def __init__(self, store: DataStore, workers: int = 2, queue_size: int = 16, job_timeout: float | None = 120.0):
        self.store, self.workers, self.queue_size, self.job_timeout = store, workers, queue_size, job_timeout
        self._jobs: PlanJobs | None = None
        self._lock = threading.Lock()

    def __call__(self) -> PlanJobs:
        with self._lock:
            if self._jobs is None:
                self._jobs = PlanJobs(self.store, self.workers, self.queue_size, timeout=self.job_timeout)
            return self._jobs

    def started(self) -> PlanJobs | None:
        """The pool if it runs, without starting it."""
        return self._jobs

    def kill(self) -> None:
        """Kill the pool's workers at once, without joining (``serving.stopping``: a forced exit)."""
        jobs = self._jobs
        if jobs is not None:
            jobs.kill()

    def shutdown(self) -> None:
        with self._lock:
            if self._jobs is not None:
                self._jobs.shutdown()
                self._jobs = None


@dataclass
class Services:
    """workspace: where names are looked up (the user's folder, else the data folder); config: the
    planner config with the server's input limits; store: the data folder; jobs: the plan-job pool
    (started on first use); folders: the server's folders an answer must not show (label -> path)."""

    workspace: Workspace
    config: PlannerConfig
    store: DataStore
    jobs: JobPool
    folders: dict[str, Path] = field(default_factory=dict)


def build_services(data_dir: Path, *, workspace: Workspace | None = None, max_faces: int | None = None,
                   max_file_bytes: int | None = None, workers: int = 2, queue_size: int = 16,
                   job_timeout: float | None = 120.0, data_is_workspace: bool = False,
                   grasp_time_limit: float | None = None) -> Services:
    """The services of a server on ``data_dir``. ``workspace``: the user's (``--workspace``, else
    ``HSTUDIO_WORKSPACE``); without one and with ``data_is_workspace`` (``hstudio api`` and
    ``serve``), the data folder is the workspace (uploads live in its ``objects/``; robots/, scenes/
    and grippers/ put there are seen too). ``grasp_time_limit`` [s]: the config's grasps.time_limit."""
    ws = current(workspace)
    data = Path(data_dir)
    if ws.user is None and data_is_workspace:
        data.mkdir(parents=True, exist_ok=True)
        ws = ws.with_user(data)
    config = load_planner_config()
    limits = {k: v for k, v in (("max_faces", max_faces), ("max_file_bytes", max_file_bytes)) if v is not None}
    if limits:
        config = config.model_copy(update={"limits": config.limits.model_copy(update=limits)})
    if grasp_time_limit is not None:  # (one grasp search's budget: POST /grasps, a plan's resting-pose search)
        config = config.model_copy(update={"grasps": config.grasps.model_copy(update={"time_limit": grasp_time_limit})})
    store = DataStore(data, config, ws)
    return Services(ws, config, store, JobPool(store, workers, queue_size, job_timeout),
                    {"data": data, "workspace": ws.user} if ws.user is not None else {"data": data})
