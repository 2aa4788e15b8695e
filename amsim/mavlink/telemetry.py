"""The vehicle's telemetry messages, each a pure function of the vehicle's public state.

Attitude, position and velocity are what the estimator believes (``vehicle.nav.estimate``,
``nav.velocity_ned_m_s``), never the truth, except in SIM_STATE and HIL_STATE_QUATERNION, which
carry nothing but the truth (``vehicle.x``, DESIGN §9); the sensor messages carry the sensors' last
samples (``nav.gps``, ``nav.imu``, ``nav.baro``). What a builder needs beyond the vehicle
(whether the GCS is lost, the system id, the time of day) is an argument. A builder of a
generated message class is a :class:`Streamed`: ``builder(v)`` is the message,
``builder.fields(v)`` its constructor's arguments, which the codec packs without building
the message (``(builder.kind, fields)``, :mod:`amsim.mavlink.frames`: the same bytes).
:data:`VEHICLE_BUILDERS` maps the message ids that need nothing else to their builder; the
adapter (:class:`amsim.mavlink.vehicle.MavlinkVehicle`) adds the others. No I/O.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

import numpy as np

from amsim import __version__
from amsim.actuators import Environment, pwm_us
from amsim.failures import Unit
from amsim.mavlink import modes
from amsim.mavlink.dialect import MAVLinkMessage, ProtocolVersionMessage, mavlink
from amsim.mavlink.frames import Kind
from amsim.mavlink.modes import Mode
from amsim.physics.frames import R_BE, quaternion_from_euler
from amsim.sensors import G0_M_S2, Sensor

if TYPE_CHECKING:
    from amsim.vehicle import Vehicle

__all__ = ["CAPABILITIES", "SENSORS", "VEHICLE_BUILDERS", "Streamed", "attitude", "attitude_quaternion",
           "autopilot_version", "battery_status", "boot_ms", "current_mode", "extended_sys_state",
           "global_position_int", "gps_raw_int", "heartbeat", "hil_state_quaternion",
           "home_position", "local_position_ned", "mission_current", "protocol_version",
           "scaled_imu", "scaled_pressure", "servo_output_raw", "sim_state", "sys_status", "system_time",
           "vfr_hud"]

M = mavlink

_MAV_TYPE = {env: modes.mav_type_of_environment(env) for env in Environment}
CAPABILITIES = (M.MAV_PROTOCOL_CAPABILITY_MAVLINK2 | M.MAV_PROTOCOL_CAPABILITY_MISSION_INT
                | M.MAV_PROTOCOL_CAPABILITY_COMMAND_INT | M.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
                | M.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE | M.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
                | M.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
                | M.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE)
"""AUTOPILOT_VERSION.capabilities: what the vehicle speaks."""
# SYS_STATUS sensors the robot has (Fig. 3): gyro, accel, mag, baro, GPS, motors, battery
SENSORS = (M.MAV_SYS_STATUS_SENSOR_3D_GYRO | M.MAV_SYS_STATUS_SENSOR_3D_ACCEL
           | M.MAV_SYS_STATUS_SENSOR_3D_MAG | M.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
           | M.MAV_SYS_STATUS_SENSOR_GPS | M.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
           | M.MAV_SYS_STATUS_SENSOR_BATTERY | M.MAV_SYS_STATUS_PREARM_CHECK)
"""SYS_STATUS present and enabled sensors (without the geofence, set while a fence is)."""
_SENSOR_BIT = {Sensor.GYRO: M.MAV_SYS_STATUS_SENSOR_3D_GYRO,
               Sensor.ACCEL: M.MAV_SYS_STATUS_SENSOR_3D_ACCEL,
               Sensor.MAG: M.MAV_SYS_STATUS_SENSOR_3D_MAG,
               Sensor.BARO: M.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE,
               Sensor.GPS: M.MAV_SYS_STATUS_SENSOR_GPS}

_MAVLINK_VERSION = 3  # HEARTBEAT.mavlink_version: 3 for MAVLink 1.0 and later (no enum)
_LOAD_PERMILLE = 150  # SYS_STATUS.load: a constant 15 %
_UINT16_UNKNOWN = 65535  # GPS_RAW_INT.cog unknown; BATTERY_STATUS voltages of absent cells
_CELLS = 3  # the 3S LiPo of the paper's robot
_CELL_SLOTS = 10  # BATTERY_STATUS.voltages
_BATTERY_TEMPERATURE_CDEG = 2500  # 25 degC
_MAVLINK2_VERSION = 200  # PROTOCOL_VERSION: MAVLink 2 only
_USB_VENDOR_ID = 0x1209  # pid.codes, open-source hardware
_USB_PRODUCT_ID = 0x5A11
_UID_PREFIX = 0x414D53494D000000  # "AMSIM" and the system id


class Streamed:
    """A telemetry builder: ``fields(*args)`` gives the arguments of ``kind``'s message class
    (what the codec packs, :mod:`amsim.mavlink.frames`); calling it gives the message."""

    def __init__(self, kind: Kind, fields: Callable[..., tuple]) -> None:
        self.kind, self.fields = kind, fields
        self.__name__, self.__doc__ = fields.__name__, fields.__doc__

    def __call__(self, *args: Any, **kwargs: Any) -> MAVLinkMessage:
        return self.kind.cls(*self.fields(*args, **kwargs))


def _streamed(cls: type) -> Callable[[Callable[..., tuple]], Streamed]:
    return lambda fields: Streamed(Kind(cls), fields)


def boot_ms(v: Vehicle) -> int:
    """``time_boot_ms``: sim time since start, in ms (wraps at 2³²)."""
    return int(v.time_s * 1000) & 0xFFFFFFFF


@_streamed(M.MAVLink_heartbeat_message)
def heartbeat(v: Vehicle, gcs_lost: bool = False) -> tuple:
    """HEARTBEAT: the environment's MAV_TYPE, the mode, armed, and CRITICAL in a failsafe."""
    base = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    if v.armed:
        base |= M.MAV_MODE_FLAG_SAFETY_ARMED
    if v.mode is Mode.AUTO:
        base |= M.MAV_MODE_FLAG_AUTO_ENABLED
    elif v.mode in (Mode.FLY, Mode.DRIVE, Mode.SAIL):
        base |= M.MAV_MODE_FLAG_GUIDED_ENABLED
    state = M.MAV_STATE_ACTIVE if v.armed else M.MAV_STATE_STANDBY
    if v.armed and (v.failsafe_active or gcs_lost or v.failure_critical):
        state = M.MAV_STATE_CRITICAL  # a failsafe or a failure is in force (as ArduPilot reports it)
    if v.failure_emergency:
        state = M.MAV_STATE_EMERGENCY  # a rotor lost in the air (docs/failures.md)
    return (_MAV_TYPE[v.env], M.MAV_AUTOPILOT_GENERIC, base,
                                       v.mode.custom_mode, state, _MAVLINK_VERSION)


