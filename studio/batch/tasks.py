"""Batch planning: every object of a dataset (a folder of object.yaml files or meshes, or a
manifest) x robots x scenes x modes x seeds, each result kept as it finishes.

The output folder holds ``tasks.json`` (the whole task list), one ``rows/<id>.json`` per finished
task (inputs, status, reason, chosen mode, times, the funnel's counts, the referee's checks) and,
for a plan, ``plans/<id>.json``; each file is written atomically, so a killed run loses only the
tasks in flight, and a rerun skips every task that has its row. ``index.jsonl`` and ``index.csv``
gather the rows when a run ends. ``run_group`` is the one task function of every executor
(``studio.batch.executors``): the tasks of one object, in one worker, so that its per-object caches
(grasp candidates, BVHs, seed tables) pay off.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

from ..config import yaml_load
from ..errors import StudioError
from ..fileio import atomic_write_text
from ..objects.model import MESH_SUFFIXES
from ..serving import progress
from ..workspace import Workspace
from ..world.request import PlanRequest

MODES = ("auto", "direct", "h2g2")
MANIFEST_SUFFIXES = (".yaml", ".yml", ".json", ".csv")
_WARM: set[str] = set()  # objects this process has planned already (their caches are warm)


@dataclass(frozen=True)
class Task:
    """One plan of a batch: ``object`` a library name or a path to an object.yaml or mesh;
    ``placement`` an optional 4x4 T_world_object (lists) or None (the scene's default spot)."""

    object: str
    robot: str = "humanoid"
    scene: str = "default"
    mode: str = "auto"
    seed: int = 0
    placement: tuple | None = None
    cls: str = ""

    @property
    def id(self) -> str:
        key = json.dumps([self.object, self.robot, self.scene, self.mode, self.seed, self.placement])
        return hashlib.sha1(key.encode()).hexdigest()[:16]

    @staticmethod
    def from_dict(d: dict) -> Task:
        return Task(d["object"], d["robot"], d["scene"], d["mode"], int(d["seed"]),
                    None if d.get("placement") is None else tuple(tuple(r) for r in d["placement"]), d.get("cls", ""))

    def request(self) -> PlanRequest:
        """The task as a plan request (its placement, when given, is the object's pose)."""
        return PlanRequest(object=self.object, robot=self.robot, scene=self.scene, mode=self.mode, seed=self.seed,
                           T_world_object=self.placement)

    def as_dict(self) -> dict:
        return {**asdict(self), "id": self.id, "placement": None if self.placement is None else
                [list(r) for r in self.placement]}


def object_label(obj: str) -> str:
    """An object as tables and reports name it: an object.yaml's folder, a mesh's stem, or the
    library name itself (never the server's path)."""
    p = Path(obj)
    return p.parent.name if p.name == "object.yaml" else p.stem


def object_class(name: str) -> str:
    """A dataset object's class for the report: the last word of its name (``large_clamp`` ->
    'clamp', ``master_chef_can`` -> 'can'); a manifest may say ``class`` instead."""
    return name.replace("-", "_").rstrip("_").split("_")[-1] or name


def _objects_in(folder: Path) -> list[Path]:
    """A folder's objects: every object.yaml below it, else every mesh (one object each)."""
    yamls = sorted(p for p in folder.rglob("object.yaml") if not any(s.startswith(".") for s in p.parts))
    if yamls:
        return yamls
    return sorted(p for p in folder.rglob("*") if p.is_file() and p.suffix.lower().lstrip(".") in MESH_SUFFIXES)


def _manifest_rows(path: Path) -> list[dict]:
    text = path.read_text()
    if path.suffix == ".csv":
        return [dict(r) for r in csv.DictReader(io.StringIO(text))]
    if path.suffix == ".json":
        data = json.loads(text)
    else:
        data = yaml_load(text, source=path.name, error=StudioError)  # (bounded: no aliases, capped sizes)
    rows = data.get("tasks") if isinstance(data, dict) else data
    if not isinstance(rows, list) or not all(isinstance(r, dict) for r in rows):
        raise StudioError(f"{path.name}: a manifest is a list of tasks (or {{tasks: [...]}}), each a mapping with "
                          "object and optionally robot, scene, mode, seed, placement, class")
    return rows


def tasks_from(source: str | Path, robots=("humanoid",), scenes=("default",), modes=("auto",), seeds=(0,)) -> list[Task]:
    """The tasks of ``source``: a folder (its objects x robots x scenes x modes x seeds), a
    manifest (.yaml/.json/.csv rows; a row's missing fields take the first of each list, a row
    without ``robot`` is planned with every robot given, and so on), or library names
    (comma-separated). Objects given by path are made absolute."""
    for m in modes:
        if m not in MODES:
            raise StudioError(f"unknown mode {m!r}; valid: {', '.join(MODES)}")
    src = Path(str(source))
    out: list[Task] = []
    if src.is_dir():
        rows = [{"object": str(p.resolve())} for p in _objects_in(src)]
        if not rows:
            raise StudioError(f"{src}: no object.yaml or mesh ({', '.join(MESH_SUFFIXES)}) below it")
    elif src.is_file() and src.suffix.lower() in MANIFEST_SUFFIXES:
        rows = _manifest_rows(src)
        for r in rows:
            o = str(r.get("object", ""))
            if not o:
                raise StudioError(f"{src.name}: a task has no object: {r}")
            if ("/" in o or Path(o).suffix) and not Path(o).is_absolute():
                r["object"] = str((src.parent / o).resolve())
    elif src.is_file():
        rows = [{"object": str(src.resolve())}]
    elif "/" in str(source) or src.suffix:
        raise StudioError(f"{source}: no such folder or file; give a folder of object.yaml files or meshes, a manifest "
                          f"({', '.join(MANIFEST_SUFFIXES)}) or library names (mug,book)")
    else:
        rows = [{"object": n.strip()} for n in str(source).split(",") if n.strip()]
    seeds = tuple(seed_value(s, "--seeds") for s in seeds)
    for k, r in enumerate(rows):
        where = f"{src.name}: task {k + 1}" if src.is_file() else "the task"
        cls = str(r.get("class") or object_class(object_label(r["object"])))
        T = placement_value(r.get("placement"), f"{where}: placement")
        if r.get("mode") and r["mode"] not in MODES:
            raise StudioError(f"{where}: mode: {str(r['mode'])[:40]!r} is not a mode; valid: {', '.join(MODES)}")
        row_seed = None if str(r.get("seed", "")) == "" else seed_value(r["seed"], f"{where}: seed")
        for robot in ([r["robot"]] if r.get("robot") else robots):
            for scene in ([r["scene"]] if r.get("scene") else scenes):
                for mode in ([r["mode"]] if r.get("mode") else modes):
                    for seed in ([row_seed] if row_seed is not None else seeds):
                        out.append(Task(r["object"], robot, scene, mode, int(seed), T, cls))
    unique: dict[str, Task] = {}
    for t in out:
        unique.setdefault(t.id, t)  # (a task listed twice is planned once)
    return list(unique.values())


MAX_SEED = 2**31 - 1  # the plan request's seed range (the API's PlanRequest: 0..2^31-1)


def seed_value(value, where: str) -> int:
    """A manifest's (or --seeds') seed as an int in 0..MAX_SEED, else StudioError naming ``where``
    and what is valid (1e309 is infinity in YAML: no seed)."""
    try:
        f = float(value) if not isinstance(value, (int, bool)) else value
        ok = not isinstance(value, bool) and f == f and abs(f) != float("inf") and float(f).is_integer()
        seed = int(f) if ok else -1
    except (TypeError, ValueError, OverflowError):
        seed = -1
    if not 0 <= seed <= MAX_SEED:
        raise StudioError(f"{where}: {str(value)[:40]!r} is not a seed; valid: a whole number 0..{MAX_SEED}")
    return seed


def placement_value(given, where: str) -> tuple | None:
    """A manifest's placement (a 4x4 T_world_object, as lists or as a JSON string) as a tuple of rows,
    or None; StudioError naming ``where`` unless every number is finite and its translation within
    ±MAX_WORLD m (the plan request's range)."""
    from ..schema import MAX_WORLD

    if given in (None, ""):
        return None
    try:
        rows = json.loads(given) if isinstance(given, str) else given
        T = tuple(tuple(float(x) for x in row) for row in rows)
        ok = len(T) == 4 and all(len(row) == 4 for row in T)
        finite = ok and all(abs(x) < float("inf") for row in T for x in row)
    except (TypeError, ValueError, OverflowError):
        ok = finite = False
    if not (ok and finite and max(abs(T[i][3]) for i in range(3)) <= MAX_WORLD):
        raise StudioError(f"{where}: not a pose; valid: a 4x4 matrix (rows of 4 finite numbers) whose translation "
                          f"is within ±{MAX_WORLD:g} m")
    return T


def csv_cell(value):
    """A value as a CSV cell that a spreadsheet shows as text: a string that begins with = + - @, a
    tab or a carriage return is prefixed with a single quote (OWASP, CSV injection), so a manifest's
    ``=HYPERLINK(...)`` is never a formula. Numbers are kept as they are."""
    if isinstance(value, str) and value[:1] in ("=", "+", "-", "@", "\t", "\r"):
        return "'" + value
    return value


def by_object(tasks: list[Task]) -> list[list[Task]]:
    """The tasks grouped by object, largest group first (the pool's long poles start early)."""
    groups: dict[str, list[Task]] = {}
    for t in tasks:
        groups.setdefault(t.object, []).append(t)
    return sorted(groups.values(), key=len, reverse=True)


@dataclass
class Output:
    """The output folder of a batch (see the module docstring)."""

    root: Path
    rows: Path = field(init=False)
    plans: Path = field(init=False)

    def __post_init__(self):
        self.root = Path(self.root)
        self.rows, self.plans = self.root / "rows", self.root / "plans"
        for d in (self.rows, self.plans):
            d.mkdir(parents=True, exist_ok=True)

    def done(self) -> set[str]:
        return {p.stem for p in self.rows.glob("*.json")}

    def read_rows(self, order: list[Task] | None = None) -> list[dict]:
        rows = {}
        for p in self.rows.glob("*.json"):
            try:
                rows[p.stem] = json.loads(p.read_text())
            except ValueError:  # (an atomic write never leaves half a file; a hand-edited one may)
                continue
        if order is None:
            return sorted(rows.values(), key=lambda r: (r["object"], r["robot"], r["scene"], r["mode_requested"], r["seed"]))
        return [rows[t.id] for t in order if t.id in rows]

    def write_index(self, tasks: list[Task]) -> list[dict]:
        """index.jsonl and index.csv: one row per finished task, in the task list's order."""
        rows = self.read_rows(tasks)
        atomic_write_text(self.root / "index.jsonl", "".join(json.dumps(r, sort_keys=True) + "\n" for r in rows))
        cols = ["id", "object", "class", "robot", "scene", "mode_requested", "seed", "status", "reason", "mode",
                "candidates", "feasible", "plan_time", "cold", "checks_failed", "worker"]
        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=cols, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: csv_cell(v) for k, v in {**r, "reason": str(r.get("reason", ""))[:300]}.items()})
        atomic_write_text(self.root / "index.csv", buf.getvalue())
        return rows


