"""A real uvicorn server on loopback: the body limit holds for Content-Length and chunked bodies, and
a burst of plan jobs at 4x the worker count loses none while /health keeps answering (its latency
is measured by ``bench/api.py``, not asserted here)."""

from __future__ import annotations

import socket
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import httpx
import pytest
import uvicorn

from studio.api import Settings, create_app
from studio.api.http import ProblemH11Protocol
from tests.waiting import wait_job, wait_until

pytestmark = pytest.mark.slow  # (real uvicorn servers and hstudio processes: make test-fast leaves them out)

API = "/api/v1"
WORKERS = 2
LIMIT = 1_000_000


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _boom():
    raise RuntimeError("a bug")


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    port = _free_port()
    app = create_app(Settings(data_dir=tmp_path_factory.mktemp("srv"), workers=WORKERS, queue_size=4 * WORKERS,
                              max_body_bytes=LIMIT))
    app.add_api_route("/boom", _boom)  # a bug in a route: the one way left to a 500
    srv = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning", http=ProblemH11Protocol))
    th = threading.Thread(target=srv.run, daemon=True)
    th.start()
    wait_until(lambda: srv.started, what="uvicorn to start")
    yield f"http://127.0.0.1:{port}"
    srv.should_exit = True
    th.join(timeout=30)


def test_binds_loopback_by_default():
    assert Settings().host == "127.0.0.1"


def test_body_limit_content_length(server):
    r = httpx.post(f"{server}{API}/grasps", content=b"x" * (LIMIT + 1), headers={"content-type": "application/json"})
    assert r.status_code == 413
    assert r.headers["content-type"].startswith("application/problem+json")
    assert str(LIMIT) in r.json()["detail"]


def test_body_limit_chunked(server):
    def chunks(total):
        yield b'--xyz\r\nContent-Disposition: form-data; name="mesh"; filename="big.stl"\r\n\r\n'
        sent = 0
        while sent < total:
            yield b"0" * 65536
            sent += 65536

    # no Content-Length: httpx sends a generator as Transfer-Encoding: chunked
    with httpx.Client() as c:
        r = c.post(f"{server}{API}/objects", content=chunks(3 * LIMIT),
                   headers={"content-type": "multipart/form-data; boundary=xyz"})
    assert r.status_code == 413, r.text
    assert "limit" in r.json()["detail"]
    # a chunked body under the limit goes through to validation
    with httpx.Client() as c:
        small = c.post(f"{server}{API}/grasps", content=iter([b'{"object": ', b'"nope"}']),
                       headers={"content-type": "application/json"})
    assert small.status_code == 404 and "valid" in small.json()["detail"]


def test_burst_of_plans_loses_none_and_health_keeps_answering(server):
    objects = ["mug", "cup", "book", "hammer", "scissors", "tv_remote", "mug", "cup"]
    assert len(objects) == 4 * WORKERS
    codes: list[int] = []
    stop = threading.Event()

    def poll_health():
        with httpx.Client(timeout=10) as c:
            while not stop.is_set():
                codes.append(c.get(f"{server}{API}/health").status_code)
                time.sleep(0.02)  # (the poller's pace: it waits for nothing)

    poller = threading.Thread(target=poll_health, daemon=True)
    poller.start()
    with ThreadPoolExecutor(len(objects)) as ex:
        subs = list(ex.map(lambda o: httpx.post(f"{server}{API}/plans", json={"object": o, "mode": "direct"},
                                                timeout=30), objects))
    assert [s.status_code for s in subs] == [202] * len(objects), [s.text for s in subs if s.status_code != 202]
    ids = [s.json()["id"] for s in subs]
    assert len(set(ids)) == len(ids)
    with httpx.Client() as c:
        states = {i: wait_job(c, f"{server}{API}/plans/{i}", timeout=240) for i in ids}
    stop.set()
    poller.join(timeout=5)
    assert all(s["state"] == "done" for s in states.values()), {i: s["state"] for i, s in states.items()}
    assert [states[i]["plan"]["object"]["name"] for i in ids] == objects  # each job its own plan
    listed = {p["id"] for p in httpx.get(f"{server}{API}/plans").json()}
    assert set(ids) <= listed
    assert len(codes) > 20 and set(codes) == {200}  # every poll during the burst was answered


