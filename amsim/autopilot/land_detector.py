"""When a flying robot is down, whatever brought it there (docs/environments.md).

A LAND (the mode, a mission item, the end of a return by air) touches down at the first
contact with the surface; so does a robot disarmed in the air, which falls. Anything else
that leaves an armed robot resting on the surface — too heavy to lift (``AIR_MASS`` raised
in flight), pushed down by its controller — is found the way ArduPilot Copter's and PX4's
land detectors find it: in contact and not climbing for ``NAV_LAND_DET`` seconds of sim
time (``LAND_DETECTOR_TRIGGER_SEC`` and ``LNDMC_TRIG_TIME`` are both 1 s). No I/O: the
vehicle feeds it each update and reports what it says.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

from amsim.params import Params

#: Faster than this upwards (m/s) the robot is lifting off, not resting (PX4 LNDMC_Z_VEL_MAX).
CLIMB_MAX_M_S = 0.25


class Touchdown(Enum):
    """Why a flying robot is now on the surface."""

    LANDING = "landing"  # a LAND reached the surface
    FALL = "fall"  # disarmed in the air: the rotors stopped
    DETECTED = "detected"  # armed, not landing, resting on the surface NAV_LAND_DET s


@dataclass
class LandDetector:
    """Resting on the surface (in contact, not climbing) for a while, on sim time."""

    since_s: float | None = None  # when the current rest began (None: not resting)

    def reset(self) -> None:
        self.since_s = None

    def update(self, time_s: float, in_contact: bool, climb_m_s: float, trigger_s: float) -> bool:
        """Whether the robot has now rested ``trigger_s`` seconds (``climb_m_s`` up > 0)."""
        if not in_contact or climb_m_s > CLIMB_MAX_M_S:
            self.since_s = None
            return False
        if self.since_s is None:
            self.since_s = time_s
        return time_s - self.since_s >= trigger_s - 1e-9


def max_thrust_N(params: Params) -> float:
    """The most thrust the rotors give (eq. 13 at ``AIR_OMEGA_MAX``) within ``LIM_THR_MAX``."""
    a = params.air
    return min(4.0 * a.b_N_s2 * a.rotor_speed_max_rad_s ** 2, params.limits.thrust_max_N)


def lift_shortfall(params: Params) -> str:
    """Why the robot cannot lift itself ('' when it can)."""
    weight_N = params.air.mass_kg * params.air.g_m_s2
    top_N = max_thrust_N(params)
    if top_N > weight_N:
        return ""
    return f"weight {weight_N:.1f} N > max thrust {top_N:.1f} N"


def touchdown_text(cause: Touchdown, where: str, speed_m_s: float, energy_J: float, hard: bool,
                   now: str) -> str:
    """The STATUSTEXT of a touchdown: a landing says ``Touchdown``/``Hard touchdown``;
    an unplanned one says ``Fell:`` when it was hard, else ``Landed:``."""
    what = f"touchdown on {where} at {speed_m_s:.2f} m/s (impact {energy_J:.2f} J), now {now}"
    if cause is Touchdown.LANDING:
        return "Hard " + what if hard else "T" + what[1:]
    return ("Fell: hard " if hard else "Landed: ") + what
