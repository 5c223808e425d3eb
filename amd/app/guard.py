"""The teaching app's server: Voilà with a guard in front of every request [JW03, Sec. 5.2].

``python -m amd.app.guard --port N`` (started by :func:`amd.app.server.serve`) runs Voilà 0.5
on ``127.0.0.1:N`` from this process, as a subclass of :class:`voila.app.Voila` whose Tornado
application and handlers add what the stock server lacks (issue #12):

*Who may connect.* Every request passes :class:`GuardedApplication` first: the ``Host`` header must
be ``127.0.0.1:N`` or ``localhost:N`` (a DNS-rebinding page has another host name), an ``Origin``
header, when present, must be one of those, and the request must carry the token, as a
``?token=`` query (the URL the app prints; the server answers with a cookie and a redirect that
drops it from the address bar) or as that cookie (``HttpOnly``, ``SameSite=Strict``). The token
comes from the environment (:data:`TOKEN_ENV`, never the command line, which other local users can
read) and is compared in constant time.

*Whose kernel.* Each page load starts a kernel for the browser's client cookie; the kernel's
websocket, its REST resource and the shutdown beacon answer that client only (403 otherwise).

*Frames.* The kernel websocket requires the ``v1.kernel.websocket.jupyter.org`` subprotocol
(the handshake without it is refused with 400): Voilà 0.5 reads every outgoing binary frame as
v1, and a legacy frame's header, read that way, claims about 10^17 offsets (``range(10^17)``: 100 %
CPU, 9.6 GB, SIGTERM ignored). Incoming frames must be binary v1 frames with at most
:data:`MAX_FRAME_PARTS` parts, consistent offsets, a known channel and a JSON header; anything else
closes the connection (code 1003) before jupyter_server's parser sees it, which has the same
unbounded ``range`` on the incoming side. Outgoing headers are read with the same bounded parser.

*Kernels.* At most :data:`MAX_KERNELS` at once (a further page load gets 503), idle kernels without
a connection are culled after ``cull_idle_timeout`` seconds, the page's shutdown beacon works
(Voilà's own handler wanted an ``_xsrf`` argument the beacon does not send), and kernels talk to
the server over IPC sockets in a private folder, not TCP ports.

*Assets.* The page's links to a CDN (Font Awesome) are removed (Voilà's own ``voila-style.js``
already bundles Font Awesome 5 and its fonts), a Content-Security-Policy allows only this origin,
and the JupyterLab extensions the app does not use are not loaded.

*Logs.* Warnings only; each refused request is one line.

This module is imported only by the server process (it needs Voilà); the rest of :mod:`amd` never
imports it.
"""

from __future__ import annotations

import argparse
import asyncio
import contextvars
import hmac
import json
import logging
import os
import re
import secrets
import shutil
import signal
import sys
import tempfile
import urllib.parse
from pathlib import Path
from typing import Any, Sequence

import tornado.web
from jupyter_server.services.kernels.handlers import KernelHandler
from jupyter_server.services.kernels.kernelmanager import AsyncMappingKernelManager
from tornado.httputil import HTTPServerRequest
from traitlets import Integer, Unicode
from traitlets.config import Config
from voila.app import Voila
from voila.shutdown_kernel_handler import VoilaShutdownKernelHandler
from voila.tornado.handler import TornadoVoilaHandler
from voila.tornado.kernel_websocket_handler import VoilaKernelWebsocketHandler

__all__ = ["TOKEN_ENV", "HOST", "V1_PROTOCOL", "MAX_FRAME_PARTS", "MAX_FRAME_BYTES", "MAX_KERNELS",
           "HEALTH_PATH", "check_frame", "read_v1_header", "GuardedApplication", "AmdKernelManager",
           "AmdVoila", "main"]

