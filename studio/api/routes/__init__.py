"""The API's routers, one module per resource; ``create_app`` includes them under ``PREFIX``
(``pages`` at the root)."""

from __future__ import annotations

from collections.abc import Iterable

from ...errors import UnknownNameError

PREFIX = "/api/v1"


def require_known(kind: str, name: str, valid: Iterable[str]) -> str:
    """``name`` if it is one of ``valid``, else ``UnknownNameError`` (404) listing them."""
    valid = list(valid)
    if name not in valid:
        raise UnknownNameError(kind, name[:64], valid)
    return name
