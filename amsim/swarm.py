"""Where each vehicle of a swarm lives: its MAVLink network, sysid, ports, home and seed.

A MAVLink network holds at most 255 system ids, so a swarm of ``--count N`` vehicles is cut
into networks of ``--network-size S`` vehicles (default: every sysid from ``--sysid`` to
255, i.e. 255 with ``--sysid 1``). Vehicle ``i`` of the swarm (0-based, counted over all
networks and all processes: the *instance*) is

- in network ``k = i // S`` at place ``j = i % S``, with sysid ``SYSID + j`` (each network
  has sysids ``SYSID..SYSID+S-1`` again);
- on every ``--out`` and ``--tcp`` port + ``10 i`` (ArduPilot's ``--instance i`` rule over
  the whole swarm). Within a network the ports of its vehicles are ``10 j`` apart, and
  network ``k`` starts ``10 S k`` ports above the base (2 550 with 255 per network): the
  blocks follow one another and never overlap;
- home ``5 i`` m east of ``--home``, seed ``SEED + i``;
- with a state store, in ``DIR/sysid-N`` for network 1 and ``DIR/network-K/sysid-N`` for
  network ``K`` >= 2 (a sysid is a vehicle only within its network).

``--instance-offset I`` makes a process run instances ``I .. I+N-1`` of that layout (like
ArduPilot's ``-I``); the supervisor of ``--processes K`` gives each child its share this
way. docs/swarms.md is the user's page.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING

from amsim.geo import Home

if TYPE_CHECKING:  # pragma: no cover
    from amsim.sitl import SitlConfig

PORT_STEP = 10  # port offset per vehicle, as ArduPilot's --instance N adds 10 N
HOME_STEP_EAST_M = 5.0  # vehicle i starts i * 5 m east of --home, so the vehicles do not overlap
MAX_SYSID = 255


@dataclass(frozen=True)
class Layout:
    """The networks of a swarm: the first sysid and how many vehicles one network holds.

    Parameters
    ----------
    first_sysid : int
        ``--sysid``: the sysid of the first vehicle of each network.
    network_size : int or None
        Vehicles per network; None: ``256 - first_sysid`` (every sysid up to 255).
    """

    first_sysid: int = 1
    network_size: int | None = None

    def __post_init__(self) -> None:
        if not 1 <= self.first_sysid <= MAX_SYSID:
            raise ValueError(f"sysid {self.first_sysid}: a MAVLink system id is 1..255")
        most = MAX_SYSID + 1 - self.first_sysid
        if self.network_size is not None and not 1 <= self.network_size <= most:
            raise ValueError(f"--network-size {self.network_size}: with --sysid {self.first_sysid} a "
                             f"network holds 1..{most} vehicles (sysids {self.first_sysid}..255; "
                             "a MAVLink system id is at most 255)")

    @property
    def size(self) -> int:
        """Vehicles per network."""
        return MAX_SYSID + 1 - self.first_sysid if self.network_size is None else self.network_size

    def network_of(self, index: int) -> int:
        """The network (0-based) of instance ``index``."""
        return index // self.size

    def sysid_of(self, index: int) -> int:
        """The sysid of instance ``index`` in its network."""
        return self.first_sysid + index % self.size

    def describe(self, first: int, count: int, urls: list[str]) -> list[str]:
        """One line per network that instances ``first .. first+count-1`` touch: its
        vehicles, sysids and the ports of its first and last vehicle."""
        lines = []
        last = first + count - 1
        for k in range(self.network_of(first), self.network_of(last) + 1):
            lo, hi = max(first, k * self.size), min(last, (k + 1) * self.size - 1)
            ports = "; ".join(f"{instance_url(u, lo)} .. {instance_url(u, hi)}" for u in urls) or "no links"
            lines.append(f"network {k + 1}: vehicles {lo + 1}..{hi + 1}, sysids "
                         f"{self.sysid_of(lo)}..{self.sysid_of(hi)}, ports +{PORT_STEP} per vehicle: {ports}")
        return lines


def instance_url(url: str, index: int) -> str:
    """``url`` of instance ``index`` (0-based): its port + 10 index (port 0, any free port,
    stays 0)."""
    from amsim.mavlink.links import LinkError, LinkUrl

    parsed = LinkUrl.parse(url)
    if parsed.port == 0 or index == 0:
        return str(parsed)
    port = parsed.port + PORT_STEP * index
    if port > 65535:
        raise LinkError(f"{url}: vehicle {index + 1} would need port {port} (> 65535)")
    return str(LinkUrl(parsed.scheme, parsed.host, port))


def instance_home(home: Home, index: int) -> Home:
    """The home of instance ``index``: ``5 index`` m east of ``home`` (same altitude and heading)."""
    if index == 0:
        return home
    lat, lon, _ = home.lla_from_ned(0.0, HOME_STEP_EAST_M * index, 0.0)
    return Home(lat, lon, home.alt_m, home.heading_deg)


def instance_state_dir(root: Path | None, network: int) -> Path | None:
    """The state store root of a vehicle of ``network`` (0-based): ``root`` for the first,
    ``root/network-K`` (K = network + 1) for the others."""
    if root is None or network == 0:
        return root
    return root / f"network-{network + 1}"


def instance_config(config: SitlConfig, index: int) -> SitlConfig:
    """The configuration of instance ``index`` (0-based) of a swarm started with ``config``
    (see the module doc): network and sysid from :class:`Layout`, every port + 10 index,
    home index * 5 m east, seed + index, its network's state store folder; the rest shared
    (parameters, world file, speed-up, duration)."""
    layout = Layout(config.system_id, config.network_size)
    if index == 0:
        return config
    network = layout.network_of(index)
    return replace(config, urls=[instance_url(u, index) for u in config.urls],
                   system_id=layout.sysid_of(index), home=instance_home(config.home, index),
                   seed=config.seed + index, state_dir=instance_state_dir(config.state_dir, network),
                   network_size=layout.size, instance=index, network=network)
