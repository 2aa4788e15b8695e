"""The robot's sensors (Fig. 3 of the paper), each at its own rate with data-sheet noise.

The paper names the parts: ADXL345 accelerometer, L3G4200D gyroscope, HMC5883L compass,
u-blox NEO-6M GPS, BMP085 barometer and a SparkFun water detector. Each has a frozen spec
below with the figures of its data sheet and where they come from; ``docs/sensors.md``
collects them, with the samples (:class:`Truth` in, :class:`ImuSample`, :class:`BaroSample`,
:class:`GpsSample` out) and the compiled sampling helpers. :class:`amsim.navigation.Navigation`
samples every sensor from the plant's truth, at that sensor's own rate, and steps the
estimator (:mod:`amsim.estimator`) that the controllers and the telemetry use.

All noise comes from one ``numpy.random.Generator`` seeded by :class:`SensorConfig`, so a
seed gives the same readings every run. With ``perfect=True`` every reading is the truth
(no noise, bias or quantisation) and the estimate *is* the truth state: the paper's own
assumption.

Frames: body FRD, earth NED (``amsim.physics.frames``). Units are in the names.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum

import numpy as np
from numba import njit

from amsim.estimator import EstimatorGains
from amsim.geo import Home
from amsim.physics import state as ix
from amsim.physics.frames import R_BE
from amsim.world import SurfaceKind

# places in the 16-vector as module-level ints (numba freezes them as constants)
_XROLL, _XPITCH, _XYAW, _XU = ix.ROLL, ix.PITCH, ix.YAW, ix.U
_WATER_SURFACE = SurfaceKind.WATER
BOOT_CALIBRATION_S = 2.0  # the autopilot averages this long at rest before the run starts
G0_M_S2 = 9.80665  # standard gravity: data sheets give accelerations in g
DEG = math.pi / 180.0


# ----------------------------------------------------------------------------- specs
@dataclass(frozen=True)
class Adxl345Spec:
    """ADXL345 3-axis accelerometer, full-resolution mode, ±16 g, 400 Hz ODR.

    Analog Devices, *ADXL345 Data Sheet* Rev. E: full resolution keeps 3.9 mg/LSB in every
    range (Table 1, "Scale factor"); ±16 g full resolution is 13 bits. Noise at 100 Hz ODR
    is 0.75 LSB rms (x, y) and 1.1 LSB rms (z) and grows by √2 per doubling of the data
    rate: at 400 Hz "typically less than 1.5 LSB rms" (x, y) and "2.2 LSB rms" (z)
    (section "Noise performance"), i.e. 5.9 and 8.6 mg. The 0 g offset is tens of mg from
    the part (Table 1, "0 g output", up to ±150 mg x/y, ±250 mg z); the data sheet's
    "Offset calibration" section asks for a calibration after assembly, which every
    autopilot does. What is left is modelled as a turn-on bias of ``bias_sigma_m_s2``
    per axis (a few mg, the order of the data sheet's 0 g offset drift with a few °C).
    """

    rate_hz: float = 400.0
    lsb_m_s2: float = 3.9e-3 * G0_M_S2
    range_m_s2: float = 16.0 * G0_M_S2
    noise_m_s2: tuple[float, float, float] = (1.5 * 3.9e-3 * G0_M_S2, 1.5 * 3.9e-3 * G0_M_S2,
                                              2.2 * 3.9e-3 * G0_M_S2)
    bias_sigma_m_s2: float = 4e-3 * G0_M_S2


@dataclass(frozen=True)
class L3g4200dSpec:
    """L3G4200D 3-axis gyroscope, ±500 dps, ODR 400 Hz with the 110 Hz bandwidth.

    STMicroelectronics, *L3G4200D* data sheet (Doc ID 17116), Table 4: sensitivity
    17.50 mdps/digit at ±500 dps; rate noise density 0.03 dps/√Hz, so over 110 Hz of
    bandwidth 0.03 × √110 = 0.31 dps rms; zero-rate level ±15 dps at ±500 dps (typ.),
    which the autopilot's at-rest calibration at boot removes; zero-rate level change
    vs. temperature ±0.03 dps/°C. What is left is a slow bias, modelled as a first-order
    Gauss–Markov process of ``bias_sigma_rad_s`` (0.1 dps: the temperature drift over
    ~3 °C of warm-up) and correlation time ``bias_tau_s``.
    """

    rate_hz: float = 400.0
    lsb_rad_s: float = 17.5e-3 * DEG
    range_rad_s: float = 500.0 * DEG
    noise_rad_s: float = 0.03 * math.sqrt(110.0) * DEG
    bias_sigma_rad_s: float = 0.1 * DEG
    bias_tau_s: float = 600.0


@dataclass(frozen=True)
class Hmc5883lSpec:
    """HMC5883L 3-axis magnetometer, gain setting ±1.3 Ga, continuous mode at 75 Hz.

    Honeywell, *HMC5883L* data sheet (Form #900405 Rev. E): gain 1090 LSB/gauss at
    ±1.3 Ga (Table 9), output −2048…2047 (saturates outside), noise floor 2 milligauss
    (standard deviation, no averaging, Table "Specifications"), fastest continuous output
    75 Hz (Table 5). Hard-iron offsets of the robot are removed by a compass calibration;
    the residual is ``offset_sigma_gauss`` per axis (3 mG, about 1° of heading on the
    0.21 G horizontal field, the data sheet's "1° to 2° compass heading accuracy").

    ``field_ned_gauss`` is the Earth's field at the default home (WMM: 0.21 G north,
    0.43 G down, declination ≈ 3° E neglected); the estimator uses the same field.
    """

    rate_hz: float = 75.0
    lsb_gauss: float = 1.0 / 1090.0
    range_gauss: float = 2047.0 / 1090.0
    noise_gauss: float = 2e-3
    offset_sigma_gauss: float = 3e-3
    field_ned_gauss: tuple[float, float, float] = (0.21, 0.0, 0.43)


@dataclass(frozen=True)
class Neo6mSpec:
    """u-blox NEO-6M GPS receiver at its 5 Hz maximum navigation update rate.

    u-blox, *NEO-6 Data Sheet* (GPS.G6-HW-09005): horizontal position accuracy 2.5 m CEP,
    velocity accuracy 0.1 m/s, max navigation update rate 5 Hz, hot start 1 s. The
    position error of a GPS is slow (satellite geometry, ionosphere): it is modelled per
    axis as a first-order Gauss–Markov process; 2.5 m CEP of a circular Gaussian is
    σ = 2.5 / 1.1774 = 2.12 m per horizontal axis. The data sheet gives no vertical
    figure; vertical errors are ``vertical_ratio`` (VDOP / HDOP = 1.5) times larger.
    Velocity noise is white, 0.1 m/s per horizontal axis. The receiver is warm: a 3D fix
    with ``satellites`` satellites from the start.
    """

    rate_hz: float = 5.0
    cep_m: float = 2.5
    tau_s: float = 120.0
    vertical_ratio: float = 1.5
    velocity_sigma_m_s: float = 0.1
    satellites: int = 10
    hdop: float = 1.2
    vdop: float = 1.8

    @property
    def sigma_h_m(self) -> float:
        """Per-axis horizontal 1σ position error (m) from the CEP."""
        return self.cep_m / math.sqrt(2.0 * math.log(2.0))


@dataclass(frozen=True)
class Bmp085Spec:
    """BMP085 barometer in "high resolution" mode (oversampling 2), read at 25 Hz.

    Bosch Sensortec, *BMP085 Data Sheet* (BST-BMP085-DS000): rms noise 0.04 hPa (0.3 m)
    in high-resolution mode, conversion 13.5 ms max plus 4.5 ms for the temperature
    (Table 3); resolution 0.01 hPa and 0.1 °C; absolute accuracy −4.0…+2.0 hPa, typ.
    −1.0 hPa (Table 2), drawn per run as N(−1, 1) clipped to that range (the autopilot
    zeroes it at boot, so it shows only in SCALED_PRESSURE); relative accuracy ±0.2 hPa
    (across pressures); its slow drift in time is modelled as a Gauss–Markov process of
    σ 0.05 hPa (0.4 m) over ``drift_tau_s``; temperature
    accuracy ±1 °C, σ 0.5 °C. The air is the ISA atmosphere.
    """

    rate_hz: float = 25.0
    noise_hpa: float = 0.04
    lsb_hpa: float = 0.01
    offset_mean_hpa: float = -1.0
    offset_sigma_hpa: float = 1.0
    offset_range_hpa: tuple[float, float] = (-4.0, 2.0)
    drift_sigma_hpa: float = 0.05
    drift_tau_s: float = 300.0
    temperature_sigma_degC: float = 0.5
    temperature_lsb_degC: float = 0.1


@dataclass(frozen=True)
class WaterSensorSpec:
    """SparkFun water detector: two exposed traces read by the autopilot at 10 Hz.

    The part (a conductive-trace "water sensor" breakout) has no noise figure: it reads
    wet when its traces touch water. Mounted at the bottom of the hull, it is wet when the
    surface below is water and the hull is within ``immersion_m`` of it.
    """

    rate_hz: float = 10.0
    immersion_m: float = 0.03


@dataclass(frozen=True)
class SensorSpecs:
    """Every sensor of the robot (Fig. 3)."""

    accel: Adxl345Spec = field(default_factory=Adxl345Spec)
    gyro: L3g4200dSpec = field(default_factory=L3g4200dSpec)
    mag: Hmc5883lSpec = field(default_factory=Hmc5883lSpec)
    gps: Neo6mSpec = field(default_factory=Neo6mSpec)
    baro: Bmp085Spec = field(default_factory=Bmp085Spec)
    water: WaterSensorSpec = field(default_factory=WaterSensorSpec)


@dataclass(frozen=True)
class SensorConfig:
    """How the sensors behave in a run: the noise seed, or ``perfect`` (noise-free)."""

    seed: int = 0
    perfect: bool = False
    specs: SensorSpecs = field(default_factory=SensorSpecs)
    gains: EstimatorGains = field(default_factory=EstimatorGains)


class Sensor(Enum):
    """The sensors SYS_STATUS reports (and the water detector)."""

    GYRO = "gyro"
    ACCEL = "accel"
    MAG = "mag"
    BARO = "baro"
    GPS = "gps"
    WATER = "water"


_SENSORS = tuple(Sensor)
_GYRO, _ACCEL, _MAG, _BARO, _GPS, _WATER = range(6)


class GpsFix(Enum):
    """GPS_FIX_TYPE values used."""

    NO_FIX = 1
    FIX_3D = 3


# ----------------------------------------------------------------------------- samples
@dataclass(frozen=True)
class Truth:
    """What the physics knows at the end of a vehicle update.

    ``x`` is the 16-vector of ``amsim.physics.air`` (a copy); ``accel_b_m_s2`` the specific
    force in the body frame (what an accelerometer measures, see :func:`specific_force_b`).
    """

    time_s: float
    x: np.ndarray
    accel_b_m_s2: np.ndarray
    surface_is_water: bool
    surface_d_m: float
    origin: Home
    # R_BE of x and the NED velocity R_BE v_b, when the maker computed them (of_plant):
    # the next update and the navigation reuse them instead of computing them again
    R_be: np.ndarray | None = field(default=None, repr=False, compare=False)
    v_ned_m_s: np.ndarray | None = field(default=None, repr=False, compare=False)

    @classmethod
    def made(cls, time_s: float, x: np.ndarray, accel_b_m_s2: np.ndarray,
             surface_is_water: bool, surface_d_m: float, origin: Home,
             R_be: np.ndarray | None = None, v_ned_m_s: np.ndarray | None = None) -> Truth:
        """``Truth(...)``, the same object, without the frozen dataclass' ``__setattr__``
        per field (one truth is made every control period)."""
        truth = object.__new__(cls)
        truth.__dict__.update(time_s=time_s, x=x, accel_b_m_s2=accel_b_m_s2,
                              surface_is_water=surface_is_water, surface_d_m=surface_d_m,
                              origin=origin, R_be=R_be, v_ned_m_s=v_ned_m_s)
        return truth

    @classmethod
    def of_plant(cls, plant, prev: Truth | None, dt_s: float, call=None) -> Truth:
        """The truth of an :class:`amsim.plant.Plant` after an update of ``dt_s`` (the body
        accelerations are differenced against ``prev``, the last truth navigation saw);
        ``call``: the caller's :class:`amsim.compiled.EntryPoints`, if it has one."""
        x = plant.x.copy()
        kind, surf_d = plant.surface_under(float(x[ix.N]), float(x[ix.E]))
        if prev is None:
            v_prev = None
        elif prev.v_ned_m_s is not None:
            v_prev = prev.v_ned_m_s
        else:
            v_prev = R_BE(prev.x[ix.ROLL], prev.x[ix.PITCH], prev.x[ix.YAW]) @ prev.x[ix.VEL_B]
        args = (x, x if v_prev is None else v_prev, v_prev is not None, float(dt_s),
                float(plant.params.air.g_m_s2))
        R, v_ned, f = _kinematics(*args) if call is None else call(_kinematics, *args)
        return cls.made(plant.time_s, x, f, kind is _WATER_SURFACE, float(surf_d), plant.origin,
                        R, v_ned)


@dataclass(frozen=True)
class ImuSample:
    """The last accelerometer (m/s², FRD), gyro (rad/s, FRD) and compass (gauss, FRD) reading."""

    time_s: float
    accel_b_m_s2: np.ndarray
    gyro_b_rad_s: np.ndarray
    mag_b_gauss: np.ndarray


@dataclass(frozen=True)
class BaroSample:
    time_s: float
    pressure_hPa: float
    temperature_degC: float


@dataclass(frozen=True)
class GpsSample:
    """A NEO-6M solution. ``eph``/``epv`` are HDOP/VDOP × 100 as GPS_RAW_INT carries them;
    ``h_acc_m``, ``v_acc_m``, ``vel_acc_m_s`` the 1σ accuracies (GPS_RAW_INT extensions)."""

    time_s: float
    lat_deg: float
    lon_deg: float
    alt_m: float
    v_ned_m_s: np.ndarray
    fix_type: GpsFix
    satellites: int
    eph: int
    epv: int
    h_acc_m: float
    v_acc_m: float
    vel_acc_m_s: float


# ----------------------------------------------------------------------------- helpers
def isa_pressure_hpa(alt_m: float) -> float:
    """ISA static pressure (hPa) at ``alt_m`` above mean sea level (troposphere)."""
    return 1013.25 * (1.0 - 2.25577e-5 * alt_m) ** 5.25588


def isa_altitude_m(pressure_hpa: float) -> float:
    """Inverse of :func:`isa_pressure_hpa`."""
    return (1.0 - (pressure_hpa / 1013.25) ** (1.0 / 5.25588)) / 2.25577e-5


def isa_temperature_degC(alt_m: float) -> float:
    """ISA temperature (°C) at ``alt_m``: 15 °C at sea level, −6.5 °C/km."""
    return 15.0 - 6.5e-3 * alt_m


def specific_force_b(x: np.ndarray, x_prev: np.ndarray, dt_s: float, g_m_s2: float) -> np.ndarray:
    """Specific force in the body frame (m/s², FRD): what an accelerometer measures.

    ``f = R_BEᵀ (a − g)`` with ``g = (0, 0, g)`` NED and ``a`` the robot's acceleration in
    NED over the last vehicle update, ``(v(x) − v(x_prev)) / dt`` with ``v = R_BE v_b``.
    The same expression holds in every environment: hovering or resting, ``a = 0`` and
    ``f = −R_BEᵀ g`` (−g along body z when level); in a climb or a turn it carries the
    thrust and drag (flying) or the centripetal ``u r`` (driving, sailing); a touchdown
    shows as the jolt it is. Being the mean over the update, the IMU samples of that update
    integrate to exactly the velocity change of the physics. With ``dt_s = 0`` (the first
    reading) ``a = 0``.

    Parameters
    ----------
    x, x_prev : ndarray
        The 16-vector now and one vehicle update ago.
    dt_s : float
        Time between them (s).
    g_m_s2 : float
        Gravity (``params.air.g_m_s2``).
    """
    R = R_BE(x[ix.ROLL], x[ix.PITCH], x[ix.YAW])
    prev = R_BE(x_prev[ix.ROLL], x_prev[ix.PITCH], x_prev[ix.YAW]) @ x_prev[ix.VEL_B]
    return _specific_force(R, R @ x[ix.VEL_B], prev,
                           dt_s, g_m_s2)


def _specific_force(R: np.ndarray, v_ned: np.ndarray, v_prev_ned: np.ndarray, dt_s: float,
                    g_m_s2: float) -> np.ndarray:
    """:func:`specific_force_b` from ``R = R_BE(x)`` and the NED velocities now and before."""
    a = np.zeros(3)
    if dt_s > 0.0:
        a = (v_ned - v_prev_ned) / dt_s
    a[2] -= g_m_s2
    return R.T @ a


@njit(cache=True)
def _kinematics(x, v_prev_ned, has_prev, dt_s, g_m_s2):
    """``R_BE`` of ``x``, the NED velocity ``R v_b`` and :func:`_specific_force` against
    ``v_prev_ned`` (against the velocity itself when not ``has_prev``) in one compiled call:
    the same operations as the NumPy expressions (numba's ``@`` gives NumPy's bits)."""
    R = R_BE(x[_XROLL], x[_XPITCH], x[_XYAW])
    v_ned = R @ x[_XU:_XU + 3]
    a = np.zeros(3)
    if dt_s > 0.0:
        a = (v_ned - (v_prev_ned if has_prev else v_ned)) / dt_s
    a[2] -= g_m_s2
    return R, v_ned, R.T @ a


@njit(cache=True)
def _imu_samples(prev, now, t0, t1, k0, k1, rate, first, noisy, bias, noise, lsb, rng_, z,
                 mean_out, last_out):
    """Samples ``k0..k1-1`` of the 6 IMU channels (gyro p q r, accel x y z): the truth
    interpolated between ``prev`` (at ``t0``) and ``now`` (at ``t1``) for the rates and
    ``now`` for the specific force (already the mean over the update), plus bias and white
    noise ``noise * z``, rounded to ``lsb`` and clipped to ``±rng_``; their mean and the last."""
    n = k1 - k0
    mean_out[:] = 0.0
    for i in range(n):
        a = 1.0 if (first or t1 <= t0) else ((k0 + i) / rate - t0) / (t1 - t0)
        for j in range(6):
            v = prev[j] + a * (now[j] - prev[j]) if j < 3 else now[j]
            if noisy:
                v = np.rint((v + bias[j] + noise[j] * z[6 * i + j]) / lsb[j]) * lsb[j]
                v = min(max(v, -rng_[j]), rng_[j])
            mean_out[j] += v / n
            last_out[j] = v


@njit(cache=True)
def _imu_step(prev, now, t0, t1, k0, k1, rate, first, noisy, bias, a_gm, b_gm, noise, lsb, rng_,
              z, mean_out, last_out):
    """When ``noisy``, the gyro bias' Gauss-Markov step ``b = a b + c z`` over the update
    (``bias[0:3]``, from ``z[-6:-3]``); then :func:`_imu_samples`."""
    if noisy:
        m = z.shape[0] - 6
        for j in range(3):
            bias[j] = a_gm * bias[j] + b_gm * z[m + j]
    _imu_samples(prev, now, t0, t1, k0, k1, rate, first, noisy, bias, noise, lsb, rng_, z,
                 mean_out, last_out)


@njit(cache=True)
def _mag_sample(R, field, offset, noise, lsb, rng_, z, noisy, out):
    """A compass sample: the field in the body frame ``Rᵀ B`` plus offset and noise,
    rounded to ``lsb`` and clipped to ``±rng_`` (or exact when not ``noisy``)."""
    for j in range(3):
        v = R[0, j] * field[0] + R[1, j] * field[1] + R[2, j] * field[2]
        if noisy:
            v = np.rint((v + offset[j] + noise * z[j]) / lsb) * lsb
            v = min(max(v, -rng_), rng_)
        out[j] = v


def _gauss_markov(value: np.ndarray | float, sigma: float, tau_s: float, dt_s: float,
                  z: np.ndarray | float) -> np.ndarray | float:
    """One exact step of a first-order Gauss–Markov process of steady-state std ``sigma``."""
    a = math.exp(-dt_s / tau_s)
    return a * value + sigma * math.sqrt(1.0 - a * a) * z


def _ticks(t0_s: float, t1_s: float, rate_hz: float) -> tuple[int, int]:
    """Sample indices ``k`` with ``k / rate`` in ``(t0, t1]``, as ``range(k0, k1)``
    (1e-6 slack against float sums); all of them up to ``t1`` on the first call."""
    k1 = math.floor(t1_s * rate_hz + 1e-6) + 1
    if t0_s == -math.inf:
        return k1 - 1, k1
    return math.floor(t0_s * rate_hz + 1e-6) + 1, k1

