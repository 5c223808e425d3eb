"""The teaching app: the reward-button panel (:mod:`amd.app.widgets`) and its Voilà server
(:mod:`amd.app.server`) — the top layer, above the results and the plots. Chapter 7."""

from amd.app.server import (APP_NOTEBOOK, HOST, SESSION_FILE_ENV, free_port, port_open, serve, start,
                            voila_command, wait_for_port)

__all__ = ["APP_NOTEBOOK", "HOST", "SESSION_FILE_ENV", "voila_command", "free_port", "port_open",
           "wait_for_port", "start", "serve"]
