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
unbounded ``range`` on the incoming side. Outgoing headers are read with the same bounded parser
(:mod:`amd.app.frames`).

*What is served.* Only the paths the page uses (:data:`SERVED`: the page, Voilà's and the widget
manager's static files, the page's own kernel, its websocket and its shutdown beacon), each for its
methods; any other path answers 404 before Voilà sees it (``/voila/templates/..%2f…`` made Voilà
fail an assertion: 500; :mod:`amd.app.routes`). A ``?token=`` of a page load is always traded for
the cookie (redirect), and dropped from any other request, so Voilà and the kernels never see it.

*Kernels.* At most :data:`MAX_KERNELS` at once; a further page load gets a page that says, in words,
that the app is full, what to do and when it tries again by itself (:func:`full_page`, 503 with
``Retry-After``). A kernel whose page has gone is released once it has had neither a websocket nor
its page's heartbeat for ``page_gone_timeout`` seconds (:data:`PAGE_GONE_TIMEOUT`) after the page was
sent: a closed or killed browser closes its websocket and stops beating at once, and a page that stops
answering the websocket's keep-alive pings (:data:`PING_INTERVAL_MS`, :data:`PING_TIMEOUT_MS`: a
frozen machine, a lost network) is disconnected. The heartbeat is a script in the page's head
(:func:`~amd.app.routes.heartbeat_script`, ``POST /amd/alive/<kernel>`` every 15 s), so a page still
loading its scripts or reconnecting its websocket keeps its kernel; an open page keeps its websocket,
so it is never released, and a page still being rendered neither.
Idle kernels without a connection are also culled after ``cull_idle_timeout`` seconds, the page's
shutdown beacon works (Voilà's own handler wanted an ``_xsrf`` argument the beacon does not send),
and kernels talk to the server over IPC sockets in a private folder, not TCP ports.

*Assets.* The page's links to a CDN (Font Awesome) are removed (Voilà's own ``voila-style.js``
already bundles Font Awesome 5 and its fonts), a Content-Security-Policy allows only this origin,
and the JupyterLab extensions the app does not use are not loaded.

*Logs.* Warnings only, each on one line: a refused request is one line (``refused GET /x: 404 not
served``), an error one line naming the exception and where it was raised, never a traceback; the
token, any ``token=`` value and the app's cookies are replaced by ``[secret]`` in every line
(:func:`redact`, on every log handler and on ``sys.stdout`` / ``sys.stderr``; :mod:`amd.app.server_log`).

