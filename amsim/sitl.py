"""``amsim run``: the SITL process loop — one thread, sim time, paced against the wall.

Each pass of the loop advances the vehicle by one control period (8 physics steps at
400 Hz = 20 ms of sim time), sends what is due, reads every link and answers. With
``speedup = F`` sim time runs F times the wall clock (the loop sleeps when it is ahead);
with ``speedup = 0`` it never sleeps. Ctrl-C or SIGTERM sets a flag the loop checks every
pass, so the process stops within one pass and writes nothing half-way.

Each pass reads at most :func:`reads_per_pass` messages from all links together (in
turns across links and peers); what is left waits in the socket buffers for the next
pass, so no input, however fast, holds back the physics or the heartbeat.
"""

from __future__ import annotations

import signal
import struct
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from amsim.geo import Home
from amsim.mavlink.dialect import Codec, MAVLinkMessage
from amsim.mavlink.links import MAX_TCP_CLIENTS, LinkSet, PeerId, is_trusted_peer
from amsim.mavlink.log_services import LogServices
from amsim.mavlink.signing import SigningState
from amsim.mavlink.sockets import SocketWatcher
from amsim.mavlink.streams import StreamScheduler
from amsim.mavlink.vehicle import MavlinkVehicle, default_intervals
from amsim.params import Params, with_values
from amsim.sensors import SensorConfig
from amsim.simulation import CONTROL_PERIOD_S, Simulation  # noqa: F401  (amsim.sitl.CONTROL_PERIOD_S)
from amsim.state_store import StateStore, StoredState
from amsim.swarm import HOME_STEP_EAST_M, PORT_STEP, Layout, instance_config, instance_url  # noqa: F401
from amsim.vehicle import Severity
from amsim.world import default_world, load_world

READS_PER_PASS = 128
"""Messages read per control period at speedup 1 or less: 6 400 per wall second, far more
than any ground station sends; a command costs some 70 µs to read, run and answer, so a
flood takes at most about half of each 20 ms pass."""
MIN_READS_PER_PASS = 16
REFUSAL_NOTICE_INTERVAL_S = 10.0  # wall seconds between two notices of refused TCP clients


def reads_per_pass(speedup: float) -> int:
    """The read budget of one control period: :data:`READS_PER_PASS` at real time or
    slower (and at ``--speedup 0``, which paces nothing); at speedup F > 1 a pass is 1/F as
    long in wall time and gets 1/F of it, at least :data:`MIN_READS_PER_PASS`."""
    if speedup <= 1.0:
        return READS_PER_PASS
    return max(MIN_READS_PER_PASS, round(READS_PER_PASS / speedup))


@dataclass
class RefusalNotice:
    """Rate limit of the notices of refused TCP clients: the first refusal is told at once,
    later ones in one summary per ``interval_s`` (a flood of connections must not become a
    flood of log lines and STATUSTEXTs)."""

    interval_s: float = REFUSAL_NOTICE_INTERVAL_S
    told: int = 0
    last_s: float | None = None

    def due(self, refused_total: int, now_s: float) -> int:
        """Refusals to tell now (since the last notice); 0: nothing to tell yet."""
        new = refused_total - self.told
        if new <= 0 or (self.last_s is not None and now_s - self.last_s < self.interval_s):
            return 0
        self.told, self.last_s = refused_total, now_s
        return new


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
    signing_key: bytes | None = None  # MAVLink 2 signing (docs/signing.md); None: off
    max_tcp_clients: int = MAX_TCP_CLIENTS  # per TCP server; more are refused
    state_dir: Path | None = None  # the state store's root (DESIGN §7, docs/storage.md); None: off
    wipe_state: bool = False  # empty this vehicle's state store before loading it
    network_size: int | None = None  # vehicles per MAVLink network (amsim.swarm); None: up to sysid 255
    instance: int = 0  # this vehicle's place in the swarm, 0-based (amsim.swarm.instance_config)
    network: int = 0  # its MAVLink network, 0-based


