"""The teaching app: the panel of :mod:`amd.app.widgets` served by Voilà on 127.0.0.1 [JW03, Sec. 5.2].

``python -m amd teach --port N [--no-browser]`` (and ``make teach``) call :func:`serve`, which runs

.. code-block:: text

    python -m voila app/teach.ipynb --no-browser --Voila.ip=127.0.0.1 --port=N --Voila.port_retries=0

and, once the port accepts connections, opens the browser on ``http://127.0.0.1:N/``. The server
listens on the loopback interface only; it never retries another port, so the URL printed is the one
served. Readiness is checked by connecting to the port, not by an HTTP request (each page request
starts a kernel). Chapter 7 shows how to teach live.
"""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
import webbrowser
from pathlib import Path
from typing import Mapping

from amd.core.validation import check_int, check_real

__all__ = ["APP_NOTEBOOK", "HOST", "SESSION_FILE_ENV", "voila_command", "free_port", "port_open",
           "wait_for_port",
           "start", "serve"]

#: The notebook Voilà serves.
APP_NOTEBOOK = Path(__file__).resolve().parents[2] / "app" / "teach.ipynb"
#: The only interface the server listens on.
HOST = "127.0.0.1"
#: Environment variable naming the file the app's Save / Load use by default.
SESSION_FILE_ENV = "AMD_SESSION_FILE"


def voila_command(port: int, notebook: str | os.PathLike[str] = APP_NOTEBOOK) -> list[str]:
    """The Voilà command line serving ``notebook`` on ``127.0.0.1:port`` without opening a browser."""
    port = check_int("port", port, low=1, high=65535)
    return [sys.executable, "-m", "voila", str(notebook), "--no-browser", f"--Voila.ip={HOST}",
            f"--port={port}", "--Voila.port_retries=0"]


def free_port() -> int:
    """A TCP port on 127.0.0.1 that was free a moment ago."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind((HOST, 0))
        return int(sock.getsockname()[1])


def port_open(port: int) -> bool:
    """Whether something accepts TCP connections on ``127.0.0.1:port``."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.settimeout(0.2)
        return sock.connect_ex((HOST, port)) == 0


def wait_for_port(port: int, timeout: float = 60.0, process: subprocess.Popen | None = None) -> bool:
    """Poll ``127.0.0.1:port`` until it accepts a connection (True) or ``timeout`` seconds pass.

    Stops early (False) if ``process`` has exited.
    """
    port = check_int("port", port, low=1, high=65535)
    timeout = check_real("timeout", timeout, low=0.0)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if process is not None and process.poll() is not None:
            return False
        if port_open(port):
            return True
        time.sleep(0.1)
    return False


def start(port: int, notebook: str | os.PathLike[str] = APP_NOTEBOOK,
          env: Mapping[str, str] | None = None, **popen: object) -> subprocess.Popen:
    """Start Voilà on ``127.0.0.1:port`` in the background and return the process (not waited for)."""
    full_env = {**os.environ, **(env or {})}
    full_env.setdefault(SESSION_FILE_ENV, str(Path.cwd() / "amd-session.npz"))
    return subprocess.Popen(voila_command(port, notebook), env=full_env, **popen)  # type: ignore[call-overload]


def serve(port: int = 8866, open_browser: bool = True) -> int:
    """Serve the teaching app on ``http://127.0.0.1:port/`` until interrupted; return Voilà's exit code.

    Save / Load default to ``amd-session.npz`` in the current directory.
    """
    port = check_int("port", port, low=1, high=65535)
    if port_open(port):
        raise ValueError(f"port must be free: something already listens on {HOST}:{port}")
    process = start(port)
    url = f"http://{HOST}:{port}/"
    try:
        if wait_for_port(port, timeout=120.0, process=process):
            print(f"Teaching app at {url} (Ctrl-C stops it)", flush=True)
            if open_browser:
                webbrowser.open(url)
        return process.wait()
    except KeyboardInterrupt:
        return 0
    finally:
        if process.poll() is None:
            process.terminate()
            try:
                process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
