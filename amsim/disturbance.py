"""Disturbances added to a world for a while: an extra wind (a gust) or an extra force on the
hull (a push), each from a start time for a duration of sim time.

A :class:`Disturbances` value is immutable and a pure function of sim time, like the world's
own wind and waves, so a run with the same disturbances is the same run. The world adds it
where the robot meets its surroundings (``amsim.world.World``): the gusts to
:meth:`~amsim.world.World.wind_ned` (the air the quadrotor flies in, eq. 5, and the wind drag
on the hull, eq. 33), the pushes to :meth:`~amsim.world.World.water_disturbance` (the force
on the hull, eq. 33). The driving model is kinematic (eq. 15-18): neither moves a rover.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Disturbances", "Gust", "Push"]

#: Sim times closer than this are the same time: sim time is a sum of 2.5 ms steps, so after
#: a while it is off by ~1e-11 s from the round number a person wrote.
TIME_TOLERANCE_S = 1e-6


def _check_window(start_s: float, duration_s: float) -> None:
    if not (math.isfinite(start_s) and math.isfinite(duration_s)) or duration_s <= 0.0:
        raise ValueError(f"a disturbance needs a finite start and a positive duration, "
                         f"got start {start_s} s, duration {duration_s} s")


def _within(time_s: float, start_s: float, duration_s: float) -> bool:
    """``start_s <= time_s < start_s + duration_s``, to :data:`TIME_TOLERANCE_S`."""
    return start_s - TIME_TOLERANCE_S <= time_s < start_s + duration_s - TIME_TOLERANCE_S


def _check_vector(values: tuple[float, ...], what: str) -> None:
    if not all(math.isfinite(v) for v in values):
        raise ValueError(f"{what} must be finite, got {values}")


@dataclass(frozen=True)
class Gust:
    """An extra wind ``wind_ned_m_s`` (the air's velocity, m/s, NED) during
    ``start_s <= t < start_s + duration_s`` (sim seconds, to :data:`TIME_TOLERANCE_S`)."""

    wind_ned_m_s: tuple[float, float, float]
    start_s: float
    duration_s: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "wind_ned_m_s", tuple(float(v) for v in self.wind_ned_m_s))
        if len(self.wind_ned_m_s) != 3:
            raise ValueError(f"a gust's wind is (north, east, down) m/s, got {self.wind_ned_m_s}")
        _check_vector(self.wind_ned_m_s, "a gust's wind")
        _check_window(self.start_s, self.duration_s)

    def active(self, time_s: float) -> bool:
        """Whether the gust blows at sim time ``time_s``."""
        return _within(time_s, self.start_s, self.duration_s)


@dataclass(frozen=True)
class Push:
    """An extra horizontal force ``force_ne_N`` (N, north and east) on the hull during
    ``start_s <= t < start_s + duration_s`` (sim seconds, to :data:`TIME_TOLERANCE_S`)."""

    force_ne_N: tuple[float, float]
    start_s: float
    duration_s: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "force_ne_N", tuple(float(v) for v in self.force_ne_N))
        if len(self.force_ne_N) != 2:
            raise ValueError(f"a push is (north, east) N, got {self.force_ne_N}")
        _check_vector(self.force_ne_N, "a push")
        _check_window(self.start_s, self.duration_s)

    def active(self, time_s: float) -> bool:
        """Whether the push acts at sim time ``time_s``."""
        return _within(time_s, self.start_s, self.duration_s)


@dataclass(frozen=True)
class Disturbances:
    """The gusts and pushes of a world (none by default)."""

    gusts: tuple[Gust, ...] = ()
    pushes: tuple[Push, ...] = ()

    def __bool__(self) -> bool:
        return bool(self.gusts or self.pushes)

    def plus(self, extra: Gust | Push) -> Disturbances:
        """These disturbances and ``extra``."""
        if isinstance(extra, Gust):
            return Disturbances((*self.gusts, extra), self.pushes)
        return Disturbances(self.gusts, (*self.pushes, extra))

    def after(self, time_s: float) -> Disturbances:
        """Without those over by sim time ``time_s`` (they can no longer act)."""
        def going_on(d: Gust | Push) -> bool:
            return d.start_s + d.duration_s - TIME_TOLERANCE_S > time_s

        return Disturbances(tuple(g for g in self.gusts if going_on(g)),
                            tuple(p for p in self.pushes if going_on(p)))

    def wind_ned_m_s(self, time_s: float) -> np.ndarray:
        """The extra wind at ``time_s`` (m/s, NED): the sum of the gusts blowing then."""
        w = np.zeros(3)
        for g in self.gusts:
            if g.active(time_s):
                w += g.wind_ned_m_s
        return w

    def force_ne_N(self, time_s: float) -> np.ndarray:
        """The extra force on the hull at ``time_s`` (N, north and east)."""
        f = np.zeros(2)
        for p in self.pushes:
            if p.active(time_s):
                f += p.force_ne_N
        return f
