"""Handle updates from many threads at once reach a real viser client, and viser's message buffers
are woken on viser's own event loop only (studio/viewer/viser_loop.py, issue 26 finding 7).

The client is a real websocket on loopback speaking viser's wire format (what the browser sends
first: its camera; what it receives: zstd-compressed msgpack windows)."""

from __future__ import annotations

import asyncio
import threading
import time

import msgspec
import pytest
import viser
import zstandard
from viser import _messages
from viser.infra._async_message_buffer import AsyncMessageBuffer
from websockets.sync.client import connect

from studio.viewer import viser_loop
from tests.waiting import wait_until

THREADS, EACH = 16, 40


@pytest.fixture
def set_threads(monkeypatch):
    """Every ``asyncio.Event.set`` that really runs: [(event, thread id)]."""
    calls: list[tuple[asyncio.Event, int]] = []
    real = asyncio.Event.set

    def recording(self):
        calls.append((self, threading.get_ident()))
        real(self)

    monkeypatch.setattr(asyncio.Event, "set", recording)
    return calls


def _loop_thread(loop: asyncio.AbstractEventLoop) -> int:
    async def ident():
        return threading.get_ident()

    return asyncio.run_coroutine_threadsafe(ident(), loop).result(timeout=10)


def _connect_client(server: viser.ViserServer):
    """A websocket client of ``server`` that has said where its camera is (viser's 'connected'):
    (the websocket, its ClientHandle)."""
    handles: list[viser.ClientHandle] = []
    server.on_client_connect(handles.append)
    ws = connect(f"ws://127.0.0.1:{server.get_port()}", subprotocols=[f"viser-v{viser.__version__}"])
    cam = _messages.ViewerCameraMessage(wxyz=(1.0, 0.0, 0.0, 0.0), position=(1.0, 1.0, 1.0), fov=1.0, near=0.01,
                                        far=100.0, image_height=240, image_width=320, look_at=(0.0, 0.0, 0.0),
                                        up_direction=(0.0, 0.0, 1.0))
    ws.send(msgspec.msgpack.encode(cam.as_serializable_dict([])))
    return ws, wait_until(lambda: handles, timeout=30, what="viser to see the client")[0]


def _received_frames(ws, want: set[str], timeout: float = 60.0) -> set[str]:
    """Names of the frames the client received, read until ``want`` is among them or ``timeout`` [s]."""
    got: set[str] = set()
    dz, deadline = zstandard.ZstdDecompressor(), time.monotonic() + timeout
    while not want <= got and time.monotonic() < deadline:
        try:
            raw = ws.recv(timeout=max(0.1, deadline - time.monotonic()))
        except TimeoutError:
            break
        size, packed = int.from_bytes(raw[:8], "little"), int.from_bytes(raw[8:16], "little")
        window = msgspec.msgpack.decode(dz.decompress(raw[16:16 + packed], max_output_size=size))
        got |= {m["name"] for m in window["messages"] if m.get("type") == "FrameMessage"}
    return got


def test_updates_from_many_threads_all_arrive_and_the_buffers_are_woken_on_the_loop_only(set_threads):
    """16 threads at once add 40 frames each, half on the client's scene, half on the shared scene:
    the client receives all 640, and every wake of a message buffer ran on viser's loop thread
    (before, each push set the buffer's asyncio.Event on the pushing thread)."""
    viser_loop.install()
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        ws, client = _connect_client(server)
        loop_thread = _loop_thread(server.get_event_loop())
        start = threading.Barrier(THREADS)

        def work(k: int) -> None:
            scene = client.scene if k % 2 else server.scene
            start.wait()
            for j in range(EACH):
                scene.add_frame(f"/t{k}/{j}", show_axes=False)

        workers = [threading.Thread(target=work, args=(k,)) for k in range(THREADS)]
        for t in workers:
            t.start()
        for t in workers:
            t.join()
        want = {f"/t{k}/{j}" for k in range(THREADS) for j in range(EACH)}
        got = _received_frames(ws, want)
        assert want <= got, f"{len(want - got)} of {len(want)} updates never arrived"
        ws.close()
        wakes = [who for ev, who in set_threads if isinstance(ev, viser_loop.LoopEvent)]
        assert wakes, "no message buffer was woken: the buffers are not the studio's LoopEvent"
        off_loop = [who for who in wakes if who != loop_thread]
        assert not off_loop, f"{len(off_loop)} of {len(wakes)} wakes ran off viser's loop thread"
    finally:
        server.stop()


def test_the_viser_internals_it_relies_on_are_there():
    """viser_loop.install() swaps the ``message_event`` of each AsyncMessageBuffer made after it for
    a LoopEvent of the buffer's ``event_loop``: those names must still exist (viser 1.1.1)."""
    viser_loop.install()
    assert viser_loop.installed()
    assert {"event_loop", "message_event"} <= set(AsyncMessageBuffer.__dataclass_fields__)
    loop = asyncio.new_event_loop()
    try:
        buf = AsyncMessageBuffer(loop, persistent_messages=False)
        assert isinstance(buf.message_event, viser_loop.LoopEvent) and buf.message_event.home is loop
    finally:
        loop.close()
    buf.message_event.set()  # from a thread, on a closed loop: nobody to wake, no error


def test_viser_still_sets_its_buffer_event_on_the_pushing_thread(set_threads):
    """What viser_loop works around, on the installed viser: a push from a worker thread sets the
    buffer's plain asyncio.Event right there. When this fails, viser wakes its buffers on its loop
    by itself (its main branch does): studio/viewer/viser_loop.py can go."""
    loop = asyncio.new_event_loop()
    runner = threading.Thread(target=loop.run_forever, daemon=True)
    runner.start()
    try:
        buf = AsyncMessageBuffer(loop, persistent_messages=False)
        buf.message_event = asyncio.Event()  # viser's own, as without install()
        pusher = threading.Thread(target=buf.push, args=(_messages.SetSceneNodeVisibilityMessage("/x", True),))
        pusher.start()
        pusher.join()
        wait_until(lambda: any(ev is buf.message_event and who == runner.ident for ev, who in set_threads),
                   timeout=10, what="viser's own wake on the loop")
        assert any(ev is buf.message_event and who == pusher.ident for ev, who in set_threads), (
            "viser 1.1.1 set the event on the pushing thread; this viser does not: drop studio/viewer/viser_loop.py")
    finally:
        loop.call_soon_threadsafe(loop.stop)
        runner.join(10)
        loop.close()
