"""Sensors (data-sheet noise, rates, quantisation, seeds), the estimator, and the SITL's
SCALED_IMU / SCALED_PRESSURE / GPS_RAW_INT / SYS_STATUS from a real ``amsim run``."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from pymavlink import mavutil

from amsim.geo import Home
from amsim.navigation import Navigation
from amsim.params import Params
from amsim.physics.frames import R_BE
from amsim.sensors import (
    GpsFix,
    Sensor,
    SensorConfig,
    SensorSpecs,
    Truth,
    isa_pressure_hpa,
    specific_force_b,
)
from amsim.vehicle import Vehicle
from tests.helpers.sitl import start_sitl, stop_sitl

HOME = Home()
P = Params()
SPECS = SensorSpecs()
DT = 0.02


def at_rest(psi: float = 0.3, d: float = 0.0) -> np.ndarray:
    x = np.zeros(16)
    x[2], x[5] = d, psi
    return x


def run_static(config: SensorConfig, seconds: float, x: np.ndarray | None = None,
               water: bool = False, surface_d: float = 0.0):
    """A navigation fed a robot at rest; per update the readings and the estimate."""
    x = at_rest() if x is None else x
    f = specific_force_b(x, x, DT, P.air.g_m_s2)
    nav = Navigation(config, P)
    rows = []
    n = round(seconds / DT)
    for k in range(n + 1):
        nav.update(Truth(k * DT, x.copy(), f, water, surface_d, HOME))
        rows.append((nav.imu, nav.baro, nav.gps, nav.estimate.copy(), nav.water_detected))
    return nav, rows


# ----------------------------------------------------------------------------- sensors
def test_specific_force_at_rest_climbing_and_turning():
    g = P.air.g_m_s2
    x = at_rest()
    assert np.allclose(specific_force_b(x, x, DT, g), [0, 0, -g])
    tilted = at_rest()
    tilted[3] = math.radians(10.0)  # resting rolled right: gravity seen along -y and z
    f = specific_force_b(tilted, tilted, DT, g)
    assert f[1] == pytest.approx(-g * math.sin(math.radians(10.0)))
    assert f[2] == pytest.approx(-g * math.cos(math.radians(10.0)))
    climb0, climb1 = at_rest(d=-2.0), at_rest(d=-2.0)
    climb1[8] = -0.04  # 2 m/s^2 upwards over one update
    assert np.allclose(specific_force_b(climb1, climb0, DT, g), [0, 0, -g - 2.0])
    # driving a curve at u = 1 m/s, r = 0.5 rad/s: centripetal u r along +y
    car0, car1 = at_rest(psi=0.0), at_rest(psi=0.5 * DT)
    car0[6] = car1[6] = 1.0
    assert specific_force_b(car1, car0, DT, g)[1] == pytest.approx(0.5, rel=0.01)
    # and in the closed loop: the IMU integrates to the true velocity change of a takeoff
    v = Vehicle(P, HOME)
    v.arm()
    v.takeoff(2.0)
    vz, dv = 0.0, 0.0
    for _ in range(50):
        v.advance()
        e = v.x
        dv += DT * (R_BE(e[3], e[4], e[5]) @ v.nav.imu.accel_b_m_s2)[2] + DT * g
        vz = v.velocity_ned_m_s[2]
    assert dv == pytest.approx(vz, abs=1e-9)


def test_rates_over_ten_seconds():
    nav, _ = run_static(SensorConfig(seed=1), 10.0)
    n = nav.samples
    # the first update samples each sensor once at t = 0, then (0, 10] at its own rate
    assert n[Sensor.ACCEL] == n[Sensor.GYRO] == 4000 + 1
    assert n[Sensor.MAG] == 750 + 1
    assert n[Sensor.BARO] == 250 + 1
    assert n[Sensor.GPS] == 50 + 1
    assert n[Sensor.WATER] == 100 + 1
    assert all(nav.healthy.values())
    assert nav.gps.fix_type is GpsFix.FIX_3D and nav.gps.satellites > 0


def test_noise_bias_and_quantisation_match_the_specs():
    _, rows = run_static(SensorConfig(seed=7), 200.0)
    acc = np.array([r[0].accel_b_m_s2 for r in rows])
    gyro = np.array([r[0].gyro_b_rad_s for r in rows])
    mag = np.array([r[0].mag_b_gauss for r in rows])
    press = np.array([r[1].pressure_hPa for r in rows])
    # white-noise std within 10 % of the data sheet (quantisation adds lsb^2/12)
    for got, sigma, lsb in ((acc[:, 0], SPECS.accel.noise_m_s2[0], SPECS.accel.lsb_m_s2),
                            (acc[:, 2], SPECS.accel.noise_m_s2[2], SPECS.accel.lsb_m_s2),
                            (np.diff(gyro[:, 0]) / math.sqrt(2), SPECS.gyro.noise_rad_s, 0.0),
                            (mag[:, 1], SPECS.mag.noise_gauss, SPECS.mag.lsb_gauss)):
        expected = math.sqrt(sigma ** 2 + lsb ** 2 / 12)
        assert got.std() == pytest.approx(expected, rel=0.1)
    # bias present and bounded: the mean differs from the truth by a few sigma at most
    bias = acc.mean(axis=0) - [0.0, 0.0, -P.air.g_m_s2]
    assert np.all(np.abs(bias) < 4 * SPECS.accel.bias_sigma_m_s2)
    assert np.any(np.abs(bias) > 0.1 * SPECS.accel.bias_sigma_m_s2)
    assert abs(press.mean() - isa_pressure_hpa(HOME.alt_m)) < 4.5  # BMP085 -4..+2 hPa
    # readings sit on the LSB grid
    for got, lsb in ((acc, SPECS.accel.lsb_m_s2), (gyro, SPECS.gyro.lsb_rad_s),
                     (mag, SPECS.mag.lsb_gauss), (press, SPECS.baro.lsb_hpa)):
        steps = got / lsb
        assert np.allclose(steps, np.rint(steps), atol=1e-6)


def test_gps_error_is_correlated_metres_and_velocity_noise_is_white():
    _, rows = run_static(SensorConfig(seed=3), 600.0)
    gps = [r[2] for r in rows[::10]]  # one per fix (5 Hz)
    ned = np.array([HOME.ned_from_lla(g.lat_deg, g.lon_deg, g.alt_m) for g in gps])
    horiz = np.hypot(ned[:, 0], ned[:, 1])
    assert 0.3 < np.median(horiz) < 8.0  # a few metres (2.5 m CEP)
    # slow: consecutive fixes differ by centimetres, not metres
    assert np.abs(np.diff(ned[:, 0])).max() < 0.5
    vel = np.array([g.v_ned_m_s for g in gps])
    assert vel[:, 0].std() == pytest.approx(SPECS.gps.velocity_sigma_m_s, rel=0.15)
    assert gps[-1].eph == round(SPECS.gps.hdop * 100) and gps[-1].h_acc_m > 0


def test_same_seed_same_readings_other_seed_different():
    _, a = run_static(SensorConfig(seed=5), 2.0)
    _, b = run_static(SensorConfig(seed=5), 2.0)
    _, c = run_static(SensorConfig(seed=6), 2.0)
    key = [(tuple(r[0].accel_b_m_s2), r[1].pressure_hPa, r[2].lat_deg, tuple(r[3])) for r in a]
    assert key == [(tuple(r[0].accel_b_m_s2), r[1].pressure_hPa, r[2].lat_deg, tuple(r[3]))
                   for r in b]
    assert key != [(tuple(r[0].accel_b_m_s2), r[1].pressure_hPa, r[2].lat_deg, tuple(r[3]))
                   for r in c]


def test_perfect_sensors_are_the_truth():
    x = at_rest(psi=1.0)
    _, rows = run_static(SensorConfig(seed=1, perfect=True), 2.0, x=x)
    for imu, baro, gps, est, _ in rows:
        assert np.array_equal(est, x)
        assert np.array_equal(imu.accel_b_m_s2, [0.0, 0.0, -P.air.g_m_s2])
        assert np.array_equal(imu.gyro_b_rad_s, [0.0, 0.0, 0.0])
        assert baro.pressure_hPa == isa_pressure_hpa(HOME.alt_m)
        assert (gps.lat_deg, gps.lon_deg, gps.alt_m) == (HOME.lat_deg, HOME.lon_deg, HOME.alt_m)
    assert len({tuple(r[0].mag_b_gauss) for r in rows}) == 1


def test_water_detector_wet_on_water_only():
    _, wet = run_static(SensorConfig(seed=1), 1.0, water=True)
    _, dry = run_static(SensorConfig(seed=1), 1.0, water=False)
    _, above = run_static(SensorConfig(seed=1), 1.0, x=at_rest(d=-0.5), water=True)
    assert all(r[4] for r in wet)
    assert not any(r[4] for r in dry)
    assert not any(r[4] for r in above)


# ----------------------------------------------------------------------------- estimator
def attitude_err_deg(est: np.ndarray, x: np.ndarray) -> np.ndarray:
    e = est[3:6] - x[3:6]
    e[2] = (e[2] + math.pi) % (2 * math.pi) - math.pi
    return np.degrees(np.abs(e))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_estimator_converges_at_rest(seed):
    x = at_rest(psi=2.0)
    _, rows = run_static(SensorConfig(seed=seed), 60.0, x=x)
    sigma_h = SPECS.gps.sigma_h_m
    for _, _, _, est, _ in rows[500:]:  # after 10 s
        att = attitude_err_deg(est, x)
        assert att[0] < 1.2 and att[1] < 1.2 and att[2] < 2.5
        assert math.hypot(est[0], est[1]) < 4 * sigma_h  # within the GPS error
        assert abs(est[2]) < 0.8  # baro: 0.04 hPa noise, drifting 0.05 hPa (0.4 m)
        assert np.all(np.abs(est[6:9]) < 0.4)


@pytest.mark.parametrize("seed", [0, 1])
def test_estimator_follows_a_flight_step_and_a_drive(seed):
    """Fly a 2 m step, land and drive straight, with the controllers on the truth: the
    estimate stays within its documented bounds of the truth the whole way."""
    v = Vehicle(P, HOME, sensors=SensorConfig(seed=seed))
    v.arm()
    v.takeoff(2.0)
    worst = np.zeros(4)

    def track(seconds: float) -> None:
        for _ in range(round(seconds / DT)):
            v.advance()
            est = v.nav.estimate
            att = attitude_err_deg(est, v.x)
            worst[:] = np.maximum(worst, [att[0], att[1], math.hypot(*(est[0:2] - v.x[0:2])),
                                          abs(est[2] - v.x[2])])

    track(8.0)
    assert v.airborne
    v.goto(v.nav.estimate[0] + 2.0, v.nav.estimate[1])
    track(8.0)
    v.land()
    track(8.0)
    assert not v.airborne
    v.goto(v.nav.estimate[0] + 5.0, v.nav.estimate[1])
    track(10.0)
    assert worst[0] < 1.5 and worst[1] < 1.5  # roll, pitch (deg)
    assert worst[2] < 4 * SPECS.gps.sigma_h_m  # horizontal (m): the GPS error
    assert worst[3] < 1.0  # vertical (m)


# ----------------------------------------------------------------------------- SITL
def _collect(url: str, seconds_sim: float = 4.0):
    conn = mavutil.mavlink_connection(url, source_system=250, source_component=190)
    assert conn.wait_heartbeat(timeout=60) is not None
    got: dict[str, list] = {"SCALED_IMU": [], "GPS_RAW_INT": [], "SCALED_PRESSURE": [],
                            "SYS_STATUS": []}
    deadline = time.monotonic() + 60.0
    while time.monotonic() < deadline:
        m = conn.recv_match(type=list(got), blocking=True, timeout=0.5)
        if m is not None:
            got[m.get_type()].append(m)
        if len(got["SCALED_IMU"]) >= 10 * seconds_sim and got["SYS_STATUS"]:
            break
    conn.close()
    return got


@pytest.mark.parametrize("perfect", [False, True])
def test_sitl_streams_sensor_messages(perfect):
    sitl = start_sitl(*(["--perfect-sensors"] if perfect else ["--seed", "4"]))
    try:
        got = _collect(sitl.tcp_url)
    finally:
        stop_sitl(sitl)
    imu = got["SCALED_IMU"]
    assert len(imu) >= 20
    z = [m.zacc for m in imu]
    assert all(abs(v + 1000) < 40 for v in z)  # ~ -1 g at rest (9.8 / 9.80665 g)
    assert all(m.xmag != 0 or m.zmag != 0 for m in imu)
    if perfect:
        assert len({(m.xacc, m.yacc, m.zacc, m.xgyro, m.ygyro, m.zgyro) for m in imu}) == 1
    else:
        assert len({(m.xacc, m.yacc, m.zacc) for m in imu}) > 3
    gps = got["GPS_RAW_INT"][-1]
    assert gps.fix_type == mavutil.mavlink.GPS_FIX_TYPE_3D_FIX
    assert gps.satellites_visible > 0 and 0 < gps.eph < 65535 and 0 < gps.epv < 65535
    assert abs(gps.alt / 1000 - HOME.alt_m) < 15
    press = got["SCALED_PRESSURE"][-1]
    assert press.press_abs == pytest.approx(isa_pressure_hpa(HOME.alt_m), abs=4.5)
    assert -20 * 100 < press.temperature < 40 * 100
    status = got["SYS_STATUS"][-1]
    M = mavutil.mavlink
    five = (M.MAV_SYS_STATUS_SENSOR_3D_GYRO | M.MAV_SYS_STATUS_SENSOR_3D_ACCEL
            | M.MAV_SYS_STATUS_SENSOR_3D_MAG | M.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
            | M.MAV_SYS_STATUS_SENSOR_GPS)
    assert status.onboard_control_sensors_present & five == five
    assert status.onboard_control_sensors_enabled & five == five
    assert status.onboard_control_sensors_health & five == five


def test_sys_status_clears_the_bit_of_a_silent_sensor():
    """Health is truthful: a sensor that stops delivering loses its bit."""
    from amsim.mavlink import telemetry

    v = Vehicle(P, HOME, sensors=SensorConfig(seed=1))
    v.advance()
    M = mavutil.mavlink
    assert telemetry.sys_status(v).onboard_control_sensors_health & M.MAV_SYS_STATUS_SENSOR_GPS
    v.nav._last_s[list(Sensor).index(Sensor.GPS)] = -10.0  # no fix for 10 s
    assert not telemetry.sys_status(v).onboard_control_sensors_health & M.MAV_SYS_STATUS_SENSOR_GPS
    assert telemetry.sys_status(v).onboard_control_sensors_health & M.MAV_SYS_STATUS_SENSOR_3D_GYRO