def _descendants(pid: int) -> set[int]:
    """Every live process below ``pid`` (children, the forkserver's workers…), from /proc."""
    parents = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text()
                parents[int(d.name)] = int(stat.rsplit(")", 1)[1].split()[1])
            except (OSError, ValueError, IndexError):
                continue
    out, todo = set(), [pid]
    while todo:
        p = todo.pop()
        kids = [c for c, pp in parents.items() if pp == p]
        out.update(kids)
        todo += kids
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def _start_busy(tmp_path, command: str):
    """``hstudio serve`` / ``api`` on a fresh data folder with 2 workers, each planning an H2G2 job
    (running, in flight): (the process, its worker pids, the API url)."""
    import subprocess
    import sys

    api_port = _free_port()
    hstudio = str(Path(sys.executable).parent / "hstudio")
    args = (["serve", "--port", str(_free_port()), "--api-port", str(api_port)] if command == "serve"
            else ["api", "--port", str(api_port)])
    proc = subprocess.Popen([hstudio, *args, "--data-dir", str(tmp_path / "data"), "--workers", "2"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, cwd=tmp_path)
    url = f"http://127.0.0.1:{api_port}/api/v1"
    wait_until(lambda: httpx.get(f"{url}/health", timeout=2).status_code == 200, timeout=120, interval=0.2,
               ignore=(httpx.HTTPError,), what=f"hstudio {command} to answer /health")
    for obj in ("mug", "hammer", "tv_remote"):
        assert httpx.post(f"{url}/plans", json={"object": obj, "mode": "h2g2"}).status_code == 202
    wait_until(lambda: any(j["state"] == "running" and j.get("stage") for j in httpx.get(f"{url}/plans").json()),
               timeout=120, interval=0.1, what="a plan job running in a worker (in flight)")
    workers = wait_until(lambda: w if len(w := _descendants(proc.pid)) >= 3 else None, interval=0.1,
                         what="the forkserver and 2 workers")
    return proc, workers, url


STOP_BUDGET = 2.0  # [s] the promise: SIGTERM stops the server and every worker within this, whatever is in flight


def _slow_upload(url: str):
    """A request in flight that does not end by itself: an upload whose body is never finished."""
    import socket as so

    host, port = url.removeprefix("http://").split("/")[0].split(":")
    s = so.create_connection((host, int(port)), timeout=30)
    s.sendall(f"POST /api/v1/objects HTTP/1.1\r\nHost: {host}\r\nContent-Type: multipart/form-data; boundary=b\r\n"
              f"Content-Length: 900000\r\n\r\n--b\r\n".encode())
    return s


def _listening(url: str) -> bool:
    try:
        httpx.get(f"{url}/health", timeout=1)
    except httpx.ConnectError:
        return False
    except httpx.HTTPError:
        return True
    return True


@pytest.mark.parametrize("command", ["serve", "api"])
def test_sigterm_stops_the_server_and_every_worker(tmp_path, command):
    """``hstudio serve`` / ``api`` with its plan workers busy on jobs in flight and an upload that never
    ends: SIGTERM ends the server and every worker process within STOP_BUDGET (before: 40 s to more
    than 5 min, and 3-4 workers stayed alive, one on its job); the jobs stay unfinished in their
    records, for the next server."""
    import json
    import os
    import signal

    proc, workers, url = _start_busy(tmp_path, command)
    try:
        with _slow_upload(url):
            t0 = time.monotonic()
            proc.send_signal(signal.SIGTERM)
            proc.wait(timeout=60)
            wait_until(lambda: not [p for p in workers if _alive(p)], timeout=60, interval=0.02,
                       what="every worker process to end with the server")
            took = time.monotonic() - t0
        assert took <= STOP_BUDGET, f"stopped in {took:.2f} s, over the promised {STOP_BUDGET} s"
        jobs = [json.loads(p.read_text()) for p in (tmp_path / "data" / "jobs").glob("*.json")]
        assert len(jobs) == 3 and not [j for j in jobs if j["state"] == "error"]  # none failed by the stop
    finally:
        if proc.poll() is None:
            os.kill(proc.pid, signal.SIGKILL)


@pytest.mark.parametrize("command", ["serve", "api"])
def test_a_second_sigterm_exits_at_once(tmp_path, command):
    """While the first SIGTERM's stop waits for an upload in flight, a second SIGTERM forces the exit
    at once (status 128 + 15; before, it was ignored), workers included."""
    import os
    import signal

    proc, workers, url = _start_busy(tmp_path, command)
    try:
        with _slow_upload(url):
            proc.send_signal(signal.SIGTERM)
            wait_until(lambda: not _listening(url), timeout=30, interval=0.02, what="the server to stop listening")
            proc.send_signal(signal.SIGTERM)
            proc.wait(timeout=60)
            wait_until(lambda: not [p for p in workers if _alive(p)], timeout=60, interval=0.02,
                       what="every worker process to end with the server")
        assert proc.returncode == 128 + signal.SIGTERM, proc.returncode  # forced, not the graceful stop's 0
    finally:
        if proc.poll() is None:
            os.kill(proc.pid, signal.SIGKILL)


def test_workers_end_when_their_server_is_killed(tmp_path):
    """SIGKILL of the server (no handler runs): its workers notice and end by themselves, jobs in flight."""
    import os
    import signal

    proc, workers, _ = _start_busy(tmp_path, "api")
    try:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=60)
        wait_until(lambda: not [p for p in workers if _alive(p)], timeout=30, interval=0.05,
                   what="every worker process to end after its server was killed")
    finally:
        if proc.poll() is None:
            os.kill(proc.pid, signal.SIGKILL)


