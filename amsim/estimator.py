"""A simple estimator: complementary filters for attitude and position (docs/sensors.md).

Attitude is a rotation matrix ``R`` (body FRD → NED) integrated from the bias-corrected
gyro and pulled towards two references, Mahony-style (proportional on the attitude error,
integral into a gyro-bias estimate):

* **tilt** (roll, pitch) from the accelerometer, compensated for the robot's own
  acceleration by the GPS velocity, as ArduPilot's DCM does: between two GPS fixes the
  rotated specific force integrates to ``F_imu = ∫ R f dt``, which should equal
  ``F_gps = Δv_gps − g Δt``. The small rotation taking ``F_gps`` to ``F_imu`` is the tilt
  error ``ε = F_gps × F_imu / (|F_gps| |F_imu|)`` (north, east components). A plain
  "accelerometer points down" filter would be wrong whenever a quadrotor accelerates: its
  accelerometer then reads thrust along −z_B whatever the tilt.
* **yaw** from the compass: the heading of ``R m_b`` minus the field's heading.

Each correction rotates ``R ← exp(−k_P Δt [ε×]) R`` (``k_P = 1/τ``) and feeds the bias
``b_g += k_I Δt Rᵀε`` (``k_I = 1 / (τ τ_b)``).

Position and velocity, per NED axis, are the third-order complementary filter of
ArduPilot's former ``AP_InertialNav``: predicted with the accelerometer rotated to NED plus
gravity, corrected at each measurement ``z`` (GPS north/east, barometric altitude down)
with ``e = z − p̂``: ``p̂ += k1 T e``, ``v̂ += k2 T e``, ``â += k3 T e`` where
``k1 = 3/τ, k2 = 3/τ², k3 = 1/τ³`` (a triple pole at ``−1/τ``), ``T`` the measurement
interval, ``τ`` 2.5 s horizontally (ArduPilot's INAV_TC_XY) and 2 s vertically (faster than
INAV_TC_Z = 5 s, so the ADXL345's few-mg bias costs centimetres, not a metre, in a climb).
The horizontal velocity is also pulled to the GPS (Doppler) velocity with ``τ_v = 1 s``.

While the robot rests on a surface (its land detector says so: on the ground or afloat) the
vertical channel obeys the ground-contact constraint, as real estimators use one (PX4
EKF2's zero-velocity update at rest, ArduPilot re-zeroing the barometer while it sits
disarmed, ``AP_Baro::update_calibration``): the
altitude is the surface's height under the estimated position, the vertical velocity is
zero, and the barometer's reference follows the surface (``τ_z``) instead of moving the
altitude, so its drift does not wind up the acceleration correction and the climb after a
takeoff starts from the surface.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from amsim.physics import air
from amsim.physics import state as ix
from amsim.physics.frames import R_BE, ssa

# places in the truth's 16-vector (module-level ints: numba freezes them as constants)
_XN, _XROLL, _XPITCH, _XYAW, _XU, _XP, _XROTOR = (ix.N, ix.ROLL, ix.PITCH, ix.YAW, ix.U, ix.P,
                                                   ix.ROTOR0)


@dataclass(frozen=True)
class EstimatorGains:
    """Time constants of the complementary filters (s)."""

    tilt_tau_s: float = 5.0
    yaw_tau_s: float = 2.0
    gyro_bias_tau_s: float = 20.0
    xy_tau_s: float = 2.5
    z_tau_s: float = 2.0
    gps_velocity_tau_s: float = 1.0


# the estimator's scalar state, one float64 array (compiled kernel below)
_BG, _RATE, _P, _V, _AC, _PSI, _FNED, _SFI, _SFT, _VGP, _HAS_VGP, _H0, _D0 = (
    0, 3, 6, 9, 12, 15, 16, 19, 22, 23, 26, 27, 28)
_N_S = 29


@njit(cache=True)
def _rotate(R, v0, v1, v2, left):
    """``R ← exp([v×]) R`` (left) or ``R ← R exp([v×])`` (Rodrigues), in place."""
    th2 = v0 * v0 + v1 * v1 + v2 * v2
    if th2 < 1e-12:
        a, b = 1.0, 0.5
    else:
        th = math.sqrt(th2)
        a, b = math.sin(th) / th, (1.0 - math.cos(th)) / th2
    E = np.empty((3, 3))
    E[0, 0] = 1.0 - b * (v1 * v1 + v2 * v2)
    E[0, 1] = -a * v2 + b * v0 * v1
    E[0, 2] = a * v1 + b * v0 * v2
    E[1, 0] = a * v2 + b * v0 * v1
    E[1, 1] = 1.0 - b * (v0 * v0 + v2 * v2)
    E[1, 2] = -a * v0 + b * v1 * v2
    E[2, 0] = -a * v1 + b * v0 * v2
    E[2, 1] = a * v0 + b * v1 * v2
    E[2, 2] = 1.0 - b * (v0 * v0 + v1 * v1)
    out = E @ R if left else R @ E
    R[:, :] = out


@njit(cache=True)
def _renormalise(R):
    """Re-orthonormalise the rotation's rows against rounding (Premerlani & Bizard, DCM)."""
    x, y = R[0].copy(), R[1].copy()
    err = x @ y
    x2 = x - 0.5 * err * y
    y2 = y - 0.5 * err * x
    z2 = np.array([x2[1] * y2[2] - x2[2] * y2[1], x2[2] * y2[0] - x2[0] * y2[2],
                   x2[0] * y2[1] - x2[1] * y2[0]])
    R[0] = 0.5 * (3.0 - x2 @ x2) * x2
    R[1] = 0.5 * (3.0 - y2 @ y2) * y2
    R[2] = 0.5 * (3.0 - z2 @ z2) * z2


