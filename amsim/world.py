"""The world under and around the robot: ground height, water bodies, wind, current, waves.

A world comes from a TOML or JSON file (``docs/world.md`` lists every key, its unit and
default, and the disturbance models with their equations); :func:`default_world` reads the
one shipped in ``amsim/data/default_world.toml`` (flat ground, one lake east of the default
home, calm). Positions are answered in the local NED frame whose origin is home: ground at
home's altitude is ``d = 0``, higher ground is negative ``d``.

The disturbances are pure functions of sim time for a given seed: wind gusts and waves are
sums of sinusoids whose frequencies, amplitudes and phases are drawn once, in the
constructor, from the seeded spectra, so the same ``t`` always gives the same value
whatever the speed-up or the order of the calls.

What a world file may hold and its checks are :mod:`amsim.world_file`; its types are
re-exported here.
"""

from __future__ import annotations

import math
from enum import Enum
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from amsim.compiled import EntryPoints
from amsim.disturbance import Disturbances
from amsim.geo import Home
from amsim.params import Params
from amsim.world_file import (
    MAX_DISTANCE_M,
    CurrentConfig,
    HeightGrid,
    NoFlyArea,
    Reader,
    WaterBody,
    WaveConfig,
    WindConfig,
    WorldError,
    parse_file,
)

__all__ = [  # with the world file's types (amsim.world_file): importers use amsim.world
    "CONNECTED_STEP_M", "MAX_DISTANCE_M", "CurrentConfig", "HeightGrid", "NoFlyArea", "SurfaceKind",
    "WaterBody", "WaveConfig", "WindConfig", "World", "WorldError", "default_world",
    "default_world_path", "dryden_longitudinal", "dryden_low_altitude", "dryden_transverse",
    "jonswap", "load_world", "world_from_mapping",
]

CONNECTED_STEP_M = 0.5  # World.connected samples the segment at least this densely

# The robot as the disturbance models see it (mass, added masses, air density, the hull's
# wind area) is not declared here: water_disturbance takes the vehicle's live Params.
N_GUST_SINUSOIDS = 24  # per axis (at most 128: their sum is amsim.numpy_sums)
N_WAVE_SINUSOIDS = 32
GUST_MIN_ADVECTION_M_S = 1.0  # Taylor's frozen turbulence needs a carrying speed
GUST_MAX_FREQ_RAD_S = 2.0 * math.pi * 5.0  # well below the 25 Hz Nyquist of the 50 Hz loop
FT_PER_M = 1.0 / 0.3048


class SurfaceKind(Enum):
    """What is below the robot."""

    GROUND = "ground"
    WATER = "water"


