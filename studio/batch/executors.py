"""Where a batch runs (``studio.batch.tasks``): in this process (``serial``), on the local worker pool
(``local``, ``studio.serving.workers.WorkerPool``: the pool the plan jobs use), or on Ray (``ray``: a local
Ray started here, or an existing cluster at ``address``). The same task function, ``run_group``,
runs everywhere; each worker (a pool process or a Ray actor) keeps its per-object caches across
the groups it is given. Ray is an optional extra (``pip install -e '.[ray]'``)."""

from __future__ import annotations

import json
import multiprocessing as mp
import time
from collections.abc import Callable
from pathlib import Path
from typing import Optional

from ..errors import StudioError
from ..fileio import atomic_write_text
from ..serving import progress
from ..workspace import Workspace, current
from .tasks import Output, Task, by_object, record_stopped, run_group

EXECUTORS = ("serial", "local", "ray")


def ray_available() -> bool:
    import importlib.util

    return importlib.util.find_spec("ray") is not None


def run_batch(tasks: list[Task], root: str | Path, *, executor: str = "local", workers: int = 2,
              address: Optional[str] = None, on_done: Optional[Callable[[str], None]] = None,
              task_timeout: Optional[float] = 300.0, workspace: Workspace | None = None) -> dict:
    """Run the tasks that have no row yet in ``root``; then write the index. ``on_done(id)`` is
    called as each task finishes (for a progress bar). ``task_timeout`` [s] bounds a task on the
    local pool (its row says 'timeout'; Ray's tasks are not bounded here). Returns a summary: tasks, skipped (done
    before), ran, failed groups (a worker that died: their remaining tasks are left for a rerun),
    wall time [s], executor. ``workspace``: where names are looked up (default: the environment's),
    passed to every worker."""
    ws = current(workspace)
    if executor not in EXECUTORS:
        raise StudioError(f"unknown executor {executor!r}; valid: {', '.join(EXECUTORS)}")
    out = Output(Path(root))
    atomic_write_text(out.root / "tasks.json", json.dumps([t.as_dict() for t in tasks], indent=1))
    done = out.done()
    todo = [t for t in tasks if t.id not in done]
    groups = [[t.as_dict() for t in g] for g in by_object(todo)]
    t0 = time.perf_counter()
    seen: set[str] = set()

    def stage(name: str) -> None:
        if name.startswith("done ") and on_done is not None and name[5:] not in seen:
            seen.add(name[5:])
            on_done(name[5:])

    failed: list[str] = []
    if executor == "serial":
        with progress.listening(stage):
            for g in groups:
                run_group(g, str(out.root), ws)
    elif executor == "local":
        failed = _local(groups, out, workers, stage, task_timeout, ws)
    else:
        failed = _ray(groups, out, workers, address, stage, ws)
    rows = out.write_index(tasks)
    return {"tasks": len(tasks), "skipped": len(tasks) - len(todo), "ran": len(rows) - (len(tasks) - len(todo)),
            "failed_groups": failed, "wall": round(time.perf_counter() - t0, 3), "executor": executor,
            "workers": 1 if executor == "serial" else workers}


def _local(groups: list[list[dict]], out: Output, workers: int, stage, task_timeout: float | None,
           ws: Workspace) -> list[str]:
    """On the worker pool. A task past ``task_timeout`` has its worker stopped: that task (the one
    its worker announced last) gets a row with status 'timeout' (so no rerun repeats it) and the
    rest of its object's tasks go back to the pool."""
    from ..serving.jobs import _warm
    from ..serving.workers import TaskTimeout, WorkerPool

    ctx = mp.get_context("forkserver" if "forkserver" in mp.get_all_start_methods() else "spawn")
    pool = WorkerPool(max(1, workers), ctx, initializer=_warm, initargs=(ws,))
    failed = []

    def submit(g):
        current: list[str] = []

        def listen(name: str) -> None:
            if name.startswith("start "):
                current[:] = [name[6:]]
            stage(name)

        return g, current, pool.submit(run_group, g, str(out.root), ws, on_stage=listen, timeout=task_timeout,
                                       renew="start ")

    try:
        futures = [submit(g) for g in groups]
        k = 0
        while k < len(futures):
            g, current, fut = futures[k]
            k += 1
            try:
                fut.result()
            except TaskTimeout as exc:
                done = out.done()
                pending = [Task.from_dict(t) for t in g if Task.from_dict(t).id not in done]
                # the task its worker announced last; none announced yet: the first it had to run
                stopped = next((t for t in pending if current and t.id == current[0]), pending[0] if pending else None)
                if stopped is not None:
                    record_stopped(out, stopped, f"stopped at the batch's time limit ({exc})")
                    stage(f"done {stopped.id}")
                done = out.done()
                left = [t for t in g if Task.from_dict(t).id not in done]
                if left:
                    futures.append(submit(left))
            except Exception as exc:  # noqa: BLE001 - a worker that died; its rows so far are kept
                failed.append(f"{g[0]['object']}: {exc}")
    finally:
        pool.shutdown()
    return failed


class _RayWorker:
    """A Ray actor: one long-lived process that runs groups (its caches stay warm between them)."""

    def run(self, tasks: list[dict], root: str, ws: Workspace) -> list[str]:
        return run_group(tasks, root, ws)


def _ray(groups: list[list[dict]], out: Output, workers: int, address: Optional[str], stage,
         ws: Workspace) -> list[str]:
    try:
        import ray
    except ImportError:
        raise StudioError("Ray is not installed: pip install -e '.[ray]' (or run without --ray)") from None
    started = not ray.is_initialized()
    if started:
        kw = {"address": address} if address else {"num_cpus": max(1, workers)}
        ray.init(include_dashboard=False, log_to_driver=False, configure_logging=False, **kw)
    n = max(1, workers if not address else int(ray.cluster_resources().get("CPU", workers)))
    actor = ray.remote(num_cpus=1)(_RayWorker)
    actors = [actor.remote() for _ in range(min(n, max(1, len(groups))))]
    pending, running, failed = list(groups), {}, []
    known = out.done()

    def poll() -> None:  # rows appear in the shared output folder as tasks finish
        nonlocal known
        now = out.done()
        for i in sorted(now - known):
            stage(f"done {i}")
        known = now

    try:
        for a in actors:
            if pending:
                g = pending.pop(0)
                running[a.run.remote(g, str(out.root), ws)] = (a, g)
        while running:
            ready, _ = ray.wait(list(running), num_returns=1, timeout=0.5)
            poll()
            for ref in ready:
                a, g = running.pop(ref)
                try:
                    ray.get(ref)
                except Exception as exc:  # noqa: BLE001 - an actor that died; its rows so far are kept
                    failed.append(f"{g[0]['object']}: {type(exc).__name__}")
                    a = actor.remote()
                if pending:
                    g = pending.pop(0)
                    running[a.run.remote(g, str(out.root), ws)] = (a, g)
        poll()
    finally:
        for a in actors:
            ray.kill(a)
        if started:
            ray.shutdown()
    return failed
