"""Annotating an object while looking at it: an edited copy of an ``ObjectModel`` (its parts, axes,
etiquette, mass, units) checked by the object.yaml format, what each part does to the grasp
candidates, and the object.yaml kept in the workspace — the file the CLI, the API and the studio
all read (``objects/<name>/object.yaml``, the mesh beside it)."""

from __future__ import annotations

import shutil
from dataclasses import replace
from pathlib import Path

import numpy as np
import yaml

from ..config import validate_model
from ..errors import AnnotationError, ConfigError
from ..fileio import atomic_write_text
from ..geometry import rpy_to_matrix, unit
from ..workspace import workspace_dir
from .model import UNITS, Annotation, ObjectModel, Part, PartSpec


def edited(obj: ObjectModel, *, parts=None, up=None, front=None, keep_upright=None, mass=None,
           units=None) -> ObjectModel:
    """A copy of ``obj`` with what is given changed (``parts``: [Part]); its annotation must pass the
    object.yaml format (AnnotationError saying what is wrong). New units rescale the mesh."""
    mesh = obj.mesh
    if units is not None and units != obj.units:
        if units not in UNITS:
            raise AnnotationError(f"unknown units {units!r}; valid: {', '.join(UNITS)}")
        mesh = obj.mesh.copy()
        mesh.apply_scale(UNITS[units] / UNITS[obj.units])
    new = replace(obj, mesh=mesh, parts=tuple(obj.parts if parts is None else parts),
                  up=obj.up if up is None else unit(np.asarray(up, float)),
                  front=obj.front if front is None else unit(np.asarray(front, float)),
                  keep_upright=obj.keep_upright if keep_upright is None else bool(keep_upright),
                  mass=obj.mass if mass is None else float(mass), units=obj.units if units is None else units,
                  cache={} if (parts is not None or units is not None) else obj.cache)
    extent = float(np.max(new.mesh.extents))
    if not 1e-3 <= extent <= 10.0:
        raise AnnotationError(f"in {units}, {obj.name}'s largest extent would be {extent:.4g} m: outside 1 mm..10 m "
                              "for a hand-held object")
    if abs(float(np.dot(new.up, new.front))) > 0.999:
        raise AnnotationError("up and front must not be parallel: front is the side turned to the person")
    validate_model(Annotation, new.annotation_dict(), f"{obj.name}: the edited annotation", error=AnnotationError)
    return new


def part(name: str, role: str, center, size, rpy=(0.0, 0.0, 0.0), R=None) -> Part:
    """A part box checked by the format (name, a role of receiver/hazard/functional/robot, size > 0),
    turned by ``rpy`` or by the rotation matrix ``R`` (3, 3)."""
    spec = validate_model(PartSpec, {"name": name, "role": role, "center": list(map(float, center)),
                                     "size": list(map(float, size)), "rpy": list(map(float, rpy))},
                          f"part {name!r}", error=AnnotationError)
    return Part(spec.name, spec.role, np.array(spec.center, float), np.array(spec.size, float),
                rpy_to_matrix(spec.rpy) if R is None else np.asarray(R, float))


def part_effects(obj: ObjectModel, cands, scored) -> dict[str, tuple[int, str]]:
    """Per part: (how many candidates it concerns, what it does to them) — a receiver or functional
    part: the candidates whose finger contacts lie in it (infeasible); a hazard part: those whose
    receiver's site it takes (infeasible); a robot part: the ones that hold it (preferred)."""
    out: dict[str, tuple[int, str]] = {}
    for p in obj.parts:
        if p.role in ("receiver", "functional"):
            n = int((p.contains(cands.contacts[:, 0]) | p.contains(cands.contacts[:, 1])).sum())
            what = "infeasible: fingers on it"
        elif p.role == "hazard":
            n = int(((scored.codes == "receiver_site_on_hazard") & (scored.reject_parts == p.name)).sum())
            what = "infeasible: the person's grasp would be on it"
        else:
            n = int((p.contains(cands.contacts[:, 0]) | p.contains(cands.contacts[:, 1])).sum())
            what = "preferred: the robot holds it"
        prev = out.get(p.name, (0, what))
        out[p.name] = (prev[0] + n, what)  # a part of several boxes: their candidates add up
    return out


def save_to_workspace(obj: ObjectModel, workspace: Path | None = None) -> Path:
    """Write ``obj``'s annotation as ``<workspace>/objects/<name>/object.yaml`` (atomically), its
    mesh copied beside it when it lives elsewhere (a built-in object annotated again then shadows
    the built-in one, by name). Returns the file."""
    ws = workspace or workspace_dir()
    if ws is None:
        raise ConfigError("no workspace to save the object in: start the studio with --workspace DIR")
    folder = Path(ws) / "objects" / obj.name
    data = obj.annotation_dict()
    validate_model(Annotation, data, f"{obj.name}: object.yaml", error=AnnotationError)  # (before anything is written)
    folder.mkdir(parents=True, exist_ok=True)
    if obj.folder is not None and obj.mesh_file and Path(obj.folder).resolve() != folder.resolve():
        shutil.copyfile(Path(obj.folder) / obj.mesh_file, folder / obj.mesh_file)
    path = folder / "object.yaml"
    atomic_write_text(path, "# annotated in the studio (docs/objects.md)\n" + yaml.safe_dump(data, sort_keys=False))
    return path