@njit(cache=True)
def _ssa(a):
    a = (a + math.pi) % (2.0 * math.pi) - math.pi
    return a - 2.0 * math.pi if a >= math.pi else a


@njit(cache=True)
def _vertical(S, K, has_baro, baro_alt, baro_T, has_contact, contact_d):
    """The down axis' corrections: the barometer in the air; on a surface the ground-contact
    constraint, the barometer re-zeroed against the surface instead."""
    if has_baro and has_contact:
        # its reference follows the surface with tau_z instead of moving the altitude
        S[_H0] -= K[13] * baro_T * ((S[_D0] - (baro_alt - S[_H0])) - contact_d)
    elif has_baro:
        e = (S[_D0] - (baro_alt - S[_H0])) - S[_P + 2]
        S[_P + 2] += K[7] * baro_T * e
        S[_V + 2] += K[8] * baro_T * e
        S[_AC + 2] += K[9] * baro_T * e
    if has_contact:
        # on the surface the height is the surface's and nothing moves vertically (a
        # zero-velocity update on the down axis)
        S[_P + 2] = contact_d
        S[_V + 2] = 0.0


@njit(cache=True)
def _step(S, R, K, dt, imu, has_imu, mag, has_mag, gps_ned, gps_vel, has_gps, baro_alt,
          has_baro, gps_T, baro_T, has_contact, contact_d, rotors, out):
    """One estimator step (see the module docstring); writes the 16-vector into ``out``.

    ``K``: kp_tilt, kp_yaw, ki_tilt, ki_yaw, k1..k3 xy, k1..k3 z, 1/tau_v, g, field heading,
    1/tau_z.
    """
    g = K[11]
    if has_imu:
        for i in range(3):
            S[_RATE + i] = imu[i] - S[_BG + i]
        _rotate(R, S[_RATE] * dt, S[_RATE + 1] * dt, S[_RATE + 2] * dt, False)
        S[_FNED:_FNED + 3] = R @ imu[3:6]
    for i in range(3):
        a = S[_FNED + i] + S[_AC + i] + (g if i == 2 else 0.0)
        S[_P + i] += (S[_V + i] + 0.5 * dt * a) * dt
        S[_V + i] += a * dt
        S[_SFI + i] += S[_FNED + i] * dt
    S[_SFT] += dt
    c0 = c1 = c2 = 0.0
    b0 = b1 = b2 = 0.0
    if has_gps:
        T = S[_SFT]
        if S[_HAS_VGP] > 0.0 and T > 0.0:
            f0 = gps_vel[0] - S[_VGP]
            f1 = gps_vel[1] - S[_VGP + 1]
            f2 = gps_vel[2] - S[_VGP + 2] - g * T
            i0, i1, i2 = S[_SFI], S[_SFI + 1], S[_SFI + 2]
            norm = math.sqrt((f0 * f0 + f1 * f1 + f2 * f2) * (i0 * i0 + i1 * i1 + i2 * i2))
            if norm > 0.0:
                # tilt error: the rotation taking F_gps onto F_imu (north, east parts)
                e0 = (f1 * i2 - f2 * i1) / norm
                e1 = (f2 * i0 - f0 * i2) / norm
                c0, c1 = -K[0] * T * e0, -K[0] * T * e1
                b0, b1 = K[2] * T * e0, K[2] * T * e1
        S[_VGP:_VGP + 3] = gps_vel
        S[_HAS_VGP] = 1.0
        S[_SFI:_SFI + 3] = 0.0
        S[_SFT] = 0.0
        for i in range(2):
            e = gps_ned[i] - S[_P + i]
            S[_P + i] += K[4] * gps_T * e
            S[_V + i] += K[5] * gps_T * e
            S[_AC + i] += K[6] * gps_T * e
            # the Doppler velocity, independent of the slow position error, pulls v too
            S[_V + i] += gps_T * K[10] * (gps_vel[i] - S[_V + i])
    if has_mag:
        m = R @ mag
        e2 = _ssa(math.atan2(m[1], m[0]) - K[12])
        c2 = -K[1] * dt * e2
        b2 = K[3] * dt * e2
    _vertical(S, K, has_baro, baro_alt, baro_T, has_contact, contact_d)
    if c0 != 0.0 or c1 != 0.0 or c2 != 0.0:
        _rotate(R, c0, c1, c2, True)
    if b0 != 0.0 or b1 != 0.0 or b2 != 0.0:
        for i in range(3):  # b_g += R^T b_ned
            S[_BG + i] += R[0, i] * b0 + R[1, i] * b1 + R[2, i] * b2
    _renormalise(R)
    # the estimate as the truth's 16-vector
    out[_XN:_XN + 3] = S[_P:_P + 3]
    out[_XROLL] = math.atan2(R[2, 1], R[2, 2])
    out[_XPITCH] = -math.asin(max(-1.0, min(1.0, R[2, 0])))
    S[_PSI] += _ssa(math.atan2(R[1, 0], R[0, 0]) - S[_PSI])
    out[_XYAW] = S[_PSI]
    out[_XU:_XU + 3] = R.T @ S[_V:_V + 3]
    out[_XP:_XP + 3] = S[_RATE:_RATE + 3]
    out[_XROTOR:_XROTOR + 4] = rotors