# ---------------------------------------------------------------------------------- the world
class _Scratch:
    """The gusts' and waves' phases in one buffer and its two views (gusts ``(3, k)``,
    waves), made on first use and again after a copy or pickle (which keeps no views)."""

    def __init__(self) -> None:
        self.views: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    def __getstate__(self) -> dict:
        return {}

    def __setstate__(self, state: dict) -> None:
        self.__init__()

    def make(self, gust_shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        ng = gust_shape[0] * gust_shape[1]
        buf = np.empty(ng + N_WAVE_SINUSOIDS)
        self.views = (buf, buf[:ng].reshape(gust_shape), buf[ng:])
        return self.views


class World:
    """Ground height (NED down, m, relative to home), water bodies, wind, current and waves.

    Parameters
    ----------
    origin : Home
        The local frame's origin (home at start).
    ground_alt_m : float, optional
        Flat ground altitude AMSL (m); default the origin's altitude.
    grid : HeightGrid, optional
        Ground heights over part of the world; the flat ground elsewhere.
    water_bodies : tuple of WaterBody
    no_fly : tuple of NoFlyArea
        Areas barred to flight.
    wind, current, waves : WindConfig, CurrentConfig, WaveConfig, optional
        Disturbances; the defaults are calm.
    seed : int
        Seeds the gust and wave phases.
    name : str
        Where the world came from (the banner names it).
    note : str
        Appended to :meth:`describe` in brackets.
    """

    def __init__(self, origin: Home, *, ground_alt_m: float | None = None,
                 grid: HeightGrid | None = None, water_bodies: tuple[WaterBody, ...] = (),
                 wind: WindConfig | None = None, current: CurrentConfig | None = None,
                 waves: WaveConfig | None = None, seed: int = 0, name: str = "flat",
                 note: str = "", no_fly: tuple[NoFlyArea, ...] = ()) -> None:
        self.origin = origin
        self.ground_alt_m = origin.alt_m if ground_alt_m is None else float(ground_alt_m)
        self.grid = grid
        self.water_bodies = tuple(water_bodies)
        #: areas barred to flight (``[[no_fly]]``); driving and sailing through is allowed
        self.no_fly: tuple[NoFlyArea, ...] = tuple(no_fly)
        self.wind = wind or WindConfig()
        self.current = current or CurrentConfig()
        self.waves = waves or WaveConfig()
        self.seed = int(seed)
        self.name = name
        self.note = note
        #: gusts and pushes added for a while (``amsim.disturbance``; the Python API sets them)
        self.extra = Disturbances()
        if grid is not None:
            sw_n, sw_e, _ = origin.ned_from_lla(grid.sw_lat_deg, grid.sw_lon_deg, origin.alt_m)
            self._grid_sw_ne = (sw_n, sw_e)
        self._setup_gusts()
        self._setup_waves()
        self._setup_hull()

    @classmethod
    def flat(cls, origin: Home) -> World:
        """Flat dry ground at home's altitude, calm."""
        return cls(origin)

    # ------------------------------------------------------------------ surface
    def ground_height_alt_m(self, n_m: float, e_m: float) -> float:
        """Ground altitude AMSL (m) at (n, e): the grid (bilinear) inside it, flat outside."""
        g = self.grid
        if g is None:
            return self.ground_alt_m
        h = g.heights_alt_m
        x = (n_m - self._grid_sw_ne[0]) / g.spacing_m
        y = (e_m - self._grid_sw_ne[1]) / g.spacing_m
        rows, cols = h.shape
        eps = 1e-9  # a node on the edge stays inside despite the lat/lon round trip
        if not (-eps <= x <= rows - 1 + eps and -eps <= y <= cols - 1 + eps):
            return self.ground_alt_m
        x, y = min(max(x, 0.0), rows - 1.0), min(max(y, 0.0), cols - 1.0)
        i, j = min(int(x), rows - 2), min(int(y), cols - 2)
        fx, fy = x - i, y - j
        return float((1 - fx) * ((1 - fy) * h[i, j] + fy * h[i, j + 1])
                     + fx * ((1 - fy) * h[i + 1, j] + fy * h[i + 1, j + 1]))

    def water_at(self, n_m: float, e_m: float) -> WaterBody | None:
        """The water body at (n, e), or None on dry land (an island is dry land). The last
        two points asked are remembered: a sailing period asks for the hull's position at
        its start, the one the period before asked for at its end."""
        bodies = self.water_bodies
        if not bodies:
            return None
        memo = self.__dict__.get("_water_memo")
        if memo is not None and memo[0] is bodies:
            for n, e, found in memo[1]:
                if n == n_m and e == e_m:
                    return found
        found = None
        for body in bodies:
            if body.contains(n_m, e_m):
                found = body
                break
        last = () if memo is None or memo[0] is not bodies else memo[1][:1]
        self._water_memo = (bodies, ((n_m, e_m, found), *last))
        return found

    def surface_at(self, n_m: float, e_m: float) -> tuple[SurfaceKind, float]:
        """The surface kind at (n, e) and its height as NED down (m, 0 at home's altitude)."""
        body = self.water_at(n_m, e_m)
        if body is not None:
            return SurfaceKind.WATER, self.origin.alt_m - body.level_alt_m
        return SurfaceKind.GROUND, self.origin.alt_m - self.ground_height_alt_m(n_m, e_m)

    def is_water_many(self, n_m: np.ndarray, e_m: np.ndarray) -> np.ndarray:
        """Whether each of the points (n, e) is on water."""
        n, e = np.asarray(n_m, dtype=float), np.asarray(e_m, dtype=float)
        wet = np.zeros(n.shape, dtype=bool)
        for body in self.water_bodies:
            wet |= body.contains_many(n, e)
        return wet

    def in_no_fly(self, n_m: float, e_m: float) -> NoFlyArea | None:
        """The no-fly area over (n, e), or None where flying is allowed."""
        for area in self.no_fly:
            if area.contains(n_m, e_m):
                return area
        return None

    def no_fly_many(self, n_m: np.ndarray, e_m: np.ndarray) -> np.ndarray:
        """Whether each of the points (n, e) is in a no-fly area."""
        n, e = np.asarray(n_m, dtype=float), np.asarray(e_m, dtype=float)
        barred = np.zeros(n.shape, dtype=bool)
        for area in self.no_fly:
            barred |= area.contains_many(n, e)
        return barred

    def connected(self, a: tuple[float, float], b: tuple[float, float]) -> bool:
        """Whether the straight segment from ``a`` to ``b`` (n, e in m) is all one kind,
        sampled at most :data:`CONNECTED_STEP_M` apart."""
        length = math.hypot(b[0] - a[0], b[1] - a[1])
        k = max(2, math.ceil(length / CONNECTED_STEP_M) + 1)
        s = np.linspace(0.0, 1.0, k)
        wet = self.is_water_many(a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1]))
        return bool(wet.all() or not wet.any())

    # ------------------------------------------------------------------ wind
    def _setup_gusts(self) -> None:
        w = self.wind
        blow = math.radians(w.from_deg)
        # unit vectors: along the mean wind (where it blows TO), across it, down
        along = np.array([-math.cos(blow), -math.sin(blow), 0.0])
        across = np.array([-along[1], along[0], 0.0])
        self._wind_mean_ned = w.speed_m_s * along
        self._gust_axes = np.column_stack([along, across, [0.0, 0.0, 1.0]])  # (3, 3)
        k = N_GUST_SINUSOIDS
        self._gust_omega = np.zeros((3, k))
        self._gust_amp = np.zeros((3, k))
        self._gust_phase = np.zeros((3, k))
        self._gust_buf = np.empty((3, k))
        self._gust_call = EntryPoints()  # the gusts' sum, compiled (amsim.numpy_sums)
        # imported here, not with amsim.world (numba): the ground station draws worlds without it
        from amsim.numpy_sums import affine, scaled_reduce_add, scaled_rows_then_matvec

        self._affine, self._scaled_rows, self._scaled_sum = (affine, scaled_rows_then_matvec,
                                                             scaled_reduce_add)
        # without gusts the wind is one constant: evaluated once (the same floats the sum of
        # zero-amplitude sinusoids gives at any time), copied out per call
        self._wind_steady: np.ndarray | None = None
        if w.gust_sigma_m_s <= 0.0:  # (NumPy's expression once, the signs of zeros its own)
            g = np.sum(self._gust_amp * np.cos(self._gust_omega * 0.0 + self._gust_phase), axis=1)
            self._wind_steady = self._wind_mean_ned + self._gust_axes @ g
            return
        sig_u, sig_w, len_u, len_w = dryden_low_altitude(w.gust_sigma_m_s, w.gust_alt_m)
        v = max(w.speed_m_s, GUST_MIN_ADVECTION_M_S)
        rng = np.random.default_rng([self.seed, 1])
        for axis, (sigma, length, spectrum) in enumerate(
                ((sig_u, len_u, dryden_longitudinal), (sig_u, len_u, dryden_transverse),
                 (sig_w, len_w, dryden_transverse))):
            lo = 0.05 * v / length
            hi = min(50.0 * v / length, GUST_MAX_FREQ_RAD_S)
            edges = geomspace(lo, hi, k + 1)
            omega = rng.uniform(edges[:-1], edges[1:])
            amp = np.sqrt(2.0 * spectrum(omega, sigma, length, v) * np.diff(edges))
            amp *= sigma / math.sqrt(0.5 * float(np.sum(amp ** 2)))  # variance exactly sigma^2
            self._gust_omega[axis] = omega
            self._gust_amp[axis] = amp
            self._gust_phase[axis] = rng.uniform(0.0, 2.0 * math.pi, k)

    def wind_ned(self, time_s: float) -> np.ndarray:
        """Air velocity (m/s, NED) at sim time ``time_s``: mean wind plus gusts (and the
        :attr:`extra` gusts blowing then)."""
        steady = self._wind_steady
        w = steady.copy() if steady is not None else self._wind_gusty(time_s)
        if self.extra.gusts:
            w += self.extra.wind_ned_m_s(time_s)
        return w

    def _wind_gusty(self, time_s: float) -> np.ndarray:
        # sum_k amp cos(omega t + phase) per axis, the same operations in the same order as
        # np.sum(amp * np.cos(omega * t + phase), axis=1), in one buffer (no temporaries)
        # (the products and sums compiled, amsim.numpy_sums; the cosines NumPy's own)
        b, call = self._gust_buf, self._gust_call
        call(self._affine, self._gust_omega, float(time_s), self._gust_phase, b)
        np.cos(b, out=b)
        return call(self._scaled_rows, self._gust_amp, b, self._gust_axes, self._wind_mean_ned)

    def wind_ned_series(self, times_s: np.ndarray) -> np.ndarray:
        """:meth:`wind_ned` at each of ``times_s``, shape (N, 3)."""
        t = np.asarray(times_s, dtype=float)[:, None, None]
        g = np.sum(self._gust_amp * np.cos(self._gust_omega * t + self._gust_phase), axis=2)
        return self._wind_mean_ned + g @ self._gust_axes.T

    # ------------------------------------------------------------------ water
    def _setup_waves(self) -> None:
        wv = self.waves
        come = math.radians(wv.from_deg)
        self._wave_dir_ne = np.array([-math.cos(come), -math.sin(come)])  # propagation
        k = N_WAVE_SINUSOIDS
        self._wave_omega = np.zeros(k)
        self._wave_amp_m = np.zeros(k)
        self._wave_phase = np.zeros(k)
        self._wave_accel_steady: np.ndarray | None = None  # no waves: a constant (as for wind)
        self._wave_buf = np.empty(k)
        self._wave_call = EntryPoints()  # (its own: an entry point is for one set of types)
        self._wave_amp_omega2 = self._wave_amp_m * self._wave_omega ** 2
        if wv.significant_height_m <= 0.0:
            self._wave_accel_steady = self._wave_acceleration(0.0)
            return
        wp = 2.0 * math.pi / wv.peak_period_s
        rng = np.random.default_rng([self.seed, 2])
        edges = np.linspace(0.6 * wp, 3.0 * wp, k + 1)
        omega = rng.uniform(edges[:-1], edges[1:])
        amp = np.sqrt(2.0 * jonswap(omega, wv.significant_height_m, wv.peak_period_s, wv.gamma)
                      * np.diff(edges))
        amp *= (wv.significant_height_m / 4.0) / math.sqrt(0.5 * float(np.sum(amp ** 2)))
        self._wave_omega = omega
        self._wave_amp_m = amp
        self._wave_phase = rng.uniform(0.0, 2.0 * math.pi, k)
        self._wave_amp_omega2 = self._wave_amp_m * self._wave_omega ** 2

    def _setup_hull(self) -> None:
        # the gusts' and waves' phases side by side (one compiled call for both) when both
        # vary; elementwise, so the same bits as apart
        self._hull_fast = self._wind_steady is None and self._wave_accel_steady is None
        if not self._hull_fast:
            return
        self._hull_omega = np.concatenate((self._gust_omega.ravel(), self._wave_omega))
        self._hull_phase = np.concatenate((self._gust_phase.ravel(), self._wave_phase))
        self._hull_scratch = _Scratch()
        self._hull_call = EntryPoints()  # (its own: affine on 1-D arrays here)
        self._wave_dir_floats = (float(self._wave_dir_ne[0]), float(self._wave_dir_ne[1]))
        from amsim.numpy_sums import gust_and_wave_sums

        self._hull_sums = gust_and_wave_sums

    def _wind_wave_floats(self, time_s: float) -> tuple[float, float, float, float]:
        """The wind's north and east (:meth:`wind_ned`) and the waves' acceleration
        (:meth:`wave_acceleration_ne_m_s2`) at ``time_s`` as floats, the same bits; gusts
        and waves together in two compiled calls when both vary."""
        if not self._hull_fast or self.extra.gusts:
            w = self.wind_ned(time_s)
            return (float(w[0]), float(w[1]), *self._wave_floats(time_s))
        views = self._hull_scratch.views
        if views is None:
            views = self._hull_scratch.make(self._gust_omega.shape)
        buf, gb, wb = views
        call = self._hull_call
        call(self._affine, self._hull_omega, float(time_s), self._hull_phase, buf)
        np.cos(gb, out=gb)
        np.sin(wb, out=wb)
        w0, w1, s = call(self._hull_sums, self._gust_amp, gb, self._gust_axes,
                         self._wind_mean_ned, self._wave_amp_omega2, wb)
        d0, d1 = self._wave_dir_floats
        return w0, w1, -s * d0, -s * d1

    def wave_elevation_m(self, time_s: float) -> float:
        """Wave elevation (m, up) at home at sim time ``time_s``."""
        return float(np.sum(self._wave_amp_m * np.cos(self._wave_omega * time_s + self._wave_phase)))

    def wave_acceleration_ne_m_s2(self, time_s: float) -> np.ndarray:
        """Horizontal water particle acceleration at the surface ``[n, e]`` (m/s^2)."""
        steady = self._wave_accel_steady
        if steady is not None:
            return steady.copy()
        return self._wave_acceleration(time_s)

    def _wave_acceleration(self, time_s: float) -> np.ndarray:
        # -sum(amp omega^2 sin(omega t + phase)): the same operations in the same order as
        # the expression written out, amp * omega**2 kept from _setup_waves, in one buffer
        # (the products and the sum compiled, amsim.numpy_sums; the sines NumPy's own)
        b, call = self._wave_buf, self._wave_call
        call(self._affine, self._wave_omega, float(time_s), self._wave_phase, b)
        np.sin(b, out=b)
        return -call(self._scaled_sum, self._wave_amp_omega2, b) * self._wave_dir_ne

    def _wave_floats(self, time_s: float) -> tuple[float, float]:
        """:meth:`wave_acceleration_ne_m_s2` as two floats (the same bits)."""
        steady = self._wave_accel_steady
        if steady is not None:
            return float(steady[0]), float(steady[1])
        a = self._wave_acceleration(time_s)
        return float(a[0]), float(a[1])

    def _current_floats(self, n_m: float | None, e_m: float | None) -> tuple[float, float]:
        """:meth:`current_ne_m_s` as two floats, kept for the last current met."""
        cfg = self.current
        if n_m is not None and e_m is not None:
            body = self.water_at(n_m, e_m)
            if body is not None and body.current is not None:
                cfg = body.current
        memo = self.__dict__.get("_current_memo")
        if memo is None or memo[0] is not cfg:
            ne = cfg.ne_m_s
            memo = self._current_memo = (cfg, (float(ne[0]), float(ne[1])))
        return memo[1]

    def current_ne_m_s(self, n_m: float | None = None, e_m: float | None = None) -> np.ndarray:
        """Water current ``[n, e]`` (m/s): the water body's at (n, e) if it has one, else the
        world's."""
        if n_m is not None and e_m is not None:
            body = self.water_at(n_m, e_m)
            if body is not None and body.current is not None:
                return body.current.ne_m_s
        return self.current.ne_m_s

    def water_disturbance(self, time_s: float, psi_rad: float = 0.0, n_m: float | None = None,
                          e_m: float | None = None, *, params: Params) -> np.ndarray:
        """``[current_n, current_e, tau_x, tau_y, tau_n]`` on the hull (eq. 33), with the
        :attr:`extra` pushes acting then.

        The current (m/s, NED) at (n, e); the wind and first-order wave force (N) in the
        body frame of a hull heading ``psi_rad`` (at ``psi_rad = 0`` body = NED); the yaw
        moment (N m) is zero (a symmetric hull, forces through the centre). The hull is the
        one ``params`` describes (the vehicle's live parameters: ``AIR_MASS``,
        ``WTR_X_UDOT``, ``WTR_Y_VDOT``, ``AIR_RHO``, ``WTR_WIND_CDA``); the world itself
        stays a function of time and seed.
        """
        return np.array(self.hull_floats(time_s, psi_rad, n_m, e_m, params))

    def hull_floats(self, time_s: float, psi_rad: float, n_m: float | None, e_m: float | None,
                    params: Params) -> tuple[float, float, float, float, float]:
        """:meth:`water_disturbance` as five floats (the same IEEE operations in the same
        order as on the arrays)."""
        cur = self._current_floats(n_m, e_m)
        w0, w1, a0, a1 = self._wind_wave_floats(time_s)
        air = params.air
        k_wind = 0.5 * air.rho_air_kg_m3 * params.water.wind_drag_area_m2 * math.hypot(w0, w1)
        f0, f1 = k_wind * w0, k_wind * w1
        c, s = math.cos(psi_rad), math.sin(psi_rad)
        fx = c * f0 + s * f1
        fy = -s * f0 + c * f1
        m = air.mass_kg
        fx += (m - params.water.X_udot_kg) * (c * a0 + s * a1)
        fy += (m - params.water.Y_vdot_kg) * (-s * a0 + c * a1)
        if self.extra.pushes:  # an extra force on the hull (N, NED) into the body frame
            push = self.extra.force_ne_N(time_s)
            fx, fy = fx + c * push[0] + s * push[1], fy - s * push[0] + c * push[1]
        return cur[0], cur[1], fx, fy, 0.0

    # ------------------------------------------------------------------ banner
    def describe(self) -> str:
        """One line for the startup banner."""
        bodies = self.water_bodies
        if not bodies:
            water = "no water"
        else:
            names = ", ".join(b.name for b in bodies)
            water = f"{len(bodies)} water bod{'y' if len(bodies) == 1 else 'ies'} ({names})"
        if self.grid is None:
            ground = "flat ground"
        else:
            rows, cols = self.grid.heights_alt_m.shape
            ground = f"height grid {rows}x{cols} at {self.grid.spacing_m:g} m"
        parts = []
        w = self.wind
        if not w.calm:
            parts.append(f"wind {w.speed_m_s:g} m/s from {w.from_deg:g}°"
                         + (f" gusts σ {w.gust_sigma_m_s:g} m/s" if w.gust_sigma_m_s > 0 else ""))
        currents = [self.current] + [b.current for b in bodies if b.current is not None]
        if any(c.speed_m_s > 0 for c in currents):
            c = self.current
            parts.append(f"current {c.speed_m_s:g} m/s toward {c.toward_deg:g}°"
                         + (" (per water body)" if len(currents) > 1 else ""))
        if self.waves.significant_height_m > 0:
            parts.append(f"waves Hs {self.waves.significant_height_m:g} m "
                         f"Tp {self.waves.peak_period_s:g} s")
        weather = (", ".join(parts) + f", seed {self.seed}") if parts else "calm"
        line = f"world {self.name}: {water}, {ground}, {weather}"
        return f"{line} ({self.note})" if self.note else line


