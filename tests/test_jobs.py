"""Bounded plan jobs: a task past its wall-clock limit has its worker killed and replaced and fails
with the stage it was in, while the other workers go on; a job that never finished is not run
again and again by each restarted server."""

from __future__ import annotations

import multiprocessing as mp
import os
import threading
import time

import pytest

from studio.serving import progress
from studio.serving.jobs import MAX_ATTEMPTS, PlanJobs
from studio.serving.store import DataStore
from studio.serving.workers import TaskTimeout, WorkerDied, WorkerPool
from tests.waiting import wait_until

pytestmark = pytest.mark.slow  # (real worker pools, tasks that run into their time limits: make test-fast leaves them out)


def _hang(seconds: float) -> int:
    progress.stage("about to hang")
    time.sleep(seconds)  # (the behaviour under test: a task that outlasts its limit)
    return os.getpid()


def _pid() -> int:
    progress.stage("asked for its pid")
    return os.getpid()


def _parts(n: int, each: float) -> int:
    for k in range(n):
        progress.stage(f"part {k}")
        time.sleep(each)  # (the behaviour under test: parts that take this long)
    return n


def _fail() -> None:
    raise ValueError("bad input 42")


@pytest.fixture
def pool():
    p = WorkerPool(2, mp.get_context("forkserver"))
    yield p
    p.shutdown()


def _both_serving(pool) -> set[int]:
    """The pids of the pool's two workers, once both have served a task (a worker process starts
    with its first task, which on a loaded machine can take seconds)."""
    pids: set[int] = set()

    def both():
        pids.update(f.result(timeout=60) for f in [pool.submit(_hang, 0.3, timeout=60.0) for _ in range(2)])
        return len(pids) == 2 and set(pids)

    return wait_until(both, what="both workers serving")


def test_a_task_past_its_limit_is_stopped_and_only_it_fails(pool):
    before = _both_serving(pool)
    seen = []
    hung = pool.submit(_hang, 600.0, timeout=5.0, on_stage=seen.append)  # (the other worker serves the rest meanwhile)
    wait_until(lambda: seen, what="the hanging task to start on a worker")
    others = [pool.submit(_pid, timeout=30.0) for _ in range(4)]  # served by the other worker meanwhile
    with pytest.raises(TaskTimeout) as err:
        hung.result(timeout=120)  # stopped at its limit, not after its 600 s
    assert err.value.stage == "about to hang" and err.value.limit == 5.0
    assert "time limit of 5 s" in str(err.value) and "'about to hang'" in str(err.value)
    assert seen == ["about to hang"]
    pids = {f.result(timeout=60) for f in others}
    assert len(pids) == 1 and pids < before  # one worker took them all while the other hung
    assert {p.pid for p in pool.processes()} == pids  # the hung worker's process is gone
    # the killed worker was replaced: both slots serve again, one of them by a new process
    after = _both_serving(pool)
    assert pids < after and not (before - pids) & after
    assert {p.pid for p in pool.processes()} == after


def test_a_task_of_parts_has_the_limit_for_each_part_when_asked(pool):
    """``renew``: each announced part restarts the limit (a batch's tasks of one object), so 4 parts
    of 0.5 s pass a 1.5 s limit that the whole (2 s) would not."""
    _both_serving(pool)  # (the workers started: a limit does not count a worker's start)
    assert pool.submit(_parts, 4, 0.5, timeout=1.5, renew="part ").result(timeout=60) == 4
    with pytest.raises(TaskTimeout) as err:
        pool.submit(_parts, 4, 0.5, timeout=1.5).result(timeout=60)
    assert err.value.stage.startswith("part ") and err.value.limit == 1.5  # (part 2 unless the machine is busy)


def test_an_exception_in_a_task_is_its_result_and_the_worker_lives(pool):
    with pytest.raises(ValueError, match="bad input 42"):
        pool.submit(_fail).result(timeout=60)
    pid = pool.submit(_pid).result(timeout=60)
    assert pid in {p.pid for p in pool.processes()}


def test_shutdown_stops_a_hung_worker_at_once(pool):
    seen = []
    fut = pool.submit(_hang, 600.0, on_stage=seen.append)
    wait_until(lambda: seen, what="the task to hang in its worker")
    procs = pool.processes()
    assert procs
    stopper = threading.Thread(target=pool.shutdown, daemon=True)
    t0 = time.monotonic()
    stopper.start()
    stopper.join(timeout=120)  # (shutdown waiting on the task would take its 600 s)
    assert not stopper.is_alive(), "shutdown waited for the hung task"
    assert not any(p.is_alive() for p in procs)
    assert time.monotonic() - t0 <= 2.0  # the servers' promise (serving.stopping): stopped within 2 s
    with pytest.raises(WorkerDied):
        fut.result(timeout=10)


def test_a_plan_job_past_the_limit_ends_as_timeout_with_its_stage(tmp_path):
    store = DataStore(tmp_path)
    jobs = PlanJobs(store, workers=1, queue_size=2, timeout=0.5)  # (an H2G2 mug takes over a second)
    try:
        jid = jobs.submit({"object": "mug", "mode": "h2g2", "seed": 0})
        rec = jobs.wait(jid, 120)
        assert rec["state"] == "error" and rec["status"] == "timeout"
        assert isinstance(rec["stage"], str) and rec["stage"]
        assert "time limit of 0.5 s" in rec["error"] and rec["stage"] in rec["error"]
        assert not store.plan_path(jid).exists()
        jobs.timeout = 120.0  # the replaced worker plans the next job
        ok = jobs.wait(jobs.submit({"object": "mug", "mode": "direct", "seed": 0}), 120)
        assert ok["state"] == "done" and ok["status"] == "ok" and "stage" not in ok
    finally:
        jobs.shutdown()


def test_a_job_interrupted_twice_is_not_run_a_third_time(tmp_path):
    store = DataStore(tmp_path)
    now = time.time()
    twice, once = "a" * 32, "b" * 32
    store.write_job(twice, {"id": twice, "state": "running", "attempts": MAX_ATTEMPTS, "stage": "resting pose on the table",
                            "request": {"object": "mug", "mode": "direct", "seed": 0}, "created": now})
    store.write_job(once, {"id": once, "state": "running", "attempts": 1,
                           "request": {"object": "mug", "mode": "direct", "seed": 0}, "created": now - 1})
    jobs = PlanJobs(store, workers=1, queue_size=2, timeout=120)
    try:
        rec = store.read_job(twice)
        assert rec["state"] == "error" and "not run again" in rec["error"] and "resting pose" in rec["error"]
        again = jobs.wait(once, 120)
        assert again["state"] == "done" and again["attempts"] == 2
    finally:
        jobs.shutdown()