@_streamed(M.MAVLink_sys_status_message)
def sys_status(v: Vehicle) -> tuple:
    """SYS_STATUS: sensor health (a silent sensor, a failed pre-arm check, a critical battery
    or a fence breach clears its bit), the battery."""
    health = SENSORS
    for sensor, ok in v.nav.healthy.items():
        if not ok:
            health &= ~_SENSOR_BIT.get(sensor, 0)
    if v.prearm_failure():
        health &= ~M.MAV_SYS_STATUS_PREARM_CHECK
    if v.battery.remaining_pct <= v.params.failsafe.batt_crit_pct:
        health &= ~M.MAV_SYS_STATUS_SENSOR_BATTERY
    if v.failures.failed(Unit.MOTOR):
        health &= ~M.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
    b = v.battery
    # the geofence health bit means "not breached" (as ArduPilot sets it; MAVProxy
    # announces a breach when it is clear); present and enabled while a fence is set
    present = SENSORS | (M.MAV_SYS_STATUS_GEOFENCE if v.fence.shapes else 0)
    if not v.fence_breach:
        health |= M.MAV_SYS_STATUS_GEOFENCE
    return (
        present, present, health, _LOAD_PERMILLE, int(b.voltage_v * 1000), b.current_cA,
        int(b.remaining_pct), 0, 0, 0, 0, 0, 0)


