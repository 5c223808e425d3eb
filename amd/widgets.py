"""Public path of the reward-button panel (earlier releases): :mod:`amd.app.widgets` re-exported."""

from amd.app.widgets import *  # noqa: F401,F403
from amd.app.widgets import __all__  # noqa: F401
