"""What the benchmarks share: run a script's worker in a fresh Python process (empty caches, so
its first figure is a cold one) and read back its result, the last JSON line it prints."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def run_fresh(script: str, *args: str) -> tuple[dict | None, str]:
    """(result, '') from ``python script *args`` in a fresh interpreter, or (None, why) when it
    failed or printed no JSON line (the last line of its stderr)."""
    p = subprocess.run([sys.executable, script, *args], capture_output=True, text=True, cwd=ROOT)
    lines = [ln for ln in p.stdout.splitlines() if ln.startswith("{")]
    if p.returncode or not lines:
        return None, (p.stderr.strip().splitlines() or ["no output"])[-1]
    return json.loads(lines[-1]), ""