@_streamed(M.MAVLink_attitude_message)
def attitude(v: Vehicle) -> tuple:
    """ATTITUDE (estimate): roll, pitch, yaw in (-π, π], body rates."""
    x = v.nav.estimate.tolist()  # (Python floats: the same values, faster to index and pack)
    yaw = x[5] % (2 * math.pi)
    return (boot_ms(v), x[3], x[4], yaw - (2 * math.pi if yaw > math.pi else 0.0),
            x[9], x[10], x[11])


@_streamed(M.MAVLink_attitude_quaternion_message)
def attitude_quaternion(v: Vehicle) -> tuple:
    """ATTITUDE_QUATERNION (estimate)."""
    x = v.nav.estimate.tolist()
    q = quaternion_from_euler(x[3], x[4], x[5])
    return (boot_ms(v), *q, x[9], x[10], x[11])


@_streamed(M.MAVLink_global_position_int_message)
def global_position_int(v: Vehicle) -> tuple:
    """GLOBAL_POSITION_INT (estimate): position, altitude AMSL and above home, NED velocity."""
    x = v.nav.estimate.tolist()
    lat, lon, alt = v.origin.lla_from_ned(x[0], x[1], x[2])
    vel = v.nav.velocity_ned_m_s.tolist()
    rel = (v.home_ned[2] - x[2])
    hdg = int(math.degrees(x[5]) % 360 * 100)
    return (
        boot_ms(v), int(lat * 1e7), int(lon * 1e7), int(alt * 1000), int(rel * 1000),
        int(vel[0] * 100), int(vel[1] * 100), int(vel[2] * 100), hdg)


@_streamed(M.MAVLink_gps_raw_int_message)
def gps_raw_int(v: Vehicle) -> tuple:
    """GPS_RAW_INT: the receiver's last fix."""
    g = v.nav.gps
    vel = g.v_ned_m_s
    gs = math.hypot(vel[0], vel[1])
    cog = (round(math.degrees(math.atan2(vel[1], vel[0])) % 360 * 100) % 36000 if gs > 0.05
           else _UINT16_UNKNOWN)
    # u-blox NEO-6M (amsim.sensors.Neo6mSpec): eph/epv are HDOP/VDOP x 100; h_acc,
    # v_acc (mm) and vel_acc (mm/s) the 1-sigma accuracies of the extension fields
    return (
        int(g.time_s * 1e6), g.fix_type.value, round(g.lat_deg * 1e7), round(g.lon_deg * 1e7),
        round(g.alt_m * 1000), g.eph, g.epv, round(gs * 100), cog, g.satellites,
        0, round(g.h_acc_m * 1000), round(g.v_acc_m * 1000),
        round(g.vel_acc_m_s * 1000), 0, 0)


@_streamed(M.MAVLink_local_position_ned_message)
def local_position_ned(v: Vehicle) -> tuple:
    """LOCAL_POSITION_NED (estimate), in the frame at the origin."""
    x = v.nav.estimate.tolist()
    vel = v.nav.velocity_ned_m_s.tolist()
    return (boot_ms(v), x[0], x[1], x[2], vel[0], vel[1], vel[2])


@_streamed(M.MAVLink_vfr_hud_message)
def vfr_hud(v: Vehicle) -> tuple:
    """VFR_HUD (estimate): ground speed, heading, throttle (rotors or wheels/pumps)."""
    x = v.nav.estimate.tolist()
    vel = v.nav.velocity_ned_m_s.tolist()
    gs = math.hypot(vel[0], vel[1])
    act = v.actuators.tolist()  # (max of Python floats: the same largest element as np.max)
    throttle = int(100 * (max(act[0:4]) if v.airborne else max(abs(a) for a in act[4:8])))
    return (gs, gs, int(math.degrees(x[5]) % 360), throttle, v.origin.alt_m - x[2], -vel[2])


@_streamed(M.MAVLink_extended_sys_state_message)
def extended_sys_state(v: Vehicle) -> tuple:
    """EXTENDED_SYS_STATE: the landed state."""
    return (M.MAV_VTOL_STATE_UNDEFINED, int(v.landed_state))


@_streamed(M.MAVLink_battery_status_message)
def battery_status(v: Vehicle) -> tuple:
    """BATTERY_STATUS: three equal cells, current, charge used, remaining."""
    b = v.battery
    cell_mv = int(b.voltage_v / _CELLS * 1000)
    cells = [cell_mv] * _CELLS + [_UINT16_UNKNOWN] * (_CELL_SLOTS - _CELLS)
    return (
        0, M.MAV_BATTERY_FUNCTION_ALL, M.MAV_BATTERY_TYPE_LIPO, _BATTERY_TEMPERATURE_CDEG, cells,
        b.current_cA, int(b.used_ah * 1000), -1, int(b.remaining_pct))


