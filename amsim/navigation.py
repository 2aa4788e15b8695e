"""Navigation: the robot's sensors sampled from the plant's truth, and its estimator.

:class:`Navigation` is stepped once per control period (:meth:`Navigation.step`): it reads
the plant's truth (:meth:`amsim.sensors.Truth.of_plant`), emits every sensor sample due at
that sensor's own rate (specs and sampling in :mod:`amsim.sensors`) and steps the
complementary estimator (:mod:`amsim.estimator`). The autopilot and the telemetry see
:attr:`Navigation.estimate`, never the truth.

All noise comes from one ``numpy.random.Generator`` seeded by :class:`SensorConfig`, so a
seed gives the same readings every run; with ``perfect=True`` the estimate *is* the truth.
"""

from __future__ import annotations

import math

import numpy as np

from amsim import nav_period as npd
from amsim.compiled import EntryPoints, compiled
from amsim.estimator import ComplementaryEstimator
from amsim.failures import Failures, Unit
from amsim.params import Params
from amsim.physics import state as ix
from amsim.physics.frames import R_BE
from amsim.sensors import (
    _ACCEL,
    _BARO,
    _GPS,
    _GYRO,
    _MAG,
    _SENSORS,
    _WATER,
    _WATER_SURFACE,
    BOOT_CALIBRATION_S,
    BaroSample,
    GpsFix,
    GpsSample,
    ImuSample,
    Sensor,
    SensorConfig,
    Truth,
    _gauss_markov,
    _imu_step,
    _mag_sample,
    _ticks,
    isa_altitude_m,
    isa_pressure_hpa,
    isa_temperature_degC,
)

_NO_FIX_ACC_M = 1e6  # a failed receiver's accuracy (m, m/s): finite, for GPS_RAW_INT
_SENSOR_OF = {Unit.GYRO: Sensor.GYRO, Unit.ACCEL: Sensor.ACCEL, Unit.MAG: Sensor.MAG,
              Unit.BARO: Sensor.BARO, Unit.GPS: Sensor.GPS}