def _exchange(sock, request: bytes) -> tuple[int, dict, bytes]:
    """Send one HTTP/1.1 request on ``sock`` and read exactly its response: (status, headers, body)."""
    sock.sendall(request)
    buf = b""
    while b"\r\n\r\n" not in buf:
        chunk = sock.recv(65536)
        assert chunk, f"the server closed the connection; got {buf[:200]!r}"
        buf += chunk
    head, body = buf.split(b"\r\n\r\n", 1)
    lines = head.decode("latin-1").split("\r\n")
    headers = {k.strip().lower(): v.strip() for k, v in (line.split(":", 1) for line in lines[1:])}
    while len(body) < int(headers.get("content-length", 0)):
        chunk = sock.recv(65536)
        assert chunk, "the server closed the connection mid-body"
        body += chunk
    return int(lines[0].split()[1]), headers, body


def test_error_responses_keep_the_connection_alive(server):
    """404, 422, 409 and even a 500 (a bug in a route) are answered as problem+json on a connection
    that then serves the next request (before, after a 500 uvicorn closed it)."""
    import json
    import socket as so

    host, port = server.removeprefix("http://").split(":")
    with so.create_connection((host, int(port)), timeout=30) as s:
        def req(method, path, body=b"", ctype="application/json"):
            return (f"{method} {path} HTTP/1.1\r\nHost: {host}\r\nContent-Type: {ctype}\r\n"
                    f"Content-Length: {len(body)}\r\n\r\n").encode() + body

        for request, status in ((req("GET", f"{API}/objects/nope"), 404),
                                (req("POST", f"{API}/grasps", b'{"object": "mug", "top": -1}'), 422),
                                (req("DELETE", f"{API}/objects/mug"), 409),
                                (req("GET", "/boom"), 500)):
            got, headers, body = _exchange(s, request)
            assert got == status, body
            assert headers["content-type"].startswith("application/problem+json")
            assert json.loads(body)["detail"] and headers.get("connection") != "close"
            assert _exchange(s, req("GET", f"{API}/health"))[0] == 200  # the same connection, still open


def test_malformed_framing_is_answered_as_problem_json(server):
    import json
    import socket as so

    host, port = server.removeprefix("http://").split(":")
    for bad in (b"POST /api/v1/grasps HTTP/1.1\r\nHost: x\r\nContent-Length: ten\r\n\r\n",
                b"POST /api/v1/grasps HTTP/1.1\r\nHost: x\r\nContent-Length: 5\r\nContent-Length: 7\r\n\r\nabcde",
                b"GARBAGE\x00 / HTTP/9\r\n\r\n"):
        with so.create_connection((host, int(port)), timeout=30) as s:
            status, headers, body = _exchange(s, bad)
        assert status == 400 and headers["content-type"] == "application/problem+json", (bad, headers, body)
        assert "malformed HTTP request" in json.loads(body)["detail"]


def test_concurrent_uploads_of_one_name_store_one_and_refuse_the_rest(server):
    """12 uploads of the same name at once: one 201, eleven 409 (before: a 500 'Directory not
    empty' from the race of renames), and the stored object loads."""
    import trimesh

    body = trimesh.creation.box([0.05, 0.06, 0.07]).export(file_type="stl")

    def up(_):
        return httpx.post(f"{server}{API}/objects", files={"mesh": ("crate.stl", body)}, data={"name": "twin"},
                          timeout=120)

    with ThreadPoolExecutor(12) as ex:
        rs = list(ex.map(up, range(12)))
    codes = sorted(r.status_code for r in rs)
    assert codes == [201] + [409] * 11, [(r.status_code, r.text[:120]) for r in rs]
    assert all(r.headers["content-type"].startswith("application/problem+json") for r in rs if r.status_code == 409)
    assert httpx.get(f"{server}{API}/objects/twin").json()["faces"] == 12
    assert httpx.delete(f"{server}{API}/objects/twin").status_code == 204
