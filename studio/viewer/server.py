"""``hstudio serve``: the 3D studio (viser) and the REST API (uvicorn, in a thread) in one process,
sharing one data folder and one planner pool. Both bind 127.0.0.1 unless told otherwise."""

from __future__ import annotations

import threading
import time

import viser

from ..api import Settings, create_app
from .session import Session


class Studio:
    """The viser server and its sessions (one per browser tab)."""

    def __init__(self, settings: Settings, port: int = 8080, default_object: str = "mug"):
        self.settings = settings
        self.app = create_app(settings)
        self.store = self.app.state.store
        self.jobs = self.app.state.jobs_factory
        self.default_object = default_object
        self._scenes: dict = {}
        self._meshes: dict = {}
        self._cache_lock = threading.Lock()
        self.sessions: dict[int, Session] = {}
        self._gone: set[int] = set()
        self.server = viser.ViserServer(host=settings.host, port=port, label="Handover Studio", verbose=False)
        self.port = self.server.get_port()
        self.server.on_client_connect(self._connect)
        self.server.on_client_disconnect(self._disconnect)
        self.app.state.studio_url = self.url
        self._api_server = None

    @property
    def url(self) -> str:
        return f"http://{self.settings.host}:{self.port}"

    # shared, read-only caches ------------------------------------------------------------------
    def scene(self, name: str):
        from ..scene import load_scene

        with self._cache_lock:
            if name not in self._scenes:
                self._scenes[name] = load_scene(name)
            return self._scenes[name]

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
        from ..robots import robot_names

        return robot_names()

    def scene_names(self):
        from ..scene import scene_names

        return scene_names()

    # sessions ------------------------------------------------------------------------------------
    def _connect(self, client: viser.ClientHandle):
        self.sessions[client.client_id] = Session(self, client)

    def _disconnect(self, client: viser.ClientHandle):
        self._gone.add(client.client_id)
        s = self.sessions.pop(client.client_id, None)
        if s is not None:
            s.playing = False

    def closed(self, client) -> bool:
        return client.client_id in self._gone

    # the API next to it ------------------------------------------------------------------------
    def start_api(self) -> str:
        import uvicorn

        cfg = uvicorn.Config(self.app, host=self.settings.host, port=self.settings.port, log_level="warning")
        self._api_server = uvicorn.Server(cfg)
        th = threading.Thread(target=self._api_server.run, daemon=True, name="api")
        th.start()
        t_end = time.monotonic() + 30
        while not self._api_server.started:
            if not th.is_alive() or time.monotonic() > t_end:
                raise RuntimeError(f"the API could not start on {self.settings.host}:{self.settings.port} "
                                   "(is the port taken? set --api-port)")
            time.sleep(0.05)
        port = self._api_server.servers[0].sockets[0].getsockname()[1]
        self.api_url = f"http://{self.settings.host}:{port}"
        return self.api_url

    def stop(self):
        if self._api_server is not None:
            self._api_server.should_exit = True
        self.server.stop()
        try:
            self.jobs().shutdown()
        except Exception:  # noqa: BLE001
            pass


def serve(settings: Settings, port: int = 8080, block: bool = True) -> Studio:
    studio = Studio(settings, port=port)
    studio.start_api()
    return studio
