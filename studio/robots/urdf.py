"""URDF robots: locating the package, reading the URDF, and its collision geometry.

Mesh references are resolved here, never by a library: ``package://NAME/...``, ``file://`` and
relative paths are mapped to a file and refused (``PathEscapeError``) unless they stay inside the
robot's package folder. pinocchio reads the URDF text for the kinematics only (no meshes).
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from urllib.parse import unquote, urlparse

import numpy as np

from ..errors import ConfigError, MeshError, PathEscapeError
from ..geometry import make_T, rpy_to_matrix
from ..workspace import inside
from .urdf_check import read_urdf

#: pip distributions that install ROS-style description packages, and where their share folder is
PACKAGE_DISTRIBUTIONS = {"example-robot-data": ("example-robot-data", "cmeel.prefix/share/example-robot-data")}


def package_folder(name: str) -> Path:
    """The folder of an installed description package (e.g. ``example-robot-data``)."""
    if name not in PACKAGE_DISTRIBUTIONS:
        raise ConfigError(f"unknown robot package {name!r}; known: {', '.join(PACKAGE_DISTRIBUTIONS)} "
                          "(or set urdf.package to null and give a path relative to robot.yaml)")
    dist, rel = PACKAGE_DISTRIBUTIONS[name]
    try:
        d = metadata.distribution(dist)
    except metadata.PackageNotFoundError:
        raise ConfigError(f"robot package {name!r} is not installed: pip install 'handover-studio[robots]' "
                          f"(or pip install {dist}); `make test` installs it") from None
    root = Path(d.locate_file(rel))
    if not root.is_dir():
        raise ConfigError(f"robot package {name!r}: {root} not found in the installed distribution")
    return root


def resolve_mesh_uri(uri: str, urdf_path: Path, packages: dict[str, Path], root: Path) -> Path:
    """Map a URDF mesh reference to a file inside ``root``; anything else is a PathEscapeError."""
    u = urlparse(uri)
    if u.scheme == "package":
        if u.netloc not in packages:
            raise ConfigError(f"{urdf_path.name}: mesh {uri!r} names package {u.netloc!r}; "
                              f"known here: {', '.join(packages)}")
        path = packages[u.netloc] / unquote(u.path).lstrip("/")
    elif u.scheme == "file":
        path = Path(unquote(u.path))
    elif u.scheme == "":
        path = urdf_path.parent / uri
    else:
        raise PathEscapeError(f"{urdf_path.name}: mesh {uri!r}: only package://, file:// and relative paths are read")
    if not inside(path, root):
        raise PathEscapeError(f"{urdf_path.name}: mesh {uri!r} resolves outside the robot's package folder {root}")
    return path.resolve()


@dataclass(frozen=True)
class URDFShape:
    """One collision element: kind box|sphere|cylinder|mesh; params (size (3,) / radius, length /
    vertices (V, 3) of the mesh's convex hull); origin (4, 4) in the link frame; display: the mesh
    itself, (vertices (V, 3), faces (F, 3)) scaled, for drawing (None for primitives)."""

    link: str
    kind: str
    params: tuple
    origin: np.ndarray
    display: tuple | None = None


def _origin(el) -> np.ndarray:
    o = el.find("origin")
    if o is None:
        return np.eye(4)
    xyz = [float(v) for v in o.get("xyz", "0 0 0").split()]
    rpy = [float(v) for v in o.get("rpy", "0 0 0").split()]
    return make_T(rpy_to_matrix(rpy), np.array(xyz))


def collision_shapes(urdf_path: Path, links: set[str], packages: dict[str, Path], root: Path) -> list[URDFShape]:
    """The URDF collision elements of ``links``; meshes become their convex hulls (trimesh)."""
    import trimesh

    tree = read_urdf(urdf_path)[1]
    out = []
    for link in tree.findall("link"):
        name = link.get("name")
        if name not in links:
            continue
        for col in link.findall("collision"):
            geo = col.find("geometry")
            if geo is None or len(geo) == 0:
                continue
            g = geo[0]
            T = _origin(col)
            if g.tag == "box":
                out.append(URDFShape(name, "box", tuple(float(v) for v in g.get("size").split()), T))
            elif g.tag == "sphere":
                out.append(URDFShape(name, "sphere", (float(g.get("radius")),), T))
            elif g.tag == "cylinder":
                out.append(URDFShape(name, "cylinder", (float(g.get("radius")), float(g.get("length"))), T))
            elif g.tag == "mesh":
                path = resolve_mesh_uri(g.get("filename"), urdf_path, packages, root)
                scale = np.array([float(v) for v in g.get("scale", "1 1 1").split()])
                try:
                    data = path.read_bytes()
                    m = trimesh.load(trimesh.util.wrap_as_stream(data), file_type=path.suffix.lstrip(".").lower(),
                                     force="mesh", process=False)
                except Exception as e:  # noqa: BLE001 - any reader failure is a bad robot file
                    raise MeshError(f"{urdf_path.name}: link {name!r}: cannot read collision mesh {path.name}: {e}; "
                                    "give the link primitive shapes in robot.yaml 'shapes:'") from None
                V = np.asarray(m.vertices, float) * scale
                hull = trimesh.convex.convex_hull(V)
                out.append(URDFShape(name, "mesh", (np.asarray(hull.vertices, float),), T,
                                     (V, np.asarray(m.faces, np.int64))))
    return out
