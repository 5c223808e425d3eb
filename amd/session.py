"""Public path of teaching sessions (earlier releases): :mod:`amd.teaching.session` re-exported."""

from amd.teaching.session import *  # noqa: F401,F403
from amd.teaching.session import __all__  # noqa: F401
