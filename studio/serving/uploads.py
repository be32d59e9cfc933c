"""What an upload must be before anything is kept: a name that cannot leave its folder, a zip that
does not inflate past its limits, an object.yaml that is a mapping of the format; and the errors
the data folder raises (a name taken, something not there)."""

from __future__ import annotations

import io
import re
import zipfile

from ..archives import MAX_INFLATE_RATIO, MAX_INFLATED_BYTES  # (one pair of limits: the inflater's)
from ..config import validate_model, yaml_load
from ..errors import AnnotationError, MeshError, StudioError
from ..objects.model import Annotation

NAME_RE = re.compile(r"[a-z0-9][a-z0-9_-]{0,63}")  # fullmatch: "mug\n" is not "mug"
UPLOAD_SUFFIXES = ("stl", "obj", "ply", "off", "glb", "gltf", "3mf")


class ConflictError(StudioError):
    """A name that is taken (a library object, or an upload of the same name)."""


class NotFoundError(StudioError, LookupError):
    """Something that does not exist in the data folder (a plan id, an object)."""


def check_name(name: str, what: str = "name") -> str:
    if not isinstance(name, str) or not NAME_RE.fullmatch(name):
        raise StudioError(f"invalid {what} {str(name)[:80]!r}: use 1-64 characters a-z, 0-9, '_' or '-', "
                          "starting with a letter or digit")
    return name


def guard_archive(data: bytes, file_type: str, source: str) -> None:
    """Refuse zip-based uploads (3MF) that would inflate past MAX_INFLATED_BYTES or more than
    MAX_INFLATE_RATIO times their size by what their directory declares, before inflating anything
    (``archives.inflate`` then counts the real bytes against the same limits: headers can lie)."""
    if file_type != "3mf" and not data[:4] == b"PK\x03\x04":
        return
    try:
        with zipfile.ZipFile(io.BytesIO(data)) as z:
            total = sum(i.file_size for i in z.infolist())
    except zipfile.BadZipFile as e:
        raise MeshError(f"{source}: not a valid zip archive ({e})") from None
    if total > MAX_INFLATED_BYTES or total > MAX_INFLATE_RATIO * max(len(data), 1):
        raise MeshError(f"{source}: the archive would inflate to {total} bytes from {len(data)} "
                        f"(limits: {MAX_INFLATED_BYTES} bytes, {MAX_INFLATE_RATIO}x); refused before inflating")


def annotation_mapping(text: str) -> dict:
    """An uploaded object.yaml's text as a mapping, or AnnotationError saying what is wrong."""
    data = yaml_load(text, source="object.yaml", error=AnnotationError)  # (bounded: no aliases, capped sizes)
    if not isinstance(data, dict):
        raise AnnotationError("object.yaml: the document must be a mapping (name, mesh, parts…)")
    return data


def validate_annotation(data: dict) -> None:
    validate_model(Annotation, data, "object.yaml", error=AnnotationError)
