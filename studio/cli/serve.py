"""``hstudio api``, ``serve``, ``version``, ``config``: the servers and the settings."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from ..errors import StudioError
from .common import console, fail, workspace_of

JOB_TIMEOUT_HELP = "seconds one plan job may run before its worker is stopped (default 120, or HSTUDIO_JOB_TIMEOUT)"


def server_settings(**flags):
    """API settings from the flags that were given (the rest from HSTUDIO_* or the defaults); a
    server process also gives large freed blocks back to the system (``studio.serving.memory``)."""
    from ..api import Settings
    from ..serving.memory import give_back_freed_memory

    give_back_freed_memory()
    try:
        settings = Settings(**{k: v for k, v in flags.items() if v is not None})
    except Exception as exc:  # noqa: BLE001 - pydantic's message names the bad setting
        fail(StudioError(str(exc)))
    return settings


def server_services(ctx: typer.Context, settings):
    """The servers' services, built once here (the composition root): the workspace (--workspace /
    HSTUDIO_WORKSPACE, else the data folder: uploads live in its objects/; robots/, scenes/ and
    grippers/ put there are seen too), the data store, the planner config and the plan-job pool."""
    from ..api.app import services_for

    return services_for(settings, workspace_of(ctx), data_is_workspace=True)




def api(ctx: typer.Context, host: Optional[str] = typer.Option(None, help="interface (default 127.0.0.1, or HSTUDIO_HOST)"),
        port: Optional[int] = typer.Option(None, help="port (default 8000, or HSTUDIO_PORT)"),
        data_dir: Optional[Path] = typer.Option(None, help="data folder (default ./hstudio-data, or HSTUDIO_DATA_DIR)"),
        workers: Optional[int] = typer.Option(None, help="planner worker processes (default 2)"),
        job_timeout: Optional[float] = typer.Option(None, help=JOB_TIMEOUT_HELP)) -> None:
    """Serve the REST API alone (uvicorn). Settings also come from HSTUDIO_* variables (docs/api.md)."""
    from ..api import create_app

    settings = server_settings(host=host, port=port, data_dir=data_dir, workers=workers, job_timeout=job_timeout)
    services = server_services(ctx, settings)
    console.print(f"Handover Studio API on [bold]http://{settings.host}:{settings.port}/api/v1[/] "
                  f"(docs: http://{settings.host}:{settings.port}/docs; data: {settings.data_dir.resolve()}; "
                  f"workspace: {services.workspace.user})")
    from ..api.http import StoppingServer

    # (a SIGTERM ends the grasp searches in flight and stops within ~1 s: http.StoppingServer)
    StoppingServer(create_app(settings, services), settings.host, settings.port).run()


def serve(ctx: typer.Context, host: Optional[str] = typer.Option(None, help="interface for both servers (default 127.0.0.1)"),
          port: int = typer.Option(8080, help="3D studio port"),
          api_port: Optional[int] = typer.Option(None, help="REST API and web pages port (default 8000)"),
          data_dir: Optional[Path] = typer.Option(None, help="data folder (default ./hstudio-data)"),
          workers: Optional[int] = typer.Option(None, help="planner worker processes (default 2)"),
          job_timeout: Optional[float] = typer.Option(None, help=JOB_TIMEOUT_HELP)) -> None:
    """Start the 3D studio and the REST API in one process (default robot, scene and objects)."""
    import signal
    import time

    from ..serving.launch import launch

    settings = server_settings(host=host, port=api_port, data_dir=data_dir, workers=workers, job_timeout=job_timeout)
    services = server_services(ctx, settings)
    try:
        running = launch(settings, studio_port=port, services=services)
    except (StudioError, RuntimeError, OSError) as exc:
        fail(StudioError(str(exc)))
    api_url = running.api_url
    console.print(f"[bold green]Handover Studio[/]\n  3D studio:  [bold]{running.studio.url}[/]\n"
                  f"  web pages:  {api_url}/\n  REST API:   {api_url}/api/v1  (docs: {api_url}/docs)\n"
                  f"  data:       {settings.data_dir.resolve()}\n  workspace:  {services.workspace.user}\n"
                  "Ctrl+C stops.")
    def _stop(signum, frame):  # SIGTERM (systemd, docker, kill) stops as Ctrl+C does: workers included
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, _stop)
    try:
        while True:
            time.sleep(1)
    except KeyboardInterrupt:
        running.stop()


def version() -> None:
    """Print the version."""
    from .. import __version__

    console.print(__version__)


def config_cmd(
    path: Optional[Path] = typer.Option(None, "--config", help="planner config YAML (default configs/planner.yaml)"),
) -> None:
    """Print the effective planner configuration (built-in defaults merged with the YAML) as YAML."""
    import yaml

    from ..config import load_planner_config

    try:
        cfg = load_planner_config(path)
    except StudioError as exc:
        fail(exc)
    print(yaml.safe_dump(cfg.model_dump(mode="json"), sort_keys=False), end="")


COMMANDS = {"api": api, "serve": serve, "version": version, "config": config_cmd}
