"""An object's human grasp zones (``/objects/{name}/zones``): object frame, metres."""

from __future__ import annotations

from fastapi import APIRouter

from ..deps import JSON_BODY, StoreDep
from ..problems import responses
from ..schemas import ZonesIn, ZonesOut, zones_out

router = APIRouter(tags=["objects"])


@router.get("/objects/{name}/zones", responses=responses(404, 500))
def get_zones(name: str, store: StoreDep) -> ZonesOut:
    return ZonesOut(object=name, zones=zones_out(store.zones(name)), stored=_stored(store, name))


def _stored(store, name: str) -> str:
    where = f"the data folder's zones/{name}.json"
    return where if store.is_uploaded(name) else f"{where}: a copy for the library object, whose files stay read-only"


@router.put("/objects/{name}/zones", dependencies=JSON_BODY, responses=responses(404, 413, 415, 422, 500))
def put_zones(name: str, body: ZonesIn, store: StoreDep) -> ZonesOut:
    """Replace the object's human grasp zones (object frame, metres). Plans and grasp scores
    use them when a request names none. They are kept in the data folder; for a library object
    that is this server's own copy (the library's files are never written; ``[]`` clears it)."""
    zones = store.set_zones(name, [z.zone() for z in body.zones])
    return ZonesOut(object=name, zones=zones_out(zones), stored=_stored(store, name))
