"""Following a mission (``amgcs fly``): its legs, and when it is over.

No I/O: both take the vehicle's :class:`~amgcs.telemetry.VehicleState` after each of its
messages, with the message's type. :class:`LegTracker` cuts the flight into legs
(:mod:`amsim.legs`, the leg vocabulary the Python API shares; a leg ends when the
environment changes) and measures each on the vehicle's clock
(``time_boot_ms``): duration, distance travelled (GLOBAL_POSITION_INT, the one geodesy of
:func:`amsim.geo.distance_m`) and energy used (BATTERY_STATUS). :class:`Flight` decides the
end: what the vehicle reports of its mission, never its wording.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from amgcs.telemetry import VehicleState
from amsim.geo import distance_m
from amsim.legs import Leg, LegLog, format_legs
from amsim.mavlink.dialect import mavlink
from amsim.mavlink.mission_items import MissionItem

__all__ = ["LEFT_AUTO_GRACE_S", "Flight", "Leg", "LegTracker", "format_legs"]

#: Another mode than AUTO for this long (vehicle seconds) ends a flight as interrupted.
LEFT_AUTO_GRACE_S = 3.0
_COMPLETE = "complete"  # VehicleState.mission_state of MISSION_STATE_COMPLETE


class LegTracker:
    """Cuts the flight into legs (:class:`amsim.legs.LegLog`) from the vehicle's states.

    Feed the state after every message of the vehicle with :meth:`feed`; it returns the leg
    that started with that message, if any (to print a progress line). A leg starts with
    the first HEARTBEAT and whenever the environment (HEARTBEAT MAV_TYPE) changes.

    Distance sums the steps between consecutive GLOBAL_POSITION_INT positions. Energy is
    the consumed charge (``current_consumed``, mAh) × voltage from BATTERY_STATUS when the
    vehicle reports consumption, otherwise voltage × current integrated over vehicle time.
    """

    def __init__(self) -> None:
        self._log = LegLog()
        self._pos: tuple[float, float] | None = None
        self._used_mah: float | None = None
        self._power_at: tuple[float, float] | None = None  # (time s, watts)
        self._mode = "-"

    @property
    def legs(self) -> list[Leg]:
        """The legs so far (the last one goes on)."""
        return self._log.legs

    @property
    def current(self) -> Leg | None:
        """The leg going on (None before the first heartbeat)."""
        return self._log.current

    def feed(self, state: VehicleState, kind: str) -> Leg | None:
        """Account for the message of type ``kind`` that made ``state``; return the leg it
        started, if it started one."""
        self._log.clock(state.time_s)
        if kind == "HEARTBEAT" and state.environment is not None:
            self._mode = state.mode or "-"
            if self.current is None or self.current.environment != state.environment:
                return self._log.start(state.environment, self._mode)
        if self.current is None:
            return None
        if kind == "GLOBAL_POSITION_INT" and state.lat_deg is not None:
            pos = (state.lat_deg, state.lon_deg)
            step = distance_m(*self._pos, *pos) if self._pos is not None else 0.0
            self._pos = pos
            self._log.add(distance_m=step)
        elif kind == "BATTERY_STATUS":
            self._battery(state)
        elif self._log.time_s is not None:
            self._log.add()
        return None

    def _battery(self, state: VehicleState) -> None:
        volts, now_s = state.battery_v, self._log.time_s
        if volts is None:
            return
        energy = 0.0
        if state.battery_used_mah is not None:
            used = state.battery_used_mah
            if self._used_mah is not None and used >= self._used_mah:
                energy = (used - self._used_mah) / 1000.0 * volts
            self._used_mah = used
        elif state.battery_a is not None and now_s is not None:
            watts = volts * state.battery_a
            if self._power_at is not None and now_s > self._power_at[0]:
                energy = 0.5 * (watts + self._power_at[1]) * (now_s - self._power_at[0]) / 3600
            self._power_at = (now_s, watts)
        self._log.add(energy_wh=energy)

    def begin(self, environment: str, mode: str, time_s: float | None) -> Leg:
        """Start the first leg from what is already known (e.g. at MISSION_START)."""
        self._log.clock(time_s)
        self._mode = mode
        return self._log.start(environment, mode)

    def finish(self) -> None:
        """End the leg going on at the last vehicle time seen."""
        self._log.finish()

    def totals(self) -> tuple[float, float, float]:
        """(duration s, distance m, energy Wh) over all legs."""
        return self._log.totals()


class Flight:
    """Follows a mission from MISSION_START to its end (states in, verdict out).

    The end is what the vehicle reports of its mission, not its wording: MISSION_CURRENT
    with ``mission_state`` COMPLETE, or MISSION_ITEM_REACHED of the last item (unless that
    is a DO_JUMP, reached on every lap). The vehicle's STATUSTEXTs are echoed; one starting
    with "failsafe", a disarm, another mode than AUTO for :data:`LEFT_AUTO_GRACE_S` or
    ``timeout_s`` of vehicle time end it as failed (:attr:`failure`).

    Parameters
    ----------
    state : VehicleState
        The vehicle at MISSION_START.
    timeout_s : float
        Vehicle seconds before giving up.
    echo : callable
        Gets each line to show (leg starts, the vehicle's texts).
    items : sequence of MissionItem
        The mission flown.
    """

    def __init__(self, state: VehicleState, timeout_s: float, echo: Callable[[str], None],
                 items: Sequence[MissionItem] = ()) -> None:
        self.timeout_s = timeout_s
        self.echo = echo
        self.last_seq = len(items) - 1 if items and items[-1].command != mavlink.MAV_CMD_DO_JUMP else None
        self.legs = LegTracker()
        self.start_s = state.time_s or 0.0
        self.completed = False
        self.failure: str | None = None
        self.seen_auto = False
        self.left_auto_at: float | None = None
        self.reached = -1
        self._announce(self.legs.begin(state.environment or "?", state.mode or "?", state.time_s))

    def _announce(self, leg: Leg) -> None:
        self.echo(f"leg {leg.number}: {leg.environment} ({leg.mode}) from {leg.start_s - self.start_s:.1f} s")

    def feed(self, state: VehicleState, kind: str) -> bool:
        """The vehicle's state after one of its messages (of type ``kind``); True when the
        flight is over (:attr:`completed`, or :attr:`failure` says why not)."""
        leg = self.legs.feed(state, kind)
        if leg is not None:
            self._announce(leg)
        now_s = state.time_s or self.start_s
        if kind == "STATUSTEXT":
            self._text(state.texts[-1].text, now_s)
        elif kind == "MISSION_CURRENT" and state.mission_state == _COMPLETE:
            self.completed = True
        elif kind == "MISSION_ITEM_REACHED" and state.mission_reached is not None \
                and state.mission_reached > self.reached:
            self.reached = state.mission_reached
            self.completed = self.completed or self.reached == self.last_seq
        elif kind == "HEARTBEAT":
            self._heartbeat(state, now_s)
        if self.completed:
            return True
        if self.left_auto_at is not None and now_s - self.left_auto_at > LEFT_AUTO_GRACE_S:
            at = self.left_auto_at - self.start_s
            self.failure = f"mission interrupted at {at:.1f} s: mode {state.mode}"
        if now_s - self.start_s > self.timeout_s:
            self.failure = f"mission not complete after {self.timeout_s:g} s of vehicle time"
        return self.failure is not None

    def _text(self, text: str, now_s: float) -> None:
        self.echo(f"  {now_s - self.start_s:.1f} s: {text}")
        if text.lower().startswith("failsafe"):
            self.failure = f"failsafe at {now_s - self.start_s:.1f} s: {text}"

    def _heartbeat(self, state: VehicleState, now_s: float) -> None:
        if state.armed is False:
            at = now_s - self.start_s
            self.failure = f"the vehicle disarmed at {at:.1f} s before the mission completed"
        elif state.mode == "AUTO":
            self.seen_auto, self.left_auto_at = True, None
        elif self.seen_auto and self.left_auto_at is None:
            self.left_auto_at = now_s
