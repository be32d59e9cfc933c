"""A pool of long-lived worker processes in which one task can be stopped without the others.

``concurrent.futures.ProcessPoolExecutor`` cannot stop one task: killing its worker breaks the
whole pool and every other task with it. Here each worker has its own pipe and a thread in the
parent that feeds it one task at a time; a task past its time limit has its worker killed and
replaced (the new one warms up again), and only that task fails, with ``TaskTimeout`` naming the
stage it was in (``studio.serving.progress``). Workers keep their caches between tasks.
"""

from __future__ import annotations

import logging
import math
import os
import queue
import threading
import time
from collections.abc import Callable
from concurrent.futures import Future
from dataclasses import dataclass
from typing import Any, Optional

from ..errors import StudioError

log = logging.getLogger(__name__)


class TaskTimeout(StudioError):
    """A task ran past its limit; its worker was killed. ``stage``: the last stage it announced."""

    def __init__(self, limit: float, stage: Optional[str]):
        self.limit, self.stage = limit, stage
        where = f" in stage {stage!r}" if stage else ""
        super().__init__(f"stopped at the time limit of {limit:g} s{where}")


class WorkerDied(StudioError):
    """The worker process ended while it ran the task (out of memory, killed, shut down)."""


@dataclass
class _Task:
    future: Future
    fn: Callable
    args: tuple
    timeout: Optional[float]
    on_stage: Optional[Callable[[str], None]]
    renew: Optional[str] = None


def _watch_parent(server_pid: int, interval: float = 0.2) -> None:
    """In a worker: a daemon thread that ends the process once the server process ``server_pid`` is
    gone (or this worker's parent, the forkserver, is), even in the middle of a task — no worker
    outlives its server, whether it stopped, was killed (SIGKILL) or forced its exit."""
    parent = os.getppid()

    def watch() -> None:
        while True:
            time.sleep(interval)  # (a poll: there is no portable event for another process's end)
            try:
                os.kill(server_pid, 0)
                gone = os.getppid() != parent
            except ProcessLookupError:
                gone = True
            except OSError:
                gone = False
            if gone:
                os._exit(0)

    threading.Thread(target=watch, name="hstudio-watch-server", daemon=True).start()


def _worker_main(conn, initializer, initargs, server_pid: int | None = None) -> None:
    """A worker: warm up, say ready, then run (fn, args) messages until the pipe closes, sending
    ('stage', name) as the task announces them and ('ok', result) or ('raise', exception). It ends
    by itself when ``server_pid`` ends (``_watch_parent``)."""
    from . import progress

    if server_pid is not None:
        _watch_parent(server_pid)
    if initializer is not None:
        initializer(*initargs)
    try:
        conn.send(("ready", None))
    except OSError:  # the pool shut down while this worker warmed up
        return
    while True:
        try:
            msg = conn.recv()
        except (EOFError, OSError):
            return
        if msg is None:
            return
        fn, args = msg
        try:
            with progress.listening(lambda name: conn.send(("stage", name))):
                out = ("ok", fn(*args))
        except Exception as exc:  # noqa: BLE001 - handed to the parent, which decides
            out = ("raise", exc)
        except BaseException as exc:  # noqa: BLE001 - SystemExit, KeyboardInterrupt: a failure of the task
            out = ("raise", RuntimeError(f"the task raised {type(exc).__name__}"))
        try:
            conn.send(out)
        except Exception as exc:  # noqa: BLE001 - an exception or result that does not pickle
            conn.send(("raise", RuntimeError(f"{type(exc).__name__} while returning the task's result")))


