"""Failure injection (DESIGN §9, docs/failures.md): MAV_CMD_INJECT_FAILURE on the vehicle's
MAVLink side (real encoding, no I/O), what the plant and the autopilot then do; the scheduled
SIM_ fault in a headless amsim.api run."""

from __future__ import annotations

import math

import numpy as np
import pytest

from amsim.api import Simulation
from amsim.geo import Home
from amsim.mavlink.dialect import mavlink, roundtrip
from amsim.mavlink.modes import Mode
from amsim.mavlink.vehicle import MavlinkVehicle
from amsim.params import Params, with_values
from amsim.physics import state as ix
from amsim.sensors import SensorConfig
from amsim.vehicle import Vehicle
from amsim.world import load_world

M = mavlink
HOME = Home()
GPS, MAG, BARO, GYRO, ACCEL = (M.FAILURE_UNIT_SENSOR_GPS, M.FAILURE_UNIT_SENSOR_MAG,
                               M.FAILURE_UNIT_SENSOR_BARO, M.FAILURE_UNIT_SENSOR_GYRO,
                               M.FAILURE_UNIT_SENSOR_ACCEL)
MOTOR, BATTERY, LINK = (M.FAILURE_UNIT_SYSTEM_MOTOR, M.FAILURE_UNIT_SYSTEM_BATTERY,
                        M.FAILURE_UNIT_SYSTEM_MAVLINK_SIGNAL)


class Rig:
    """A vehicle with its MAVLink side; messages go through the real codec."""

    def __init__(self, params: Params | None = None, seed: int | None = 3) -> None:
        sensors = SensorConfig(seed=seed) if seed is not None else None
        self.v = Vehicle(params or Params(), HOME, sensors=sensors)
        self.mav = MavlinkVehicle(self.v, 1, wall_clock=lambda: self.v.time_s)
        self.out: list = []
        self.v.advance()

    def inject(self, unit: int, kind: int, instance: int = 0) -> int:
        cmd = roundtrip(M.MAVLink_command_long_message(1, 1, M.MAV_CMD_INJECT_FAILURE, 0, unit,
                                                       kind, instance, 0, 0, 0, 0))
        acks = [m for m in map(lambda m: roundtrip(m, 1, 1), self.mav.handle(cmd, "test"))
                if m.get_type() == "COMMAND_ACK"]
        return acks[0].result

    def run(self, seconds: float, until=None) -> None:
        for _ in range(round(seconds / 0.02)):
            self.v.advance()
            self.out += self.mav.tick()
            if until is not None and until(self.v):
                return

    def texts(self) -> list[str]:
        """The STATUSTEXTs, chunks joined by their id."""
        out: dict = {}
        for m in self.out:
            if m.get_type() == "STATUSTEXT":
                key = m.id if m.id else object()
                out[key] = out.get(key, "") + m.text
        return list(out.values())

    def last(self, kind: str):
        return [m for m in self.out if m.get_type() == kind][-1]

    def hover(self, alt_m: float = 4.0) -> None:
        assert self.v.arm(force=True).ok and self.v.takeoff(alt_m).ok
        self.run(20.0, until=lambda v: v.mode is Mode.FLY)
        assert self.v.mode is Mode.FLY and -self.v.x[ix.D] > alt_m - 0.5


def _tilt_deg(x: np.ndarray) -> float:
    return math.degrees(math.acos(min(1.0, math.cos(x[ix.ROLL]) * math.cos(x[ix.PITCH]))))


def test_dead_rotor_in_flight_tumbles_and_says_emergency():
    """Rotor A off at 4 m: the quadrotor cannot hold its attitude (the truth tilts past 60°
    or it falls to the ground); the vehicle says so as an EMERGENCY and its HEARTBEAT is
    MAV_STATE_EMERGENCY; SYS_STATUS clears the motor outputs' health bit."""
    r = Rig()
    r.hover()
    assert r.inject(MOTOR, M.FAILURE_TYPE_OFF, 1) == M.MAV_RESULT_ACCEPTED
    worst = [0.0]

    def lost(v):
        worst[0] = max(worst[0], _tilt_deg(v.x))
        return v.failure_emergency and r.out and r.last("HEARTBEAT").system_status \
            == M.MAV_STATE_EMERGENCY and worst[0] > 60.0
    r.run(5.0, until=lost)
    assert worst[0] > 60.0 or -r.v.x[ix.D] < 0.5, f"still upright: tilt {worst[0]:.0f}°"
    assert any("rotor A failed (off): cannot hold attitude" in t for t in r.texts()), r.texts()
    assert r.last("HEARTBEAT").system_status == M.MAV_STATE_EMERGENCY
    r.run(1.1)
    assert not r.last("SYS_STATUS").onboard_control_sensors_health \
        & M.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS


