"""Where the studio's data lives: the built-in library (objects, robots, configs) and the user's
workspace.

The repository root is found next to the package (editable installs and source checkouts); set
``HSTUDIO_HOME`` to point the studio at another data root with the same layout. A **workspace**
(``HSTUDIO_WORKSPACE``, or ``hstudio --workspace DIR``) is one folder of the user's own
``objects/<name>/object.yaml``, ``robots/<name>/robot.yaml``, ``scenes/<name>.yaml`` (or
``scenes/<name>/scene.yaml``, a scene with files of its own) and ``grippers/<name>.yaml``, merged with the
built-in library: a workspace entry shadows a built-in
one of the same name (``named`` says which is which).
"""

from __future__ import annotations

import os
from pathlib import Path


def data_root() -> Path:
    """The folder holding ``objects/``, ``robots/`` and ``configs/``."""
    env = os.environ.get("HSTUDIO_HOME")
    return Path(env).resolve() if env else Path(__file__).resolve().parent.parent


def objects_dir() -> Path:
    return data_root() / "objects"


def configs_dir() -> Path:
    return data_root() / "configs"


def grippers_dir() -> Path:
    return configs_dir() / "grippers"


def inside(path: Path, root: Path) -> bool:
    """True when ``path`` resolves (symlinks followed) to ``root`` or below it."""
    try:
        Path(path).resolve().relative_to(Path(root).resolve())
        return True
    except ValueError:
        return False


# kind -> (the built-in folder, the workspace subfolder, the patterns of an entry: a file's name is its
# stem, a folder's file (``*/…``) takes the folder's name; within a folder the first pattern wins)
_LAYOUT = {
    "objects": (lambda: objects_dir(), "objects", ("*/object.yaml",)),
    "robots": (lambda: data_root() / "robots", "robots", ("*/robot.yaml",)),
    "scenes": (lambda: configs_dir() / "scenes", "scenes", ("*/scene.yaml", "*.yaml")),
    "grippers": (lambda: grippers_dir(), "grippers", ("*.yaml",)),
}


def workspace_dir() -> Path | None:
    """The user's workspace folder (``HSTUDIO_WORKSPACE``), or None when none is set."""
    env = os.environ.get("HSTUDIO_WORKSPACE")
    return Path(env).expanduser().resolve() if env else None


def library_dirs(kind: str) -> list[tuple[str, Path]]:
    """[(origin, folder)] searched for ``kind`` ('objects', 'robots', 'scenes', 'grippers'), first
    wins: ('workspace', <workspace>/<kind>) when a workspace is set, then ('built-in', …)."""
    builtin, sub, _ = _LAYOUT[kind]
    ws = workspace_dir()
    return ([("workspace", ws / sub)] if ws is not None else []) + [("built-in", builtin())]


def named(kind: str, only: str | None = None) -> dict[str, tuple[str, Path]]:
    """name -> (origin, path of its file) for every entry of ``kind``, the workspace's shadowing the
    built-in library's (``only``: 'workspace' or 'built-in' alone); sorted by name. The name of an
    object, a robot or a scene folder is the folder's, of a scene or gripper file its stem."""
    out: dict[str, tuple[str, Path]] = {}
    for origin, folder in library_dirs(kind):
        if only is not None and origin != only:
            continue
        for pattern in _LAYOUT[kind][2]:
            for p in sorted(folder.glob(pattern)) if folder.is_dir() else ():
                name = p.parent.name if "/" in pattern else p.stem
                if not name.startswith("."):  # an upload being unpacked
                    out.setdefault(name, (origin, p))
    return dict(sorted(out.items()))
