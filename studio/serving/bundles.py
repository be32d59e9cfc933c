"""Robots and scenes brought as a zip: checked, unpacked and kept in the workspace.

A **robot bundle** is a zip holding one ``robot.yaml`` with its URDF, SRDF and meshes below it (in
the layout the robot.yaml's relative paths name, e.g. as ``hstudio robot init`` writes it); it is
kept as ``<workspace>/robots/<name>/``. A **scene bundle** is a zip holding the scene file
(``scene.yaml``, or the only ``.yaml`` at its top level) with the meshes of its obstacles and,
optionally, the objects and the robot it names by path; it is kept as
``<workspace>/scenes/<name>/scene.yaml``. A scene without files of its own may come as the bare
YAML.

The guards are the meshes' ones, and more: the zip's directory is read before anything is inflated
(``store.guard_archive``: total size and ratio), members with absolute paths, ``..``, backslashes,
links or paths too long or deep are refused, every member is inflated in chunks with its real bytes
counted against the limits (``studio.archives``: a zip whose headers lie stops at the limit), every
member must be under the mesh file limit, every mesh is parsed with its
references confined to the bundle and the face cap, and every path the robot.yaml or scene names
must stay inside the bundle. Nothing is written to the workspace unless the robot or scene loads
from the unpacked copy (then one rename). Members of other kinds (a ROS package's CMakeLists.txt,
launch files) are not unpacked; they are listed in the result.
"""

from __future__ import annotations

import os
import shutil
import time
from dataclasses import dataclass
from pathlib import Path, PurePosixPath

import yaml

from ..archives import inflate
from ..config import PlannerConfig, read_yaml_mapping
from ..errors import ConfigError, PathEscapeError, StudioError, UnknownNameError
from ..objects.meshio import parse_slot, read_mesh_file
from ..workspace import Workspace, current, inside
from ..world.scene import is_path
from .uploads import ConflictError, check_name, guard_archive

MESH_SUFFIXES = ("stl", "dae", "obj", "ply", "off", "glb", "gltf")
KEPT_SUFFIXES = {
    "robots": ("yaml", "yml", "urdf", "srdf", "xml", "mtl", "bin", "png", "jpg", "jpeg", *MESH_SUFFIXES),
    "scenes": ("yaml", "yml", "mtl", "bin", "png", "jpg", "jpeg", *MESH_SUFFIXES),
}


@dataclass(frozen=True)
class Bundle:
    """What an upload unpacked: the kind ('robots' or 'scenes'), the name it is kept under, its
    folder in the workspace, the members kept (paths relative to it) and the members left out."""

    kind: str
    name: str
    folder: Path
    kept: tuple
    skipped: tuple


def _members(data: bytes, source: str, max_file_bytes: int) -> dict[str, bytes]:
    """The files of a zip upload, by their path inside it; refused (StudioError) when it is not a
    zip, its directory says it would inflate too far, it names a member outside itself or a link,
    or while inflating its members really do (``archives.inflate``: real bytes counted, whatever
    the headers say)."""
    if data[:4] != b"PK\x03\x04":
        raise StudioError(f"{source}: not a zip archive (upload a .zip of the folder)")
    guard_archive(data, "zip", source)
    return inflate(data, source, max_member=max_file_bytes)


