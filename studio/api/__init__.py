"""The REST API shell (FastAPI): ``create_app`` and its ``Settings``. Nothing else in ``studio``
imports FastAPI."""

from .app import create_app
from .settings import Settings

__all__ = ["create_app", "Settings"]
