"""Verdicts on a solved jump: verification (replay, fine resample, energy, tracked flight), metrics, and
the tracking check (nominal and mismatched robots). Imports: jump, sim and below.
"""

from jumpopt.check.tracking import track_plan
from jumpopt.check.verify import Verification, verify

__all__ = ["Verification", "track_plan", "verify"]
