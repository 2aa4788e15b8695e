"""Injected failures (DESIGN §9, docs/failures.md): what is broken, and how it corrupts the
plant's actuators and the sensors' samples.

One :class:`Failures` per vehicle, shared by the plant (rotor faults enter the compiled
flying loop: the rotor model turns as the broken motor does), the navigation (sensor
samples off, stuck, garbage or wrong) and the autopilot (its reactions). Units and types
are MAVLink's FAILURE_UNIT and FAILURE_TYPE numbers; ``SYSTEM_MOTOR`` instances 1..8 are
Table 1's actuators A..H, 0 all of them. No I/O.
"""

from __future__ import annotations

import math
from enum import IntEnum

import numpy as np


class Unit(IntEnum):
    """MAVLink FAILURE_UNIT values the vehicle simulates."""

    GYRO = 0
    ACCEL = 1
    MAG = 2
    BARO = 3
    GPS = 4
    BATTERY = 100
    MOTOR = 101
    LINK = 105  # FAILURE_UNIT_SYSTEM_MAVLINK_SIGNAL


class Kind(IntEnum):
    """MAVLink FAILURE_TYPE values."""

    OK = 0
    OFF = 1
    STUCK = 2
    GARBAGE = 3
    WRONG = 4
    SLOW = 5
    DELAYED = 6
    INTERMITTENT = 7


SENSOR_UNITS = (Unit.GYRO, Unit.ACCEL, Unit.MAG, Unit.BARO, Unit.GPS)
_SENSOR_KINDS = frozenset({Kind.OFF, Kind.STUCK, Kind.GARBAGE, Kind.WRONG})
SUPPORTED: dict[Unit, frozenset[Kind]] = {
    **{u: _SENSOR_KINDS for u in SENSOR_UNITS},
    Unit.MOTOR: frozenset({Kind.OFF, Kind.STUCK, Kind.SLOW}),
    Unit.BATTERY: frozenset({Kind.OFF, Kind.WRONG}),  # both: a sudden drop of charge
    Unit.LINK: frozenset({Kind.OFF}),
}
"""Per unit, the failure types it simulates (FAILURE_TYPE_OK clears any of them)."""

ACTUATOR_NAMES = "ABCDEFGH"  # Table 1: rotors A-D, wheels E-F, pumps G-H
N_ROTORS = 4
INSTANCES = {Unit.MOTOR: 8}  # other units have one instance (1; 0 = all)
SENSOR_NAMES = {Unit.GYRO: "gyro", Unit.ACCEL: "accelerometer", Unit.MAG: "compass",
                Unit.BARO: "barometer", Unit.GPS: "GPS", Unit.BATTERY: "battery",
                Unit.LINK: "MAVLink signal"}

# what a "wrong" sensor adds (gyro rad/s, accel m/s^2, baro hPa: about +17 m, GPS m north)
_WRONG_OFFSET = {Unit.GYRO: np.array([0.2, 0.0, 0.0]), Unit.ACCEL: np.array([3.0, 0.0, 0.0]),
                 Unit.BARO: np.array([-2.0]), Unit.GPS: np.array([100.0, 0.0, 0.0])}
# the span of a "garbage" reading, per unit (uniform in +-span)
_GARBAGE_SPAN = {Unit.GYRO: 10.0, Unit.ACCEL: 150.0, Unit.MAG: 4.0, Unit.BARO: 200.0,
                 Unit.GPS: 1e4}


def unit_of(value: float) -> Unit | None:
    """The :class:`Unit` of a FAILURE_UNIT number (None: not simulated)."""
    try:
        return Unit(int(value)) if math.isfinite(value) else None
    except ValueError:
        return None


def kind_of(value: float) -> Kind | None:
    """The :class:`Kind` of a FAILURE_TYPE number (None: not a FAILURE_TYPE)."""
    try:
        return Kind(int(value)) if math.isfinite(value) else None
    except ValueError:
        return None


def describe(unit: Unit, instance: int) -> str:
    """The failed part in words: "rotor A", "wheel E", "pump G", "GPS"."""
    if unit is Unit.MOTOR:
        if instance == 0:
            return "every motor"
        part = "rotor" if instance <= 4 else "wheel" if instance <= 6 else "pump"
        return f"{part} {ACTUATOR_NAMES[instance - 1]}"
    return SENSOR_NAMES[unit]