def _root(members: dict[str, bytes], kind: str, source: str) -> tuple[str, str]:
    """(the folder inside the zip that is the bundle, the name of its main file)."""
    if kind == "robots":
        found = sorted((n for n in members if PurePosixPath(n).name == "robot.yaml"), key=lambda n: n.count("/"))
        if not found:
            raise StudioError(f"{source}: no robot.yaml in the archive; a robot bundle is a zip of a folder "
                              "with robot.yaml, its URDF and meshes")
        if len(found) > 1 and found[1].count("/") == found[0].count("/"):
            raise StudioError(f"{source}: {len(found)} robot.yaml files at one level ({', '.join(found[:4])}); "
                              "upload one robot per zip")
        top = found[0]
    else:
        yamls = [n for n in members if PurePosixPath(n).suffix in (".yaml", ".yml")]
        named_scene = sorted((n for n in yamls if PurePosixPath(n).name == "scene.yaml"), key=lambda n: n.count("/"))
        if named_scene:
            top = named_scene[0]
        else:
            least = min((n.count("/") for n in yamls), default=None)
            tops = [n for n in yamls if n.count("/") == least]
            if len(tops) != 1:
                raise StudioError(f"{source}: cannot tell the scene file: name it scene.yaml, or keep one .yaml at "
                                  f"the top of the archive (found: {', '.join(sorted(yamls)[:6]) or 'none'})")
            top = tops[0]
    folder = str(PurePosixPath(top).parent)
    return ("" if folder == "." else folder + "/"), PurePosixPath(top).name


def unpack(data: bytes, filename: str, kind: str, name: str | None, config: PlannerConfig,
           workspace: Workspace | None = None) -> Bundle:
    """Check an uploaded robot or scene (``kind`` 'robots' or 'scenes'; see the module docstring)
    and keep it in the workspace under ``name`` (default: the name in its robot.yaml or scene file).
    Raises StudioError subclasses saying what is wrong; ConflictError when the name is taken. One of
    the server's ``meshio.PARSE_SLOTS`` is held throughout (memory)."""
    with parse_slot():
        return _unpack(data, filename, kind, name, config, workspace)


def _unpack(data: bytes, filename: str, kind: str, name: str | None, config: PlannerConfig,
            workspace: Workspace | None) -> Bundle:
    source = Path(str(filename or "upload")).name[:80]
    space = current(workspace)
    ws = space.user
    if ws is None:
        raise ConfigError("no workspace is set: start the server with --workspace DIR (or its data folder)")
    if len(data) > config.limits.max_file_bytes:
        raise StudioError(f"{source}: {len(data)} bytes is over the limit of {config.limits.max_file_bytes}")
    if kind == "scenes" and data[:4] != b"PK\x03\x04" and source.lower().endswith((".yaml", ".yml")):
        members, prefix, main = {"scene.yaml": data}, "", "scene.yaml"
    else:
        members = _members(data, source, config.limits.max_file_bytes)
        prefix, main = _root(members, kind, source)
    kept, skipped = {}, []
    for n, b in members.items():
        rel = n[len(prefix):]
        if not n.startswith(prefix) or PurePosixPath(n).suffix.lower().lstrip(".") not in KEPT_SUFFIXES[kind]:
            skipped.append(n)
        elif len(b) > config.limits.max_file_bytes:
            raise StudioError(f"{source}: {n[:120]} is {len(b)} bytes, over the limit of {config.limits.max_file_bytes}")
        else:
            kept[rel] = b
    parent = ws / kind
    parent.mkdir(parents=True, exist_ok=True)
    tmp = parent / f".upload-{time.time_ns()}-{os.getpid()}.tmp"
    try:
        for rel, b in kept.items():
            try:
                (tmp / rel).parent.mkdir(parents=True, exist_ok=True)
                (tmp / rel).write_bytes(b)
            except OSError as e:  # (paths are checked first: this is a name the file system refuses)
                raise StudioError(f"{source}: cannot unpack {rel[:120]!r}: {e.strerror or e}") from None
        for rel in kept:
            if PurePosixPath(rel).suffix.lower().lstrip(".") in MESH_SUFFIXES:
                read_mesh_file(tmp / rel, tmp, max_faces=config.limits.max_faces,
                               max_bytes=config.limits.max_file_bytes)
        main_path = tmp / main
        if main != ("robot.yaml" if kind == "robots" else "scene.yaml"):
            main_path = main_path.rename(tmp / "scene.yaml")
        raw = read_yaml_mapping(main_path, kind[:-1])
        final = check_name(str(name or raw.get("name") or Path(source).stem).lower(), f"{kind[:-1]} name")
        if raw.get("name") != final:
            raw["name"] = final
            main_path.write_text(yaml.safe_dump(raw, sort_keys=False))
        if final in space.named(kind, only="built-in"):
            raise ConflictError(f"{final!r} is a built-in {kind[:-1]}; upload under another name")
        _check_refs(kind, raw, tmp, source)
        _load(kind, main_path, space)
        folder = parent / final
        if folder.exists():
            raise ConflictError(f"a {kind[:-1]} named {final!r} is in the workspace already; delete it first or "
                                "choose another name")
        try:
            tmp.rename(folder)
        except OSError:  # another upload of the name won the race
            raise ConflictError(f"a {kind[:-1]} named {final!r} is in the workspace already") from None
    except StudioError as e:  # said without the server's folders; a name the upload gets wrong is a 422
        msg = str(e).replace(f"{tmp}/", "").replace(str(tmp), source).replace(str(ws), "<workspace>")
        if isinstance(e, UnknownNameError):
            raise StudioError(f"{source}: {msg}") from None
        e.args = (msg,)
        raise e from None
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    if kind == "scenes" and (parent / f"{final}.yaml").is_file():
        skipped.append(f"(the workspace's scenes/{final}.yaml is shadowed by the upload)")
    return Bundle(kind, final, folder, tuple(sorted(kept)), tuple(sorted(skipped)))


