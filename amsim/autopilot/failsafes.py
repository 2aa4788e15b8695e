"""Failsafes (DESIGN §6, docs/environments.md): the battery's low and critical levels and the
geofence with its altitude ceiling and the world's no-fly areas (in the air only), each
announced once and acted on by its action.

A mixin of :class:`amsim.autopilot.Autopilot`; the fence is tested on the estimate, the
battery read from its monitor (the plant's pack, as a power module reports it).
"""

from __future__ import annotations

import math

from amsim.actuators import Environment
from amsim.autopilot.types import Severity
from amsim.geofence import Geofence
from amsim.mavlink.mission_items import MissionItem
from amsim.mavlink.modes import Mode
from amsim.physics import state as ix

# enum members read every control period, looked up once (a member read from its class
# costs ~0.1 us in Python 3.11, a module global ~0.01 us)
_AIR = Environment.AIR


class Failsafes:
    """Battery and fence failsafes (mixed into :class:`amsim.autopilot.Autopilot`)."""

    def failsafe_action(self, action: int) -> None:
        """Run a failsafe action: 1 HOLD, 2 RTL, 3 LAND (0 does nothing)."""
        if action == 1:
            self.set_mode(Mode.HOLD)
        elif action == 2:
            self.return_to_launch()
        elif action == 3:
            if self.airborne:
                self.land()
            else:
                self.set_mode(Mode.HOLD)

    def set_fence(self, items: tuple[MissionItem, ...]) -> None:
        """Replace the geofence with a (validated, complete) FENCE mission."""
        self.fence = Geofence.from_items(items, self.origin)

    @property
    def failsafe_active(self) -> bool:
        """A battery or fence failsafe is in force (HEARTBEAT reports MAV_STATE_CRITICAL)."""
        return self._battery_level > 0 or bool(self.fence_breach)

    def _fence_failsafe(self) -> None:
        if not self.armed and not self.fence_breach:
            return  # disarmed, nothing to clear: no reason either way
        fs = self.params.failsafe
        reason = ""
        if self.armed:
            xe = self.nav.estimate
            fenced = fs.fence_enable >= 0.5
            if fenced and self.fence.shapes:  # no shapes: no horizontal fence ('' always)
                reason = self.fence.breach(float(xe[ix.N]), float(xe[ix.E]))
            if fenced and not reason:
                ceiling_m = self.params.limits.altitude_max_m + fs.fence_alt_margin_m
                if self.home_ned[2] - xe[ix.D] > ceiling_m:
                    reason = f"above the {ceiling_m:g} m ceiling"
            # the world's no-fly areas hold whatever FENCE_ENABLE says (in the air only)
            if not reason and self.world.no_fly and self.plant.env is _AIR:
                reason = self._no_fly_breach(float(xe[ix.N]), float(xe[ix.E]))
        if reason and not self.fence_breach:
            self.fence_breach = reason
            self.say(f"Failsafe: geofence breach: {reason}", Severity.CRITICAL)
            if self.mode not in (Mode.RTL, Mode.LAND):
                self.failsafe_action(int(fs.fence_action))
        elif not reason and self.fence_breach:
            self.fence_breach = ""
            self.say("Geofence breach cleared", Severity.NOTICE)

    def _no_fly_breach(self, n_m: float, e_m: float) -> str:
        """The world's no-fly areas bar flight only: driving or sailing through is allowed."""
        if not self.airborne or not self.world.no_fly:
            return ""
        area = self.world.in_no_fly(n_m, e_m)
        return "" if area is None else f"in the no-fly area {area.name}"

    def _battery_failsafe(self) -> None:
        fs, pct = self.params.failsafe, self.plant.battery.remaining_pct
        level = 2 if pct <= fs.batt_crit_pct else 1 if pct <= fs.batt_low_pct else 0
        if level > self._battery_level:
            self._battery_level = level
            name, action = (("critical", fs.batt_crit_action) if level == 2
                            else ("low", fs.batt_low_action))
            self.say(f"Failsafe: battery {name} {pct:.0f}%", Severity.CRITICAL)
            if self.armed:
                self.failsafe_action(int(action))

    def _auto_disarm(self) -> None:
        """Disarm NAV_DISARM_DLY s after a landing (or the end of the mission that landed)
        if the robot stood still since, within NAV_WP_RADIUS of where it touched down."""
        delay_s, landed = self.params.nav.disarm_delay_s, self._landed_at
        if landed is None or delay_s <= 0.0 or not self.armed or self.airborne:
            return
        t_s, n_m, e_m = landed
        xe = self.xe
        if math.hypot(xe[ix.N] - n_m, xe[ix.E] - e_m) > self.params.nav.wp_radius_m:
            self._landed_at = None  # it moves on: no longer a landed vehicle waiting
            return
        if self.mode is Mode.AUTO:  # the mission goes on: count from its end
            self._landed_at = (self.time_s, n_m, e_m)
            return
        if self.time_s - t_s >= delay_s:
            self._landed_at = None
            self.armed = False
            self.say(f"Disarmed: landed and still for {delay_s:g} s (NAV_DISARM_DLY)")
