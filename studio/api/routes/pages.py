"""The web pages (``web/``, no build step), Swagger UI served from the installed fastapi-swagger
package (nothing from a CDN), and the link to the 3D studio. None of it is in the OpenAPI schema."""

from __future__ import annotations

from pathlib import Path

import fastapi_swagger
from fastapi import APIRouter, FastAPI, Request
from fastapi.openapi.docs import get_swagger_ui_html
from fastapi.responses import FileResponse, RedirectResponse
from fastapi.staticfiles import StaticFiles

from ...workspace import data_root
from ..deps import StoreDep
from ..problems import ApiError

router = APIRouter(include_in_schema=False)


def mount_static(app: FastAPI) -> None:
    """Serve ``web/`` at /web and Swagger UI's files at /_swagger; the pages below read app.state.web."""
    app.state.web = data_root() / "web"
    app.mount("/web", StaticFiles(directory=app.state.web), name="web")
    app.mount("/_swagger", StaticFiles(directory=Path(fastapi_swagger.__file__).parent / "resources"), name="swagger")


def _page(request: Request, name: str, media_type: str) -> FileResponse:
    return FileResponse(request.app.state.web / name, media_type=media_type)


@router.get("/docs")
def docs():
    """Swagger UI 5 from the installed fastapi-swagger package: nothing is fetched from a CDN."""
    return get_swagger_ui_html(openapi_url="/openapi.json", title="Handover Studio API",
                               swagger_js_url="/_swagger/swagger-ui-bundle.js",
                               swagger_css_url="/_swagger/swagger-ui.css",
                               swagger_favicon_url="/favicon.ico")


@router.get("/favicon.ico")
def favicon(request: Request):
    return _page(request, "favicon.svg", "image/svg+xml")


@router.get("/")
def landing(request: Request):
    return _page(request, "index.html", "text/html")


@router.get("/plans/{plan_id}")
def report(plan_id: str, request: Request, store: StoreDep):
    store.read_job(plan_id)  # 404 for unknown ids
    return _page(request, "report.html", "text/html")


@router.get("/batches/{name}")
def batch_report(name: str, store: StoreDep):
    """A batch's report (``hstudio batch``, default output ``<data folder>/batches/<name>``)."""
    from ...serving.uploads import check_name

    try:
        check_name(name, "batch name")
    except Exception:  # noqa: BLE001 - the same 404 as an unknown batch
        raise ApiError(404, f"no batch {name[:64]!r}") from None
    path = store.root / "batches" / name / "report.html"
    if not path.is_file():
        raise ApiError(404, f"no batch report {name!r} in the data folder: hstudio batch … --out "
                            f"<data folder>/batches/{name} writes one")
    return FileResponse(path, media_type="text/html")


@router.get("/studio")
def studio_link(request: Request, store: StoreDep, object: str | None = None, plan: str | None = None):
    """To the 3D studio, by the name the browser used for the API (its Host); ``?object=NAME`` or
    ``?plan=ID``: the tab it opens shows that object or plan — unless the link was on another
    site's page (``Sec-Fetch-Site``), which may send you to the studio but not choose what it opens."""
    port = getattr(request.app.state, "studio_port", None)
    if not port:
        raise ApiError(404, "the 3D studio is not running in this process: start it with `hstudio serve`")
    from ...serving.access import CROSS, split_host

    name = split_host(request.headers.get("host") or request.url.netloc)[0]
    url = f"http://{f'[{name}]' if ':' in name else name}:{port}"
    if request.headers.get("sec-fetch-site", "").lower() in CROSS:
        return RedirectResponse(url, status_code=307)
    if plan is not None:
        store.read_job(plan)  # 404 for unknown ids
        request.app.state.studio_open({"plan": plan})
    elif object is not None:
        store.object_ref(object)  # 404 listing the valid names
        request.app.state.studio_open({"object": object})
    return RedirectResponse(url, status_code=307)
