"""Headless Debian Chromium through Python playwright (playwright's own browser download is never used)."""

from __future__ import annotations

import os
import shutil

ARGS = ["--no-sandbox", "--disable-dev-shm-usage", "--disable-background-networking", "--disable-component-update",
        "--disable-sync", "--no-first-run", "--disable-quic", "--use-angle=swiftshader", "--enable-unsafe-swiftshader"]


def chromium_path() -> str | None:
    for p in (os.environ.get("HSTUDIO_CHROMIUM"), "/usr/bin/chromium", shutil.which("chromium")):
        if p and os.path.exists(p):
            return p
    return None


def launch(pw, *extra: str):
    """Headless Chromium with ``ARGS`` and any ``extra`` command-line switches."""
    path = chromium_path()
    if path is None:
        raise RuntimeError("Debian's chromium is not installed: `apt-get install -y chromium` (make test does this)")
    return pw.chromium.launch(executable_path=path, headless=True, args=[*ARGS, *extra])
