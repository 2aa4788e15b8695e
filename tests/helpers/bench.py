"""An in-process vehicle fed datagrams: :class:`Bench` is a :class:`~amsim.sitl.Sitl` with a
:class:`FakeLink` and a ground-station codec, stepping on sim time (no sockets)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from amsim.mavlink.dialect import Codec, mavlink
from amsim.mavlink.links import LinkUrl
from amsim.sitl import Sitl, SitlConfig

M = mavlink
GCS = (255, 190)


class FakeLink:
    """A link as :class:`amsim.mavlink.links.LinkSet` sees one, fed with datagrams.

    ``poll`` parses up to ``budget`` queued datagrams with one :class:`Codec` exactly as
    ``_UdpBase.poll`` does (``datagram=True``); ``send`` keeps what the vehicle sent.
    """

    url = LinkUrl("udpin", "127.0.0.1", 0)

    def __init__(self) -> None:
        self.codec = Codec()
        self.inbox: list[bytes] = []
        self.outbox: list[bytes] = []

    def poll(self, budget: int = 256):
        batch, self.inbox = self.inbox[:budget], self.inbox[budget:]
        return [("fake@gcs", m) for data in batch for m in self.codec.parse(data, datagram=True)]

    def pending(self) -> int:
        return 0  # nothing is parsed before poll returns it

    def send(self, data: bytes) -> None:
        self.outbox.append(data)

    def send_to(self, peer_id, data: bytes) -> bool:
        self.outbox.append(data)
        return True

    def peers(self):
        return ["fake@gcs"]

    def describe(self) -> str:
        return "fake"

    def sockets(self):
        return []

    def close(self) -> None:
        pass


class Bench:
    """An in-process :class:`Sitl` with a :class:`FakeLink` and a ground-station codec."""

    def __init__(self, wall: Callable[[], float] | None = None) -> None:
        self.sitl = Sitl(SitlConfig(urls=[], speedup=0))
        if wall is not None:
            self.sitl.mav._wall = wall  # protocol timers on a clock the test moves
        self.link = FakeLink()
        self.sitl.links.add(self.link)
        self.gcs = Codec(*GCS)
        self.rx = Codec()

    @property
    def vehicle(self):
        return self.sitl.vehicle

    def feed(self, data: bytes) -> None:
        self.link.inbox.append(data)

    def send(self, *msgs) -> list:
        """Send messages as one datagram; return what the vehicle answered at once."""
        self.feed(self.gcs.encode_all(msgs))
        self.link.outbox.clear()
        self.sitl.serve_links()
        return self.received()

    def received(self) -> list:
        out = []
        for data in self.link.outbox:
            out.extend(self.rx.parse(data, datagram=True))
        self.link.outbox.clear()
        return out

    def steps(self, n: int) -> list:
        out = []
        for _ in range(n):
            self.sitl.step()
            out.extend(self.received())
        return out

    def command(self, cmd: int, *params: float, confirmation: int = 0, target=(1, 1)):
        p = [*params, *[0.0] * (7 - len(params))]
        replies = self.send(M.MAVLink_command_long_message(*target, cmd, confirmation, *p))
        acks = [r for r in replies if r.get_type() == "COMMAND_ACK"]
        return acks[0].result if acks else None

    def command_int(self, cmd: int, frame: int, p1=0.0, p2=0.0, p3=0.0, p4=0.0, x=0, y=0, z=0.0):
        replies = self.send(M.MAVLink_command_int_message(1, 1, frame, cmd, 0, 0, p1, p2, p3, p4,
                                                          x, y, z))
        acks = [r for r in replies if r.get_type() == "COMMAND_ACK"]
        return acks[0].result if acks else None

    def assert_alive(self, sim_s: float = 2.0) -> None:
        """The vehicle advances, heartbeats and stays finite for ``sim_s`` more seconds."""
        t0 = self.vehicle.time_s
        out = self.steps(round(sim_s / 0.02))
        assert self.vehicle.time_s == pytest.approx(t0 + sim_s, abs=0.03)
        beats = [m for m in out if m.get_type() == "HEARTBEAT"]
        assert len(beats) >= int(sim_s) - 1
        assert np.isfinite(self.vehicle.x).all()
        assert self.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION) == \
            M.MAV_RESULT_ACCEPTED
