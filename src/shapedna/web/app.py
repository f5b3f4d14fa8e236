"""The HTTP face of :class:`~shapedna.web.service.Service`: the JSON API under ``/api/v1`` and the page.

Every error is a JSON ``{"error": "..."}`` with the CLI's one-line text and a status that says whose
fault it was (400 a bad request, 403 no token, 404 nothing there, 413 too large, 429 queue full);
no response carries a stack trace.  The page and its scripts come from this process only, under a
Content-Security-Policy (:data:`CONTENT_SECURITY_POLICY`); CORS is off (no cross-origin headers).
"""

# no `from __future__ import annotations`: FastAPI reads the routes' annotations, which name local imports
import json
import logging
from contextlib import asynccontextmanager
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from .._optional import require
from ..errors import StoreError, failure_text
from .jobs import QueueFull
from .service import Forbidden, Service, ServiceConfig, plain

__all__ = ["CONTENT_SECURITY_POLICY", "create_app", "pack_arrays"]

logger = logging.getLogger(__name__)

#: Sent with every response.  plotly.js draws its 3-D view with WebGL and needs no eval; its styles are
#: injected as <style> elements, hence ``'unsafe-inline'`` for styles (not for scripts).
CONTENT_SECURITY_POLICY = (
    "default-src 'none'; script-src 'self'; style-src 'self' 'unsafe-inline'; img-src 'self' data: blob:; "
    "connect-src 'self'; font-src 'self' data:; worker-src 'self' blob:; base-uri 'none'; form-action 'self'; "
    "frame-ancestors 'none'"
)

_STATIC = {"app.js": "text/javascript", "app.css": "text/css"}


def _plotly_js() -> Path:
    """The plotly.js that the ``plotly`` wheel ships (MIT), served as ``/static/plotly.min.js``."""
    plotly = require("plotly", extra="web", purpose="the web page's plots")
    return Path(plotly.__file__).parent / "package_data" / "plotly.min.js"


def pack_arrays(arrays: dict[str, np.ndarray]) -> bytes:
    """The viewer's binary: a 4-byte little-endian header length, a JSON header (name, dtype, shape, offset of
    each array), then the arrays' bytes, each at an offset that is a multiple of 8."""
    header, blobs, offset = [], [], 0
    for name, a in arrays.items():
        a = np.ascontiguousarray(a)
        dtype = {"float32": "float32", "int32": "int32", "float64": "float64"}[a.dtype.name]
        header.append({"name": name, "dtype": dtype, "shape": list(a.shape), "offset": offset})
        raw = a.astype(a.dtype.newbyteorder("<"), copy=False).tobytes()
        raw += b"\0" * (-len(raw) % 8)
        blobs.append(raw)
        offset += len(raw)
    text = json.dumps(header).encode()
    text += b" " * (-(len(text) + 4) % 8)
    return len(text).to_bytes(4, "little") + text + b"".join(blobs)


class _TooLarge(Exception):
    pass


_HEADERS = [
    (b"content-security-policy", CONTENT_SECURITY_POLICY.encode()),
    (b"x-content-type-options", b"nosniff"),
    (b"referrer-policy", b"no-referrer"),
    (b"x-frame-options", b"DENY"),
]


class _Guard:
    """Pure ASGI middleware: the body size limit — refused by its announced length before it is read, and
    counted while it streams in (a chunked upload has no length) — and the security headers on every response."""

    def __init__(self, app: Any, limit: int) -> None:
        self.app, self.limit = app, limit + 64 * 1024  # room for the multipart framing and the form's fields

    async def __call__(self, scope: dict, receive: Any, send: Any) -> None:
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        started = False
        seen = 0

        async def guarded(message: dict) -> None:
            nonlocal started
            if message["type"] == "http.response.start":
                started = True
                message = {**message, "headers": [*message.get("headers", []), *_HEADERS]}
            await send(message)

        async def counted() -> dict:
            nonlocal seen
            message = await receive()
            seen += len(message.get("body", b""))
            if seen > self.limit:
                raise _TooLarge
            return message

        length = dict(scope["headers"]).get(b"content-length", b"")
        try:
            if length.isdigit() and int(length) > self.limit:
                raise _TooLarge
            return await self.app(scope, counted, guarded)
        except _TooLarge:
            if started:  # the response is under way: nothing left to say
                raise
            megabytes = (self.limit - 64 * 1024) / 2**20
            body = json.dumps({"error": f"the upload is larger than the service's limit ({megabytes:g} MiB)"})
            await send({"type": "http.response.start", "status": 413,
                        "headers": [(b"content-type", b"application/json"), *_HEADERS]})  # fmt: skip
            await send({"type": "http.response.body", "body": body.encode()})
            return None