#: Environment variable that carries the token to the server process.
TOKEN_ENV = "AMD_TEACH_TOKEN"
#: The only interface served.
HOST = "127.0.0.1"
#: The kernel websocket subprotocol the server requires.
V1_PROTOCOL = "v1.kernel.websocket.jupyter.org"
#: Most parts of a v1 frame: channel, header, parent header, metadata, content and buffers.
MAX_FRAME_PARTS = 64
#: Largest websocket message accepted from a browser (a click is a few hundred bytes).
MAX_FRAME_BYTES = 2**20
#: Most kernels alive at once (each is about 170 MB).
MAX_KERNELS = 8
#: Answers 200 without starting a kernel (readiness probe of :func:`amd.app.server.serve`).
HEALTH_PATH = "/amd/health"
_CHANNELS = frozenset({"shell", "iopub", "stdin", "control"})
#: JupyterLab extensions the page does not need. (@jupyter-widgets/jupyterlab-manager is needed: without
#: it no widget is drawn. Its build must ask for no newer JupyterLab than the page's 4.2.5, see
#: requirements.txt: jupyterlab_widgets 3.0.17's asked for ^4.6.2, 13 console warnings per load.)
_UNUSED_EXTENSIONS = ["jupyterlab_pygments", "@voila-dashboards/jupyterlab-preview"]
_EXTERNAL_ASSET = re.compile(r"""<(?:link|script)\b[^>]*\b(?:href|src)=["']?https?://[^>]*>(?:\s*</script>)?""",
                             re.IGNORECASE)
_CLIENT = contextvars.ContextVar("amd_client", default="")
_log = logging.getLogger("amd.app.guard")


# -- frames ------------------------------------------------------------------------------------
def _v1_offsets(msg: bytes) -> list[int] | str:
    """The offsets of a v1 frame, or the reason it is not one (bounded work whatever the bytes)."""
    if len(msg) < 8:
        return "shorter than its 8-byte part count"
    count = int.from_bytes(msg[:8], "little")
    if not 6 <= count <= MAX_FRAME_PARTS + 2:
        return f"claims {count} offsets (a v1 frame has 6 to {MAX_FRAME_PARTS + 2})"
    if len(msg) < 8 * (count + 1):
        return "shorter than its offset table"
    offsets = [int.from_bytes(msg[8 * (i + 1): 8 * (i + 2)], "little") for i in range(count)]
    if offsets[0] != 8 * (count + 1) or offsets[-1] != len(msg):
        return "offsets do not span the frame"
    if any(b < a for a, b in zip(offsets, offsets[1:])):
        return "offsets decrease"
    return offsets


def check_frame(msg: bytes | str) -> str | None:
    """Why the websocket message ``msg`` from a browser is refused, or ``None`` if it is a well-formed
    v1 frame: binary, at most :data:`MAX_FRAME_BYTES`, part count and offsets consistent, a known
    channel, a JSON object as header."""
    if isinstance(msg, str):
        return "a text frame (the v1 protocol sends binary frames only)"
    if len(msg) > MAX_FRAME_BYTES:
        return f"{len(msg)} bytes, more than {MAX_FRAME_BYTES}"
    offsets = _v1_offsets(msg)
    if isinstance(offsets, str):
        return offsets
    try:
        channel = msg[offsets[0]:offsets[1]].decode("utf-8")
        header = json.loads(msg[offsets[1]:offsets[2]])
    except (UnicodeDecodeError, ValueError, RecursionError):
        return "channel or header is not UTF-8 JSON"
    if channel not in _CHANNELS:
        return f"unknown channel {channel[:20]!r}"
    if not isinstance(header, dict) or not isinstance(header.get("msg_type"), str):
        return "header is not a message header"
    return None


def read_v1_header(msg: bytes) -> dict[str, Any] | None:
    """The header of a v1 frame (``None`` if it is not one): Voilà's
    ``read_header_from_binary_message`` with its loop bounded."""
    offsets = _v1_offsets(msg)
    if isinstance(offsets, str):
        return None
    try:
        header = json.loads(msg[offsets[1]:offsets[2]])
    except (UnicodeDecodeError, ValueError, RecursionError):
        return None
    return header if isinstance(header, dict) else None


