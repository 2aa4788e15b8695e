"""A flight cut into legs: one stretch per environment, with its duration, distance and energy.

The one leg vocabulary of vehicle and ground station. :class:`LegLog` keeps the legs: it is
told the time (:meth:`LegLog.clock`), when a leg starts (:meth:`LegLog.start`, on a change
of environment) and what was travelled and used since the last call (:meth:`LegLog.add`).
Who feeds it decides where the numbers come from: ``amgcs fly`` from the vehicle's messages
(``amgcs.flight.LegTracker``: HEARTBEAT, GLOBAL_POSITION_INT, BATTERY_STATUS), the Python API
from the truth (``amsim.api``: the simulated position and battery). No I/O.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

__all__ = ["Leg", "LegLog", "format_legs"]


@dataclass(frozen=True)
class Leg:
    """One leg of a flight: a stretch in one environment.

    Attributes
    ----------
    number : int
        Counted from 1.
    environment : str
        ``"air"``, ``"ground"`` or ``"water"`` (``amsim.mavlink.modes``'s names).
    mode : str
        The mode when the leg started (e.g. ``"AUTO"``).
    start_s, end_s : float
        Vehicle seconds; ``end_s`` is None while the leg goes on and nothing was added yet.
    distance_m : float
        Horizontal distance travelled (m).
    energy_wh : float
        Battery energy used (Wh).
    """

    number: int
    environment: str
    mode: str
    start_s: float
    end_s: float | None = None
    distance_m: float = 0.0
    energy_wh: float = 0.0

    @property
    def duration_s(self) -> float:
        """Length of the leg (up to its last update while it goes on)."""
        return 0.0 if self.end_s is None else self.end_s - self.start_s

    def to_dict(self) -> dict[str, Any]:
        """Plain data (``amgcs fly --json``)."""
        return {
            "leg": self.number,
            "environment": self.environment,
            "mode": self.mode,
            "start_s": self.start_s,
            "end_s": self.end_s,
            "duration_s": self.duration_s,
            "distance_m": self.distance_m,
            "energy_wh": self.energy_wh,
        }


class LegLog:
    """The legs of one flight, kept up to date by its feeder.

    A leg started before any time is known starts at the first time told
    (:meth:`clock`); each :meth:`add` moves the current leg's end to the last time told.
    """

    def __init__(self) -> None:
        self.legs: list[Leg] = []
        self.time_s: float | None = None  # the last vehicle time told
        self._start_unknown = False

    @property
    def current(self) -> Leg | None:
        """The leg going on (None before the first)."""
        return self.legs[-1] if self.legs else None

    def clock(self, time_s: float | None) -> None:
        """The vehicle's time now (None: not known; ignored)."""
        if time_s is None or time_s == self.time_s:
            return
        self.time_s = time_s
        if self._start_unknown and self.legs:
            self._start_unknown = False
            self.legs[-1] = dataclasses.replace(self.legs[-1], start_s=time_s, end_s=time_s)

    def start(self, environment: str, mode: str) -> Leg:
        """End the leg going on now and start one in ``environment``; returns it."""
        start = self.time_s if self.time_s is not None else 0.0
        self._start_unknown = self.time_s is None
        if self.legs:
            self.legs[-1] = dataclasses.replace(self.legs[-1], end_s=start)
        leg = Leg(len(self.legs) + 1, environment, mode, start, start)
        self.legs.append(leg)
        return leg

    def add(self, distance_m: float = 0.0, energy_wh: float = 0.0) -> None:
        """Add to the current leg what was travelled and used since the last call, and end it
        (so far) at the last time told. Nothing happens before the first leg."""
        if not self.legs:
            return
        leg = self.legs[-1]
        # Leg(...) itself, not dataclasses.replace: called every control period by the API
        self.legs[-1] = Leg(leg.number, leg.environment, leg.mode, leg.start_s,
                            self.time_s if self.time_s is not None else leg.end_s,
                            leg.distance_m + distance_m, leg.energy_wh + energy_wh)

    def finish(self) -> None:
        """End the leg going on at the last time told."""
        if self.legs and self.time_s is not None:
            self.legs[-1] = dataclasses.replace(self.legs[-1], end_s=self.time_s)

    def totals(self) -> tuple[float, float, float]:
        """(duration s, distance m, energy Wh) over all legs."""
        return (
            sum(leg.duration_s for leg in self.legs),
            sum(leg.distance_m for leg in self.legs),
            sum(leg.energy_wh for leg in self.legs),
        )


def format_legs(legs: Iterable[Leg]) -> list[str]:
    """The summary table: leg, environment, duration, distance, energy, and a total."""
    legs = list(legs)
    lines = [f"{'leg':>3}  {'environment':<11}  {'duration s':>10}  {'distance m':>10}  {'energy Wh':>9}"]
    for leg in legs:
        lines.append(
            f"{leg.number:>3}  {leg.environment:<11}  {leg.duration_s:>10.1f}  "
            f"{leg.distance_m:>10.1f}  {leg.energy_wh:>9.3f}"
        )
    dur = sum(leg.duration_s for leg in legs)
    dist = sum(leg.distance_m for leg in legs)
    energy = sum(leg.energy_wh for leg in legs)
    lines.append(f"{'all':>3}  {'':<11}  {dur:>10.1f}  {dist:>10.1f}  {energy:>9.3f}")
    return lines
