"""``hstudio api``, ``serve``, ``version``, ``config``: the servers and the settings."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from ..errors import StudioError
from .common import console, fail, workspace_of

JOB_TIMEOUT_HELP = "seconds one plan job may run before its worker is stopped (default 120, or HSTUDIO_JOB_TIMEOUT)"
TOKEN_HELP = ("access token every request must carry (HSTUDIO_TOKEN); binding a non-loopback --host without one "
              "generates one and prints it")
ALLOW_HOST_HELP = "another name the browser may call this server by (its Host; repeatable, or HSTUDIO_ALLOWED_HOSTS)"
ALLOW_ORIGIN_HELP = ("a web origin trusted to call the API and open the studio, e.g. http://localhost:3000 "
                     "(repeatable, or HSTUDIO_CORS_ORIGINS)")


def server_settings(**flags):
    """API settings from the flags that were given (the rest from HSTUDIO_* or the defaults); a
    server process also gives large freed blocks back to the system (``studio.serving.memory``)."""
    from ..api import Settings
    from ..serving.memory import give_back_freed_memory

    give_back_freed_memory()
    try:
        settings = Settings(**{k: v for k, v in flags.items() if v not in (None, [], ())})
    except Exception as exc:  # noqa: BLE001 - pydantic's message names the bad setting
        fail(StudioError(str(exc)))
    return settings


def with_token(settings):
    """``settings``, with a generated access token when they bind a non-loopback address without
    one; and whether it was generated."""
    from ..serving.access import is_loopback, new_token

    if is_loopback(settings.host) or settings.token:
        return settings, False
    return settings.model_copy(update={"token": new_token()}), True


def warn_exposed(settings, generated: bool, ports: dict[str, int]) -> None:
    """When ``settings`` bind a non-loopback address: a warning that says so, with a link per
    server (``ports``) that lets a browser in."""
    from rich.markup import escape

    from ..serving.access import is_loopback

    if is_loopback(settings.host):
        return
    where = "<this machine's address>" if settings.host in ("0.0.0.0", "::", "") else settings.host
    where = f"[{where}]" if ":" in where else where
    links = "".join(f"\n  {what}: http://{where}:{port}/?token={settings.token}" for what, port in ports.items())
    console.print(f"[bold yellow]warning:[/] bound to {escape(settings.host)}: this server is reachable from the "
                  "network. Every request needs its access token"
                  f"{' (generated now; --token or HSTUDIO_TOKEN keeps one)' if generated else ''}: open a link "
                  f"once in a browser, or send Authorization: Bearer <token>.{escape(links)}", soft_wrap=True)


def server_services(ctx: typer.Context, settings):
    """The servers' services, built once here (the composition root): the workspace (--workspace /
    HSTUDIO_WORKSPACE, else the data folder: uploads live in its objects/; robots/, scenes/ and
    grippers/ put there are seen too), the data store, the planner config and the plan-job pool."""
    from ..api.app import services_for

    return services_for(settings, workspace_of(ctx), data_is_workspace=True)




def api(ctx: typer.Context, host: Optional[str] = typer.Option(None, help="interface (default 127.0.0.1, or "
                                                                     "HSTUDIO_HOST); another than loopback needs a token"),
        port: Optional[int] = typer.Option(None, help="port (default 8000, or HSTUDIO_PORT)"),
        data_dir: Optional[Path] = typer.Option(None, help="data folder (default ./hstudio-data, or HSTUDIO_DATA_DIR)"),
        workers: Optional[int] = typer.Option(None, help="planner worker processes (default 2)"),
        job_timeout: Optional[float] = typer.Option(None, help=JOB_TIMEOUT_HELP),
        token: Optional[str] = typer.Option(None, help=TOKEN_HELP),
        allow_host: Optional[list[str]] = typer.Option(None, help=ALLOW_HOST_HELP),
        allow_origin: Optional[list[str]] = typer.Option(None, help=ALLOW_ORIGIN_HELP)) -> None:
    """Serve the REST API alone (uvicorn). Settings also come from HSTUDIO_* variables (docs/api.md)."""
    from ..api import create_app
    from ..serving.launch import api_server
    from ..serving.stopping import Stopper

    settings = server_settings(host=host, port=port, data_dir=data_dir, workers=workers, job_timeout=job_timeout,
                               token=token, allowed_hosts=allow_host, cors_origins=allow_origin)
    settings, generated = with_token(settings)
    warn_exposed(settings, generated, {"API and web pages": settings.port})
    services = server_services(ctx, settings)
    console.print(f"Handover Studio API on [bold]http://{settings.host}:{settings.port}/api/v1[/] "
                  f"(docs: http://{settings.host}:{settings.port}/docs; data: {settings.data_dir.resolve()}; "
                  f"workspace: {services.workspace.user})")
    server = None

    def on_stop() -> None:
        if server is not None:
            server.should_exit = True

    # SIGTERM / Ctrl+C: stopped within 2 s whatever is in flight; a second signal exits at once
    stopper = Stopper(on_stop, services.jobs.kill)
    server = api_server(create_app(settings, services), settings.host, settings.port, stopper)
    server.run()
    if stopper.stopping:
        stopper.stopped()


def serve(ctx: typer.Context, host: Optional[str] = typer.Option(None, help="interface for both servers (default "
                                                                         "127.0.0.1); another than loopback needs a token"),
          port: int = typer.Option(8080, help="3D studio port"),
          api_port: Optional[int] = typer.Option(None, help="REST API and web pages port (default 8000)"),
          data_dir: Optional[Path] = typer.Option(None, help="data folder (default ./hstudio-data)"),
          workers: Optional[int] = typer.Option(None, help="planner worker processes (default 2)"),
          job_timeout: Optional[float] = typer.Option(None, help=JOB_TIMEOUT_HELP),
          token: Optional[str] = typer.Option(None, help=TOKEN_HELP),
          allow_host: Optional[list[str]] = typer.Option(None, help=ALLOW_HOST_HELP),
          allow_origin: Optional[list[str]] = typer.Option(None, help=ALLOW_ORIGIN_HELP)) -> None:
    """Start the 3D studio and the REST API in one process (default robot, scene and objects)."""
    import threading

    from ..serving.launch import launch
    from ..serving.stopping import Stopper

    settings = server_settings(host=host, port=api_port, data_dir=data_dir, workers=workers, job_timeout=job_timeout,
                               token=token, allowed_hosts=allow_host, cors_origins=allow_origin)
    settings, generated = with_token(settings)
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
    warn_exposed(settings, generated, {"3D studio": running.studio.port, "web pages and API": int(api_url.rsplit(":", 1)[1])})
    # SIGTERM (systemd, docker, kill) or Ctrl+C: both servers and every worker stopped within 2 s whatever
    # is in flight (serving.stopping); a second signal exits at once
    stop = threading.Event()
    stopper = Stopper(stop.set, services.jobs.kill).install()
    while not stop.wait(0.5):  # (a timed wait: the signal handler runs between the waits)
        pass
    running.stop()
    stopper.stopped()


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