def test_stuck_rotor_cannot_hold_attitude():
    """Rotor B stuck at its hover speed: the controller cannot steer with it; it tilts away."""
    r = Rig()
    r.hover()
    assert r.inject(MOTOR, M.FAILURE_TYPE_STUCK, 2) == M.MAV_RESULT_ACCEPTED
    r.v.goto(30.0, 0.0, r.v.x[ix.D])  # a manoeuvre needs the stuck rotor
    worst = [0.0]
    r.run(10.0, until=lambda v: worst.append(_tilt_deg(v.x)) or max(worst) > 60.0)
    assert max(worst) > 60.0 or -r.v.x[ix.D] < 0.5, f"held with a stuck rotor: {max(worst):.0f}°"
    assert any("rotor B failed (stuck)" in t for t in r.texts())


def test_slow_rotor_lands():
    """Rotor C slow (SIM_MOT_SLOW of its speed): a partial loss; the vehicle lands upright."""
    r = Rig()
    r.hover()
    assert r.inject(MOTOR, M.FAILURE_TYPE_SLOW, 3) == M.MAV_RESULT_ACCEPTED
    r.run(0.1)
    assert r.v.mode is Mode.LAND
    assert any("rotor C failed (slow): partial thrust loss, landing" in t for t in r.texts())
    worst = [0.0]
    r.run(40.0, until=lambda v: worst.append(_tilt_deg(v.x)) or not v.airborne)
    assert not r.v.airborne, "did not land"
    assert max(worst) < 30.0


def test_gps_lost_in_flight_holds_altitude_and_lands():
    r = Rig()
    r.hover()
    assert r.inject(GPS, M.FAILURE_TYPE_OFF) == M.MAV_RESULT_ACCEPTED
    r.run(1.5)
    assert r.v.mode is Mode.LAND
    assert any("GPS failed (off): holding altitude, landing" in t for t in r.texts())
    assert r.last("GPS_RAW_INT").fix_type < M.GPS_FIX_TYPE_3D_FIX
    assert not r.last("SYS_STATUS").onboard_control_sensors_health & M.MAV_SYS_STATUS_SENSOR_GPS
    assert r.last("HEARTBEAT").system_status == M.MAV_STATE_CRITICAL
    r.run(40.0, until=lambda v: not v.airborne)
    assert not r.v.airborne, "did not land without GPS"
    assert r.v.max_touchdown_speed_m_s < 1.5


def test_gps_lost_on_the_ground_stops():
    r = Rig()
    assert r.v.arm(force=True).ok
    r.v.goto(50.0, 0.0)
    r.run(3.0)
    assert r.inject(GPS, M.FAILURE_TYPE_OFF) == M.MAV_RESULT_ACCEPTED
    r.run(0.1)
    assert r.v.mode is Mode.HOLD
    assert any("GPS failed (off): stopping" in t for t in r.texts())
    r.run(5.0)
    assert abs(r.v.x[ix.U]) < 0.05, "still driving"


@pytest.mark.parametrize("unit,bit", [
    (GYRO, M.MAV_SYS_STATUS_SENSOR_3D_GYRO), (ACCEL, M.MAV_SYS_STATUS_SENSOR_3D_ACCEL),
    (MAG, M.MAV_SYS_STATUS_SENSOR_3D_MAG), (BARO, M.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE),
    (GPS, M.MAV_SYS_STATUS_SENSOR_GPS)])
@pytest.mark.parametrize("kind", [M.FAILURE_TYPE_OFF, M.FAILURE_TYPE_STUCK,
                                  M.FAILURE_TYPE_GARBAGE, M.FAILURE_TYPE_WRONG])
