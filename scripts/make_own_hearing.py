"""Measure the robot's map of its own voice and store it in data/own_hearing.npz (Chapter 11).

Usage: ``python scripts/make_own_hearing.py`` (about ten seconds).
"""

from __future__ import annotations

from amd.speech.own_hearing import OWN_HEARING_FILE, OwnHearing

if __name__ == "__main__":
    OwnHearing.measure().save(OWN_HEARING_FILE)
    print(f"wrote {OWN_HEARING_FILE}")
