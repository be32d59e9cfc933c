"""One browser's studio session: its own scene, selection, zones, plan and timeline.

Everything is drawn on the client's own scene and GUI (``client.scene``, ``client.gui``), so several
browsers never see each other's state. Planning goes through the shared job pool: a browser that
disconnects mid-plan loses nothing — the plan finishes, is stored, and can be opened again.

The session only composes its parts and routes what one part changes to the others.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import viser

from .annotation_editor import AnnotationEditor
from .camera import CameraControls
from .context import SessionContext
from .grasp_explorer import GraspExplorer
from .plan_panel import PlanPanel
from .scene_editor import SceneEditor
from .scene_panel import ScenePanel
from .scene_view import SceneView
from .stage import Stage
from .timeline import PlanTimeline
from .zone_editor import ZoneEditor

if TYPE_CHECKING:
    from .server import Studio


class Session:
    """A client's state and GUI, in parts:

    - ``stage`` (Stage): what is planned — ``robot``, ``object_name``, ``obj``, ``T_obj``, the person;
    - ``view`` (SceneView): the drawn world; ``view.robot.q`` is the robot's drawn configuration;
    - ``scene`` (ScenePanel): robot, scene and object choices, uploads, drag handles;
    - ``grasps`` (GraspExplorer): ``cands``, ``scored``, ``shown`` (indices drawn), ``selected``;
    - ``zones`` (ZoneEditor): ``zones``, the receiver zones marked on the object;
    - ``plans`` (PlanPanel): ``job_id``, ``status``; ``timeline`` (PlanTimeline): ``doc`` (the plan
      shown), ``replay``, ``t``, ``playing``.
    """

    def __init__(self, studio: Studio, client: viser.ClientHandle):
        self.client = client
        self.ctx = SessionContext(client, closed=lambda: studio.closed(client))
        client.gui.configure_theme(control_width="large")
        client.gui.add_markdown("**Handover Studio** — grasp sites scored by GC5, direct and H2G2 handovers")
        self.stage = Stage(studio.store, studio.scene, studio.default_object)
        self.view = SceneView(self.ctx, self.stage, studio.robot_meshes,
                              on_object_click=lambda ev: self.zones.on_object_click(ev))
        self.scene = ScenePanel(self.ctx, self.stage, robots=studio.robot_choices(),
                                scene_names=studio.scene_names(), on_robot=self._robot_changed,
                                on_object=self._object_changed, on_object_moved=self._object_moved,
                                on_human_moved=self._human_moved)
        self.grasps = GraspExplorer(self.ctx, self.stage, zones=lambda: self.zones.zones)
        self.zones = ZoneEditor(self.ctx, self.stage, on_mode=self.grasps.set_zone_mode,
                                on_change=self._clear_plan)
        self.view.followers.append(self.zones.place)  # zones ride on the object during a replay
        self.plans = PlanPanel(self.ctx, self.stage, self.view, zones=lambda: self.zones.zones,
                               submit=lambda request: studio.jobs().submit(request),
                               use_plan=self.scene.adopt, on_shown=self.grasps.set_plan_shown)
        self.timeline: PlanTimeline = self.plans.timeline
        self.annotator = AnnotationEditor(self.ctx, self.stage, effects=self._part_effects,
                                          on_changed=self._draft_changed, on_saved=self._annotation_saved)
        self.editor = SceneEditor(self.ctx, self.stage, on_changed=self.scene.object_set,
                                  on_saved=lambda name: self._scene_saved(studio, name))
        self.camera = CameraControls(self.ctx, self.stage, studio.robot_meshes, selected_tcp=self.grasps.selected_tcp)
        framing = self.camera.framing()
        self.camera.look(*framing)
        studio.set_reset_view(*framing)
        self.scene.object_set()
        self.view.robot.draw(self.stage.robot, self.stage.robot.home())

    # ---- what one part changes, the others follow -------------------------------------------
    def _object_changed(self) -> None:
        self.zones.load()
        self.grasps.reset()
        self._clear_plan()
        self.view.draw()
        if hasattr(self, "editor"):  # (not while the session is being built)
            self.editor.refresh()
            if self.annotator.draft is not None and self.annotator.draft.name != self.stage.obj.name:
                self.annotator.cb_mode.value = False  # another object: its own annotation, not this draft

    def _part_effects(self, draft) -> dict:
        """What each part of the annotation being edited does to the computed grasp candidates."""
        from ..objects.annotate import part_effects

        g = self.grasps
        return {} if g.cands is None or g.scored is None else part_effects(draft, g.cands, g.scored)

    def _draft_changed(self, draft) -> None:
        """The annotation being edited: the markers scored against it (new units: new candidates needed)."""
        if draft.units != self.stage.obj.units:
            self.grasps.reset()
        else:
            self.grasps.rescore(draft)

    def _annotation_saved(self, name: str) -> None:
        """The saved object.yaml is the object now (the workspace's shadows a built-in one)."""
        self.scene.dd_object.options = self.stage.store.object_names()
        if self.scene.dd_object.value == name:
            self.scene.set_object(name)
        else:
            self.scene.dd_object.value = name

    def _scene_saved(self, studio, name: str) -> None:
        """A scene saved by the editor: offered in the Scene dropdown and chosen (read from its file)."""
        self.scene.dd_scene.options = studio.scene_names()
        self.scene.choose_scene(name)

    def _robot_changed(self) -> None:
        self._clear_plan()
        self.grasps.reset()
        self.view.draw()
        self.view.robot.draw(self.stage.robot, self.stage.robot.home())
        if hasattr(self, "camera"):  # (not while the session is being built)
            self.camera.frame_all()  # a robot of another size: it and the person framed again

    def _object_moved(self) -> None:
        self.view.draw_object(self.stage.T_obj)
        self.zones.draw()
        self.grasps.draw()
        self._clear_plan()

    def _human_moved(self) -> None:
        self.view.draw_human()
        self._clear_plan()

    def open(self, intent: dict) -> None:
        """Open what a link asked for: {'plan': job id} (shown where it was made) or {'object': name}."""
        if intent.get("plan"):
            self.plans.load_plan_text(self.stage.store.plan_text(intent["plan"]))
        elif intent.get("object"):
            self.scene.dd_object.value = intent["object"]

    def _clear_plan(self) -> None:
        self.plans.clear()

    def stop(self) -> None:
        """The browser left: stop playing."""
        self.timeline.playing = False
