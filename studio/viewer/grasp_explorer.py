"""The Grasps folder: one arm's grasp candidates, scored by GC5 the way the planner scores them,
drawn as markers coloured by a term; clicking one shows its scores."""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from ..gc5 import TERMS
from ..world.zones import Zone
from .context import SessionContext, wxyz
from .geometry import REASON_COLOURS, gripper_mesh, legend_html, reasons_html, viridis
from .stage import Stage

COLOUR_BY = ("total", *TERMS)


class GraspExplorer:
    """``cands`` (GraspCandidates) and ``scored`` (ScoredGrasps) of the arm ``dd_arm`` names, None
    until computed; ``shown`` (K,) candidate indices drawn as markers; ``selected`` the clicked one.
    Markers sit at the object's pose; a shown plan hides them unless ``cb_keep``, zone mode always."""

    def __init__(self, ctx: SessionContext, stage: Stage, zones: Callable[[], list[Zone]]):
        self.ctx, self.stage, self._zones = ctx, stage, zones
        self.cands = self.scored = None
        self.orientation = ""
        self.shown = np.zeros(0, int)
        self.selected: int | None = None
        self.markers = None  # the batched-mesh handle, while drawn
        self._plan_shown = self._zone_mode = False
        self._build()

    def _build(self) -> None:
        gui, on = self.ctx.gui, self.ctx.on
        with gui.add_folder("Grasps"):
            arms = tuple(self.stage.robot.arms)
            self.dd_arm = gui.add_dropdown("Arm", arms, initial_value=arms[0],
                                           hint="the planner's grasps for this arm (first: the arm it tries first)")
            self.bt_grasps = gui.add_button("Compute grasps", color="blue")
            self.dd_colour = gui.add_dropdown("Colour by", COLOUR_BY, initial_value="total")
            self.sl_top = gui.add_slider("Top N", 1, 500, 1, 40)
            self.cb_infeasible = gui.add_checkbox("Show infeasible", False)
            self.cb_keep = gui.add_checkbox("Keep them with a plan", False,
                                            hint="grasp markers stay (at the start pose) while a plan is shown")
            self.sl_w = {t: gui.add_slider(f"w {t}", 0.0, 3.0, 0.1, 1.0) for t in TERMS}
            self.html_legend = gui.add_html("")
            self.md_grasp = gui.add_markdown("")
            self.md_funnel = gui.add_markdown("")
        self.bt_grasps.on_click(on(self.compute))
        for w in (self.dd_colour, self.sl_top, self.cb_infeasible, self.cb_keep):
            w.on_update(on(self.draw))
        for s in self.sl_w.values():
            s.on_update(on(self._reweight))

    # ---- what is computed ---------------------------------------------------------------------
    def reset(self) -> None:
        """A new object or robot: no grasps yet; the arm the planner tries first."""
        from ..planner.grasp_policy import default_arm

        self.cands = self.scored = None
        self.unselect()
        self.dd_arm.options = tuple(self.stage.robot.arms)
        self.dd_arm.value = default_arm(self.stage.planning_scene(), self.stage.planned_name)
        self.md_grasp.content = self.md_funnel.content = ""
        self.draw()

    def compute(self) -> None:
        """The planner's grasp policy for the chosen arm, at the object's pose in the planning scene."""
        from ..planner.grasp_policy import arm_grasps

        t0 = time.perf_counter()
        got = arm_grasps(self.stage.planning_scene(), self.stage.planned_name, self.dd_arm.value,
                         zones=[z.as_part() for z in self._zones()], config=self.stage.store.config, seed=0,
                         weights=self.weights())
        dt = time.perf_counter() - t0
        self.cands, self.scored, self.orientation = got.candidates, got.scored, got.orientation
        self.unselect()
        self.draw()
        rows = "\n".join(f"| {s.name} | {s.entered} | {s.survived} | "
                         + ", ".join(f"{v} {k}" for k, v in s.died.items()) + " |" for s in self.cands.funnel.stages)
        self.md_funnel.content = (f"arm **{got.arm}**, presented {got.orientation}: {len(self.cands)} candidates, "
                                  f"{int(self.scored.feasible.sum())} GC5-feasible ({dt * 1000:.0f} ms)\n\n"
                                  f"| stage | in | out | died |\n|---|---|---|---|\n{rows}")

    def rescore(self, obj) -> None:
        """The same candidates scored against ``obj`` (an annotation being edited), as ``compute``
        scores them: at the first presentation orientation toward the person."""
        from ..planner.grasp_policy import first_presentation_scores

        if self.cands is None:
            return
        self.scored, _ = first_presentation_scores(self.stage.planning_scene(), obj, self.cands,
                                                   zones=[z.as_part() for z in self._zones()],
                                                   config=self.stage.store.config, weights=self.weights())
        self.unselect()
        self.draw()

    def weights(self) -> dict[str, float]:
        w = {t: float(self.sl_w[t].value) for t in TERMS}
        if sum(w.values()) <= 0:
            w = {t: 1.0 for t in TERMS}
        return w

    def _reweight(self) -> None:
        """New weights re-rank at once: the markers, and the selected grasp's card (rank, total)."""
        if self.scored is not None:
            self.scored = self.scored.reweighted(self.weights())
            self.draw()
            if self.selected is not None:
                self.select(self.selected)

    # ---- visibility ---------------------------------------------------------------------------
    def set_plan_shown(self, shown: bool) -> None:
        """A plan's replay starts elsewhere: markers (at the start pose) hide unless kept."""
        self._plan_shown = shown
        if shown and not self.cb_keep.value:
            self.ctx.scene.remove_by_name("/grasps/selected")
            self.ctx.scene.remove_by_name("/grasps/rejected")
        self._apply_visibility()

    def set_zone_mode(self, on: bool) -> None:
        """While zones are marked, clicks go to the object: markers hide."""
        self._zone_mode = on
        self._apply_visibility()

    def _visible(self) -> bool:
        return (not self._plan_shown or self.cb_keep.value) and not self._zone_mode

    def _apply_visibility(self) -> None:
        if self.markers is not None:
            self.markers.visible = self._visible()

    # ---- drawing ------------------------------------------------------------------------------
    def draw(self) -> None:
        """The top-N feasible candidates (and the infeasible ones, if asked) at the object's pose."""
        sc = self.ctx.scene
        sc.remove_by_name("/grasps/markers")
        sc.remove_by_name("/grasps/rejected")
        self.markers = None
        if self.scored is None:
            self.html_legend.content = ""
            self.shown = np.zeros(0, int)
            return
        shown, colours, legend = self._feasible_markers()
        if self.cb_infeasible.value:
            more, more_colours, counts = self._infeasible_markers()
            shown, colours = shown + more, colours + more_colours
            self._draw_rejected(counts)
            legend += reasons_html(counts)
        self.shown = np.asarray(shown, int)
        self.html_legend.content = legend
        if len(self.shown):
            self._draw_markers(np.asarray(colours, np.uint8))

    def _feasible_markers(self) -> tuple[list[int], list, str]:
        s, term = self.scored, self.dd_colour.value
        vals = s.total if term == "total" else s.term(term)
        top = s.order[: min(int(self.sl_top.value), int(s.feasible.sum()))]
        lo, hi = _range(vals[s.feasible])
        colours = list(viridis((np.asarray(vals[top], float) - lo) / max(hi - lo, 1e-9)))
        return list(top), colours, legend_html(f"{term} (feasible)", lo, hi)

    def _infeasible_markers(self) -> tuple[list[int], list, dict]:
        s = self.scored
        bad = s.order[int(s.feasible.sum()):]
        shown, colours, counts = [], [], {}
        for k, reason in enumerate(sorted(set(s.reasons[bad]))):
            col = REASON_COLOURS[k % len(REASON_COLOURS)]
            idx = [i for i in bad if s.reasons[i] == reason]
            shown += idx
            colours += [col] * len(idx)
            counts[reason or "infeasible"] = (len(idx), col)
        return shown, colours, counts

    def _draw_markers(self, colours: np.ndarray) -> None:
        c = self.cands
        m = gripper_mesh(c.gripper, float(np.median(c.openings)), slim=True)
        T = self.stage.T_obj @ c.Ts_object_tcp[self.shown]
        h = self.ctx.scene.add_batched_meshes_simple(
            "/grasps/markers", m.vertices, m.faces, batched_wxyzs=np.array([wxyz(R) for R in T[:, :3, :3]]),
            batched_positions=T[:, :3, 3], batched_colors=colours)
        h.on_click(lambda ev: self.ctx.guard(lambda: self._on_marker_click(ev)))
        h.visible = self._visible()
        self.markers = h
        self.html_legend.visible = True

    def _draw_rejected(self, counts: dict) -> None:
        """Up to 500 of the poses the rotation search rejected (against the support plane, into the
        object), translucent, by reason; each reason's legend entry (into ``counts``) says how many
        of all its rejects are drawn."""
        from ..grasps.candidates import REJECT_REASONS

        c = self.cands
        if not len(c.rejected_Ts):
            return
        m = gripper_mesh(c.gripper, slim=True)
        T = self.stage.T_obj @ c.rejected_Ts[:500]
        total = np.bincount(np.asarray(c.rejected_reasons, int), minlength=len(REJECT_REASONS))
        drawn = np.bincount(np.asarray(c.rejected_reasons[:500], int), minlength=len(REJECT_REASONS))
        colour = {}
        for k in np.flatnonzero(total):
            colour[k] = REASON_COLOURS[(len(counts) + 3) % len(REASON_COLOURS)]
            label = f"pose rejected in the rotation search: {REJECT_REASONS[k]}"
            counts[label if drawn[k] == total[k] else f"{label} ({drawn[k]} of {total[k]} drawn)"] = \
                (int(drawn[k]), colour[k])
        cols = [colour[int(k)] for k in c.rejected_reasons[:500]]
        self.ctx.scene.add_batched_meshes_simple(
            "/grasps/rejected", m.vertices, m.faces, batched_wxyzs=np.array([wxyz(R) for R in T[:, :3, :3]]),
            batched_positions=T[:, :3, 3], batched_colors=np.asarray(cols, np.uint8),
            batched_opacities=np.full(len(T), 0.35))

    # ---- selection ----------------------------------------------------------------------------
    def selected_tcp(self) -> np.ndarray | None:
        """(3,) world position of the selected grasp's TCP, or None."""
        if self.selected is None or self.cands is None:
            return None
        return (self.stage.T_obj @ self.cands.Ts_object_tcp[self.selected])[:3, 3]

    def unselect(self) -> None:
        """No grasp selected: its card and its red gripper go."""
        self.selected = None
        self.md_grasp.content = ""
        self.ctx.scene.remove_by_name("/grasps/selected")

    def _on_marker_click(self, ev) -> None:
        """viser (>= 1.0) names the clicked member of the batch: ``instance_index``."""
        if self._zone_mode or ev.instance_index is None:
            return
        self.select(int(self.shown[ev.instance_index]))

    def select(self, i: int) -> None:
        """Show candidate i's scores, width and reasons, and draw the gripper at its pose."""
        s, c = self.scored, self.cands
        self.selected = int(i)
        terms = " · ".join(f"{t} **{s.terms[i, k]:.2f}**" for k, t in enumerate(TERMS))
        rank = int(np.flatnonzero(s.order == i)[0]) + 1
        self.md_grasp.content = (f"**Grasp {i}** (rank {rank}) — total **{s.total[i]:.3f}**\n\n{terms}\n\n"
                                 f"width {c.widths[i] * 1000:.1f} mm · site {int(c.site_ids[i])} · "
                                 f"{s.reasons[i] or 'feasible'}")
        T = self.stage.T_obj @ c.Ts_object_tcp[i]
        m = gripper_mesh(c.gripper, float(c.openings[i]))
        self.ctx.scene.add_mesh_simple("/grasps/selected", m.vertices, m.faces, color=(255, 40, 40),
                                       position=T[:3, 3], wxyz=wxyz(T[:3, :3]))


def _range(v) -> tuple[float, float]:
    v = np.asarray(v, float)
    return (float(v.min()), float(v.max())) if len(v) else (0.0, 1.0)
