"""The studio's HTTP server: the standard library's ``ThreadingHTTPServer`` on 127.0.0.1.

A local server is reachable by every web page the user opens, so every request is checked, in
this order, before anything else happens:

1. the Host header must be ``127.0.0.1:PORT`` or ``localhost:PORT`` (or ``--host``'s address):
   a page that rebinds its own DNS name to 127.0.0.1 is refused (421 Misdirected Request);
2. the URL must carry this run's random token, ``?token=...`` (403 without it);
3. a request with an Origin header (every cross-origin fetch or form POST carries one) must come
   from this server's own origin, and a POST must not be marked ``Sec-Fetch-Site: cross-site``
   (403);
4. a body must state its length: at most ``max_upload`` bytes for an upload, 1 MiB for settings
   (413 Payload Too Large, before reading it; 411 without a length).

No path is taken from a request: the page's files are looked up in a fixed table, an upload is
stored under a sanitised name in the studio's own temporary folder, and Save writes only the
file :meth:`heightnorm.studio.api.Studio.output_path` names. Responses forbid caching, framing,
sniffing and sending the URL (with its token) as a referrer.
"""

from __future__ import annotations

import base64
import hmac
import importlib.resources
import json
import secrets
import socket
import sys
import threading
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from urllib.parse import parse_qs, quote, urlsplit

from .. import __version__
from ..preview.render import SHAPES
from .api import ALBEDOS, DEFAULT_VIEW, DRAFT_SIDE, INPUT_VIEWS, LIT_SIZES, Studio, StudioError
from .options import describe, parse_settings

__all__ = ["DEFAULT_MAX_UPLOAD", "LatestWins", "StudioServer"]

#: Default upload limit in bytes (``--max-upload``).
DEFAULT_MAX_UPLOAD = 256 << 20
#: Limit of a settings (JSON) body.
MAX_JSON = 1 << 20
#: The page's files: request path -> (file in static/, content type). Nothing else is served.
STATIC = {"/": ("index.html", "text/html; charset=utf-8"),
          "/app.js": ("app.js", "text/javascript; charset=utf-8"),
          "/style.css": ("style.css", "text/css; charset=utf-8")}
_SECURITY_HEADERS = {
    "Cache-Control": "no-store",
    "X-Content-Type-Options": "nosniff",
    "X-Frame-Options": "DENY",
    "Referrer-Policy": "no-referrer",
    "Cross-Origin-Resource-Policy": "same-origin",
    "Content-Security-Policy": "default-src 'self'; img-src 'self' data: blob:; "
                               "connect-src 'self'; frame-ancestors 'none'; form-action 'none'",
}


class Superseded(Exception):
    """A render request that newer settings replaced before it started."""


class LatestWins:
    """Coalesce render requests: each takes a ticket on arrival; when it gets the compute lock
    it runs only if no newer ticket was issued meanwhile, so stale settings are never computed.

    Examples
    --------
    >>> import threading
    >>> from heightnorm.studio.server import LatestWins, Superseded
    >>> gate = LatestWins(threading.Lock())
    >>> old, new = gate.ticket(), gate.ticket()
    >>> try:
    ...     gate.run(old, lambda: "old")
    ... except Superseded:
    ...     print("skipped")
    skipped
    >>> gate.run(new, lambda: "new")
    'new'
    """

    def __init__(self, lock: threading.Lock):
        self._lock = lock
        self._guard = threading.Lock()
        self._issued = 0
        self.skipped = 0

    def ticket(self) -> int:
        with self._guard:
            self._issued += 1
            return self._issued

    def run(self, ticket: int, work):
        with self._lock:
            if ticket != self._issued:
                self.skipped += 1
                raise Superseded()
            return work()


def _static(name: str) -> bytes:
    return importlib.resources.files(__package__).joinpath("static", name).read_bytes()


class StudioServer(ThreadingHTTPServer):
    """Serve one :class:`~heightnorm.studio.api.Studio` on ``host:port`` (port 0: a free one).

    ``url`` is the address to open, with the token.
    """

    daemon_threads = True
    # restart on the same --port at once (Linux: no second listener); Windows' SO_REUSEADDR
    # would let another program take the port, so not there
    allow_reuse_address = sys.platform != "win32"

    def __init__(self, studio: Studio, *, host: str = "127.0.0.1", port: int = 0,
                 max_upload: int = DEFAULT_MAX_UPLOAD, token: str | None = None):
        if ":" in host:
            self.address_family = socket.AF_INET6
        super().__init__((host, port), _Handler)
        self.studio = studio
        self.token = token or secrets.token_urlsafe(24)
        self.max_upload = max_upload
        self.port = self.server_address[1]
        shown = f"[{host}]" if ":" in host else host
        names = {"127.0.0.1", "localhost", shown.lower()}
        self.allowed_hosts = {f"{name}:{self.port}" for name in names}
        self.allowed_origins = {f"http://{h}" for h in self.allowed_hosts}
        self.url = f"http://{shown}:{self.port}/?token={self.token}"
        self.renders = LatestWins(studio.compute_lock)
        self._files = {path: _static(name) for path, (name, _) in STATIC.items()}
        self._files["/"] = self._files["/"].replace(b"__TOKEN__", self.token.encode())

    def handle_error(self, request, client_address):
        """A browser that closed its connection mid-answer is normal (a reload, a closed tab);
        anything else is one line on stderr, not socketserver's traceback."""
        exc = sys.exc_info()[1]
        if isinstance(exc, ConnectionError):
            return
        print(f"heightnorm studio: error answering a request: {exc!r}", file=sys.stderr)

    def page_file(self, path: str) -> tuple[bytes, str] | None:
        if path not in STATIC:
            return None
        return self._files[path], STATIC[path][1]


