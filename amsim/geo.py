"""Home and the flat-earth conversion between local NED (m) and latitude/longitude.

The robot's world spans at most a few km, where a flat earth tangent at home is
accurate to centimetres (WGS-84 radii at home's latitude). This is the one geodesy of the
product: the vehicle, its world and the ground station (item positions, leg distances, the
Rerun view) all convert with it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

_A = 6378137.0  # WGS-84 semi-major axis, m
_E2 = 6.69437999014e-3  # WGS-84 first eccentricity squared


def radii_m(lat_deg: float) -> tuple[float, float]:
    """Metres per radian of latitude (the meridian radius) and of longitude (the prime
    vertical radius times cos(latitude)) on the WGS-84 ellipsoid at ``lat_deg``."""
    s = math.sin(math.radians(lat_deg))
    w = math.sqrt(1.0 - _E2 * s * s)
    r_n = _A * (1.0 - _E2) / (w ** 3)  # meridian radius
    r_e = _A / w  # prime vertical radius
    return r_n, r_e * math.cos(math.radians(lat_deg))


def distance_m(lat1_deg: float, lon1_deg: float, lat2_deg: float, lon2_deg: float) -> float:
    """Horizontal distance (m) between two nearby points: the flat earth tangent at their
    mean latitude, with the WGS-84 radii :class:`Home` uses (within 0.1 % up to 10 km)."""
    r_n, r_e = radii_m(0.5 * (lat1_deg + lat2_deg))
    return math.hypot(math.radians(lat2_deg - lat1_deg) * r_n, math.radians(lon2_deg - lon1_deg) * r_e)


@dataclass(frozen=True)
class Home:
    """Where the vehicle starts: latitude, longitude (deg), altitude AMSL (m), heading (deg)."""

    lat_deg: float = 47.397742
    lon_deg: float = 8.545594
    alt_m: float = 488.0
    heading_deg: float = 0.0

    @classmethod
    def parse(cls, text: str) -> Home:
        """``LAT,LON,ALT_M,HEADING_DEG`` as given to ``--home``; ValueError if malformed."""
        parts = [p.strip() for p in text.split(",")]
        if len(parts) != 4:
            raise ValueError(f"--home wants LAT,LON,ALT_M,HEADING_DEG, got {text!r}")
        try:
            lat, lon, alt, hdg = (float(p) for p in parts)
        except ValueError:
            raise ValueError(f"--home wants four numbers, got {text!r}") from None
        if not all(math.isfinite(v) for v in (lat, lon, alt, hdg)):
            raise ValueError(f"--home values must be finite, got {text!r}")
        if not (-90.0 < lat < 90.0 and -180.0 <= lon <= 180.0):
            raise ValueError(f"--home latitude/longitude out of range: {lat}, {lon}")
        return cls(lat, lon, alt, hdg % 360.0)

    def _radii(self) -> tuple[float, float]:
        memo = self.__dict__.get("_radii_memo")  # a Home never changes: computed once
        if memo is not None:
            return memo
        memo = self._radii_at_lat()
        object.__setattr__(self, "_radii_memo", memo)
        return memo

    def _radii_at_lat(self) -> tuple[float, float]:
        return radii_m(self.lat_deg)

    def ned_from_lla(self, lat_deg: float, lon_deg: float, alt_m: float
                     ) -> tuple[float, float, float]:
        """Local NED (m) of a point given by latitude, longitude (deg), altitude AMSL (m)."""
        r_n, r_e = self._radii()
        return (math.radians(lat_deg - self.lat_deg) * r_n,
                math.radians(lon_deg - self.lon_deg) * r_e,
                self.alt_m - alt_m)

    def lla_from_ned(self, n_m: float, e_m: float, d_m: float) -> tuple[float, float, float]:
        """Latitude, longitude (deg), altitude AMSL (m) of a local NED point."""
        r_n, r_e = self._radii()
        return (self.lat_deg + math.degrees(n_m / r_n),
                self.lon_deg + math.degrees(e_m / r_e),
                self.alt_m - d_m)

    def ne_from_lat_lon(self, lat_lon_deg: np.ndarray) -> np.ndarray:
        """:meth:`ned_from_lla`'s north and east (m) of many points: ``(k, 2)`` latitude,
        longitude (deg) in, ``(k, 2)`` north, east out."""
        ll = np.asarray(lat_lon_deg, dtype=float).reshape(-1, 2)
        r_n, r_e = self._radii()
        return np.column_stack([np.radians(ll[:, 0] - self.lat_deg) * r_n,
                                np.radians(ll[:, 1] - self.lon_deg) * r_e])


class EvenOddRegion:
    """The points inside closed rings in the local frame by the even-odd rule (a ring
    inside another is a hole); shared by the world's water bodies and the geofence.

    Parameters
    ----------
    rings_ne_m : sequence of (k, 2) arrays
        Closed rings (first row = last row), columns north, east (m).
    """

    def __init__(self, rings_ne_m: Sequence[np.ndarray]) -> None:
        edges = []
        for ring in rings_ne_m:
            n1, e1, n2, e2 = ring[:-1, 0], ring[:-1, 1], ring[1:, 0], ring[1:, 1]
            dn = n2 - n1
            slope = np.divide(e2 - e1, dn, out=np.zeros_like(dn), where=dn != 0.0)
            edges.append(np.column_stack([n1, n2, e1, slope]))
        self._edges = np.concatenate(edges)  # (E, 4): n1, n2, e1, de/dn of each edge
        allpts = np.concatenate(list(rings_ne_m))
        self._bbox = (float(allpts[:, 0].min()), float(allpts[:, 0].max()),
                      float(allpts[:, 1].min()), float(allpts[:, 1].max()))
        # compiled (numba) and imported here, not with amsim.geo: the ground station's commands
        # use Home without paying numba's import; a dispatcher pickles by reference
        from amsim.compiled import EntryPoints
        from amsim.even_odd import even_odd

        self._even_odd = even_odd
        self._call = EntryPoints()  # even_odd's compiled entry point (the region's own edges)

    def contains(self, n_m: float, e_m: float) -> bool:
        """Whether (n, e) is inside (bounding box first, then a ray to +east)."""
        n_lo, n_hi, e_lo, e_hi = self._bbox
        if not (n_lo <= n_m <= n_hi and e_lo <= e_m <= e_hi):
            return False
        return self._call(self._even_odd, self._edges, float(n_m), float(e_m))

    def contains_many(self, n_m: np.ndarray, e_m: np.ndarray) -> np.ndarray:
        """:meth:`contains` for arrays of points."""
        n = np.asarray(n_m, dtype=float)[:, None]
        e = np.asarray(e_m, dtype=float)[:, None]
        n1, n2, e1, slope = self._edges.T
        crossings = ((n1 > n) != (n2 > n)) & (e < e1 + (n - n1) * slope)
        return (np.count_nonzero(crossings, axis=1) % 2) == 1
