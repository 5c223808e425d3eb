"""The teaching server under a hostile local client (issue #12, items 1-4): the real server on a free
127.0.0.1 port, driven with plain HTTP and websockets (no browser)."""

from __future__ import annotations

import http.client
import json
import re
import signal
import time
import uuid
from pathlib import Path
from typing import Iterator

import psutil
import pytest
import websocket  # websocket-client

from amd.app import server as teach_app
from amd.app.guard import V1_PROTOCOL, check_frame, read_v1_header

pytestmark = pytest.mark.server
STARTUP = 180.0


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[dict]:
    tmp = tmp_path_factory.mktemp("server")
    port, token = teach_app.free_port(), teach_app.new_token()
    log = open(tmp / "server.log", "wb")
    proc = teach_app.start(port, token, env={"AMD_SESSIONS_DIR": str(tmp / "sessions")}, stdout=log,
                           stderr=log, server_options={"cull_idle_timeout": 4, "max_kernels": 3})
    try:
        if not teach_app.wait_until_ready(port, token, STARTUP, proc):
            pytest.fail("server did not start:\n" + (tmp / "server.log").read_text(errors="replace"))
        yield {"port": port, "token": token, "proc": proc, "log": tmp / "server.log"}
    finally:
        teach_app.stop(proc)
        log.close()


def _get(port: int, path: str, headers: dict | None = None, timeout: float = 60.0) -> tuple[int, dict, str]:
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=timeout)
    try:
        conn.request("GET", path, headers=headers or {})
        resp = conn.getresponse()
        return resp.status, dict(resp.getheaders()), resp.read().decode(errors="replace")
    finally:
        conn.close()


def _page(server: dict, client: str | None = None) -> tuple[str, str]:
    """Load the app page; return (kernel id, client cookie)."""
    cookie = f"amd-token-{server['port']}={server['token']}"
    if client:
        cookie += f"; amd-client-{server['port']}={client}"
    status, headers, body = _get(server["port"], "/", {"Cookie": cookie}, timeout=STARTUP)
    assert status == 200, body[:300]
    kernel = re.search(r'"kernelId": "([0-9a-f-]{36})"', body).group(1)
    client = client or re.search(r"amd-client-\d+=([A-Za-z0-9_-]+)", headers.get("Set-Cookie", "")).group(1)
    return kernel, client


def _ws(server: dict, kernel: str, client: str, protocols: list[str] | None) -> websocket.WebSocket:
    url = f"ws://127.0.0.1:{server['port']}/api/kernels/{kernel}/channels?session_id={uuid.uuid4()}"
    cookie = f"amd-token-{server['port']}={server['token']}; amd-client-{server['port']}={client}"
    return websocket.create_connection(url, cookie=cookie, subprotocols=protocols, timeout=20,
                                       origin=f"http://127.0.0.1:{server['port']}")


def _answers_quickly(server: dict) -> None:
    t0 = time.monotonic()
    status, _, _ = _get(server["port"], "/amd/health",
                        {"Cookie": f"amd-token-{server['port']}={server['token']}"}, timeout=2.0)
    assert status == 200 and time.monotonic() - t0 < 2.0
    rss = psutil.Process(server["proc"].pid).memory_info().rss
    assert rss < 2**30, f"server RSS {rss / 2**20:.0f} MB"


def test_no_token_no_page(server: dict) -> None:
    for headers in ({}, {"Cookie": f"amd-token-{server['port']}=wrong"}):
        status, _, body = _get(server["port"], "/", headers)
        assert status == 403 and "token" in body
    status, headers, _ = _get(server["port"], f"/?token={server['token']}")
    assert status == 302 and headers["Location"] == "/" and "HttpOnly" in headers["Set-Cookie"]


@pytest.mark.parametrize("host", ["evil.example:{port}", "127.0.0.1:1", "localhost.evil:{port}"])
def test_foreign_host_header_is_refused(server: dict, host: str) -> None:
    """DNS rebinding: `curl -H 'Host: evil.example:8866' http://127.0.0.1:8866/` answered 200."""
    status, _, body = _get(server["port"], f"/?token={server['token']}",
                           {"Host": host.format(port=server["port"])})
    assert status == 403 and "Host" in body