class Sitl:
    """One simulated vehicle and its links.

    ``log(line)`` gets the console lines of a run (a refused TCP client); default: none.
    """

    def __init__(self, config: SitlConfig, log: Callable[[str], None] | None = None) -> None:
        self.config = config
        self._log = log
        # the world first: a bad world file (WorldError) stops us before any socket opens
        world = (default_world(config.home, config.seed) if config.world_path is None
                 else load_world(config.world_path, config.home, config.seed))
        self.links = LinkSet.from_urls(config.urls, config.max_tcp_clients)
        self.store: StateStore | None = None
        if config.state_dir is not None:
            self.store = StateStore(config.state_dir, config.system_id, config.params)
            try:
                self.store.open(wipe=config.wipe_state)  # StoreError: in use, cannot create
            except Exception:
                self.links.close()
                raise
        # the vehicle is built with the stored parameters already (what reads a parameter once,
        # like the estimator's gravity or the default stream rates, sees the stored value)
        self._world = world
        self.codec = Codec(config.system_id, 1)
        # one signing state for every link and peer: a frame replayed anywhere is a replay
        self.signing = SigningState(config.signing_key)
        self.links.use_signing(self.signing)
        stored = self._boot()
        self._link_codecs = [Codec(config.system_id, 1, signing=self.signing, link_id=i)
                             for i, _ in enumerate(self.links)]
        self._wiped = config.wipe_state  # said once, by the first load_state
        self.stop_requested = False
        self.messages_out = 0
        self.messages_in = 0
        self.rejected_messages = 0
        self.read_budget = reads_per_pass(config.speedup)
        self._reads_left = self.read_budget
        self._refusals = RefusalNotice()
        self.tcp = any(url.startswith("tcp") for url in config.urls)  # sockets come and go
        self.state_lines = self.load_state(stored)

    def _boot(self) -> StoredState | None:
        """Build the vehicle, its MAVLink side and its onboard log afresh, with the stored
        parameters (what reads a parameter once, like the estimator's gravity or the default
        stream rates, sees the stored value); returns what the store held."""
        config = self.config
        stored = None if self.store is None else self.store.load()
        params = config.params if stored is None else with_values(config.params, stored.params)
        self.simulation = Simulation(params, config.home, self._world, sensors=SensorConfig(
            seed=config.seed, perfect=config.perfect_sensors))
        self.vehicle = self.simulation.vehicle
        self.mav = MavlinkVehicle(self.vehicle, config.system_id, config.params_path,
                                  store=self.store)
        self.mav.signing = self.signing
        # onboard logs (DESIGN §10, docs/logs.md): <state>/sysid-N/logs, or a temporary folder
        self.logs = LogServices.for_state_folder(
            self.vehicle, None if self.store is None else self.store.folder, config.system_id)
        self.mav.log_services = self.logs
        return stored

    def reboot(self) -> None:
        """MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN (after its ACK went out): come back as after a
        restart — a fresh simulation at home, disarmed, sim time 0, with the stored
        parameters, mission, fence and rally points (:meth:`load_state`); the links and
        their signing stay."""
        scale = self.mav.time_scale
        self.logs.close()
        stored = self._boot()
        self.mav.time_scale = scale
        self.state_lines = self.load_state(stored)
        self.vehicle.say("Rebooted")
        if self._log is not None:
            self._log("rebooted (MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN): " + "; ".join(self.state_lines))

    def describe(self) -> list[str]:
        return self.links.describe()

    def load_state(self, stored: StoredState | None = None) -> list[str]:
        """Put the state store over the base (defaults + ``--params`` file): the stored
        parameters, mission, fence and rally points. ``stored`` is what
        :meth:`StateStore.load` returned (default: load it now). Returns the console lines
        saying what was loaded from where (and which file was moved aside). Called at start;
        MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN can call it again to come back as after a restart."""
        store = self.store
        if store is None:
            return ["state store off (--state off): nothing is kept across restarts"]
        state = stored if stored is not None else store.load()
        params = with_values(self.config.params, state.params)
        if params != self.vehicle.params:  # a reload: the default stream rates may change too
            self.vehicle.set_params(params)
            self.mav.streams = StreamScheduler(default_intervals(params))
        for mission_type, items in state.lists.items():
            if items or self.mav.missions.items(mission_type):
                self.mav.missions.replace(mission_type, items)
        lines = [f"state store: {problem}" for problem in state.problems]
        if self._wiped:
            self._wiped = False
            lines.append(f"{store.describe()}: wiped (--wipe), starting from the defaults")
        elif state.empty:
            lines.append(f"{store.describe()}: nothing stored yet")
        else:
            lines.append(f"{store.describe()}: loaded {state.summary()}")
        return lines

    def close(self) -> None:
        """Close the links and the log being written, release the state store."""
        self.links.close()
        self.logs.close()
        if self.store is not None:
            self.store.close()

    def summary(self, wall_s: float) -> str:
        """One line for the end of a run: sim time, speed, messages, what was lost."""
        udp, tcp = self.links.dropped()
        sim_s = self.vehicle.time_s
        rate = sim_s / wall_s if wall_s > 0 else float("inf")
        signing = (f"; {self.signing.describe()}"
                   if self.signing.active or self.signing.rejected else "")
        failed = self.store.failed_writes if self.store is not None else 0
        store = f"; state store: {failed} writes failed (not acknowledged)" if failed else ""
        return (f"sim {sim_s:.1f} s in {wall_s:.1f} s wall ({rate:.1f}x); messages out "
                f"{self.messages_out}, in {self.messages_in}, rejected {self.rejected_messages}; "
                f"dropped {udp} UDP datagrams, {tcp} TCP bytes{signing}{store}")

    def request_stop(self, *_: object) -> None:
        self.stop_requested = True

    def step(self) -> None:
        """One control period: the simulation's step, telemetry, links (a new read budget);
        first a reboot a command asked for (its ACK went out when it was read)."""
        self.advance()
        self.serve_pending()
        self.notices(time.monotonic())

    def advance(self) -> None:
        """:meth:`step` without reading the links (a fleet reads only the vehicles whose
        sockets have input, :meth:`Fleet.step`): the simulation's step, the onboard log,
        the telemetry sent, a new read budget."""
        if self.mav.reboot_requested:
            self.reboot()
        self.simulation.step()
        self.logs.update()  # the onboard log, before mav.tick drains the STATUSTEXTs
        self._send(self.mav.tick_outgoing())
        self._reads_left = self.read_budget

    def notices(self, now: float) -> None:
        """The signing warning and the refused TCP clients, told when due (wall time ``now``)."""
        warning = self.signing.warning(now)
        if warning is not None:
            self.vehicle.say(warning, Severity.WARNING)
        if not self.tcp:
            return  # (only a TCP server refuses clients)
        refused = self._refusals.due(self.links.refused_clients(), now)
        if refused:
            cap = self.config.max_tcp_clients
            self.vehicle.say(f"TCP full ({cap} clients): refused {refused}", Severity.WARNING)
            if self._log is not None:
                self._log(f"refused {refused} TCP client(s): {cap} connected, the most "
                          f"--max-tcp-clients allows (next notice in {self._refusals.interval_s:g} s "
                          "at the earliest)")

    @property
    def reads_left(self) -> int:
        """What is left of this control period's read budget."""
        return self._reads_left

    def serve_pending(self) -> bool:
        """Serve the links with what is left of this control period's read budget.

        Returns
        -------
        bool
            False once the budget is spent (the rest waits for the next period).
        """
        if self._reads_left > 0:
            self._reads_left -= self.serve_links(self._reads_left)
        return self._reads_left > 0

    def serve_links(self, budget: int | None = None) -> int:
        """Read up to ``budget`` messages (default: one period's budget) from the links,
        in turns, and answer them; returns how many were read."""
        msgs = self.links.poll_all(self.read_budget if budget is None else budget)
        for peer, msg in msgs:
            self.messages_in += 1
            if msg.get_type() == "SETUP_SIGNING":
                self._setup_signing(peer, msg)
                continue
            try:
                replies = self.mav.handle(msg, peer)
                self._send(replies)  # inside: a reply with a value no field holds raises here
            except (ValueError, TypeError, ArithmeticError, struct.error) as exc:
                # a well-formed frame with values no handler expected: drop it, keep flying
                self.rejected_messages += 1
                self.vehicle.say(f"Ignored bad {msg.get_type()}: {type(exc).__name__}",
                                 Severity.WARNING)
        return len(msgs)

    def _setup_signing(self, peer: PeerId, msg: MAVLinkMessage) -> None:
        """SETUP_SIGNING: only from a trusted link (a loopback TCP client) and, while
        signing is on, only signed with the current key (docs/signing.md)."""
        if msg.target_system != self.config.system_id or msg.target_component not in (0, 1):
            return
        if not is_trusted_peer(peer) or (self.signing.active and not msg.get_signed()):
            self.signing.setup_refused += 1
            self.vehicle.say("SETUP_SIGNING refused: untrusted link" if not is_trusted_peer(peer)
                             else "SETUP_SIGNING refused: unsigned", Severity.WARNING)
            return
        self.signing.set_key(bytes(msg.secret_key), int(msg.initial_timestamp))
        self.vehicle.say("Signing on: key installed" if self.signing.active else "Signing off",
                         Severity.NOTICE)

    def _send(self, msgs: list) -> None:
        if msgs:
            if self.signing.active:  # signed per link: each link has its link id
                for link, codec in zip(self.links, self._link_codecs, strict=True):
                    link.send(codec.encode_all(msgs))
            else:
                self.links.broadcast(self.codec.encode_all(msgs))
            self.messages_out += len(msgs)

    def run(self, clock: Callable[[], float] = time.monotonic) -> None:
        """Loop until stopped (or ``duration_s`` of sim time has passed): this vehicle as a
        one-vehicle :class:`Fleet` (the pacing loop is :meth:`Fleet.run`).

        While sim time is ahead of the wall clock the loop waits on the links and answers
        at once, so a command is acknowledged in well under a control period.
        """
        fleet = Fleet.of_units(self.config, [self])
        fleet.run(clock, stopped=lambda: self.stop_requested or fleet.stop_requested)