# ---------------------------------------------------------------------------------- spectra
# The spectra's powers and exponentials are the C library's, one element at a time, not
# NumPy's array loops: those are chosen by the CPU (with AVX-512, NumPy's own exp and pow
# differ from the C library's in the last bit for about 5 % of inputs), and a world must be
# the same world on every machine (tests/test_golden_trace.py). Squares, square roots and
# the four operations are exact either way.
_exp = np.vectorize(math.exp, otypes=[float])
_pow = np.vectorize(math.pow, otypes=[float])


def geomspace(lo: float, hi: float, num: int) -> np.ndarray:
    """``np.geomspace(lo, hi, num)`` for ``0 < lo < hi`` as NumPy computes it (a linspace of
    the logarithms, then 10 to each power, the ends set to ``lo`` and ``hi``), with the C
    library's log10 and pow."""
    out = _pow(10.0, np.linspace(math.log10(lo), math.log10(hi), num))
    out[0], out[-1] = lo, hi
    return out


def dryden_low_altitude(sigma_u_m_s: float, alt_m: float) -> tuple[float, float, float, float]:
    """MIL-F-8785C low-altitude scales: ``(sigma_u = sigma_v, sigma_w, L_u = L_v, L_w)``
    (m/s, m) at height ``alt_m`` above ground, from the horizontal intensity."""
    h_ft = alt_m * FT_PER_M
    base = 0.177 + 0.000823 * h_ft
    sigma_w = sigma_u_m_s * base ** 0.4
    return sigma_u_m_s, sigma_w, alt_m / base ** 1.2, alt_m


