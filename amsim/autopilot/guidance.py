"""Guidance: the targets of takeoff, land, RTL and go-to, and the setpoint the plant gets.

A mixin of :class:`amsim.autopilot.Autopilot`: everything here works in the estimator's
frame (``self.xe``); the one plant signal it reads is the surface below
(:meth:`amsim.plant.Plant.surface_d_est`, a range-finder's view).
"""

from __future__ import annotations

import math

import numpy as np

from amsim.actuators import Environment
from amsim.autopilot.types import LandedState
from amsim.physics import state as ix
from amsim.plant import Setpoint

# enum members read every control period, looked up once (a member read from its class
# costs ~0.1 us in Python 3.11, a module global ~0.01 us)
_AIR, _LANDING = Environment.AIR, LandedState.LANDING


class Guidance:
    """Targets and setpoints (mixed into :class:`amsim.autopilot.Autopilot`)."""

    #: home, origin and home in the local frame as last converted (:attr:`home_ned`)
    _home_ned_memo: tuple = (None, None, None)

    def _hold_here(self) -> None:
        xe = self.xe
        self._target = np.array([xe[ix.N], xe[ix.E], xe[ix.D], xe[ix.YAW]])

    def _begin_takeoff(self, alt_m: float) -> None:
        if not self.airborne:
            self.plant.lift_off()
            self.landed_state = LandedState.TAKEOFF
            self._land_detector.reset()
            self.say(f"Takeoff to {alt_m:.1f} m")
        xe = self.xe
        self._target = np.array([xe[ix.N], xe[ix.E], self._surface_d_est() - alt_m, xe[ix.YAW]])

    def _surface_d_est(self) -> float:
        """The surface below in the estimator's frame (NED down, m)."""
        return self.plant.surface_d_est(self.xe[ix.D])

    def _begin_land(self, n_m: float, e_m: float) -> None:
        self.landed_state = LandedState.LANDING
        self._target = np.array([n_m, e_m, self.xe[ix.D], self.xe[ix.YAW]])
        self.say("Landing")

    def _rtl_begin(self) -> None:
        hn, he, _ = self.home_ned
        xe = self.xe
        if not self.airborne and self._reachable_on_surface(hn, he):
            self._target = np.array([hn, he, xe[ix.D], xe[ix.YAW]])
            return
        if not self.airborne:
            self._begin_takeoff(self.params.nav.rtl_alt_m)
        alt_d = min(xe[ix.D], self._surface_d_est() - self.params.nav.rtl_alt_m)
        self._target = np.array([hn, he, alt_d, xe[ix.YAW]])

    def _reachable_on_surface(self, n_m: float, e_m: float) -> bool:
        """Whether (n, e) can be reached without flying: the straight way is all of one
        kind (on the map), or the robot crosses shorelines (NAV_SHORE = 1) as the amphibian
        it is."""
        if self.params.nav.shore_action >= 0.5:
            return True
        here, there = (float(self.xe[ix.N]), float(self.xe[ix.E])), (n_m, e_m)
        return (self.world.surface_at(*there)[0] is self.world.surface_at(*here)[0]
                and self.world.connected(here, there))

    def _home_dist_m(self) -> float:
        hn, he, _ = self.home_ned
        return math.hypot(self.xe[ix.N] - hn, self.xe[ix.E] - he)

    @property
    def home_ned(self) -> tuple[float, float, float]:
        """Home in the local frame (m) (kept while home and origin stay the same objects)."""
        memo = self._home_ned_memo
        if memo[0] is self.home and memo[1] is self.origin:
            return memo[2]
        ned = self.origin.ned_from_lla(self.home.lat_deg, self.home.lon_deg, self.home.alt_m)
        self._home_ned_memo = (self.home, self.origin, ned)
        return ned

    def _surface_goal(self) -> tuple[float, float]:
        """Where the rover or boat steers to. Once at its goal (within NAV_WP_RADIUS of the
        estimate) it parks: it aims at wherever it believes it is, so it does not chase the
        GPS error, until the estimate wanders NAV_LOIT_R away or the goal changes (like
        ArduPilot Rover's LOIT_RADIUS)."""
        nav, xe, target = self.params.nav, self.nav.estimate, self._target
        goal = (float(target[0]), float(target[1]))
        n_m, e_m = float(xe[ix.N]), float(xe[ix.E])
        dist = math.hypot(n_m - goal[0], e_m - goal[1])
        parked = self._parked_goal
        if parked is not None and (parked != goal or dist > nav.loiter_radius_m):
            parked = self._parked_goal = None
        if parked is None and dist < nav.wp_radius_m:
            parked = self._parked_goal = goal
        return (n_m, e_m) if parked is not None else goal

    def setpoint(self) -> Setpoint:
        """What the plant steers to over the next ticks: the target at the set speeds; a
        landing aims 1 m below the surface (contact stops it) at NAV_LAND_SPEED; on the
        surface the parked goal (:meth:`_surface_goal`), standing still when disarmed."""
        params, t = self.params, self._target
        if self.plant.env is _AIR:
            d = t[2]
            if self.landed_state is _LANDING:
                d, climb = self._surface_d_est() + 1.0, params.nav.land_speed_m_s
            else:
                climb = self.speeds.vertical_m_s(params, climbing=d < self.nav.estimate[ix.D])
            return Setpoint(t[0], t[1], d, t[3], self.speeds.fly_m_s(params), climb)
        vmax = self.speeds.surface_m_s() if self.armed else 0.0
        tn, te = self._surface_goal()
        return Setpoint(tn, te, 0.0, 0.0, vmax, math.inf, params.nav.shore_action >= 0.5)