# -- who may connect ---------------------------------------------------------------------------
class RefuseHandler(tornado.web.RequestHandler):
    """Answers every method with a status and a one-line reason (logged once)."""

    def initialize(self, status: int, reason: str) -> None:  # noqa: D102
        self.status, self.reason_text = status, reason

    def prepare(self) -> None:  # noqa: D102
        _log.warning("refused %s %s: %s", self.request.method, self.request.path[:80], self.reason_text)
        self.set_status(self.status)
        self.set_header("Content-Type", "text/plain; charset=utf-8")
        self.set_header("Cache-Control", "no-store")
        self.finish(f"{self.status}: {self.reason_text}\n")


class TokenRedirectHandler(tornado.web.RequestHandler):
    """``GET /?token=T``: set the token cookie and redirect to the same URL without the token."""

    def initialize(self, cookie: str, token: str) -> None:  # noqa: D102
        self.cookie, self.token = cookie, token

    def get(self, *args: Any, **kwargs: Any) -> None:  # noqa: D102
        query = [(k, v) for k, v in urllib.parse.parse_qsl(self.request.query, keep_blank_values=True)
                 if k != "token"]
        target = self.request.path + (f"?{urllib.parse.urlencode(query)}" if query else "")
        self.set_cookie(self.cookie, self.token, httponly=True, samesite="Strict", path="/")
        self.set_header("Cache-Control", "no-store")
        self.redirect(target)


class HealthHandler(tornado.web.RequestHandler):
    """``GET /amd/health``: 200 ``ok`` (the guard has checked host and token)."""

    def get(self) -> None:  # noqa: D102
        self.set_header("Cache-Control", "no-store")
        self.finish("ok\n")


class GuardedApplication(tornado.web.Application):
    """A Tornado application that checks host, origin and token before any handler runs.

    Parameters
    ----------
    token : str
        The secret every request must carry (query ``token`` or the cookie).
    port : int
        The served port: the only one a ``Host`` header may name.
    *args, **kwargs :
        Passed to :class:`tornado.web.Application`.
    """

    def __init__(self, token: str, port: int, *args: Any, **kwargs: Any) -> None:
        if len(token) < 16:
            raise ValueError("token must have at least 16 characters")
        self.token = token
        self.port = port
        self.hosts = frozenset({f"{HOST}:{port}", f"localhost:{port}"})
        self.token_cookie = f"amd-token-{port}"
        self.client_cookie = f"amd-client-{port}"
        super().__init__(*args, **kwargs)

    def refusal(self, request: HTTPServerRequest) -> tuple[int, str] | None:
        """``(status, reason)`` if ``request`` is refused, else ``None``."""
        if request.host.lower() not in self.hosts:
            return 403, f"Host {request.host[:60]!r} is not this server (DNS rebinding?)"
        origin = request.headers.get("Origin")
        if origin is not None and urllib.parse.urlsplit(origin).netloc.lower() not in self.hosts:
            return 403, f"Origin {origin[:60]!r} is not this server"
        if not (self._query_token(request) or self._cookie_token(request)):
            return 403, "the token is missing or wrong: open the URL that `amd teach` printed"
        return None

    def _query_token(self, request: HTTPServerRequest) -> bool:
        given = request.query_arguments.get("token", [b""])[-1]
        return hmac.compare_digest(given, self.token.encode())

    def _cookie_token(self, request: HTTPServerRequest) -> bool:
        try:
            morsel = request.cookies.get(self.token_cookie)
        except Exception:  # a malformed Cookie header
            return False
        return morsel is not None and hmac.compare_digest(morsel.value.encode(), self.token.encode())

    def find_handler(self, request: HTTPServerRequest, **kwargs: Any) -> Any:  # noqa: D102
        refused = self.refusal(request)
        if refused is not None:
            status, reason = refused
            return self.get_handler_delegate(request, RefuseHandler, {"status": status, "reason": reason})
        if (request.method == "GET" and self._query_token(request) and not self._cookie_token(request)
                and request.headers.get("Upgrade", "").lower() != "websocket"):
            return self.get_handler_delegate(request, TokenRedirectHandler,
                                             {"cookie": self.token_cookie, "token": self.token})
        if request.path == HEALTH_PATH:
            return self.get_handler_delegate(request, HealthHandler)
        return super().find_handler(request, **kwargs)


