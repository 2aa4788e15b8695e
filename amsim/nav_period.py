"""One control period of :class:`amsim.navigation.Navigation`, compiled: every sensor due,
its counter and the estimator step in one call (docs/sensors.md).

:meth:`Navigation.update` takes this path once the run has started, with noisy sensors and
no failure: :func:`due` finds the samples of each sensor in ``(t0, t1]`` and how many normal
draws they take, the caller draws them in one ``standard_normal`` call (NumPy's Generator
fills an array draw after draw, so the stream is the one the per-sensor draws gave), and
:func:`period` does what the Python path does, operation for operation and in its order: the
IMU (:func:`amsim.sensors._imu_step`), the compass (:func:`amsim.sensors._mag_sample`), the
barometer and the GPS (their Gauss–Markov steps, noise and quantisation as
:meth:`Navigation.update` writes them), then :func:`amsim.estimator._step`.

With ``kin`` it also computes the truth's kinematics first (:func:`amsim.sensors._kinematics`,
into the truth's arrays), as :meth:`amsim.sensors.Truth.of_plant` does.

The period's draws ``z``: ``6 n`` IMU samples, 3 for the gyro bias' step, 3 for the compass,
then 2 for the barometer (drift, noise) when it is due, then 6 for the GPS (position error,
velocity noise) when it is due.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from amsim.estimator import _step
from amsim.physics import state as ix
from amsim.sensors import _imu_step, _kinematics, _mag_sample

# places in the 16-vector (module-level ints: numba freezes them as constants)
_XD, _XP, _XROTOR = ix.D, ix.P, ix.ROTOR0
# the parameters in the block (offsets from O_P)
(P_MAG_NOISE, P_MAG_LSB, P_MAG_RANGE, P_BARO_RATE, P_DRIFT_SIGMA, P_DRIFT_TAU, P_BARO_OFFSET,
 P_BARO_NOISE, P_BARO_LSB, P_TEMP_OFFSET, P_TEMP_LSB, P_GPS_RATE, P_GPS_TAU, P_GB_TAU,
 P_GB_SIGMA) = range(15)
P_GPS_SIG, P_GPS_VSIG = 15, 18  # 3 each: the GPS's position and velocity sigmas per axis
N_P = 21
# the noise state (offsets from O_W): the barometer's drift (hPa), the GPS's error (sigmas)
W_DRIFT, W_GPS = 0, 1
# Navigation's block ``B``, one float64 array (it keeps views of the parts): the IMU's bias
# (gyro 0:3, accelerometer 3:6), noise, LSB and range per channel, the parameters, the
# Earth's field, the compass offset, the noise state, the time of each sensor's last sample,
# the IMU's mean over the period, the barometer's pressure, temperature and altitude, the
# tick rates (the accelerometer ticks with the gyro)
O_BIAS, O_NOISE, O_LSB, O_RANGE, O_P = 0, 6, 12, 18, 24
O_FIELD = O_P + N_P
O_MAG_OFFSET = O_FIELD + 3
O_W = O_MAG_OFFSET + 3
O_LAST_S = O_W + 4
O_MEAN = O_LAST_S + 6
O_BARO = O_MEAN + 6
O_RATES = O_BARO + 3
N_B = O_RATES + 6
# the ticks ``kk``: k0, k1 per sensor, in amsim.sensors._SENSORS' order
_GYRO, _ACCEL, _MAG, _BARO, _GPS, _WATER = range(6)


class Normals:
    """The navigation's standard normal draws from its ``Generator``, drawn ``BLOCK`` at a
    time: NumPy's Generator fills an array draw after draw (one scalar draw is one of them),
    so any sequence of :meth:`take` and :meth:`standard_normal` gives the numbers the
    Generator's own calls in that order give, without its per-call cost every period."""

    BLOCK = 1024

    def __init__(self, rng: np.random.Generator) -> None:
        self._rng = rng
        self._buf = np.empty(0)
        self._pos = 0

    def take(self, n: int) -> np.ndarray:
        """The next ``n`` draws, a view (read only: the caller does not keep it past the
        next draw)."""
        pos, buf = self._pos, self._buf
        if pos + n > buf.shape[0]:
            buf = self._buf = np.concatenate((buf[pos:], self._rng.standard_normal(
                max(self.BLOCK, n))))
            pos = 0
        self._pos = pos + n
        return buf[pos:pos + n]

    def standard_normal(self, size: int | None = None):
        """``Generator.standard_normal(size)``: a float, or a new array of ``size`` draws."""
        if size is None:
            return float(self.take(1)[0])
        return self.take(size).copy()


class EntryPointsOfPeriod:
    """:func:`due`'s and :func:`period`'s compiled entry points (:func:`amsim.compiled.compiled`)
    for a navigation's argument types, found on its first compiled period; found again
    after a copy or pickle."""

    def __init__(self) -> None:
        self.due = self.period = None

    def __getstate__(self) -> dict:
        return {}

    def __setstate__(self, state: dict) -> None:
        self.__init__()