class _Handler(BaseHTTPRequestHandler):
    server: StudioServer
    server_version = f"heightnorm-studio/{__version__}"
    sys_version = ""
    protocol_version = "HTTP/1.1"

    def log_message(self, format, *args):  # noqa: A002 - quiet: the URL holds the token
        pass

    # -- responses ----------------------------------------------------------------------------

    def _send(self, status: int, body: bytes, content_type: str, extra: dict | None = None):
        self.send_response(status)
        self.send_header("Content-Type", content_type)
        self.send_header("Content-Length", str(len(body)))
        for key, value in {**_SECURITY_HEADERS, **(extra or {})}.items():
            self.send_header(key, value)
        if self.close_connection:
            self.send_header("Connection", "close")
        self.end_headers()
        if self.command != "HEAD":
            self.wfile.write(body)

    def _json(self, status: int, obj) -> None:
        self._send(status, json.dumps(obj).encode(), "application/json")

    def _fail(self, status: int, message: str, extra: dict | None = None) -> None:
        self._json(status, {"error": message, **(extra or {})})

    # -- checks -------------------------------------------------------------------------------

    def _query(self) -> dict:
        return parse_qs(urlsplit(self.path).query)

    def _allowed(self) -> bool:
        """The Host, token and Origin checks; answers the refusal itself."""
        server = self.server
        host = (self.headers.get("Host") or "").strip().lower()
        if host not in server.allowed_hosts:
            self.close_connection = True
            self._fail(HTTPStatus.MISDIRECTED_REQUEST,
                       f"Host {host or '(none)'!r} is not this server; open "
                       f"http://127.0.0.1:{server.port}/ with the token")
            return False
        token = self._query().get("token", [""])[0]
        if not hmac.compare_digest(token.encode(), server.token.encode()):
            self.close_connection = True
            self._fail(HTTPStatus.FORBIDDEN, "missing or wrong token: open the URL that "
                                             "'heightnorm studio' printed")
            return False
        origin = self.headers.get("Origin")
        if origin is not None and origin.lower() not in server.allowed_origins:
            self.close_connection = True
            self._fail(HTTPStatus.FORBIDDEN, f"cross-origin request from {origin!r} refused")
            return False
        if self.command == "POST" and \
                (self.headers.get("Sec-Fetch-Site") or "").lower() == "cross-site":
            self.close_connection = True
            self._fail(HTTPStatus.FORBIDDEN, "cross-site request refused")
            return False
        return True

    def _body(self, limit: int) -> bytes | None:
        if self.headers.get("Transfer-Encoding"):
            self.close_connection = True
            self._fail(HTTPStatus.LENGTH_REQUIRED, "send a Content-Length, not chunks")
            return None
        try:
            length = int(self.headers.get("Content-Length", ""))
        except ValueError:
            self.close_connection = True
            self._fail(HTTPStatus.LENGTH_REQUIRED, "Content-Length required")
            return None
        if length < 0:
            self.close_connection = True
            self._fail(HTTPStatus.BAD_REQUEST, f"Content-Length {length} is negative")
            return None
        if length > limit:
            self.close_connection = True
            self._fail(HTTPStatus.REQUEST_ENTITY_TOO_LARGE,
                       f"{length} bytes is over the limit of {limit} bytes"
                       + (" (--max-upload)" if limit == self.server.max_upload else ""))
            return None
        data = self.rfile.read(length)
        if len(data) != length:
            self.close_connection = True
            return None
        return data

    def _json_body(self) -> dict | None:
        data = self._body(MAX_JSON)
        if data is None:
            return None
        try:
            obj = json.loads(data or b"{}")
        except ValueError:
            self._fail(HTTPStatus.BAD_REQUEST, "the body is not JSON")
            return None
        if not isinstance(obj, dict):
            self._fail(HTTPStatus.BAD_REQUEST, "the body must be a JSON object")
            return None
        return obj

    # -- methods ------------------------------------------------------------------------------

    def do_GET(self):  # noqa: N802 - http.server's naming
        if not self._allowed():
            return
        path = urlsplit(self.path).path
        page = self.server.page_file(path)
        try:
            if page is not None:
                self._send(HTTPStatus.OK, *page)
            elif path == "/api/options":
                self._json(HTTPStatus.OK, self._options())
            elif path == "/api/input.png":
                ident = self._query().get("id", [None])[0]
                body = self.server.studio.input_png(None if ident is None else int(ident))
                self._send(HTTPStatus.OK, body, "image/png")
            else:
                self._fail(HTTPStatus.NOT_FOUND, f"no such page: {path}")
        except StudioError as exc:
            self._fail(exc.status, str(exc), exc.extra)
        except ValueError as exc:
            self._fail(HTTPStatus.BAD_REQUEST, str(exc))

    def do_POST(self):  # noqa: N802
        if not self._allowed():
            return
        path = urlsplit(self.path).path
        routes = {"/api/upload": self._upload, "/api/render": self._render,
                  "/api/command": self._command, "/api/save": self._save,
                  "/api/download": self._download}
        if path not in routes:
            self.close_connection = True
            self._fail(HTTPStatus.NOT_FOUND, f"no such action: {path}")
            return
        try:
            routes[path]()
        except StudioError as exc:
            self._fail(exc.status, str(exc), exc.extra)
        except ValueError as exc:  # settings the CLI would refuse too
            self._fail(HTTPStatus.BAD_REQUEST, str(exc))

    def _refuse_method(self):
        if self._allowed():
            self.close_connection = True
            self._fail(HTTPStatus.METHOD_NOT_ALLOWED, f"{self.command} is not supported")

    do_PUT = do_DELETE = do_PATCH = do_OPTIONS = do_HEAD = _refuse_method

    # -- actions ------------------------------------------------------------------------------

    def _options(self) -> dict:
        studio = self.server.studio
        return {"version": __version__, "controls": describe(), "view": DEFAULT_VIEW,
                "shapes": list(SHAPES), "albedos": list(ALBEDOS),
                "input_views": list(INPUT_VIEWS), "image": studio.info(),
                "max_upload": self.server.max_upload, "draft_side": DRAFT_SIDE,
                "lit_sizes": LIT_SIZES, "save_folder": str(studio.save_folder())}

    def _upload(self):
        name = self._query().get("name", [""])[0]
        data = self._body(self.server.max_upload)
        if data is None:
            return
        self._json(HTTPStatus.OK, self.server.studio.load_upload(name or "upload.png", data))

    def _request(self):
        obj = self._json_body()
        if obj is None:
            return None, None
        ident = obj.get("id")
        if ident is not None and (isinstance(ident, bool) or not isinstance(ident, int)):
            raise StudioError(f"id must be an integer, not {ident!r}")
        return obj, ident

    def _render(self):
        obj, ident = self._request()
        if obj is None:
            return
        studio = self.server.studio
        settings = obj.get("settings", {})
        quality = obj.get("quality", "draft")
        parse_settings(settings)  # refuse bad settings before waiting for the device
        ticket = self.server.renders.ticket()
        try:
            result = self.server.renders.run(ticket, lambda: studio.render(
                settings, obj.get("view"), quality=quality, ident=ident))
        except Superseded:
            self._json(HTTPStatus.OK, {"superseded": True})
            return
        answer = {"quality": quality, "timings": result["timings"],
                  "command": studio.command(settings)}
        for name in ("normal", "lit", "height"):
            if f"{name}_png" in result:
                answer[name] = "data:image/png;base64," + \
                    base64.b64encode(result[f"{name}_png"]).decode()
        self._json(HTTPStatus.OK, answer)

    def _command(self):
        obj, _ = self._request()
        if obj is None:
            return
        studio = self.server.studio
        settings = obj.get("settings", {})
        output = str(studio.output_path(settings)) if studio.info() else None
        self._json(HTTPStatus.OK, {"command": studio.command(settings), "output": output})

    def _save(self):
        obj, ident = self._request()
        if obj is None:
            return
        overwrite = obj.get("overwrite", False)
        if not isinstance(overwrite, bool):
            raise StudioError(f"overwrite must be true or false, not {overwrite!r}")
        studio = self.server.studio
        with studio.compute_lock:
            path = studio.save(obj.get("settings", {}), overwrite=overwrite, ident=ident)
        self._json(HTTPStatus.OK, {"path": str(path)})

    def _download(self):
        obj, ident = self._request()
        if obj is None:
            return
        studio = self.server.studio
        with studio.compute_lock:
            name, data = studio.download(obj.get("settings", {}), ident=ident)
        kind = "image/png" if name.endswith(".png") else "application/octet-stream"
        self._send(HTTPStatus.OK, data, kind, {
            "Content-Disposition": f"attachment; filename*=UTF-8''{quote(name)}"})
