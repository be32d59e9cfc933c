"""``hstudio batch``: plan a whole dataset (``studio.batch.tasks``), resumable, with a report
(registered on the app by ``studio.cli``)."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from ..errors import StudioError
from .common import console, fail, workspace_of


def _list(text: str) -> tuple[str, ...]:
    return tuple(x.strip() for x in text.split(",") if x.strip())


def batch(ctx: typer.Context, source: str = typer.Argument(..., help="a folder of object.yaml files or meshes, a manifest "
                                       "(.yaml/.json/.csv: object, robot, scene, mode, seed, placement, class), "
                                       "or library names (mug,book)"),
          out: Optional[Path] = typer.Option(None, help="output folder (default: hstudio-data/batches/<source name>); "
                                             "a rerun into it skips what is done"),
          robots: str = typer.Option("humanoid", help="robots, comma-separated"),
          scenes: str = typer.Option("default", help="scenes, comma-separated"),
          modes: str = typer.Option("auto", help="modes (auto, direct, h2g2), comma-separated"),
          seeds: str = typer.Option("0", help="seeds, comma-separated"),
          workers: int = typer.Option(2, min=1, help="worker processes (or Ray actors)"),
          task_timeout: float = typer.Option(300.0, min=0.0, help="seconds a task may take on the local pool (0: no "
                                             "limit); past it its row says timeout and its object's next task goes on"),
          serial: bool = typer.Option(False, help="plan in this process, one task after another"),
          ray: bool = typer.Option(False, "--ray", help="run on Ray (a local one, or --address)"),
          address: Optional[str] = typer.Option(None, help="an existing Ray cluster (implies --ray)"),
          compare: Optional[Path] = typer.Option(None, help="a previous batch's folder: the report says what got "
                                                 "better or worse"),
          report: bool = typer.Option(True, help="write report.html")) -> None:
    """Plan every object x robot x scene x mode x seed; each result is written as it finishes."""
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    from ..batch.executors import run_batch
    from ..batch.tasks import tasks_from

    try:
        tasks = tasks_from(source, _list(robots), _list(scenes), _list(modes), tuple(_list(seeds)))
    except (StudioError, OSError, ValueError) as exc:
        fail(StudioError(str(exc)))
    import re

    name = Path(source.rstrip("/")).stem if ("/" in source or Path(source).exists()) else source.replace(",", "-")
    name = re.sub(r"[^a-z0-9_-]+", "-", name.lower()).strip("-_")[:64] or "batch"
    root = out or Path("hstudio-data") / "batches" / name  # (the servers' default data folder: /batches/<name>)
    executor = "ray" if (ray or address) else "serial" if serial else "local"
    with Progress(TextColumn("[bold]plans"), BarColumn(), MofNCompleteColumn(), TextColumn("{task.fields[rate]}"),
                  TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn(), console=console) as bar:
        done0 = len({t.id for t in tasks} & {p.stem for p in (root / "rows").glob("*.json")}) if (root / "rows").is_dir() else 0
        job = bar.add_task("plans", total=len(tasks), completed=done0, rate="")
        import time

        t_start, finished = time.monotonic(), []

        def on_done(_id: str) -> None:
            finished.append(_id)
            rate = 60 * len(finished) / max(time.monotonic() - t_start, 1e-6)  # (start-up included)
            bar.update(job, advance=1, rate=f"{rate:.1f} plans/min")

        try:
            summary = run_batch(tasks, root, executor=executor, workers=workers, address=address, on_done=on_done,
                                workspace=workspace_of(ctx),
                                task_timeout=task_timeout or None)
        except StudioError as exc:
            fail(exc)
    rows = [r for r in (root / "index.jsonl").read_text().splitlines() if r]
    import json

    statuses: dict[str, int] = {}
    for r in rows:
        s = json.loads(r)["status"]
        statuses[s] = statuses.get(s, 0) + 1
    console.print(f"{summary['tasks']} tasks ({summary['skipped']} done before, {summary['ran']} now) on "
                  f"{executor} × {summary['workers']} in {summary['wall']:.1f} s: "
                  + ", ".join(f"{s} {n}" for s, n in sorted(statuses.items(), key=lambda kv: -kv[1])))
    for f in summary["failed_groups"]:
        console.print(f"[red]a worker died[/] on {f}; a rerun plans what it left")
    if report:
        from ..batch.report import write_report

        path = write_report(root, compare)
        console.print(f"index: {root / 'index.csv'}\nreport: {path}")


COMMANDS = {"batch": batch}