class _QuietFilter(logging.Filter):
    """Drops Voilà's note that the app notebook is not signed (its outputs are ours)."""

    def filter(self, record: logging.LogRecord) -> bool:  # noqa: D102
        return "is not trusted" not in record.getMessage()


def _client_of(handler: tornado.web.RequestHandler) -> str:
    """The client id of the browser that sent the request ('' without the cookie)."""
    app = handler.application
    name = getattr(app, "client_cookie", "")
    try:
        value = handler.get_cookie(name, "") if name else ""
    except Exception:
        value = ""
    return value if re.fullmatch(r"[A-Za-z0-9_-]{16,64}", value or "") else ""


def _check_owner(handler: tornado.web.RequestHandler, kernel_id: str) -> None:
    owner = getattr(handler.kernel_manager, "owner", lambda k: None)(kernel_id)
    client = _client_of(handler)
    if owner is None or not client or not hmac.compare_digest(owner, client):
        _log.warning("refused %s %s: the kernel belongs to another client", handler.request.method,
                     handler.request.path[:80])
        raise tornado.web.HTTPError(403, "this kernel belongs to another page")


# -- handlers ----------------------------------------------------------------------------------
class PageHandler(TornadoVoilaHandler):
    """Voilà's page: a client cookie, the kernel recorded as that client's, CDN links removed, a
    Content-Security-Policy that allows this origin only."""

    async def get(self, path: str | None = None) -> None:  # noqa: D102
        client = _client_of(self)
        if not client:
            client = secrets.token_urlsafe(24)
            self.set_cookie(self.application.client_cookie, client, httponly=True, samesite="Strict",
                            path="/")
        self.set_header("Content-Security-Policy", _csp(self.request.host))
        self.set_header("X-Content-Type-Options", "nosniff")
        self.set_header("Referrer-Policy", "no-referrer")
        token = _CLIENT.set(client)
        try:
            await super().get(path)
        finally:
            _CLIENT.reset(token)

    def write(self, chunk: Any) -> None:  # noqa: D102
        if isinstance(chunk, str):
            chunk = _EXTERNAL_ASSET.sub("", chunk)
        super().write(chunk)


def _csp(host: str) -> str:
    return ("default-src 'self'; script-src 'self' 'unsafe-inline' 'unsafe-eval'; "
            "style-src 'self' 'unsafe-inline'; img-src 'self' data: blob:; media-src 'self' data: blob:; "
            f"font-src 'self' data:; connect-src 'self' ws://{host}; worker-src 'self' blob:; "
            "frame-ancestors 'none'; base-uri 'self'; form-action 'self'")