@njit(cache=True)
def due(t0, t1, B, kk):
    """The samples of each sensor in ``(t0, t1]`` (``t0`` finite) into ``kk`` as k0, k1 pairs
    (:func:`amsim.sensors._ticks`' arithmetic); returns how many normal draws they take."""
    for i in range(6):
        r = B[O_RATES + i]
        kk[2 * i] = math.floor(t0 * r + 1e-6) + 1
        kk[2 * i + 1] = math.floor(t1 * r + 1e-6) + 1
    n = 6 * (kk[1] - kk[0]) + 6
    if kk[2 * _BARO + 1] > kk[2 * _BARO]:
        n += 2
    if kk[2 * _GPS + 1] > kk[2 * _GPS]:
        n += 6
    return n


@njit(cache=True)
def period(x, accel_b, R, v_ned, kin, v_prev, dt_s, g, imu_prev, imu_now, t0, t1, kk, z, B,
           alt0_m, S, R_est, K, has_contact, contact_d, counts, last, mag, gps_ned, gps_vel, est):
    """The period's samples and the estimator step (the module docstring); writes the IMU's
    last sample, the compass, the GPS's position and velocity, the estimate (``est``), in
    ``B`` the noise state, the IMU's mean, the barometer's reading and the times of the last
    samples, and books the samples in ``counts``."""
    if kin:  # the truth's kinematics (Truth.of_plant)
        R2, v2, f2 = _kinematics(x, v_prev, True, dt_s, g)
        R[:, :] = R2
        v_ned[:] = v2
        accel_b[:] = f2
    P, W, mean = B[O_P:O_P + N_P], B[O_W:O_W + 4], B[O_MEAN:O_MEAN + 6]
    imu_now[0:3] = x[_XP:_XP + 3]
    imu_now[3:6] = accel_b
    k0, k1 = kk[0], kk[1]
    n = k1 - k0
    m = 6 * n + 6
    if n > 0:
        a_gm = math.exp(-n / B[O_RATES] / P[P_GB_TAU])  # Navigation._gm_coefficients
        b_gm = P[P_GB_SIGMA] * math.sqrt(1.0 - a_gm * a_gm)
        _imu_step(imu_prev, imu_now, t0, t1, k0, k1, B[O_RATES], False, True,
                  B[O_BIAS:O_BIAS + 6], a_gm, b_gm, B[O_NOISE:O_NOISE + 6], B[O_LSB:O_LSB + 6],
                  B[O_RANGE:O_RANGE + 6], z[:m], mean, last)
    has_mag = kk[2 * _MAG + 1] > kk[2 * _MAG]
    if has_mag:
        _mag_sample(R, B[O_FIELD:O_FIELD + 3], B[O_MAG_OFFSET:O_MAG_OFFSET + 3], P[P_MAG_NOISE],
                    P[P_MAG_LSB], P[P_MAG_RANGE], z[m - 3:m], True, mag)
    nb = kk[2 * _BARO + 1] - kk[2 * _BARO]
    baro_alt = 0.0
    if nb > 0:
        alt = alt0_m - x[_XD]
        press = 1013.25 * (1.0 - 2.25577e-5 * alt) ** 5.25588  # sensors.isa_pressure_hpa
        temp = 15.0 - 6.5e-3 * alt  # sensors.isa_temperature_degC
        a = math.exp(-(nb / P[P_BARO_RATE]) / P[P_DRIFT_TAU])  # sensors._gauss_markov
        W[W_DRIFT] = a * W[W_DRIFT] + P[P_DRIFT_SIGMA] * math.sqrt(1.0 - a * a) * z[m]
        press += P[P_BARO_OFFSET] + W[W_DRIFT] + P[P_BARO_NOISE] * z[m + 1]
        press = np.rint(press / P[P_BARO_LSB]) * P[P_BARO_LSB]
        temp = np.rint((temp + P[P_TEMP_OFFSET]) / P[P_TEMP_LSB]) * P[P_TEMP_LSB]
        baro_alt = (1.0 - (press / 1013.25) ** (1.0 / 5.25588)) / 2.25577e-5  # isa_altitude_m
        B[O_BARO], B[O_BARO + 1], B[O_BARO + 2] = press, temp, baro_alt
        m += 2
    ng = kk[2 * _GPS + 1] - kk[2 * _GPS]
    if ng > 0:
        a = math.exp(-(ng / P[P_GPS_RATE]) / P[P_GPS_TAU])
        c = 1.0 * math.sqrt(1.0 - a * a)
        for i in range(3):
            W[W_GPS + i] = a * W[W_GPS + i] + c * z[m + i]
            gps_ned[i] = x[i] + P[P_GPS_SIG + i] * W[W_GPS + i]
            gps_vel[i] = v_ned[i] + P[P_GPS_VSIG + i] * z[m + 3 + i]
    for i in range(6):
        if kk[2 * i + 1] > kk[2 * i]:
            counts[i] += kk[2 * i + 1] - kk[2 * i]
            B[O_LAST_S + i] = (kk[2 * i + 1] - 1) / B[O_RATES + i]
    _step(S, R_est, K, t1 - t0, mean, n > 0, mag, has_mag, gps_ned, gps_vel, ng > 0, baro_alt,
          nb > 0, ng / P[P_GPS_RATE], nb / P[P_BARO_RATE], has_contact, contact_d,
          x[_XROTOR:_XROTOR + 4], est)
