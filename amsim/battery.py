"""The paper's battery: 2 x LiPo 11.1 V 5200 mAh in parallel (Fig. 3), drained per
environment so a full pack lasts the paper's "Life Time": about 10 min flying, 20 min
driving, 20 min sailing.

Current is calibrated from those lives: 10.4 Ah / (10 min) = 62.4 A hovering,
10.4 Ah / (20 min) = 31.2 A driving or sailing at full effort, scaled by the load
(thrust over hover thrust in the air, speed over Table 4's 2 m/s speed limit on the
ground, total pump thrust over Table 4's 2 N surge force limit on water — what the sailing
controller asks at cruise, eq. 47) with an avionics base load of 0.3 A. Voltage follows a
3S LiPo discharge curve from 12.6 V (full) to 9.9 V (empty) under load.
"""

from __future__ import annotations

from amsim.actuators import Environment

CAPACITY_AH = 2 * 5.2
BASE_A = 0.3
_FULL_LOAD_A = {Environment.AIR: 62.4, Environment.GROUND: 31.2, Environment.WATER: 31.2}
_HOVER_N = 3.9 * 9.8
_LOAD_SCALE = {Environment.AIR: _HOVER_N, Environment.GROUND: 2.0, Environment.WATER: 2.0}
# 3S LiPo open-circuit voltage at remaining fraction 0, 0.1, ..., 1.0
_CURVE_V = (9.9, 10.8, 11.1, 11.25, 11.4, 11.5, 11.6, 11.75, 11.95, 12.2, 12.6)


class Battery:
    """Charge state; :meth:`drain` with the environment's load each update."""

    def __init__(self, capacity_ah: float = CAPACITY_AH) -> None:
        self.capacity_ah = capacity_ah
        self.used_ah = 0.0
        self.current_a = BASE_A

    @property
    def remaining_pct(self) -> float:
        return max(0.0, 100.0 * (1.0 - self.used_ah / self.capacity_ah))

    @property
    def voltage_v(self) -> float:
        f = self.remaining_pct / 100.0 * 10.0
        i = min(int(f), 9)
        return _CURVE_V[i] + (_CURVE_V[i + 1] - _CURVE_V[i]) * (f - i)

    def drain(self, env: Environment, load: float, dt_s: float) -> None:
        """Draw for ``dt_s`` seconds at ``load`` (N of thrust in the air, m/s on the
        ground, N of pump thrust on water)."""
        frac = abs(load) / _LOAD_SCALE[env]
        self.current_a = BASE_A + _FULL_LOAD_A[env] * frac
        self.used_ah = min(self.capacity_ah, self.used_ah + self.current_a * dt_s / 3600.0)