def test_legacy_websocket_and_malformed_frames_do_not_hang_the_server(server: dict) -> None:
    """Issue #12 (1): a websocket without subprotocol and a widget request_state made Voilà build
    range(~10^17): 100 % CPU, 9.6 GB, SIGTERM ignored. Bounded: the server still answers in 2 s."""
    kernel, client = _page(server)
    with pytest.raises(websocket.WebSocketBadStatusException) as refused:
        _ws(server, kernel, client, None)  # the legacy protocol
    assert refused.value.status_code == 400
    _answers_quickly(server)
    hostile = [b"\xff" * 8 + b"\x00" * 64,                      # claims 2^64 - 1 offsets
               (10**17).to_bytes(8, "little") + b"\x00" * 32,   # Voilà's range(10^17)
               b"\x00\x00\x00\x02\x00\x00\x00\x0c" + b"{}" * 8,  # a legacy binary frame read as v1
               json.dumps({"header": {"msg_type": "comm_msg"}, "channel": "shell"})]  # legacy text
    for frame in hostile:
        ws = _ws(server, kernel, client, [V1_PROTOCOL])
        assert ws.subprotocol == V1_PROTOCOL
        (ws.send_binary if isinstance(frame, bytes) else ws.send)(frame)
        with pytest.raises((websocket.WebSocketConnectionClosedException, ConnectionError)):
            for _ in range(50):  # status messages may come first; the close follows
                ws.recv()
        ws.close()
        _answers_quickly(server)
    assert "malformed frame" in server["log"].read_text()


def test_another_clients_kernel_is_refused(server: dict) -> None:
    kernel, client = _page(server)
    other = "x" * 32
    with pytest.raises(websocket.WebSocketBadStatusException) as refused:
        _ws(server, kernel, other, [V1_PROTOCOL])
    assert refused.value.status_code == 403
    ws = _ws(server, kernel, client, [V1_PROTOCOL])  # the owner may
    ws.close()


def _live_kernels(pid: int) -> list[psutil.Process]:
    """The server's kernel processes still running (a kernel that exits while it is looked at, or
    is a zombie not yet reaped, is gone)."""
    live = []
    for p in psutil.Process(pid).children(recursive=True):
        try:
            if p.status() != psutil.STATUS_ZOMBIE and "ipykernel" in " ".join(p.cmdline()):
                live.append(p)
        except (psutil.NoSuchProcess, psutil.ZombieProcess):
            continue
    return live


def test_shutdown_beacon_works_without_xsrf_and_idle_kernels_are_culled(server: dict) -> None:
    """Issue #12 (3): a reload logged 403 ... '_xsrf' argument missing and left its kernel running."""
    kernel, client = _page(server)
    conn = http.client.HTTPConnection("127.0.0.1", server["port"], timeout=30)
    conn.request("POST", f"/voila/api/shutdown/{kernel}", body=b"",
                 headers={"Cookie": f"amd-token-{server['port']}={server['token']}; "
                                    f"amd-client-{server['port']}={client}",
                          "Origin": f"http://127.0.0.1:{server['port']}"})
    assert conn.getresponse().status == 204
    conn.close()
    assert "_xsrf" not in server["log"].read_text()
    _page(server)  # a page nobody connects to: culled after cull_idle_timeout = 4 s
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline:
        kernels = _live_kernels(server["proc"].pid)
        if not kernels:
            break
        time.sleep(1)
    else:
        pytest.fail(f"{len(kernels)} kernels still alive")


def test_frame_checks() -> None:
    assert check_frame("text") and check_frame(b"\x01") and check_frame(b"\xff" * 80)
    assert read_v1_header(b"\xff" * 80) is None
    from jupyter_server.services.kernels.connection.base import serialize_msg_to_ws_v1

    good = serialize_msg_to_ws_v1([b'{"msg_type": "comm_msg"}', b"{}", b"{}", b"{}"], "shell")
    assert check_frame(good) is None and read_v1_header(good) == {"msg_type": "comm_msg"}


def test_serve_exits_nonzero_when_the_server_cannot_start(tmp_path: Path, monkeypatch) -> None:
    """Issue #12 (4): `amd teach` exited 0 when Voilà failed to start."""
    monkeypatch.setattr(teach_app, "APP_NOTEBOOK", tmp_path / "missing.ipynb")
    monkeypatch.setattr(teach_app.start, "__defaults__", (tmp_path / "missing.ipynb", None))
    assert teach_app.serve(teach_app.free_port(), open_browser=False, startup_timeout=60) != 0


def test_sigterm_stops_the_server_and_its_kernels(tmp_path: Path) -> None:
    """Issue #12 (4): SIGTERM to `amd teach` orphaned Voilà and its kernels."""
    import os
    import subprocess
    import sys

    port = teach_app.free_port()
    env = {**os.environ, "AMD_SESSIONS_DIR": str(tmp_path), "PYTHONPATH": str(Path(__file__).parents[1])}
    proc = subprocess.Popen([sys.executable, "-m", "amd", "teach", "--port", str(port), "--no-browser"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, env=env)
    line = proc.stdout.readline().decode()
    token = re.search(r"token=([A-Za-z0-9_-]+)", line).group(1)
    status, _, _ = _get(port, "/", {"Cookie": f"amd-token-{port}={token}"}, timeout=STARTUP)
    assert status == 200
    family = psutil.Process(proc.pid).children(recursive=True)
    assert len(family) >= 2  # the server and a kernel
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=60) == 0
    gone, alive = psutil.wait_procs(family, timeout=30)
    assert not alive, alive
    assert not teach_app.port_open(port)