def test_bad_sensor_data_is_flagged_unhealthy_and_cleared(unit, bit, kind):
    """Each sensor failure clears the sensor's SYS_STATUS health bit (present and enabled stay
    set), is said in a STATUSTEXT, and FAILURE_TYPE_OK brings the bit back."""
    r = Rig()
    r.run(1.1)
    assert r.last("SYS_STATUS").onboard_control_sensors_health & bit
    assert r.inject(unit, kind) == M.MAV_RESULT_ACCEPTED
    r.run(1.1)
    s = r.last("SYS_STATUS")
    assert not s.onboard_control_sensors_health & bit
    assert s.onboard_control_sensors_present & bit and s.onboard_control_sensors_enabled & bit
    assert any("failed (" in t for t in r.texts())
    assert r.inject(unit, M.FAILURE_TYPE_OK) == M.MAV_RESULT_ACCEPTED
    r.run(1.1)
    assert r.last("SYS_STATUS").onboard_control_sensors_health & bit
    assert any(t.startswith("Failure: ") and t.endswith(" cleared") for t in r.texts())


def test_sensor_failures_change_the_readings():
    """Stuck keeps a reading, wrong offsets it, garbage is far off, off gives no GPS fix."""
    r = Rig()
    r.run(1.0)
    assert r.inject(BARO, M.FAILURE_TYPE_STUCK) == M.MAV_RESULT_ACCEPTED
    r.run(0.5)
    p0 = r.v.nav.baro.pressure_hPa
    r.run(1.0)
    assert r.v.nav.baro.pressure_hPa == p0
    assert r.inject(GPS, M.FAILURE_TYPE_WRONG) == M.MAV_RESULT_ACCEPTED
    r.run(1.0)
    n = r.v.origin.ned_from_lla(r.v.nav.gps.lat_deg, r.v.nav.gps.lon_deg, HOME.alt_m)[0]
    assert n == pytest.approx(100.0, abs=10.0)
    assert r.inject(MAG, M.FAILURE_TYPE_GARBAGE) == M.MAV_RESULT_ACCEPTED
    r.run(1.0)
    assert np.linalg.norm(r.v.nav.imu.mag_b_gauss) > 1.0  # the earth's field is ~0.5 G


def test_battery_failure_drops_the_charge_and_the_failsafe_acts():
    r = Rig()
    r.hover()
    before = r.v.battery.remaining_pct
    assert r.inject(BATTERY, M.FAILURE_TYPE_OFF) == M.MAV_RESULT_ACCEPTED
    r.run(0.1)
    assert r.v.battery.remaining_pct == pytest.approx(before - 50.0, abs=0.5)
    assert any("battery failed (off): charge" in t for t in r.texts())
    assert r.inject(BATTERY, M.FAILURE_TYPE_WRONG) == M.MAV_RESULT_ACCEPTED  # not a repeat
    r.run(0.2)
    assert r.v.battery.remaining_pct < 10.0
    assert r.v.mode in (Mode.LAND, Mode.RTL)  # the critical battery failsafe


def test_link_failure_silences_the_vehicle_for_a_while():
    """SYSTEM_MAVLINK_SIGNAL off: nothing sent or heard for SIM_FAIL_LINK_S (sim time)."""
    r = Rig(with_values(Params(), {"SIM_FAIL_LINK_S": 4.0}))
    assert r.inject(LINK, M.FAILURE_TYPE_OFF) == M.MAV_RESULT_ACCEPTED
    t0, r.out = r.v.time_s, []
    r.run(3.9)
    assert r.out == []
    ping = roundtrip(M.MAVLink_command_long_message(1, 1, M.MAV_CMD_REQUEST_MESSAGE, 0,
                                                    M.MAVLINK_MSG_ID_SYS_STATUS, 0, 0, 0, 0, 0, 0))
    assert r.mav.handle(ping, "test") == []
    r.run(0.2)
    beats = [m for m in r.out if m.get_type() == "HEARTBEAT"]
    assert beats and r.v.time_s - t0 >= 4.0
    assert r.mav.handle(ping, "test")


def test_dead_wheel_turns_the_rover_and_it_stops():
    """Wheel E off while driving straight: the rover veers (the plant turns on one wheel),
    says it cannot steer and holds; the wheel's PWM output reads neutral."""
    r = Rig()
    assert r.v.arm(force=True).ok
    r.v.goto(100.0, 0.0)
    r.run(5.0)
    psi0 = r.v.x[ix.YAW]
    assert r.inject(MOTOR, M.FAILURE_TYPE_OFF, 5) == M.MAV_RESULT_ACCEPTED
    r.run(0.5)
    assert r.v.mode is Mode.HOLD
    assert any("wheel E failed (off): cannot steer, stopping" in t for t in r.texts())
    assert r.v.actuators[4] == 0.0
    assert abs(r.v.x[ix.YAW] - psi0) > 0.01 or abs(r.v.x[ix.U]) < 0.05


