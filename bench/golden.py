#!/usr/bin/env python
"""Same plans, proven: the sha256 of every plan JSON, grasp JSON and referee verdict that the
planner makes for the shipped library and the real-scan development set, with every robot and
mode, and through every entry point that turns a request into a world (the API's jobs with a
placement, a person and zones; the CLI's ``--at``; batch with a placement). A refactor records
them before (``--out before.json``) and compares after (``--compare before.json``): a difference
is a case name with both hashes, to be explained.

    .venv/bin/python bench/golden.py --out /tmp/before.json [--jobs 2] [--only plan/mug]
    .venv/bin/python bench/golden.py --compare /tmp/before.json

Plans are written without wall-clock times (the same bytes for the same inputs and seed); a grasp
document carries its timing, so compare them with ``--strip-grasps timing``.
``--strip KEY[,KEY]`` leaves keys out of the plan documents before hashing, for a change that adds a
key on purpose (say which in the note): top-level keys, or dotted ones (``object.sha256``).
``--strip-checks NAME[,NAME]`` leaves the rows of referee checks added on purpose out of the verdicts.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import hashlib  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
from concurrent.futures import ProcessPoolExecutor  # noqa: E402
from pathlib import Path  # noqa: E402

ROBOTS = ("humanoid", "panda", "baxter")
MODES = ("auto", "direct", "h2g2")
GRIPPERS = ("parallel_85", "parallel_panda")
STRIP: tuple[str, ...] = ()
GRASP_STRIP: tuple[str, ...] = ()
STRIP_CHECKS: tuple[str, ...] = ()


def _sha(text: str) -> str:
    return hashlib.sha256(text.encode()).hexdigest()


def _plan_sha(plan) -> str:
    from studio.planner.plan_json import plan_json

    doc = json.loads(plan_json(plan, include_timing=False))
    return _sha(json.dumps(_stripped(doc), sort_keys=True))


def _stripped(doc: dict) -> dict:
    """``doc`` without the ``STRIP`` keys (``a.b``: key b of a)."""
    for k in STRIP:
        *outer, last = k.split(".")
        box = doc
        for o in outer:
            box = box.get(o) if isinstance(box, dict) else None
        if isinstance(box, dict):
            box.pop(last, None)
    return doc


def _verdict_sha(plan, model) -> str:
    from studio.planner.plan_json import PlanDoc, plan_json
    from studio.planner.referee import referee

    doc = PlanDoc.model_validate_json(plan_json(plan, include_timing=False))
    v = referee(doc, None, {model.name: model, plan.object_name: model}.get)
    # (the schema check names the document's version: compared by its verdict alone)
    return _sha(json.dumps([[c.name, c.ok] if c.name == "schema version" and STRIP else
                            [c.name, c.ok, c.figure, c.limit, c.detail] for c in v.checks if c.name not in STRIP_CHECKS],
                           default=str))


def objects() -> dict[str, str]:
    """label -> reference (a library name, or a dev-set scan's object.yaml path)."""
    from studio.datasets.ycb import ycb_objects
    from studio.objects.model import list_objects

    out = {n: n for n in list_objects() if n != "ycb"}
    out.update({f"ycb/{k}": str(v) for k, v in ycb_objects().items()})
    return out


def run_object(label: str, ref: str, robots: tuple[str, ...], modes: tuple[str, ...]) -> dict[str, str]:
    """Every case of one object, in this process (its caches shared by its cases)."""
    from studio.config import load_gripper, load_planner_config
    from studio.gc5 import score_grasps
    from studio.grasps import compute_grasps
    from studio.grasps.document import grasps_document
    from studio.objects.model import load_object
    from studio.planner import plan_handover

    cfg = load_planner_config()
    model = load_object(ref, config=cfg)
    out: dict[str, str] = {}
    for g in GRIPPERS:
        for support in ("rest", None):
            c = compute_grasps(model, load_gripper(g), config=cfg, support=support)
            doc = grasps_document(model, score_grasps(model, c, config=cfg))
            for k in GRASP_STRIP:
                doc.pop(k, None)
                for row in doc.get("grasps", []):
                    row.pop(k, None)
            out[f"grasps/{label}/{g}/{support or 'mid-air'}"] = _sha(json.dumps(doc, sort_keys=True))
    for robot in robots:
        for mode in modes:
            plan = plan_handover(ref, robot, "default", mode=mode, seed=0)
            out[f"plan/{label}/{robot}/{mode}"] = _plan_sha(plan)
            out[f"verdict/{label}/{robot}/{mode}"] = _verdict_sha(plan, model)
    return out


def run_entry_points() -> dict[str, str]:
    """The other ways a request becomes a world: the job pool's ``plan_request`` (a placement, a
    person moved, zones), the CLI's ``--at``, batch's placement, a scene object by name, seeds."""
    import numpy as np

    from studio.datasets.ycb import ycb_objects
    from studio.objects.model import load_object
    from studio.world.placement import default_pose
    from studio.world.scene import load_scene

    out: dict[str, str] = {}
    with tempfile.TemporaryDirectory() as tmp:
        from studio.serving.jobs import plan_request
        from studio.serving.store import DataStore

        store = DataStore(Path(tmp))
        sc = load_scene("default")
        T = default_pose(sc, load_object("hammer"), store.config)
        T2 = np.array(T, float)
        T2[:2, 3] += (0.03, -0.04)
        zone = {"name": "z1", "shape": "sphere", "center": [0.0, 0.0, 0.05], "radius": 0.045}
        reqs = {
            "mug-auto": {"object": "mug"},
            "mug-h2g2-seed3": {"object": "mug", "mode": "h2g2", "seed": 3},
            "hammer-placed": {"object": "hammer", "T_world_object": T2.tolist()},
            "hammer-person": {"object": "hammer", "human": {"xy": [0.95, 0.05], "facing_deg": 175.0}},
            "hammer-placed-person": {"object": "hammer", "T_world_object": T2.tolist(),
                                     "human": {"xy": [0.9, -0.1], "facing_deg": 170.0}},
            "mug-zone": {"object": "mug", "human_zones": [zone]},
            "book-panda": {"object": "book", "robot": "panda"},
        }
        scene_objs = [o.name for o in sc.objects]
        if scene_objs:
            reqs[f"scene-object-{scene_objs[0]}"] = {"object": scene_objs[0]}
            reqs[f"scene-object-{scene_objs[0]}-person"] = {"object": scene_objs[0],
                                                            "human": {"xy": [0.9, 0.1], "facing_deg": 185.0}}
        for k, r in reqs.items():
            try:
                out[f"jobs/{k}"] = _plan_sha(plan_request(store, r))
            except Exception as exc:  # noqa: BLE001 - a refusal is a result too
                out[f"jobs/{k}"] = "error: " + _sha(f"{type(exc).__name__}: {exc}")
    from typer.testing import CliRunner

    from studio.cli import app, join_at

    for obj, robot, at in (("spatula", None, "0.45 -0.05 90"), ("mug", None, "0.5 0.1"), ("book", None, "0.42,0.0,45"),
                           ("hammer", "baxter", "0.5 0.05 30")):
        key = f"cli-at/{obj}/{robot}/{at}"
        with tempfile.TemporaryDirectory() as tmp:
            out_file = Path(tmp) / "plan.json"
            args = ["plan", obj, "--at", *at.split(), "-o", str(out_file)] + (["--robot", robot] if robot else [])
            r = CliRunner().invoke(app, join_at(args))
            if out_file.is_file():
                doc = _stripped(json.loads(out_file.read_text()))
                out[key] = _sha(json.dumps(doc, sort_keys=True))
            else:
                out[key] = "error: exit " + str(r.exit_code)
    with tempfile.TemporaryDirectory() as tmp:
        from studio.batch.tasks import Output, Task, run_task

        o = Output(Path(tmp))
        scan = str(next(iter(ycb_objects().values())))
        m = load_object(scan)
        Tp = default_pose(load_scene("default"), m, None)
        for t in (Task(object="mug", robot="humanoid", scene="default", mode="auto", seed=1),
                  Task(object=scan, robot="humanoid", scene="default", mode="h2g2", seed=0,
                       placement=tuple(tuple(r) for r in np.asarray(Tp).tolist()))):
            run_task(t, o)
            plan = o.plans / f"{t.id}.json"
            text = plan.read_text() if plan.is_file() else "none"
            doc = _stripped(json.loads(text) if plan.is_file() else {})
            out[f"batch/{Path(t.object).parent.name or t.object}/{t.mode}"] = _sha(json.dumps(doc, sort_keys=True))
    return out


def main(argv: list[str] | None = None) -> None:
    global STRIP, GRASP_STRIP, STRIP_CHECKS
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, help="write the hashes here (JSON)")
    ap.add_argument("--compare", type=Path, help="compare with hashes written before")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--only", default="", help="keep cases whose name contains this")
    ap.add_argument("--robots", default=",".join(ROBOTS))
    ap.add_argument("--modes", default=",".join(MODES))
    ap.add_argument("--strip", default="", help="plan keys left out before hashing (top-level, or dotted: object.sha256)")
    ap.add_argument("--strip-checks", default="", help="referee checks (by name) whose rows are left out of the verdicts")
    ap.add_argument("--strip-grasps", default="", help="grasp document keys (top-level and per row) left out")
    a = ap.parse_args(argv)
    STRIP = tuple(k for k in a.strip.split(",") if k)
    GRASP_STRIP = tuple(k for k in a.strip_grasps.split(",") if k)
    STRIP_CHECKS = tuple(k for k in a.strip_checks.split(",") if k)
    robots, modes = tuple(a.robots.split(",")), tuple(a.modes.split(","))
    objs = objects()
    if a.only:
        objs = {k: v for k, v in objs.items() if a.only in k or a.only.split("/")[1:2] == [k]}
    hashes: dict[str, str] = {}
    from rich.progress import Progress

    with ProcessPoolExecutor(a.jobs, initializer=_init_strip, initargs=(STRIP, GRASP_STRIP, STRIP_CHECKS)) as ex, Progress() as bar:
        task = bar.add_task("golden cases", total=len(objs) + 1)
        futs = [ex.submit(run_object, k, v, robots, modes) for k, v in objs.items()]
        if not a.only:
            futs.append(ex.submit(run_entry_points))
        else:
            bar.advance(task)
        for f in futs:
            hashes.update(f.result())
            bar.advance(task)
    hashes = dict(sorted(hashes.items()))
    print(f"{len(hashes)} cases ({sum(k.startswith('plan/') for k in hashes)} plans, "
          f"{sum(k.startswith('grasps/') for k in hashes)} grasp documents, "
          f"{sum(k.startswith('verdict/') for k in hashes)} verdicts, "
          f"{sum(k.split('/')[0] in ('jobs', 'cli-at', 'batch') for k in hashes)} entry-point plans); "
          f"digest of all: {_sha(json.dumps(hashes, sort_keys=True))[:16]}")
    if a.out:
        a.out.write_text(json.dumps(hashes, indent=1) + "\n")
        print(f"wrote {a.out}")
    if a.compare:
        before = json.loads(a.compare.read_text())
        common = [k for k in hashes if k in before]
        diff = [k for k in common if hashes[k] != before[k]]
        print(f"compared with {a.compare}: {len(common) - len(diff)}/{len(common)} identical; "
              f"{len(set(before) - set(hashes))} only before, {len(set(hashes) - set(before))} only now")
        for k in diff:
            print(f"  DIFFERENT {k}: {before[k][:12]} -> {hashes[k][:12]}")
        sys.exit(1 if diff else 0)


def _init_strip(strip: tuple[str, ...], grasp_strip: tuple[str, ...], strip_checks: tuple[str, ...] = ()) -> None:
    global STRIP, GRASP_STRIP, STRIP_CHECKS
    STRIP, GRASP_STRIP, STRIP_CHECKS = strip, grasp_strip, strip_checks


if __name__ == "__main__":
    main()