def dryden_longitudinal(omega: np.ndarray, sigma: float, length_m: float, v_m_s: float
                        ) -> np.ndarray:
    """One-sided Dryden longitudinal spectrum Φ_u(ω) (m²/s² per rad/s); ∫₀^∞ Φ dω = σ²."""
    x = length_m * omega / v_m_s
    return sigma ** 2 * (2.0 * length_m / (math.pi * v_m_s)) / (1.0 + x ** 2)


def dryden_transverse(omega: np.ndarray, sigma: float, length_m: float, v_m_s: float
                      ) -> np.ndarray:
    """One-sided Dryden lateral/vertical spectrum Φ_v(ω) = Φ_w(ω); ∫₀^∞ Φ dω = σ²."""
    x = length_m * omega / v_m_s
    return sigma ** 2 * (length_m / (math.pi * v_m_s)) * (1.0 + 3.0 * x ** 2) / (1.0 + x ** 2) ** 2


def jonswap(omega: np.ndarray, hs_m: float, tp_s: float, gamma: float) -> np.ndarray:
    """JONSWAP wave spectrum S(ω) (m² per rad/s), DNV-RP-C205 form; gamma = 1 is
    Pierson–Moskowitz."""
    wp = 2.0 * math.pi / tp_s
    pm = (5.0 / 16.0) * hs_m ** 2 * wp ** 4 * _pow(omega, -5.0) * _exp(-1.25 * _pow(omega / wp, -4.0))
    sig = np.where(omega <= wp, 0.07, 0.09)
    peak = _pow(gamma, _exp(-0.5 * ((omega - wp) / (sig * wp)) ** 2))
    return (1.0 - 0.287 * math.log(gamma)) * pm * peak


