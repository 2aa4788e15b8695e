"""Commands: normalisation, retransmission dedup, COMMAND_ACK."""

import math

import pytest

from amsim.mavlink.commands import Command, CommandDedup, command_ack
from amsim.mavlink.dialect import Codec, mavlink, roundtrip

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


class GcsFrames:
    """One ground-station process: its own codec, so its MAVLink sequence starts at 0."""

    def __init__(self, peer="udpout:127.0.0.1:14550@127.0.0.1:14550", src=(255, 190)):
        self.peer, self.codec = peer, Codec(*src)

    def frame(self, msg) -> bytes:
        return self.codec.encode(msg)

    def heartbeat(self) -> bytes:
        return self.frame(M.MAVLink_heartbeat_message(M.MAV_TYPE_GCS, 8, 0, 0, 4, 3))

    def mode(self, custom_main: int, confirmation: int = 0) -> bytes:
        return self.frame(M.MAVLink_command_long_message(1, 1, M.MAV_CMD_DO_SET_MODE, confirmation,
                                                         1, custom_main, 0, 0, 0, 0, 0))

    def goto(self, lat_e7: int = 473977420) -> bytes:
        return self.frame(M.MAVLink_command_int_message(
            1, 1, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_CMD_DO_REPOSITION, 0, 0, -1, 1, 0,
            math.nan, lat_e7, 85455940, math.nan))


class Receiver:
    """The vehicle's side as MavlinkVehicle drives the dedup: every frame heard, each command
    looked up, executed (counted) and remembered when it is not a repeat."""

    def __init__(self, dedup: CommandDedup | None = None) -> None:
        self.dedup = dedup or CommandDedup()
        self.now_s = 100.0  # the injected wall clock
        self.state = "DRIVE"  # what a COMMAND_INT repeat must find unchanged
        self.executed: list[tuple[int, float]] = []  # (command, param2) of each execution

    def receive(self, gcs: GcsFrames, frame: bytes, dt_s: float = 0.1):
        """Deliver ``frame`` from ``gcs`` after ``dt_s``; the ACK result, or None for none."""
        self.now_s += dt_s
        (msg,) = Codec().parse(frame, datagram=True)
        heard = self.dedup.hear((gcs.peer, msg.get_srcSystem(), msg.get_srcComponent()),
                                msg.get_seq(), bytes(msg.get_msgbuf()), self.now_s)
        if msg.get_type() not in ("COMMAND_LONG", "COMMAND_INT"):
            return None
        cmd = Command.from_message(msg)
        previous = self.dedup.lookup(cmd, heard, self.now_s, self.state)
        if previous is not None:
            return previous[0]
        self.executed.append((cmd.command, cmd.param2))
        self.dedup.remember(cmd, heard, M.MAV_RESULT_ACCEPTED, self.now_s, state=self.state)
        return M.MAV_RESULT_ACCEPTED


HOLD, DRIVE = 4.0, 7.0  # DO_SET_MODE param2 (custom main mode) of two modes; any two differ


def test_dedup_two_processes_on_one_udp_address_each_run():
    """amgcs mode HOLD; amgcs mode DRIVE; amgcs mode HOLD: three processes on udpin:14550,
    so one UDP address, each with its sequence from 0 (heartbeat 0, command 1). The third
    command is byte for byte the first: it got the first one's cached ACK and never ran."""
    vehicle = Receiver()
    for main in (HOLD, DRIVE, HOLD):
        gcs = GcsFrames()
        vehicle.receive(gcs, gcs.heartbeat(), dt_s=0.6)
        assert vehicle.receive(gcs, gcs.mode(main), dt_s=0.05) == M.MAV_RESULT_ACCEPTED
    assert [p for _, p in vehicle.executed] == [HOLD, DRIVE, HOLD]


def test_dedup_a_new_process_repeating_the_last_ones_frames_runs_again():
    """Without a different command between: the same two frames from a new process (same
    address, same sequence numbers, same bytes), later than the repeat window."""
    vehicle = Receiver()
    for _ in range(2):
        gcs = GcsFrames()
        vehicle.receive(gcs, gcs.heartbeat(), dt_s=1.0)
        vehicle.receive(gcs, gcs.mode(HOLD), dt_s=0.05)
    assert len(vehicle.executed) == 2
    # its first frame the command itself (no heartbeat first): a new process too
    for _ in range(2):
        gcs = GcsFrames()
        vehicle.receive(gcs, gcs.mode(DRIVE), dt_s=1.0)
    assert len(vehicle.executed) == 4


