"""The teaching app: the reward-button panel (:mod:`amd.app.widgets`), its launcher
(:mod:`amd.app.server`) and Voilà behind a guard (:mod:`amd.app.guard`) — the top layer, above the
results and the plots. Chapter 7; the book's appendix *Security*."""

from amd.app.server import (APP_NOTEBOOK, HOST, app_url, free_port, port_open, serve, server_command, start,
                            stop, voila_command, wait_for_port, wait_until_ready)

__all__ = ["APP_NOTEBOOK", "HOST", "server_command", "voila_command", "free_port", "port_open", "wait_for_port",
           "wait_until_ready", "app_url", "start", "stop", "serve"]