class Navigation:
    """The robot's sensors and its estimator, stepped once per vehicle update.

    Parameters
    ----------
    config : SensorConfig
        Seed, perfect or not, the specs and the estimator gains.
    params : Params
        The robot's parameters (gravity for the estimator).

    Attributes
    ----------
    estimate : ndarray
        The estimator's 16-vector (the truth's layout; ``== truth.x`` when perfect).
    imu, baro, gps : ImuSample, BaroSample, GpsSample
        The latest readings.
    water_detected : bool
        The water detector's latest reading.
    healthy : dict[Sensor, bool]
        Per sensor: delivering fresh samples (and, for the GPS, a 3D fix).
    samples : dict[Sensor, int]
        How many samples each sensor has produced (rates are checked with it).
    """

    def __init__(self, config: SensorConfig, params: Params) -> None:
        self.config = config
        self.specs = config.specs
        self.perfect = config.perfect
        self._rng = np.random.default_rng([int(config.seed), 0x5E45])
        s, rng = self.specs, self._rng
        g = params.air.g_m_s2
        sig, vr, sv = s.gps.sigma_h_m, s.gps.vertical_ratio, s.gps.velocity_sigma_m_s
        self._gps_sigma_m = np.array([sig, sig, sig * vr])
        self._gps_vel_sigma_m_s = np.array([sv, sv, sv * vr])
        self._period_rates = (s.gyro.rate_hz, s.baro.rate_hz, s.gps.rate_hz)
        self._rates_hz = {Sensor.GYRO: s.gyro.rate_hz, Sensor.ACCEL: s.accel.rate_hz,
                          Sensor.MAG: s.mag.rate_hz, Sensor.BARO: s.baro.rate_hz,
                          Sensor.GPS: s.gps.rate_hz, Sensor.WATER: s.water.rate_hz}
        if self.perfect:
            zero3 = np.zeros(3)
            self._accel_bias, gyro_bias, self._mag_offset = zero3, zero3.copy(), zero3.copy()
            self._baro_offset, baro_drift, self._temp_offset = 0.0, 0.0, 0.0
        else:
            self._accel_bias = s.accel.bias_sigma_m_s2 * rng.standard_normal(3)
            gyro_bias = s.gyro.bias_sigma_rad_s * rng.standard_normal(3)
            self._mag_offset = s.mag.offset_sigma_gauss * rng.standard_normal(3)
            gps_err = rng.standard_normal(3)  # in units of the per-axis sigma
            lo, hi = s.baro.offset_range_hpa
            self._baro_offset = float(np.clip(s.baro.offset_mean_hpa + s.baro.offset_sigma_hpa
                                              * rng.standard_normal(), lo, hi))
            baro_drift = s.baro.drift_sigma_hpa * float(rng.standard_normal())
            self._temp_offset = s.baro.temperature_sigma_degC * float(rng.standard_normal())
        self._rng = npd.Normals(rng)  # the draws from here on, a block at a time (same stream)
        # the sampling's arrays: views of one block, the compiled period's (amsim.nav_period)
        B = self._B = np.zeros(npd.N_B)
        part = self._part
        self._bias_row = part(npd.O_BIAS, (*gyro_bias, *self._accel_bias))  # gyro bias: [0:3]
        self._imu_noise = part(npd.O_NOISE, [s.gyro.noise_rad_s] * 3 + list(s.accel.noise_m_s2))
        self._imu_lsb = part(npd.O_LSB, [s.gyro.lsb_rad_s] * 3 + [s.accel.lsb_m_s2] * 3)
        self._imu_range = part(npd.O_RANGE, [s.gyro.range_rad_s] * 3 + [s.accel.range_m_s2] * 3)
        self._field_ned = part(npd.O_FIELD, s.mag.field_ned_gauss)
        self._mag_offset = part(npd.O_MAG_OFFSET, self._mag_offset)
        # the noise processes' state: baro drift (hPa), GPS error (in sigmas)
        self._W = part(npd.O_W, (baro_drift, *(np.zeros(3) if self.perfect else gps_err)))
        self._last_s = part(npd.O_LAST_S, [-math.inf] * len(_SENSORS))  # the last sample's time
        self._rates = part(npd.O_RATES, [s.gyro.rate_hz, s.gyro.rate_hz, s.mag.rate_hz,
                                         s.baro.rate_hz, s.gps.rate_hz, s.water.rate_hz])
        b, o = s.baro, npd.O_P
        for i, v in ((npd.P_MAG_NOISE, s.mag.noise_gauss), (npd.P_MAG_LSB, s.mag.lsb_gauss),
                     (npd.P_MAG_RANGE, s.mag.range_gauss), (npd.P_BARO_RATE, b.rate_hz),
                     (npd.P_DRIFT_SIGMA, b.drift_sigma_hpa), (npd.P_DRIFT_TAU, b.drift_tau_s),
                     (npd.P_BARO_OFFSET, self._baro_offset), (npd.P_BARO_NOISE, b.noise_hpa),
                     (npd.P_BARO_LSB, b.lsb_hpa), (npd.P_TEMP_OFFSET, self._temp_offset),
                     (npd.P_TEMP_LSB, b.temperature_lsb_degC), (npd.P_GPS_RATE, s.gps.rate_hz),
                     (npd.P_GPS_TAU, s.gps.tau_s), (npd.P_GB_TAU, s.gyro.bias_tau_s),
                     (npd.P_GB_SIGMA, s.gyro.bias_sigma_rad_s)):
            B[o + i] = v
        part(o + npd.P_GPS_SIG, self._gps_sigma_m)
        part(o + npd.P_GPS_VSIG, self._gps_vel_sigma_m_s)
        self._kk = np.zeros(12, dtype=np.int64)
        self._scratch3, self._scratch6 = np.empty(3), np.empty(6)
        self._imu_bufs = (np.empty(6), np.empty(6))
        self._gm_cache: dict[int, tuple[float, float]] = {}
        self._no_noise = np.zeros(6)
        self._gps_acc = ((0.0, 0.0, 0.0) if self.perfect else
                         (math.sqrt(2.0) * sig, sig * vr, sv))
        self._imu_prev: np.ndarray | None = None  # gyro p q r, accel fx fy fz of the last update
        self._call = EntryPoints()  # the compiled sampling (amsim.compiled)
        self._fns = npd.EntryPointsOfPeriod()
        self.truth: Truth | None = None
        self.time_s = -math.inf
        self.estimator = ComplementaryEstimator(config.gains, g, self._field_ned)
        self.estimate = np.zeros(ix.N_STATE)
        self.imu = ImuSample(0.0, np.array([0.0, 0.0, -g]), np.zeros(3), self._field_ned.copy())
        self.baro = BaroSample(0.0, isa_pressure_hpa(0.0), isa_temperature_degC(0.0))
        self.gps = GpsSample(0.0, 0.0, 0.0, 0.0, np.zeros(3), GpsFix.NO_FIX, 0, 65535, 65535,
                             math.inf, math.inf, math.inf)
        self.water_detected = False
        self.failures = Failures(config.seed)  # the vehicle's (amsim.failures)
        self.water_fail = 0  # SIM_WTR_FAIL: 0 ok, 1 off, 2 stuck, 4 wrong
        self._n = np.zeros(len(_SENSORS), dtype=np.int64)  # samples produced, per sensor

    def _part(self, offset: int, values) -> np.ndarray:
        """``values`` into the block at ``offset``; the view of them."""
        view = self._B[offset:offset + len(values)]
        view[:] = values
        return view

    def set_params(self, params: Params) -> None:
        """Use ``params`` from the next update on: the estimator's gravity is ``AIR_G``."""
        self.estimator.set_gravity(params.air.g_m_s2)
        self.water_fail = int(params.sim.water_fail)

    def step(self, plant, dt_s: float) -> None:
        """One control period: the plant's truth after ``dt_s`` and, resting on the surface
        (``plant.in_contact``, a plant signal), the map's height under the estimate (the
        ground-contact constraint, docs/sensors.md)."""
        xe, prev = self.estimate, self.truth
        contact_d_m = (plant.world.surface_at(float(xe[ix.N]), float(xe[ix.E]))[1]
                       if plant.in_contact else None)
        if (prev is not None and prev.v_ned_m_s is not None and not self.perfect
                and not self.failures.active):
            # Truth.of_plant's truth, its kinematics computed in the compiled period
            x = plant.x.copy()
            kind, surf_d = plant.surface_under(float(x[ix.N]), float(x[ix.E]))
            truth = Truth.made(plant.time_s, x, np.empty(3), kind is _WATER_SURFACE,
                               float(surf_d), plant.origin, np.empty((3, 3)), np.empty(3))
            self._update_compiled(truth, contact_d_m,
                                  (prev.v_ned_m_s, float(dt_s), float(plant.params.air.g_m_s2)))
            return
        self.update(Truth.of_plant(plant, prev, dt_s, self._call), contact_d_m)

    # ------------------------------------------------------------------ update
    def update(self, truth: Truth, contact_d_m: float | None = None) -> None:
        """Emit every sensor sample due in ``(last update, truth.time_s]`` and step the
        estimator. The first call samples every sensor once at ``truth.time_s``.

        The gyro samples of one update are interpolated linearly between the last truth and
        this one (the specific force is already the update's mean); the slower sensors
        sample this update's truth (a zero-order hold of at most one 20 ms update).
        ``contact_d_m``: the surface the vehicle rests on (NED down, m), see ``estimator.step``.

        After the first call, with noisy sensors, no failure and the truth's kinematics at
        hand (:meth:`Truth.of_plant`), the period is one compiled call
        (:mod:`amsim.nav_period`: the same operations in the same order as here)."""
        if (self.truth is not None and not self.perfect and not self.failures.active
                and truth.R_be is not None and truth.v_ned_m_s is not None):
            self._update_compiled(truth, contact_d_m)
        else:
            self._update_python(truth, contact_d_m)

    def _update_python(self, truth: Truth, contact_d_m: float | None) -> None:
        """:meth:`update` step by step: the first call, perfect sensors, failures."""
        t0, t1 = self.time_s, truth.time_s
        first = self.truth is None
        s, rng, perfect = self.specs, self._rng, self.perfect
        x, call = truth.x, self._call
        R = (R_BE(x[ix.ROLL], x[ix.PITCH], x[ix.YAW]) if truth.R_be is None
             else np.ascontiguousarray(truth.R_be))  # (C order: a compiled entry point's)
        imu_now = np.empty(6)
        imu_now[0:3] = x[ix.RATES]
        imu_now[3:6] = truth.accel_b_m_s2
        # --- accelerometer + gyro (same ODR, one compiled pass over this update's samples)
        # and compass; one draw of random numbers for both
        rate = s.gyro.rate_hz
        k0, k1 = _ticks(t0, t1, rate)
        n_imu = k1 - k0
        m0, m1 = _ticks(t0, t1, s.mag.rate_hz)
        imu_mean = mag_b = None
        imu = self.imu
        acc, gyro, mag, t_imu = imu.accel_b_m_s2, imu.gyro_b_rad_s, imu.mag_b_gauss, imu.time_s
        z = self._no_noise if perfect else rng.standard_normal(6 * n_imu + 6)
        if n_imu > 0:
            a_gm, b_gm = (1.0, 0.0) if perfect else self._gm_coefficients(n_imu)
            imu_mean, last = np.empty(6), np.empty(6)
            call(_imu_step, self._imu_prev if self._imu_prev is not None else imu_now, imu_now,
                 float(t0), float(t1), int(k0), int(k1), float(rate), bool(first),
                 not perfect, self._bias_row, float(a_gm), float(b_gm), self._imu_noise,
                 self._imu_lsb, self._imu_range, z, imu_mean, last)
            t_imu = self._count(_GYRO, k0, k1, rate)
            self._count(_ACCEL, k0, k1, rate)
            acc, gyro = last[3:6], last[0:3]
            if self.failures.active:
                imu_mean, acc, gyro = self._faulty_imu(imu_mean, acc, gyro)
        self._imu_prev = imu_now
        if m1 > m0:
            mag_b = np.empty(3)
            call(_mag_sample, R, self._field_ned, self._mag_offset, float(s.mag.noise_gauss),
                 float(s.mag.lsb_gauss), float(s.mag.range_gauss), z[-3:], not perfect, mag_b)
            self._count(_MAG, m0, m1, s.mag.rate_hz)
            if self.failures.active:
                mag_b = self.failures.corrupt(Unit.MAG, mag_b)
            mag = mag if mag_b is None else mag_b
        if n_imu > 0 or mag_b is not None:
            self.imu = ImuSample(t_imu, acc, gyro, mag)
        # --- barometer
        b = s.baro
        k0, k1 = _ticks(t0, t1, b.rate_hz)
        baro_alt_m = None
        if k1 > k0:
            alt = truth.origin.alt_m - x[ix.D]
            press = isa_pressure_hpa(alt)
            temp = isa_temperature_degC(alt)
            if not perfect:
                z = rng.standard_normal(2)
                W = self._W
                W[npd.W_DRIFT] = _gauss_markov(float(W[npd.W_DRIFT]), b.drift_sigma_hpa,
                                               b.drift_tau_s, (k1 - k0) / b.rate_hz, float(z[0]))
                press += self._baro_offset + float(W[npd.W_DRIFT]) + b.noise_hpa * float(z[1])
                press = round(press / b.lsb_hpa) * b.lsb_hpa
                temp = round((temp + self._temp_offset) / b.temperature_lsb_degC) \
                    * b.temperature_lsb_degC
            t_b = self._count(_BARO, k0, k1, b.rate_hz)
            faulty = (self.failures.corrupt(Unit.BARO, np.array([press])) if self.failures.active
                      else (press,))
            baro_alt_m = None if faulty is None else isa_altitude_m(float(faulty[0]))
            self.baro = self.baro if faulty is None else BaroSample(t_b, float(faulty[0]), float(temp))
        baro_interval_s = (k1 - k0) / b.rate_hz
        gps_ned, gps_vel, gps_interval_s = self._sample_gps(truth, R, t0, t1)
        self._sample_water(truth, t0, t1)
        # --- estimator: a sensor flagged failed is no longer fused (the IMU has no spare)
        if self.failures.active:
            mag_b, baro_alt_m, gps_ned, gps_vel = self._fused(mag_b, baro_alt_m, gps_ned, gps_vel)
        if perfect:
            self.estimate = x.copy()
        else:
            est = self.estimator
            if first:
                est.initialise(truth, *self._boot_calibration(truth, mag_b, gps_ned))
                self.estimate = est.state(x[ix.ROTORS])
            else:
                self.estimate = est.step(t1 - t0, imu_mean, mag_b, gps_ned, gps_vel, baro_alt_m,
                                         gps_interval_s, baro_interval_s, x[ix.ROTORS], contact_d_m)
        self.truth = truth
        self.time_s = t1

    def _update_compiled(self, truth: Truth, contact_d_m: float | None,
                         kin: tuple | None = None) -> None:
        """:meth:`update` in one compiled call (:mod:`amsim.nav_period`); ``kin``: (the last
        NED velocity, dt, g) when the call computes the truth's kinematics into its arrays."""
        t0, t1, kk, fns, B = float(self.time_s), float(truth.time_s), self._kk, self._fns, self._B
        if fns.due is None:  # the compiled entry points, for these argument types
            fns.due = compiled(npd.due, (t0, t1, B, kk))
        z = self._rng.take(fns.due(t0, t1, B, kk))
        k0, k1, _, _, m0, m1, b0, b1, g0, g1, w0, w1 = kk.tolist()
        n_imu, has_mag, has_gps = k1 - k0, m1 > m0, g1 > g0
        prev, (buf0, buf1) = self._imu_prev, self._imu_bufs
        now = buf0 if prev is not buf0 else buf1
        last = np.empty(6) if n_imu > 0 else self._scratch6
        mag = np.empty(3) if has_mag else self._scratch3
        if has_gps:
            gps_ned, gps_vel = np.empty(3), np.empty(3)
        else:
            gps_ned = gps_vel = self._scratch3
        est, x, E = np.empty(ix.N_STATE), truth.x, self.estimator
        v_prev, dt_s, g = (truth.v_ned_m_s, 0.0, 0.0) if kin is None else kin
        args = (x, truth.accel_b_m_s2, truth.R_be, truth.v_ned_m_s, kin is not None, v_prev,
                dt_s, g, now if prev is None else prev, now, t0, t1, kk, z, B,
                float(truth.origin.alt_m), E._S, E.R, E._K, contact_d_m is not None,
                0.0 if contact_d_m is None else float(contact_d_m), self._n, last, mag, gps_ned,
                gps_vel, est)
        if fns.period is None:
            fns.period = compiled(npd.period, args)
        fns.period(*args)
        self._imu_prev = now
        gyro_hz, baro_hz, gps_hz = self._period_rates
        if n_imu > 0 or has_mag:
            old = self._imu
            parts = self._imu_parts if old is None else (  # (a sample of the Python path)
                old.time_s, np.concatenate((old.gyro_b_rad_s, old.accel_b_m_s2)), old.mag_b_gauss)
            self._imu, self._imu_parts = None, (
                (k1 - 1) / gyro_hz if n_imu > 0 else parts[0],
                last if n_imu > 0 else parts[1], mag if has_mag else parts[2])
        if b1 > b0:
            self._baro, self._baro_parts = None, ((b1 - 1) / baro_hz,
                                                  *B[npd.O_BARO:npd.O_BARO + 2].tolist())
        if has_gps:
            self._gps, self._gps_parts = None, ((g1 - 1) / gps_hz, truth.origin, gps_ned,
                                                gps_vel)
        if w1 > w0:
            self._detect_water(truth)
        self.estimate = est
        self.truth = truth
        self.time_s = truth.time_s

    def _faulty_imu(self, mean: np.ndarray, acc: np.ndarray, gyro: np.ndarray):
        """The IMU's readings with the gyro's and accelerometer's failures (off reads 0)."""
        f, mean = self.failures, mean.copy()
        out = []
        for unit, sl, last in ((Unit.GYRO, slice(0, 3), gyro), (Unit.ACCEL, slice(3, 6), acc)):
            m, v = f.corrupt(unit, mean[sl], 0), f.corrupt(unit, last, 1)
            mean[sl] = 0.0 if m is None else m
            out.append(np.zeros(3) if v is None else v)
        return mean, out[1], out[0]

    def _sample_gps(self, truth: Truth, R: np.ndarray, t0: float, t1: float):
        """The GPS fixes due in ``(t0, t1]``: (position NED, velocity NED, interval) for the
        estimator (None, None when none is due or the receiver failed)."""
        g_s, x = self.specs.gps, truth.x
        k0, k1 = _ticks(t0, t1, g_s.rate_hz)
        gps_ned = gps_vel = None
        if k1 > k0:
            gps_vel = R @ x[ix.VEL_B] if truth.v_ned_m_s is None else truth.v_ned_m_s.copy()
            gps_ned = x[ix.POS].copy()
            if not self.perfect:
                z = self._rng.standard_normal(6)
                err = self._W[npd.W_GPS:npd.W_GPS + 3]
                err[:] = _gauss_markov(err, 1.0, g_s.tau_s, (k1 - k0) / g_s.rate_hz, z[0:3])
                gps_ned += self._gps_sigma_m * err
                gps_vel += self._gps_vel_sigma_m_s * z[3:6]
            gps_ned, gps_vel = self._faulty_gps(gps_ned, gps_vel)
        if gps_ned is not None:
            lat, lon, alt = truth.origin.lla_from_ned(float(gps_ned[0]), float(gps_ned[1]),
                                                      float(gps_ned[2]))
            t_g = self._count(_GPS, k0, k1, g_s.rate_hz)
            self.gps = GpsSample(t_g, lat, lon, alt, gps_vel, GpsFix.FIX_3D,
                                 g_s.satellites, round(g_s.hdop * 100), round(g_s.vdop * 100),
                                 *self._gps_acc)
        elif k1 > k0:  # a failed GPS: no fix (accuracies: the most GPS_RAW_INT's fields say)
            self.gps = GpsSample(t1, 0.0, 0.0, 0.0, np.zeros(3), GpsFix.NO_FIX, 0, 65535, 65535,
                                 _NO_FIX_ACC_M, _NO_FIX_ACC_M, _NO_FIX_ACC_M)
        return gps_ned, gps_vel, (k1 - k0) / g_s.rate_hz

    def _sample_water(self, truth: Truth, t0: float, t1: float) -> None:
        """The water detector's readings due in ``(t0, t1]``; SIM_WTR_FAIL: off never
        detects, stuck keeps its reading, wrong is inverted."""
        w = self.specs.water
        k0, k1 = _ticks(t0, t1, w.rate_hz)
        if k1 > k0:
            self._detect_water(truth)
            self._count(_WATER, k0, k1, w.rate_hz)

    def _detect_water(self, truth: Truth) -> None:
        """One reading of the water detector."""
        wet = bool(truth.surface_is_water
                   and truth.surface_d_m - truth.x[ix.D] <= self.specs.water.immersion_m)
        fail = self.water_fail
        self.water_detected = (wet if fail == 0 else False if fail == 1
                               else self.water_detected if fail == 2 else not wet if fail == 4
                               else wet)

    def _fused(self, mag_b, baro_alt_m, gps_ned, gps_vel):
        """What the estimator still takes: nothing from a failed compass, barometer or GPS
        (their health check flags them at once; docs/failures.md)."""
        f = self.failures
        return (None if f.failed(Unit.MAG) else mag_b, None if f.failed(Unit.BARO) else baro_alt_m,
                *((None, None) if f.failed(Unit.GPS) else (gps_ned, gps_vel)))

    def _faulty_gps(self, ned: np.ndarray, vel: np.ndarray):
        """The GPS's position and velocity with its failure (off: None, None)."""
        f = self.failures
        ned2, vel2 = f.corrupt(Unit.GPS, ned, 0), f.corrupt(Unit.GPS, vel, 1)
        if ned2 is None:
            return None, None
        if vel2 is not None and f.kind(Unit.GPS).name == "WRONG":
            vel2 = vel  # a wrong position, the velocity still right
        return ned2, vel2

    def _boot_calibration(self, truth: Truth, mag_b: np.ndarray, gps_ned: np.ndarray
                          ) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """What the autopilot averaged at rest before t = 0 (``BOOT_CALIBRATION_S``): the
        accelerometer (its bias stays, the noise averages down) and the ground pressure."""
        s, rng = self.specs, self._rng
        n_imu = BOOT_CALIBRATION_S * s.accel.rate_hz
        accel = (truth.accel_b_m_s2 + self._accel_bias
                 + self._imu_noise[3:6] / math.sqrt(n_imu) * rng.standard_normal(3))
        alt = truth.origin.alt_m - truth.x[ix.D]
        n_baro = BOOT_CALIBRATION_S * s.baro.rate_hz
        press = (isa_pressure_hpa(alt) + self._baro_offset + float(self._W[npd.W_DRIFT])
                 + s.baro.noise_hpa / math.sqrt(n_baro) * float(rng.standard_normal()))
        return accel, mag_b, gps_ned, isa_altitude_m(press)

    def _gm_coefficients(self, n: int) -> tuple[float, float]:
        """Gauss–Markov step of the gyro bias over ``n`` IMU samples (cached per ``n``)."""
        c = self._gm_cache.get(n)
        if c is None:
            g = self.specs.gyro
            a = math.exp(-n / g.rate_hz / g.bias_tau_s)
            c = self._gm_cache[n] = (a, g.bias_sigma_rad_s * math.sqrt(1.0 - a * a))
        return c

    def _count(self, i: int, k0: int, k1: int, rate_hz: float) -> float:
        """Book samples ``k0..k1-1`` of sensor ``i``; the time of the last one."""
        self._n[i] += k1 - k0
        t = self._last_s[i] = (k1 - 1) / rate_hz
        return t

    # the latest samples, made when read (the compiled period keeps only their parts)
    @property
    def imu(self) -> ImuSample:
        """The latest accelerometer, gyro and compass readings."""
        sample = self._imu
        if sample is None:
            t_s, last, mag = self._imu_parts  # last: gyro p q r, accel x y z
            sample = self._imu = ImuSample(t_s, last[3:6], last[0:3], mag)
        return sample

    @imu.setter
    def imu(self, sample: ImuSample) -> None:
        self._imu = sample

    @property
    def baro(self) -> BaroSample:
        """The latest barometer reading."""
        sample = self._baro
        if sample is None:
            sample = self._baro = BaroSample(*self._baro_parts)
        return sample

    @baro.setter
    def baro(self, sample: BaroSample) -> None:
        self._baro = sample

    @property
    def gps(self) -> GpsSample:
        """The latest GPS solution."""
        sample = self._gps
        if sample is None:
            t_g, origin, ned, vel = self._gps_parts
            lat, lon, alt = origin.lla_from_ned(float(ned[0]), float(ned[1]), float(ned[2]))
            g_s = self.specs.gps
            sample = self._gps = GpsSample(t_g, lat, lon, alt, vel, GpsFix.FIX_3D, g_s.satellites,
                                           round(g_s.hdop * 100), round(g_s.vdop * 100),
                                           *self._gps_acc)
        return sample

    @gps.setter
    def gps(self, sample: GpsSample) -> None:
        self._gps = sample

    @property
    def samples(self) -> dict[Sensor, int]:
        """How many samples each sensor has produced."""
        return dict(zip(_SENSORS, self._n.tolist(), strict=True))

    @property
    def healthy(self) -> dict[Sensor, bool]:
        """Per sensor: a sample within its last five periods (GPS: and a 3D fix)."""
        rates, last_s = self._rates_hz, self._last_s.tolist()
        out = {s: self.time_s - last_s[i] <= 5.0 / rates[s] for i, s in enumerate(_SENSORS)}
        out[Sensor.GPS] = out[Sensor.GPS] and self.gps.fix_type is GpsFix.FIX_3D
        for unit in self.failures.active_sensors():  # a failed sensor is flagged unhealthy
            out[_SENSOR_OF[unit]] = False
        if self.water_fail:
            out[Sensor.WATER] = False
        return out

    @property
    def velocity_ned_m_s(self) -> np.ndarray:
        """The estimated velocity in NED (m/s); computed once per estimate (each update makes
        a new one), so several telemetry messages of a tick share it (do not modify it)."""
        e = self.estimate
        memo = self.__dict__.get("_v_ned_memo")
        if memo is not None and memo[0] is e:
            return memo[1]
        v = R_BE(e[ix.ROLL], e[ix.PITCH], e[ix.YAW]) @ e[ix.VEL_B]
        self._v_ned_memo = (e, v)
        return v
