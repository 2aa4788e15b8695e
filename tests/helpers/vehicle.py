"""An in-process :class:`amsim.vehicle.Vehicle` driven on sim time, as the behaviour tests do."""

from __future__ import annotations

from collections.abc import Callable

from amsim.simulation import CONTROL_PERIOD_S
from amsim.vehicle import Vehicle


def run(v: Vehicle, seconds: float, until: Callable[[Vehicle], bool] = lambda v: False,
        each: Callable[[Vehicle], None] = lambda v: None) -> bool:
    """Advance ``seconds`` of sim time, control period by period, calling ``each`` after
    every period; True as soon as ``until`` holds."""
    for _ in range(round(seconds / CONTROL_PERIOD_S)):
        v.advance()
        each(v)
        if until(v):
            return True
    return False


def texts(v: Vehicle) -> list[str]:
    """The STATUSTEXTs the vehicle has queued (not yet taken by a MAVLink side)."""
    return [e.text for e in v.events]