class _Slot(threading.Thread):
    """One worker process and the parent thread that feeds it."""

    def __init__(self, pool: WorkerPool, index: int):
        super().__init__(name=f"hstudio-worker-{index}", daemon=True)
        self.pool, self.index = pool, index
        self.proc = self.conn = None
        self._lock = threading.Lock()

    def run(self) -> None:
        while True:
            task = self.pool._tasks.get()
            if task is None:
                return
            if not task.future.set_running_or_notify_cancel():
                continue
            try:
                result = self._run(task)
            except BaseException as exc:  # noqa: BLE001 - the task's failure belongs to its future
                outcome = (task.future.set_exception, exc)
            else:
                outcome = (task.future.set_result, result)
            try:
                outcome[0](outcome[1])  # (runs the future's callbacks: theirs to fail, not this thread's)
            except BaseException:  # noqa: BLE001
                log.exception("a task's completion failed")

    def _spawn(self) -> None:
        parent, child = self.pool.ctx.Pipe()
        p = self.pool.ctx.Process(target=_worker_main, args=(child, self.pool.initializer, self.pool.initargs,
                                                             os.getpid()),
                                  name=f"hstudio-worker-{self.index}", daemon=True)
        p.start()
        child.close()
        with self._lock:
            self.proc, self.conn = p, parent
        if self.pool.closed:  # shutdown ran while it started: it saw no process to stop
            self.discard()
            raise WorkerDied("the pool is shutting down")
        self._receive(math.inf, want="ready")

    def _receive(self, deadline: float, want: str = "ok", task: Optional[_Task] = None, stage: list | None = None):
        """The next message of kind ``want`` (stages go to ``task.on_stage`` meanwhile); raises
        WorkerDied when the worker ends, TaskTimeout past ``deadline`` (time.monotonic)."""
        proc, conn = self.proc, self.conn  # (shutdown may discard them from another thread)
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                self.discard()
                raise TaskTimeout(task.timeout if task else 0.0, stage[-1] if stage else None)
            try:
                if not conn.poll(min(left, 0.25)):
                    if proc.is_alive():
                        continue
                    raise EOFError
                kind, value = conn.recv()
            except (EOFError, OSError, ValueError):  # (ValueError: the pipe was closed by discard)
                code = proc.exitcode
                if self.proc is proc:
                    self.discard()
                raise WorkerDied(f"the worker process ended (exit code {code}) while "
                                 f"{'planning' if task else 'starting'}") from None
            if kind == "stage":
                if stage is not None:
                    stage.append(value)
                if task is not None and task.renew and task.timeout and str(value).startswith(task.renew):
                    deadline = time.monotonic() + task.timeout  # (a task of many: each part has the limit)
                if task is not None and task.on_stage is not None:
                    try:
                        task.on_stage(value)
                    except Exception:  # noqa: BLE001 - a listener's failure must not desynchronise the pipe
                        log.exception("stage listener failed")
            elif kind == "raise":
                raise value
            elif kind == want:
                return value

    def _run(self, task: _Task) -> Any:
        if self.pool.closed:
            raise WorkerDied("the pool is shutting down")
        if self.proc is None or not self.proc.is_alive():
            self._spawn()
        conn = self.conn
        if self.pool.closed or conn is None:
            raise WorkerDied("the pool is shutting down")
        conn.send((task.fn, task.args))
        deadline = time.monotonic() + task.timeout if task.timeout else math.inf
        return self._receive(deadline, "ok", task, [])

    def discard(self, grace: float = 0.0) -> None:
        """Stop the worker process (terminate, then kill) and forget it."""
        with self._lock:
            p, conn, self.proc, self.conn = self.proc, self.conn, None, None
        if p is not None and p.is_alive():
            if grace:
                p.join(grace)
            p.terminate()
            p.join(2.0)
            if p.is_alive():
                p.kill()
                p.join(1.0)
        if conn is not None:
            conn.close()


class WorkerPool:
    """``workers`` processes (started from ``ctx``, each running ``initializer(*initargs)`` once)
    that run ``submit(fn, *args, timeout=…, on_stage=…)`` tasks in order; ``fn`` and its args
    must pickle. A task past ``timeout`` seconds fails with TaskTimeout, its worker replaced."""

    def __init__(self, workers: int, ctx, initializer: Optional[Callable] = None, initargs: tuple = ()):
        self.ctx, self.initializer, self.initargs = ctx, initializer, initargs
        self.closed = False
        self._submit_lock = threading.Lock()
        self._tasks: queue.Queue = queue.Queue()
        self._slots = [_Slot(self, i) for i in range(max(1, int(workers)))]
        for s in self._slots:
            s.start()

    def submit(self, fn: Callable, *args, timeout: Optional[float] = None,
               on_stage: Optional[Callable[[str], None]] = None, renew: Optional[str] = None) -> Future:
        """``renew``: a stage whose name starts with it restarts the ``timeout`` (a task made of parts,
        each with the limit)."""
        with self._submit_lock:
            if self.closed:
                raise RuntimeError("the worker pool is shut down")
            fut: Future = Future()
            self._tasks.put(_Task(fut, fn, args, timeout, on_stage, renew))
        return fut

    def processes(self) -> list:
        """The worker processes alive now."""
        return [s.proc for s in self._slots if s.proc is not None and s.proc.is_alive()]

    def kill(self) -> None:
        """Kill every worker process now (SIGKILL, no joins, no waiting): a forced exit of the server."""
        self.closed = True
        for s in self._slots:
            p = s.proc
            if p is not None and p.pid is not None:
                try:
                    os.kill(p.pid, 9)
                except OSError:
                    pass

    def shutdown(self, wait: bool = False) -> None:
        """Stop taking tasks. ``wait``: finish the queued ones first; else cancel them and stop the
        workers now (a running task fails with WorkerDied). Either way no worker outlives this."""
        with self._submit_lock:  # (no task is queued behind the stop signals)
            self.closed = True
        if not wait:
            while True:
                try:
                    task = self._tasks.get_nowait()
                except queue.Empty:
                    break
                if task is not None:
                    task.future.cancel()
        for _ in self._slots:
            self._tasks.put(None)
        if wait:
            for s in self._slots:
                s.join()
        for s in self._slots:
            s.discard()
        for s in self._slots:
            s.join(3.0)
