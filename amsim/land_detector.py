"""Moved to :mod:`amsim.autopilot.land_detector` (this name stays importable)."""

from amsim.autopilot.land_detector import (  # noqa: F401
    CLIMB_MAX_M_S,
    LandDetector,
    Touchdown,
    lift_shortfall,
    max_thrust_N,
    touchdown_text,
)