def _sea(tmp_path):
    """A world that is a 10 km lake around home."""
    ring = [HOME.lla_from_ned(5000.0 * math.cos(a), 5000.0 * math.sin(a), 0.0)[:2]
            for a in np.linspace(0.0, 2.0 * math.pi, 17)[:-1]]
    ring.append(ring[0])
    coords = ", ".join(f"[{lon:.7f}, {lat:.7f}]" for lat, lon in ring)
    path = tmp_path / "world.toml"
    path.write_text('[ground]\n[[water]]\nname = "sea"\n'
                    f'geometry = {{ type = "Polygon", coordinates = [[{coords}]] }}\n')
    return load_world(path, HOME)


def test_stuck_pump_keeps_pushing_on_water(tmp_path):
    """Pump G stuck while sailing: the autopilot says it cannot steer and holds, but the
    stuck pump keeps pushing: the vessel keeps moving and turns (honest physics)."""
    v = Vehicle(Params(), HOME, world=_sea(tmp_path))
    assert v.env.name == "WATER"
    r = Rig.__new__(Rig)
    r.v, r.out = v, []
    r.mav = MavlinkVehicle(v, 1, wall_clock=lambda: v.time_s)
    v.advance()
    assert v.arm(force=True).ok
    v.goto(200.0, 0.0)
    r.run(8.0)
    assert r.inject(MOTOR, M.FAILURE_TYPE_STUCK, 7) == M.MAV_RESULT_ACCEPTED
    psi0 = v.x[ix.YAW]
    r.run(10.0)
    assert v.mode is Mode.HOLD
    assert any("pump G failed (stuck): cannot steer, stopping" in t for t in r.texts())
    assert abs(v.x[ix.U]) > 0.05 and abs(v.x[ix.YAW] - psi0) > 0.2, "a stuck pump stopped"
    assert r.inject(MOTOR, M.FAILURE_TYPE_OK, 7) == M.MAV_RESULT_ACCEPTED
    r.run(15.0)
    assert abs(v.x[ix.U]) < 0.3  # cleared: HOLD stops it


def test_refusals():
    r = Rig(with_values(Params(), {"SIM_FAIL_EN": 0}))
    assert r.inject(GPS, M.FAILURE_TYPE_OFF) == M.MAV_RESULT_DENIED
    r = Rig()
    assert r.inject(MOTOR, M.FAILURE_TYPE_OFF, 9) == M.MAV_RESULT_DENIED
    assert r.inject(GPS, M.FAILURE_TYPE_SLOW) == M.MAV_RESULT_UNSUPPORTED
    assert r.inject(M.FAILURE_UNIT_SENSOR_AIRSPEED, M.FAILURE_TYPE_OFF) \
        == M.MAV_RESULT_UNSUPPORTED
    assert r.v.failures.active == {}


def test_scheduled_failure_in_a_headless_api_run():
    """SIM_FAIL_UNIT/TYPE/INST/T_S: rotor A dies at t = 12 s of a hover; the API run shows
    the tumble and the EMERGENCY text."""
    sim = Simulation(seed=1)
    sim.set_params({"SIM_FAIL_UNIT": MOTOR, "SIM_FAIL_TYPE": M.FAILURE_TYPE_OFF,
                    "SIM_FAIL_INST": 1, "SIM_FAIL_T_S": 12.0})
    sim.arm(force=True)
    sim.takeoff(4.0)
    sim.run_for(11.5)
    assert sim.mode is Mode.FLY and sim.vehicle.failures.active == {}
    sim.run_for(3.0)
    assert sim.vehicle.failures.rotors_lost
    texts = [e.text for e in sim.events]
    assert any("rotor A failed (off): cannot hold attitude" in t for t in texts), texts
    t = sim.truth
    a = t.attitude
    assert abs(a.roll_deg) > 45 or abs(a.pitch_deg) > 45 or t.position.down_m > -0.5


def test_api_injects_by_name_and_the_water_sensor_param():
    sim = Simulation(seed=2)
    sim.inject_failure("GPS", "OFF")
    sim.run_for(2.0)
    assert not sim.vehicle.nav.healthy[next(s for s in sim.vehicle.nav.healthy
                                            if s.name == "GPS")]
    sim.inject_failure("GPS", "OK")
    sim.set_params({"SIM_WTR_FAIL": 4})  # wrong: on dry land it reads wet
    sim.run_for(1.0)
    assert sim.vehicle.nav.water_detected
    assert any(e.text == "Water sensor: wet" for e in sim.events)