class GuardedKernelWebsocket(VoilaKernelWebsocketHandler):
    """The kernel websocket: the v1 subprotocol, the owner's client, well-formed frames only."""

    async def get(self, kernel_id: str) -> None:  # noqa: D102
        offered = [p.strip() for p in self.request.headers.get("Sec-WebSocket-Protocol", "").split(",")]
        if V1_PROTOCOL not in offered:
            _log.warning("refused websocket %s: no %s subprotocol", self.request.path[:80], V1_PROTOCOL)
            self.set_status(400)
            self.finish(f"400: the kernel websocket requires the {V1_PROTOCOL} subprotocol\n")
            return
        if kernel_id not in self.kernel_manager:
            raise tornado.web.HTTPError(404)
        _check_owner(self, kernel_id)
        await super().get(kernel_id)

    def select_subprotocol(self, subprotocols: list[str]) -> str | None:  # noqa: D102
        return V1_PROTOCOL if V1_PROTOCOL in subprotocols else None

    def get_compression_options(self) -> None:  # noqa: D102
        return None  # no permessage-deflate: a compressed frame could inflate past the size limit

    def on_message(self, message: bytes | str) -> None:  # noqa: D102
        reason = check_frame(message)
        if reason is not None:
            _log.warning("closed websocket %s: malformed frame (%s)", self.request.path[:80], reason)
            self.close(1003, "malformed frame")
            return
        super().on_message(message)

    def write_message(self, message: Any, binary: bool = False) -> Any:  # noqa: D102
        if isinstance(message, bytes):
            header = read_v1_header(message)
        elif isinstance(message, dict):
            header = message.get("header")
        else:
            header = None
        if isinstance(header, dict) and header.get("msg_type") == "execute_input":
            return None  # as Voilà: the page never shows the code
        return super(VoilaKernelWebsocketHandler, self).write_message(message, binary)


class OwnedKernelHandler(KernelHandler):
    """``/api/kernels/<id>``: only for the client whose page started the kernel."""

    async def prepare(self) -> None:  # noqa: D102
        await super().prepare()
        kernel_id = self.path_kwargs.get("kernel_id") or (self.path_args[0] if self.path_args else "")
        _check_owner(self, kernel_id)


class BeaconShutdownHandler(VoilaShutdownKernelHandler):
    """The page's shutdown beacon (``POST /voila/api/shutdown/<id>`` on unload), which carries no
    ``_xsrf`` argument: the guard has checked the origin and the token cookie (``SameSite=Strict``:
    no other site's page sends it), and the kernel must be the client's own."""

    def check_xsrf_cookie(self) -> None:  # noqa: D102
        return None

    async def post(self, kernel_id: str) -> None:  # noqa: D102
        if kernel_id not in self.kernel_manager:
            raise tornado.web.HTTPError(404)
        _check_owner(self, kernel_id)
        await super().post(kernel_id)


_REPLACEMENTS = {VoilaKernelWebsocketHandler: GuardedKernelWebsocket, TornadoVoilaHandler: PageHandler,
                 KernelHandler: OwnedKernelHandler, VoilaShutdownKernelHandler: BeaconShutdownHandler}


# -- kernels -----------------------------------------------------------------------------------
class AmdKernelManager(AsyncMappingKernelManager):
    """Kernels of the app: at most ``max_kernels``, each recorded as its page's client's."""

    max_kernels = Integer(MAX_KERNELS, config=True, help="Most kernels alive at once.")

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self._owners: dict[str, str] = {}

    def owner(self, kernel_id: str) -> str | None:
        """The client id whose page started ``kernel_id`` (``None`` if unknown)."""
        return self._owners.get(kernel_id)

    async def start_kernel(self, *args: Any, **kwargs: Any) -> str:  # noqa: D102
        if len(self) >= self.max_kernels:
            _log.warning("refused a new kernel: %d are running (the limit)", len(self))
            raise tornado.web.HTTPError(503, f"{self.max_kernels} sessions are open: close a tab first")
        kernel_id = await super().start_kernel(*args, **kwargs)
        self._owners[kernel_id] = _CLIENT.get()
        return kernel_id

    async def shutdown_kernel(self, kernel_id: str, *args: Any, **kwargs: Any) -> None:  # noqa: D102
        self._owners.pop(kernel_id, None)
        await super().shutdown_kernel(kernel_id, *args, **kwargs)


