from amd.memory.ihdr import *  # noqa
