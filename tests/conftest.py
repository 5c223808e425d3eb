"""Shared test set-up: a private sessions folder, hypothesis profiles and the ``slow`` run.

Hypothesis profiles: ``quick`` (default, 50 examples per property) and ``slow`` (1 000 examples):
``pytest --hypothesis-profile=slow -m slow tests`` (``make test`` runs it) or
``AMD_HYPOTHESIS_PROFILE=slow``.
"""

from __future__ import annotations

import os
import tempfile

from hypothesis import HealthCheck, settings

# Panels autosave; tests (and the notebooks they execute) must never write to the user's data dir.
os.environ.setdefault("AMD_SESSIONS_DIR", tempfile.mkdtemp(prefix="amd-test-sessions-"))

settings.register_profile("quick", max_examples=50, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("slow", max_examples=1000, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile(os.environ.get("AMD_HYPOTHESIS_PROFILE", "quick"))