@_streamed(M.MAVLink_home_position_message)
def home_position(v: Vehicle) -> tuple:
    """HOME_POSITION: home, and where it is in the local frame."""
    h = v.home
    n, e, d = v.home_ned
    return (int(h.lat_deg * 1e7), int(h.lon_deg * 1e7),
                                           int(h.alt_m * 1000), n, e, d, [1.0, 0, 0, 0],
                                           0.0, 0.0, 0.0)


@_streamed(M.MAVLink_mission_current_message)
def mission_current(v: Vehicle) -> tuple:
    """MISSION_CURRENT: the current item, the mission's size and state, AUTO or not."""
    total = len(v.mission)
    if not total:
        state = M.MISSION_STATE_NO_MISSION
    elif v.mission_done:
        state = M.MISSION_STATE_COMPLETE
    elif v.mode is Mode.AUTO:
        state = M.MISSION_STATE_ACTIVE
    elif v.mission_seq > 0:
        state = M.MISSION_STATE_PAUSED
    else:
        state = M.MISSION_STATE_NOT_STARTED
    seq = min(v.mission_seq, max(total - 1, 0))
    return (seq, total, state, 1 if v.mode is Mode.AUTO else 0)


@_streamed(M.MAVLink_servo_output_raw_message)
def servo_output_raw(v: Vehicle) -> tuple:
    """SERVO_OUTPUT_RAW: actuators A–H as PWM (Table 1)."""
    return (int(v.time_s * 1e6) & 0xFFFFFFFF, 0, *pwm_us(v.actuators.tolist()))


@_streamed(M.MAVLink_scaled_imu_message)
def scaled_imu(v: Vehicle) -> tuple:
    """SCALED_IMU: the last IMU sample (ADXL345, L3G4200D, HMC5883L: mG, mrad/s, mgauss)."""
    imu, g0 = v.nav.imu, G0_M_S2
    a, w, m = imu.accel_b_m_s2.tolist(), imu.gyro_b_rad_s.tolist(), imu.mag_b_gauss.tolist()
    temp_cdeg = round(v.nav.baro.temperature_degC * 100)
    return (
        boot_ms(v), round(a[0] / g0 * 1000), round(a[1] / g0 * 1000),
        round(a[2] / g0 * 1000), round(w[0] * 1000), round(w[1] * 1000), round(w[2] * 1000),
        round(m[0] * 1000), round(m[1] * 1000), round(m[2] * 1000), temp_cdeg or 1)


@_streamed(M.MAVLink_scaled_pressure_message)
def scaled_pressure(v: Vehicle) -> tuple:
    """SCALED_PRESSURE: the last barometer sample (BMP085, amsim.sensors.Bmp085Spec)."""
    b = v.nav.baro
    return (boot_ms(v), b.pressure_hPa, 0.0, round(b.temperature_degC * 100))


@_streamed(M.MAVLink_system_time_message)
def system_time(v: Vehicle, unix_s: float) -> tuple:
    """SYSTEM_TIME: ``unix_s`` (the time of day) and the sim time since boot."""
    return (int(unix_s * 1e6), boot_ms(v))


def current_mode(v: Vehicle) -> MAVLinkMessage:
    """CURRENT_MODE (standard modes)."""
    return modes.current_mode_message(v.mode)


def protocol_version() -> MAVLinkMessage:
    """PROTOCOL_VERSION: MAVLink 2 only (version 200); hashes unknown (zeros), as the spec allows."""
    return ProtocolVersionMessage(_MAVLINK2_VERSION, _MAVLINK2_VERSION, _MAVLINK2_VERSION,
                                  [0] * 8, [0] * 8)


