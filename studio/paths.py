"""Where the studio's data lives: the object library, robots and configs.

The repository root is found next to the package (editable installs and source checkouts). Set
``HSTUDIO_HOME`` to point the studio at another data root with the same layout.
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