This module is imported only by the server process (it needs Voilà); the rest of :mod:`amd` never
imports it. Book: Chapter 7 and the appendix *Security*.
"""

from __future__ import annotations

import argparse
import asyncio
import contextvars
import hmac
import logging
import os
import re
import secrets
import shutil
import signal
import sys
import tempfile
import time
import urllib.parse
from pathlib import Path
from typing import Any, Sequence

from amd.app.lean_imports import skip_iri_parser

skip_iri_parser()  # before Jupyter Server and Voilà import jsonschema (amd.app.lean_imports)

import tornado.web  # noqa: E402
from jupyter_server.services.kernels.handlers import KernelHandler  # noqa: E402
from jupyter_server.services.kernels.kernelmanager import AsyncMappingKernelManager
from tornado.httputil import HTTPServerRequest
from tornado.ioloop import PeriodicCallback
from traitlets import Integer, Unicode
from traitlets.config import Config
from voila.app import Voila
from voila.shutdown_kernel_handler import VoilaShutdownKernelHandler
from voila.tornado.handler import TornadoVoilaHandler
from voila.tornado.kernel_websocket_handler import VoilaKernelWebsocketHandler

from amd.app.frames import MAX_FRAME_BYTES, MAX_FRAME_PARTS, V1_PROTOCOL, check_frame, read_v1_header
from amd.app.routes import (ALIVE_PATH, FULL_RETRY, HEALTH_PATH, SERVED, drop_token, full_page, heartbeat_script,
                            served)
from amd.app.server_log import (LOGGER, OneLineErrors, describe, install_log_hygiene, log_request, redact,
                                with_one_line_errors)

__all__ = ["TOKEN_ENV", "HOST", "V1_PROTOCOL", "MAX_FRAME_PARTS", "MAX_FRAME_BYTES", "MAX_KERNELS",
           "HEALTH_PATH", "PAGE_GONE_TIMEOUT", "PING_INTERVAL_MS", "PING_TIMEOUT_MS", "FULL_RETRY", "SERVED",
           "check_frame", "read_v1_header", "served", "redact", "full_page", "GuardedApplication",
           "AmdKernelManager", "AmdVoila", "main"]

#: Environment variable that carries the token to the server process.
TOKEN_ENV = "AMD_TEACH_TOKEN"
#: The only interface served.
HOST = "127.0.0.1"
#: Most kernels alive at once (each is about 170 MB).
MAX_KERNELS = 8
#: Seconds a kernel may have no websocket, once its page was sent, before it is released.
PAGE_GONE_TIMEOUT = 60
#: Keep-alive pings of the kernel websockets (ms), and how long a page may leave them unanswered.
PING_INTERVAL_MS = 15_000
PING_TIMEOUT_MS = 45_000
#: JupyterLab extensions the page does not need. (@jupyter-widgets/jupyterlab-manager is needed: without
#: it no widget is drawn. Its build must ask for no newer JupyterLab than the page's 4.2.5, see
#: requirements.txt: jupyterlab_widgets 3.0.17's asked for ^4.6.2, 13 console warnings per load.)
_UNUSED_EXTENSIONS = ["jupyterlab_pygments", "@voila-dashboards/jupyterlab-preview"]
_EXTERNAL_ASSET = re.compile(r"""<(?:link|script)\b[^>]*\b(?:href|src)=["']?https?://[^>]*>(?:\s*</script>)?""",
                             re.IGNORECASE)
_PAGE: contextvars.ContextVar[dict[str, Any] | None] = contextvars.ContextVar("amd_page", default=None)
_log = logging.getLogger(LOGGER)


# -- who may connect ---------------------------------------------------------------------------
class RefuseHandler(OneLineErrors, tornado.web.RequestHandler):
    """Answers every method with a status and a one-line reason (logged once)."""

    def initialize(self, status: int, reason: str) -> None:  # noqa: D102
        self.status, self.reason_text = status, reason

    def prepare(self) -> None:  # noqa: D102
        _log.warning("refused %s %s: %d %s", self.request.method, self.request.path[:80], self.status,
                     self.reason_text)
        self._amd_logged = True
        self.set_status(self.status)
        self.set_header("Content-Type", "text/plain; charset=utf-8")
        self.set_header("Cache-Control", "no-store")
        self.finish(f"{self.status}: {self.reason_text}\n")


class TokenRedirectHandler(OneLineErrors, tornado.web.RequestHandler):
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


class HealthHandler(OneLineErrors, tornado.web.RequestHandler):
    """``GET /amd/health``: 200 ``ok`` (the guard has checked host and token)."""

    def get(self) -> None:  # noqa: D102
        self.set_header("Cache-Control", "no-store")
        self.finish("ok\n")


