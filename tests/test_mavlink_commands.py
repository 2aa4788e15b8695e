"""Commands: normalisation, retransmission dedup, COMMAND_ACK."""

import math

import pytest

from amsim.mavlink.commands import Command, CommandDedup, command_ack
from amsim.mavlink.dialect import mavlink, roundtrip

M = mavlink


def long(cmd=M.MAV_CMD_COMPONENT_ARM_DISARM, confirmation=0, p1=1.0, p7=0.0, target=(1, 1), src=(255, 190)):
    msg = M.MAVLink_command_long_message(*target, cmd, confirmation, p1, 0, 0, 0, 0, 0, p7)
    return Command.from_message(roundtrip(msg, *src))


def test_from_command_long():
    c = long(p1=1.0, p7=3.5, confirmation=2)
    assert c.command == M.MAV_CMD_COMPONENT_ARM_DISARM
    assert c.params == (1.0, 0, 0, 0, 0, 0, 3.5)
    assert c.param1 == 1.0 and c.param(7) == 3.5 and c.param7 == 3.5
    assert (c.frame, c.is_int, c.confirmation) == (None, False, 2)
    assert (c.source_system, c.source_component) == (255, 190)
    assert c.is_for(1, 1) and not long(target=(2, 1)).is_for(1, 1)
    assert long(target=(0, 0)).is_for(1, 1)


def test_from_command_int_keeps_exact_degE7():
    msg = M.MAVLink_command_int_message(
        1,
        1,
        M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        M.MAV_CMD_DO_REPOSITION,
        0,
        0,
        -1,
        0,
        0,
        math.nan,
        473977421,
        85455943,
        25.0,
    )
    c = Command.from_message(roundtrip(msg))
    assert c.is_int and c.frame == M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
    assert c.param5 == 473977421 and c.param6 == 85455943 and c.param7 == 25.0
    assert c.lat_deg == pytest.approx(47.3977421) and c.lon_deg == pytest.approx(8.5455943)
    assert math.isnan(c.param4)
    assert long().lat_deg == 0.0


def test_other_messages_rejected():
    with pytest.raises(ValueError):
        Command.from_message(roundtrip(M.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3)))


def test_dedup_answers_retransmission_without_execution():
    dedup = CommandDedup(window_s=3.0)
    first = long(confirmation=0)
    assert dedup.lookup(first, 10.0) is None
    dedup.remember(first, M.MAV_RESULT_ACCEPTED, 10.0)
    assert dedup.lookup(long(confirmation=1), 10.5) == (M.MAV_RESULT_ACCEPTED, 0)
    assert dedup.lookup(long(confirmation=0), 10.6) is None  # a fresh command runs again
    assert dedup.lookup(long(confirmation=1, p1=0.0), 10.6) is None  # other params
    assert dedup.lookup(long(confirmation=1, src=(254, 190)), 10.6) is None  # other sender
    assert dedup.lookup(long(confirmation=2), 13.5) is None  # expired


def test_dedup_identical_command_int_is_a_repeat():
    """COMMAND_INT has no confirmation: a GCS retransmits it unchanged (amgcs goto through
    loss ran twice: two "Going to" texts)."""
    from dataclasses import replace

    def goto(lat_e7, seq):
        msg = M.MAVLink_command_int_message(1, 1, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                                            M.MAV_CMD_DO_REPOSITION, 0, 0, -1, 1, 0, math.nan,
                                            lat_e7, 85455940, math.nan)
        return replace(Command.from_message(roundtrip(msg, 255, 190)), link_seq=seq)

    dedup = CommandDedup(window_s=3.0)
    assert dedup.lookup(goto(473977420, 10), 0.0) is None
    dedup.remember(goto(473977420, 10), M.MAV_RESULT_ACCEPTED, 0.0)
    assert dedup.lookup(goto(473977420, 11), 0.5) == (M.MAV_RESULT_ACCEPTED, 0)  # re-sent
    assert dedup.lookup(goto(473977421, 12), 0.5) is None  # another target
    assert dedup.lookup(goto(473977420, 13), 3.5) is None  # after the window


def test_dedup_matches_nan_params():
    dedup = CommandDedup()
    c = long(p7=math.nan)
    dedup.remember(c, M.MAV_RESULT_DENIED, 0.0, result_param2=7)
    assert dedup.lookup(long(p7=math.nan, confirmation=1), 1.0) == (M.MAV_RESULT_DENIED, 7)


def test_command_ack():
    c = long(cmd=M.MAV_CMD_NAV_TAKEOFF)
    ack = roundtrip(command_ack(c, M.MAV_RESULT_UNSUPPORTED, result_param2=3), 1, 1)
    assert ack.get_type() == "COMMAND_ACK"
    assert (ack.command, ack.result, ack.result_param2) == (
        M.MAV_CMD_NAV_TAKEOFF,
        M.MAV_RESULT_UNSUPPORTED,
        3,
    )
    assert (ack.target_system, ack.target_component) == (255, 190)