def test_dedup_a_new_process_is_seen_at_its_first_frame_whatever_was_lost():
    """The last process's seq 0 and 1 were lost, so the new one's first frames fall into empty
    places; the start-over showed only at seq 2, after its goto had run: the goto's identical
    re-send (COMMAND_INT) then ran again. A frame behind frames that came long ago is a new
    start at once."""
    vehicle = Receiver()
    a = GcsFrames()
    a.heartbeat(), a.mode(HOLD)  # lost
    vehicle.receive(a, a.mode(HOLD, confirmation=1))  # seq 2
    vehicle.receive(a, a.heartbeat())  # seq 3
    b = GcsFrames()
    b.heartbeat()  # lost
    vehicle.receive(b, b.goto(), dt_s=1.5)  # seq 1
    vehicle.receive(b, b.goto(), dt_s=0.01)  # seq 2, re-sent: a repeat
    assert vehicle.executed == [(M.MAV_CMD_DO_SET_MODE, HOLD), (M.MAV_CMD_DO_REPOSITION, 1.0)]


def test_dedup_new_tcp_connection_is_a_new_sender():
    vehicle = Receiver()
    a = GcsFrames(peer="tcpin:127.0.0.1:5760@127.0.0.1:40001")
    b = GcsFrames(peer="tcpin:127.0.0.1:5760@127.0.0.1:40002")
    frame_a, frame_b = a.mode(HOLD), b.mode(HOLD)
    assert frame_a == frame_b  # the same bytes, sequence 0 both
    vehicle.receive(a, frame_a, dt_s=0.01)
    vehicle.receive(b, frame_b, dt_s=0.01)  # within the repeat window, but another peer
    assert len(vehicle.executed) == 2


def test_dedup_duplicated_datagram_is_answered_not_run():
    vehicle = Receiver()
    gcs = GcsFrames()
    vehicle.receive(gcs, gcs.heartbeat())
    frame = gcs.mode(HOLD)
    assert vehicle.receive(gcs, frame) == M.MAV_RESULT_ACCEPTED
    assert vehicle.receive(gcs, frame, dt_s=0.01) == M.MAV_RESULT_ACCEPTED  # the link repeated it
    assert len(vehicle.executed) == 1
    # a late duplicate, after a newer command ran: still the answer of its own frame, not run
    vehicle.receive(gcs, gcs.mode(DRIVE), dt_s=0.01)
    assert vehicle.receive(gcs, frame, dt_s=0.01) == M.MAV_RESULT_ACCEPTED
    assert [p for _, p in vehicle.executed] == [HOLD, DRIVE]
    # much later than the repeat window the same bytes are a sender that started over
    assert vehicle.receive(gcs, frame, dt_s=vehicle.dedup.repeat_window_s + 0.1) == \
        M.MAV_RESULT_ACCEPTED
    assert [p for _, p in vehicle.executed] == [HOLD, DRIVE, HOLD]


def test_dedup_retransmission_with_higher_confirmation_is_answered():
    vehicle = Receiver()
    gcs = GcsFrames()
    vehicle.receive(gcs, gcs.heartbeat())
    vehicle.receive(gcs, gcs.mode(HOLD))
    vehicle.receive(gcs, gcs.heartbeat(), dt_s=0.5)
    assert vehicle.receive(gcs, gcs.mode(HOLD, confirmation=1), dt_s=0.5) == M.MAV_RESULT_ACCEPTED
    assert vehicle.receive(gcs, gcs.mode(HOLD, confirmation=2), dt_s=1.0) == M.MAV_RESULT_ACCEPTED
    assert len(vehicle.executed) == 1
    vehicle.receive(gcs, gcs.mode(HOLD), dt_s=1.0)  # a fresh send (confirmation 0) runs
    vehicle.receive(gcs, gcs.mode(DRIVE, confirmation=1))  # other params: not its repeat
    assert len(vehicle.executed) == 3
    other = GcsFrames(src=(254, 190))  # same address, another source system: another sender
    vehicle.receive(other, other.mode(DRIVE, confirmation=2))
    assert len(vehicle.executed) == 4
    late = vehicle.dedup.retransmit_window_s + 0.1  # after the window: run again
    vehicle.receive(gcs, gcs.mode(DRIVE, confirmation=2), dt_s=late)
    assert len(vehicle.executed) == 5


def test_dedup_a_retransmission_of_an_earlier_command_does_not_answer_a_later_one():
    """HOLD (answered), DRIVE, then HOLD whose first send was lost: its confirmation-1
    retransmission is the second HOLD, not the first one's repeat."""
    vehicle = Receiver()
    gcs = GcsFrames()
    vehicle.receive(gcs, gcs.mode(HOLD))
    vehicle.receive(gcs, gcs.mode(DRIVE))
    gcs.mode(HOLD)  # lost on the way
    vehicle.receive(gcs, gcs.mode(HOLD, confirmation=1), dt_s=1.0)
    assert [p for _, p in vehicle.executed] == [HOLD, DRIVE, HOLD]