class AliveHandler(OneLineErrors, tornado.web.RequestHandler):
    """``POST /amd/alive/<kernel id>``: the page's heartbeat (:func:`amd.app.routes.heartbeat_script`),
    for the client whose page started the kernel; 204, or 404 once the kernel is gone. Like the
    shutdown beacon it carries no ``_xsrf``: the guard has checked the origin and the token cookie."""

    def check_xsrf_cookie(self) -> None:  # noqa: D102
        return None

    @property
    def kernel_manager(self) -> Any:  # noqa: D102
        return self.settings["kernel_manager"]

    def post(self) -> None:  # noqa: D102
        kernel_id = self.request.path[len(ALIVE_PATH):]
        if kernel_id not in self.kernel_manager:
            raise tornado.web.HTTPError(404, "no such kernel (its page has closed)")
        _check_owner(self, kernel_id)
        self.kernel_manager.page_alive(kernel_id)
        self.set_header("Cache-Control", "no-store")
        self.set_status(204)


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
        if "token" in request.query_arguments:
            if request.method == "GET" and request.headers.get("Upgrade", "").lower() != "websocket":
                return self.get_handler_delegate(request, TokenRedirectHandler,
                                                 {"cookie": self.token_cookie, "token": self.token})
            drop_token(request)
        status = served(request.method or "", request.path)
        if status is not None:
            reason = "not served" if status == 404 else f"{request.method} is not allowed here"
            return self.get_handler_delegate(request, RefuseHandler, {"status": status, "reason": reason})
        if request.path == HEALTH_PATH:
            return self.get_handler_delegate(request, HealthHandler)
        if request.path.startswith(ALIVE_PATH):
            return self.get_handler_delegate(request, AliveHandler)
        return super().find_handler(request, **kwargs)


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
        raise tornado.web.HTTPError(403, "this kernel belongs to another page")  # one line, by OneLineErrors


# -- handlers ----------------------------------------------------------------------------------
class PageHandler(OneLineErrors, TornadoVoilaHandler):
    """Voilà's page: a client cookie, the kernel recorded as that client's, CDN links removed, a
    Content-Security-Policy that allows this origin only; :func:`full_page` when the app is full."""

    async def get(self, path: str | None = None) -> None:  # noqa: D102
        client = _client_of(self)
        if not client:
            client = secrets.token_urlsafe(24)
            self.set_cookie(self.application.client_cookie, client, httponly=True, samesite="Strict",
                            path="/")
        self.set_header("Content-Security-Policy", _csp(self.request.host))
        self.set_header("X-Content-Type-Options", "nosniff")
        self.set_header("Referrer-Policy", "no-referrer")
        manager = self.kernel_manager
        if getattr(manager, "full", lambda: False)():
            self._write_full()
            return
        page: dict[str, Any] = {"client": client, "kernel": None}
        self._amd_page = page
        token = _PAGE.set(page)
        try:
            await super().get(path)
        except tornado.web.HTTPError as exc:
            if exc.status_code != 503 or self._headers_written:  # a page load that raced another one
                raise
            self._write_full()
        finally:
            _PAGE.reset(token)
            if page["kernel"] is not None and hasattr(manager, "page_sent"):
                manager.page_sent(page["kernel"])

    def _write_full(self) -> None:
        manager = self.kernel_manager
        limit = getattr(manager, "max_kernels", MAX_KERNELS)
        _log.warning("refused a page: the app is full (%d of %d sessions open)", len(manager), limit)
        self._amd_logged = True
        self.clear()
        self.set_status(503)
        self.set_header("Content-Type", "text/html; charset=utf-8")
        self.set_header("Cache-Control", "no-store")
        self.set_header("Retry-After", str(FULL_RETRY))
        self.set_header("Content-Security-Policy", _csp(self.request.host))
        self.finish(full_page(limit, getattr(manager, "page_gone_timeout", 0)))

    def write(self, chunk: Any) -> None:  # noqa: D102
        if isinstance(chunk, str):
            chunk = _EXTERNAL_ASSET.sub("", chunk)
            page = getattr(self, "_amd_page", None)
            if page is not None and page["kernel"] and not page.get("beating") and "<head>" in chunk:
                chunk = chunk.replace("<head>", "<head>" + heartbeat_script(page["kernel"]), 1)
                page["beating"] = True
        super().write(chunk)


def _csp(host: str) -> str:
    return ("default-src 'self'; script-src 'self' 'unsafe-inline' 'unsafe-eval' blob:; "
            "style-src 'self' 'unsafe-inline'; img-src 'self' data: blob:; media-src 'self' data: blob:; "
            f"font-src 'self' data:; connect-src 'self' ws://{host}; worker-src 'self' blob:; "
            "frame-ancestors 'none'; base-uri 'self'; form-action 'self'")


class GuardedKernelWebsocket(OneLineErrors, VoilaKernelWebsocketHandler):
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


