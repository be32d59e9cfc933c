"""The 3D studio's viser server: one ``Session`` per browser tab, over a data store and a plan-job
pool it is given (``studio.serving.launch`` gives it the REST API's, so both shells share them)."""

from __future__ import annotations

import logging
import os
import threading
import time

import viser

from ..serving.services import Services
from . import guard, viser_loop
from .session import Session

log = logging.getLogger(__name__)


class Studio:
    """The viser server and its sessions, over the process's ``services``: its data store, its
    workspace, and ``jobs()`` the plan-job pool (started on first use by whoever owns it); ``host``
    and ``port`` are the studio's own (port 0: any free one)."""

    def __init__(self, services: Services, *, host: str = "127.0.0.1", port: int = 8080, default_object: str = "mug",
                 access: guard.Access | None = None):
        viser_loop.install()  # (before the server: its message buffers wake on its loop, whoever sets a handle)
        self.store, self.jobs, self.workspace = services.store, services.jobs, services.workspace
        self.host = host
        self.default_object = default_object
        self._scenes: dict = {}
        self._meshes: dict = {}
        self._cache_lock = threading.Lock()
        self.sessions: dict[int, Session] = {}
        self._gone: set[int] = set()
        self._stopped = threading.Event()
        self._pending: tuple[float, dict] | None = None  # (expiry, intent) for the next tab
        self._pending_lock = threading.Lock()  # two tabs connecting at once: one of them takes it
        self._reset_view_set = False
        with guard.guarding(access or guard.Access(bind=host)):  # Host, token and Origin checked (viewer/guard.py)
            self.server = viser.ViserServer(host=host, port=port, label="Handover Studio", verbose=False)
        self.port = self.server.get_port()
        self.server.on_client_connect(self._connect)
        self.server.on_client_disconnect(self._disconnect)
        threading.Thread(target=self._watch_plans, daemon=True, name="stored-plans").start()

    @property
    def url(self) -> str:
        return f"http://{self.host}:{self.port}"

    # shared, read-only caches ------------------------------------------------------------------
    def scene(self, name: str):
        from ..world.scene import load_scene

        entry = self.workspace.named("scenes").get(name)
        try:  # a scene file saved again (the scene editor, the user) is read again
            key = (name, entry[1].stat().st_mtime_ns) if entry else (name, 0)
        except OSError:
            key = (name, 0)
        with self._cache_lock:
            if key not in self._scenes:
                for old in [k for k in self._scenes if k[0] == name]:  # the file's earlier content
                    del self._scenes[old]
                self._scenes[key] = load_scene(name, self.workspace)
            return self._scenes[key]

    def robot_meshes(self, robot):
        """[(shape name, trimesh in the shape frame, group)] of the robot's links (grippers apart)."""
        from .geometry import shape_mesh

        with self._cache_lock:
            if robot.name not in self._meshes:
                import trimesh

                display = robot.meta.get("display", {})  # URDF robots: their meshes, not the hulls checked
                self._meshes[robot.name] = [
                    (name, trimesh.Trimesh(*display[name], process=False) if name in display else shape_mesh(geom), group)
                    for name, _, _, geom, group in robot.shapes if "/gripper/" not in name]
            return self._meshes[robot.name]

    def robot_names(self):
        """The robots a tab offers: those that can load here (not Panda and Baxter without the
        ``robots`` extra, whose URDFs it installs)."""
        return [n for n, why in self.robot_choices().items() if why is None]

    def robot_choices(self) -> dict:
        """Every robot of the library and the workspace -> None, or why it cannot load here."""
        from ..robots import robot_names, unavailable

        return {n: unavailable(n, self.workspace) for n in robot_names(self.workspace)}

    def scene_names(self):
        from ..world.scene import scene_names

        return scene_names(self.workspace)

    def set_reset_view(self, position, look_at) -> None:
        """Where viser's *Reset view* goes: the first tab's framing of the robot and the person (set
        once; every tab shares it)."""
        if not self._reset_view_set:
            cam = self.server.initial_camera
            cam.position, cam.look_at, cam.up = tuple(position), tuple(look_at), (0.0, 0.0, 1.0)
            self._reset_view_set = True

    # sessions ------------------------------------------------------------------------------------
    def open_next(self, intent: dict, ttl: float = 30.0) -> None:
        """The next tab that connects within ``ttl`` [s] opens ``intent``: {'object': name} or
        {'plan': job id} (the web pages' "open in the studio" links; a browser cannot hand its URL's
        query to a viser session)."""
        with self._pending_lock:
            self._pending = (time.monotonic() + ttl, dict(intent))

    def _connect(self, client: viser.ClientHandle):
        with self._pending_lock:  # (first: the tab that connected first takes it, however long it takes to build)
            pending, self._pending = self._pending, None
        s = self.sessions[client.client_id] = Session(self, client)
        if pending is not None and time.monotonic() < pending[0]:
            s.ctx.guard(lambda: s.open(pending[1]))

    def _disconnect(self, client: viser.ClientHandle):
        self._gone.add(client.client_id)
        s = self.sessions.pop(client.client_id, None)
        if s is not None:
            s.stop()

    def closed(self, client) -> bool:
        return client.client_id in self._gone

    def _watch_plans(self, period: float = 1.0) -> None:
        """Every tab's *Stored plans* follow the data folder: a plan finished by another tab, by the
        API or imported anywhere is listed within ``period`` [s], without a reload."""
        jobs, seen = self.store.root / "jobs", None
        while not self._stopped.wait(period):
            try:
                now = sorted((e.name, e.stat().st_mtime_ns) for e in os.scandir(jobs))
            except OSError:
                continue
            if now == seen:
                continue
            seen = now
            for s in list(self.sessions.values()):
                if self.closed(s.client):  # (left since the copy: its handles reach nobody)
                    continue
                try:
                    s.ctx.guard(s.plans.refresh_stored)
                except Exception:  # noqa: BLE001 - told to that tab; the others are still refreshed
                    log.exception("refreshing the stored plans of a tab")

    def stop(self):
        self._stopped.set()
        self.server.stop()