@_streamed(M.MAVLink_autopilot_version_message)
def autopilot_version(system_id: int, ftp: bool = False) -> tuple:
    """AUTOPILOT_VERSION: capabilities (MAVLink FTP when the vehicle serves it), amsim's version
    as an official release, the ids."""
    major, minor, patch = (int(x) for x in __version__.split(".")[:3])
    sw = (major << 24) | (minor << 16) | (patch << 8) | M.FIRMWARE_VERSION_TYPE_OFFICIAL
    return (
        CAPABILITIES | (M.MAV_PROTOCOL_CAPABILITY_FTP if ftp else 0), sw, 0, 0, 0, [0] * 8, [0] * 8,
        [0] * 8, _USB_VENDOR_ID, _USB_PRODUCT_ID,
        _UID_PREFIX | system_id, [0] * 18)


# --------------------------------------------------------------- the truth (DESIGN §9)
def _truth(v: Vehicle) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The plant's state ``vehicle.x`` (never the estimate), its NED velocity and the body
    specific force of the last update (zeros before the first)."""
    x = v.x
    v_ned = R_BE(x[3], x[4], x[5]) @ x[6:9]
    truth = v.nav.truth
    f_b = truth.accel_b_m_s2 if truth is not None else np.zeros(3)
    return x, v_ned, f_b


@_streamed(M.MAVLink_sim_state_message)
def sim_state(v: Vehicle) -> tuple:
    """SIM_STATE: the truth (attitude, body rates and specific force, position, NED velocity)."""
    x, v_ned, f_b = _truth(v)
    lat, lon, alt = v.origin.lla_from_ned(float(x[0]), float(x[1]), float(x[2]))
    q = quaternion_from_euler(x[3], x[4], x[5])
    return (
        *q, x[3], x[4], x[5], f_b[0], f_b[1], f_b[2], x[9], x[10], x[11], lat, lon, alt,
        0.0, 0.0, v_ned[0], v_ned[1], v_ned[2], round(lat * 1e7), round(lon * 1e7))


@_streamed(M.MAVLink_hil_state_quaternion_message)
def hil_state_quaternion(v: Vehicle) -> tuple:
    """HIL_STATE_QUATERNION: the truth, as MAVSDK's ``telemetry.ground_truth`` reads it; the
    airspeeds are the speed over ground (the plant's air-relative speed is not kept)."""
    x, v_ned, f_b = _truth(v)
    lat, lon, alt = v.origin.lla_from_ned(float(x[0]), float(x[1]), float(x[2]))
    speed_cm_s = min(round(float(np.linalg.norm(v_ned)) * 100), _UINT16_UNKNOWN - 1)
    return (
        int(v.time_s * 1e6), quaternion_from_euler(x[3], x[4], x[5]), x[9], x[10], x[11],
        round(lat * 1e7), round(lon * 1e7), round(alt * 1000),
        round(v_ned[0] * 100), round(v_ned[1] * 100), round(v_ned[2] * 100),
        speed_cm_s, speed_cm_s, round(f_b[0] / G0_M_S2 * 1000), round(f_b[1] / G0_M_S2 * 1000),
        round(f_b[2] / G0_M_S2 * 1000))


VEHICLE_BUILDERS: Mapping[int, Callable[[Vehicle], MAVLinkMessage]] = MappingProxyType({
    M.MAVLINK_MSG_ID_SYS_STATUS: sys_status,
    M.MAVLINK_MSG_ID_ATTITUDE: attitude,
    M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: attitude_quaternion,
    M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: global_position_int,
    M.MAVLINK_MSG_ID_GPS_RAW_INT: gps_raw_int,
    M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: local_position_ned,
    M.MAVLINK_MSG_ID_VFR_HUD: vfr_hud,
    M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: extended_sys_state,
    M.MAVLINK_MSG_ID_BATTERY_STATUS: battery_status,
    M.MAVLINK_MSG_ID_HOME_POSITION: home_position,
    M.MAVLINK_MSG_ID_MISSION_CURRENT: mission_current,
    M.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW: servo_output_raw,
    M.MAVLINK_MSG_ID_SCALED_IMU: scaled_imu,
    M.MAVLINK_MSG_ID_SCALED_PRESSURE: scaled_pressure,
    M.MAVLINK_MSG_ID_CURRENT_MODE: current_mode,
    M.MAVLINK_MSG_ID_SIM_STATE: sim_state,
    M.MAVLINK_MSG_ID_HIL_STATE_QUATERNION: hil_state_quaternion,
})
"""Message id → builder, for the messages that are a function of the vehicle alone."""
