"""The vehicles as seen from the ground, from their messages; no I/O.

- :mod:`~amgcs.telemetry.state`: :class:`VehicleState` (a frozen snapshot with the product's
  names and units), :func:`update` (one message in), :class:`Fleet` (a state per system id);
- :mod:`~amgcs.telemetry.statustext`: long STATUSTEXTs joined from their chunks;
- :mod:`~amgcs.telemetry.display`: the status screen.
"""

from __future__ import annotations

from amgcs.telemetry.display import format_status
from amgcs.telemetry.state import (
    MISSION_STATES,
    Fleet,
    VehicleState,
    environment_of,
    is_vehicle_heartbeat,
    mode_name,
    update,
)
from amgcs.telemetry.statustext import SEVERITIES, StatusText, StatusTextJoiner, text_of, whole_texts

__all__ = [
    "MISSION_STATES",
    "SEVERITIES",
    "Fleet",
    "StatusText",
    "StatusTextJoiner",
    "VehicleState",
    "environment_of",
    "format_status",
    "is_vehicle_heartbeat",
    "mode_name",
    "text_of",
    "update",
    "whole_texts",
]
