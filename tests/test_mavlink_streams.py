"""Telemetry scheduler: default rates over sim time, SET_MESSAGE_INTERVAL, data streams."""

import math
import random

import pytest

from amsim.mavlink.dialect import mavlink
from amsim.mavlink.streams import DATA_STREAM_GROUPS, DEFAULT_INTERVALS_S, StreamScheduler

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


class _PerStream:
    """The scheduler's rule written out stream by stream (as it was before the streams were
    checked in groups): the reference the grouped scheduler must follow period by period."""

    def __init__(self, sched: StreamScheduler) -> None:
        self.sched = sched  # (its table of intervals: the same calls change both)
        self.next_s: dict[int, float] = {}
        self.last_s: dict[int, float] = {}

    def due(self, now_s: float) -> list[int]:
        out = []
        for msg_id, interval_s in self.sched.intervals_s().items():
            next_s = self.next_s.get(msg_id, -math.inf)
            if now_s < next_s:
                continue
            out.append(msg_id)
            self.last_s[msg_id] = now_s
            next_s += interval_s
            self.next_s[msg_id] = next_s if next_s > now_s else now_s + interval_s
        return out

    def changed(self, before: dict[int, float]) -> None:
        """After a change of the table: a disabled stream forgets its deadline, a new
        interval keeps the phase but comes no later than one new interval after the last send."""
        after = self.sched.intervals_s()
        for msg_id in list(self.next_s):
            if msg_id not in after:
                del self.next_s[msg_id]
            elif after[msg_id] != before.get(msg_id) or msg_id not in before:
                self.next_s[msg_id] = min(self.next_s[msg_id], self.last_s[msg_id] + after[msg_id])


def test_streams_in_groups_are_due_as_each_stream_alone_would_be():
    """Streams of one rate and phase are checked once a period, as a group; under random
    SET_MESSAGE_INTERVAL, REQUEST_DATA_STREAM, stalls and resets, the ids due at every 20 ms
    period (sim time summed as the plant sums it) are those of the rule applied stream by stream."""
    rng = random.Random(16)
    ids = sorted(StreamScheduler().supported)
    sched = StreamScheduler()
    ref = _PerStream(sched)
    t = 0.0
    for _ in range(20000):
        r = rng.random()
        before = sched.intervals_s()
        if r < 0.01:
            sched.set_interval(rng.choice(ids), rng.choice([-1, 0, 20_000, 40_000, 100_000, 333_333,
                                                            rng.uniform(1000, 2e6)]))
        elif r < 0.015:
            sched.request_data_stream(rng.choice([*DATA_STREAM_GROUPS, 0]),
                                      rng.choice([0, 2, 7, 25, rng.uniform(0.1, 60)]), rng.random() < 0.8)
        elif r < 0.016:
            sched.reset()
            ref = _PerStream(sched)
        if sched.intervals_s() != before or r < 0.015:
            ref.changed(before)
        if rng.random() < 0.005:
            t += rng.uniform(0.0, 2.0)  # a stall
        t += 8 * 0.0025
        assert sched.due(t) == ref.due(t)
