"""Mesh reading that never leaves its folder, and validation of the raw arrays.

Meshes are read from bytes with a resolver confined to the model's folder (or no resolver at all for
uploads), loaded unprocessed so that NaN vertices or bad indices are seen rather than silently
dropped, validated, and only then processed.
"""

from __future__ import annotations

import gc
import io
import re
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import trimesh
from trimesh.resolvers import Resolver

from ..archives import inflate
from ..errors import Busy, MeshError, PathEscapeError
from ..workspace import inside

MESH_SUFFIXES = ("stl", "obj", "ply", "off", "glb", "gltf", "dae", "3mf")
#: [m] per unit of a 3MF's ``<model unit=…>`` (3MF core spec; millimeter when it says none)
THREEMF_UNITS = {"micron": 1e-6, "millimeter": 1e-3, "centimeter": 1e-2, "inch": 0.0254, "foot": 0.3048, "meter": 1.0}


class FolderResolver(Resolver):
    """Serves files referenced by a mesh (OBJ ``mtllib``, glTF buffers) from one folder only.

    Any reference that resolves outside the folder (``../``, absolute paths, symlinks out) is refused
    and recorded in ``refused``; nothing outside is ever opened.
    """

    def __init__(self, root: Path):
        self.root = Path(root).resolve()
        self.refused: list[str] = []

    def _path(self, name: str) -> Path:
        name = str(name).replace("\\", "/")
        if "://" in name or name.startswith("/"):
            self.refused.append(name)
            raise PathEscapeError(f"reference {name!r} is not a relative path inside {self.root}")
        p = self.root / name
        if not inside(p, self.root):
            self.refused.append(name)
            raise PathEscapeError(f"reference {name!r} escapes the model folder {self.root}")
        return p.resolve()

    def get(self, name):
        p = self._path(name)
        if not p.is_file():
            raise FileNotFoundError(f"{name!r} not found in {self.root}")
        return p.read_bytes()

    def write(self, name, data):  # the studio never writes through a resolver
        raise PathEscapeError("writing through a mesh resolver is not allowed")

    def namespaced(self, namespace):
        return FolderResolver(self.root / namespace) if inside(self.root / namespace, self.root) else self

    def keys(self):
        return (str(p.relative_to(self.root)) for p in self.root.rglob("*") if p.is_file())


PARSE_SLOTS = 2  # uploads checked at once by one server; each takes up to ~40x its file in memory while parsed
PARSE_WAIT = 120.0  # [s] an upload waits this long for a slot, then gets 503 (Retry-After)
_parsing = threading.BoundedSemaphore(PARSE_SLOTS)


_held = threading.local()


@contextmanager
def parse_slot(wait: float = PARSE_WAIT) -> Iterator[None]:
    """Hold one of the server's PARSE_SLOTS while an upload is read and checked (parsed, loaded): N
    uploads at once take the memory of PARSE_SLOTS, the others wait their turn on disk, where the
    server spooled their bodies (then Busy). The memory a check used is freed when it ends (a full
    garbage collection, ~0.1 s). Re-entrant within a thread."""
    if getattr(_held, "depth", 0):
        _held.depth += 1
        try:
            yield
        finally:
            _held.depth -= 1
        return
    if not _parsing.acquire(timeout=wait):
        raise Busy(f"{PARSE_SLOTS} uploads are being checked and this one waited {wait:g} s; retry shortly", 10)
    _held.depth = 1
    try:
        yield
    finally:
        _held.depth = 0
        gc.collect()  # a parsed mesh's arrays sit in reference cycles (trimesh's caches): free them now
        _parsing.release()


