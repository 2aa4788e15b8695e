"""amgcs's read loop under a flood (a vehicle at a high --speedup on a loaded machine sends
faster than a pump reads): a plain pump ends at its deadline (``amgcs watch --duration 1``
never ended: CI's 120 s time-outs), a wait for an answer reads what is queued before giving
up (the answer may be behind the telemetry), for a grace, not for ever. Real UDP frames, the
link's clock injected."""

from __future__ import annotations

import itertools
import socket

from pymavlink.dialects.v20 import common as mavlink

from amgcs.link.connection import ANSWER_GRACE_S, PUMP_BURST, Link
from tests.helpers.sitl import free_port

FRAMES = 3000
PER_DATAGRAM = 100


def _flooded_link(answer: bool = False, look_s: float = 0.001) -> tuple[Link, socket.socket]:
    """A link whose socket holds 3000 queued HEARTBEATs (and then a COMMAND_ACK); its clock
    moves ``look_s`` at each look."""
    port = free_port(socket.SOCK_DGRAM)
    ticks = itertools.count()
    link = Link(f"udpin:127.0.0.1:{port}", clock=lambda: next(ticks) * look_s)
    link.open(wait=False)
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    enc = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    beat = enc.heartbeat_encode(mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_GENERIC, 0, 0, 0)
    for _ in range(FRAMES // PER_DATAGRAM):
        sender.sendto(b"".join(beat.pack(enc) for _ in range(PER_DATAGRAM)), ("127.0.0.1", port))
    if answer:
        ack = enc.command_ack_encode(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, mavlink.MAV_RESULT_ACCEPTED)
        sender.sendto(ack.pack(enc), ("127.0.0.1", port))
    return link, sender


def test_a_pump_under_a_flood_returns_at_its_deadline_and_loses_nothing():
    link, sender = _flooded_link()
    try:
        seen: list[str] = []
        link.listeners.append(lambda msg: seen.append(msg.get_type()))
        link.pump(0.02)  # 20 looks at the clock: it ends long before 3000 frames
        first = len(seen)
        assert PUMP_BURST <= first < FRAMES, first
        while len(seen) < FRAMES:  # and the rest is still there, in order
            before = len(seen)
            link.pump(0.02)
            assert len(seen) > before, len(seen)
        assert seen.count("HEARTBEAT") == FRAMES
    finally:
        sender.close()
        link.close()


def test_a_wait_for_an_answer_reads_what_is_queued_before_giving_up():
    """3000 frames before the answer, two looks at the clock each: 1.2 s of the link's clock,
    past the 20 ms deadline but within ANSWER_GRACE_S."""
    link, sender = _flooded_link(answer=True, look_s=0.0002)
    try:
        got = link.pump(0.02, until=lambda m: m.get_type() == "COMMAND_ACK")
        assert got is not None and got.command == mavlink.MAV_CMD_COMPONENT_ARM_DISARM
    finally:
        sender.close()
        link.close()


def test_a_wait_for_an_answer_under_an_endless_flood_gives_up_after_its_grace():
    """No answer in 3000 frames that take 60 s of the link's clock to read (two looks of 10 ms
    each): the wait gives up once ANSWER_GRACE_S past its deadline, the rest stays queued."""
    link, sender = _flooded_link(look_s=0.01)
    try:
        seen: list[str] = []
        link.listeners.append(lambda msg: seen.append(msg.get_type()))
        got = link.pump(0.02, until=lambda m: m.get_type() == "COMMAND_ACK")
        assert got is None
        assert PUMP_BURST <= len(seen) <= (ANSWER_GRACE_S + 0.02) / 0.02 + PUMP_BURST < FRAMES, len(seen)
        link.pump(0.02)
        assert len(seen) > PUMP_BURST  # the rest is still there
    finally:
        sender.close()
        link.close()