def _measured_scale(sim_s: float, wall_s: float) -> float:
    """Sim seconds per wall second so far (``--speedup 0``), once a second has passed."""
    return sim_s / wall_s if wall_s >= 1.0 else 1.0


def install_signal_handlers(sitl: Sitl | Fleet) -> None:
    """Ctrl-C and SIGTERM end the loop cleanly."""
    signal.signal(signal.SIGINT, sitl.request_stop)
    signal.signal(signal.SIGTERM, sitl.request_stop)


# ----------------------------------------------------------------------------- many vehicles
def _name(config: SitlConfig) -> str:
    """``3 (sysid 3)``, ``260 (network 2, sysid 5)``: a vehicle of a fleet in the console."""
    network = f"network {config.network + 1}, " if config.network else ""
    return f"{config.instance + 1} ({network}sysid {config.system_id})"


class Fleet:
    """Several vehicles in one process and one loop (``amsim run --count N``).

    Each vehicle is a whole :class:`Sitl` (its own world frame, vehicle, MAVLink side,
    links and sysid, see :func:`instance_config`); one pass of :meth:`run` advances every
    vehicle by one control period, sends each one's telemetry on its own links and serves
    all links; the wait for the wall clock watches every vehicle's sockets.
    """

    def __init__(self, config: SitlConfig, count: int,
                 log: Callable[[str], None] | None = None, offset: int = 0) -> None:
        if count < 1:
            raise ValueError("a fleet has at least one vehicle")
        if offset < 0:
            raise ValueError("the instance offset is at least 0")
        self.layout = Layout(config.system_id, config.network_size)  # ValueError: no such network
        self.config = config
        self.offset = offset
        units: list[Sitl] = []
        try:
            for i in range(offset, offset + count):
                unit_log = None if log is None else (lambda line, n=i + 1: log(f"vehicle {n}: {line}"))
                units.append(Sitl(instance_config(config, i), unit_log))
        except Exception:
            for unit in units:
                unit.close()
            raise
        self._start(units)

    def layout_lines(self) -> list[str]:
        """The networks this fleet's vehicles are in: one line each (sysids, ports)."""
        return self.layout.describe(self.offset, len(self.units), self.config.urls)

    @classmethod
    def of_units(cls, config: SitlConfig, units: list[Sitl]) -> Fleet:
        """A fleet of vehicles built already (``Sitl.run``: a fleet of one); ``config``
        gives the speed-up and the duration."""
        fleet = cls.__new__(cls)
        fleet.config = config
        fleet.layout = Layout(config.system_id)  # (only for layout_lines: not this fleet's)
        fleet.offset = 0
        fleet._start(units)
        return fleet

    def _start(self, units: list[Sitl]) -> None:
        self.units = list(units)
        self.stop_requested = False
        # every vehicle's sockets in one selector (not select(): a fleet has over 1024),
        # kept up to date after each vehicle's links were served (TCP clients come and go)
        self._watcher = SocketWatcher()
        for i, unit in enumerate(self.units):
            self._watcher.sync(i, unit.links.sockets())
        # the vehicles whose links hold messages read and not yet served (a backlog arises
        # only where links are read: after the pass's reads, kept up to date by the waits)
        self._backlog: set[int] = set()

    @property
    def time_s(self) -> float:
        return self.units[0].vehicle.time_s

    def describe(self) -> list[str]:
        return [f"vehicle {_name(u.config)}: {line}" for u in self.units for line in u.describe()]

    def state_lines(self) -> list[str]:
        """What each vehicle loaded from its state store (:meth:`Sitl.load_state`)."""
        return [f"vehicle {_name(u.config)}: {line}" for u in self.units for line in u.state_lines]

    def summary(self, wall_s: float) -> str:
        sim_s = self.time_s
        rate = sim_s / wall_s if wall_s > 0 else float("inf")
        out = sum(u.messages_out for u in self.units)
        inn = sum(u.messages_in for u in self.units)
        rejected = sum(u.rejected_messages for u in self.units)
        udp = sum(u.links.dropped()[0] for u in self.units)
        tcp = sum(u.links.dropped()[1] for u in self.units)
        return (f"{len(self.units)} vehicles, sim {sim_s:.1f} s in {wall_s:.1f} s wall ({rate:.1f}x); "
                f"messages out {out}, in {inn}, rejected {rejected}; dropped {udp} UDP datagrams, "
                f"{tcp} TCP bytes")

    def request_stop(self, *_: object) -> None:
        self.stop_requested = True

    def step(self) -> None:
        """One control period of every vehicle (physics, telemetry, links), in sysid order:
        every vehicle advances and sends, then one wait without blocking over every
        vehicle's sockets says which have input, and only those (and the links with work
        left: a backlog, TCP output to flush, a client gone) are read, not every socket of
        every vehicle each period."""
        units = self.units
        for unit in units:
            unit.advance()
        ready = self._watcher.wait(0.0) if self._watcher.watching else set()
        backlog = self._backlog = set()
        for i, unit in enumerate(units):
            if i in ready or not unit.links.quiet():
                unit.serve_pending()
                self._watcher.sync(i, unit.links.sockets())
                if unit.links.pending():
                    backlog.add(i)
            elif unit.tcp:  # a client dropped in a send is not watched any more
                self._watcher.sync(i, unit.links.sockets())
        now = time.monotonic()
        for unit in units:
            unit.notices(now)

    def _wait(self, timeout_s: float) -> None:
        """Block until a socket of any vehicle has input (or ``timeout_s``); serve those
        vehicles' links within what is left of their read budgets."""
        backlog = False
        for i in sorted(self._backlog):  # (only these vehicles' links can hold messages)
            unit = self.units[i]
            if unit.reads_left > 0 and unit.links.pending():
                backlog = True  # messages read earlier wait: serve them, without blocking
                unit.serve_pending()
                self._watcher.sync(i, unit.links.sockets())
            if not unit.links.pending():
                self._backlog.discard(i)
        if backlog:
            return
        ready = self._watcher.wait(timeout_s)
        served = False
        for i in sorted(ready):
            unit = self.units[i]
            if unit.serve_pending():
                served = True
            self._watcher.sync(i, unit.links.sockets())
            if unit.links.pending():
                self._backlog.add(i)
        if ready and not served:
            time.sleep(max(timeout_s, 0.0))  # their budgets are spent: input waits a pass

    def run(self, clock: Callable[[], float] = time.monotonic,
            stopped: Callable[[], bool] | None = None) -> None:
        """Loop until stopped (:meth:`request_stop`, or ``stopped()`` true) or
        ``duration_s`` of sim time has passed; all vehicles share one sim clock.

        Each pass steps every vehicle one control period; with ``speedup F > 0``, while
        sim time is ahead of F x wall time the loop waits on every vehicle's sockets and
        answers at once; far behind (> 1 s) it re-anchors instead of bursting."""
        if stopped is None:
            def stopped() -> bool:
                return self.stop_requested
        speedup = self.config.speedup
        duration = self.config.duration_s
        t0_wall = clock()
        t0_sim = self.time_s
        for unit in self.units:
            unit.mav.time_scale = speedup if speedup > 0 else 1.0
        try:
            while not stopped():
                if duration is not None and self.time_s >= duration:
                    break
                self.step()
                if speedup <= 0:
                    scale = _measured_scale(self.time_s - t0_sim, clock() - t0_wall)
                    for unit in self.units:
                        unit.mav.time_scale = scale
                    continue
                ahead = 0.0
                while not stopped():
                    ahead = (self.time_s - t0_sim) / speedup - (clock() - t0_wall)
                    if ahead <= 0:
                        break
                    self._wait(min(ahead, 0.05))
                if ahead < -1.0:
                    t0_wall, t0_sim = clock(), self.time_s  # far behind: re-anchor
        finally:
            for unit in self.units:
                unit.close()
            self._watcher.close()
