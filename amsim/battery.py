"""The paper's battery: 2 x LiPo 11.1 V 5200 mAh in parallel (Fig. 3), drained per
environment so a full pack lasts the paper's "Life Time": about 10 min flying, 20 min
driving, 20 min sailing.

Current is calibrated from those lives: 10.4 Ah / (10 min) = 62.4 A hovering,
10.4 Ah / (20 min) = 31.2 A driving or sailing at full effort, with an avionics base load
of 0.3 A. The lives describe the paper's robot, so the calibration points are the defaults
of :mod:`amsim.params` (the robot of Table 2); what the robot draws now follows its live
parameters and what it does:

* in the air the rotors' shaft power ``P = sum d |Omega_i|^3`` (drag torque ``d Omega^2``
  of eq. 13 times the speed) over the paper's robot's hover power ``4 d Omega_h^3``,
  ``Omega_h = sqrt(m g / 4 b)``. Hover power grows as ``(m g)^1.5 / sqrt(b)`` (momentum
  theory), so a heavier robot drains faster: 4.5 kg instead of 3.9 kg draws 77 A.
* on the ground rolling resistance ``C_rr m g`` times the speed, over the paper's robot at
  Table 4's 2 m/s speed limit;
* on water the total pump thrust over Table 4's 2 N surge force limit (what the sailing
  controller asks at cruise, eq. 47).

Voltage follows a 3S LiPo discharge curve from 12.6 V (full) to 9.9 V (empty) under load.
"""

from __future__ import annotations

import math

import numpy as np

from amsim.actuators import Environment
from amsim.params import AirframeParams, Params

CAPACITY_AH = 2 * 5.2
BASE_A = 0.3
_FULL_LOAD_A = {Environment.AIR: 62.4, Environment.GROUND: 31.2, Environment.WATER: 31.2}
# 3S LiPo open-circuit voltage at remaining fraction 0, 0.1, ..., 1.0
_CURVE_V = (9.9, 10.8, 11.1, 11.25, 11.4, 11.5, 11.6, 11.75, 11.95, 12.2, 12.6)
#: The robot the paper's life times were measured on: Table 2 and Table 4 as amsim.params
#: declares them (the calibration points; never the live parameters).
PAPER_ROBOT = Params()


def hover_power_W(air: AirframeParams) -> float:
    """Shaft power of the four rotors holding ``F_T = m g`` (W): ``4 d Omega_h^3``."""
    omega_h = math.sqrt(air.mass_kg * air.g_m_s2 / (4.0 * air.b_N_s2))
    return 4.0 * air.d_N_m_s2 * omega_h ** 3


def rotor_power_W(rotor_speeds_rad_s: np.ndarray, air: AirframeParams) -> float:
    """Shaft power of rotors spinning at ``rotor_speeds_rad_s`` (W): ``sum d |Omega|^3``."""
    w = np.abs(rotor_speeds_rad_s)
    return air.d_N_m_s2 * float(w @ (w * w))


_PAPER_HOVER_W = hover_power_W(PAPER_ROBOT.air)


def air_effort(rotor_speeds_rad_s: np.ndarray, params: Params) -> float:
    """Flying load as a fraction of the paper's robot hovering (1.0 draws 62.4 A)."""
    return rotor_power_W(rotor_speeds_rad_s, params.air) / _PAPER_HOVER_W


def ground_effort(speed_m_s: float, params: Params) -> float:
    """Driving load as a fraction of the paper's robot at Table 4's speed limit: rolling
    resistance ``C_rr m g v`` (the coefficient cancels)."""
    ref = PAPER_ROBOT
    return (abs(speed_m_s) * params.air.mass_kg * params.air.g_m_s2
            / (ref.limits.drive_speed_max_m_s * ref.air.mass_kg * ref.air.g_m_s2))


def water_effort(pump_thrust_N: float) -> float:
    """Sailing load as a fraction of Table 4's surge force limit (the cruise force)."""
    return abs(pump_thrust_N) / PAPER_ROBOT.limits.sail_force_max_N


class Battery:
    """Charge state; :meth:`drain` with the environment's effort each update."""

    def __init__(self, capacity_ah: float = CAPACITY_AH) -> None:
        self.capacity_ah = capacity_ah
        self.used_ah = 0.0
        self.current_a = BASE_A

    @property
    def remaining_pct(self) -> float:
        return max(0.0, 100.0 * (1.0 - self.used_ah / self.capacity_ah))

    @property
    def current_cA(self) -> int:
        """The current in cA as SYS_STATUS and BATTERY_STATUS carry it (an int16: a robot
        given absurd parameters reads 327.67 A, the most the field holds)."""
        return min(round(self.current_a * 100.0), 32767)

    @property
    def voltage_v(self) -> float:
        f = self.remaining_pct / 100.0 * 10.0
        i = min(int(f), 9)
        return _CURVE_V[i] + (_CURVE_V[i + 1] - _CURVE_V[i]) * (f - i)

    def drain(self, env: Environment, effort: float, dt_s: float) -> None:
        """Draw for ``dt_s`` seconds at ``effort`` (a fraction of the environment's full
        load: :func:`air_effort`, :func:`ground_effort`, :func:`water_effort`)."""
        self.current_a = BASE_A + _FULL_LOAD_A[env] * abs(effort)
        self.used_ah = min(self.capacity_ah, self.used_ah + self.current_a * dt_s / 3600.0)
