"""``amsim`` command line: ``amsim paper`` (Table 5 reproduced), ``amsim run`` (the SITL) and
``amsim campaign`` (many headless runs, ``amsim.campaign``)."""

from __future__ import annotations

import sys
import time
from pathlib import Path

import click

from amsim import __version__
from amsim.params import Params, ParamsError, load_toml


def _load_params(path: Path | None) -> Params:
    if path is None:
        return Params()
    try:
        return load_toml(path)
    except ParamsError as exc:
        raise click.ClickException(str(exc)) from None


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="amsim")
def main() -> None:
    """amsim: a MAVLink SITL of the autonomous multi-environment robot (fly, drive, sail)."""


@main.command()
@click.option("--csv", "csv_dir", type=click.Path(file_okay=False, path_type=Path),
              help="write fly.csv, drive.csv, sail.csv (full time series) into DIR")
@click.option("--rrd", "rrd_path", type=click.Path(dir_okay=False, path_type=Path),
              help="write the three runs as a Rerun recording")
@click.option("--params", "params_path", type=click.Path(dir_okay=False, path_type=Path),
              help="TOML file of parameter overrides (see docs/parameters.md)")
@click.option("--run", "run_names", multiple=True, type=click.Choice(["fly", "drive", "sail"]),
              help="only this run (repeatable); default: all three")
def paper(csv_dir: Path | None, rrd_path: Path | None, params_path: Path | None,
          run_names: tuple[str, ...]) -> None:
    """Run the paper's Table 5 tests and print our figures beside the paper's.

    The sail test is also shown under the hydrodynamic Coriolis models (WTR_CA_MODEL)
    the parameters do not select; --csv and --rrd hold the selected one.
    """
    from amsim import paper as paper_mod

    params = _load_params(params_path)
    names = run_names or paper_mod.RUN_NAMES
    runs = paper_mod.run_all(params, names)
    others = paper_mod.run_sail_ca_models(params) if "sail" in names else []
    click.echo(paper_mod.compare([*runs, *others]))
    if csv_dir is not None:
        for run in runs:
            click.echo(f"wrote {paper_mod.write_csv(run, csv_dir)}")
    if rrd_path is not None:
        from amsim.recording import write_paper_recording

        write_paper_recording(runs, rrd_path, params)
        click.echo(f"wrote {rrd_path}")


@main.command()
@click.option("--out", "outs", multiple=True, metavar="URL",
              help="udpout:HOST:PORT or udpin:HOST:PORT (repeatable; replaces the default "
                   "udpout:127.0.0.1:14550)")
@click.option("--tcp", "tcp", default="127.0.0.1:5760", show_default=True, metavar="HOST:PORT",
              help="TCP server for ground stations, or 'off'")
@click.option("--sysid", type=click.IntRange(1, 255), default=1, show_default=True,
              help="MAVLink system id")
@click.option("--count", type=click.IntRange(1, 5000), default=1, show_default=True,
              help="vehicles: vehicle i (0, 1, ...) is in MAVLink network i // S (S = --network-size) "
                   "with sysid SYSID + i % S, has every --out and --tcp port +10*i (like ArduPilot's "
                   "--instance i), home i*5 m east of --home and seed SEED+i (docs/swarms.md)")
@click.option("--network-size", "network_size", type=click.IntRange(1, 255), default=None,
              help="vehicles per MAVLink network (sysids SYSID..SYSID+S-1 in each)  [default: up to "
                   "sysid 255, i.e. 255 with --sysid 1]; smaller for testing or to partition a swarm")
@click.option("--instance-offset", "instance_offset", type=click.IntRange(min=0), default=0,
              show_default=True, metavar="I",
              help="this process runs vehicles I..I+COUNT-1 of the swarm's layout (like ArduPilot's -I): "
                   "sysid, ports, home and seed as vehicle I of --count I+COUNT")
@click.option("--processes", type=click.IntRange(1, 256), default=1, show_default=True,
              help="split --count over this many processes (one per core): a supervisor starts them "
                   "with --instance-offset, forwards Ctrl-C/SIGTERM and fails when one fails")
@click.option("--home", "home_text", default="47.397742,8.545594,488.0,0", show_default=True,
              metavar="LAT,LON,ALT_M,HEADING_DEG", help="start position")
@click.option("--speedup", type=click.FloatRange(min=0.0), default=1.0, show_default=True,
              help="sim time per wall time (0 = as fast as the machine allows)")
@click.option("--params", "params_path", type=click.Path(dir_okay=False, path_type=Path),
              help="TOML parameter file: loaded at start if it exists, over the defaults; values "
                   "the state store keeps (PARAM_SETs) override it, --wipe clears them; "
                   "MAV_CMD_PREFLIGHT_STORAGE writes it")
