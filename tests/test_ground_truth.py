"""The truth on request (DESIGN §9): SIM_STATE and HIL_STATE_QUATERNION carry the plant's state
``vehicle.x``, never the estimate; asked by MAV_CMD_REQUEST_MESSAGE or SET_MESSAGE_INTERVAL, as
MAVSDK's ``telemetry.ground_truth`` asks for it."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from amsim.geo import Home
from amsim.mavlink.dialect import mavlink, roundtrip
from amsim.mavlink.vehicle import MavlinkVehicle
from amsim.params import Params
from amsim.physics.frames import R_BE
from amsim.sensors import SensorConfig
from amsim.vehicle import Vehicle
from tests.helpers.sitl import start_sitl, stop_sitl

M = mavlink
HOME = Home()


def _flying() -> tuple[Vehicle, MavlinkVehicle]:
    """A vehicle with noisy sensors, climbing after a takeoff: its estimate is off the truth."""
    clock = [0.0]
    v = Vehicle(Params(), HOME, sensors=SensorConfig(seed=7))
    mav = MavlinkVehicle(v, 1, wall_clock=lambda: clock[0])
    v.advance()
    assert v.arm(force=True).ok and v.takeoff(4.0).ok
    for _ in range(150):  # 3 s
        v.advance()
    assert v.x[2] < -1.0, "not climbing"
    return v, mav


def _request(mav: MavlinkVehicle, msg_id: int) -> list:
    cmd = roundtrip(M.MAVLink_command_long_message(1, 1, M.MAV_CMD_REQUEST_MESSAGE, 0, msg_id,
                                                   0, 0, 0, 0, 0, 0))
    return [roundtrip(m, 1, 1) for m in mav.handle(cmd, "test")]


def test_requested_truth_is_the_plant_state_not_the_estimate():
    v, mav = _flying()
    lat, lon, alt = v.origin.lla_from_ned(*(float(c) for c in v.x[0:3]))
    v_ned = R_BE(v.x[3], v.x[4], v.x[5]) @ v.x[6:9]
    ack, sim = _request(mav, M.MAVLINK_MSG_ID_SIM_STATE)
    assert (ack.get_type(), ack.result) == ("COMMAND_ACK", M.MAV_RESULT_ACCEPTED)
    assert sim.get_type() == "SIM_STATE"
    assert (sim.lat_int, sim.lon_int) == (round(lat * 1e7), round(lon * 1e7))
    assert sim.alt == pytest.approx(alt, abs=1e-3)  # float32 of ~500 m
    assert (sim.roll, sim.pitch, sim.yaw) == pytest.approx(tuple(v.x[3:6]), abs=1e-6)
    assert (sim.vn, sim.ve, sim.vd) == pytest.approx(tuple(v_ned), abs=1e-5)
    assert (sim.xgyro, sim.ygyro, sim.zgyro) == pytest.approx(tuple(v.x[9:12]), abs=1e-6)
    assert sim.zacc < -5.0  # the rotors' specific force, upwards (FRD z down)

    ack, hil = _request(mav, M.MAVLINK_MSG_ID_HIL_STATE_QUATERNION)
    assert ack.result == M.MAV_RESULT_ACCEPTED and hil.get_type() == "HIL_STATE_QUATERNION"
    assert (hil.lat, hil.lon, hil.alt) == (round(lat * 1e7), round(lon * 1e7), round(alt * 1000))
    assert (hil.vx, hil.vy, hil.vz) == tuple(round(c * 100) for c in v_ned)
    assert hil.time_usec == int(v.time_s * 1e6)

    # and that is not what the estimator believes (GLOBAL_POSITION_INT): the truth is the truth
    ack, est = _request(mav, M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT)
    assert (est.lat, est.lon, est.alt) != (hil.lat, hil.lon, hil.alt)
    assert abs(est.alt - hil.alt) < 5000  # but near it (mm)


def test_truth_streams_by_set_message_interval_on_sim_time():
    v, mav = _flying()
    on = roundtrip(M.MAVLink_command_long_message(
        1, 1, M.MAV_CMD_SET_MESSAGE_INTERVAL, 0, M.MAVLINK_MSG_ID_HIL_STATE_QUATERNION, 1e5,
        0, 0, 0, 0, 0))
    (ack,) = mav.handle(on, "test")
    assert ack.result == M.MAV_RESULT_ACCEPTED
    sent = []
    for _ in range(100):  # 2 s of sim time
        v.advance()
        lat, lon, alt = v.origin.lla_from_ned(*(float(c) for c in v.x[0:3]))
        for m in mav.tick():
            if m.get_type() == "HIL_STATE_QUATERNION":
                got = roundtrip(m, 1, 1)
                sent.append((got.lat, got.lon, got.alt))
                assert sent[-1] == (round(lat * 1e7), round(lon * 1e7), round(alt * 1000))
    assert 19 <= len(sent) <= 21  # 10 Hz
    assert len(set(sent)) == len(sent)  # climbing: each one where the vehicle was then
    # not streamed unless asked
    fresh = MavlinkVehicle(Vehicle(Params(), HOME), 1)
    assert M.MAVLINK_MSG_ID_SIM_STATE not in fresh.streams.intervals_s()
    assert M.MAVLINK_MSG_ID_HIL_STATE_QUATERNION not in fresh.streams.intervals_s()


mavsdk = pytest.importorskip("mavsdk")
from mavsdk import ComponentType, Configuration, Mavsdk  # noqa: E402
from mavsdk.plugins.telemetry import Telemetry  # noqa: E402


def test_mavsdk_ground_truth_is_the_vehicle_position():
    """MAVSDK's ``telemetry.ground_truth`` (HIL_STATE_QUATERNION) gives the truth: the vehicle
    resting at home, to the message's resolution (1e-7 deg, 1 mm), while its estimate
    (``telemetry.position``) wanders with the GPS noise."""
    sitl = start_sitl(speedup=10)
    try:
        with Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION)) as m:
            m.add_any_connection(f"tcpout://127.0.0.1:{sitl.tcp_port}")
            system = m.first_autopilot(15.0)
            assert system is not None, "MAVSDK discovered no autopilot"
            t = Telemetry(system)
            t.set_rate_ground_truth(10.0)
            deadline = time.monotonic() + 30.0
            gt = t.ground_truth()
            while math.isnan(gt.latitude_deg) and time.monotonic() < deadline:
                time.sleep(0.2)
                gt = t.ground_truth()
            assert not math.isnan(gt.latitude_deg), "no ground truth from MAVSDK"
            assert gt.latitude_deg == pytest.approx(HOME.lat_deg, abs=1.1e-7)
            assert gt.longitude_deg == pytest.approx(HOME.lon_deg, abs=1.1e-7)
            assert gt.absolute_altitude_m == pytest.approx(HOME.alt_m, abs=0.01)
            est = t.position()
            while math.isnan(est.latitude_deg) and time.monotonic() < deadline:
                time.sleep(0.2)  # the estimate's first GLOBAL_POSITION_INT may come later
                est = t.position()
            assert np.hypot(est.latitude_deg - gt.latitude_deg,
                            est.longitude_deg - gt.longitude_deg) < 1e-4  # within ~10 m
        assert sitl.proc.poll() is None, "amsim exited during the test"
    finally:
        stop_sitl(sitl)
