"""Moved to :mod:`amsim.autopilot.types` (this name stays importable)."""

from amsim.autopilot.types import (  # noqa: F401
    ACCEPTED,
    ItemPhase,
    LandedState,
    MissionEvent,
    Outcome,
    Result,
    Severity,
    StatusText,
)
