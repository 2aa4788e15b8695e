"""The world under the robot: ground height and water (issue 4 adds water bodies, wind,
current and waves from a world file; until then the world is flat dry ground, calm air)."""

from __future__ import annotations

from enum import Enum

import numpy as np

from amsim.geo import Home


class SurfaceKind(Enum):
    """What is below the robot."""

    GROUND = "ground"
    WATER = "water"


class World:
    """Ground height (NED down, m, relative to home) and water at any local point."""

    def __init__(self, origin: Home, ground_d_m: float = 0.0) -> None:
        self.origin = origin
        self.ground_d_m = ground_d_m

    @classmethod
    def flat(cls, origin: Home) -> World:
        """Flat dry ground at home's altitude."""
        return cls(origin)

    def surface_at(self, n_m: float, e_m: float) -> tuple[SurfaceKind, float]:
        """The surface kind at (n, e) and its height as NED down (m)."""
        return SurfaceKind.GROUND, self.ground_d_m

    def connected(self, a: tuple[float, float], b: tuple[float, float]) -> bool:
        """Whether the surface between ``a`` and ``b`` is all of one kind."""
        return self.surface_at(*a)[0] is self.surface_at(*b)[0]

    def wind_ned(self, time_s: float) -> np.ndarray:
        """Air velocity (m/s, NED) at sim time ``time_s``."""
        return np.zeros(3)

    def water_disturbance(self, time_s: float) -> np.ndarray:
        """``[current_n, current_e, tau_x, tau_y, tau_n]`` on the hull (eq. 33)."""
        return np.zeros(5)