def _counts(plan) -> tuple[int | None, int | None]:
    """(candidates, GC5-feasible) from the plan's funnel: the most candidates any stage took in,
    and the first GC5-feasible count it reports."""
    cand = max((s.entered for s in plan.funnel), default=None)
    feas = next((c.n for s in plan.funnel for c in s.counts if "gc5" in c.id), None)
    return cand, feas


def run_task(task: Task, out: Output, workspace: Workspace | None = None) -> dict:
    """Plan one task; write its plan (if any) and then its row, atomically. A task that raises
    is a row with status 'error' and the exception: the batch goes on."""
    import os

    from ..planner import plan_world
    from ..planner.plan_json import plan_json
    from ..planner.referee import referee
    from ..world.builder import build_world

    cold = task.object not in _WARM
    t0 = time.perf_counter()
    row = _row(task, worker=os.getpid(), cold=cold)
    try:
        plan = plan_world(build_world(task.request(), workspace=workspace))
        text = plan_json(plan, include_timing=False)
        from ..planner.plan_json import PlanDoc

        verdict = referee(PlanDoc.model_validate_json(text), workspace=workspace)
        cand, feas = _counts(plan)
        atomic_write_text(out.plans / f"{task.id}.json", text + "\n")
        row.update(status=plan.status, reason=plan.reason, mode=plan.mode, candidates=cand, feasible=feas,
                   plan_time=round(time.perf_counter() - t0, 3),
                   checks={c.name: {"ok": c.ok, "figure": c.figure} for c in verdict.checks},
                   checks_failed=sum(not c.ok for c in verdict.checks))
    except Exception as exc:  # noqa: BLE001 - recorded with its error; the batch goes on
        row.update(status="error", reason=f"{type(exc).__name__}: {str(exc)[:500]}", mode=None, candidates=None,
                   feasible=None, plan_time=round(time.perf_counter() - t0, 3), checks={}, checks_failed=None)
    _WARM.add(task.object)
    atomic_write_text(out.rows / f"{task.id}.json", json.dumps(row, sort_keys=True, default=str))
    return row