def mesh_from_bytes(data: bytes, file_type: str, *, resolver: Resolver | None = None,
                    max_faces: int = 500_000, source: str = "mesh") -> trimesh.Trimesh:
    """Parse mesh bytes of ``file_type`` into a validated, processed ``Trimesh``. A 3MF, which
    states its own unit, comes back in metres (its members first inflated with their real sizes
    counted, ``studio.archives``); other formats as the file's numbers are.

    Raises ``MeshError`` for unreadable, empty, non-finite, badly indexed or oversized meshes.
    """
    ft = file_type.lower().lstrip(".")
    if ft not in MESH_SUFFIXES:
        raise MeshError(f"{source}: unsupported mesh format {file_type!r}; valid: {', '.join(MESH_SUFFIXES)}")
    if not data:
        raise MeshError(f"{source}: the file is empty (0 bytes)")
    if ft == "3mf":  # (trimesh inflates each member in one call: first check what they really inflate to)
        inflate(data, source, keep=False, error=MeshError)
    try:
        loaded = trimesh.load(io.BytesIO(data), file_type=ft, resolver=resolver, process=False)
    except PathEscapeError:
        raise
    except Exception as exc:  # parsers raise anything on corrupt input
        raise MeshError(f"{source}: could not parse as {ft.upper()}: {type(exc).__name__}: {exc}"[:500]) from None
    vertices, faces = _arrays(loaded, source)
    if ft == "3mf":
        vertices = vertices * _threemf_scale(loaded, source)
    if ft == "ply":
        _check_ply_counts(data, len(vertices), len(faces), source)
    elif ft == "off":
        _check_off_counts(data, len(vertices), len(faces), source)
    elif ft == "obj":
        _check_obj_faces(data, source)
    return validate_arrays(vertices, faces, max_faces=max_faces, source=source)


def _threemf_scale(loaded, source: str) -> float:
    """[m] per unit of a loaded 3MF (trimesh keeps ``<model unit=…>`` in ``metadata['units']``)."""
    unit = str(getattr(loaded, "metadata", {}).get("units") or "millimeter").strip().lower()
    unit = {"millimeters": "millimeter"}.get(unit, unit)  # (trimesh's spelling of the spec's default)
    if unit not in THREEMF_UNITS:
        raise MeshError(f"{source}: the 3MF's unit {unit[:40]!r} is not a 3MF unit; valid: {', '.join(THREEMF_UNITS)}")
    return THREEMF_UNITS[unit]


def _check_ply_counts(data: bytes, n_vertices: int, n_faces: int, source: str) -> None:
    """A PLY header declares its element counts; a file holding fewer is truncated (trimesh would
    silently load what is there)."""
    head = data[:4096].split(b"end_header", 1)[0].decode("ascii", errors="replace")
    declared = {}
    for line in head.splitlines():
        parts = line.split()
        if len(parts) == 3 and parts[0] == "element" and parts[2].isdigit():
            declared[parts[1]] = int(parts[2])
    for what, got in (("vertex", n_vertices), ("face", n_faces)):
        if what in declared and got < declared[what]:  # (more faces is fine: quads are split in two)
            raise MeshError(f"{source}: the PLY header declares {declared[what]} {what} elements but the file "
                            f"holds {got}; the file is truncated or corrupt")


def _check_off_counts(data: bytes, n_vertices: int, n_faces: int, source: str) -> None:
    """An OFF file's first line after the keyword declares its vertex and face counts; fewer in the
    file is a truncated or forged one (trimesh loads what is there)."""
    tokens: list[str] = []
    for line in data[:4096].decode("ascii", errors="replace").splitlines():
        tokens += line.split("#", 1)[0].split()
        if len(tokens) >= 3:
            break
    if not tokens or not tokens[0].upper().endswith("OFF"):
        return
    counts = tokens[1:3]
    if len(counts) < 2 or not all(t.isdigit() for t in counts):
        raise MeshError(f"{source}: the OFF header has no vertex and face counts after {tokens[0]!r}")
    nv, nf = (int(t) for t in counts)
    if n_vertices < nv or n_faces < nf:  # (more faces is fine: polygons are split into triangles)
        raise MeshError(f"{source}: the OFF header declares {nv} vertices and {nf} faces but the file holds "
                        f"{n_vertices} and {n_faces}; the file is truncated or corrupt")


_OBJ_INDEX_0 = re.compile(rb"(?m)^f[ \t](?:[^\n]*?[ \t])?[-+]?0+(?=[/ \t\r]|$)")
_OBJ_SHORT_FACE = re.compile(rb"(?m)^f(?:[ \t]+[^ \t\r\n]+){0,2}[ \t]*\r?$")


def _check_obj_faces(data: bytes, source: str) -> None:
    """OBJ vertex indices count from 1 (negative: from the end), so 0 is invalid; a face names at
    least 3 vertices (fewer: a file cut off in mid-line, or corrupt). trimesh takes either quietly."""
    for pattern, what in ((_OBJ_INDEX_0, "vertex index 0 (OBJ indices count from 1)"),
                          (_OBJ_SHORT_FACE, "fewer than 3 vertices (a truncated or corrupt file)")):
        m = pattern.search(data)
        if m:
            line = data.count(b"\n", 0, m.start()) + 1
            raise MeshError(f"{source}: line {line} is a face with {what}: {m.group(0)[:60].decode('ascii', 'replace')!r}")


