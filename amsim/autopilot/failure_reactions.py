"""What the autopilot does when a part fails (docs/failures.md), on what it can know: the
injected failure is reported to it as a real autopilot's checks would report it.

A wheel or pump off or stuck in its environment: it cannot steer, so it stops (HOLD; a stuck
one keeps pushing: the plant shows it). A dead or stuck rotor in the air: a quadrotor
cannot hold its attitude (the plant shows it), said as an EMERGENCY. A slow rotor in the
air: land. GPS lost in the air: hold the altitude on the barometer and land; on the
surface: stop (HOLD). The gyro or the accelerometer in the air: land (there is no spare
IMU: it may not make it). Another sensor failed: said, and its SYS_STATUS health bit
cleared (the estimator drops it). A battery failure: the charge drops and the battery
failsafes act.
"""

from __future__ import annotations

from amsim.actuators import Environment
from amsim.autopilot.types import Severity
from amsim.failures import Kind, Unit, describe

_FAILSAFE_HOLD, _FAILSAFE_LAND = 1, 3


class FailureReactions:
    """Reactions to injected failures (mixed into :class:`amsim.autopilot.Autopilot`)."""

    def _failure_reactions(self) -> None:
        f = self.plant.failures
        while f.new:
            unit, instance, kind = f.new.pop(0)
            self._react(unit, instance, kind)

    def _react(self, unit: Unit, instance: int, kind: Kind) -> None:
        part = describe(unit, instance)
        if kind is Kind.OK:
            self.say(f"Failure: {part} cleared", Severity.NOTICE)
            return
        what = f"Failure: {part} failed ({kind.name.lower()})"  # the prefix the view marks
        flying = self.armed and self.airborne
        rotor = unit is Unit.MOTOR and instance <= 4
        if rotor and kind is Kind.SLOW and flying:
            self.say(f"{what}: partial thrust loss, landing", Severity.CRITICAL)
            self.failsafe_action(_FAILSAFE_LAND)
        elif rotor and flying:
            self.say(f"{what}: cannot hold attitude", Severity.EMERGENCY)
        elif unit is Unit.GPS and flying:
            self.say(f"{what}: holding altitude, landing", Severity.CRITICAL)
            self.failsafe_action(_FAILSAFE_LAND)
        elif unit is Unit.GPS and self.armed:
            self.say(f"{what}: stopping", Severity.CRITICAL)
            self.failsafe_action(_FAILSAFE_HOLD)
        elif unit in (Unit.GYRO, Unit.ACCEL) and flying:
            self.say(f"{what}: no spare IMU, landing", Severity.CRITICAL)
            self.failsafe_action(_FAILSAFE_LAND)
        elif unit is Unit.MOTOR and instance > 4:
            self._react_surface_motor(what, kind, instance)
        elif unit is Unit.BATTERY:
            self.say(f"{what}: charge {self.battery.remaining_pct:.0f}%", Severity.CRITICAL)
        else:
            self.say(what, Severity.WARNING if unit is not Unit.MOTOR else Severity.CRITICAL)

    def _react_surface_motor(self, what: str, kind: Kind, instance: int) -> None:
        """A wheel (5, 6) or pump (7, 8): in its environment, off or stuck, it cannot steer."""
        env = Environment.GROUND if instance <= 6 else Environment.WATER
        if self.armed and self.env is env and kind in (Kind.OFF, Kind.STUCK):
            self.say(f"{what}: cannot steer, stopping", Severity.CRITICAL)
            self.failsafe_action(_FAILSAFE_HOLD)
        else:
            self.say(what, Severity.WARNING)

    @property
    def failure_emergency(self) -> bool:
        """A rotor is lost in the air (HEARTBEAT reports MAV_STATE_EMERGENCY)."""
        return self.armed and self.airborne and self.plant.failures.rotors_lost

    @property
    def failure_critical(self) -> bool:
        """A failure the vehicle reacts to is in force (HEARTBEAT: MAV_STATE_CRITICAL)."""
        f = self.plant.failures
        return self.armed and any(u is not Unit.LINK for u, _ in f.active)