class ComplementaryEstimator:
    """Attitude, gyro bias, NED position and velocity from the robot's sensors.

    Parameters
    ----------
    gains : EstimatorGains
        Filter time constants.
    g_m_s2 : float
        Gravity.
    field_ned_gauss : ndarray
        The Earth's magnetic field the compass is compared with.
    """

    def __init__(self, gains: EstimatorGains, g_m_s2: float, field_ned_gauss: np.ndarray) -> None:
        self.gains = gains
        self.g_m_s2 = g_m_s2
        self.field_heading_rad = math.atan2(field_ned_gauss[1], field_ned_gauss[0])
        self.R = np.eye(3)
        self._S = np.zeros(_N_S)
        g = gains
        self._K = np.array([
            1.0 / g.tilt_tau_s, 1.0 / g.yaw_tau_s, 1.0 / (g.tilt_tau_s * g.gyro_bias_tau_s),
            1.0 / (g.yaw_tau_s * g.gyro_bias_tau_s),
            3.0 / g.xy_tau_s, 3.0 / g.xy_tau_s ** 2, 1.0 / g.xy_tau_s ** 3,
            3.0 / g.z_tau_s, 3.0 / g.z_tau_s ** 2, 1.0 / g.z_tau_s ** 3,
            1.0 / g.gps_velocity_tau_s, g_m_s2, self.field_heading_rad, 1.0 / g.z_tau_s])
        self._zero3 = np.zeros(3)
        self._zero6 = np.zeros(6)

    # views of the state (read-only use)
    @property
    def gyro_bias_rad_s(self) -> np.ndarray:
        return self._S[_BG:_BG + 3]

    @property
    def p_ned_m(self) -> np.ndarray:
        return self._S[_P:_P + 3]

    @property
    def v_ned_m_s(self) -> np.ndarray:
        return self._S[_V:_V + 3]

    @property
    def a_corr_ned_m_s2(self) -> np.ndarray:
        return self._S[_AC:_AC + 3]

    def initialise(self, truth, accel_b: np.ndarray, mag_b: np.ndarray, gps_ned: np.ndarray,
                   baro_ref_alt_m: float) -> None:
        """Start at boot, the robot at rest: roll and pitch from the accelerometer (averaged
        over the boot calibration), yaw from the tilt-compensated compass, north/east from
        the GPS, velocity zero. The barometer's boot (ground-calibration) altitude
        ``baro_ref_alt_m`` is taken as the boot height ``truth.x[2]`` (an autopilot's
        altitude is relative to where it boots); of the truth only that and the 2π branch
        of the heading are used."""
        fx, fy, fz = accel_b
        phi = math.atan2(-fy, -fz)
        theta = math.atan2(fx, math.hypot(fy, fz))
        m_h = R_BE(phi, theta, 0.0) @ mag_b
        psi = math.atan2(-m_h[1], m_h[0]) + self.field_heading_rad
        psi_truth = float(truth.x[ix.YAW])
        S = self._S
        S[:] = 0.0
        S[_PSI] = psi_truth + ssa(psi - psi_truth)
        self.R = R_BE(phi, theta, S[_PSI])
        S[_P:_P + 3] = (gps_ned[0], gps_ned[1], truth.x[ix.D])
        S[_H0], S[_D0] = baro_ref_alt_m, float(truth.x[ix.D])
        S[_FNED:_FNED + 3] = self.R @ accel_b
        self._x0 = truth.x

    def set_gravity(self, g_m_s2: float) -> None:
        """Use ``g_m_s2`` from the next step on (a PARAM_SET of ``AIR_G``)."""
        self.g_m_s2 = g_m_s2
        self._K[11] = g_m_s2

    def step(self, dt_s: float, imu_mean: np.ndarray | None, mag_b: np.ndarray | None,
             gps_ned: np.ndarray | None, gps_vel: np.ndarray | None, baro_alt_m: float | None,
             gps_interval_s: float, baro_interval_s: float,
             rotor_speeds_rad_s: np.ndarray, contact_d_m: float | None = None) -> np.ndarray:
        """Advance by ``dt_s`` with the mean IMU sample ``[p, q, r, fx, fy, fz]`` of the
        update and whichever compass / GPS / baro samples arrived (None if none); returns
        the estimate as the truth's 16-vector (rotor speeds copied in).

        ``contact_d_m``: the robot rests on a surface at this height (NED down, m, under
        the estimated position), as its land detector says; the altitude is held to it, the
        vertical velocity to zero, and the barometer is re-zeroed against it (None: not in
        contact)."""
        z3, out = self._zero3, np.empty(air.N_STATE)
        # numba's own dispatch (not amsim.compiled): a public method, its arrays the caller's
        _step(self._S, self.R, self._K, dt_s,
              self._zero6 if imu_mean is None else imu_mean, imu_mean is not None,
              z3 if mag_b is None else mag_b, mag_b is not None,
              z3 if gps_ned is None else gps_ned, z3 if gps_vel is None else gps_vel,
              gps_ned is not None, 0.0 if baro_alt_m is None else baro_alt_m,
              baro_alt_m is not None, gps_interval_s, baro_interval_s,
              contact_d_m is not None, 0.0 if contact_d_m is None else float(contact_d_m),
              rotor_speeds_rad_s, out)
        return out

    def state(self, rotor_speeds_rad_s: np.ndarray) -> np.ndarray:
        """The estimate now, without a step (after :meth:`initialise`)."""
        out = self.step(0.0, None, None, None, None, None, 0.0, 0.0, rotor_speeds_rad_s)
        return out
