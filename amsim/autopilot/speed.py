"""DO_CHANGE_SPEED: the speeds the autopilot flies, drives and sails at (as ArduPilot).

ArduPilot Copter's ``ModeAuto::do_change_speed`` sets WPNAV_SPEED (type 0/1), WPNAV_SPEED_UP
(type 2) or WPNAV_SPEED_DN (type 3) for the mission until changed; Rover's sets its cruise
speed. Here one requested horizontal speed holds in every environment, each bounded by its
own limit when used: flying by ``NAV_FLY_SPD_MAX`` (at least ``NAV_FLY_SPD``), driving by
``LIM_DRV_SPD``, sailing by ``LIM_SAIL_SPD`` (and what the pumps reach). Without a request
the modes' own speeds hold: ``NAV_FLY_SPD`` flying, ``LIM_DRV_SPD``/``LIM_SAIL_SPD`` on the
surface, ``NAV_CLIMB_SPD`` climbing and descending. MAVLink's param2 ``-1`` is no change;
``-2`` and ``0`` go back to the default.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

from amsim.actuators import Environment
from amsim.autopilot.types import ACCEPTED, Outcome, Result
from amsim.params import Params, info

__all__ = ["SpeedType", "Speeds"]

NO_CHANGE, DEFAULT = -1.0, -2.0  # MAV_CMD_DO_CHANGE_SPEED param2 sentinels


class SpeedType(IntEnum):
    """MAV_CMD_DO_CHANGE_SPEED param1 (SPEED_TYPE)."""

    AIRSPEED = 0
    GROUNDSPEED = 1
    CLIMB_SPEED = 2
    DESCENT_SPEED = 3


@dataclass
class Speeds:
    """The speeds DO_CHANGE_SPEED asked (m/s; NaN: the default), owned by one autopilot."""

    horizontal_m_s: float = math.nan
    climb_m_s: float = math.nan
    descent_m_s: float = math.nan

    # ------------------------------------------------------------------ used
    def fly_m_s(self, params: Params) -> float:
        """Horizontal flying speed: the request up to NAV_FLY_SPD_MAX, else NAV_FLY_SPD."""
        nav = params.nav
        if math.isnan(self.horizontal_m_s):
            return nav.fly_speed_m_s
        return min(self.horizontal_m_s, params.nav.fly_speed_limit_m_s)

    def surface_m_s(self) -> float:
        """Driving or sailing speed bound (the controllers clip at LIM_DRV_SPD/LIM_SAIL_SPD)."""
        return math.inf if math.isnan(self.horizontal_m_s) else self.horizontal_m_s

    def vertical_m_s(self, params: Params, climbing: bool) -> float:
        """Climb (``climbing``) or descent speed: the request, else NAV_CLIMB_SPD."""
        asked = self.climb_m_s if climbing else self.descent_m_s
        return params.nav.climb_speed_m_s if math.isnan(asked) else asked

    def logged_m_s(self) -> float:
        """The horizontal request for the log (-1: the default)."""
        return -1.0 if math.isnan(self.horizontal_m_s) else self.horizontal_m_s

    # ----------------------------------------------------------------- asked
    def change(self, speed_type: float, speed_m_s: float, params: Params, env: Environment
               ) -> tuple[Outcome, str]:
        """Apply a DO_CHANGE_SPEED; returns the answer and the STATUSTEXT to say ('' none).

        Above its limit a request is clamped (and said), as a COMMAND_LONG too: ArduPilot
        accepts any positive speed and lets its controllers bound it."""
        kind = _speed_type(speed_type)
        if kind is None:
            return Outcome(Result.DENIED, f"speed type {speed_type:g} unknown"), ""
        if not math.isfinite(speed_m_s) or (speed_m_s < 0 and speed_m_s not in (NO_CHANGE, DEFAULT)):
            return Outcome(Result.DENIED, f"speed {speed_m_s} is not valid"), ""
        if speed_m_s == NO_CHANGE:
            return ACCEPTED, ""
        if kind in (SpeedType.CLIMB_SPEED, SpeedType.DESCENT_SPEED):
            return ACCEPTED, self._vertical(kind, speed_m_s, params)
        if speed_m_s in (0.0, DEFAULT):
            self.horizontal_m_s = math.nan
            return ACCEPTED, f"Speed: default ({self.fly_m_s(params):.1f} m/s flying)"
        self.horizontal_m_s = speed_m_s
        limit, name = _surface_limit(params, env) if env is not Environment.AIR else (
            params.nav.fly_speed_limit_m_s, "NAV_FLY_SPD_MAX")
        if speed_m_s > limit:
            return ACCEPTED, f"Speed {speed_m_s:.1f} m/s above {name}: {limit:.1f} m/s"
        return ACCEPTED, f"Speed: {speed_m_s:.1f} m/s"

    def _vertical(self, kind: SpeedType, speed_m_s: float, params: Params) -> str:
        what = "Climb" if kind is SpeedType.CLIMB_SPEED else "Descent"
        if speed_m_s in (0.0, DEFAULT):
            value, text = math.nan, f"{what} speed: default ({params.nav.climb_speed_m_s:.1f} m/s)"
        else:
            p = info("NAV_CLIMB_SPD")
            value = min(max(speed_m_s, p.min), p.max)
            text = (f"{what} speed: {value:.1f} m/s" if value == speed_m_s else
                    f"{what} speed {speed_m_s:.1f} m/s outside NAV_CLIMB_SPD's range: {value:.1f} m/s")
        if kind is SpeedType.CLIMB_SPEED:
            self.climb_m_s = value
        else:
            self.descent_m_s = value
        return text


def _surface_limit(params: Params, env: Environment) -> tuple[float, str]:
    lim = params.limits
    if env is Environment.WATER:
        return lim.sail_speed_max_m_s, "LIM_SAIL_SPD"
    return lim.drive_speed_max_m_s, "LIM_DRV_SPD"


def _speed_type(value: float) -> SpeedType | None:
    if not math.isfinite(value) or value != int(value) or not 0 <= value <= 3:
        return None
    return SpeedType(int(value))
