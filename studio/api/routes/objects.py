"""Objects: the library and the uploads (``/objects``), their meshes, upload and delete."""

from __future__ import annotations

from typing import Annotated, Any, Literal, Optional

from fastapi import APIRouter, File, Form, Response, UploadFile
from fastapi.responses import FileResponse

from ...grasps.document import object_document
from ...objects.meshio import parse_slot
from ...objects.model import ObjectModel, list_objects
from ...serving.uploads import UPLOAD_SUFFIXES
from ..deps import MULTIPART, StoreDep
from ..documents import ObjectOut
from ..problems import ApiError, responses
from ..schemas import ObjectSummary, zones_out
from . import PREFIX

router = APIRouter(tags=["objects"])
MESH_FILE: dict[int | str, dict[str, Any]] = {200: {"content": {"application/octet-stream": {}}, "description": "the mesh file"}}


def object_out(obj: ObjectModel, source: str, zones: list[dict], links: dict[str, str]) -> ObjectOut:
    return ObjectOut(**object_document(obj), source=source, zones=zones, links=links)


@router.get("/objects", responses=responses(500))
def list_objects_(store: StoreDep) -> list[ObjectSummary]:
    """The library (and workspace) objects, then the uploads; once each."""
    uploads = store.uploaded_names()
    return [ObjectSummary(name=n, source="library") for n in list_objects(workspace=store.workspace) if n not in uploads] + \
           [ObjectSummary(name=n, source="upload") for n in uploads]


@router.get("/objects/{name}", responses=responses(404, 422, 500))
def get_object(name: str, store: StoreDep) -> ObjectOut:
    """The object's annotation (object.yaml as JSON), mesh statistics and its human zones."""
    obj = store.load(name)
    return object_out(obj, "upload" if store.is_uploaded(name) else "library", zones_out(store.zones(name)),
                      {"mesh": f"{PREFIX}/objects/{name}/mesh", "zones": f"{PREFIX}/objects/{name}/zones"})


@router.get("/objects/{name}/mesh", response_class=FileResponse, responses={**MESH_FILE, **responses(404, 422, 500)})
def get_mesh(name: str, store: StoreDep):
    """Download the object's mesh file, as stored."""
    p = store.mesh_path(name)
    return FileResponse(p, media_type="application/octet-stream", filename=f"{name}{p.suffix}")


def _suffix(filename: str | None) -> str:
    """The upload's suffix if the API takes it, else 415 listing the valid ones."""
    suffix = (filename or "").rsplit(".", 1)[-1].lower() if "." in (filename or "") else ""
    if suffix not in UPLOAD_SUFFIXES:
        raise ApiError(415, f"unsupported mesh file {str(filename)[:80]!r}; valid suffixes: "
                            f"{', '.join(UPLOAD_SUFFIXES)}")
    return suffix


def _text(upload: Optional[UploadFile]) -> Optional[str]:
    if upload is None:
        return None
    try:
        return upload.file.read().decode("utf-8")
    except UnicodeDecodeError:
        raise ApiError(422, "object.yaml must be UTF-8 text") from None


@router.post("/objects", status_code=201, dependencies=MULTIPART, responses=responses(409, 413, 415, 422, 500, 503))
def upload_object(store: StoreDep,
                  mesh: Annotated[UploadFile, File(description=f"mesh file: {', '.join(UPLOAD_SUFFIXES)}")],
                  annotation: Annotated[Optional[UploadFile], File(description="optional object.yaml")] = None,
                  name: Annotated[Optional[str], Form(max_length=64)] = None,
                  units: Annotated[Literal["m", "cm", "mm"], Form()] = "m") -> ObjectOut:
    """Upload a mesh (and optionally its object.yaml). It is parsed from bytes with no file
    resolver, validated (finite vertices, face indices in range, under the face cap, not an
    archive bomb) and kept in the data folder. The mesh's name in object.yaml is replaced by the
    stored file's."""
    _suffix(mesh.filename)
    with parse_slot():  # (the body waits its turn spooled to disk, not in memory)
        obj = store.upload_object(mesh.file.read(), mesh.filename or "", _text(annotation), name=name, units=units)
    return object_out(obj, "upload", [], {"self": f"{PREFIX}/objects/{obj.name}",
                                          "mesh": f"{PREFIX}/objects/{obj.name}/mesh"})


@router.delete("/objects/{name}", status_code=204, responses=responses(404, 409, 500))
def delete_object(name: str, store: StoreDep) -> Response:
    """Delete an uploaded object (library objects cannot be deleted; 409 naming the plan jobs while
    queued or running ones need it)."""
    store.delete_object(name)
    return Response(status_code=204)
