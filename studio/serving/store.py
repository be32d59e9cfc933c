"""The studio's data folder: uploaded objects, human zones, stored plans and plan jobs.

Everything a browser session or an API client makes is kept here, written atomically, so that a
restart or a disconnect loses nothing::

    <data>/objects/<name>/object.yaml, mesh.<ext>    uploaded objects (an annotation and its mesh)
    <data>/zones/<object>.json                       human grasp zones per object (library or upload)
    <data>/plans/<id>.json                           finished plans (the plan JSON document)
    <data>/jobs/<id>.json                            plan jobs: request, state, error

Uploads are parsed from bytes with no file resolver (nothing outside the upload is opened) and
validated before anything is written. Names are restricted to ``[a-z0-9_-]`` so that no name can
reach outside its folder.
"""

from __future__ import annotations

import json
import re
import threading
import time
import uuid
from pathlib import Path

import yaml

from ..config import PlannerConfig, load_planner_config, read_yaml_mapping, yaml_load
from ..errors import AnnotationError, ConfigError, MeshError, StudioError, UnknownNameError
from ..fileio import atomic_write_text
from ..objects.model import ObjectModel, list_objects, load_object
from ..workspace import Workspace, current
from ..world.zones import Zone
from .uploads import (
    NAME_RE,
    UPLOAD_SUFFIXES,
    ConflictError,
    NotFoundError,
    annotation_mapping,
    check_name,
    guard_archive,
    validate_annotation,
)

JOB_ID_RE = re.compile(r"^[0-9a-f]{32}$")
RECORD_LAG = 5.0  # [s] a plan file this old whose job record still says running: its server died in between