def _row(task: Task, **extra) -> dict:
    row = {**task.as_dict(), "class": task.cls or object_class(object_label(task.object)),
           "mode_requested": task.mode, **extra}
    row.pop("cls", None)
    row.pop("mode", None)
    return row


def record_stopped(out: Output, task: Task, reason: str) -> None:
    """The row of a task whose worker was stopped at a time limit: status 'timeout'."""
    row = _row(task, worker=None, cold=None, status="timeout", reason=reason, mode=None, candidates=None,
               feasible=None, plan_time=None, checks={}, checks_failed=None)
    atomic_write_text(out.rows / f"{task.id}.json", json.dumps(row, sort_keys=True, default=str))


def run_group(tasks: list[dict], root: str, workspace: Workspace | None = None) -> list[str]:
    """In a worker (any executor): the tasks (``Task.as_dict``) of one object, in order, each
    announced as it starts and when done (``progress.stage('start <id>')``, ``'done <id>'``); tasks
    with a row already are skipped.
    Returns the ids it ran."""
    out = Output(Path(root))
    done, ran = out.done(), []
    for d in tasks:
        t = Task.from_dict(d)
        if t.id in done:
            continue
        progress.stage(f"start {t.id}")
        run_task(t, out, workspace)
        ran.append(t.id)
        progress.stage(f"done {t.id}")
    return ran
