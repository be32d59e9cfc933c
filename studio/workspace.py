"""Where the studio's data lives: the built-in library (objects, robots, configs) and the user's
workspace, as one value: ``Workspace``.

The built-in library is the repository root next to the package (editable installs and source
checkouts); ``HSTUDIO_HOME`` points the studio at another data root with the same layout. A
**workspace** folder holds the user's own ``objects/<name>/object.yaml``, ``robots/<name>/robot.yaml``,
``scenes/<name>.yaml`` (or ``scenes/<name>/scene.yaml``, a scene with files of its own) and
``grippers/<name>.yaml``, merged with the built-in library: a workspace entry shadows a built-in one
of the same name (``Workspace.named`` says which is which).

A process builds its ``Workspace`` once where it starts (``hstudio --workspace DIR``, the servers'
data folder, or ``Workspace.from_env()``: ``HSTUDIO_WORKSPACE``, read, never written) and passes it
to what loads things; the loaders' ``workspace=None`` means ``Workspace.from_env()``, for the
library used from Python.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

# kind -> (the built-in folder under the data root, the workspace subfolder, the patterns of an
# entry: a file's name is its stem, a folder's file (``*/…``) takes the folder's name; within a
# folder the first pattern wins)
_LAYOUT = {
    "objects": ("objects", "objects", ("*/object.yaml",)),
    "robots": ("robots", "robots", ("*/robot.yaml",)),
    "scenes": ("configs/scenes", "scenes", ("*/scene.yaml", "*.yaml")),
    "grippers": ("configs/grippers", "grippers", ("*.yaml",)),
}


@dataclass(frozen=True)
class Workspace:
    """home: the data root of the built-in library (holding ``objects/``, ``robots/``,
    ``configs/``); user: the user's workspace folder, or None."""

    home: Path
    user: Path | None = None

    @staticmethod
    def from_env() -> Workspace:
        """``HSTUDIO_HOME`` (default: next to the package) and ``HSTUDIO_WORKSPACE`` (default: none)."""
        home = os.environ.get("HSTUDIO_HOME")
        user = os.environ.get("HSTUDIO_WORKSPACE")
        return Workspace(Path(home).resolve() if home else Path(__file__).resolve().parent.parent,
                         Path(user).expanduser().resolve() if user else None)

    def with_user(self, folder: Path | str | None) -> Workspace:
        """This library with ``folder`` as the user's workspace (None: none)."""
        return Workspace(self.home, None if folder is None else Path(folder).expanduser().resolve())

    def library_dirs(self, kind: str) -> list[tuple[str, Path]]:
        """[(origin, folder)] searched for ``kind`` ('objects', 'robots', 'scenes', 'grippers'),
        first wins: ('workspace', <user>/<kind>) when there is a user folder, then ('built-in', …)."""
        builtin, sub, _ = _LAYOUT[kind]
        return ([("workspace", self.user / sub)] if self.user is not None else []) + [("built-in", self.home / builtin)]

    def named(self, kind: str, only: str | None = None) -> dict[str, tuple[str, Path]]:
        """name -> (origin, path of its file) for every entry of ``kind``, the workspace's shadowing
        the built-in library's (``only``: 'workspace' or 'built-in' alone); sorted by name. The name
        of an object, a robot or a scene folder is the folder's, of a scene or gripper file its stem."""
        out: dict[str, tuple[str, Path]] = {}
        for origin, folder in self.library_dirs(kind):
            if only is not None and origin != only:
                continue
            for pattern in _LAYOUT[kind][2]:
                for p in sorted(folder.glob(pattern)) if folder.is_dir() else ():
                    name = p.parent.name if "/" in pattern else p.stem
                    if not name.startswith("."):  # an upload being unpacked
                        out.setdefault(name, (origin, p))
        return dict(sorted(out.items()))


def current(workspace: Workspace | None = None) -> Workspace:
    """``workspace``, or the one the environment names (``Workspace.from_env``)."""
    return workspace if workspace is not None else Workspace.from_env()


def data_root() -> Path:
    """The folder holding ``objects/``, ``robots/`` and ``configs/`` (``HSTUDIO_HOME``)."""
    return Workspace.from_env().home


def objects_dir() -> Path:
    return data_root() / "objects"


def configs_dir() -> Path:
    return data_root() / "configs"


def inside(path: Path, root: Path) -> bool:
    """True when ``path`` resolves (symlinks followed) to ``root`` or below it."""
    try:
        Path(path).resolve().relative_to(Path(root).resolve())
        return True
    except ValueError:
        return False


def workspace_dir(workspace: Workspace | None = None) -> Path | None:
    """The user's workspace folder, or None when there is none."""
    return current(workspace).user


def named(kind: str, only: str | None = None, workspace: Workspace | None = None) -> dict[str, tuple[str, Path]]:
    """``Workspace.named`` of ``workspace`` (default: the environment's)."""
    return current(workspace).named(kind, only)