def _arrays(loaded, source: str) -> tuple[np.ndarray, np.ndarray]:
    if isinstance(loaded, trimesh.Scene):
        parts = [g for g in loaded.dump() if isinstance(g, trimesh.Trimesh)] if loaded.geometry else []
        if not parts:
            raise MeshError(f"{source}: the file holds no triangle geometry")
        offs = np.cumsum([0] + [len(g.vertices) for g in parts[:-1]])
        v = np.vstack([np.asarray(g.vertices, dtype=float) for g in parts])
        f = np.vstack([np.asarray(g.faces, dtype=np.int64) + o for g, o in zip(parts, offs)])
        return v, f
    if not isinstance(loaded, trimesh.Trimesh):
        raise MeshError(f"{source}: the file holds a {type(loaded).__name__}, not a triangle mesh")
    return np.asarray(loaded.vertices, dtype=float), np.asarray(loaded.faces, dtype=np.int64)


def validate_arrays(vertices: np.ndarray, faces: np.ndarray, *, max_faces: int = 500_000,
                    source: str = "mesh") -> trimesh.Trimesh:
    """Check raw arrays, then build the processed mesh (merged vertices, no degenerate faces)."""
    v = np.asarray(vertices, dtype=float).reshape(-1, 3) if np.size(vertices) else np.zeros((0, 3))
    f = np.asarray(faces).reshape(-1, 3) if np.size(faces) else np.zeros((0, 3), dtype=np.int64)
    if len(f) == 0 or len(v) == 0:
        raise MeshError(f"{source}: the mesh is empty ({len(v)} vertices, {len(f)} faces); "
                        "a mesh needs at least one triangle")
    if len(f) > max_faces:
        raise MeshError(f"{source}: {len(f)} faces is over the limit of {max_faces}; "
                        "decimate the mesh or raise limits.max_faces")
    if not np.all(np.isfinite(v)):
        bad = int(np.count_nonzero(~np.all(np.isfinite(v), axis=1)))
        raise MeshError(f"{source}: {bad} of {len(v)} vertices are not finite (NaN or infinity); "
                        "every coordinate must be a finite number")
    if not np.issubdtype(f.dtype, np.integer):
        raise MeshError(f"{source}: face indices must be integers, got {f.dtype}")
    if f.min() < 0 or f.max() >= len(v):
        raise MeshError(f"{source}: face indices must lie in [0, {len(v) - 1}], "
                        f"found {int(f.min())}..{int(f.max())}")
    mesh = trimesh.Trimesh(v, f, process=True, validate=False)
    mesh.update_faces(mesh.nondegenerate_faces())
    _drop_repeated_faces(mesh)
    mesh.remove_unreferenced_vertices()
    if len(mesh.faces) == 0:
        raise MeshError(f"{source}: every face is degenerate (zero area); no usable triangle")
    return mesh


def _drop_repeated_faces(mesh: trimesh.Trimesh) -> None:
    """Keep one of each face repeated with the same vertices in the same turn (a file that lists its
    faces many times, instances stacked in one place once their vertices are merged): copies add
    nothing but cost (every ray through them hits each copy). A face and its reverse both stay (the
    two sides of a sheet)."""
    f = np.asarray(mesh.faces)
    k = f.argmin(axis=1)[:, None]
    turned = np.take_along_axis(f, (k + np.arange(3)) % 3, axis=1)  # the same cycle, lowest index first
    _, first = np.unique(turned, axis=0, return_index=True)
    if len(first) < len(f):
        keep = np.zeros(len(f), bool)
        keep[first] = True
        mesh.update_faces(keep)


def read_mesh_file(path: Path, root: Path, *, max_faces: int, max_bytes: int) -> tuple[trimesh.Trimesh, list[str]]:
    """Read a mesh file that must lie inside ``root``; references are confined to its folder too.

    Returns the mesh and the list of refused outside references (already ignored).
    """
    path = Path(path)
    if not inside(path, root):
        raise PathEscapeError(f"mesh path {str(path)!r} lies outside the model folder {root}")
    if not path.is_file():
        raise MeshError(f"mesh file not found: {path}")
    size = path.stat().st_size
    if size > max_bytes:
        raise MeshError(f"{path.name}: {size} bytes is over the limit of {max_bytes}")
    resolver = FolderResolver(path.parent)
    mesh = mesh_from_bytes(path.read_bytes(), path.suffix, resolver=resolver,
                           max_faces=max_faces, source=path.name)
    return mesh, list(resolver.refused)
