"""The referee's checks of what a plan was made with and of its grasps (``planner.referee`` registers
them; each returns ``(ok, figure, detail)``):

- the object's and the grippers' content pins (``plan_json.object_sha256``, ``gripper_sha256``)
  against the object and grippers the plan names here (the library's, the workspace's, the store's);
- the grasps where the plan puts the object, as the planner builds them: a hand grips the object at
  rest where ``T_world_object_initial @ T_object_tcp`` puts its TCP (H2G2's presenting hand at
  ``T_world_object_midair @ T_object_tcp``), H2G2's first hand releases it at the mid-air pose, and
  the motion leaves it at ``T_world_object_handover``; the grasps' roles are the mode's;
- the gripper openings within each arm's gripper stroke, and each grip closing to its grasp's width.

Tolerances from the config (``referee.grasp_tol``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .pins import gripper_sha256, object_sha256

if TYPE_CHECKING:
    from .replay import Replay

ROLES = {"direct": ("pick_and_present",), "h2g2": ("pick", "present")}  # the grasps each mode uses, in order


def object_pin(r: Replay) -> tuple:
    d = r.doc.object
    if r.model is None:
        return False, None, r.model_why
    mine = object_sha256(r.model)
    if not d.sha256:
        return False, mine[:12], (f"the plan (schema {r.doc.schema_version}) does not pin its object's content "
                                  "(object.sha256 is blank): export it again with this studio")
    if d.sha256 != mine:
        return False, mine[:12], (f"object.sha256 {d.sha256[:12]}… is not the content of object {d.name!r} here "
                                  f"({mine[:12]}…): the plan was made with another object, or relabelled")
    return True, mine[:12], f"{d.name!r}"


def gripper_pins(r: Replay) -> tuple:
    pins, bad = r.doc.robot.grippers, []
    for arm in r.robot.arms:
        g, pin = r.robot.arm_info(arm).gripper, pins.get(arm)
        if pin is None:
            bad.append(f"robot.grippers has no pin for arm {arm!r} (schema {r.doc.schema_version}); this robot's "
                       f"{arm} gripper is {g.name!r}")
        elif pin.name != g.name or pin.sha256 != gripper_sha256(g):
            bad.append(f"robot.grippers.{arm} is {pin.name!r} (sha256 {pin.sha256[:12] or 'blank'}); {r.robot.name}'s "
                       f"{arm} gripper here is {g.name!r} ({gripper_sha256(g)[:12]})")
    extra = sorted(set(pins) - set(r.robot.arms))
    if extra:
        bad.append(f"robot.grippers names arms {', '.join(map(repr, extra))}; {r.robot.name}'s: {', '.join(r.robot.arms)}")
    return not bad, len(bad), "; ".join(bad[:3]) or ", ".join(f"{a}: {pins[a].name}" for a in r.robot.arms)


def _grips(r: Replay) -> dict[str, list]:
    """arm -> its well-formed grip and release segments, in order."""
    out: dict[str, list] = {}
    for s in r.segs:
        if s.kind in ("grip", "release"):
            out.setdefault(s.arm, []).append(s)
    return out


def grasp_poses(r: Replay) -> tuple:
    d, tol = r.doc, r.config.referee.grasp_tol
    if not d.grasps:
        return True, None, "no grasp: nothing to check"
    roles, arms = tuple(g.role for g in d.grasps), [g.arm for g in d.grasps]
    if roles != ROLES[d.mode] or len(set(arms)) != len(arms) or not set(arms) <= set(r.robot.arms):
        return False, None, (f"a {d.mode} plan's grasps are {' then '.join(ROLES[d.mode])}, one per arm of "
                             f"{r.robot.name} ({', '.join(r.robot.arms)}); the plan's: "
                             + ", ".join(f"{g.role} ({g.arm})" for g in d.grasps))
    mid = None if d.T_world_object_midair is None else np.asarray(d.T_world_object_midair, float)
    if d.mode == "h2g2" and mid is None:
        return False, None, "an h2g2 plan without its mid-air pose (T_world_object_midair)"
    found, grips = [], _grips(r)
    for k, g in enumerate(d.grasps):
        T_obj_tcp = np.asarray(g.T_object_tcp, float)
        where = np.asarray(d.object.T_world_object_initial, float) if g.role != "present" else mid
        segs = [s for s in grips.get(g.arm, []) if s.kind == "grip"]
        if segs:
            found.append((float(np.abs(where @ T_obj_tcp - segs[0].T[0]).max()),
                          f"grasps[{k}] ({g.arm}) grips {{:.3g}} from where "
                          + ("T_world_object_initial" if g.role != "present" else "T_world_object_midair") + " puts it"))
        elif d.status == "ok":
            found.append((np.inf, f"grasps[{k}] ({g.arm}) is never gripped"))
        rel = [s for s in grips.get(g.arm, []) if s.kind == "release"]
        if g.role == "pick" and rel:
            found.append((float(np.abs(rel[0].T[0] @ np.linalg.inv(T_obj_tcp) - mid).max()),
                          f"grasps[{k}] ({g.arm}) releases the object {{:.3g}} from T_world_object_midair"))
    if d.T_world_object_handover is not None and r.presented is not None:
        found.append((float(np.abs(np.asarray(d.T_world_object_handover, float) - r.presented).max()),
                      "the motion leaves the object {:.3g} from T_world_object_handover"))
    err, where = max(found, key=lambda p: p[0], default=(0.0, ""))
    ok = err <= tol
    return ok, err, (f"{len(d.grasps)} grasps where the object's poses put them" if ok else
                     where.format(err) + f" (the tolerance: {tol:g} m)")


def openings(r: Replay) -> tuple:
    """How far [m] any opening is outside its arm's gripper stroke; a grip closing elsewhere than its
    grasp's width counts as the difference."""
    tol, found = r.config.referee.grasp_tol, []
    for k, g in enumerate(r.doc.grasps):
        if g.arm in r.robot.arms:
            gr = r.robot.arm_info(g.arm).gripper
            found.append((max(gr.min_opening - g.width, g.width - gr.max_opening, 0.0),
                          f"grasps[{k}].width {g.width:g} m is outside {g.arm}'s gripper {gr.name!r} "
                          f"({gr.min_opening:g}–{gr.max_opening:g} m)"))
            grip = next((s for s in r.segs if s.kind == "grip" and s.arm == g.arm), None)
            if grip is not None:
                found.append((max(abs(float(grip.gripper[-1]) - g.width) - tol, 0.0),
                              f"{grip.at} closes to {float(grip.gripper[-1]):g} m; grasps[{k}].width is {g.width:g} m"))
    for s in r.segs:
        gr = r.robot.arm_info(s.arm).gripper
        beyond = float(np.maximum(gr.min_opening - s.gripper, s.gripper - gr.max_opening).max())
        found.append((max(beyond, 0.0), f"{s.at} opens its gripper beyond {gr.name!r}'s stroke "
                                        f"({gr.min_opening:g}–{gr.max_opening:g} m) by {beyond:.3g} m"))
    big, where = max(found, key=lambda p: p[0], default=(0.0, ""))
    ok = big <= 1e-9
    return ok, big, "within each arm's gripper stroke" if ok else where
