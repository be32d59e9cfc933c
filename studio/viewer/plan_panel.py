"""The Plan folder: submit the stage as a plan job to the shared pool and follow it, show a plan
(made here, imported, or stored by any browser or the API) with its funnel, export it."""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Callable

import numpy as np

from ..errors import StudioError
from ..world.zones import Zone
from .context import SessionContext
from .scene_view import SceneView
from .stage import Stage
from .timeline import PlanTimeline

MODES = ("auto", "direct", "h2g2")


class PlanPanel:
    """``job_id`` of the last job submitted, ``status`` ('ready' | 'planning'); the shown plan and
    its replay are the ``timeline``'s. ``submit(request) -> job id`` queues a plan job;
    ``use_plan(doc)`` puts the stage where a plan was made (its scene, robot, object, person) or
    raises a StudioError saying why it cannot; ``on_shown(bool)`` says whether a plan is on screen."""

    def __init__(self, ctx: SessionContext, stage: Stage, view: SceneView, zones: Callable[[], list[Zone]], *,
                 submit: Callable[[dict], str], use_plan: Callable[[object], None], on_shown: Callable[[bool], None]):
        self.ctx, self.stage, self._zones = ctx, stage, zones
        self._submit, self._use_plan, self._on_shown = submit, use_plan, on_shown
        self.job_id: str | None = None
        self.status = "ready"
        self._stored_ids: dict[str, str] = {}  # label -> job id
        gui, on = ctx.gui, ctx.on
        with gui.add_folder("Plan"):
            self.dd_mode = gui.add_dropdown("Mode", MODES, initial_value="auto")
            self.bt_plan = gui.add_button("Plan", color="green")
            self.pb = gui.add_progress_bar(0.0, visible=False, animated=True)
            self.md_plan = gui.add_markdown("")
            self.timeline = PlanTimeline(ctx, stage, view)
            self.bt_export = gui.add_button("Export plan JSON", disabled=True)
            self.up_plan = gui.add_upload_button("Import plan JSON", mime_type="application/json")
            self.dd_stored = gui.add_dropdown("Stored plans", ("(none)",), initial_value="(none)")
            self.bt_open = gui.add_button("Open stored plan")
        self.refresh_stored()
        self.bt_plan.on_click(on(self.plan))
        self.bt_export.on_click(on(self.export))
        self.up_plan.on_upload(on(self._on_import))
        self.bt_open.on_click(on(self._open_stored))

    def request(self) -> dict:
        return self.stage.plan_request(self.dd_mode.value, self._zones())

    def plan(self) -> None:
        """Submit a plan job (the shared pool) and follow it in the background."""
        if self.status == "planning":
            raise StudioError("a plan is running for this browser; wait for it")
        if self.stage.edited:
            raise StudioError("the scene has edits that are not saved: save it (Edit scene → Save) and the "
                              "planner plans in it")
        self.job_id = self._submit(self.request())
        self.status = "planning"
        self.bt_plan.disabled = True
        self.pb.visible, self.pb.value = True, 5.0
        self.md_plan.content = self._planning(self.job_id)
        threading.Thread(target=self._follow, args=(self.job_id,), daemon=True).start()

    def _planning(self, job_id: str, stage: str = "") -> str:
        return f"planning ({self.dd_mode.value})… job `{job_id[:8]}`" + (f": {stage}" if stage else "")

    def _follow(self, job_id: str) -> None:
        store, t0, stage = self.stage.store, time.monotonic(), None
        while (rec := store.read_job(job_id))["state"] not in ("done", "error"):
            if self.ctx.closed():
                return  # the browser left; the job goes on and its plan is stored
            self.pb.value = min(95.0, 5 + 90 * (1 - np.exp(-(time.monotonic() - t0) / 4)))
            if rec.get("stage") and rec["stage"] != stage:  # where the planner is (studio.progress)
                stage = rec["stage"]
                self.md_plan.content = self._planning(job_id, stage)
            time.sleep(0.1)
        if self.ctx.closed():
            return  # the plan is stored; nobody is left to show it to
        with self.ctx.lock:
            self.pb.visible = False
            self.bt_plan.disabled = False
            self.status = "ready"
            if rec["state"] == "error":
                self.md_plan.content = f"**{'timeout' if rec.get('status') == 'timeout' else 'error'}**: {rec.get('error')}"
                return
            self.refresh_stored()
            self.load_plan_text(store.plan_text(job_id))

    def load_plan_text(self, text: str) -> None:
        """Show a plan JSON document: the stage switched to where it was made (scene, robot, object,
        person), its status, funnel and motion."""
        from ..planner.plan_json import load_plan
        from ..planner.referee import validate_plan

        doc = load_plan(text)
        self._use_plan(doc)
        self.md_plan.content = _summary(doc, validate_plan(doc, workspace=self.stage.store.workspace))
        self._on_shown(True)
        self.timeline.show(doc)
        self.bt_export.disabled = False

    def clear(self) -> None:
        """The stage changed: the shown plan no longer belongs to it."""
        had_plan = self.timeline.doc is not None
        self.timeline.clear()
        self.bt_export.disabled = True
        self.md_plan.content = ""
        if had_plan:
            self._on_shown(False)

    # ---- files --------------------------------------------------------------------------------
    def export(self) -> None:
        doc = self.timeline.doc
        if doc is None:
            raise StudioError("no plan to export: plan first, or import one")
        self.ctx.client.send_file_download(f"plan-{doc.object.name}-{doc.mode}.json",
                                           (doc.model_dump_json(indent=1) + "\n").encode(), save_immediately=True)

    def _on_import(self) -> None:
        f = self.up_plan.value
        try:
            text = f.content.decode("utf-8")
            json.loads(text)
        except (UnicodeDecodeError, ValueError):
            raise StudioError(f"{f.name}: not a JSON file") from None
        self.load_plan_text(text)
        doc = self.timeline.doc
        self.ctx.notify("Imported", f"{f.name}: {doc.status}, {len(doc.segments)} segments")

    def refresh_stored(self) -> None:
        """The 50 newest finished jobs of the data folder (this browser's, others', the API's), each
        by its own summary: object, robot, mode, status, when and how long it took."""
        recs = [r for r in self.stage.store.jobs() if r.get("state") == "done"][:50]
        labels = [stored_label(r) for r in recs]
        self._stored_ids = dict(zip(labels, (r["id"] for r in recs)))
        options = labels or ["(none)"]
        if list(self.dd_stored.options) != options:
            keep = self.dd_stored.value
            self.dd_stored.options = options
            if keep in options:
                self.dd_stored.value = keep

    def _open_stored(self) -> None:
        v = self.dd_stored.value
        if v not in self._stored_ids:
            raise StudioError("no stored plan chosen" if self._stored_ids else "no stored plan yet")
        self.load_plan_text(self.stage.store.plan_text(self._stored_ids[v]))


