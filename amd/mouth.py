"""Public path of the mouth (earlier releases): :mod:`amd.speech.mouth` re-exported."""

from amd.speech.mouth import *  # noqa: F401,F403
from amd.speech.mouth import __all__  # noqa: F401