def _check_refs(kind: str, raw: dict, folder: Path, source: str) -> None:
    """Every path the robot.yaml or scene file names must lie inside the bundle (a robot from an
    installed package, e.g. example-robot-data, is read from the package, confined to it)."""
    refs = []
    if kind == "robots":
        urdf = raw.get("urdf") or {}
        if isinstance(urdf, dict) and not urdf.get("package"):
            refs += [urdf.get("path"), urdf.get("srdf"), urdf.get("package_root"),
                     *(urdf.get("packages") or {}).values()]
        for arm in (raw.get("arms") or {}).values():
            if isinstance(arm, dict) and isinstance(arm.get("gripper"), str) and "." in arm["gripper"]:
                refs.append(arm["gripper"])
    else:
        robot = (raw.get("robot") or {}).get("name") if isinstance(raw.get("robot"), dict) else None
        refs += [robot if robot and is_path(str(robot)) else None]
        refs += [o.get("mesh") for o in raw.get("obstacles") or () if isinstance(o, dict)]
        refs += [o.get("object") for o in raw.get("objects") or () if isinstance(o, dict) and is_path(str(o.get("object")))]
    for ref in refs:
        if ref is None:
            continue
        if not isinstance(ref, str) or Path(ref).is_absolute() or not inside(folder / ref, folder):
            raise PathEscapeError(f"{source}: {str(ref)[:120]!r} lies outside the uploaded bundle; every path in an "
                                  "upload must be relative and stay inside it")


def _load(kind: str, path: Path, space: Workspace) -> None:
    """Load the unpacked robot or scene (the full check: URDF, meshes, chains, placements)."""
    if kind == "robots":
        from ..robots import load_robot

        load_robot(path, space)
    else:
        from ..world.scene import load_scene

        load_scene(path, space)


def delete(kind: str, name: str, workspace: Workspace | None = None) -> None:
    """Remove a robot or scene of the workspace (built-in ones cannot be removed)."""
    space = current(workspace)
    entry = space.named(kind, only="workspace").get(name) if space.user is not None else None
    if entry is None:
        if name in space.named(kind, only="built-in"):
            raise ConflictError(f"{name!r} is a built-in {kind[:-1]}; only the workspace's can be deleted")
        raise UnknownNameError(f"workspace {kind[:-1]}", str(name)[:80], list(space.named(kind, only="workspace")))
    path = entry[1]
    if kind == "robots" or path.name == "scene.yaml":
        shutil.rmtree(path.parent)
    else:
        path.unlink()