class OwnedKernelHandler(OneLineErrors, KernelHandler):
    """``/api/kernels/<id>``: only for the client whose page started the kernel."""

    async def prepare(self) -> None:  # noqa: D102
        await super().prepare()
        kernel_id = self.path_kwargs.get("kernel_id") or (self.path_args[0] if self.path_args else "")
        if kernel_id not in self.kernel_manager:
            raise tornado.web.HTTPError(404, "no such kernel (its page has closed)")
        _check_owner(self, kernel_id)


class BeaconShutdownHandler(OneLineErrors, VoilaShutdownKernelHandler):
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
    """Kernels of the app: at most ``max_kernels``, each recorded as its page's client's, each
    released once its page has gone (no websocket for ``page_gone_timeout`` seconds after the page
    was sent; see the module docstring)."""

    max_kernels = Integer(MAX_KERNELS, config=True, help="Most kernels alive at once.")
    page_gone_timeout = Integer(PAGE_GONE_TIMEOUT, config=True,
                                help="Seconds without a websocket after which a page's kernel is released "
                                     "(0: never; the idle cull still applies).")

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self._owners: dict[str, str] = {}
        self._rendering: set[str] = set()  # kernels whose page is still being sent
        self._alone_since: dict[str, float] = {}  # kernels without a websocket, since (monotonic)
        self._reaper: PeriodicCallback | None = None

    def owner(self, kernel_id: str) -> str | None:
        """The client id whose page started ``kernel_id`` (``None`` if unknown)."""
        return self._owners.get(kernel_id)

    def full(self) -> bool:
        """Whether ``max_kernels`` kernels are running (a new page would be refused)."""
        return len(self) >= self.max_kernels

    async def start_kernel(self, *args: Any, **kwargs: Any) -> str:  # noqa: D102
        if self.full():
            raise tornado.web.HTTPError(503, f"{self.max_kernels} sessions are open: close a tab first")
        kernel_id = await super().start_kernel(*args, **kwargs)
        page = _PAGE.get()
        self._owners[kernel_id] = page["client"] if page else ""
        if page is not None:
            page["kernel"] = kernel_id
            self._rendering.add(kernel_id)
        else:  # not started by a page: nobody will connect unless someone does soon
            self._alone_since[kernel_id] = time.monotonic()
        self._start_reaper()
        return kernel_id

    def page_sent(self, kernel_id: str) -> None:
        """The page of ``kernel_id`` has been sent (or its request ended): from now on it counts as
        gone while it has no websocket."""
        self._rendering.discard(kernel_id)
        if kernel_id in self and not self._kernel_connections.get(kernel_id, 0):
            self._alone_since[kernel_id] = time.monotonic()

    def page_alive(self, kernel_id: str) -> None:
        """The page of ``kernel_id`` has sent its heartbeat: a page without a websocket (still loading
        its scripts, reconnecting) counts as gone only ``page_gone_timeout`` seconds after it."""
        if kernel_id in self._alone_since:
            self._alone_since[kernel_id] = time.monotonic()

    def notify_connect(self, kernel_id: str) -> None:  # noqa: D102
        super().notify_connect(kernel_id)
        self._alone_since.pop(kernel_id, None)

    def notify_disconnect(self, kernel_id: str) -> None:  # noqa: D102
        super().notify_disconnect(kernel_id)
        if kernel_id not in self._rendering and not self._kernel_connections.get(kernel_id, 0):
            self._alone_since[kernel_id] = time.monotonic()

    def _start_reaper(self) -> None:
        if self._reaper is None and self.page_gone_timeout > 0:
            every = max(1.0, min(5.0, self.page_gone_timeout / 4))
            self._reaper = PeriodicCallback(self.release_gone_pages, every * 1000)
            self._reaper.start()

    async def release_gone_pages(self) -> list[str]:
        """Shut down every kernel that has had no websocket for ``page_gone_timeout`` seconds since
        its page was sent; return their ids."""
        now, released = time.monotonic(), []
        for kernel_id, since in list(self._alone_since.items()):
            if kernel_id not in self or kernel_id in self._rendering or self._kernel_connections.get(kernel_id, 0):
                self._alone_since.pop(kernel_id, None)
                continue
            if now - since >= self.page_gone_timeout:
                _log.warning("released kernel %s…: its page has had no connection for %.0f s", kernel_id[:8],
                             now - since)
                released.append(kernel_id)
                try:
                    await self.shutdown_kernel(kernel_id)
                except Exception as exc:  # noqa: BLE001 - report and go on with the others
                    _log.warning("kernel %s… did not shut down: %s", kernel_id[:8], describe(type(exc), exc, None))
        return released

    async def shutdown_kernel(self, kernel_id: str, *args: Any, **kwargs: Any) -> None:  # noqa: D102
        self._alone_since.pop(kernel_id, None)
        try:
            await super().shutdown_kernel(kernel_id, *args, **kwargs)
        finally:  # its owner stays recorded while it shuts down (it still counts towards the limit)
            self._owners.pop(kernel_id, None)
            self._rendering.discard(kernel_id)