class Failures:
    """The failures in force on one vehicle.

    Parameters
    ----------
    seed : int
        Seeds the garbage readings (a stream of its own: the sensors' noise is unchanged).

    Attributes
    ----------
    active : dict[tuple[Unit, int], Kind]
        (unit, instance) → its failure; instance 1.. (motors 1..8 = A..H).
    new : list[tuple[Unit, int, Kind]]
        Injections (and clears) the autopilot has not reacted to yet.
    link_off_until_s : float
        Sim time the MAVLink signal comes back (a LINK failure).
    """

    def __init__(self, seed: int = 0) -> None:
        self.active: dict[tuple[Unit, int], Kind] = {}
        self.new: list[tuple[Unit, int, Kind]] = []
        self.link_off_until_s = -math.inf
        self.motor_slow = 0.9
        self._rotor_fault = np.array([1.0] * N_ROTORS + [-1.0] * N_ROTORS)
        self._pair_fault = (np.array([1.0, 1.0, -1.0, -1.0]), np.array([1.0, 1.0, -1.0, -1.0]))
        self._held: dict[tuple[Unit, int], np.ndarray] = {}
        self._rng = np.random.default_rng([int(seed), 0xFA11])

    # ------------------------------------------------------------------ state
    def set(self, unit: Unit, kind: Kind, instance: int, commands: np.ndarray) -> None:
        """Put ``kind`` on ``unit`` (instance 0: every instance); OK clears. ``commands`` (8):
        what a stuck actuator A-H keeps (rotor speeds rad/s, wheel speeds, pump thrusts N)."""
        count = INSTANCES.get(unit, 1)
        for i in range(1, count + 1) if instance == 0 else (instance,):
            if kind is Kind.OK:
                self.active.pop((unit, i), None)
            else:
                self.active[(unit, i)] = kind
        self._held = {k: v for k, v in self._held.items() if k[0] is not unit or kind is not Kind.OK}
        self.new.append((unit, instance, kind))
        self._rebuild(np.asarray(commands, dtype=float))

    def kind(self, unit: Unit, instance: int = 1) -> Kind:
        """The failure of ``unit``'s ``instance`` (OK: none)."""
        return self.active.get((unit, instance), Kind.OK)

    def failed(self, unit: Unit) -> bool:
        """Any instance of ``unit`` has a failure."""
        return any(u is unit for u, _ in self.active)

    def active_sensors(self) -> list[Unit]:
        """The sensors with a failure."""
        return [u for u, _ in self.active if u in SENSOR_UNITS]

    @property
    def rotors_lost(self) -> bool:
        """A rotor is off or stuck: a quadrotor cannot hold its attitude."""
        return any(u is Unit.MOTOR and i <= N_ROTORS and k in (Kind.OFF, Kind.STUCK)
                   for (u, i), k in self.active.items())

    def _rebuild(self, commands: np.ndarray) -> None:
        """The compiled loops' fault arrays (scales, stuck commands) from :attr:`active`."""
        old = np.concatenate((self._rotor_fault[N_ROTORS:], self._pair_fault[0][2:],
                              self._pair_fault[1][2:]))
        scale, hold = np.ones(8), -np.ones(8)
        for j in range(8):
            kind = self.kind(Unit.MOTOR, j + 1)
            if kind is Kind.OFF:
                scale[j] = 0.0
            elif kind is Kind.SLOW:
                scale[j] = self.motor_slow
            elif kind is Kind.STUCK:
                hold[j] = old[j] if old[j] >= 0.0 else max(0.0, float(commands[j]))
        self._rotor_fault = np.concatenate((scale[0:4], hold[0:4]))
        self._pair_fault = (np.concatenate((scale[4:6], hold[4:6])),
                            np.concatenate((scale[6:8], hold[6:8])))

    def pair_fault(self, which: int) -> np.ndarray:
        """The wheels' (0) or the pumps' (1) ``wheel_fault``/``pump_fault`` (4)."""
        return self._pair_fault[which]

    def rotor_fault(self) -> np.ndarray:
        """The compiled flying loop's ``rotor_fault`` (8): speed scales A-D, stuck speeds."""
        return self._rotor_fault

    # ---------------------------------------------------------------- sensors
    def corrupt(self, unit: Unit, value: np.ndarray, slot: int = 0) -> np.ndarray | None:
        """A sensor's reading as the failed sensor gives it: None when off, the first
        faulty reading when stuck, noise when garbage, offset (compass: turned 90°) when
        wrong; ``value`` itself when healthy. ``slot`` separates readings held apart."""
        kind = self.active.get((unit, 1), Kind.OK)
        if kind is Kind.OK:
            return value
        if kind is Kind.OFF:
            return None
        if kind is Kind.STUCK:
            return self._held.setdefault((unit, slot), np.array(value, dtype=float)).copy()
        if kind is Kind.GARBAGE:  # noise around the reading (a pressure stays positive)
            span = _GARBAGE_SPAN[unit]
            return value + self._rng.uniform(-1.0, 1.0, np.shape(value)) * span
        if unit is Unit.MAG:
            return np.array([value[1], -value[0], value[2]])
        return value + _WRONG_OFFSET[unit]