@click.option("--state", "state", default=None, metavar="DIR|off",
              help="state store: the last accepted mission, fence and rally points and every "
                   "parameter changed by PARAM_SET are written to DIR/sysid-N/ before they are "
                   "acknowledged, and loaded at start [default: $XDG_STATE_HOME/amsim, else "
                   "~/.local/state/amsim]; 'off' keeps nothing (docs/storage.md)")
@click.option("--wipe", is_flag=True, default=False,
              help="clear this vehicle's state store and start from the defaults (and --params), "
                   "like ArduPilot SITL's -w")
@click.option("--duration", type=click.FloatRange(min=0.0), default=None,
              help="stop after this many seconds of sim time")
@click.option("--world", "world_path", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="world file, TOML or JSON (docs/world.md); default: a lake east of the default home")
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True,
              help="seed of the world's wind gusts and waves and of the sensor noise (same seed, same run)")
@click.option("--perfect-sensors", is_flag=True, default=False,
              help="noise-free sensors; the estimate is the true state (the paper's assumption)")
@click.option("--signing-key", "signing_key_path", metavar="FILE", default=None,
              help="MAVLink 2 signing key (32 bytes, 64 hex digits or a passphrase): sign what is sent, "
                   "ignore unsigned commands and writes (docs/signing.md)")
@click.option("--max-tcp-clients", type=click.IntRange(1, 10000), default=64, show_default=True,
              help="TCP clients served at once (per vehicle); one more is refused (its connection "
                   "closed), with a log line and a STATUSTEXT")
@click.pass_context
def run(ctx: click.Context, outs: tuple[str, ...], tcp: str, sysid: int, count: int,
        network_size: int | None, instance_offset: int, processes: int, home_text: str, speedup: float,
        params_path: Path | None, state: str | None, wipe: bool, duration: float | None,
        world_path: Path | None, seed: int, perfect_sensors: bool,
        signing_key_path: str | None, max_tcp_clients: int) -> None:
    """Run the vehicle as a MAVLink SITL (starts on the ground, disarmed, in DRIVE).

    It comes back with what it had: the state store (--state) keeps the last accepted
    mission, fence, rally points and changed parameters per system id."""
    from amsim.geo import Home
    from amsim.mavlink.links import LinkError
    from amsim.mavlink.signing import SigningKeyError, read_key
    from amsim.mavlink.sockets import raise_open_file_limit
    from amsim.sitl import Sitl, SitlConfig, install_signal_handlers
    from amsim.state_store import StoreError, default_root
    from amsim.world import WorldError

    try:
        home = Home.parse(home_text)
    except ValueError as exc:
        raise click.ClickException(str(exc)) from None
    try:
        signing_key = None if signing_key_path is None else read_key(signing_key_path)
    except SigningKeyError as exc:
        raise click.ClickException(str(exc)) from None
    params = Params()
    if params_path is not None and params_path.exists():
        params = _load_params(params_path)
    urls = list(outs) if outs else ["udpout:127.0.0.1:14550"]
    if tcp.lower() != "off":
        urls.append(f"tcpin:{tcp}")
    state_dir = (None if state is not None and state.lower() == "off"
                 else default_root() if state is None else Path(state).expanduser())
    config = SitlConfig(urls=urls, system_id=sysid, home=home, speedup=speedup, params=params,
                        params_path=params_path, duration_s=duration, world_path=world_path,
                        seed=seed, perfect_sensors=perfect_sensors, signing_key=signing_key,
                        max_tcp_clients=max_tcp_clients, state_dir=state_dir, wipe_state=wipe,
                        network_size=network_size)
    if processes > 1:
        sys.exit(_supervise(ctx, config, count, processes, instance_offset))
    raise_open_file_limit()  # a fleet and its TCP clients may need more than 1024 descriptors
    if count > 1 or instance_offset > 0 or network_size is not None:
        _run_fleet(config, count, instance_offset)
        return
    try:
        sitl = Sitl(config, log=_log)
    except (LinkError, WorldError, StoreError) as exc:
        raise click.ClickException(str(exc)) from None
    for line in sitl.describe():
        click.echo(f"amsim: {line}")
    click.echo(f"amsim: system {sysid}, home {home.lat_deg:.6f},{home.lon_deg:.6f},"
               f"{home.alt_m:.1f} m, speedup {speedup:g}", err=False)
    click.echo(f"amsim: {sitl.vehicle.world.describe()}")
    for line in sitl.state_lines:
        click.echo(f"amsim: {line}")
    if signing_key is not None:
        click.echo("amsim: MAVLink 2 signing on: unsigned commands, mission and parameter writes are ignored")
    install_signal_handlers(sitl)
    started = time.monotonic()
    sitl.run()
    click.echo(f"amsim: stopped: {sitl.summary(time.monotonic() - started)}")