def _validation_text(exc: Any) -> str:
    """FastAPI's validation errors as one line: ``offset: Input should be a valid integer``."""
    parts = [f"{'.'.join(str(x) for x in e.get('loc', ())[1:])}: {e.get('msg', '')}" for e in exc.errors()]
    return "; ".join(parts) or "bad request"


def create_app(config: ServiceConfig, service: Service | None = None) -> Any:
    """The ASGI application of ``shapedna serve`` (FastAPI; extra ``web``)."""
    require("fastapi", extra="web", purpose="the web service")  # a clear line when the extra is missing
    from fastapi import FastAPI, Request
    from fastapi.exceptions import RequestValidationError
    from fastapi.responses import FileResponse, HTMLResponse, JSONResponse, Response
    from starlette.exceptions import HTTPException

    holder: dict[str, Service] = {}

    @asynccontextmanager
    async def lifespan(app: Any):
        holder["service"] = service or Service(config)
        try:
            yield
        finally:
            holder.pop("service").close()

    app = FastAPI(
        title="shapedna",
        version="1",
        summary="Shape-DNA: Laplace–Beltrami spectra, identification and retrieval of shapes",
        openapi_url="/api/v1/openapi.json",
        docs_url=None,
        redoc_url=None,
        lifespan=lifespan,
    )
    limit = int(config.max_upload)

    def svc() -> Service:
        return holder["service"]

    def error(status: int, text: str, **headers: str) -> JSONResponse:
        return JSONResponse({"error": text}, status_code=status, headers=headers or None)

    app.add_middleware(_Guard, limit=limit)

    @app.exception_handler(HTTPException)
    async def http_error(request: Request, exc: HTTPException) -> JSONResponse:
        return error(exc.status_code, str(exc.detail))

    def handle(kind: type, status: int, text: Any = failure_text, **headers: str) -> None:
        async def handler(request: Request, exc: Exception) -> JSONResponse:
            return error(status, text(exc), **headers)

        app.add_exception_handler(kind, handler)

    handle(Forbidden, 403, str)
    handle(QueueFull, 429, str, **{"Retry-After": "2"})
    handle(KeyError, 404, lambda exc: str(exc).strip("'\""))  # NotInStoreError too
    handle(StoreError, 503)
    handle(ValueError, 400)
    handle(RequestValidationError, 400, _validation_text)  # a bad query parameter: one line, like the rest

    @app.exception_handler(Exception)
    async def any_error(request: Request, exc: Exception) -> JSONResponse:
        logger.error("%s %s: %s", request.method, request.url.path, failure_text(exc))
        return error(500, f"internal error ({type(exc).__name__}); the server's log has the details")

    async def read_form(request: Request) -> tuple[dict[str, str], list[tuple[str | None, bytes]]]:
        """The submission's fields and files (the body's size is the guard's: 413 past the limit)."""
        form = await request.form(max_files=2, max_fields=32)
        fields, files = {}, []
        for key, value in form.multi_items():
            if isinstance(value, str):
                fields[key] = value
            else:
                files.append((value.filename, await value.read()))
        await form.close()
        return fields, files

    submit_schema = {
        "requestBody": {
            "content": {
                "multipart/form-data": {
                    "schema": {
                        "type": "object",
                        "properties": {
                            "file": {"type": "string", "format": "binary", "description": "a mesh, CAD, NURBS, "
                                     "image or spectrum file (two for mode=verify or compare)"},
                            "spec": {"type": "string", "description": "a built-in shape, e.g. torus:R=2,r=0.5"},
                            "mode": {"type": "string", "enum": ["identify", "verify", "compare"]},
                            "k": {"type": "integer", "default": 20},
                            "degree": {"type": "integer", "default": 1},
                            "bc": {"type": "string", "enum": ["neumann", "dirichlet"]},
                            "weld": {"type": "string", "enum": ["manifold", "all", "none"]},
                            "h": {"type": "number"}, "resolution": {"type": "integer"},
                            "solid": {"type": "boolean"}, "unit": {"type": "string"}, "heal": {"type": "number"},
                            "estimate_errors": {"type": "boolean", "default": True},
                            "store": {"type": "boolean", "description": "store the result (needs the token)"},
                            "name": {"type": "string", "description": "the stored shape's name"},
                        },
                    }
                }
            },
            "required": True,
        }
    }  # fmt: skip

    @app.post("/api/v1/jobs", status_code=202, openapi_extra=submit_schema)
    async def submit(request: Request) -> JSONResponse:
        """Submit a computation; returns the job at once (poll ``GET /api/v1/jobs/{id}``)."""
        fields, files = await read_form(request)
        auth = request.headers.get("authorization", "")
        token = auth[7:] if auth.lower().startswith("bearer ") else None
        from starlette.concurrency import run_in_threadpool

        record = await run_in_threadpool(svc().submit, fields, files, token=token)
        return JSONResponse(record.public(), status_code=202, headers={"Location": f"/api/v1/jobs/{record.id}"})

    @app.get("/api/v1/jobs/{job_id}")
    def job(job_id: str) -> Any:
        """A job: its state, phase, error (the CLI's line) or result."""
        record = svc().board.get(job_id)
        if record is None:
            raise KeyError(f"no job {job_id}")
        return record.public()

    @app.delete("/api/v1/jobs/{job_id}")
    def cancel(job_id: str) -> Any:
        """Cancel a queued or running job."""
        if svc().board.get(job_id) is None:
            raise KeyError(f"no job {job_id}")
        return {"cancelled": svc().pool.cancel(job_id)}

    def view_response(key: str) -> Response:
        arrays = svc().view(key)
        if arrays is None:
            raise KeyError(f"no mesh is kept for {key.replace('-', ' ')} (only for shapes computed by this service)")
        return Response(pack_arrays(arrays), media_type="application/octet-stream")

    @app.get("/api/v1/jobs/{job_id}/view")
    def job_view(job_id: str) -> Response:
        """The job's mesh and its lowest eigenfunctions at the vertices (binary, see ``pack_arrays``)."""
        return view_response(f"job-{job_id}")

    @app.get("/api/v1/shapes")
    def shapes(offset: int = 0, limit: int = 50) -> Any:
        """Stored shapes, a page at a time."""
        if offset < 0 or not 1 <= limit <= 1000:
            raise ValueError("offset must be ≥ 0 and limit between 1 and 1000")
        return svc().shapes(offset, limit)

    @app.get("/api/v1/shapes/{shape_id}")
    def shape(shape_id: int) -> Any:
        """One stored shape's record and spectrum."""
        return svc().shape(shape_id)

    @app.get("/api/v1/shapes/{shape_id}/nearest")
    def nearest(shape_id: int, n: int = 5) -> Any:
        """The ``n`` stored shapes nearest to a stored shape, with their distances."""
        if not 1 <= n <= 100:
            raise ValueError("n must be between 1 and 100")
        return svc().nearest(shape_id, n)

    @app.get("/api/v1/shapes/{shape_id}/view")
    def shape_view(shape_id: int) -> Response:
        """A stored shape's mesh and eigenfunctions, when this service computed it."""
        return view_response(f"shape-{shape_id}")

    @app.get("/api/v1/map")
    def collection_map() -> Any:
        """The collection's 2-D map (classical MDS, PCA for large collections), cached until the store changes."""
        return svc().collection_map()

    @app.get("/api/v1/health")
    def health() -> Any:
        """Liveness, the store's size and whether the service stores."""
        service = svc()
        return plain({"ok": True, "shapes": service.on_store(len), "stores": service.token is not None})

    @app.get("/", response_class=HTMLResponse, include_in_schema=False)
    def page() -> HTMLResponse:
        return HTMLResponse(resources.files(__package__).joinpath("static/index.html").read_text())

    @app.get("/favicon.ico", include_in_schema=False)
    def favicon() -> Response:
        return Response(status_code=204)

    @app.get("/static/{name}", include_in_schema=False)
    def static(name: str) -> Response:
        if name == "plotly.min.js":
            return FileResponse(_plotly_js(), media_type="text/javascript", headers={"Cache-Control": "max-age=86400"})
        if name not in _STATIC:
            raise KeyError(f"no file {name}")
        text = resources.files(__package__).joinpath(f"static/{name}").read_text()
        return Response(text, media_type=_STATIC[name])

    return app
