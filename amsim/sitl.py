"""``amsim run``: the SITL process loop — one thread, sim time, paced against the wall.

Each pass of the loop advances the vehicle by one control period (8 physics steps at
400 Hz = 20 ms of sim time), sends what is due, reads every link and answers. With
``speedup = F`` sim time runs F times the wall clock (the loop sleeps when it is ahead);
with ``speedup = 0`` it never sleeps. Ctrl-C or SIGTERM sets a flag the loop checks every
pass, so the process stops within one pass and writes nothing half-way.
"""

from __future__ import annotations

import signal
import struct
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from amsim.geo import Home
from amsim.mavlink.dialect import Codec
from amsim.mavlink.links import LinkSet
from amsim.mavlink_vehicle import MavlinkVehicle
from amsim.params import Params
from amsim.sensors import SensorConfig
from amsim.vehicle import CONTROL_TICKS, PHYSICS_RATE_HZ, Severity, Vehicle
from amsim.world import default_world, load_world

CONTROL_PERIOD_S = CONTROL_TICKS / PHYSICS_RATE_HZ


@dataclass
class SitlConfig:
    """How ``amsim run`` was started."""

    urls: list[str]
    system_id: int = 1
    home: Home = field(default_factory=Home)
    speedup: float = 1.0
    params: Params = field(default_factory=Params)
    params_path: Path | None = None
    duration_s: float | None = None  # sim seconds, then stop (tests, benchmarks)
    world_path: Path | None = None  # world file (docs/world.md); None: the default world
    seed: int = 0  # seeds the world's gusts and waves, and the sensor noise
    perfect_sensors: bool = False  # noise-free sensors, estimate = truth (the paper's assumption)


class Sitl:
    """One simulated vehicle and its links."""

    def __init__(self, config: SitlConfig) -> None:
        self.config = config
        # the world first: a bad world file (WorldError) stops us before any socket opens
        world = (default_world(config.home, config.seed) if config.world_path is None
                 else load_world(config.world_path, config.home, config.seed))
        self.links = LinkSet.from_urls(config.urls)
        self.vehicle = Vehicle(config.params, config.home, world,
                               sensors=SensorConfig(seed=config.seed, perfect=config.perfect_sensors))
        self.mav = MavlinkVehicle(self.vehicle, config.system_id, config.params_path)
        self.codec = Codec(config.system_id, 1)
        self.stop_requested = False
        self.messages_out = 0
        self.messages_in = 0
        self.rejected_messages = 0

    def describe(self) -> list[str]:
        return self.links.describe()

    def summary(self, wall_s: float) -> str:
        """One line for the end of a run: sim time, speed, messages, what was lost."""
        udp, tcp = self.links.dropped()
        sim_s = self.vehicle.time_s
        rate = sim_s / wall_s if wall_s > 0 else float("inf")
        return (f"sim {sim_s:.1f} s in {wall_s:.1f} s wall ({rate:.1f}x); messages out "
                f"{self.messages_out}, in {self.messages_in}, rejected {self.rejected_messages}; "
                f"dropped {udp} UDP datagrams, {tcp} TCP bytes")

    def request_stop(self, *_: object) -> None:
        self.stop_requested = True

    def step(self) -> None:
        """One control period: physics, telemetry, links."""
        self.vehicle.advance(CONTROL_TICKS)
        self._send(self.mav.tick())
        self.serve_links()

    def serve_links(self) -> None:
        """Read every link and answer what came in."""
        for _peer, msg in self.links.poll_all():
            self.messages_in += 1
            try:
                replies = self.mav.handle(msg)
                self._send(replies)  # inside: a reply with a value no field holds raises here
            except (ValueError, TypeError, ArithmeticError, struct.error) as exc:
                # a well-formed frame with values no handler expected: drop it, keep flying
                self.rejected_messages += 1
                self.vehicle.say(f"Ignored bad {msg.get_type()}: {type(exc).__name__}"[:50],
                                 Severity.WARNING)

    def _send(self, msgs: list) -> None:
        if msgs:
            self.links.broadcast(self.codec.encode_all(msgs))
            self.messages_out += len(msgs)

    def run(self, clock: Callable[[], float] = time.monotonic) -> None:
        """Loop until stopped (or ``duration_s`` of sim time has passed).

        While sim time is ahead of the wall clock the loop waits on the links and answers
        at once, so a command is acknowledged in well under a control period.
        """
        speedup = self.config.speedup
        t0_wall = clock()
        t0_sim = self.vehicle.time_s
        try:
            while not self.stop_requested:
                if self.config.duration_s is not None and self.vehicle.time_s >= self.config.duration_s:
                    break
                self.step()
                if speedup <= 0:
                    continue
                ahead = 0.0
                while not self.stop_requested:
                    ahead = (self.vehicle.time_s - t0_sim) / speedup - (clock() - t0_wall)
                    if ahead <= 0:
                        break
                    if self.links.wait(min(ahead, 0.05)):
                        self.serve_links()
                if ahead < -1.0:
                    # far behind (machine too slow): re-anchor instead of bursting
                    t0_wall, t0_sim = clock(), self.vehicle.time_s
        finally:
            self.links.close()


def install_signal_handlers(sitl: Sitl) -> None:
    """Ctrl-C and SIGTERM end the loop cleanly."""
    signal.signal(signal.SIGINT, sitl.request_stop)
    signal.signal(signal.SIGTERM, sitl.request_stop)