# -- the application ---------------------------------------------------------------------------
class AmdVoila(Voila):
    """Voilà serving one notebook behind :class:`GuardedApplication` (module docstring)."""

    amd_token = Unicode("", help="The token (from the environment).")

    def init_handlers(self) -> list:  # noqa: D102
        handlers = []
        for entry in super().init_handlers():
            pattern, cls, *rest = entry
            handlers.append((pattern, _REPLACEMENTS.get(cls, cls), *rest))
        return handlers

    def start(self) -> None:  # noqa: D102
        self.connection_dir = tempfile.mkdtemp(prefix="voila_", dir=self.connection_dir_root)
        settings = self.init_settings()
        self.app = GuardedApplication(self.amd_token, self.port, **settings)
        self.app.settings.update(self.tornado_settings)
        self.app.add_handlers(".*$", self.init_handlers())
        self.listen()

    def _handle_signal_stop(self, sig: int, frame: Any) -> None:
        loop = getattr(self, "ioloop", None)
        if loop is None:
            raise SystemExit(0)
        loop.asyncio_loop.call_soon_threadsafe(loop.stop)

    def stop(self) -> None:  # noqa: D102
        try:
            asyncio.run(asyncio.wait_for(self.kernel_manager.shutdown_all(now=True), 15))
        except Exception as exc:  # noqa: BLE001 - shutting down: report and go on
            _log.warning("kernels did not shut down cleanly: %s", exc)
        shutil.rmtree(self.connection_dir, ignore_errors=True)


def _config(port: int, cull_idle: int, cull_interval: int, max_kernels: int) -> Config:
    """Voilà's configuration of the app (see the module docstring)."""
    c = Config()
    c.Voila.ip = HOST
    c.Voila.port = port
    c.Voila.port_retries = 0
    c.Voila.open_browser = False
    c.Voila.log_level = "WARN"
    c.Voila.tornado_settings = {"websocket_max_message_size": MAX_FRAME_BYTES}
    c.VoilaConfiguration.multi_kernel_manager_class = AmdKernelManager
    c.VoilaConfiguration.extension_denylist = list(_UNUSED_EXTENSIONS)
    c.VoilaConfiguration.show_tracebacks = False
    c.AmdKernelManager.max_kernels = max_kernels
    c.AmdKernelManager.cull_idle_timeout = cull_idle
    c.AmdKernelManager.cull_interval = cull_interval
    c.AmdKernelManager.cull_connected = False
    c.AmdKernelManager.cull_busy = False
    c.KernelManager.transport = "ipc"
    return c


def main(argv: Sequence[str] | None = None) -> int:
    """Run the server until SIGINT/SIGTERM (the token is read from :data:`TOKEN_ENV`)."""
    parser = argparse.ArgumentParser(prog="python -m amd.app.guard", description=__doc__.splitlines()[0])
    parser.add_argument("notebook")
    parser.add_argument("--port", type=int, required=True)
    parser.add_argument("--cull-idle-timeout", type=int, default=600)
    parser.add_argument("--cull-interval", type=int, default=60)
    parser.add_argument("--max-kernels", type=int, default=MAX_KERNELS)
    args = parser.parse_args(argv)
    token = os.environ.pop(TOKEN_ENV, "")  # kernels inherit the environment: not the token
    if len(token) < 16:
        print(f"error: {TOKEN_ENV} must hold the token (at least 16 characters)", file=sys.stderr)
        return 2
    if not Path(args.notebook).is_file():
        print(f"error: notebook {args.notebook!r} not found", file=sys.stderr)
        return 2
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("[amd teach] %(message)s"))
    _log.addHandler(handler)
    _log.setLevel(logging.WARNING)
    _log.propagate = False
    for name in ("tornado.access", "tornado.general"):  # one line per request; a ping-interval note
        logging.getLogger(name).setLevel(logging.ERROR)
    app = AmdVoila.instance(amd_token=token, config=_config(args.port, args.cull_idle_timeout,
                                                             args.cull_interval, args.max_kernels))
    app.initialize([args.notebook, "--no-browser"])
    app.log.addFilter(_QuietFilter())
    signal.signal(signal.SIGTERM, app._handle_signal_stop)
    signal.signal(signal.SIGINT, app._handle_signal_stop)
    app.start()
    return 0


if __name__ == "__main__":
    sys.exit(main())
