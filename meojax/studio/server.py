"""The studio's HTTP server: the page, its static files, and the JSON API (docs/studio.md) over one
`Session`.

Starlette routes served by uvicorn. Every route names motions of the session, never a path on
disk; a POST must carry JSON (or, for an upload, the `X-Meojax` header), which a page of another
site cannot send without the browser asking first, and the server never says yes to that. On
loopback the Host header must be the loopback's (no DNS rebinding). Edits run one at a time in the
`Worker`; the API key, if any, stays in the translator, in this process.
"""

from __future__ import annotations

import json
import re
import socket
import sys
import tempfile
from pathlib import Path

from starlette.applications import Starlette
from starlette.middleware import Middleware
from starlette.middleware.trustedhost import TrustedHostMiddleware
from starlette.requests import Request
from starlette.responses import FileResponse, JSONResponse, Response
from starlette.routing import Mount, Route
from starlette.staticfiles import StaticFiles

from ..errors import MeojaxError
from ..session import Session
from . import views
from .worker import Busy, Worker, error_fields

STATIC = Path(__file__).resolve().parent / "static"
MAX_UPLOAD_BYTES = 64 * 2**20
"""The largest motion file the page may upload (64 MiB: hours of mocap)."""
_NAME = re.compile(r"motion_\d+")
_LOOPBACK = ("127.0.0.1", "localhost", "::1")
_LOOPBACK_HOSTS = ["127.0.0.1", "localhost", "[::1]", "::1"]
"""Host headers a loopback server answers (no DNS rebinding)."""


class Studio:
    """The session the page works on, and the worker that changes it."""

    def __init__(self, session: Session, *, translator=None):
        self.session = session
        self.translator = translator if translator is not None else session.translator
        self.worker = Worker()
        self.marks: dict = {}
        self._upload = None  # the uploaded file, while its session lasts

    def name(self, name: str) -> str:
        if not _NAME.fullmatch(name) or name not in self.session:
            raise MeojaxError(f"no motion named {name[:40]!r}; the session has {', '.join(self.session.names)}")
        return name

    def summary(self) -> dict:
        s = self.session
        return {"names": s.names, "latest": s.latest, "context": s.context,
                "directory": str(s.directory) if s.directory else None,
                "translator": type(s.translator).__name__, "stack": views.stack(s, self.marks),
                "job": self.worker.state()}

    def say(self, text: str) -> int:
        text = text.strip()
        if not text:
            raise MeojaxError("say what should change, e.g. \"kick higher\"")
        session = self.session
        return self.worker.start(f"“{text[:60]}”", lambda say: _step(session.edit(text, progress=say)))

    def run(self, program: str) -> int:
        session = self.session
        return self.worker.start("a program", lambda say: _step(session.run(program, progress=say)))

    def upload(self, filename: str, data: bytes) -> dict:
        from ..io import load

        suffix = Path(filename).suffix.lower()
        if suffix not in (".bvh", ".npz"):
            raise MeojaxError(f"{filename[:80]}: upload a .bvh or .npz file")
        if len(data) > MAX_UPLOAD_BYTES:
            raise MeojaxError(f"{filename[:80]}: {len(data):,} bytes; uploads are at most {MAX_UPLOAD_BYTES:,}")
        if self.worker.state()["state"] == "running":
            raise Busy("an edit is running; upload when it has finished")
        upload = tempfile.TemporaryDirectory(prefix="meojax-upload-")  # kept: downloads go onto its skeleton
        path = Path(upload.name) / f"upload{suffix}"
        path.write_bytes(data)
        try:
            motion = load(path)
        except MeojaxError as error:  # the loader's message names the temporary file
            upload.cleanup()
            raise MeojaxError(str(error).replace(str(path), Path(filename).name[:80])) from None
        self.session = Session(motion, context="", translator=self.translator, infill=self.session.infill, source=path)
        self._upload = upload
        self.marks = {}
        return self.summary()

    def download(self, name: str, fmt: str) -> tuple[bytes, str]:
        if fmt not in ("bvh", "npz"):
            raise MeojaxError(f"download as bvh or npz, not {fmt[:20]!r}")
        name = self.name(name)
        with tempfile.TemporaryDirectory() as d:
            path = Path(d) / f"{name}.{fmt}"
            self.session.export(name, path)  # on the source's skeleton when it is of this format
            return path.read_bytes(), path.name


def _step(result) -> dict:
    return {"saved": result.saved, "loaded": result.loaded, "program": result.program,
            "instruction": result.instruction, "seconds": result.seconds}