def stored_label(rec: dict) -> str:
    """A stored plan in one line: 'mug · humanoid · direct ok · 14:02:11 (1.4 s) · 3f2a9c'."""
    req = rec.get("request") or {}
    obj = rec.get("object") or req.get("object") or "?"
    robot = rec.get("robot") or req.get("robot") or "(scene's robot)"
    when = time.strftime("%H:%M:%S", time.localtime(rec.get("finished") or rec.get("created") or 0))
    took = f" ({rec['planning_time']:.1f} s)" if rec.get("planning_time") is not None else ""
    how = "imported" if req.get("imported") else ""
    return (f"{obj} · {robot} · {rec.get('mode') or '?'} {rec.get('status') or ''} · {when}{took}"
            f"{' · ' + how if how else ''} · {rec['id'][:6]}")


def _summary(doc, problems: list[str]) -> str:
    """Markdown: mode, status and reason, the rule that chose the mode, replay problems, the funnel."""
    funnel = "\n".join(f"- {f.name}: " + ", ".join(f"{c.label} {c.n}" for c in f.counts)
                       + ("; died: " + ", ".join(f"{v} {k}" for k, v in f.died.items()) if f.died else "")
                       for f in doc.funnel[:14])
    colour = "green" if doc.status == "ok" else "red"
    return (f"mode **{doc.mode}**, status <span style='color:{colour}'>**{doc.status}**</span>"
            + (f" — {doc.reason}" if doc.reason else "") + f"\n\n_{doc.mode_rule}_"
            + (f"\n\n⚠ replay: {'; '.join(problems[:3])}" if problems else "")
            + f"\n\n**funnel**\n{funnel}")