class DataStore:
    """The data folder (see the module docstring). Safe to use from several threads and processes:
    every write is a temp file + fsync + rename."""

    def __init__(self, root: Path, config: PlannerConfig | None = None, workspace: Workspace | None = None):
        self.root = Path(root).resolve()
        self.config = config or load_planner_config()
        self.workspace = current(workspace)  # where library and workspace names are looked up
        # held while a job is accepted (its names checked, its record written) and while a name is
        # deleted or renamed (checked against the unfinished jobs' records): no job is accepted for an
        # object, robot or scene that goes in between
        self.names_lock = threading.RLock()
        for sub in ("objects", "zones", "plans", "jobs"):
            (self.root / sub).mkdir(parents=True, exist_ok=True)

    # ---- objects ----------------------------------------------------------------------------
    def object_names(self) -> list[str]:
        """Library (and workspace) objects first, then uploads; once each (the data folder may be the
        workspace, whose objects/ are the uploads)."""
        return list(dict.fromkeys(list_objects(workspace=self.workspace) + self.uploaded_names()))

    def uploaded_names(self) -> list[str]:
        """The uploads: folders of objects/ with an object.yaml whose name is a valid one — never an
        upload's temporary (``.<name>.<ns>.tmp``, which a killed upload leaves until a restart)."""
        return sorted(p.parent.name for p in (self.root / "objects").glob("*/object.yaml")
                      if NAME_RE.fullmatch(p.parent.name))

    def is_uploaded(self, name: str) -> bool:
        return NAME_RE.fullmatch(name or "") is not None and (self.root / "objects" / name / "object.yaml").is_file()

    def object_ref(self, name: str) -> str:
        """What load_object takes for ``name``: the library name or the upload's object.yaml path."""
        if self.is_uploaded(name):
            return str(self.root / "objects" / name / "object.yaml")
        if name in list_objects(workspace=self.workspace):
            return name
        raise UnknownNameError("object", str(name)[:80], self.object_names())

    def load(self, name: str) -> ObjectModel:
        return load_object(self.object_ref(name), config=self.config, workspace=self.workspace)

    def mesh_path(self, name: str) -> Path:
        obj = self.load(name)
        if obj.folder is None or obj.mesh_file is None:
            raise NotFoundError(f"object {name!r} has no mesh file of its own")
        return Path(obj.folder) / obj.mesh_file

    def upload_object(self, mesh_bytes: bytes, filename: str, annotation_text: str | None = None,
                      name: str | None = None, units: str = "m") -> ObjectModel:
        """Validate and store an uploaded mesh (plus optional object.yaml text). Nothing is written
        unless the object loads; returns the loaded object."""
        from ..objects.meshio import parse_slot

        suffix = Path(filename or "").suffix.lower().lstrip(".")
        if suffix not in UPLOAD_SUFFIXES:
            raise MeshError(f"unsupported mesh file {str(filename)[:80]!r}; valid suffixes: "
                            f"{', '.join(UPLOAD_SUFFIXES)}")
        if len(mesh_bytes) > self.config.limits.max_file_bytes:
            raise MeshError(f"{filename}: {len(mesh_bytes)} bytes is over the limit of {self.config.limits.max_file_bytes}")
        guard_archive(mesh_bytes, suffix, filename)
        with parse_slot():  # N uploads at once parse PARSE_SLOTS at a time (memory)
            return self._upload_checked(mesh_bytes, suffix, filename, annotation_text, name, units)

    def _upload_checked(self, mesh_bytes: bytes, suffix: str, filename: str, annotation_text: str | None,
                        name: str | None, units: str) -> ObjectModel:
        from ..objects.meshio import mesh_from_bytes

        mesh_from_bytes(mesh_bytes, suffix, resolver=None, max_faces=self.config.limits.max_faces,
                        source=filename)  # validates; raises MeshError
        if annotation_text is not None:
            data = annotation_mapping(annotation_text)
        else:
            data = {"name": name or Path(filename).stem.lower(), "mesh": filename, "units": units}
        data = dict(data)
        data["name"] = check_name(str(name or data.get("name", "")).lower(), "object name")
        data["mesh"] = f"mesh.{suffix}"
        validate_annotation(data)
        if data["name"] in list_objects(workspace=self.workspace) and not self.is_uploaded(data["name"]):
            raise ConflictError(f"{data['name']!r} is a library object; upload under another name")
        folder = self.root / "objects" / data["name"]
        if folder.exists():
            raise ConflictError(f"an uploaded object named {data['name']!r} exists already; delete it first "
                                "or choose another name")
        tmp = self.root / "objects" / f".{data['name']}.{time.time_ns()}.tmp"
        tmp.mkdir()
        try:
            (tmp / data["mesh"]).write_bytes(mesh_bytes)
            (tmp / "object.yaml").write_text(yaml.safe_dump(data, sort_keys=False))
            try:
                load_object(tmp / "object.yaml", config=self.config, cache=False)  # the full check: scale, parts
            except StudioError as exc:  # (named as the client knows it, not by the server's folder)
                msg = str(exc).replace(f"{tmp.resolve()}/", "").replace(f"{tmp}/", "")
                raise (MeshError if isinstance(exc, MeshError) else AnnotationError)(msg) from None
            try:
                tmp.rename(folder)
            except OSError:  # another upload of the name got there first
                if folder.exists():
                    raise ConflictError(f"an uploaded object named {data['name']!r} exists already (uploaded "
                                        "a moment ago); delete it first or choose another name") from None
                raise
        except BaseException:
            for f in tmp.glob("*"):
                f.unlink()
            tmp.rmdir()
            raise
        return load_object(folder / "object.yaml", config=self.config)

    def annotate(self, name: str, annotation_text: str, take_name: bool = False) -> ObjectModel:
        """Replace an upload's object.yaml (its mesh stays). The new annotation is checked by loading
        it first; on any error the old one is kept. ``take_name``: the upload takes the ``name:`` the
        object.yaml gives (its folder and zones follow), else the upload's name is kept."""
        if not self.is_uploaded(name):
            raise UnknownNameError("uploaded object", str(name)[:80], self.uploaded_names())
        folder = self.root / "objects" / name
        old = yaml_load((folder / "object.yaml").read_text())
        given = annotation_mapping(annotation_text)
        new = str(given.get("name") or name).lower() if take_name else name
        if new != name:
            self._check_free(new)
        data = {**given, "name": new, "mesh": old["mesh"]}
        validate_annotation(data)
        check = folder / f".check-{time.time_ns()}.yaml"
        try:
            check.write_text(yaml.safe_dump(data, sort_keys=False))
            load_object(check, config=self.config, cache=False)
        finally:
            check.unlink(missing_ok=True)
        with self.names_lock:
            if new != name:
                self.refuse_if_needed("objects", name, "renamed")
                folder = self._rename(name, new)
            atomic_write_text(folder / "object.yaml", yaml.safe_dump(data, sort_keys=False))
        return load_object(folder / "object.yaml", config=self.config)

    def _check_free(self, new: str) -> None:
        check_name(new, "object name")
        if new in list_objects(workspace=self.workspace) and not self.is_uploaded(new):
            raise ConflictError(f"{new!r} is a library object; the object.yaml must name the upload otherwise")
        if self.is_uploaded(new) or (self.root / "objects" / new).exists():
            raise ConflictError(f"an uploaded object named {new!r} exists already; delete it or change the "
                                "object.yaml's name")

    def _rename(self, name: str, new: str) -> Path:
        """Move upload ``name``'s folder and zones to ``new`` (checked free); returns the new folder."""
        folder = self.root / "objects" / new
        (self.root / "objects" / name).rename(folder)
        zones = self.root / "zones" / f"{name}.json"
        if zones.is_file():
            zones.rename(self.root / "zones" / f"{new}.json")
        return folder

    def delete_object(self, name: str) -> None:
        """Delete an upload (its folder and zones). ConflictError naming the jobs when a queued or
        running plan job needs it (``refuse_if_needed``)."""
        with self.names_lock:
            if not self.is_uploaded(name):
                if name in list_objects(workspace=self.workspace):
                    raise ConflictError(f"{name!r} is a library object; only uploads can be deleted")
                raise UnknownNameError("uploaded object", str(name)[:80], self.uploaded_names())
            self.refuse_if_needed("objects", name, "deleted")
            folder = self.root / "objects" / name
            for f in folder.glob("*"):
                f.unlink()
            folder.rmdir()
            (self.root / "zones" / f"{name}.json").unlink(missing_ok=True)

    def delete_bundle(self, kind: str, name: str) -> None:
        """Delete a workspace robot or scene (``bundles.delete``), refused (ConflictError naming the
        jobs) while a queued or running plan job needs it."""
        from .bundles import delete

        with self.names_lock:
            if kind in ("robots", "scenes") and name in self.workspace.named(kind, only="workspace"):
                self.refuse_if_needed(kind, name, "deleted")
            delete(kind, name, self.workspace)

    def jobs_needing(self, kind: str, name: str) -> list[str]:
        """The ids of the unfinished (queued or running) plan jobs whose request needs object, robot or
        scene ``name`` (``kind``: 'objects', 'robots', 'scenes'); a job without a robot needs its
        scene's. A record a stopped server left unfinished counts: the next server runs it again."""
        scene_robot: dict[str, str | None] = {}

        def robot_of(scene: str) -> str | None:
            if scene not in scene_robot:
                entry = self.workspace.named("scenes").get(scene)
                try:
                    robot = read_yaml_mapping(entry[1], "scene").get("robot") if entry else None
                    scene_robot[scene] = robot.get("name", "humanoid") if isinstance(robot, dict) else "humanoid"
                except (StudioError, OSError):
                    scene_robot[scene] = None
            return scene_robot[scene]

        out = []
        for p in (self.root / "jobs").glob("*.json"):
            try:
                rec = json.loads(p.read_text())
            except (OSError, ValueError):
                continue
            req = rec.get("request") or {}
            if rec.get("state") not in ("queued", "running") or not isinstance(req, dict):
                continue
            scene = str(req.get("scene") or "default")
            needs = {"objects": req.get("object") == name, "scenes": scene == name,
                     "robots": (req.get("robot") or robot_of(scene)) == name}[kind]
            if needs:
                out.append(str(rec.get("id") or p.stem))
        return sorted(out)

    def refuse_if_needed(self, kind: str, name: str, what: str = "deleted") -> None:
        """ConflictError naming the unfinished jobs that need ``name`` (``jobs_needing``)."""
        ids = self.jobs_needing(kind, name)
        if ids:
            shown = ", ".join(ids[:5]) + (f" and {len(ids) - 5} more" if len(ids) > 5 else "")
            raise ConflictError(f"{kind[:-1]} {name!r} cannot be {what} while {len(ids)} plan job(s) that need it "
                                f"are queued or running: {shown}; wait for them to finish (GET /api/v1/plans/<id>) "
                                "and try again")

    # ---- zones ------------------------------------------------------------------------------
    def zones(self, name: str) -> list[Zone]:
        self.object_ref(name)
        p = self.root / "zones" / f"{name}.json"
        if not p.is_file():
            return []
        return [Zone.from_dict(d) for d in json.loads(p.read_text())]

    def set_zones(self, name: str, zones: list[Zone]) -> list[Zone]:
        self.object_ref(name)
        zones = [Zone.from_dict(z.to_dict()) for z in zones]  # every number within a zone's ranges, before it is kept
        names = [z.name for z in zones]
        if len(set(names)) != len(names):
            raise StudioError("zone names must be unique; repeated: "
                              + ", ".join(sorted({n for n in names if names.count(n) > 1})))
        atomic_write_text(self.root / "zones" / f"{name}.json",
                          json.dumps([z.to_dict() for z in zones], indent=1, allow_nan=False))
        return zones

    # ---- plans and jobs ---------------------------------------------------------------------
    def _id(self, job_id: str) -> str:
        if not isinstance(job_id, str) or not JOB_ID_RE.match(job_id):
            raise NotFoundError(f"no plan {str(job_id)[:40]!r}: plan ids are 32 hexadecimal characters")
        return job_id

    def plan_path(self, job_id: str) -> Path:
        return self.root / "plans" / f"{self._id(job_id)}.json"

    def job_path(self, job_id: str) -> Path:
        return self.root / "jobs" / f"{self._id(job_id)}.json"

    def write_job(self, job_id: str, record: dict) -> None:
        atomic_write_text(self.job_path(job_id), json.dumps(record, allow_nan=False))

    def read_job(self, job_id: str) -> dict:
        p = self.job_path(job_id)
        if not p.is_file():
            raise NotFoundError(f"no plan job {job_id!r}")
        rec = json.loads(p.read_text())
        plan_path = self.plan_path(job_id)
        if rec.get("state") in ("queued", "running") and plan_path.is_file() \
                and time.time() - plan_path.stat().st_mtime > RECORD_LAG:
            # the worker wrote the plan and the server died before the record caught up: the plan says
            # how it ended, so the record does too (never "done" with no status). A fresh plan is
            # left to the server, whose record (with the timing) follows within milliseconds.
            try:
                plan = json.loads(self.plan_path(job_id).read_text())
                rec.update(state="done", status=plan.get("status"), reason=plan.get("reason"), mode=plan.get("mode"),
                           robot=(plan.get("robot") or {}).get("name"), object=(plan.get("object") or {}).get("name"))
            except (OSError, ValueError):
                rec["state"] = "done"
        return rec

    def clean_stale(self, older_than: float = 30.0, extra: tuple = ()) -> list[str]:
        """Remove the temporaries a killed process left — ``.*.tmp`` files and folders (atomic writes,
        uploads being unpacked) and ``.check-*.yaml`` — older than ``older_than`` [s], in the data
        folder's objects/ (and each object's folder), zones/, plans/, jobs/ and the folders in
        ``extra`` (a workspace's robots/ and scenes/). Returns what was removed (names)."""
        import shutil

        cutoff, gone = time.time() - older_than, []
        folders = [self.root / d for d in ("objects", "zones", "plans", "jobs")] + [Path(e) for e in extra]
        folders += [p for p in (self.root / "objects").iterdir() if p.is_dir() and not p.name.startswith(".")]
        for folder in folders:
            if not folder.is_dir():
                continue
            for p in folder.iterdir():
                stale = p.name.startswith(".") and (p.name.endswith(".tmp") or p.name.startswith(".check-"))
                try:
                    if not stale or p.lstat().st_mtime > cutoff:
                        continue
                    shutil.rmtree(p) if p.is_dir() and not p.is_symlink() else p.unlink()
                    gone.append(str(p.relative_to(self.root)) if p.is_relative_to(self.root) else p.name)
                except OSError:
                    continue
        return gone

    def jobs(self) -> list[dict]:
        out = []
        for p in (self.root / "jobs").glob("*.json"):
            try:
                out.append(self.read_job(p.stem))
            except (NotFoundError, ValueError):
                continue
        return sorted(out, key=lambda r: r.get("created", 0), reverse=True)

    def plan_text(self, job_id: str) -> str:
        p = self.plan_path(job_id)
        if not p.is_file():
            raise NotFoundError(f"no stored plan {job_id!r}")
        return p.read_text()

    def import_plan(self, doc: dict) -> dict:
        """Store a plan JSON document made elsewhere as a finished job; returns its job record.
        Refused with a ConfigError saying why: an unknown major schema version, a document that
        does not follow the schema, or one that fails a check of the referee (``planner.referee``:
        replay, continuity, limits, collisions, etiquette). A failed plan is stored as the failure it
        reports (its status is the job's); the rest of its checks must pass all the same."""
        from ..planner.plan_json import load_plan
        from ..planner.referee import STATUS, referee

        _check_plan_version(doc.get("schema_version"))
        try:
            text = json.dumps(doc, allow_nan=False)
        except ValueError:
            raise ConfigError("the document holds NaN or infinity (or a number too large for a double): every "
                              "number in a plan must be finite") from None
        parsed = load_plan(text)
        verdict = referee(parsed, self.config, objects=self.load, workspace=self.workspace)
        problems = [c.message for c in verdict.failed if c.name != STATUS or parsed.status == "ok"]
        if problems:
            raise ConfigError("the plan fails the referee's checks: " + "; ".join(problems[:8]))
        jid = uuid.uuid4().hex
        atomic_write_text(self.plan_path(jid), parsed.model_dump_json(indent=1) + "\n")
        record = {"id": jid, "state": "done", "request": {"imported": True}, "created": time.time(),
                  "finished": time.time(), "status": parsed.status, "reason": parsed.reason, "mode": parsed.mode,
                  "robot": parsed.robot.name, "object": parsed.object.name}
        self.write_job(jid, record)
        return record


def _check_plan_version(version) -> None:
    """ConfigError unless ``version`` has this studio's major plan schema version."""
    from ..planner.plan_json import SCHEMA_VERSION

    major = SCHEMA_VERSION.split(".")[0]
    if not isinstance(version, str):
        raise ConfigError(f"the document has no schema_version; this studio reads {SCHEMA_VERSION}")
    if version.split(".")[0] != major:
        raise ConfigError(f"plan schema version {version[:20]!r} is not supported: this studio reads major version "
                          f"{major} (schema {SCHEMA_VERSION}); export the plan again with a matching studio")