def app(studio: Studio, *, allowed_hosts: list[str] | None = None) -> Starlette:
    """The Starlette application serving `studio`."""

    async def body(request: Request) -> dict:
        if request.headers.get("content-type", "").split(";")[0].strip() != "application/json":
            raise MeojaxError("send JSON (Content-Type: application/json)")
        try:
            data = json.loads(await request.body())
        except (ValueError, RecursionError):
            raise MeojaxError("the request body is not JSON") from None
        if not isinstance(data, dict):
            raise MeojaxError("the request body must be a JSON object")
        return data

    def text(data: dict, key: str) -> str:
        value = data.get(key)
        if not isinstance(value, str):
            raise MeojaxError(f"'{key}' must be text")
        return value

    async def page(request):
        return FileResponse(STATIC / "index.html", headers={"Cache-Control": "no-store"})

    async def favicon(request):  # asked for by browsers and tools whatever the page links
        return FileResponse(STATIC / "favicon.svg", media_type="image/svg+xml",
                            headers={"Cache-Control": "max-age=86400"})

    async def session(request):
        return JSONResponse(studio.summary())

    async def skeleton(request):
        return JSONResponse(views.skeleton())

    async def motion(request):
        return JSONResponse(views.motion(studio.session, studio.name(request.path_params["name"])))

    async def download(request):
        data, filename = studio.download(request.path_params["name"], request.query_params.get("format", "bvh"))
        return Response(data, media_type="application/octet-stream",
                        headers={"Content-Disposition": f'attachment; filename="{filename}"'})

    async def explain(request):
        return JSONResponse(views.explain(studio.session, text(await body(request), "program")))

    async def say(request):
        return JSONResponse({"job": studio.say(text(await body(request), "text"))}, status_code=202)

    async def run(request):
        return JSONResponse({"job": studio.run(text(await body(request), "program"))}, status_code=202)

    async def job(request):
        return JSONResponse(studio.worker.state())

    async def upload(request):
        if request.headers.get("x-meojax") != "1":
            raise MeojaxError("uploads carry the X-Meojax: 1 header")
        declared = request.headers.get("content-length")
        if declared is None or not declared.isdigit() or int(declared) > MAX_UPLOAD_BYTES:
            raise MeojaxError(f"uploads give their Content-Length, at most {MAX_UPLOAD_BYTES:,} bytes")
        return JSONResponse(studio.upload(request.query_params.get("filename", "upload.bvh"), await request.body()))

    async def user_error(request, error: MeojaxError):
        status = 409 if isinstance(error, Busy) else 400
        return JSONResponse(error_fields(error), status_code=status)

    routes = [
        Route("/", page), Route("/favicon.ico", favicon), Route("/api/session", session), Route("/api/skeleton", skeleton),
        Route("/api/motion/{name}", motion), Route("/api/motion/{name}/download", download),
        Route("/api/explain", explain, methods=["POST"]), Route("/api/say", say, methods=["POST"]),
        Route("/api/run", run, methods=["POST"]), Route("/api/job", job),
        Route("/api/upload", upload, methods=["POST"]),
        Mount("/static", StaticFiles(directory=STATIC), name="static"),
    ]
    middleware = [Middleware(TrustedHostMiddleware, allowed_hosts=allowed_hosts)] if allowed_hosts else []
    return Starlette(routes=routes, middleware=middleware, exception_handlers={MeojaxError: user_error})


def bind(host: str = "127.0.0.1", port: int = 0) -> socket.socket:
    """A listening socket (port 0: a free one); MeojaxError if the port is taken or not a port."""
    if not 0 <= port <= 65535:
        raise MeojaxError(f"--port {port} is not a port: give 1 to 65535, or 0 for a free one")
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((host, port))
    except OSError as error:
        sock.close()
        raise MeojaxError(f"cannot listen on {host}:{port} ({error.strerror}); choose another --host or --port") from None
    sock.listen(64)
    return sock


def serve(studio: Studio, sock: socket.socket, *, log_level: str = "warning") -> None:
    """Serve `studio` on the bound `sock` until interrupted (uvicorn)."""
    import uvicorn

    hosts = _LOOPBACK_HOSTS if sock.getsockname()[0] in _LOOPBACK else None
    config = uvicorn.Config(app(studio, allowed_hosts=hosts), log_level=log_level, lifespan="off")
    uvicorn.Server(config).run(sockets=[sock])


def url(sock: socket.socket) -> str:
    host, port = sock.getsockname()[:2]
    return f"http://{'[' + host + ']' if ':' in host else host}:{port}/"


def warn_if_exposed(host: str) -> None:
    if host not in _LOOPBACK:
        print(f"meojax studio: warning: listening on {host}: anyone who can reach this machine can "
              "edit this session and read its motions (the API key stays here)", file=sys.stderr)
