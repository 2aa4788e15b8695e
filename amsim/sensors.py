"""The robot's sensors (Fig. 3 of the paper), each at its own rate with data-sheet noise.

The paper names the parts: ADXL345 accelerometer, L3G4200D gyroscope, HMC5883L compass,
u-blox NEO-6M GPS, BMP085 barometer and a SparkFun water detector. Each has a frozen spec
below with the figures of its data sheet and where they come from; ``docs/sensors.md``
collects them. :class:`Navigation` samples every sensor from the truth the physics
knows (:class:`Truth`), at that sensor's own rate, and steps the estimator
(:mod:`amsim.estimator`) that the controllers and the telemetry use.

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

from amsim.estimator import ComplementaryEstimator, EstimatorGains
from amsim.geo import Home
from amsim.params import Params
from amsim.physics import air
from amsim.physics.frames import R_BE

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
    # R_BE of x and the NED velocity R_BE v_b, when the maker computed them (of_vehicle):
    # the next update and the navigation reuse them instead of computing them again
    R_be: np.ndarray | None = field(default=None, repr=False, compare=False)
    v_ned_m_s: np.ndarray | None = field(default=None, repr=False, compare=False)

    @classmethod
    def of_vehicle(cls, vehicle, dt_s: float) -> Truth:
        """The truth of an :class:`amsim.vehicle.Vehicle` after an update of ``dt_s``
        (the body accelerations are differenced against the last truth its navigation saw)."""
        x = vehicle.x.copy()
        prev = vehicle.nav.truth
        kind, surf_d = vehicle.surface_under(float(x[0]), float(x[1]))
        R = R_BE(x[3], x[4], x[5])
        v_ned = R @ x[6:9]
        if prev is None:
            v_prev = v_ned
        elif prev.v_ned_m_s is not None:
            v_prev = prev.v_ned_m_s
        else:
            v_prev = R_BE(prev.x[3], prev.x[4], prev.x[5]) @ prev.x[6:9]
        f = _specific_force(R, v_ned, v_prev, dt_s, vehicle.params.air.g_m_s2)
        return cls(vehicle.time_s, x, f, kind.value == "water", float(surf_d), vehicle.origin,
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
    R = R_BE(x[3], x[4], x[5])
    return _specific_force(R, R @ x[6:9], R_BE(x_prev[3], x_prev[4], x_prev[5]) @ x_prev[6:9],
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


# ----------------------------------------------------------------------------- navigation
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
        self._rates_hz = {Sensor.GYRO: s.gyro.rate_hz, Sensor.ACCEL: s.accel.rate_hz,
                          Sensor.MAG: s.mag.rate_hz, Sensor.BARO: s.baro.rate_hz,
                          Sensor.GPS: s.gps.rate_hz, Sensor.WATER: s.water.rate_hz}
        if self.perfect:
            zero3 = np.zeros(3)
            self._accel_bias, gyro_bias, self._mag_offset = zero3, zero3.copy(), zero3.copy()
            self._gps_err = zero3.copy()
            self._baro_offset, self._baro_drift, self._temp_offset = 0.0, 0.0, 0.0
        else:
            self._accel_bias = s.accel.bias_sigma_m_s2 * rng.standard_normal(3)
            gyro_bias = s.gyro.bias_sigma_rad_s * rng.standard_normal(3)
            self._mag_offset = s.mag.offset_sigma_gauss * rng.standard_normal(3)
            self._gps_err = rng.standard_normal(3)  # in units of the per-axis sigma
            lo, hi = s.baro.offset_range_hpa
            self._baro_offset = float(np.clip(s.baro.offset_mean_hpa + s.baro.offset_sigma_hpa
                                              * rng.standard_normal(), lo, hi))
            self._baro_drift = s.baro.drift_sigma_hpa * float(rng.standard_normal())
            self._temp_offset = s.baro.temperature_sigma_degC * float(rng.standard_normal())
        self._imu_noise = np.array([s.gyro.noise_rad_s] * 3 + list(s.accel.noise_m_s2))
        self._imu_lsb = np.array([s.gyro.lsb_rad_s] * 3 + [s.accel.lsb_m_s2] * 3)
        self._imu_range = np.array([s.gyro.range_rad_s] * 3 + [s.accel.range_m_s2] * 3)
        self._bias_row = np.concatenate((gyro_bias, self._accel_bias))  # gyro bias: [0:3]
        self._gm_cache: dict[int, tuple[float, float]] = {}
        self._no_noise = np.zeros(6)
        self._gps_acc = ((0.0, 0.0, 0.0) if self.perfect else
                         (math.sqrt(2.0) * sig, sig * vr, sv))
        self._field_ned = np.array(s.mag.field_ned_gauss)
        self._imu_prev: np.ndarray | None = None  # gyro p q r, accel fx fy fz of the last update
        self.truth: Truth | None = None
        self.time_s = -math.inf
        self.estimator = ComplementaryEstimator(config.gains, g, self._field_ned)
        self.estimate = np.zeros(air.N_STATE)
        self.imu = ImuSample(0.0, np.array([0.0, 0.0, -g]), np.zeros(3), self._field_ned.copy())
        self.baro = BaroSample(0.0, isa_pressure_hpa(0.0), isa_temperature_degC(0.0))
        self.gps = GpsSample(0.0, 0.0, 0.0, 0.0, np.zeros(3), GpsFix.NO_FIX, 0, 65535, 65535,
                             math.inf, math.inf, math.inf)
        self.water_detected = False
        self._n = [0] * len(_SENSORS)  # samples produced, per sensor (index in _SENSORS)
        self._last_s = [-math.inf] * len(_SENSORS)  # time of the last sample

    def set_params(self, params: Params) -> None:
        """Use ``params`` from the next update on: the estimator's gravity is ``AIR_G``."""
        self.estimator.set_gravity(params.air.g_m_s2)

    # ------------------------------------------------------------------ update
    def update(self, truth: Truth, contact_d_m: float | None = None) -> None:
        """Emit every sensor sample due in ``(last update, truth.time_s]`` and step the
        estimator. The first call samples every sensor once at ``truth.time_s``.

        The gyro samples of one update are interpolated linearly between the last truth and
        this one (the specific force is already the update's mean); the slower sensors
        sample this update's truth (a zero-order hold of at most one 20 ms update).
        ``contact_d_m``: the surface the vehicle rests on (NED down, m), see ``estimator.step``."""
        t0, t1 = self.time_s, truth.time_s
        first = self.truth is None
        s, rng, perfect = self.specs, self._rng, self.perfect
        x = truth.x
        R = R_BE(x[3], x[4], x[5]) if truth.R_be is None else truth.R_be
        imu_now = np.concatenate((x[9:12], truth.accel_b_m_s2))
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
            if not perfect:
                a_gm, b_gm = self._gm_coefficients(n_imu)
                self._bias_row[0:3] = a_gm * self._bias_row[0:3] + b_gm * z[-6:-3]
            imu_mean, last = np.empty(6), np.empty(6)
            _imu_samples(self._imu_prev if self._imu_prev is not None else imu_now, imu_now,
                         t0, t1, k0, k1, rate, first, not perfect, self._bias_row,
                         self._imu_noise, self._imu_lsb, self._imu_range, z, imu_mean, last)
            t_imu = self._count(_GYRO, k0, k1, rate)
            self._count(_ACCEL, k0, k1, rate)
            acc, gyro = last[3:6], last[0:3]
        self._imu_prev = imu_now
        if m1 > m0:
            mag_b = np.empty(3)
            _mag_sample(R, self._field_ned, self._mag_offset, s.mag.noise_gauss, s.mag.lsb_gauss,
                        s.mag.range_gauss, z[-3:], not perfect, mag_b)
            self._count(_MAG, m0, m1, s.mag.rate_hz)
            mag = mag_b
        if n_imu > 0 or mag_b is not None:
            self.imu = ImuSample(t_imu, acc, gyro, mag)
        # --- barometer
        b = s.baro
        k0, k1 = _ticks(t0, t1, b.rate_hz)
        baro_alt_m = None
        if k1 > k0:
            alt = truth.origin.alt_m - x[2]
            press = isa_pressure_hpa(alt)
            temp = isa_temperature_degC(alt)
            if not perfect:
                z = rng.standard_normal(2)
                self._baro_drift = _gauss_markov(self._baro_drift, b.drift_sigma_hpa, b.drift_tau_s,
                                                 (k1 - k0) / b.rate_hz, float(z[0]))
                press += self._baro_offset + self._baro_drift + b.noise_hpa * float(z[1])
                press = round(press / b.lsb_hpa) * b.lsb_hpa
                temp = round((temp + self._temp_offset) / b.temperature_lsb_degC) \
                    * b.temperature_lsb_degC
            t_b = self._count(_BARO, k0, k1, b.rate_hz)
            self.baro = BaroSample(t_b, float(press), float(temp))
            baro_alt_m = isa_altitude_m(press)
        baro_interval_s = (k1 - k0) / b.rate_hz
        # --- GPS
        g_s = s.gps
        k0, k1 = _ticks(t0, t1, g_s.rate_hz)
        gps_ned = gps_vel = None
        if k1 > k0:
            gps_vel = R @ x[6:9] if truth.v_ned_m_s is None else truth.v_ned_m_s.copy()
            gps_ned = x[0:3].copy()
            if not perfect:
                z = rng.standard_normal(6)
                self._gps_err = _gauss_markov(self._gps_err, 1.0, g_s.tau_s,
                                              (k1 - k0) / g_s.rate_hz, z[0:3])
                gps_ned += self._gps_sigma_m * self._gps_err
                gps_vel += self._gps_vel_sigma_m_s * z[3:6]
            lat, lon, alt = truth.origin.lla_from_ned(float(gps_ned[0]), float(gps_ned[1]),
                                                      float(gps_ned[2]))
            t_g = self._count(_GPS, k0, k1, g_s.rate_hz)
            self.gps = GpsSample(t_g, lat, lon, alt, gps_vel, GpsFix.FIX_3D,
                                 g_s.satellites, round(g_s.hdop * 100), round(g_s.vdop * 100),
                                 *self._gps_acc)
        gps_interval_s = (k1 - k0) / g_s.rate_hz
        # --- water detector
        k0, k1 = _ticks(t0, t1, s.water.rate_hz)
        if k1 > k0:
            self.water_detected = bool(truth.surface_is_water
                                       and truth.surface_d_m - x[2] <= s.water.immersion_m)
            self._count(_WATER, k0, k1, s.water.rate_hz)
        # --- estimator
        if perfect:
            self.estimate = x.copy()
        else:
            est = self.estimator
            if first:
                est.initialise(truth, *self._boot_calibration(truth, mag_b, gps_ned))
                self.estimate = est.state(x[12:16])
            else:
                self.estimate = est.step(t1 - t0, imu_mean, mag_b, gps_ned, gps_vel, baro_alt_m,
                                         gps_interval_s, baro_interval_s, x[12:16], contact_d_m)
        self.truth = truth
        self.time_s = t1

    def _boot_calibration(self, truth: Truth, mag_b: np.ndarray, gps_ned: np.ndarray
                          ) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """What the autopilot averaged at rest before t = 0 (``BOOT_CALIBRATION_S``): the
        accelerometer (its bias stays, the noise averages down) and the ground pressure."""
        s, rng = self.specs, self._rng
        n_imu = BOOT_CALIBRATION_S * s.accel.rate_hz
        accel = (truth.accel_b_m_s2 + self._accel_bias
                 + self._imu_noise[3:6] / math.sqrt(n_imu) * rng.standard_normal(3))
        alt = truth.origin.alt_m - truth.x[2]
        n_baro = BOOT_CALIBRATION_S * s.baro.rate_hz
        press = (isa_pressure_hpa(alt) + self._baro_offset + self._baro_drift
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
        self._last_s[i] = (k1 - 1) / rate_hz
        return self._last_s[i]

    @property
    def samples(self) -> dict[Sensor, int]:
        """How many samples each sensor has produced."""
        return dict(zip(_SENSORS, self._n, strict=True))

    @property
    def healthy(self) -> dict[Sensor, bool]:
        """Per sensor: a sample within its last five periods (GPS: and a 3D fix)."""
        rates = self._rates_hz
        out = {s: self.time_s - self._last_s[i] <= 5.0 / rates[s] for i, s in enumerate(_SENSORS)}
        out[Sensor.GPS] = out[Sensor.GPS] and self.gps.fix_type is GpsFix.FIX_3D
        return out

    @property
    def velocity_ned_m_s(self) -> np.ndarray:
        """The estimated velocity in NED (m/s); computed once per estimate (each update makes
        a new one), so several telemetry messages of a tick share it (do not modify it)."""
        e = self.estimate
        memo = self.__dict__.get("_v_ned_memo")
        if memo is not None and memo[0] is e:
            return memo[1]
        v = R_BE(e[3], e[4], e[5]) @ e[6:9]
        self._v_ned_memo = (e, v)
        return v