def _log(line: str) -> None:
    """A console line of a running SITL (on stderr: stdout carries the banner and summary)."""
    click.echo(f"amsim: {line}", err=True)


def _run_fleet(config, count: int, offset: int = 0) -> None:
    """``amsim run --count N`` with N > 1 (or ``--instance-offset``): every vehicle in one
    loop (amsim.sitl.Fleet)."""
    from amsim.mavlink.links import LinkError
    from amsim.sitl import Fleet, install_signal_handlers
    from amsim.state_store import StoreError
    from amsim.swarm import Layout
    from amsim.world import WorldError

    try:
        # the ports of the last vehicle first: a swarm past port 65535 is refused before
        # hundreds of vehicles are built
        Layout(config.system_id, config.network_size).describe(offset, count, config.urls)
        fleet = Fleet(config, count, log=_log, offset=offset)
    except (LinkError, WorldError, StoreError, ValueError) as exc:
        raise click.ClickException(str(exc)) from None
    for line in fleet.layout_lines():
        click.echo(f"amsim: {line}")
    if count <= FLEET_LINES_MAX:
        for line in fleet.describe():
            click.echo(f"amsim: {line}")
    first = fleet.units[0].config
    click.echo(f"amsim: {count} vehicles ({offset + 1}..{offset + count} of the swarm), home "
               f"{first.home.lat_deg!r},{first.home.lon_deg!r},{first.home.alt_m!r},"
               f"{first.home.heading_deg!r} (+5 m east per vehicle), seed {first.seed}, "
               f"speedup {config.speedup:g}")
    click.echo(f"amsim: {fleet.units[0].vehicle.world.describe()}")
    if count <= FLEET_LINES_MAX:
        for line in fleet.state_lines():
            click.echo(f"amsim: {line}")
    if getattr(config, "signing_key", None) is not None:
        click.echo("amsim: MAVLink 2 signing on: unsigned commands, mission and parameter writes are ignored")
    install_signal_handlers(fleet)
    started = time.monotonic()
    fleet.run()
    click.echo(f"amsim: stopped: {fleet.summary(time.monotonic() - started)}")


FLEET_LINES_MAX = 16
"""Fleets up to this size print a line per vehicle and link at start; larger ones only the
networks (``Layout.describe``)."""
_NOT_FORWARDED = ("count", "instance_offset", "processes")


def _child_command(ctx: click.Context, share) -> list[str]:
    """``amsim run`` for one share of the swarm: the options the user gave (not the
    defaults), ``--count`` and ``--instance-offset`` of the share."""
    args = [sys.executable, "-m", "amsim.cli", "run"]
    for param in ctx.command.params:
        name = param.name
        if name in _NOT_FORWARDED or not isinstance(param, click.Option) or (
                ctx.get_parameter_source(name) is click.core.ParameterSource.DEFAULT):
            continue
        value = ctx.params[name]
        opt = max(param.opts, key=len)
        if param.is_flag:
            args += [opt] if value else []
        elif param.multiple:
            for item in value:
                args += [opt, str(item)]
        elif value is not None:
            args += [opt, str(value)]
    return [*args, "--count", str(share.count), "--instance-offset", str(share.offset)]


def _supervise(ctx: click.Context, config, count: int, processes: int, offset: int = 0) -> int:
    """``--processes K``: K children, each a share of instances ``offset .. offset+count-1``;
    their exit status."""
    from dataclasses import replace

    from amsim.mavlink.links import LinkError
    from amsim.supervisor import Supervisor, shares
    from amsim.swarm import Layout

    try:  # a user's ports or sizes that cannot be: one line, as _run_fleet says them
        layout = Layout(config.system_id, config.network_size)
        lines = layout.describe(offset, count, config.urls)
    except (LinkError, ValueError) as exc:
        raise click.ClickException(str(exc)) from None
    parts = [replace(p, offset=offset + p.offset) for p in shares(count, processes)]
    sup = Supervisor([_child_command(ctx, p) for p in parts], log=_log)
    for line in lines:
        click.echo(f"amsim: {line}")
    sup.install_signal_handlers()
    try:
        sup.start()
    except OSError as exc:
        raise click.ClickException(f"cannot start the processes: {exc}") from None
    for k, (part, proc) in enumerate(zip(parts, sup.procs, strict=True)):
        last = part.offset + part.count - 1
        click.echo(f"amsim: process {k + 1} (pid {proc.pid}): vehicles {part.offset + 1}..{last + 1} "
                   f"(--instance-offset {part.offset} --count {part.count})", err=False)
    sys.stdout.flush()
    status = sup.wait()
    click.echo(f"amsim: {len(parts)} processes ended"
               + (f" ({sup.failed})" if sup.failed else ""), err=status != 0)
    return status


from amsim.campaign.command import campaign  # noqa: E402  (click only; docs/campaigns.md)

main.add_command(campaign)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
