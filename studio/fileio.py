"""Files written whole or not at all: a temp file in the same folder, fsync, then ``os.replace``.

Every file the studio writes that a reader may see (plans, job records, rows, annotations, zones,
reports, copied scans) goes through here, so a killed process never leaves half a file; what it
leaves are ``.<name>.*.tmp`` temporaries, which a server starting on the folder removes
(``serving.store.DataStore.clean_stale``)."""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path


def _atomic(path: Path, fill: Callable[[str], None]) -> None:
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        fill(tmp)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def atomic_write_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically (temp file, fsync, rename)."""
    def fill(tmp: str) -> None:
        with open(tmp, "w") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())

    _atomic(path, fill)


def atomic_copy(src: Path, dst: Path) -> None:
    """Copy ``src`` to ``dst`` atomically, keeping its mode (mkstemp makes the temporary private)."""
    def fill(tmp: str) -> None:
        shutil.copyfile(src, tmp)
        shutil.copymode(src, tmp)

    _atomic(dst, fill)