def test_dedup_a_reordered_frame_does_not_end_the_retransmission_window():
    vehicle = Receiver()
    gcs = GcsFrames()
    vehicle.receive(gcs, gcs.mode(HOLD))
    hb1, hb2 = gcs.heartbeat(), gcs.heartbeat()
    vehicle.receive(gcs, hb2)
    vehicle.receive(gcs, hb1)  # overtaken: late, into a place nothing filled
    vehicle.receive(gcs, gcs.mode(HOLD, confirmation=1), dt_s=1.0)
    assert len(vehicle.executed) == 1
    # the original overtaken by its retransmission is a repeat too
    original, again = gcs.mode(DRIVE), gcs.mode(DRIVE, confirmation=1)
    vehicle.receive(gcs, again)
    assert vehicle.receive(gcs, original) == M.MAV_RESULT_ACCEPTED
    assert [p for _, p in vehicle.executed] == [HOLD, DRIVE]
    # a GCS re-sending every 10 ms through a reordering link: the original runs, then its
    # third send, then the second (overtaken by the third): all one command
    sends = [gcs.mode(HOLD, confirmation=c) for c in range(3)]
    for frame in (sends[0], sends[2], sends[1]):
        assert vehicle.receive(gcs, frame, dt_s=0.01) == M.MAV_RESULT_ACCEPTED
    assert [p for _, p in vehicle.executed] == [HOLD, DRIVE, HOLD]


def test_dedup_orders_by_mavlink_sequence_across_the_wrap():
    vehicle = Receiver()
    gcs = GcsFrames()
    for _ in range(250):
        gcs.heartbeat()  # sent, not heard: the stream starts at 250
    vehicle.receive(gcs, gcs.mode(HOLD, confirmation=1))  # 250
    for _ in range(8):
        vehicle.receive(gcs, gcs.heartbeat(), dt_s=0.01)  # 251 .. 2
    assert vehicle.receive(gcs, gcs.mode(HOLD, confirmation=2)) == M.MAV_RESULT_ACCEPTED  # 3
    assert len(vehicle.executed) == 1
    vehicle.receive(gcs, gcs.mode(HOLD, confirmation=2))  # same confirmation, new frame: fresh
    assert len(vehicle.executed) == 2


def test_dedup_identical_command_int_is_a_repeat_while_nothing_ran_since():
    """COMMAND_INT has no confirmation: a GCS re-sends it unchanged (amgcs goto through loss
    ran twice: two "Going to" texts). Identical, from the same sender, with no command run
    since and the vehicle's state unchanged, it is a repeat."""
    vehicle = Receiver()
    gcs = GcsFrames()
    vehicle.receive(gcs, gcs.goto())
    assert vehicle.receive(gcs, gcs.goto(), dt_s=1.0) == M.MAV_RESULT_ACCEPTED  # re-sent
    assert len(vehicle.executed) == 1
    vehicle.receive(gcs, gcs.goto(473977421))  # another target
    vehicle.receive(gcs, gcs.goto(473977420))
    assert len(vehicle.executed) == 3
    other = GcsFrames(peer="tcpin:127.0.0.1:5760@127.0.0.1:40001")
    vehicle.receive(other, other.mode(HOLD))  # anyone else's command ran since
    vehicle.receive(gcs, gcs.goto(473977420))
    assert len(vehicle.executed) == 5
    vehicle.state = "RTL"  # a failsafe changed the mode since
    vehicle.receive(gcs, gcs.goto(473977420))
    assert len(vehicle.executed) == 6
    late = vehicle.dedup.retransmit_window_s + 0.1
    vehicle.receive(gcs, gcs.goto(473977420), dt_s=late)
    assert len(vehicle.executed) == 7


def test_dedup_matches_nan_params():
    dedup = CommandDedup()
    gcs = GcsFrames()
    frames = [gcs.frame(M.MAVLink_command_long_message(1, 1, M.MAV_CMD_NAV_TAKEOFF, c, 0, 0, 0, 0,
                                                       0, 0, math.nan)) for c in (0, 1)]
    sender = (gcs.peer, 255, 190)
    msgs = [Codec().parse(f, datagram=True)[0] for f in frames]
    heard = dedup.hear(sender, msgs[0].get_seq(), frames[0], 0.0)
    dedup.remember(Command.from_message(msgs[0]), heard, M.MAV_RESULT_DENIED, 0.0, result_param2=7)
    heard = dedup.hear(sender, msgs[1].get_seq(), frames[1], 1.0)
    assert dedup.lookup(Command.from_message(msgs[1]), heard, 1.0) == (M.MAV_RESULT_DENIED, 7)


def test_dedup_remembers_a_bounded_number_of_senders():
    vehicle = Receiver(CommandDedup(max_senders=8))
    first = GcsFrames(peer="udpin:0.0.0.0:14550@10.0.0.1:1")
    vehicle.receive(first, first.mode(HOLD))
    for port in range(2, 100):
        spoof = GcsFrames(peer=f"udpin:0.0.0.0:14550@10.0.0.1:{port}")
        vehicle.receive(spoof, spoof.heartbeat(), dt_s=0.001)
    assert len(vehicle.dedup._senders) == 8
    # forgotten: its retransmission runs again (never an answer from someone else's command)
    vehicle.receive(first, first.mode(HOLD, confirmation=1))
    assert len(vehicle.executed) == 2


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