def world_from_mapping(data: dict[str, Any], origin: Home, seed: int = 0, source: str = "world",
                       base_dir: Path | None = None, name: str | None = None) -> World:
    """Like :func:`load_world` for an already parsed mapping; ``source`` names it in errors."""
    r = Reader(source, origin)
    world = World(origin, **r.top(data), seed=seed, name=name or source)
    bodies = r.water(data.get("water", []), base_dir or Path("."), world.ground_height_alt_m(0.0, 0.0))
    world.water_bodies = tuple(bodies)
    world.no_fly = tuple(r.no_fly(data.get("no_fly", []), base_dir or Path(".")))
    return world


def load_world(path: str | Path, origin: Home, seed: int = 0) -> World:
    """Read a world file (TOML or JSON by extension, one schema; ``docs/world.md``).

    Raises
    ------
    WorldError
        Naming the file and the key path (or the line, for a syntax error).
    """
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise WorldError(f"--seed must be a non-negative integer, got {seed!r}")
    path = Path(path)
    data = parse_file(path)
    return world_from_mapping(data, origin, seed, source=str(path), base_dir=path.parent,
                              name=path.name)


def default_world_path() -> Path:
    """The shipped default world, ``amsim/data/default_world.toml``."""
    return Path(str(resources.files("amsim") / "data" / "default_world.toml"))


def default_world(origin: Home, seed: int = 0) -> World:
    """The shipped default world (a lake east of the default home, calm).

    Its lake lies near the default home; for a home more than 50 km away the world is flat
    dry ground (the banner says so) rather than an error.
    """
    path = default_world_path()
    try:
        return load_world(path, origin, seed)
    except WorldError:
        if _distance_to_default_m(origin) <= MAX_DISTANCE_M:
            raise
        world = World(origin, seed=seed, name=path.name,
                      note="its lake is near the default home; --world FILE for one here")
        return world


def _distance_to_default_m(origin: Home) -> float:
    n, e, _ = Home().ned_from_lla(origin.lat_deg, origin.lon_deg, origin.alt_m)
    return math.hypot(n, e)
