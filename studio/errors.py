"""Exception hierarchy for misuse (bad names, bad files, bad configs).

Expected planning failures are *statuses* with reasons, never exceptions; these classes are for
input that cannot be used at all. Every message says what was wrong and what would be valid, and the
API maps the whole hierarchy to 4xx responses in one place.
"""

from __future__ import annotations

from collections.abc import Iterable


class StudioError(Exception):
    """Base class of every error the studio raises on bad input."""


class UnknownNameError(StudioError, KeyError):
    """A name (object, gripper, robot, scene, role…) that is not one of the valid ones."""

    def __init__(self, kind: str, name: str, valid: Iterable[str]):
        self.kind, self.name, self.valid = kind, name, sorted(valid)
        listed = ", ".join(self.valid) if self.valid else "(none available)"
        super().__init__(f"unknown {kind} {name!r}; valid: {listed}")

    def __str__(self) -> str:  # KeyError would repr() the message
        return self.args[0]


class AnnotationError(StudioError, ValueError):
    """An object.yaml (or a config YAML) that does not follow the documented format."""


class ConfigError(StudioError, ValueError):
    """A planner or gripper configuration that is invalid."""


class URDFError(ConfigError):
    """A URDF or SRDF that cannot be read: not XML, entities, not one tree, a bad number or shape."""


class MeshError(StudioError, ValueError):
    """A mesh that cannot be used: missing, unreadable, empty, non-finite, bad indices, too large."""


class PathEscapeError(StudioError, PermissionError):
    """A file reference that points outside the folder it must stay in."""


class Busy(StudioError):
    """The server is at a bound it keeps (uploads being checked, the planner shutting down): retry
    after ``retry_after`` seconds. Not the request's fault (the API answers 503)."""

    def __init__(self, message: str, retry_after: int = 5):
        self.retry_after = retry_after
        super().__init__(message)


MAX_ERROR_LINES = 12


def format_pydantic_error(source: str, exc, max_lines: int = MAX_ERROR_LINES) -> str:
    """One readable line per pydantic error: ``source: field.path: message``; past ``max_lines``
    the rest is counted, not listed (a wrong kind of document would give thousands)."""
    lines = []
    errors = exc.errors()
    for err in errors[:max_lines]:
        loc = ".".join(str(p) for p in err.get("loc", ())) or "(root)"
        msg = err.get("msg", "invalid")
        if err.get("type") == "extra_forbidden":
            msg = "unknown key"
        lines.append(f"{source}: {loc}: {msg}")
    if len(errors) > max_lines:
        lines.append(f"… and {len(errors) - max_lines} more problems")
    return "; ".join(lines)