# -- the application ---------------------------------------------------------------------------
class AmdVoila(Voila):
    """Voilà serving one notebook behind :class:`GuardedApplication` (module docstring)."""

    amd_token = Unicode("", help="The token (from the environment).")

    def init_handlers(self) -> list:  # noqa: D102
        handlers = []
        for entry in super().init_handlers():
            pattern, cls, *rest = entry
            handlers.append((pattern, with_one_line_errors(_REPLACEMENTS.get(cls, cls)), *rest))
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


def _config(port: int, cull_idle: int, cull_interval: int, max_kernels: int,
            page_gone: int = PAGE_GONE_TIMEOUT) -> Config:
    """Voilà's configuration of the app (see the module docstring)."""
    c = Config()
    c.Voila.ip = HOST
    c.Voila.port = port
    c.Voila.port_retries = 0
    c.Voila.open_browser = False
    c.Voila.log_level = "WARN"
    c.Voila.tornado_settings = {"websocket_max_message_size": MAX_FRAME_BYTES, "log_function": log_request,
                                "ws_ping_interval": PING_INTERVAL_MS, "ws_ping_timeout": PING_TIMEOUT_MS}
    c.VoilaConfiguration.multi_kernel_manager_class = AmdKernelManager
    c.VoilaConfiguration.extension_denylist = list(_UNUSED_EXTENSIONS)
    c.VoilaConfiguration.show_tracebacks = False
    c.AmdKernelManager.max_kernels = max_kernels
    c.AmdKernelManager.page_gone_timeout = page_gone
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
    parser.add_argument("--page-gone-timeout", type=int, default=PAGE_GONE_TIMEOUT)
    args = parser.parse_args(argv)
    token = os.environ.pop(TOKEN_ENV, "")  # kernels inherit the environment: not the token
    if len(token) < 16:
        print(f"error: {TOKEN_ENV} must hold the token (at least 16 characters)", file=sys.stderr)
        return 2
    if not Path(args.notebook).is_file():
        print(f"error: notebook {args.notebook!r} not found", file=sys.stderr)
        return 2
    install_log_hygiene(token)  # before any handler exists: they write to the redacting streams
    logging.captureWarnings(True)  # a warning is one log line too, not a source excerpt
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("[amd teach] %(message)s"))
    _log.addHandler(handler)
    _log.setLevel(logging.WARNING)
    _log.propagate = False
    for name in ("tornado.access", "tornado.general"):  # one line per request; a ping-interval note
        logging.getLogger(name).setLevel(logging.ERROR)
    app = AmdVoila.instance(amd_token=token, config=_config(args.port, args.cull_idle_timeout, args.cull_interval,
                                                             args.max_kernels, args.page_gone_timeout))
    app.initialize([args.notebook, "--no-browser"])
    install_log_hygiene(token)  # and on the handlers Voilà made
    signal.signal(signal.SIGTERM, app._handle_signal_stop)
    signal.signal(signal.SIGINT, app._handle_signal_stop)
    app.start()
    return 0


if __name__ == "__main__":
    sys.exit(main())
