"""Telemetry scheduler: default rates over sim time, SET_MESSAGE_INTERVAL, data streams."""

import pytest

from amsim.mavlink.dialect import mavlink
from amsim.mavlink.streams import DEFAULT_INTERVALS_S, StreamScheduler

M = mavlink


def run(sched, seconds, step_s=0.0025, start_s=0.0):
    counts = {}
    n = round(seconds / step_s)
    for k in range(n):
        for msg_id in sched.due(start_s + k * step_s):
            counts[msg_id] = counts.get(msg_id, 0) + 1
    return counts


@pytest.mark.parametrize(
    ("msg_id", "rate_hz"),
    [
        (M.MAVLINK_MSG_ID_HEARTBEAT, 1),
        (M.MAVLINK_MSG_ID_ATTITUDE, 25),
        (M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION, 25),
        (M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, 25),
        (M.MAVLINK_MSG_ID_LOCAL_POSITION_NED, 25),
        (M.MAVLINK_MSG_ID_VFR_HUD, 10),
        (M.MAVLINK_MSG_ID_GPS_RAW_INT, 5),
        (M.MAVLINK_MSG_ID_HOME_POSITION, 0.5),
        (M.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW, 10),
        (M.MAVLINK_MSG_ID_SCALED_IMU, 10),
        (M.MAVLINK_MSG_ID_SCALED_PRESSURE, 10),
    ],
)
def test_default_rates_over_sim_time(msg_id, rate_hz):
    counts = run(StreamScheduler(), 20.0)
    assert abs(counts[msg_id] - rate_hz * 20) <= 1


def test_one_to_two_hz_group_and_table_complete():
    counts = run(StreamScheduler(), 10.0)
    for name in (
        "SYS_STATUS",
        "BATTERY_STATUS",
        "EXTENDED_SYS_STATE",
        "MISSION_CURRENT",
        "CURRENT_MODE",
        "SYSTEM_TIME",
    ):
        assert 10 <= counts[getattr(M, f"MAVLINK_MSG_ID_{name}")] <= 21
    assert len(DEFAULT_INTERVALS_S) == 17


def test_coarse_steps_do_not_burst():
    sched = StreamScheduler()
    assert M.MAVLINK_MSG_ID_ATTITUDE in sched.due(0.0)
    # a 1 s stall: one send, not 25
    assert sched.due(1.0).count(M.MAVLINK_MSG_ID_ATTITUDE) == 1
    counts = run(sched, 10.0, step_s=0.02, start_s=1.01)
    assert abs(counts[M.MAVLINK_MSG_ID_ATTITUDE] - 250) <= 2


def test_set_interval_semantics():
    sched = StreamScheduler()
    att = M.MAVLINK_MSG_ID_ATTITUDE
    assert sched.set_interval(att, 200_000)
    assert sched.interval_of(att) == 200_000
    assert abs(run(sched, 10.0)[att] - 50) <= 1
    assert sched.set_interval(att, -1)
    assert sched.interval_of(att) == -1
    assert att not in run(sched, 5.0)
    assert sched.set_interval(att, 0)
    assert sched.interval_of(att) == 40_000
    assert sched.set_interval(att, -5) is False
    assert sched.set_interval(999999, 1000) is False
    assert sched.interval_of(999999) == 0


def test_set_interval_enables_supported_non_default_message():
    sched = StreamScheduler()
    raw = M.MAVLINK_MSG_ID_RAW_IMU
    assert sched.interval_of(raw) == -1
    assert sched.set_interval(raw, 100_000)
    assert abs(run(sched, 5.0)[raw] - 50) <= 1
    assert sched.set_interval(raw, 0)  # default for a non-default stream: off
    assert sched.interval_of(raw) == -1


def test_faster_interval_takes_effect_immediately():
    sched = StreamScheduler()
    hb = M.MAVLINK_MSG_ID_HEARTBEAT
    assert hb in sched.due(0.0)
    sched.set_interval(hb, 100_000)
    assert hb not in sched.due(0.05)
    assert hb in sched.due(0.1)


def test_request_data_stream_groups():
    sched = StreamScheduler()
    assert sched.request_data_stream(M.MAV_DATA_STREAM_POSITION, 2, True)
    assert sched.interval_of(M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT) == 500_000
    assert sched.interval_of(M.MAVLINK_MSG_ID_LOCAL_POSITION_NED) == 500_000
    assert sched.request_data_stream(M.MAV_DATA_STREAM_EXTRA1, 4, False)
    assert sched.interval_of(M.MAVLINK_MSG_ID_ATTITUDE) == -1
    assert sched.request_data_stream(M.MAV_DATA_STREAM_ALL, 5, True)
    assert sched.interval_of(M.MAVLINK_MSG_ID_VFR_HUD) == 200_000
    assert sched.interval_of(M.MAVLINK_MSG_ID_HEARTBEAT) == 1_000_000  # never grouped
    assert sched.request_data_stream(M.MAV_DATA_STREAM_ALL, 0, True)
    assert sched.interval_of(M.MAVLINK_MSG_ID_SYS_STATUS) == -1
    assert sched.request_data_stream(99, 1, True) is False
    sched.reset()
    assert sched.interval_of(M.MAVLINK_MSG_ID_ATTITUDE) == 40_000
