"""amgcs's read loop ends on time while input keeps coming: a vehicle at a high --speedup on
a loaded machine sends faster than a pump reads, and ``amgcs watch --duration 1`` never ended
(CI: 120 s time-outs). Real UDP frames, the link's clock injected."""

from __future__ import annotations

import itertools
import socket

from pymavlink.dialects.v20 import common as mavlink

from amgcs.link.connection import PUMP_BURST, Link
from tests.helpers.sitl import free_port

FRAMES = 3000
PER_DATAGRAM = 100


def test_a_pump_under_a_flood_returns_at_its_deadline_and_loses_nothing():
    port = free_port(socket.SOCK_DGRAM)
    ticks = itertools.count()
    link = Link(f"udpin:127.0.0.1:{port}", clock=lambda: next(ticks) * 0.001)  # 1 ms a look
    link.open(wait=False)
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        enc = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
        beat = enc.heartbeat_encode(mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_GENERIC, 0, 0, 0)
        for _ in range(FRAMES // PER_DATAGRAM):
            sender.sendto(b"".join(beat.pack(enc) for _ in range(PER_DATAGRAM)), ("127.0.0.1", port))
        seen = []

        def count(msg) -> bool:
            seen.append(msg.get_type())
            return False

        link.pump(0.02, until=count)  # 20 looks at the clock: it ends long before 3000 frames
        first = len(seen)
        assert PUMP_BURST <= first < FRAMES, first
        while len(seen) < FRAMES:  # and the rest is still there, in order
            before = len(seen)
            link.pump(0.02, until=count)
            assert len(seen) > before, len(seen)
        assert seen.count("HEARTBEAT") == FRAMES
    finally:
        sender.close()
        link.close()
